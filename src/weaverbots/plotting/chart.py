"""The behaviour chart of one trial: the paper's Fig. 9, made readable.

Top panel: time across, one row per object (labelled with its state unit),
and a row for the centre. A robot waiting at object ``k`` is a wide bar in
row ``k``, in the robot's colour; robots waiting together are stacked, so the
height of the stack is ``N_k`` (the paper's "height of each rectangle
represents how much one robot manipulates the object"); beyond 8 robots at
one object (unlimited capacity) each row is scaled to its own largest stack. Moving forward to
``k`` is a thin solid strip at the bottom of row ``k``, moving back a thin
pale one; scanning is a tick in the centre row. The best object's row is
shaded gold and the completion is a red line at the time consumption.

Bottom panel: each lifted object's value ``V_i = U_i N_i`` over time, with
the completion threshold ``n0 * max U``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import style
from ._mpl import figure, output_file
from .trace_view import behaviour_segments, best_objects, completion, outcome_text, value_scale

#: Row geometry of the top panel (row k spans k - 0.5 .. k + 0.5).
_TRAVEL = (-0.44, 0.11)  # bottom offset and height of the F/B strip
_WAIT = (-0.30, 0.74)  # bottom offset and total height of the W lanes
_CENTRE_ROW = -1.3  # y of the centre (scan) row
_SHARED_LANES = 8  # up to this many robots at one object, all rows share one lane height


def chart_title(trace, scenario: str | None = None) -> str:
    """Scenario, rule, robots, seed, trial and outcome, on two lines."""
    p = trace.params
    head = f"{scenario} · " if scenario else ""
    units = "[" + ", ".join(style.fmt_unit(u) for u in trace.state_units) + "]"
    return (f"{head}rule {p.rule} · {p.robots} robots · seed {trace.seed} · trial {trace.trial} · "
            f"layout {p.layout} {units}\n{outcome_text(trace)}")


def draw_chart(trace, scenario: str | None = None):
    """Build the behaviour chart of ``trace``; returns the matplotlib Figure."""
    segments = behaviour_segments(trace)
    units = np.asarray(trace.state_units, dtype=float)
    n, R, T = units.size, trace.state.shape[1], trace.steps
    colors = style.robot_colors(R)
    best = best_objects(trace)
    done = completion(trace)
    max_slots = max([s.slot for s in segments if s.state == "W"] + [0]) + 1
    # Lanes of equal height in every row, so stacks compare across objects; only
    # when very many robots share an object (capacity 0) does each row get its
    # own lane count, or every lane would be a hairline.
    if max_slots <= _SHARED_LANES:
        lane_h = np.full(n, _WAIT[1] / max_slots)
    else:
        per = np.ones(n)
        for seg in segments:
            if seg.state == "W":
                per[seg.target] = max(per[seg.target], seg.slot + 1)
        lane_h = _WAIT[1] / per

    fig = figure(style.CHART_SIZE, layout="constrained")
    gs = fig.add_gridspec(2, 1, height_ratios=[3.2, 1.3])
    ax = fig.add_subplot(gs[0])
    axv = fig.add_subplot(gs[1], sharex=ax)

    # Background: alternate row shading so a bar's row is easy to follow across.
    for k in range(n):
        if k in best:
            ax.axhspan(k - 0.5, k + 0.5, color=style.BEST_COLOR, alpha=0.18, lw=0, zorder=0)
        elif k % 2:
            ax.axhspan(k - 0.5, k + 0.5, color="#f3f3f3", lw=0, zorder=0)
    ax.axhspan(_CENTRE_ROW - 0.5, _CENTRE_ROW + 0.5, color="#eef3fa", lw=0, zorder=0)

    def bars(kind, **kw):
        sel = [s for s in segments if s.state == kind]
        if not sel:
            return
        left = np.array([s.start for s in sel], dtype=float)
        width = np.array([s.length for s in sel], dtype=float)
        if kind == "W":
            bottom = np.array([s.target + _WAIT[0] + s.slot * lane_h[s.target] for s in sel])
            height = np.array([lane_h[s.target] for s in sel]) * 0.92
        elif kind == "S":
            bottom = np.full(len(sel), _CENTRE_ROW - 0.35)
            height = 0.7
        else:
            bottom = np.array([s.target + _TRAVEL[0] for s in sel])
            height = _TRAVEL[1]
        # One collection per state: thousands of bars draw in one call, not
        # one Rectangle artist each.
        from matplotlib.collections import PolyCollection

        top = bottom + height
        verts = np.stack([np.column_stack([left, bottom]), np.column_stack([left + width, bottom]),
                          np.column_stack([left + width, top]), np.column_stack([left, top])], axis=1)
        kw.setdefault("edgecolor", "none")
        ax.add_collection(PolyCollection(verts, facecolors=[colors[s.robot] for s in sel],
                                         linewidths=kw.pop("lw", 0), **kw))

    bars("S", alpha=0.85, lw=0, zorder=2)
    bars("F", lw=0, zorder=2)
    bars("B", alpha=0.35, lw=0, zorder=2)
    # Outlines separate stacked robots; on hair-thin lanes they would hide the colours.
    bars("W", edgecolor="#333333", lw=0.4 if max_slots <= _SHARED_LANES else 0, zorder=3)

    labels = [f"{k}  U={style.fmt_unit(u)}" + ("  ★" if k in best else "") for k, u in enumerate(units)]
    ax.set_yticks([_CENTRE_ROW] + list(range(n)), ["centre (S)"] + labels, fontsize=style.FONT["tick"])
    for tick, k in zip(ax.get_yticklabels()[1:], range(n)):
        if k in best:
            tick.set_fontweight("bold")
            tick.set_color("#8a6a00")
    ax.set_ylim(_CENTRE_ROW - 0.6, n - 0.5)
    ax.set_ylabel("object (index, state unit)", fontsize=style.FONT["label"])
    ax.tick_params(axis="x", labelbottom=False, labelsize=style.FONT["tick"])
    ax.grid(axis="x", color=style.GRID_COLOR, lw=0.5, zorder=1)
    ax.set_axisbelow(True)
    # A small margin on the right keeps the completion line off the frame.
    ax.set_xlim(0, max(T, 1) * 1.015)

    if done is not None:
        for a in (ax, axv):
            a.axvline(done.time, color=style.COMPLETE_COLOR, lw=1.4, ls="--", zorder=5)
        who = ", ".join(str(r) for r in done.robots)
        # Above the axes, so the label never hides the bars it is about.
        ax.annotate(f"complete at time {done.time}: robots {who} at object {done.target}",
                    xy=(done.time, 1.0), xycoords=("data", "axes fraction"), xytext=(0, 2),
                    textcoords="offset points", ha="right" if done.time > 0.5 * T else "left", va="bottom",
                    fontsize=style.FONT["annotation"], color=style.COMPLETE_COLOR, annotation_clip=False)
        # a marker on the frame, in the finishing object's row, that hides no bar
        from matplotlib.transforms import ScaledTranslation

        right = ax.transData + ScaledTranslation(4 / 72, 0, fig.dpi_scale_trans)  # 4 pt right of the line
        ax.plot([done.time], [done.target], marker="<", ms=7, color=style.COMPLETE_COLOR, zorder=6,
                clip_on=False, transform=right)

    _legends(fig, ax, colors, R)
    _values_panel(axv, trace, units, best, done)
    fig.suptitle(chart_title(trace, None if scenario is None else scenario), fontsize=style.FONT["title"])
    return fig


def _legends(fig, ax, colors, R):
    from matplotlib.patches import Patch

    grey = "#666666"
    states = [
        Patch(facecolor=grey, edgecolor="#333333", lw=0.4, label="W: at the object"),
        Patch(facecolor=grey, label="F: going out (thin)"),
        Patch(facecolor=grey, alpha=0.35, label="B: coming back (pale)"),
        Patch(facecolor=grey, alpha=0.85, label="S: scan (centre row)"),
        Patch(facecolor=style.BEST_COLOR, alpha=0.3, label="best object ★"),
    ]
    leg = ax.legend(handles=states, loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=style.FONT["legend"],
                    title="state (colour = robot)", title_fontsize=style.FONT["legend"], frameon=False)
    ax.add_artist(leg)
    if R <= 20:
        robots = [Patch(facecolor=c, label=f"robot {i}") for i, c in enumerate(colors)]
        ax.legend(handles=robots, loc="upper left", bbox_to_anchor=(1.005, 0.62), fontsize=style.FONT["legend"],
                  ncols=2 if R > 10 else 1, frameon=False, title="robots (release order)",
                  title_fontsize=style.FONT["legend"])
    else:
        # Too many robots for a legend: say how colours are given instead.
        ax.text(1.01, 0.62, f"{R} robots:\none colour each,\nby release order", transform=ax.transAxes,
                ha="left", va="top", fontsize=style.FONT["legend"], color=style.TEXT_COLOR)


def _values_panel(axv, trace, units, best, done):
    value = np.asarray(trace.value, dtype=float)
    T = value.shape[0]
    x = np.arange(T + 1)
    colors = style.unit_colors(units)
    lifted = [k for k in range(units.size) if T and value[:, k].max() > 0]
    # Stiff objects first so the best object's line is drawn on top.
    for k in sorted(lifted, key=lambda k: (units[k], k)):
        v = np.append(value[:, k], value[-1, k])
        is_best = k in best
        axv.plot(x, v, drawstyle="steps-post", color=style.BEST_COLOR if is_best else colors[k],
                 lw=2.0 if is_best else 1.0, alpha=1.0 if is_best else 0.85, zorder=3 if is_best else 2,
                 label=f"{k} (U={style.fmt_unit(units[k])})" + (" ★" if is_best else ""))
    top, thr = value_scale(trace)
    if units.size and thr <= top:
        axv.axhline(thr, color=style.BEST_COLOR, lw=0.8, ls=":", zorder=1)
        axv.annotate(f"n0 × max U = {thr:g}", xy=(0, thr), xytext=(3, 2), textcoords="offset points",
                     fontsize=style.FONT["annotation"], color="#8a6a00", va="bottom")
    axv.set_ylim(0, top * 1.15)
    axv.set_xlabel("time step", fontsize=style.FONT["label"])
    axv.set_ylabel("value $V_i = U_i N_i$", fontsize=style.FONT["label"])
    axv.tick_params(labelsize=style.FONT["tick"])
    axv.grid(color=style.GRID_COLOR, lw=0.5)
    if lifted:
        axv.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=style.FONT["legend"],
                   frameon=False, title="object (lifted)", title_fontsize=style.FONT["legend"],
                   ncols=2 if len(lifted) > 6 else 1)


def save_chart(trace, path: str | Path, scenario: str | None = None, dpi: int = 150, fmt: str | None = None) -> Path:
    """Draw the behaviour chart and write it to ``path`` (.png, .svg or .pdf, or as ``fmt`` says), atomically."""
    from ._formats import CHART_FORMATS, view_format

    p = Path(path)
    kind = view_format(p, fmt, CHART_FORMATS)
    fig = draw_chart(trace, scenario)
    with output_file(p) as tmp:
        fig.savefig(tmp, format=kind.lstrip("."), dpi=dpi, metadata=_metadata(kind))
    return p


def chart_png(trace, scenario: str | None = None, dpi: int = 100) -> bytes:
    """The behaviour chart of ``trace`` as PNG bytes (what :func:`save_chart` writes to a .png file).

    Parameters
    ----------
    trace : weaverbots.engines.reference.Trace
        The trial to draw.
    scenario : str, optional
        Scenario name for the title.
    dpi : int
        Resolution.
    """
    import io

    buf = io.BytesIO()
    draw_chart(trace, scenario).savefig(buf, format="png", dpi=dpi, metadata=_metadata(".png"))
    return buf.getvalue()


def _metadata(suffix: str) -> dict:
    # Fixed metadata keep the files byte-stable for a given trace (no dates).
    if suffix == ".png":
        return {"Software": "weaverbots"}
    if suffix == ".svg":
        return {"Date": None, "Creator": "weaverbots"}
    if suffix == ".pdf":
        return {"CreationDate": None, "Creator": "weaverbots"}
    return {}
