"""The checks: one function per claim, each judging the rows of one context.

Each check takes the :class:`~.tables.Tables` of one context and returns a
:class:`~.grades.Verdict`: its parts' outcomes and the test behind each, its
numbers with their intervals, and a sentence built from them. The
thresholds are the named constants below, each with its reason;
:data:`~.claims.CLAIMS` states them beside the paper's words.

Every part also gets the one-sided p-value of its claimed direction (for
the false-discovery correction across claims, :func:`~.grades.with_q`): a
part decided by an interval reaching a threshold gets the exact binomial
test of the threshold, a part made of one test per robot count the
Bonferroni combination of its tests (:func:`~.stats.any_of`), a bootstrap
comparison its bootstrap probability.
"""

from __future__ import annotations

import math

import numpy as np

from ..statistics import wilson_interval
from . import bootstrap as B
from . import stats as S
from .grades import (CONTRADICTED, INCONCLUSIVE, NOT_TESTABLE, SUPPORTED, Parts, Verdict, direction, majority,
                     untested, verdict)
from .tables import Curve, Tables, pair

#: "near-perfect" / "almost the highest rate": a best point whose 95% Wilson
#: interval reaches this rate (the paper's "near-perfect value of 100%").
NEAR_PERFECT = 0.95
#: The paper's thresholds for exploring's best rate (line 747).
ABOVE, BELOW = 0.80, 0.60
#: A curve "reaches" a rate at the fewest robots from which it is within this
#: much of it: 0.05 is about the half-width of a 95% interval at 500 trials
#: and rate 0.8, so smaller steps are noise.
PLATEAU_TOLERANCE = 0.05
#: "strongly reduces" (Fig. 14): the rate at the smallest alpha is
#: significantly more than this below the rate at alpha = 1 (a tenth of the scale).
STRONG_DROP = 0.10
#: The paper's optimum alpha (line 830) and "about 16 robots" in s4 (line 799).
ALPHA_OPT = {"s1": 1.0, "s2": 1.0, "s3": 1.0, "s4": 1.5}
S4_ROBOTS, S4_ROBOTS_SLACK = 16, 2
#: "small sized groups" in s4 (line 777): at most this many robots.
SMALL_GROUP = 10
#: KeBase's allowed maximum (``Params``: degrees in (0, 180]): an optimal range
#: that reaches it may go on beyond what the model can be asked.
KE_BASE_MAX = 180.0
THREE = ("s1", "s2", "s3")
FOUR = ("s1", "s2", "s3", "s4")


def _r(x, d=3):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), d)


def _mean(x) -> float:
    """Mean over the values there are (NaN where a count had no successes);
    NaN, without numpy's warning, when there are none."""
    x = np.asarray(x, float)
    x = x[~np.isnan(x)]
    return float(x.mean()) if x.size else math.nan


def _rates(c: Curve) -> np.ndarray:
    return c.successes / c.trials


def _law(t: Tables, part: str, scenario: str, rule: str) -> B.Law:
    """The bootstrap law of one curve of the context (:class:`~.bootstrap.Law`), made once."""
    c = t.curve(scenario, rule) if part == "curve" else t.ke(scenario)
    return t.cached(("law", part, scenario, rule), lambda: B.Law(c.successes, c.trials))


def _best_point(c: Curve):
    i = int(np.argmax(_rates(c)))
    row = c.iloc[i]
    lo, hi = wilson_interval(int(row.successes), int(row.trials))
    return row, float(row.successes / row.trials), lo, hi


# -- completion rates ----------------------------------------------------------


