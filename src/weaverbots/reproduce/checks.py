"""The checks: one function per claim, each judging the rows of one context.

Each check takes the :class:`~.tables.Tables` of one context and returns a
:class:`~.grades.Verdict`: its parts' outcomes, its numbers with their
intervals, and a sentence built from them. The thresholds are the named
constants below, each with its reason; :data:`~.claims.CLAIMS` states them
beside the paper's words.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..statistics import wilson_interval
from . import stats as S
from .grades import (CONTRADICTED, INCONCLUSIVE, SUPPORTED, Verdict, direction, grade, majority,
                     untested)
from .tables import Curve, Tables, pair

#: "near-perfect" / "almost the highest rate": a best point whose 95% Wilson
#: interval reaches this rate (the paper's "near-perfect value of 100%").
NEAR_PERFECT = 0.95
#: The paper's thresholds for exploring's best rate (line 747).
ABOVE, BELOW = 0.80, 0.60
#: A curve "reaches its highest rate" at the fewest robots from which it stays
#: within this much of its own best: 0.05 is about the half-width of a 95%
#: interval at 500 trials and rate 0.8, so smaller steps are noise.
PLATEAU_TOLERANCE = 0.05
#: "strongly reduces" (Fig. 14): the rate at the smallest alpha is at least
#: this much below the rate at alpha = 1 (a tenth of the whole scale).
STRONG_DROP = 0.10
#: The paper's optimum alpha (line 830) and "about 16 robots" in s4 (line 799).
ALPHA_OPT = {"s1": 1.0, "s2": 1.0, "s3": 1.0, "s4": 1.5}
S4_ROBOTS, S4_ROBOTS_SLACK = 16, 2
#: "small sized groups" in s4 (line 777): at most this many robots.
SMALL_GROUP = 10
THREE = ("s1", "s2", "s3")
FOUR = ("s1", "s2", "s3", "s4")


def needed(t: Tables, scenario: str, rule: str):
    """:func:`~weaverbots.reproduce.stats.robots_needed` of a curve (several claims use it).

    Seeded by the curve's scenario and rule (:func:`~weaverbots.reproduce.stats.curve_seed`):
    the two curves a claim compares are bootstrapped independently. The
    reading needs no part in the seed: each reading's verdicts are judged
    on their own and never compared draw by draw."""
    def compute():
        c = t.curve(scenario, rule)
        return S.robots_needed(c.successes, c.trials, c.robots, PLATEAU_TOLERANCE, seed=S.curve_seed(scenario, rule))

    return t.cached(("needed", scenario, rule), compute)


def _r(x, d=3):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), d)


def _mean(x) -> float:
    """Mean over the values there are (NaN where a count had no successes);
    NaN, without numpy's warning, when there are none."""
    x = np.asarray(x, float)
    x = x[~np.isnan(x)]
    return float(x.mean()) if x.size else math.nan



