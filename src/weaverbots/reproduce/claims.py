"""The paper's claims (MODEL.md section 8), each checked against measured numbers.

Each check is a function of the study's results table (one row per point with
``scenario, rule, robots, layout_label, alpha, ke_base, completion_rate,
ci_low, ci_high, time_mean, time_std, successes, trials``) and returns a
:class:`Verdict`. The thresholds that turn numbers into words are written
here, once, so a reader can disagree with them precisely.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd

from .study import PAPER_SCENARIOS

HOLDS, PARTLY, FAILS = "holds", "partly holds", "does not hold"

#: A completion rate at least this high is "near-perfect" / "near the highest".
NEAR_PERFECT = 0.95
#: A curve has "reached" its highest rate at the fewest robots from which it
#: stays within this much of its own best.
PLATEAU_TOLERANCE = 0.05
#: Two optima are "about" the same when within this much completion rate.
OPTIMUM_TOLERANCE = 0.03


@dataclass
class Verdict:
    """One claim, what was measured, and the verdict."""

    claim: str  #: short id, e.g. "fig4"
    figure: str  #: the paper's figure(s)
    statement: str  #: the paper's claim, in MODEL.md's words
    measured: str  #: the figures measured here, in words
    verdict: str  #: holds, partly holds, does not hold
    explanation: str
    evidence: dict = field(default_factory=dict)


# -- selecting curves ----------------------------------------------------------


def _variant_is(df: pd.DataFrame, variant: str = "default"):
    """Rows of the given variant; a table without the column holds only ``default``."""
    if "variant_label" in df:
        return df.variant_label == variant
    return np.full(len(df), variant == "default")


def curve(df: pd.DataFrame, scenario: str, rule: str, layout: str = "leaf",
          alpha: float = 1.0, ke_base: float = 180.0, variant: str = "default") -> pd.DataFrame:
    """The rows of one curve against robots, sorted by robots, defaults elsewhere."""
    var = _variant_is(df, variant)
    sel = df[(df.scenario == scenario) & (df.rule == rule) & (df.layout_label == layout)
             & np.isclose(df.alpha, alpha) & np.isclose(df.ke_base, ke_base) & var]
    return sel.sort_values("robots").drop_duplicates("robots")


def best_rate(c: pd.DataFrame) -> float:
    return float(c.completion_rate.max()) if len(c) else math.nan


def robots_to_reach(c: pd.DataFrame, tol: float = PLATEAU_TOLERANCE) -> int | None:
    """Fewest robots from which the rate stays within ``tol`` of the curve's best."""
    if not len(c):
        return None
    best = c.completion_rate.max()
    ok = (c.completion_rate >= best - tol).to_numpy()
    robots = c.robots.to_numpy()
    for i in range(len(ok)):
        if ok[i:].all():
            return int(robots[i])
    return int(robots[-1])


def _paired(a: pd.DataFrame, b: pd.DataFrame, col: str, min_successes: int = 10):
    m = a.merge(b, on="robots", suffixes=("_a", "_b"))
    m = m[(m.successes_a >= min_successes) & (m.successes_b >= min_successes)]
    return m[f"{col}_a"].to_numpy(float), m[f"{col}_b"].to_numpy(float), m.robots.to_numpy()


def _grade(n_ok: int, n: int) -> str:
    return HOLDS if n and n_ok == n else PARTLY if n_ok else FAILS


def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return f"{x:.2f}" if isinstance(x, float) else str(x)


# -- the claims ----------------------------------------------------------------