def _rate_comparison(t: Tables, pairs: list[tuple[str, str, str, str]], label, parts: Parts) -> tuple[dict, str]:
    """``a`` has a higher completion rate than ``b``, robot count by robot count.

    One score test per count and direction; Holm across every test of the
    claim. A part is supported when ``a`` is significantly higher at more
    counts than it is significantly lower (:func:`~.grades.majority`).
    Returns the numbers and the sentence; the parts go into ``parts``."""
    merged = []
    for key in pairs:
        sa, ra, sb, rb = key
        m = pair(t.curve(sa, ra), t.curve(sb, rb))
        if len(m):
            merged.append((key, m))
    if not merged:
        return {}, ""
    p_up = np.concatenate([S.p_larger(m.successes_a, m.trials_a, m.successes_b, m.trials_b) for _, m in merged])
    p_dn = np.concatenate([S.p_larger(m.successes_b, m.trials_b, m.successes_a, m.trials_a) for _, m in merged])
    adj_up, adj_dn = S.holm(p_up), S.holm(p_dn)
    d_all, lo_all, hi_all = S.diff_ci(*(np.concatenate([getattr(m, c) for _, m in merged])
                                        for c in ("successes_a", "trials_a", "successes_b", "trials_b")))
    numbers, i = {}, 0
    for key, m in merged:
        n = len(m)
        up, dn = adj_up[i:i + n] < S.ALPHA, adj_dn[i:i + n] < S.ALPHA
        d, lo, hi = d_all[i:i + n], lo_all[i:i + n], hi_all[i:i + n]
        j = int(np.argmax(d))
        parts.add(label(key), majority(up, dn), S.any_of(p_up[i:i + n]),
                  "score test per robot count (any count, Bonferroni)")
        i += n
        numbers[label(key)] = {
            "robots": m.robots.astype(int).tolist(), "diff": np.round(d, 4).tolist(),
            "low": np.round(lo, 4).tolist(), "high": np.round(hi, 4).tolist(),
            "higher_at": m.robots[up].astype(int).tolist(), "lower_at": m.robots[dn].astype(int).tolist(),
            "largest": {"robots": int(m.robots[j]), "diff": _r(d[j]), "low": _r(lo[j]), "high": _r(hi[j])},
        }
    summary = "; ".join(
        f"{k}: higher at {len(v['higher_at'])}, lower at {len(v['lower_at'])} of {len(v['robots'])} robot counts, "
        f"largest difference {S.fmt_ci(v['largest']['diff'], v['largest']['low'], v['largest']['high'])} "
        f"at {v['largest']['robots']}" for k, v in numbers.items())
    return numbers, summary


def _rate_claim(t: Tables, claim: str, pairs, label) -> Verdict:
    parts = Parts()
    numbers, summary = _rate_comparison(t, pairs, label, parts)
    if not parts:
        return untested(claim, "no robot count has both curves")
    return verdict(claim, parts, summary, numbers)


def _near_perfect(parts: Parts, name: str, c: Curve) -> list:
    """The best point's rate reaches NEAR_PERFECT within its 95% Wilson interval
    (supported by absence of evidence against it; contradicted when the whole
    interval lies below)."""
    row, rate, lo, hi = _best_point(c)
    out = SUPPORTED if hi >= NEAR_PERFECT else CONTRADICTED
    parts.add(name, out, S.p_rate_above(row.successes, row.trials, NEAR_PERFECT)[0],
              "exact binomial test of the best rate above NEAR_PERFECT", absence=out == SUPPORTED)
    return [_r(rate), _r(lo), _r(hi)]


def check_fig4_rate(t: Tables) -> Verdict:
    ex = t.curve("leaf2", "exploring")
    if not len(ex) or not len(t.curve("leaf2", "local")) or not len(t.curve("leaf2", "random")):
        return untested("fig4-rate", "leaf2 curves missing")
    parts = Parts()
    best = _near_perfect(parts, "near-perfect", ex)
    numbers, text = _rate_comparison(t, [("leaf2", "exploring", "leaf2", "local"),
                                         ("leaf2", "exploring", "leaf2", "random")], lambda k: f"vs {k[3]}", parts)
    reach = "reaches" if parts.outcomes["near-perfect"] == SUPPORTED else "does not reach"
    summary = (f"exploring's best rate {S.fmt(best[0], '.3f')} [{S.fmt(best[1], '.3f')}, {S.fmt(best[2], '.3f')}] "
               f"({reach} {NEAR_PERFECT}); " + text)
    return verdict("fig4-rate", parts, summary, {"best": dict(zip(("rate", "low", "high"), best)), **numbers})


def check_rvb_improves(t: Tables) -> Verdict:
    return _rate_claim(t, "rvb-improves", [(s, "rvb", s, "exploring") for s in THREE], lambda k: k[0])


def check_s4_rate(t: Tables) -> Verdict:
    return _rate_claim(t, "s4-rate", [("s4", "rvb", "s4", "exploring")], lambda k: "s4")


def check_exploring_falls(t: Tables) -> Verdict:
    c1, c3 = t.curve("s1", "exploring"), t.curve("s3", "exploring")
    if not len(c1) or not len(c3):
        return untested("exploring-falls", "s1 or s3 exploring curve missing")
    r1, b1, lo1, hi1 = _best_point(c1)
    r3, b3, lo3, hi3 = _best_point(c3)
    parts = Parts()
    parts.add(f"s1 above {ABOVE}", SUPPORTED if lo1 > ABOVE else CONTRADICTED if hi1 < ABOVE else INCONCLUSIVE,
              S.p_rate_above(r1.successes, r1.trials, ABOVE)[0], "exact binomial test of s1's best rate above ABOVE")
    parts.add(f"s3 below {BELOW}", SUPPORTED if hi3 < BELOW else CONTRADICTED if lo3 > BELOW else INCONCLUSIVE,
              S.p_rate_below(r3.successes, r3.trials, BELOW)[0], "exact binomial test of s3's best rate below BELOW")
    d, lo, hi = (float(x[0]) for x in S.diff_ci([r1.successes], [r1.trials], [r3.successes], [r3.trials]))
    parts.add("falls from s1 to s3", SUPPORTED if lo > 0 else CONTRADICTED if hi < 0 else INCONCLUSIVE,
              S.p_larger(r1.successes, r1.trials, r3.successes, r3.trials)[0], "score test of s1's best above s3's")
    summary = (f"exploring's best rate s1 {S.fmt(b1, '.3f')} [{S.fmt(lo1, '.3f')}, {S.fmt(hi1, '.3f')}], "
               f"s3 {S.fmt(b3, '.3f')} [{S.fmt(lo3, '.3f')}, {S.fmt(hi3, '.3f')}]; "
               f"fall {S.fmt_ci(d, lo, hi)}")
    return verdict("exploring-falls", parts, summary,
                   {"s1": [_r(b1), _r(lo1), _r(hi1)], "s3": [_r(b3), _r(lo3), _r(hi3)], "fall": [_r(d), _r(lo), _r(hi)]})