def _rate_comparison(tables: Tables, pairs: list[tuple[str, str, str, str]], claim: str,
                     label: Callable[[tuple], str]) -> Verdict:
    """``a`` has a higher completion rate than ``b``, robot count by robot count.

    One score test per count and direction; Holm across every test of the
    claim. A part is supported when ``a`` is significantly higher at more
    counts than it is significantly lower (:func:`~.grades.majority`)."""
    merged = []
    for key in pairs:
        sa, ra, sb, rb = key
        m = pair(tables.curve(sa, ra), tables.curve(sb, rb))
        if len(m):
            merged.append((key, m))
    if not merged:
        return untested(claim, "no robot count has both curves")
    p_up = np.concatenate([S.p_larger(m.successes_a, m.trials_a, m.successes_b, m.trials_b) for _, m in merged])
    p_dn = np.concatenate([S.p_larger(m.successes_b, m.trials_b, m.successes_a, m.trials_a) for _, m in merged])
    adj_up, adj_dn = S.holm(p_up), S.holm(p_dn)
    parts, numbers, i = {}, {}, 0
    for key, m in merged:
        n = len(m)
        up, dn = adj_up[i:i + n] < S.ALPHA, adj_dn[i:i + n] < S.ALPHA
        i += n
        d, lo, hi = S.diff_ci(m.successes_a, m.trials_a, m.successes_b, m.trials_b)
        j = int(np.argmax(d))
        parts[label(key)] = majority(up, dn)
        numbers[label(key)] = {
            "robots": m.robots.astype(int).tolist(), "diff": np.round(d, 4).tolist(),
            "low": np.round(lo, 4).tolist(), "high": np.round(hi, 4).tolist(),
            "higher_at": m.robots[up].astype(int).tolist(), "lower_at": m.robots[dn].astype(int).tolist(),
            "largest": {"robots": int(m.robots[j]), "diff": _r(d[j]), "low": _r(lo[j]), "high": _r(hi[j])},
        }
    verdict = grade(parts)
    summary = "; ".join(
        f"{k}: higher at {len(v['higher_at'])}, lower at {len(v['lower_at'])} of {len(v['robots'])} robot counts, "
        f"largest difference {S.fmt_ci(v['largest']['diff'], v['largest']['low'], v['largest']['high'])} "
        f"at {v['largest']['robots']}" for k, v in numbers.items())
    return Verdict(claim, verdict, summary, parts, numbers)


# -- the checks ----------------------------------------------------------------


def _best_point(c: Curve):
    i = int(np.argmax(c.successes / c.trials))
    row = c.iloc[i]
    lo, hi = _wilson(row.successes, row.trials)
    return row, float(row.successes / row.trials), lo, hi


def _wilson(k, n):
    return wilson_interval(int(k), int(n))


def check_fig4_rate(t: Tables) -> Verdict:
    ex = t.curve("leaf2", "exploring")
    if not len(ex) or not len(t.curve("leaf2", "local")) or not len(t.curve("leaf2", "random")):
        return untested("fig4-rate", "leaf2 curves missing")
    _, best, lo, hi = _best_point(ex)
    near = SUPPORTED if hi >= NEAR_PERFECT else CONTRADICTED
    cmp = _rate_comparison(t, [("leaf2", "exploring", "leaf2", "local"), ("leaf2", "exploring", "leaf2", "random")],
                           "fig4-rate", lambda k: f"vs {k[3]}")
    parts = {"near-perfect": near, **cmp.parts}
    summary = (f"exploring's best rate {S.fmt(best, '.3f')} [{S.fmt(lo, '.3f')}, {S.fmt(hi, '.3f')}] "
               f"({'reaches' if near == SUPPORTED else 'does not reach'} {NEAR_PERFECT}); " + cmp.summary)
    return Verdict("fig4-rate", grade(parts), summary, parts,
                   {"best": {"rate": _r(best), "low": _r(lo), "high": _r(hi)}, **cmp.numbers})


def _fewer(claim: str, pairs: list[tuple[str, str, str, str]], t: Tables, label) -> Verdict:
    """``a`` reaches its highest rate with fewer robots than ``b``: bootstrap
    probability that ``a`` needs fewer, supported when at least 1 - ALPHA."""
    parts, numbers = {}, {}
    for key in pairs:
        ca, cb = t.curve(key[0], key[1]), t.curve(key[2], key[3])
        if len(ca) < 2 or len(cb) < 2:
            continue
        ea, la, ha, sa = needed(t, key[0], key[1])
        eb, lb, hb, sb = needed(t, key[2], key[3])
        p_fewer, p_more = float(np.mean(sa < sb)), float(np.mean(sa > sb))
        parts[label(key)] = (SUPPORTED if p_fewer >= 1 - S.ALPHA else
                             CONTRADICTED if p_more >= 1 - S.ALPHA else INCONCLUSIVE)
        numbers[label(key)] = {"a": [ea, la, ha], "b": [eb, lb, hb], "p_fewer": _r(p_fewer), "p_more": _r(p_more)}
    if not parts:
        return untested(claim, "curves missing")
    summary = "; ".join(f"{k}: {v['a'][0]} [{v['a'][1]}, {v['a'][2]}] vs {v['b'][0]} [{v['b'][1]}, {v['b'][2]}] "
                        f"robots (fewer in {S.fmt(v['p_fewer'], '.0%')} of bootstrap draws)"
                        for k, v in numbers.items())
    return Verdict(claim, grade(parts), summary, parts, numbers)