def fig4(df: pd.DataFrame) -> Verdict:
    ex, lo, ra = (curve(df, "leaf2", r) for r in ("exploring", "local", "random"))
    b = {k: best_rate(c) for k, c in (("exploring", ex), ("local", lo), ("random", ra))}
    m = ex.merge(lo, on="robots", suffixes=("", "_local")).merge(ra, on="robots", suffixes=("", "_random"))
    wins = int(((m.completion_rate >= m.completion_rate_local) & (m.completion_rate >= m.completion_rate_random)).sum())
    near = b["exploring"] >= NEAR_PERFECT
    beats = len(m) > 0 and wins >= 0.75 * len(m) and b["exploring"] > max(b["local"], b["random"])
    verdict = HOLDS if near and beats else PARTLY if near or beats else FAILS
    return Verdict(
        "fig4", "Fig. 4",
        "In leaf2, exploring reaches a near-perfect completion rate and beats local and random.",
        f"best rates: exploring {_fmt(b['exploring'])}, local {_fmt(b['local'])}, random {_fmt(b['random'])}; "
        f"exploring at least as good as both at {wins} of {len(m)} robot counts",
        verdict,
        ("exploring is near-perfect and ahead" if verdict == HOLDS else
         f"near-perfect (>= {NEAR_PERFECT}): {'yes' if near else 'no'}; ahead at >= 75% of robot counts: {'yes' if beats else 'no'}"),
        {"best": b, "wins": wins, "points": len(m)},
    )


def exploring_falls(df: pd.DataFrame) -> Verdict:
    b = {s: best_rate(curve(df, s, "exploring")) for s in ("s1", "s2", "s3")}
    above, below = b["s1"] > 0.8, b["s3"] < 0.6
    falls = b["s1"] > b["s3"]
    verdict = HOLDS if above and below else PARTLY if falls else FAILS
    return Verdict(
        "exploring-falls", "Figs. 10-12",
        "exploring's best completion rate falls from above 80% (3 levels, s1) to below 60% (7 levels, s3).",
        f"exploring's best rate: s1 {_fmt(b['s1'])}, s2 {_fmt(b['s2'])}, s3 {_fmt(b['s3'])}",
        verdict,
        ("falls across both thresholds" if verdict == HOLDS else
         f"it falls ({_fmt(b['s1'])} -> {_fmt(b['s3'])}) but s1 above 0.8: {'yes' if above else 'no'}, "
         f"s3 below 0.6: {'yes' if below else 'no'}" if falls else "it does not fall from s1 to s3"),
        {"best": b},
    )


def rvb_near_highest(df: pd.DataFrame) -> Verdict:
    b = {s: best_rate(curve(df, s, "rvb")) for s in ("s1", "s2", "s3")}
    n_ok = sum(v >= NEAR_PERFECT for v in b.values())
    return Verdict(
        "rvb-near-highest", "Figs. 10-12",
        "rvb stays near the highest completion rate in all three scenarios.",
        f"rvb's best rate: s1 {_fmt(b['s1'])}, s2 {_fmt(b['s2'])}, s3 {_fmt(b['s3'])}",
        _grade(n_ok, 3),
        f"{n_ok} of 3 scenarios reach at least {NEAR_PERFECT}",
        {"best": b},
    )


def rvb_fewer_robots(df: pd.DataFrame) -> Verdict:
    reach = {s: (robots_to_reach(curve(df, s, "rvb")), robots_to_reach(curve(df, s, "exploring")))
             for s in ("s1", "s2", "s3")}
    n_ok = sum(r is not None and e is not None and r < e for r, e in reach.values())
    return Verdict(
        "rvb-fewer-robots", "Figs. 10-12",
        "rvb reaches its highest rate with fewer robots than exploring "
        "(paper: rvb 12, 10, 10 robots; exploring 15-18).",
        "robots to reach the plateau (rvb vs exploring): "
        + ", ".join(f"{s} {r} vs {e}" for s, (r, e) in reach.items()),
        _grade(n_ok, 3),
        f"fewer in {n_ok} of 3 scenarios (plateau: the fewest robots from which the rate stays "
        f"within {PLATEAU_TOLERANCE} of the curve's best)",
        {"reach": reach},
    )


def rvb_smaller_spread(df: pd.DataFrame) -> Verdict:
    res = {}
    for s in ("s1", "s2", "s3"):
        a, b, _ = _paired(curve(df, s, "rvb"), curve(df, s, "exploring"), "time_std")
        res[s] = (float(np.mean(a)) if a.size else math.nan, float(np.mean(b)) if b.size else math.nan)
    n_ok = sum(r < e for r, e in res.values())
    return Verdict(
        "rvb-smaller-spread", "Figs. 10-12",
        "rvb's results have a smaller spread than exploring's.",
        "mean standard deviation of time consumption (rvb vs exploring): "
        + ", ".join(f"{s} {_fmt(r)} vs {_fmt(e)}" for s, (r, e) in res.items()),
        _grade(n_ok, 3),
        f"smaller in {n_ok} of 3 scenarios (averaged over robot counts where both have >= 10 successes; "
        "the paper's 'standard' is read as the standard deviation of time consumption)",
        {"time_std": res},
    )


