"""Views of one embodied trial (:class:`weaverbots.embodied.trace.EmbodiedTrace`): HTML, GIF, MP4.

Top down: the leaf's outline and its sectors' boundaries, each sector's
middle sized and coloured by its state unit, its lifted height as a bar
outside it, and the robots as discs to scale with a tick for their heading,
where the physics put them, frame by frame. The HTML page is the offline
player of ``weaverbots view`` (``view.html``, ``view.js``) given the embodied
world's positions and outline; the animation is drawn with matplotlib as
:mod:`.animation` draws the model's, and written by the same writers.

Coordinates are turned as in the model's views: sector 0 at the bottom, so
the ``leaf`` layout's tip (the middle index) is at the top; lengths are in
units of the leaf's larger semi-axis.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import style
from ._formats import view_format
from ._mpl import PlottingError, figure
from .html import _b64, _packed, player_data, save_html

EMBODIED_FORMATS = (".html", ".gif", ".mp4")


def _turn(x, y):
    """World coordinates to the view's: a quarter turn clockwise (sector 0 to the bottom)."""
    return y, -x


def geometry(trace) -> dict:
    """The leaf, the sectors and the robots' poses in view coordinates (unit: the larger semi-axis)."""
    from_leaf = trace.leaf
    scale = max(from_leaf.a, from_leaf.b)
    ox, oy = _turn(from_leaf.outline()[:, 0] / scale, from_leaf.outline()[:, 1] / scale)
    bx, by = _turn(from_leaf.boundaries()[:, 0] / scale, from_leaf.boundaries()[:, 1] / scale)
    mx, my = _turn(from_leaf.middle_edge[:, 0] / scale, from_leaf.middle_edge[:, 1] / scale)
    x, y = _turn(np.asarray(trace.x) / scale, np.asarray(trace.y) / scale)
    return {"outline": np.column_stack([ox, oy]), "boundaries": np.column_stack([bx, by]),
            "objects": np.column_stack([mx, my]), "x": x, "y": y,
            "heading": np.asarray(trace.heading) - math.pi / 2,
            "robot_radius": trace.params.robot_radius / scale, "home_radius": trace.params.home_radius / scale}


def _completion(trace):
    res = trace.result
    if res is None or not res.success:
        return None
    f = trace.steps - 1
    k = int(res.finished_at)
    robots = [int(r) for r in np.flatnonzero((trace.state[f] == 3) & (trace.target[f] == k))]
    return {"step": f, "time": int(res.time), "target": k, "robots": robots}


def outcome_text(trace) -> str:
    done = _completion(trace)
    p = trace.params
    if done is None:
        return f"not finished within time_limit={p.time_limit} steps ({p.time_limit * p.step_seconds:g} s)"
    u = trace.state_units[done["target"]]
    return (f"success: time {done['time']} steps ({trace.times[-1]:.1f} s), sector {done['target']} "
            f"(U={float(u):g}), robots {', '.join(map(str, done['robots']))}")


def view_data(trace, scenario: str | None = None) -> dict:
    """The player's data (as :func:`weaverbots.plotting.html.view_data`) with the embodied world's geometry."""
    p = trace.params
    state = np.asarray(trace.state, dtype=np.uint8)
    T, R = state.shape
    units = [float(u) for u in trace.state_units]
    g = geometry(trace)
    head = f"{scenario} · " if scenario else ""
    return {
        **player_data(p, T, R, units),
        "meta": {
            "title": f"{head}embodied, rule {p.rule}, {p.robots} robots, seed {trace.seed}, trial {trace.trial}",
            "params": (f"leaf {p.leaf_a:g} x {p.leaf_b:g} m · robot radius {p.robot_radius:g} m · "
                       f"top speed {p.wheel_speed:g} m/s · n0 {p.n0} · w_time {p.w_time} steps of "
                       f"{p.step_seconds:g} s · physics step {p.dt:g} s"),
            "outcome": outcome_text(trace),
        },
        "best": [int(i) for i in np.flatnonzero(np.asarray(units) == max(units))] if units else [],
        "completion": _completion(trace),
        "geometry": {"wait_radius": 0.86, "spacing": 0.075, "scan_radius": g["home_radius"], "lane_offset": 0.0},
        "state": _b64(state, "u1"),
        "target": _packed(trace.target),
        "timer": _packed(trace.timer()),
        "slot": _packed(np.zeros(state.shape, dtype=np.int8)),
        "value": _b64(trace.value, "f4"),
        "occupancy": _packed(trace.occupancy),
        "memory": None,
        "embodied": {
            "x": _b64(g["x"], "f4"), "y": _b64(g["y"], "f4"), "heading": _b64(g["heading"], "f4"),
            "times": [round(float(t), 3) for t in trace.times],
            "outline": np.round(g["outline"], 4).tolist(), "boundaries": np.round(g["boundaries"], 4).tolist(),
            "objects": np.round(g["objects"], 4).tolist(), "robot_radius": g["robot_radius"],
        },
    }