def check_fig4_robots(t: Tables) -> Verdict:
    return _fewer("fig4-robots", [("leaf2", "exploring", "leaf2", "local"), ("leaf2", "exploring", "leaf2", "random")],
                  t, lambda k: f"exploring vs {k[3]}")


def check_rvb_improves(t: Tables) -> Verdict:
    return _rate_comparison(t, [(s, "rvb", s, "exploring") for s in THREE], "rvb-improves", lambda k: k[0])


def check_exploring_falls(t: Tables) -> Verdict:
    c1, c3 = t.curve("s1", "exploring"), t.curve("s3", "exploring")
    if not len(c1) or not len(c3):
        return untested("exploring-falls", "s1 or s3 exploring curve missing")
    r1, b1, lo1, hi1 = _best_point(c1)
    r3, b3, lo3, hi3 = _best_point(c3)
    parts = {
        f"s1 above {ABOVE}": SUPPORTED if lo1 > ABOVE else CONTRADICTED if hi1 < ABOVE else INCONCLUSIVE,
        f"s3 below {BELOW}": SUPPORTED if hi3 < BELOW else CONTRADICTED if lo3 > BELOW else INCONCLUSIVE,
    }
    d, lo, hi = (float(x[0]) for x in S.diff_ci([r1.successes], [r1.trials], [r3.successes], [r3.trials]))
    parts["falls from s1 to s3"] = SUPPORTED if lo > 0 else CONTRADICTED if hi < 0 else INCONCLUSIVE
    summary = (f"exploring's best rate s1 {S.fmt(b1, '.3f')} [{S.fmt(lo1, '.3f')}, {S.fmt(hi1, '.3f')}], "
               f"s3 {S.fmt(b3, '.3f')} [{S.fmt(lo3, '.3f')}, {S.fmt(hi3, '.3f')}]; "
               f"fall {S.fmt_ci(d, lo, hi)}")
    return Verdict("exploring-falls", grade(parts), summary, parts,
                   {"s1": [_r(b1), _r(lo1), _r(hi1)], "s3": [_r(b3), _r(lo3), _r(hi3)], "fall": [_r(d), _r(lo), _r(hi)]})


def check_rvb_near_highest(t: Tables) -> Verdict:
    parts, numbers = {}, {}
    for s in THREE:
        c = t.curve(s, "rvb")
        if not len(c):
            continue
        _, b, lo, hi = _best_point(c)
        parts[s] = SUPPORTED if hi >= NEAR_PERFECT else CONTRADICTED
        numbers[s] = [_r(b), _r(lo), _r(hi)]
    if not parts:
        return untested("rvb-near-highest", "rvb curves missing")
    summary = "rvb's best rate " + ", ".join(f"{s} {S.fmt(v[0], '.3f')} [{S.fmt(v[1], '.3f')}, {S.fmt(v[2], '.3f')}]"
                                             for s, v in numbers.items())
    return Verdict("rvb-near-highest", grade(parts), summary + f" (near-perfect: interval reaches {NEAR_PERFECT})",
                   parts, numbers)


def check_rvb_fewer_robots(t: Tables) -> Verdict:
    return _fewer("rvb-fewer-robots", [(s, "rvb", s, "exploring") for s in THREE], t, lambda k: k[0])


def _time_tests(m: Curve):
    """RMST and successes-only mean of ``a`` and ``b`` at each merged robot count."""
    ma, sa = S.rmst(m.successes_a, m.trials_a, m.time_mean_a, m.time_std_a, m.time_limit_a)
    mb, sb = S.rmst(m.successes_b, m.trials_b, m.time_mean_b, m.time_std_b, m.time_limit_b)
    return ma, sa, mb, sb