def rvb_less_time(df: pd.DataFrame) -> Verdict:
    res = {}
    for s in ("s1", "s2", "s3"):
        rv = curve(df, s, "rvb")
        start = robots_to_reach(rv) or 0
        a, b, _ = _paired(rv[rv.robots >= start], curve(df, s, "exploring"), "time_mean")
        res[s] = (float(np.mean(a)) if a.size else math.nan, float(np.mean(b)) if b.size else math.nan, start)
    n_ok = sum(r < e for r, e, _ in res.values())
    return Verdict(
        "rvb-less-time", "Figs. 10-12",
        "rvb slightly reduces the time to complete, especially with enough robots for its highest rate.",
        "mean time consumption from rvb's plateau on (rvb vs exploring): "
        + ", ".join(f"{s} (>= {st} robots) {_fmt(r)} vs {_fmt(e)}" for s, (r, e, st) in res.items()),
        _grade(n_ok, 3),
        f"less time in {n_ok} of 3 scenarios",
        {"time_mean": res},
    )


def s4_rate(df: pd.DataFrame) -> Verdict:
    rv, ex = curve(df, "s4", "rvb"), curve(df, "s4", "exploring")
    m = rv.merge(ex, on="robots", suffixes=("_r", "_e"))
    diff = float((m.completion_rate_r - m.completion_rate_e).mean()) if len(m) else math.nan
    better = best_rate(rv) > best_rate(ex) and diff > 0
    return Verdict(
        "s4-rate", "Fig. 13",
        "With many best objects (s4), rvb still improves the completion rate.",
        f"best rate rvb {_fmt(best_rate(rv))} vs exploring {_fmt(best_rate(ex))}; "
        f"mean difference over robot counts {diff:+.3f}",
        HOLDS if better else PARTLY if best_rate(rv) >= best_rate(ex) or diff > 0 else FAILS,
        "rvb ahead on the best rate and on average" if better else "rvb not clearly ahead",
        {"mean_diff": diff},
    )


def s4_more_time(df: pd.DataFrame) -> Verdict:
    a, b, robots = _paired(curve(df, "s4", "rvb"), curve(df, "s4", "exploring"), "time_mean")
    more = int((a > b).sum())
    small = robots <= 10
    more_small = int((a[small] > b[small]).sum())
    # "longer time on average ..., especially with small sized groups": slower on
    # average over robot counts, and at (nearly) every small-group count.
    on_average = bool(a.size) and a.mean() > b.mean()
    especially_small = small.any() and more_small >= 0.75 * small.sum()
    verdict = HOLDS if on_average and especially_small else PARTLY if on_average or more_small else FAILS
    return Verdict(
        "s4-more-time", "Fig. 13",
        "In s4 rvb needs more time on average, especially with small groups.",
        f"rvb slower at {more} of {a.size} robot counts ({more_small} of {int(small.sum())} with <= 10 robots); "
        f"mean {_fmt(float(a.mean()) if a.size else math.nan)} vs {_fmt(float(b.mean()) if b.size else math.nan)} steps",
        verdict,
        "slower on average, and with (nearly) every small group" if verdict == HOLDS else
        f"slower on average: {'yes' if on_average else 'no'}; with >= 75% of small groups: "
        f"{'yes' if especially_small else 'no'}",
        {"slower": more, "points": int(a.size)},
    )