def check_rvb_near_highest(t: Tables) -> Verdict:
    parts, numbers = Parts(), {}
    for s in THREE:
        c = t.curve(s, "rvb")
        if len(c):
            numbers[s] = _near_perfect(parts, s, c)
    if not parts:
        return untested("rvb-near-highest", "rvb curves missing")
    summary = "rvb's best rate " + ", ".join(f"{s} {S.fmt(v[0], '.3f')} [{S.fmt(v[1], '.3f')}, {S.fmt(v[2], '.3f')}]"
                                             for s, v in numbers.items())
    return verdict("rvb-near-highest", parts, summary + f" (near-perfect: interval reaches {NEAR_PERFECT})",
                   numbers)


# -- robots needed ---------------------------------------------------------------


def _first_at(c: Curve, level: float) -> int:
    """The fewest robots from which the curve is within PLATEAU_TOLERANCE of ``level``."""
    return int(c.robots[int(np.argmax(_rates(c) >= level - PLATEAU_TOLERANCE - B.EPS))])


def _fewer_robots(t: Tables, parts: Parts, numbers: dict, name: str, a: tuple, b: tuple, fewer: bool) -> None:
    """``a`` (scenario, rule) needs fewer robots (``fewer``; else more) than ``b``
    to reach a level both reach: the smaller of the two curves' best rates,
    within PLATEAU_TOLERANCE.

    Decided on the exact parametric bootstrap of the two curves
    (:func:`~.bootstrap.common_level_law`, the level redrawn with them):
    supported when ``a`` needs fewer (more) in at least 1 - ALPHA of it,
    contradicted when the reverse. Not testable when the curve with the lower
    best never rises more than PLATEAU_TOLERANCE above its rate at the fewest
    robots measured: it has no level it needs robots to reach (a rule flat at
    a few per cent reaches its "maximum" at the first count)."""
    ca, cb = t.curve(*a), t.curve(*b)
    if len(ca) < 2 or len(cb) < 2:
        return
    level = float(min(_rates(ca).max(), _rates(cb).max()))
    for who, c in ((a, ca), (b, cb)):
        rates = _rates(c)
        if rates.max() <= level and rates[0] >= rates.max() - PLATEAU_TOLERANCE - B.EPS:
            note = (f"not testable: {who[1]} in {who[0]} is within {PLATEAU_TOLERANCE} of its best rate "
                    f"({rates.max():.3f}) from the fewest robots measured ({int(c.robots[0])}), so there is no "
                    "level both reach that it needs robots to reach")
            parts.add(name, NOT_TESTABLE, None, "robots needed at a common level", note=note)
            numbers[name] = {"level": _r(level), "flat": f"{who[1]} in {who[0]}"}
            return
    joint = B.common_level_law(_law(t, "curve", *a), _law(t, "curve", *b), PLATEAU_TOLERANCE)
    ra, rb = ca.robots[:, None], cb.robots[None, :]
    p_fewer, p_more = float(joint[ra < rb].sum()), float(joint[ra > rb].sum())
    p_yes, p_no = (p_fewer, p_more) if fewer else (p_more, p_fewer)
    parts.add(name, SUPPORTED if p_yes >= 1 - S.ALPHA else CONTRADICTED if p_no >= 1 - S.ALPHA else INCONCLUSIVE,
              1.0 - p_yes, "parametric bootstrap of the robots needed at a common level (exact)", mc_error=0.0)
    numbers[name] = {"level": _r(level), "a": [_first_at(ca, level), *_interval(joint.sum(axis=1), ca.robots)],
                     "b": [_first_at(cb, level), *_interval(joint.sum(axis=0), cb.robots)],
                     "p_fewer": _r(p_fewer, 4), "p_more": _r(p_more, 4)}


def _interval(probs, robots) -> list[int]:
    return [int(x) for x in B.interval(probs, robots)]


