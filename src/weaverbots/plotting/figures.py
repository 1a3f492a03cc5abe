"""The paper's figures (Figs. 4, 10-15) and the reproduction's own: rvb's
advantage across the fixed random orders, and the claims heatmaps.

Each function takes the rows of one context of the study (see
:mod:`weaverbots.reproduce.study`; a DataFrame with ``part, scenario, rule,
robots, alpha, ke_base, successes, trials, time_mean, time_std, time_limit``)
and returns a :class:`matplotlib.figure.Figure` built without pyplot: no
global figure registry, no change to the caller's ``rcParams`` (every size is
passed to the artist that uses it). :func:`save` writes PNG and SVG.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ._mpl import figure
from .style import FONT, GRID_COLOR, TAB10

RULE_STYLE = {
    "random": dict(color="#7f7f7f", marker="s", label="absolutely random"),
    "local": dict(color="#ff7f0e", marker="^", label="local rule"),
    "exploring": dict(color="#1f77b4", marker="o", label="exploring rule"),
    "rvb": dict(color="#d62728", marker="D", label="relative-value-based (rvb)"),
}
SCENARIO_COLOR = {"s1": TAB10[0], "s2": TAB10[2], "s3": TAB10[3], "s4": TAB10[4]}
VERDICT_COLOR = {"holds": "#4daf4a", "partly holds": "#f0c419", "does not hold": "#e41a1c",
                 "inconclusive": "#9ecae1", "not tested": "#bbbbbb"}
VERDICT_SHORT = {"holds": "H", "partly holds": "P", "does not hold": "N", "inconclusive": "I", "not tested": "-"}


def _units_text(units) -> str:
    vals, counts = np.unique(np.asarray(units, float), return_counts=True)
    return ", ".join(f"{c}x{v:g}" for v, c in zip(vals, counts))


def params_line(p: dict, trials: int) -> str:
    """The paper's way of titling: the parameters of the run in one line."""
    return (f"N={len(p['state_units'])} objects ({_units_text(p['state_units'])}), n0={p['n0']}, "
            f"capacity={p['capacity']},\nS/F/W/B={p['s_time']}/{p['f_time']}/{p['w_time']}/{p['b_time']}, "
            f"release every {p['release_interval']}, time limit {p['time_limit']}, {trials} trials/point")


def _layout_text(p: dict) -> str:
    return f"layout {p['layout']}" + (f" (layout_seed {p['layout_seed']})" if p["layout"] == "fixed" else "")


def _sel(df, part, scenario, rule, sort="robots"):
    c = df[(df.part == part) & (df.scenario == scenario) & (df.rule == rule)]
    return c.sort_values(sort).drop_duplicates(sort)


def _wilson(c):
    """95% Wilson intervals of the rows' rates (statsmodels' numbers, a test checks; without
    importing statsmodels into every process that draws)."""
    from ..statistics import wilson_interval

    bounds = [wilson_interval(int(k), int(n)) for k, n in zip(c.successes, c.trials)]
    return np.array([b[0] for b in bounds], float), np.array([b[1] for b in bounds], float)


def _style(ax, ylabel, xlabel=None, ylim=None):
    ax.set_ylabel(ylabel, fontsize=FONT["label"])
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=FONT["label"])
    ax.tick_params(labelsize=FONT["tick"])
    ax.grid(True, color=GRID_COLOR, lw=0.6)
    if ylim:
        ax.set_ylim(*ylim)


def _rate_panel(ax, c, st, label=None):
    lo, hi = _wilson(c)
    ax.plot(c.robots, c.successes / c.trials, marker=st["marker"], ms=3.5, color=st["color"],
            label=label or st["label"])
    ax.fill_between(c.robots, lo, hi, color=st["color"], alpha=0.15, lw=0)


def _first_params(df, scenario):
    row = df[df.scenario == scenario].iloc[0]
    return dict(row.params), int(row.trials)