def s4_more_robots(df: pd.DataFrame) -> Verdict:
    reach = {s: robots_to_reach(curve(df, s, "rvb")) for s in PAPER_SCENARIOS}
    others = [reach[s] for s in ("s1", "s2", "s3") if reach[s] is not None]
    r4 = reach["s4"]
    verdict = FAILS
    if r4 is not None and others:
        verdict = HOLDS if r4 >= 14 and r4 > max(others) else PARTLY if r4 > min(others) else FAILS
    return Verdict(
        "s4-more-robots", "Fig. 13",
        "In s4 rvb needs more robots (about 16) for a stable high rate.",
        "robots for rvb's plateau: " + ", ".join(f"{s} {_fmt(v)}" for s, v in reach.items()),
        verdict,
        "s4 needs the most robots, about 16" if verdict == HOLDS else
        f"s4 needs {_fmt(r4)} robots; the paper says about 16 and more than s1-s3",
        {"reach": reach},
    )




def alpha_advantage(df: pd.DataFrame, robots: int) -> pd.DataFrame:
    """Fig. 14's data: rvb's rate minus exploring's against alpha, per scenario."""
    rows = []
    for s in PAPER_SCENARIOS:
        base = (df.scenario == s) & (df.layout_label == "leaf") & (df.robots == robots) & _variant_is(df)
        ex = df[base & (df.rule == "exploring") & np.isclose(df.alpha, 1.0) & np.isclose(df.ke_base, 180.0)]
        rv = df[base & (df.rule == "rvb") & np.isclose(df.ke_base, 180.0)]
        if not len(ex):
            continue
        e = ex.iloc[0]
        for _, r in rv.sort_values("alpha").iterrows():
            se = math.sqrt(r.completion_rate * (1 - r.completion_rate) / r.trials
                           + e.completion_rate * (1 - e.completion_rate) / e.trials)
            rows.append({"scenario": s, "alpha": r.alpha, "advantage": r.completion_rate - e.completion_rate,
                         "se": se, "rvb_rate": r.completion_rate, "exploring_rate": e.completion_rate})
    return pd.DataFrame(rows)


def _optimum(xs: np.ndarray, ys: np.ndarray, tol: float = OPTIMUM_TOLERANCE):
    """The argmax and the set of x whose y is within ``tol`` of the max."""
    i = int(np.argmax(ys))
    return float(xs[i]), [float(x) for x, y in zip(xs, ys) if y >= ys[i] - tol]


def alpha_small_hurts(df: pd.DataFrame, robots: int) -> Verdict:
    adv = alpha_advantage(df, robots)
    res = {}
    for s, g in adv.groupby("scenario"):
        lo = g[g.alpha < 1.0]
        one = g[np.isclose(g.alpha, 1.0)]
        if len(lo) and len(one):
            res[s] = (float(lo.advantage.min()), float(one.advantage.iloc[0]))
    strong = {s: a1 - lo >= 0.1 for s, (lo, a1) in res.items()}
    n_ok = sum(strong.values())
    return Verdict(
        "alpha-small", "Fig. 14",
        "alpha < 1 strongly reduces rvb's advantage over exploring.",
        f"advantage at {robots} robots, lowest alpha < 1 vs alpha = 1: "
        + ", ".join(f"{s} {lo:+.2f} vs {a1:+.2f}" for s, (lo, a1) in res.items()),
        _grade(n_ok, len(res)),
        f"reduced by at least 0.10 in {n_ok} of {len(res)} scenarios",
        {"advantage": res},
    )


def alpha_optimum(df: pd.DataFrame, robots: int) -> Verdict:
    adv = alpha_advantage(df, robots)
    res, ok = {}, {}
    for s, g in adv.groupby("scenario"):
        best, near = _optimum(g.alpha.to_numpy(), g.advantage.to_numpy())
        res[s] = (best, near)
        want = 1.5 if s == "s4" else 1.0
        ok[s] = any(abs(x - want) < 1e-9 for x in near)
    n_ok = sum(ok.values())
    return Verdict(
        "alpha-optimum", "Fig. 14",
        "The optimum alpha is about 1 (about 1.5 in s4).",
        f"best alpha at {robots} robots (alphas within {OPTIMUM_TOLERANCE} of the best): "
        + ", ".join(f"{s} {b:g} ({', '.join(f'{x:g}' for x in n)})" for s, (b, n) in res.items()),
        _grade(n_ok, len(res)),
        f"the paper's optimum is among the near-best alphas in {n_ok} of {len(res)} scenarios",
        {"optimum": res},
    )