def _robots_text(numbers: dict, a_name, b_name, word: str) -> str:
    out = []
    for k, v in numbers.items():
        if "a" not in v:
            continue
        p = v["p_fewer"] if word == "fewer" else v["p_more"]
        out.append(f"{k}: {a_name(k)} {v['a'][0]} [{v['a'][1]}, {v['a'][2]}] vs {b_name(k)} {v['b'][0]} "
                   f"[{v['b'][1]}, {v['b'][2]}] robots to come within {PLATEAU_TOLERANCE} of {v['level']:.3f} "
                   f"({word} with probability {S.fmt(p, '.3f')} under the bootstrap)")
    return "; ".join(out)


def _fewer_claim(t: Tables, claim: str, pairs: list[tuple[str, str, str, str]], label) -> Verdict:
    parts, numbers = Parts(), {}
    for key in pairs:
        _fewer_robots(t, parts, numbers, label(key), key[:2], key[2:], fewer=True)
    if not parts:
        return untested(claim, "curves missing")
    text = _robots_text(numbers, lambda k: "exploring" if claim == "fig4-robots" else "rvb",
                        lambda k: k.split()[-1] if claim == "fig4-robots" else "exploring", "fewer")
    # each rule at its own best, the numbers the paper quotes (line 752), for comparison
    own = {f"{r} in {s}": int(B.plateau(_rates(c), c.robots, PLATEAU_TOLERANCE)[0])
           for s, r in dict.fromkeys((k[i], k[i + 1]) for k in pairs for i in (0, 2)) if len(c := t.curve(s, r)) >= 2}
    numbers["own_best"] = own
    text = (text or "no robot comparison was testable") + "; robots each needs for its own best rate: " + ", ".join(
        f"{k} {v}" for k, v in own.items())
    return verdict(claim, parts, text, numbers)


def check_fig4_robots(t: Tables) -> Verdict:
    return _fewer_claim(t, "fig4-robots", [("leaf2", "exploring", "leaf2", "local"),
                                           ("leaf2", "exploring", "leaf2", "random")], lambda k: f"exploring vs {k[3]}")


def check_rvb_fewer_robots(t: Tables) -> Verdict:
    return _fewer_claim(t, "rvb-fewer-robots", [(s, "rvb", s, "exploring") for s in THREE], lambda k: k[0])


def check_s4_more_robots(t: Tables) -> Verdict:
    c4 = t.curve("s4", "rvb")
    if len(c4) < 2:
        return untested("s4-more-robots", "s4 rvb curve missing")
    parts, numbers = Parts(), {}
    for s in THREE:
        _fewer_robots(t, parts, numbers, f"more than {s}", ("s4", "rvb"), (s, "rvb"), fewer=False)
    law = B.plateau_law(_law(t, "curve", "s4", "rvb"), PLATEAU_TOLERANCE)
    est = int(B.plateau(_rates(c4), c4.robots, PLATEAU_TOLERANCE)[0])
    lo, hi = _interval(law, c4.robots)
    about = lo - S4_ROBOTS_SLACK <= S4_ROBOTS <= hi + S4_ROBOTS_SLACK
    near = float(law[np.abs(c4.robots - S4_ROBOTS) <= S4_ROBOTS_SLACK].sum())
    parts.add(f"about {S4_ROBOTS}", SUPPORTED if about else CONTRADICTED, 1.0 - near,
              "parametric bootstrap of the robots s4 needs for its highest rate (exact): within the slack",
              absence=about, mc_error=0.0)
    numbers["s4"] = [est, lo, hi]
    summary = (f"robots rvb needs for its highest rate in s4: {est} [{lo}, {hi}]; "
               + _robots_text(numbers, lambda k: "s4", lambda k: k.split()[-1], "more"))
    return verdict("s4-more-robots", parts, summary, numbers)


# -- time ------------------------------------------------------------------------


def _time_parts(m: Curve):
    """Per merged robot count: the successes-only difference of means (the
    paper's measure) with its variance and Satterthwaite term, and the
    restricted means' difference with its variance."""
    va = m.time_std_a ** 2 / m.successes_a
    vb = m.time_std_b ** 2 / m.successes_b
    with np.errstate(all="ignore"):
        dfp = va ** 2 / (m.successes_a - 1) + vb ** 2 / (m.successes_b - 1)
    ma, sa = S.rmst(m.successes_a, m.trials_a, m.time_mean_a, m.time_std_a, m.time_limit_a)
    mb, sb = S.rmst(m.successes_b, m.trials_b, m.time_mean_b, m.time_std_b, m.time_limit_b)
    return (m.time_mean_a - m.time_mean_b, va + vb, dfp), (ma - mb, sa ** 2 + sb ** 2, np.zeros(len(m)))