def check_rvb_smaller_spread(t: Tables) -> Verdict:
    tests, keys = [], []
    for s in THREE:
        m = pair(t.curve(s, "rvb"), t.curve(s, "exploring"))
        m = m[(m.successes_a >= 10) & (m.successes_b >= 10)]
        if len(m):
            keys.append((s, m))
    if not keys:
        return untested("rvb-smaller-spread", "no robot count with >= 10 successes for both rules")
    p_sm = np.concatenate([S.p_var_smaller(m.time_std_a, m.successes_a, m.time_std_b, m.successes_b) for _, m in keys])
    p_lg = np.concatenate([S.p_var_smaller(m.time_std_b, m.successes_b, m.time_std_a, m.successes_a) for _, m in keys])
    a_sm, a_lg = S.holm(p_sm), S.holm(p_lg)
    parts, numbers, i = {}, {}, 0
    for s, m in keys:
        n = len(m)
        sm, lg = a_sm[i:i + n] < S.ALPHA, a_lg[i:i + n] < S.ALPHA
        i += n
        parts[s] = majority(sm, lg)
        numbers[s] = {"robots": m.robots.astype(int).tolist(), "sd_rvb": np.round(m.time_std_a, 1).tolist(),
                      "sd_exploring": np.round(m.time_std_b, 1).tolist(), "smaller_at": int(sm.sum()),
                      "larger_at": int(lg.sum()), "mean_sd": [_r(_mean(m.time_std_a), 1), _r(_mean(m.time_std_b), 1)]}
    summary = "; ".join(f"{s}: sd of time (successes) rvb {S.fmt(v['mean_sd'][0])} vs exploring "
                        f"{S.fmt(v['mean_sd'][1])} on average, "
                        f"smaller at {v['smaller_at']}, larger at {v['larger_at']} of {len(v['robots'])} counts"
                        for s, v in numbers.items())
    return Verdict("rvb-smaller-spread", grade(parts), summary, parts, numbers)


def check_rvb_less_time(t: Tables) -> Verdict:
    keys = []
    for s in THREE:
        rv, ex = t.curve(s, "rvb"), t.curve(s, "exploring")
        if len(rv) < 2 or not len(ex):
            continue
        start = needed(t, s, "rvb")[0]
        m = pair(rv[rv.robots >= start], ex)
        if len(m):
            keys.append((s, start, m))
    if not keys:
        return untested("rvb-less-time", "curves missing")
    res = [(_time_tests(m)) for _, _, m in keys]
    p_less = np.concatenate([S.p_mean_smaller(ma, sa, mb, sb) for ma, sa, mb, sb in res])
    p_more = np.concatenate([S.p_mean_smaller(mb, sb, ma, sa) for ma, sa, mb, sb in res])
    a_less, a_more = S.holm(p_less), S.holm(p_more)
    parts, numbers, i = {}, {}, 0
    for (s, start, m), (ma, sa, mb, sb) in zip(keys, res):
        n = len(m)
        less, more = a_less[i:i + n] < S.ALPHA, a_more[i:i + n] < S.ALPHA
        i += n
        w = S.p_welch_smaller(m.time_mean_a, m.time_std_a, m.successes_a, m.time_mean_b, m.time_std_b, m.successes_b)
        parts[s] = majority(less, more)
        numbers[s] = {"from_robots": int(start), "robots": m.robots.astype(int).tolist(),
                      "rmst_rvb": np.round(ma, 1).tolist(), "rmst_exploring": np.round(mb, 1).tolist(),
                      "mean_rvb": np.round(m.time_mean_a, 1).tolist(), "mean_exploring": np.round(m.time_mean_b, 1).tolist(),
                      "less_at": int(less.sum()), "more_at": int(more.sum()),
                      "successes_only_less_at": int((S.holm(w) < S.ALPHA).sum())}
    summary = "; ".join(
        f"{s} (from {v['from_robots']} robots): restricted mean time rvb {S.fmt(_mean(v['rmst_rvb']), '.0f')} vs "
        f"exploring {S.fmt(_mean(v['rmst_exploring']), '.0f')} steps, less at {v['less_at']}, more at {v['more_at']} "
        f"of {len(v['robots'])} counts (successes only: {S.fmt(_mean(v['mean_rvb']), '.0f')} vs "
        f"{S.fmt(_mean(v['mean_exploring']), '.0f')}, "
        f"less at {v['successes_only_less_at']})" for s, v in numbers.items())
    return Verdict("rvb-less-time", grade(parts), summary, parts, numbers)