def ke_curve(df: pd.DataFrame, robots: int) -> pd.DataFrame:
    """Fig. 15's data: rvb's rate against KeBase, per scenario."""
    sel = df[(df.rule == "rvb") & (df.layout_label == "leaf") & (df.robots == robots)
             & np.isclose(df.alpha, 1.0) & df.scenario.isin(PAPER_SCENARIOS) & _variant_is(df)]
    return sel.sort_values(["scenario", "ke_base"])


def _ke_optima(df: pd.DataFrame, robots: int) -> dict:
    out = {}
    for s, g in ke_curve(df, robots).groupby("scenario"):
        best, near = _optimum(g.ke_base.to_numpy(), g.completion_rate.to_numpy())
        out[s] = (best, float(np.mean(near)), near)
    return out


def ke_larger_s3(df: pd.DataFrame, robots: int) -> Verdict:
    o = _ke_optima(df, robots)
    if not all(s in o for s in ("s1", "s2", "s3")):
        return Verdict("ke-s3", "Fig. 15", "", "missing data", FAILS, "missing data")
    c = {s: o[s][1] for s in o}
    n_ok = sum(c["s3"] > c[s] for s in ("s1", "s2"))
    return Verdict(
        "ke-s3", "Fig. 15",
        "The best KeBase is larger for the 18:1 scenario (s3) than for the 8:1 ones (s1, s2).",
        f"best KeBase at {robots} robots (centre of the near-best range): "
        + ", ".join(f"{s} {o[s][0]:g} ({c[s]:.0f})" for s in o),
        _grade(n_ok, 2),
        f"s3's near-best range lies above {n_ok} of the 2 others' (centres compared)",
        {"optimum": {s: (o[s][0], o[s][1]) for s in o}},
    )


def ke_smaller_s4(df: pd.DataFrame, robots: int) -> Verdict:
    o = _ke_optima(df, robots)
    if not all(s in o for s in ("s1", "s2", "s4")):
        return Verdict("ke-s4", "Fig. 15", "", "missing data", FAILS, "missing data")
    c = {s: o[s][1] for s in o}
    n_ok = sum(c["s4"] < c[s] for s in ("s1", "s2"))
    return Verdict(
        "ke-s4", "Fig. 15",
        "The best KeBase is a little smaller for s4 than for s1 and s2.",
        "centre of the near-best KeBase range: " + ", ".join(f"{s} {c[s]:.0f}" for s in ("s1", "s2", "s4")),
        _grade(n_ok, 2),
        f"s4's is smaller than {n_ok} of the 2",
        {"centre": c},
    )


def layout_dependence(df: pd.DataFrame) -> Verdict:
    res = {}
    for s in PAPER_SCENARIOS:
        res[s] = {}
        for lay in ("leaf", "shuffled", "fixed-random"):
            rv, ex = curve(df, s, "rvb", lay), curve(df, s, "exploring", lay)
            m = rv.merge(ex, on="robots", suffixes=("_r", "_e"))
            res[s][lay] = float((m.completion_rate_r - m.completion_rate_e).mean()) if len(m) else math.nan
    leaf = [res[s]["leaf"] for s in res]
    shuf = [res[s]["shuffled"] for s in res]
    holds = np.nanmean(leaf) > 0.1 and np.nanmean(shuf) < np.nanmean(leaf) / 2
    return Verdict(
        "layout", "reconstruction finding (MODEL.md 8)",
        "rvb's local exploration helps only where easiness is spatially correlated along the edge: "
        "an advantage under the leaf layout, little or none when the order is shuffled.",
        "mean advantage of rvb over exploring across robot counts (leaf / shuffled / fixed random order): "
        + "; ".join(f"{s} {res[s]['leaf']:+.2f} / {res[s]['shuffled']:+.2f} / {res[s]['fixed-random']:+.2f}"
                    for s in res),
        HOLDS if holds else PARTLY if np.nanmean(shuf) < np.nanmean(leaf) else FAILS,
        "the advantage depends on the layout" if holds else "the advantage does not shrink as expected",
        {"advantage": res},
    )