def _disagreement(primary: dict, robust: dict) -> str:
    """The sentence that says where the paper's measure and the restricted mean disagree."""
    diff = [k for k in primary if k in robust and primary[k] != robust[k]]
    if not diff:
        return ""
    return ("; the paper's measure (successes only) and the restricted mean disagree on "
            + ", ".join(f"'{k}' ({primary[k]} on successes, {robust[k]} on the restricted mean)" for k in diff))


def check_rvb_smaller_spread(t: Tables) -> Verdict:
    keys = []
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
    parts, numbers, i = Parts(), {}, 0
    for s, m in keys:
        n = len(m)
        sm, lg = a_sm[i:i + n] < S.ALPHA, a_lg[i:i + n] < S.ALPHA
        parts.add(s, majority(sm, lg), S.any_of(p_sm[i:i + n]), "F test per robot count (any count, Bonferroni)")
        i += n
        numbers[s] = {"robots": m.robots.astype(int).tolist(), "sd_rvb": np.round(m.time_std_a, 1).tolist(),
                      "sd_exploring": np.round(m.time_std_b, 1).tolist(), "smaller_at": int(sm.sum()),
                      "larger_at": int(lg.sum()), "mean_sd": [_r(_mean(m.time_std_a), 1), _r(_mean(m.time_std_b), 1)]}
    summary = "; ".join(f"{s}: sd of time (successes) rvb {S.fmt(v['mean_sd'][0])} vs exploring "
                        f"{S.fmt(v['mean_sd'][1])} on average, "
                        f"smaller at {v['smaller_at']}, larger at {v['larger_at']} of {len(v['robots'])} counts"
                        for s, v in numbers.items())
    return verdict("rvb-smaller-spread", parts, summary, numbers)


def check_rvb_less_time(t: Tables) -> Verdict:
    keys = []
    for s in THREE:
        rv, ex = t.curve(s, "rvb"), t.curve(s, "exploring")
        if len(rv) < 2 or not len(ex):
            continue
        start = int(B.plateau(_rates(rv), rv.robots, PLATEAU_TOLERANCE)[0])
        m = pair(rv[rv.robots >= start], ex)
        if len(m):
            keys.append((s, start, m))
    if not keys:
        return untested("rvb-less-time", "curves missing")
    # the paper's measure: mean over successes, one-sided Welch per count
    w_less = np.concatenate([S.p_welch_smaller(m.time_mean_a, m.time_std_a, m.successes_a,
                                               m.time_mean_b, m.time_std_b, m.successes_b) for _, _, m in keys])
    w_more = np.concatenate([S.p_welch_smaller(m.time_mean_b, m.time_std_b, m.successes_b,
                                               m.time_mean_a, m.time_std_a, m.successes_a) for _, _, m in keys])
    # beside it, the restricted mean (failures at the limit): one-sided z per count
    res = [(S.rmst(m.successes_a, m.trials_a, m.time_mean_a, m.time_std_a, m.time_limit_a),
            S.rmst(m.successes_b, m.trials_b, m.time_mean_b, m.time_std_b, m.time_limit_b)) for _, _, m in keys]
    r_less = np.concatenate([S.p_mean_smaller(*a, *b) for a, b in res])
    r_more = np.concatenate([S.p_mean_smaller(*b, *a) for a, b in res])
    adj = [S.holm(x) < S.ALPHA for x in (w_less, w_more, r_less, r_more)]
    parts, numbers, robust, i = Parts(), {}, {}, 0
    for (s, start, m), ((ma, _), (mb, _)) in zip(keys, res):
        sl = slice(i, i + len(m))
        less, more, rless, rmore = (x[sl] for x in adj)
        parts.add(s, majority(less, more), S.any_of(w_less[sl]),
                  "one-sided Welch t test of the means over successes per robot count (any count, Bonferroni)")
        robust[s] = majority(rless, rmore)
        i += len(m)
        numbers[s] = {"from_robots": start, "robots": m.robots.astype(int).tolist(),
                      "mean_rvb": np.round(m.time_mean_a, 1).tolist(),
                      "mean_exploring": np.round(m.time_mean_b, 1).tolist(),
                      "less_at": int(less.sum()), "more_at": int(more.sum()),
                      "rmst_rvb": np.round(ma, 1).tolist(), "rmst_exploring": np.round(mb, 1).tolist(),
                      "restricted_less_at": int(rless.sum()), "restricted_more_at": int(rmore.sum()),
                      "restricted": robust[s]}
    summary = "; ".join(
        f"{s} (from {v['from_robots']} robots): mean time over successes rvb {S.fmt(_mean(v['mean_rvb']), '.0f')} "
        f"vs exploring {S.fmt(_mean(v['mean_exploring']), '.0f')} steps, less at {v['less_at']}, more at "
        f"{v['more_at']} of {len(v['robots'])} counts (restricted mean, failures at the limit: "
        f"{S.fmt(_mean(v['rmst_rvb']), '.0f')} vs {S.fmt(_mean(v['rmst_exploring']), '.0f')}, less at "
        f"{v['restricted_less_at']}, more at {v['restricted_more_at']})" for s, v in numbers.items())
    return verdict("rvb-less-time", parts, summary + _disagreement(parts.outcomes, robust), numbers)


