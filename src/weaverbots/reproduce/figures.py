"""The reproduction's figures: drawn into its folder, each only when its inputs changed."""

from __future__ import annotations

from ..scenarios import load_scenario
from .claims import CLAIMS
from .readings import rvb_advantage
from .study import READINGS

FIGURES = {
    "readings": ("claims_by_reading", "Every claim under leaf and shuffled at each root seed, and under each fixed "
                 "random order"),
    "orders": ("rvb_advantage_orders", "rvb's advantage under each fixed random order, leaf and shuffled"),
    "sensitivity": ("sensitivity", "Verdicts as each reconstructed parameter moves"),
    "fig4": ("fig04_leaf2", "Fig. 4: leaf2 (14 hard, 1 soft), random vs local vs exploring"),
    "fig10": ("fig10_s1", "Fig. 10: scenario 1, 3 levels, 8:1"),
    "fig11": ("fig11_s2", "Fig. 11: scenario 2, 4 levels, 8:1"),
    "fig12": ("fig12_s3", "Fig. 12: scenario 3, 7 levels, 18:1"),
    "fig13": ("fig13_s4", "Fig. 13: scenario 4, many best objects"),
    "fig14": ("fig14_alpha", "Fig. 14: rvb's advantage against alpha"),
    "fig15": ("fig15_ke_base", "Fig. 15: rvb's completion rate against KeBase"),
}
def extensions(plan) -> tuple[str, ...]:
    """The file types a plan draws its figures in."""
    return ("png", "svg") if plan.vector else ("png",)


def _short(key: str) -> str:
    return key.removeprefix("set:")


#: Columns the figures drawn from the numbers read.
_FIG_COLS = ["part", "scenario", "rule", "robots", "alpha", "ke_base", "successes", "trials", "time_mean",
             "time_std", "time_limit", "params"]


def start_figures(out, long, plan):
    """Start drawing the figures drawn from the numbers alone (Figs. 4, 10-15 and
    the orders) into ``out``, in worker processes beside the claims; returns the
    :class:`~weaverbots.plotting.drawing.FigureDrawer` for :func:`finish_figures`.

    A figure whose data and drawing code are those it was last drawn from
    (``figures.json`` keeps a key of each) and whose files are there is not
    drawn again: drawing is most of a rerun's time."""
    from ..plotting.drawing import FigureDrawer

    drawer = FigureDrawer(out, vector=plan.vector)
    try:
        drawer.submit(_number_figures(long, plan))
    except BaseException:
        drawer.close()
        raise
    return drawer


def finish_figures(drawer, result, plan) -> dict:
    """Add the claims' verdict grids, wait for every figure; figure id -> paths."""
    drawer.submit(_verdict_figures(result, plan))
    made = drawer.wait()
    return {fid: made[stem] for fid, (stem, _) in FIGURES.items()}


def _number_figures(long, plan) -> list:
    """The figures of :func:`start_figures`, each with only the rows it draws."""
    from ..plotting.drawing import FigureJob
    from .stats import diff_ci, rmst

    leaf = long[long.context == "leaf"]
    leaf = leaf.assign(rmst=rmst(leaf.successes, leaf.trials, leaf.time_mean, leaf.time_std, leaf.time_limit)[0])
    data = leaf[_FIG_COLS + ["rmst"]]
    jobs = [FigureJob(FIGURES["orders"][0], "fig_orders", (rvb_advantage(long, plan.coarse.robots),
                                                           plan.coarse.robots)),
            FigureJob(FIGURES["fig4"][0], "fig4", (data[data.scenario == "leaf2"],))]
    for fid, s in (("fig10", "s1"), ("fig11", "s2"), ("fig12", "s3"), ("fig13", "s4")):
        title = f"{FIGURES[fid][1].split(':')[0]}: {load_scenario(s).title} ({s})"
        jobs.append(FigureJob(FIGURES[fid][0], "fig_scenario", (data[data.scenario == s], s, title)))
    alpha = leaf[leaf.part == "alpha"]
    tail = f"{int(alpha.robots.iloc[0]) if len(alpha) else '?'} robots, KeBase=180 deg, layout leaf"
    # the intervals (statsmodels) are computed only when the figure is drawn
    jobs.append(FigureJob(FIGURES["fig14"][0], "fig14", lambda: (_alpha_advantage(alpha, diff_ci), tail),
                          data=(alpha[_FIG_COLS], tail)))
    jobs.append(FigureJob(FIGURES["fig15"][0], "fig15", (data[data.part == "ke"],)))
    return jobs


def _verdict_figures(result, plan) -> list:
    """The claims x readings and sensitivity grids (they need the verdicts)."""
    from ..plotting.drawing import FigureJob

    ids = [c.id for c in CLAIMS]
    kinds = {c.key: c.kind for c in result.contexts}
    cols = [k for r in READINGS for k in result.verdicts if k == r or (kinds[k] == "seed" and k.startswith(r + "/"))]
    cols += [k for k in result.verdicts if kinds[k] == "ensemble"]
    grid = [[result.verdicts[k][i].verdict for k in cols] for i in range(len(ids))]
    scols = [k for k in result.verdicts if kinds[k] in ("baseline", "sensitivity")]
    sgrid = [[result.verdicts[k][i].verdict for k in scols] for i in range(len(ids))]
    labels = ["defaults" if k == "leaf/coarse" else _short(k) for k in scols]
    return [
        FigureJob(FIGURES["readings"][0], "fig_heatmap", (ids, cols, grid, "Claims x readings: leaf and shuffled "
                                                          "at each root seed (full grid), each fixed random order "
                                                          "(coarse grid)")),
        FigureJob(FIGURES["sensitivity"][0], "fig_heatmap", (ids, labels, sgrid, "Sensitivity (leaf, coarse grid): "
                                                             "each reconstructed parameter moved alone"),
                  {"highlight": 0}),
    ]


def _alpha_advantage(leaf, diff_ci):
    """Fig. 14's data: rvb's rate minus exploring's at each alpha, with 95% Newcomb intervals."""
    import pandas as pd

    rows = []
    for s in ("s1", "s2", "s3", "s4"):
        a = leaf[(leaf.part == "alpha") & (leaf.scenario == s)]
        rv, ex = a[a.rule == "rvb"].sort_values("alpha").drop_duplicates("alpha"), a[a.rule == "exploring"]
        if not len(rv) or not len(ex):
            continue
        e = ex.iloc[0]
        d, lo, hi = diff_ci(rv.successes, rv.trials, [e.successes] * len(rv), [e.trials] * len(rv))
        rows += [dict(scenario=s, alpha=x, diff=y, low=l, high=h) for x, y, l, h in zip(rv.alpha, d, lo, hi)]
    return pd.DataFrame(rows, columns=["scenario", "alpha", "diff", "low", "high"])


# -- blocks --------------------------------------------------------------------