def all_verdicts(df: pd.DataFrame, sensitivity_robots: int) -> list[Verdict]:
    """Every claim of MODEL.md section 8, in the paper's order, plus the layout finding."""
    return [
        fig4(df), exploring_falls(df), rvb_near_highest(df), rvb_fewer_robots(df),
        rvb_smaller_spread(df), rvb_less_time(df), s4_rate(df), s4_more_time(df),
        s4_more_robots(df), alpha_small_hurts(df, sensitivity_robots),
        alpha_optimum(df, sensitivity_robots), ke_larger_s3(df, sensitivity_robots),
        ke_smaller_s4(df, sensitivity_robots), layout_dependence(df),
    ]


@dataclass
class Finding:
    """Something measured beyond the paper's claims (no verdict: nothing was claimed)."""

    title: str
    measured: str
    explanation: str
    evidence: dict = field(default_factory=dict)


def _mean_rate(c: pd.DataFrame) -> float:
    return float(c.completion_rate.mean()) if len(c) else math.nan


def findings(df: pd.DataFrame, alt_robots: int | None = None) -> list[Finding]:
    """The variant study, the paper's own reading of the layout, and (with
    ``alt_robots``) Figs. 14-15's verdicts at another robot count."""
    out = []
    if alt_robots is not None and (df.robots == alt_robots).any():
        checks = [alpha_small_hurts(df, alt_robots), alpha_optimum(df, alt_robots),
                  ke_larger_s3(df, alt_robots), ke_smaller_s4(df, alt_robots)]
        out.append(Finding(
            f"Figs. 14-15 at {alt_robots} robots",
            "; ".join(f"{v.statement} -> {v.verdict} ({v.measured})" for v in checks),
            "The paper does not say at how many robots it measured Figs. 14-15; the same checks at "
            f"{alt_robots} robots show how far the verdicts depend on that choice.",
            {v.claim: v.verdict for v in checks},
        ))
    if "variant_label" in df and (df.variant_label != "default").any():
        res = {}
        for s in PAPER_SCENARIOS:
            res[s] = {
                "rvb": _mean_rate(curve(df, s, "rvb")),
                "rvb reset_wait": _mean_rate(curve(df, s, "rvb", variant="reset_wait")),
                "rvb rvb_on_equal": _mean_rate(curve(df, s, "rvb", variant="rvb_on_equal")),
                "exploring": _mean_rate(curve(df, s, "exploring")),
                "exploring reset_wait": _mean_rate(curve(df, s, "exploring", variant="reset_wait")),
            }
        out.append(Finding(
            "The model's variants (MODEL.md sections 3 and 5)",
            "mean completion rate over the robot counts of the variant study: "
            + "; ".join(f"{s}: " + ", ".join(f"{k} {v:.2f}" for k, v in r.items()) for s, r in res.items()),
            "reset_wait keeps robots at an object as long as others keep joining it; rvb_on_equal makes "
            "rvb explore around the best even when all lifted values are equal (the reading of the "
            "paper's Fig. 13 discussion, 'if all currently working robots are located at the best "
            "objects, Rv = 1, the next robot will explore widely').",
            {"mean_rate": res},
        ))
    res = {}
    for s in PAPER_SCENARIOS:
        rv, ex = curve(df, s, "rvb", "fixed-random"), curve(df, s, "exploring", "fixed-random")
        res[s] = (best_rate(rv), best_rate(ex))
    if any(not math.isnan(v[0]) for v in res.values()):
        out.append(Finding(
            "The paper's own layout: 'the orders ... were randomly chosen'",
            "best completion rate with one fixed random order per scenario (rvb vs exploring): "
            + ", ".join(f"{s} {_fmt(r)} vs {_fmt(e)}" for s, (r, e) in res.items()),
            "Read literally, section 4.2 places the objects in a random order. Under that reading this "
            "reconstruction does not reproduce rvb's advantage: it appears only when easiness rises "
            "smoothly toward a single tip (the leaf layout, MODEL.md's default).",
            {"best": res},
        ))
    return out