def check_s4_more_time(t: Tables) -> Verdict:
    m = pair(t.curve("s4", "rvb"), t.curve("s4", "exploring"))
    if not len(m):
        return untested("s4-more-time", "s4 curves missing")
    m = m[(m.successes_a >= 2) & (m.successes_b >= 2)]  # a mean and a spread over successes on both sides
    if not len(m):
        return untested("s4-more-time", "no robot count with two successes for both rules")
    paper, restricted = _time_parts(m)
    small = m.robots <= SMALL_GROUP
    contrasts = {"on average": np.full(len(m), 1.0 / len(m))}
    if small.any() and (~small).any():
        contrasts["especially small groups"] = np.where(small, 1.0 / max(small.sum(), 1), -1.0 / max((~small).sum(), 1))
    parts, numbers, robust = Parts(), {}, {}
    for name, w in contrasts.items():
        est, se, df = S.welch_contrast(*paper, w)
        p_yes, p_no = S.p_t_larger(est, se, df), S.p_t_larger(-est, se, df)
        parts.add(name, direction(p_yes, p_no), p_yes, "one-sided Welch t test of the means over successes")
        numbers[name] = [_r(est, 1), *(_r(x, 1) for x in S.t_interval(est, se, df))]
        r_est, r_se, _ = S.welch_contrast(*restricted, w)
        robust[name] = direction(S.p_t_larger(r_est, r_se, math.inf), S.p_t_larger(-r_est, r_se, math.inf))
        numbers[f"restricted: {name}"] = [_r(r_est, 1), *(_r(x, 1) for x in S.t_interval(r_est, r_se, math.inf))]
    numbers["restricted"] = robust
    summary = (f"mean time over successes, rvb minus exploring, averaged over {len(m)} counts: "
               f"{S.fmt_ci(*numbers['on average'], digits=1)} steps")
    if "especially small groups" in numbers:
        summary += (f"; at <= {SMALL_GROUP} robots minus above: "
                    f"{S.fmt_ci(*numbers['especially small groups'], digits=1)}")
    summary += (f"; restricted mean (failures at the limit): "
                f"{S.fmt_ci(*numbers['restricted: on average'], digits=1)} on average"
                + (f", {S.fmt_ci(*numbers['restricted: especially small groups'], digits=1)} small minus large"
                   if "especially small groups" in numbers else ""))
    return verdict("s4-more-time", parts, summary + _disagreement(parts.outcomes, robust), numbers,
                   qualifiers=(("especially small groups", "on average"),))


# -- alpha (Fig. 14) --------------------------------------------------------------


def _alpha_at(rv: Curve, a: float):
    sel = rv[np.isclose(rv.alpha, a)]
    return sel.iloc[0] if len(sel) else None


def _arrays(rows, col):
    return [getattr(r, col) for r in rows]


def check_alpha_small(t: Tables) -> Verdict:
    pieces = []
    for s in FOUR:
        rv, _ = t.alpha(s)
        one, low = _alpha_at(rv, 1.0), rv[rv.alpha < 1.0]
        if one is not None and len(low):
            pieces.append((s, one, low.iloc[0]))
    if not pieces:
        return untested("alpha-small", "Fig. 14 rows missing")
    ones, lows = [o for _, o, _ in pieces], [lo for _, _, lo in pieces]
    p = S.p_larger(_arrays(ones, "successes"), _arrays(ones, "trials"), _arrays(lows, "successes"),
                   _arrays(lows, "trials"), margin=STRONG_DROP)
    adj = S.holm(p)
    ci = zip(*S.diff_ci(_arrays(ones, "successes"), _arrays(ones, "trials"), _arrays(lows, "successes"),
                        _arrays(lows, "trials")))
    parts, numbers = Parts(), {}
    for (s, one, low), pa, pr, (d, lo, hi) in zip(pieces, adj, p, ci):
        parts.add(s, SUPPORTED if pa < S.ALPHA else CONTRADICTED if hi < STRONG_DROP else INCONCLUSIVE, pr,
                  "one-sided score test of a drop larger than STRONG_DROP")
        numbers[s] = {"alpha": float(low.alpha), "drop": [_r(d), _r(lo), _r(hi)], "p_holm": _r(pa, 4)}
    summary = "rate at alpha 1 minus at the smallest alpha: " + ", ".join(
        f"{s} (alpha {v['alpha']:g}) {S.fmt_ci(*v['drop'])}" for s, v in numbers.items())
    return verdict("alpha-small", parts, summary + f" (strong: significantly more than {STRONG_DROP})", numbers)