def check_s4_rate(t: Tables) -> Verdict:
    return _rate_comparison(t, [("s4", "rvb", "s4", "exploring")], "s4-rate", lambda k: "s4")


def check_s4_more_time(t: Tables) -> Verdict:
    m = pair(t.curve("s4", "rvb"), t.curve("s4", "exploring"))
    if not len(m):
        return untested("s4-more-time", "s4 curves missing")
    ma, sa, mb, sb = _time_tests(m)
    d, se = ma - mb, np.sqrt(sa ** 2 + sb ** 2)
    small = m.robots <= SMALL_GROUP
    parts, numbers = {}, {}

    def mean_diff(sel):
        k = int(sel.sum())
        return (float(d[sel].mean()), float(math.sqrt((se[sel] ** 2).sum()) / k)) if k else (math.nan, math.nan)

    avg, avg_se = mean_diff(np.ones_like(small))
    parts["on average"] = direction(S.p_mean_smaller(0, 0, avg, avg_se)[0], S.p_mean_smaller(avg, avg_se, 0, 0)[0])
    numbers["average"] = [_r(avg, 1), _r(avg - S.Z * avg_se, 1), _r(avg + S.Z * avg_se, 1)]
    if small.any() and (~small).any():
        ds, ses = mean_diff(small)
        dl, sel_ = mean_diff(~small)
        e, e_se = ds - dl, math.sqrt(ses ** 2 + sel_ ** 2)
        parts["especially small groups"] = direction(S.p_mean_smaller(0, 0, e, e_se)[0], S.p_mean_smaller(e, e_se, 0, 0)[0])
        numbers["small_minus_large"] = [_r(e, 1), _r(e - S.Z * e_se, 1), _r(e + S.Z * e_se, 1)]
    numbers["successes_only_average"] = _r(_mean(m.time_mean_a - m.time_mean_b), 1)
    summary = (f"restricted mean time, rvb minus exploring, averaged over {len(m)} counts: "
               f"{S.fmt_ci(*numbers['average'], digits=1)} steps")
    if "small_minus_large" in numbers:
        summary += (f"; at <= {SMALL_GROUP} robots minus above: {S.fmt_ci(*numbers['small_minus_large'], digits=1)}")
    summary += f"; successes only: {S.fmt(numbers['successes_only_average'], '+.1f')} steps on average"
    return Verdict("s4-more-time", grade(parts), summary, parts, numbers)


def check_s4_more_robots(t: Tables) -> Verdict:
    c4 = t.curve("s4", "rvb")
    if len(c4) < 2:
        return untested("s4-more-robots", "s4 rvb curve missing")
    e4, l4, h4, s4 = needed(t, "s4", "rvb")
    parts, numbers = {}, {"s4": [e4, l4, h4]}
    for s in THREE:
        c = t.curve(s, "rvb")
        if len(c) < 2:
            continue
        e, lo, hi, sm = needed(t, s, "rvb")
        numbers[s] = [e, lo, hi]
        p_more, p_fewer = float(np.mean(s4 > sm)), float(np.mean(s4 < sm))
        parts[f"more than {s}"] = (SUPPORTED if p_more >= 1 - S.ALPHA else
                                   CONTRADICTED if p_fewer >= 1 - S.ALPHA else INCONCLUSIVE)
    about = l4 - S4_ROBOTS_SLACK <= S4_ROBOTS <= h4 + S4_ROBOTS_SLACK
    parts[f"about {S4_ROBOTS}"] = SUPPORTED if about else CONTRADICTED
    summary = "robots rvb needs for its highest rate: " + ", ".join(
        f"{s} {v[0]} [{v[1]}, {v[2]}]" for s, v in numbers.items())
    return Verdict("s4-more-robots", grade(parts), summary, parts, numbers)