def fig4(df):
    """Fig. 4: leaf2, random vs local vs exploring, completion rate against robots."""
    fig = figure((6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for rule in ("random", "local", "exploring"):
        _rate_panel(ax, _sel(df, "curve", "leaf2", rule), RULE_STYLE[rule])
    p, trials = _first_params(df, "leaf2")
    ax.set_title("Fig. 4: the exploring rule, 14 hard edges and 1 soft edge (leaf2)\n" + params_line(p, trials)
                 + f", {_layout_text(p)}", fontsize=FONT["annotation"] + 1)
    _style(ax, "completion rate (95% Wilson interval)", "number of robots", (-0.02, 1.02))
    ax.legend(loc="lower right", fontsize=FONT["legend"])
    return fig


def fig_scenario(df, scenario, title):
    """Figs. 10-13: time (top: successes-only mean +- sd, and the restricted mean
    with failures at the time limit, column ``rmst``) and completion rate
    (bottom), exploring vs rvb."""
    fig = figure((6.6, 7.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    for shift, rule in ((-0.12, "exploring"), (0.12, "rvb")):
        c = _sel(df, "curve", scenario, rule)
        st = RULE_STYLE[rule]
        ok = c.successes.to_numpy() > 0
        # shifted a little sideways so the two rules' error bars do not hide each other
        top.errorbar(c.robots[ok] + shift, c.time_mean[ok], yerr=c.time_std[ok].astype(float).fillna(0),
                     color=st["color"], marker=st["marker"], ms=3.5, capsize=2, lw=1.2,
                     label=f"{rule}: mean +- sd over successes (the paper's)")
        top.plot(c.robots, c.rmst, ls="--", color=st["color"], lw=1.0,
                 label=f"{rule}: restricted mean, failures at the time limit")
        _rate_panel(bottom, c, st)
    p, trials = _first_params(df[df.part == "curve"], scenario)
    top.set_title(f"{title}\n{params_line(p, trials)}\nrvb: alpha={p['alpha']:g}, KeBase={p['ke_base']:g} deg; "
                  f"{_layout_text(p)}", fontsize=FONT["annotation"] + 1)
    _style(top, "time consumption, steps")
    _style(bottom, "completion rate (95% Wilson interval)", "number of robots", (-0.02, 1.02))
    top.legend(loc="upper right", fontsize=FONT["legend"] - 1)
    bottom.legend(loc="lower right", fontsize=FONT["legend"])
    return fig


def fig14(adv, title_tail: str):
    """Fig. 14: rvb's completion rate minus exploring's against alpha, per scenario.

    ``adv``: rows ``scenario, alpha, diff, low, high`` (the difference and its
    95% interval, computed by the reproduction)."""
    fig = figure((6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for s, g in adv.groupby("scenario"):
        g = g.sort_values("alpha")
        ax.errorbar(g.alpha, g["diff"], yerr=[g["diff"] - g.low, g.high - g["diff"]], marker="o", ms=3.5,
                    capsize=2, color=SCENARIO_COLOR.get(s), label=s)
    ax.axhline(0, color="#555555", lw=0.8)
    _style(ax, "completion rate, rvb minus exploring (95% CI)", "exponent alpha of eq. 4")
    ax.set_title(f"Fig. 14: impact of alpha on rvb's advantage ({title_tail})", fontsize=FONT["annotation"] + 1)
    ax.legend(title="scenario", fontsize=FONT["legend"], title_fontsize=FONT["legend"])
    return fig


def fig15(df):
    """Fig. 15: rvb's completion rate against KeBase, per scenario."""
    fig = figure((6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    robots = None
    for s in ("s1", "s2", "s3", "s4"):
        g = _sel(df, "ke", s, "rvb", "ke_base")
        if not len(g):
            continue
        robots = int(g.robots.iloc[0])
        lo, hi = _wilson(g)
        ax.plot(g.ke_base, g.successes / g.trials, marker="o", ms=3.5, color=SCENARIO_COLOR[s], label=s)
        ax.fill_between(g.ke_base, lo, hi, color=SCENARIO_COLOR[s], alpha=0.12, lw=0)
    _style(ax, "rvb completion rate (95% Wilson interval)", "KeBase of eq. 4, degrees", (-0.02, 1.02))
    p, _ = _first_params(df, "s1")
    ax.set_title(f"Fig. 15: impact of KeBase on rvb ({robots} robots, alpha=1, {_layout_text(p)})",
                 fontsize=FONT["annotation"] + 1)
    ax.legend(title="scenario", loc="lower right", fontsize=FONT["legend"], title_fontsize=FONT["legend"])
    return fig


def fig_orders(adv, robots):
    """rvb's advantage (rate minus exploring's, averaged over ``robots``) under
    each fixed random order, per scenario, with leaf and shuffled marked.

    ``adv``: rows ``context, scenario, advantage`` (see
    :func:`weaverbots.reproduce.readings.rvb_advantage`)."""
    fig = figure((6.8, 4.2), layout="constrained")
    ax = fig.add_subplot()
    scen = sorted(adv.scenario.unique())
    rng = np.random.default_rng(0)  # horizontal jitter only, so points do not overlap
    n_orders = 0
    for i, s in enumerate(scen):
        g = adv[adv.scenario == s]
        fixed = g[g.context.str.startswith("fixed:")].advantage.to_numpy()
        n_orders = max(n_orders, fixed.size)
        ax.scatter(i + rng.uniform(-0.18, 0.18, fixed.size), fixed, s=12, color=SCENARIO_COLOR.get(s, "#333"),
                   alpha=0.7, label="one fixed random order" if i == 0 else None)
        if fixed.size:
            ax.plot([i - 0.25, i + 0.25], [np.median(fixed)] * 2, color="#333333", lw=1.5,
                    label="median over orders" if i == 0 else None)
        for ctx, mk, lab in (("leaf/coarse", "*", "leaf"), ("shuffled", "x", "shuffled per trial")):
            v = g[g.context == ctx].advantage.to_numpy()
            if v.size:
                ax.scatter([i + 0.32], v[:1], marker=mk, s=60, color="#000000", label=lab if i == 0 else None)
    ax.axhline(0, color="#555555", lw=0.8)
    ax.set_xticks(range(len(scen)), scen)
    _style(ax, "rvb rate minus exploring's, mean over robot counts")
    ax.set_title(f"rvb's advantage across {n_orders} fixed random orders per scenario "
                 f"(robots {', '.join(str(r) for r in robots)})", fontsize=FONT["annotation"] + 1)
    ax.legend(fontsize=FONT["legend"] - 1, loc="best")
    return fig


def fig_heatmap(rows: list[str], cols: list[str], verdicts: list[list[str]], title: str, highlight: int | None = None):
    """A claims x columns grid of verdicts (colour and letter: H holds, P partly,
    N does not hold, I inconclusive, - not tested); ``highlight`` outlines one column (the baseline)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch, Rectangle

    order = list(VERDICT_COLOR)
    codes = np.array([[order.index(v) for v in r] for r in verdicts], float)
    fig = figure((max(6.0, 0.42 * len(cols) + 3.2), 0.3 * len(rows) + 2.4), layout="constrained")
    ax = fig.add_subplot()
    ax.imshow(codes, cmap=ListedColormap([VERDICT_COLOR[v] for v in order]), vmin=-0.5, vmax=len(order) - 0.5,
              aspect="auto")
    if codes.size <= 400:  # letters too, for readers who cannot tell the colours apart (a big grid: colours only)
        for i, r in enumerate(verdicts):
            for j, v in enumerate(r):
                ax.text(j, i, VERDICT_SHORT[v], ha="center", va="center", fontsize=FONT["tick"] - 1,
                        color="#222222")
    if highlight is not None:
        ax.add_patch(Rectangle((highlight - 0.5, -0.5), 1, len(rows), fill=False, lw=1.8, ec="#000000"))
    ax.set_xticks(range(len(cols)), cols, rotation=60, ha="right", fontsize=FONT["tick"] - 1)
    ax.set_yticks(range(len(rows)), rows, fontsize=FONT["tick"])
    ax.set_title(title, fontsize=FONT["annotation"] + 1)
    fig.legend(handles=[Patch(color=VERDICT_COLOR[v], label=v) for v in order], loc="outside lower center",
               ncols=len(order), fontsize=FONT["legend"], frameon=False)
    return fig


def save(fig, out_dir: Path, stem: str, vector: bool = True) -> list[Path]:
    """Write ``stem.png`` (150 dpi) and, with ``vector``, ``stem.svg`` (each
    atomically); returns the paths.

    The layout (constrained) is computed once, for the PNG, and kept for the
    SVG: laying out the text again costs a third of a draw and moves nothing
    by more than a rounding of the text's extent at another resolution.
    """
    from .._io import write_bytes

    paths = [write_bytes(Path(out_dir) / f"{stem}.png", png_bytes(fig, 150))]
    fig.set_layout_engine("none")  # the positions just computed stay
    if vector:
        buf = io.BytesIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
        paths.append(write_bytes(Path(out_dir) / f"{stem}.svg", buf.getvalue()))
    return paths


def png_bytes(fig, dpi: float) -> bytes:
    """The figure as PNG, drawn by its Agg canvas at ``dpi``: the pixels
    ``savefig(format="png")`` writes, without the alpha channel when every
    pixel is opaque (as every figure here is): a quarter less to compress,
    the same image."""
    import matplotlib
    from PIL import Image, PngImagePlugin

    before = fig.dpi
    fig.dpi = dpi
    try:
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
    finally:
        fig.dpi = before
    opaque = bool((rgba[..., 3] == 255).all())
    image = Image.fromarray(np.ascontiguousarray(rgba[..., :3]) if opaque else rgba.copy())
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
    buf = io.BytesIO()
    image.save(buf, format="png", dpi=(dpi, dpi), pnginfo=info)
    return buf.getvalue()
