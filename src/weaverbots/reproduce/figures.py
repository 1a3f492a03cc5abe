"""The reproduction's figures: drawn into its folder, each only when its inputs changed."""

from __future__ import annotations

import json

from .. import __version__
from .._io import write_text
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


def _key(*parts) -> str:
    """A digest of a figure's inputs: the same inputs draw the same figure."""
    import hashlib

    h = hashlib.sha256(__version__.encode())
    for p in parts:
        h.update(b"\x00")
        h.update(p.to_csv(index=False).encode() if hasattr(p, "to_csv") else repr(p).encode())
    return h.hexdigest()


_FIG_COLS = ["part", "scenario", "rule", "robots", "alpha", "ke_base", "successes", "trials", "time_mean",
             "time_std", "time_limit"]


def draw_figures(result, plan) -> dict:
    """Draw every figure into ``result.out``; returns figure id -> paths.

    A figure whose inputs are those it was last drawn from (``figures.json``
    keeps a digest of each) and whose files are there is not drawn again:
    drawing is most of a rerun's time."""
    from ..plotting import figures as F

    out, long = result.out, result.long
    index_path = out / "figures.json"
    try:
        done = json.loads(index_path.read_text()) if index_path.is_file() else {}
    except (OSError, ValueError):
        done = {}
    made, keys = {}, {}

    def draw(fid, key, build):
        stem = FIGURES[fid][0]
        paths = [out / f"{stem}.{ext}" for ext in extensions(plan)]
        keys[stem] = key
        if done.get(stem) == key and all(p.is_file() for p in paths):
            made[fid] = paths
        else:
            fig = build()
            made[fid] = F.save(fig, out, stem, vector=plan.vector)

    from .stats import diff_ci, rmst

    leaf = long[long.context == "leaf"]
    leaf = leaf.assign(rmst=rmst(leaf.successes, leaf.trials, leaf.time_mean, leaf.time_std, leaf.time_limit)[0])
    ids = [c.id for c in CLAIMS]
    kinds = {c.key: c.kind for c in result.contexts}
    cols = [k for r in READINGS for k in result.verdicts if k == r or (kinds[k] == "seed" and k.startswith(r + "/"))]
    cols += [k for k in result.verdicts if kinds[k] == "ensemble"]
    grid = [[result.verdicts[k][i].verdict for k in cols] for i in range(len(ids))]
    draw("readings", _key("readings", ids, cols, grid), lambda: F.fig_heatmap(
        ids, cols, grid, "Claims x readings: leaf and shuffled at each root seed (full grid), each fixed random "
        "order (coarse grid)"))
    adv = rvb_advantage(long, plan.coarse.robots)
    draw("orders", _key("orders", adv, plan.coarse.robots), lambda: F.fig_orders(adv, plan.coarse.robots))
    scols = [k for k in result.verdicts if kinds[k] in ("baseline", "sensitivity")]
    sgrid = [[result.verdicts[k][i].verdict for k in scols] for i in range(len(ids))]
    labels = ["defaults" if k == "leaf/coarse" else _short(k) for k in scols]
    draw("sensitivity", _key("sensitivity", ids, labels, sgrid), lambda: F.fig_heatmap(
        ids, labels, sgrid, "Sensitivity (leaf, coarse grid): each reconstructed parameter moved alone",
        highlight=0))
    data = leaf[_FIG_COLS]
    params = json.dumps(leaf.params.iloc[0], sort_keys=True) if len(leaf) else ""
    draw("fig4", _key("fig4", data[data.scenario == "leaf2"], params), lambda: F.fig4(leaf))
    for fid, s in (("fig10", "s1"), ("fig11", "s2"), ("fig12", "s3"), ("fig13", "s4")):
        title = f"{FIGURES[fid][1].split(':')[0]}: {load_scenario(s).title} ({s})"
        draw(fid, _key(fid, data[data.scenario == s], params, title),
             lambda s=s, title=title: F.fig_scenario(leaf, s, title))
    alpha_rows = leaf[leaf.part == "alpha"]
    tail = f"{int(alpha_rows.robots.iloc[0]) if len(alpha_rows) else '?'} robots, KeBase=180 deg, layout leaf"
    # the intervals (statsmodels) are computed only when the figure is drawn
    draw("fig14", _key("fig14", data[data.part == "alpha"], tail),
         lambda: F.fig14(_alpha_advantage(leaf, diff_ci), tail))
    draw("fig15", _key("fig15", data[data.part == "ke"], params), lambda: F.fig15(leaf))
    write_text(index_path, json.dumps(keys, indent=1), "out")
    return made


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