def _alpha_at(rv: Curve, a: float):
    sel = rv[np.isclose(rv.alpha, a)]
    return sel.iloc[0] if len(sel) else None


def check_alpha_small(t: Tables) -> Verdict:
    pieces = []
    for s in FOUR:
        rv, _ = t.alpha(s)
        one, low = _alpha_at(rv, 1.0), rv[rv.alpha < 1.0]
        if one is not None and len(low):
            pieces.append((s, one, low.iloc[0]))
    if not pieces:
        return untested("alpha-small", "Fig. 14 rows missing")
    p = S.p_larger([o.successes for _, o, _ in pieces], [o.trials for _, o, _ in pieces],
                   [lo.successes for _, _, lo in pieces], [lo.trials for _, _, lo in pieces])
    adj = S.holm(p)
    parts, numbers = {}, {}
    for (s, one, low), pa in zip(pieces, adj):
        d, lo, hi = (float(x[0]) for x in S.diff_ci([one.successes], [one.trials], [low.successes], [low.trials]))
        parts[s] = SUPPORTED if pa < S.ALPHA and d >= STRONG_DROP else CONTRADICTED if hi < STRONG_DROP else INCONCLUSIVE
        numbers[s] = {"alpha": float(low.alpha), "drop": [_r(d), _r(lo), _r(hi)], "p_holm": _r(pa, 4)}
    summary = "rate at alpha 1 minus at the smallest alpha: " + ", ".join(
        f"{s} (alpha {v['alpha']:g}) {S.fmt_ci(*v['drop'])}" for s, v in numbers.items())
    return Verdict("alpha-small", grade(parts), summary + f" (strong: >= {STRONG_DROP} and significant)", parts, numbers)


def check_alpha_large(t: Tables) -> Verdict:
    pieces = []
    for s in FOUR:
        rv, _ = t.alpha(s)
        opt, top = _alpha_at(rv, ALPHA_OPT[s]), rv[rv.alpha > ALPHA_OPT[s]]
        if opt is not None and len(top):
            pieces.append((s, opt, top.iloc[-1]))
    if not pieces:
        return untested("alpha-large", "Fig. 14 rows missing")
    p = S.p_larger([o.successes for _, o, _ in pieces], [o.trials for _, o, _ in pieces],
                   [x.successes for _, _, x in pieces], [x.trials for _, _, x in pieces])
    p_rev = S.p_larger([x.successes for _, _, x in pieces], [x.trials for _, _, x in pieces],
                       [o.successes for _, o, _ in pieces], [o.trials for _, o, _ in pieces])
    adj, adj_rev = S.holm(p), S.holm(p_rev)
    parts, numbers = {}, {}
    for (s, opt, top), pa, pr in zip(pieces, adj, adj_rev):
        d, lo, hi = (float(x[0]) for x in S.diff_ci([opt.successes], [opt.trials], [top.successes], [top.trials]))
        parts[s] = direction(pa, pr)
        numbers[s] = {"alpha": [float(opt.alpha), float(top.alpha)], "drop": [_r(d), _r(lo), _r(hi)]}
    summary = "rate at the paper's optimum alpha minus at the largest: " + ", ".join(
        f"{s} ({v['alpha'][0]:g} vs {v['alpha'][1]:g}) {S.fmt_ci(*v['drop'])}" for s, v in numbers.items())
    return Verdict("alpha-large", grade(parts), summary, parts, numbers)


def _near_set(g: Curve, col: str) -> list[float]:
    keep = S.near_best(g.successes, g.trials)
    return [float(x) for x in getattr(g, col)[keep]]