def check_alpha_large(t: Tables) -> Verdict:
    pieces = []
    for s in FOUR:
        rv, _ = t.alpha(s)
        opt, top = _alpha_at(rv, ALPHA_OPT[s]), rv[rv.alpha > ALPHA_OPT[s]]
        if opt is not None and len(top):
            pieces.append((s, opt, top.iloc[-1]))
    if not pieces:
        return untested("alpha-large", "Fig. 14 rows missing")
    opts, tops = [o for _, o, _ in pieces], [x for _, _, x in pieces]
    p = S.p_larger(_arrays(opts, "successes"), _arrays(opts, "trials"), _arrays(tops, "successes"),
                   _arrays(tops, "trials"))
    p_rev = S.p_larger(_arrays(tops, "successes"), _arrays(tops, "trials"), _arrays(opts, "successes"),
                       _arrays(opts, "trials"))
    adj, adj_rev = S.holm(p), S.holm(p_rev)
    ci = zip(*S.diff_ci(_arrays(opts, "successes"), _arrays(opts, "trials"), _arrays(tops, "successes"),
                        _arrays(tops, "trials")))
    parts, numbers = Parts(), {}
    for (s, opt, top), pa, pr, raw, (d, lo, hi) in zip(pieces, adj, adj_rev, p, ci):
        parts.add(s, direction(pa, pr), raw, "one-sided score test of the rate at the paper's optimum above the largest alpha's")
        numbers[s] = {"alpha": [float(opt.alpha), float(top.alpha)], "drop": [_r(d), _r(lo), _r(hi)]}
    summary = "rate at the paper's optimum alpha minus at the largest: " + ", ".join(
        f"{s} ({v['alpha'][0]:g} vs {v['alpha'][1]:g}) {S.fmt_ci(*v['drop'])}" for s, v in numbers.items())
    return verdict("alpha-large", parts, summary, numbers)


def check_alpha_optimum(t: Tables) -> Verdict:
    parts, numbers = Parts(), {}
    for s in FOUR:
        rv, _ = t.alpha(s)
        if len(rv) < 2:
            continue
        keep, _ = S.near_best(rv.successes, rv.trials)
        near = [float(x) for x in rv.alpha[keep]]
        best = float(rv.alpha[int(np.argmax(_rates(rv)))])
        numbers[s] = {"best": best, "near_best": near, "paper": ALPHA_OPT[s]}
        at = np.isclose(rv.alpha, ALPHA_OPT[s])
        if not at.any():
            parts.add(s, NOT_TESTABLE, None, "near-best alphas", note=f"not testable: alpha {ALPHA_OPT[s]:g} not measured")
            continue
        i = int(np.argmax(at))
        others = ~at
        # the claimed direction: the paper's alpha is better than every other (an intersection-union test)
        p = float(S.p_larger(np.full(others.sum(), rv.successes[i]), np.full(others.sum(), rv.trials[i]),
                             rv.successes[others], rv.trials[others]).max())
        out = SUPPORTED if keep[i] else CONTRADICTED
        parts.add(s, out, p, "score tests of the paper's alpha above every other (intersection-union)",
                  absence=out == SUPPORTED)
    if not parts:
        return untested("alpha-optimum", "Fig. 14 rows missing")
    summary = "alphas not significantly worse than the best (Holm): " + "; ".join(
        f"{s} {', '.join(f'{x:g}' for x in v['near_best'])} (paper {v['paper']:g})" for s, v in numbers.items())
    return verdict("alpha-optimum", parts, summary, numbers)


# -- KeBase (Fig. 15) ---------------------------------------------------------------


def _ke_sets(t: Tables, scenarios) -> dict:
    out = {}
    for s in scenarios:
        g = t.ke(s)
        if len(g) >= 2:
            keep, adj = S.near_best(g.successes, g.trials)
            out[s] = {"best": float(g.ke_base[int(np.argmax(_rates(g)))]),
                      "near_best": [float(x) for x in g.ke_base[keep]], "all": [float(x) for x in g.ke_base],
                      "p_distinguished": _r(float(adj.min()), 6)}
    return out


def _best_law(t: Tables, s: str):
    g = t.ke(s)
    return t.cached(("best", s), lambda: (g.ke_base, B.argmax_law(_law(t, "ke", s, "rvb"))))


def _p_order(t: Tables, a: str, b: str) -> tuple[float, float]:
    """Bootstrap probabilities (exact) that ``a``'s best KeBase is at most, and at least, ``b``'s."""
    (xa, pa), (xb, pb) = _best_law(t, a), _best_law(t, b)
    joint = np.outer(pa, pb)
    return float(joint[xa[:, None] <= xb[None, :]].sum()), float(joint[xa[:, None] >= xb[None, :]].sum())


def _capped(r: list) -> bool:
    return max(r) >= KE_BASE_MAX - B.EPS


