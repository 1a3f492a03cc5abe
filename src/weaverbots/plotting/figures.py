"""The paper's figures (Figs. 4, 10-15) and the layout study, drawn from study results.

Each function takes the study's results table (see
:mod:`weaverbots.reproduce.claims`) and returns a matplotlib ``Figure``;
:func:`save` writes it as PNG and SVG. Only this package imports matplotlib.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import FONT, TAB10

RULE_STYLE = {
    "random": dict(color="#7f7f7f", marker="s", label="absolutely random"),
    "local": dict(color="#ff7f0e", marker="^", label="local rule"),
    "exploring": dict(color="#1f77b4", marker="o", label="exploring rule"),
    "rvb": dict(color="#d62728", marker="D", label="relative-value-based (rvb)"),
}
LAYOUT_STYLE = {"leaf": "-", "shuffled": "--", "fixed-random": ":"}
SCENARIO_COLOR = {"s1": TAB10[0], "s2": TAB10[2], "s3": TAB10[3], "s4": TAB10[4]}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": FONT["label"], "axes.titlesize": FONT["title"], "axes.labelsize": FONT["label"],
        "xtick.labelsize": FONT["tick"], "ytick.labelsize": FONT["tick"], "legend.fontsize": FONT["legend"],
        "svg.hashsalt": "weaverbots", "svg.fonttype": "none",
    })
    return plt


def _units_text(units) -> str:
    vals, counts = np.unique(np.asarray(units, float), return_counts=True)
    return ", ".join(f"{c}x{v:g}" for v, c in zip(vals, counts))


def params_line(p: dict, trials: int) -> str:
    """The paper's way of titling: the parameters of the run in one line."""
    return (f"N={len(p['state_units'])} objects ({_units_text(p['state_units'])}), n0={p['n0']}, "
            f"capacity={p['capacity']},\nS/F/W/B={p['s_time']}/{p['f_time']}/{p['w_time']}/{p['b_time']}, "
            f"release every {p['release_interval']}, time limit {p['time_limit']}, {trials} trials/point")


def _curve(df, scenario, rule, layout="leaf", alpha=1.0, ke_base=180.0, variant="default"):
    from ..reproduce.claims import curve

    return curve(df, scenario, rule, layout, alpha, ke_base, variant)


def _rate_panel(ax, c, style, label=None, ls="-"):
    ax.plot(c.robots, c.completion_rate, ls=ls, marker=style["marker"], ms=3.5, color=style["color"],
            label=label or style["label"])
    ax.fill_between(c.robots, c.ci_low, c.ci_high, color=style["color"], alpha=0.15, lw=0)


def _finish(ax, ylabel, ylim=None):
    ax.set_ylabel(ylabel)
    ax.grid(True, color="#dddddd", lw=0.6)
    if ylim:
        ax.set_ylim(*ylim)


def _params_of(df, scenario):
    row = df[df.scenario == scenario].iloc[0]
    return dict(row.params), int(row.trials)