def check_embodied_path(path: str | Path, fmt: str | None = None) -> Path:
    """The formats an embodied trial is shown in: .html, .gif, .mp4 (checked as :func:`check_view_path` does)."""
    from .render import check_view_path

    p = Path(path)
    view_format(p, fmt, EMBODIED_FORMATS, " with --embodied (the behaviour chart is the model's view)")
    return check_view_path(p, fmt)


def render_embodied(trace, path: str | Path, scenario: str | None = None, *, max_frames: int | None = None,
                    fps: int | None = None, fmt: str | None = None) -> Path:
    """Write the view of an embodied trial that ``path``'s extension (or ``fmt``) asks for (.html, .gif, .mp4)."""
    p = check_embodied_path(path, fmt)
    kind = view_format(p, fmt, EMBODIED_FORMATS)
    if kind == ".html":
        return save_html(trace, p, scenario, data=view_data(trace, scenario))
    from .animation import save_animation

    return save_animation(trace, p, scenario, max_frames=max_frames, fps=fps, render=render_frames, fmt=kind)


def render_frames(trace, scenario: str | None = None, max_frames: int = 240):
    """The animation's frames as RGB uint8 arrays: the static leaf drawn once, the robots and bars per frame."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle, Polygon

    from .trace_view import frame_steps

    g = geometry(trace)
    units = np.asarray(trace.state_units, dtype=float)
    n, R = units.size, trace.state.shape[1]
    value = np.asarray(trace.value, dtype=float)
    best = set(np.flatnonzero(units == units.max()).tolist())
    ucol = style.unit_colors(units)
    rcol = style.robot_colors(R)
    vscale = max(float(value.max()) if value.size else 0.0, trace.params.n0 * float(units.max()), 1e-9)
    fig = figure(style.ANIMATION_SIZE, dpi=100)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.88))
    lim = 1.45
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.add_patch(Polygon(g["outline"], closed=True, fc="#f4f7fb", ec="#b8c4d6", lw=1.2, zorder=0))
    for bx, by in g["boundaries"]:
        ax.plot([0.93 * bx, bx], [0.93 * by, by], color="#b8c4d6", lw=0.8, zorder=1)
    obj = g["objects"]
    for k in range(n):
        ax.add_patch(Circle(tuple(obj[k]), 0.05 * math.sqrt(units[k] / units.max()), fc=ucol[k],
                            ec=style.BEST_COLOR if k in best else "none", lw=2 if k in best else 0, zorder=3))
        ax.text(1.32 * obj[k, 0], 1.32 * obj[k, 1], f"{k} (U{style.fmt_unit(units[k])})", ha="center",
                va="center", fontsize=7, color="#8a6a00" if k in best else "#555555")
    p = trace.params
    fig.suptitle(f"{scenario + ' · ' if scenario else ''}embodied · rule {p.rule} · {R} robots · seed "
                 f"{trace.seed} · trial {trace.trial}\n{outcome_text(trace)}", fontsize=8)
    radial = obj / np.maximum(np.hypot(obj[:, 0], obj[:, 1]), 1e-9)[:, None]
    bars = LineCollection([], linewidths=6, colors=[style.BEST_COLOR if k in best else ucol[k] for k in range(n)],
                          capstyle="butt", zorder=2, animated=True)
    ax.add_collection(bars)
    discs = [Circle((9, 9), g["robot_radius"], fc=rcol[r], ec="white", lw=0.8, zorder=5, animated=True)
             for r in range(R)]
    for d in discs:
        ax.add_patch(d)
    ticks = LineCollection([], colors="#222222", linewidths=1.2, zorder=6, animated=True)
    ax.add_collection(ticks)
    head = ax.text(-lim, lim, "", ha="left", va="top", fontsize=9, color="#333333", animated=True)
    state = np.asarray(trace.state)

    def update(f: int) -> None:
        x, y, h = g["x"][f], g["y"][f], g["heading"][f]
        segs = []
        for r, d in enumerate(discs):
            ok = state[f, r] != 0 and not math.isnan(x[r])
            d.center = (x[r], y[r]) if ok else (9.0, 9.0)
            d.set_edgecolor("#222222" if state[f, r] == 3 else "white")
            if ok:
                rr = g["robot_radius"]
                segs.append([(x[r], y[r]), (x[r] + rr * math.cos(h[r]), y[r] + rr * math.sin(h[r]))])
        ticks.set_segments(segs)
        a = obj + 0.06 * radial
        b = a + 0.25 * radial * (value[f] / vscale)[:, None]
        bars.set_segments([[tuple(a[k]), tuple(b[k])] for k in range(n)])
        head.set_text(f"t = {trace.times[f]:.1f} s")

    moving = [bars, *discs, ticks, head]
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    for f in frame_steps(trace.steps, max_frames):
        update(int(f))
        canvas.restore_region(background)
        for artist in moving:
            fig.draw_artist(artist)
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()