def _compare_sets(t: Tables, parts: Parts, name: str, sets: dict, s: str, o: str, how: str) -> None:
    """``s``'s optimal KeBase range lies above (``how="larger"``), below
    (``"smaller"``) or apart from (``"disjoint"``) ``o``'s.

    At the boundary: a range that reaches KE_BASE_MAX may go on beyond it, so
    a range above one that reaches it cannot be shown, and two ranges that
    both reach it cannot be told apart there; such a part is inconclusive,
    and its note says so."""
    a, b = sets[s]["near_best"], sets[o]["near_best"]
    p_le, p_ge = _p_order(t, s, o)
    both = _capped(a) and _capped(b)
    cap = f"KeBase {KE_BASE_MAX:g}, the parameter's maximum"
    note = None
    if how == "larger":
        out = SUPPORTED if min(a) > max(b) else CONTRADICTED if max(a) < min(b) else INCONCLUSIVE
        p, test = p_le, "parametric bootstrap of the best KeBase (exact): s's not above o's"
        if out == INCONCLUSIVE and _capped(b):
            note = f"inconclusive at the boundary: {o}'s optimal range reaches {cap}, so {s}'s cannot lie above it"
    elif how == "smaller":
        out = SUPPORTED if max(a) < min(b) else CONTRADICTED if min(a) > max(b) else INCONCLUSIVE
        p, test = p_ge, "parametric bootstrap of the best KeBase (exact): s's not below o's"
        if out == INCONCLUSIVE and both:
            note = f"inconclusive at the boundary: both optimal ranges reach {cap}, where they cannot be told apart"
    else:
        out = SUPPORTED if not set(a) & set(b) else CONTRADICTED
        p, test = min(1.0, 2 * min(p_le, p_ge)), "parametric bootstrap of the best KeBase (exact): two-sided"
        if out == CONTRADICTED and both:
            out = INCONCLUSIVE
            note = (f"inconclusive at the boundary: both optimal ranges reach {cap}, so their overlap may be "
                    "the cap's, not the optima's")
    parts.add(name, out, p, test.replace("s's", f"{s}'s").replace("o's", f"{o}'s"),
              absence=how == "disjoint" and out == CONTRADICTED, note=note, mc_error=0.0)


def _sets_text(sets: dict) -> str:
    return "; ".join(f"{s} best {v['best']:g}, range {min(v['near_best']):g}-{max(v['near_best']):g}"
                     for s, v in sets.items())


def _ke_check(claim: str, t: Tables, subject: str, others: tuple, how: str) -> Verdict:
    sets = _ke_sets(t, (subject, *others))
    if subject not in sets or not any(o in sets for o in others):
        return untested(claim, "Fig. 15 rows missing")
    parts = Parts()
    for o in others:
        if o in sets:
            _compare_sets(t, parts, f"{subject} vs {o}" if how == "disjoint" else f"vs {o}", sets, subject, o, how)
    return verdict(claim, parts, "KeBase not significantly worse than the best (Holm): " + _sets_text(sets), sets)


def check_ke_s3(t: Tables) -> Verdict:
    return _ke_check("ke-s3", t, "s3", ("s1", "s2"), "larger")


def check_ke_s4(t: Tables) -> Verdict:
    return _ke_check("ke-s4", t, "s4", ("s1", "s2"), "smaller")


def check_ke_ratio(t: Tables) -> Verdict:
    return _ke_check("ke-ratio", t, "s3", ("s1", "s2", "s4"), "disjoint")


def check_ke_s1_s2(t: Tables) -> Verdict:
    sets = _ke_sets(t, ("s1", "s2"))
    if len(sets) < 2:
        return untested("ke-s1-s2", "Fig. 15 rows missing")
    a, b = (set(sets[s]["near_best"]) for s in ("s1", "s2"))
    parts = Parts()
    # similar: each curve's redrawn best within the other's optimal range (the claimed direction)
    (x1, p1), (x2, p2) = _best_law(t, "s1"), _best_law(t, "s2")
    inside = float(p1[np.isin(x1, list(b))].sum() * p2[np.isin(x2, list(a))].sum())
    parts.add("similar (ranges overlap)", SUPPORTED if a & b else CONTRADICTED, 1.0 - inside,
              "parametric bootstrap (exact): each best KeBase inside the other's optimal range",
              absence=bool(a & b), mc_error=0.0)
    for s in ("s1", "s2"):
        out = SUPPORTED if len(sets[s]["near_best"]) < len(sets[s]["all"]) else CONTRADICTED
        parts.add(f"{s} distinguished", out, sets[s]["p_distinguished"],
                  "score tests of the best KeBase against the others (Holm, smallest)", absence=out == CONTRADICTED)
    return verdict("ke-s1-s2", parts, _sets_text(sets) + "; shared near-best values: "
                   + (", ".join(f"{x:g}" for x in sorted(a & b)) or "none"), sets)