def fig4(df):
    """Fig. 4: leaf2, random vs local vs exploring, completion rate against robots."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    for rule in ("random", "local", "exploring"):
        _rate_panel(ax, _curve(df, "leaf2", rule), RULE_STYLE[rule])
    p, trials = _params_of(df, "leaf2")
    ax.set_title("Fig. 4: the exploring rule, 14 hard edges and 1 soft edge (leaf2)\n"
                 + params_line(p, trials), fontsize=FONT["annotation"] + 1)
    ax.set_xlabel("number of robots")
    _finish(ax, "completion rate (95% Wilson interval)", (-0.02, 1.02))
    ax.legend(loc="lower right")
    return fig


def fig_scenario(df, scenario, title):
    """Figs. 10-13: time consumption (top) and completion rate (bottom), exploring vs rvb."""
    plt = _plt()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.6, 7.0), sharex=True, constrained_layout=True)
    for shift, rule in ((-0.12, "exploring"), (0.12, "rvb")):
        c = _curve(df, scenario, rule)
        st = RULE_STYLE[rule]
        ok = c.successes > 0
        # shifted a little sideways so the two rules' error bars do not hide each other
        top.errorbar(c.robots[ok] + shift, c.time_mean[ok], yerr=c.time_std[ok].fillna(0), color=st["color"],
                     marker=st["marker"], ms=3.5, capsize=2, lw=1.2, label=st["label"])
        _rate_panel(bottom, c, st)
    p, trials = _params_of(df, scenario)
    p["alpha"], p["ke_base"] = 1.0, 180.0
    top.set_title(f"{title}\n{params_line(p, trials)}\nrvb: alpha={p['alpha']:g}, KeBase={p['ke_base']:g} deg; "
                  "layout leaf", fontsize=FONT["annotation"] + 1)
    _finish(top, "time consumption, steps (mean +- sd, successes)")
    _finish(bottom, "completion rate (95% Wilson interval)", (-0.02, 1.02))
    bottom.set_xlabel("number of robots")
    top.legend(loc="upper right")
    bottom.legend(loc="lower right")
    return fig


def fig14(df, robots):
    """Fig. 14: rvb's completion rate minus exploring's against alpha, per scenario."""
    from ..reproduce.claims import alpha_advantage

    plt = _plt()
    adv = alpha_advantage(df, robots)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    for s, g in adv.groupby("scenario"):
        ax.errorbar(g.alpha, g.advantage, yerr=1.96 * g.se, marker="o", ms=3.5, capsize=2,
                    color=SCENARIO_COLOR.get(s), label=s)
    ax.axhline(0, color="#555555", lw=0.8)
    ax.set_xlabel("exponent alpha of eq. 4")
    _finish(ax, "completion rate, rvb minus exploring (+-1.96 se)")
    ax.set_title(f"Fig. 14: impact of alpha on rvb's advantage ({robots} robots, KeBase=180 deg, layout leaf)",
                 fontsize=FONT["annotation"] + 1)
    ax.legend(title="scenario")
    return fig


def fig15(df, robots):
    """Fig. 15: rvb's completion rate against KeBase, per scenario."""
    from ..reproduce.claims import ke_curve

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    for s, g in ke_curve(df, robots).groupby("scenario"):
        col = SCENARIO_COLOR.get(s)
        ax.plot(g.ke_base, g.completion_rate, marker="o", ms=3.5, color=col, label=s)
        ax.fill_between(g.ke_base, g.ci_low, g.ci_high, color=col, alpha=0.12, lw=0)
    ax.set_xlabel("KeBase of eq. 4, degrees")
    _finish(ax, "rvb completion rate (95% Wilson interval)", (-0.02, 1.02))
    ax.set_title(f"Fig. 15: impact of KeBase on rvb ({robots} robots, alpha=1, layout leaf)",
                 fontsize=FONT["annotation"] + 1)
    ax.legend(title="scenario", loc="lower right")
    return fig


def _four_scenarios(df, styles: dict, curve_kw: str, title: str):
    """Four panels (s1-s4): exploring and rvb, one line style per value of
    ``curve_kw`` (``layout`` or ``variant``) as given by ``styles``."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.8), sharex=True, sharey=True, constrained_layout=True)
    for ax, s in zip(axes.flat, ("s1", "s2", "s3", "s4")):
        for value, ls in styles.items():
            for rule in ("exploring", "rvb"):
                c = _curve(df, s, rule, **{curve_kw: value})
                if len(c):
                    ax.plot(c.robots, c.completion_rate, ls=ls, marker=RULE_STYLE[rule]["marker"], ms=3,
                            color=RULE_STYLE[rule]["color"], label=f"{rule}, {value}")
        ax.set_title(s)
        _finish(ax, "completion rate" if ax in axes[:, 0] else "", (-0.02, 1.02))
    for ax in axes[1]:
        ax.set_xlabel("number of robots")
    axes[0, 0].legend(loc="lower right", fontsize=FONT["legend"] - 1)
    fig.suptitle(title, fontsize=FONT["annotation"] + 1)
    return fig


def fig_layout(df):
    """The layout study: exploring and rvb under leaf, shuffled and one fixed random order."""
    return _four_scenarios(df, LAYOUT_STYLE, "layout",
                           "Layout study: rvb vs exploring when easiness is (leaf) or is not (shuffled per "
                           "trial, one fixed random order) spatially correlated")


VARIANT_STYLE = {"default": "-", "reset_wait": "--", "rvb_on_equal": ":"}


def fig_variants(df):
    """The variant study: exploring and rvb with reset_wait or rvb_on_equal switched on."""
    return _four_scenarios(df, VARIANT_STYLE, "variant",
                           "Variant study (layout leaf): reset_wait and rvb_on_equal switched on one at a time")


def save(fig, out_dir: Path, stem: str) -> list[Path]:
    """Write ``stem.png`` (150 dpi) and ``stem.svg``; returns the paths."""
    import matplotlib.pyplot as plt

    from .._io import atomic_write_bytes
    import io

    paths = []
    for ext, kw in (("png", {"dpi": 150}), ("svg", {})):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, **kw)
        paths.append(atomic_write_bytes(Path(out_dir) / f"{stem}.{ext}", buf.getvalue()))
    plt.close(fig)
    return paths