def check_alpha_optimum(t: Tables) -> Verdict:
    parts, numbers = {}, {}
    for s in FOUR:
        rv, _ = t.alpha(s)
        if len(rv) < 2:
            continue
        near = _near_set(rv, "alpha")
        best = float(rv.alpha[int(np.argmax(rv.successes / rv.trials))])
        parts[s] = SUPPORTED if any(np.isclose(near, ALPHA_OPT[s])) else CONTRADICTED
        numbers[s] = {"best": best, "near_best": near, "paper": ALPHA_OPT[s]}
    if not parts:
        return untested("alpha-optimum", "Fig. 14 rows missing")
    summary = "alphas not significantly worse than the best (Holm): " + "; ".join(
        f"{s} {', '.join(f'{x:g}' for x in v['near_best'])} (paper {v['paper']:g})" for s, v in numbers.items())
    return Verdict("alpha-optimum", grade(parts), summary, parts, numbers)


def _ke_sets(t: Tables, scenarios) -> dict:
    out = {}
    for s in scenarios:
        g = t.ke(s)
        if len(g) >= 2:
            rates = g.successes / g.trials
            out[s] = {"best": float(g.ke_base[int(np.argmax(rates))]), "near_best": _near_set(g, "ke_base"),
                      "all": [float(x) for x in g.ke_base]}
    return out


def _compare_sets(a: dict, b: dict, larger: bool) -> str:
    """``a``'s optimal KeBase range lies above (``larger``) or below ``b``'s."""
    if larger:
        if min(a["near_best"]) > max(b["near_best"]):
            return SUPPORTED
        if max(a["near_best"]) < min(b["near_best"]):
            return CONTRADICTED
    else:
        if max(a["near_best"]) < min(b["near_best"]):
            return SUPPORTED
        if min(a["near_best"]) > max(b["near_best"]):
            return CONTRADICTED
    return INCONCLUSIVE


def _sets_text(sets: dict) -> str:
    return "; ".join(f"{s} best {v['best']:g}, range {min(v['near_best']):g}-{max(v['near_best']):g}"
                     for s, v in sets.items())


def _ke_check(claim: str, t: Tables, subject: str, others: tuple, larger: bool) -> Verdict:
    sets = _ke_sets(t, (subject, *others))
    if subject not in sets or not any(o in sets for o in others):
        return untested(claim, "Fig. 15 rows missing")
    parts = {f"vs {o}": _compare_sets(sets[subject], sets[o], larger) for o in others if o in sets}
    return Verdict(claim, grade(parts), "KeBase not significantly worse than the best (Holm): " + _sets_text(sets),
                   parts, sets)


def check_ke_s3(t: Tables) -> Verdict:
    return _ke_check("ke-s3", t, "s3", ("s1", "s2"), larger=True)


def check_ke_s4(t: Tables) -> Verdict:
    return _ke_check("ke-s4", t, "s4", ("s1", "s2"), larger=False)


def check_ke_s1_s2(t: Tables) -> Verdict:
    sets = _ke_sets(t, ("s1", "s2"))
    if len(sets) < 2:
        return untested("ke-s1-s2", "Fig. 15 rows missing")
    a, b = (set(sets[s]["near_best"]) for s in ("s1", "s2"))
    parts = {"similar (ranges overlap)": SUPPORTED if a & b else CONTRADICTED}
    for s in ("s1", "s2"):
        parts[f"{s} distinguished"] = SUPPORTED if len(sets[s]["near_best"]) < len(sets[s]["all"]) else CONTRADICTED
    return Verdict("ke-s1-s2", grade(parts), _sets_text(sets) + f"; shared near-best values: "
                   + (", ".join(f"{x:g}" for x in sorted(a & b)) or "none"), parts, sets)


def check_ke_ratio(t: Tables) -> Verdict:
    sets = _ke_sets(t, FOUR)
    if "s3" not in sets or len(sets) < 2:
        return untested("ke-ratio", "Fig. 15 rows missing")
    parts = {f"s3 vs {o}": SUPPORTED if not set(sets["s3"]["near_best"]) & set(sets[o]["near_best"]) else CONTRADICTED
             for o in ("s1", "s2", "s4") if o in sets}
    return Verdict("ke-ratio", grade(parts), "disjoint optimal ranges (18:1 vs 8:1): " + _sets_text(sets), parts, sets)

