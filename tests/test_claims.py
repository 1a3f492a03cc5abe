"""Every claim's check on constructed tables whose answer is known: each
possible verdict (holds, partly holds, does not hold, not tested) of each claim.

The tables are made, not simulated: 500 trials a point, successes chosen, so
the tests are exact and fast. ``paper_like`` is shaped as the paper describes
its figures (every claim holds); each case changes one thing.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from weaverbots.reproduce import bootstrap as B
from weaverbots.reproduce import checks as K
from weaverbots.reproduce import claims as C
from weaverbots.reproduce import grades as G
from weaverbots.reproduce import stats as S

ROBOTS = list(range(4, 21, 2))
ALPHAS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
KES = (10.0, 30.0, 60.0, 90.0, 120.0, 180.0)
N = 500


def ramp(top, at, start=4):
    """Rate rising linearly from 0 at ``start`` robots to ``top`` at ``at``, flat after."""
    return lambda r: top * min(1.0, max(0.0, (r - start + 2) / (at - start + 2)))


def paper_like() -> dict:
    """Knobs of a table shaped as the paper describes it."""
    k = {
        ("leaf2", "exploring"): ramp(0.99, 8), ("leaf2", "local"): ramp(0.5, 14), ("leaf2", "random"): ramp(0.3, 18),
        ("s1", "exploring"): ramp(0.86, 18), ("s2", "exploring"): ramp(0.7, 18), ("s3", "exploring"): ramp(0.5, 18),
        ("s1", "rvb"): ramp(0.99, 10), ("s2", "rvb"): ramp(0.99, 10), ("s3", "rvb"): ramp(0.99, 10),
        ("s4", "exploring"): ramp(0.7, 12), ("s4", "rvb"): ramp(0.97, 16),
        "time": {("s1", "rvb"): 200, ("s2", "rvb"): 200, ("s3", "rvb"): 200},
        "std": {"rvb": 90.0, "exploring": 140.0},
        "s4_time": (lambda r, rule: (450 if r <= 10 else 280) if rule == "rvb" else 60),
        "alpha_peak": {"s1": 1.0, "s2": 1.0, "s3": 1.0, "s4": 1.5},
        "alpha_drop": 0.25, "ke_best": {"s1": 90.0, "s2": 90.0, "s3": 180.0, "s4": 30.0}, "ke_slope": 0.006,
    }
    return k


def table(k: dict, drop=()) -> pd.DataFrame:
    rows = []

    def add(part, s, rule, robots, rate, alpha=1.0, ke=180.0, time=None):
        rate = float(np.clip(rate, 0, 1))
        if time is None:
            time = k["s4_time"](robots, rule) if s == "s4" else k["time"].get((s, rule), 250)
        rows.append(dict(part=part, scenario=s, rule=rule, robots=robots, alpha=alpha, ke_base=ke,
                         successes=round(rate * N), trials=N, time_mean=float(time),
                         time_std=k["std"].get((s, rule), k["std"].get(rule, 120.0)), time_limit=600))

    for key, f in k.items():
        if isinstance(key, tuple):
            for r in ROBOTS:
                add("curve", key[0], key[1], r, f(r))
    for s in ("s1", "s2", "s3", "s4"):
        base = k[(s, "exploring")](12)
        add("alpha", s, "exploring", 12, base)
        for a in ALPHAS:
            fall = k["alpha_drop"].get(s, 0.25) if isinstance(k["alpha_drop"], dict) else k["alpha_drop"]
            add("alpha", s, "rvb", 12, 0.95 - fall * abs(math.log2(a / k["alpha_peak"][s])), alpha=a)
        for ke in k.get("ke_grid", {}).get(s, KES):
            slope = k["ke_slope"].get(s, 0.006) if isinstance(k["ke_slope"], dict) else k["ke_slope"]
            add("ke", s, "rvb", 12, 0.95 - slope * abs(ke - k["ke_best"][s]), ke=ke)
    df = pd.DataFrame(rows)
    for part, s in drop:
        df = df[~((df.part == part) & ((df.scenario == s) | (s is None)))]
    return df


def verdicts(k, drop=()):
    return {v.claim: v for v in C.evaluate(table(k, drop))}


@pytest.mark.slow
def test_every_claim_holds_on_paper_like_results():
    got = verdicts(paper_like())
    assert {c: v.verdict for c, v in got.items() if v.verdict != G.HOLDS} == {}
    assert [v.claim for v in got.values()] == [c.id for c in C.CLAIMS]


def test_every_claim_is_not_tested_without_its_rows():
    got = verdicts(paper_like(), drop=[("curve", None), ("alpha", None), ("ke", None)])
    assert {v.verdict for v in got.values()} == {G.UNTESTED}
    assert all(v.summary.startswith("not tested") for v in got.values())



def _no_successes(df: pd.DataFrame, mask) -> pd.DataFrame:
    """Rows where no trial succeeded, as a store holds them (no time mean or sd)."""
    df = df.copy()
    df.loc[mask, "successes"] = 0
    df.loc[mask, ["time_mean", "time_std"]] = np.nan
    return df


def _curve_keys():
    return [k for k in paper_like() if isinstance(k, tuple)]


@pytest.mark.parametrize("which", ["everything", *[f"{s}/{r}" for s, r in _curve_keys()], "alpha", "ke"])
def test_no_successes_never_crash_a_claim(which):
    # a curve (or a whole study) with no successes: every claim still gets a
    # verdict, every sentence prints n/a for what is missing, never None or nan
    df = table(paper_like())
    if which == "everything":
        mask = np.ones(len(df), bool)
    elif "/" in which:
        s, r = which.split("/")
        mask = (df.part == "curve") & (df.scenario == s) & (df.rule == r)
    else:
        mask = df.part == which
    got = {v.claim: v for v in C.evaluate(_no_successes(df, mask))}
    assert [c for c in got] == [c.id for c in C.CLAIMS]
    for v in got.values():
        assert v.verdict in G.VERDICTS
        assert "None" not in v.summary and "nan" not in v.summary.lower(), (v.claim, v.summary)
    if which == "everything":
        # no success time anywhere: the spread of success times cannot be tested
        assert got["rvb-smaller-spread"].verdict == G.UNTESTED
        assert got["s4-more-time"].summary == "not tested: no robot count with two successes for both rules"
        assert "mean time over successes rvb n/a vs exploring n/a" in got["rvb-less-time"].summary


@pytest.mark.slow
def test_the_cli_reports_a_study_without_successes(tmp_path, monkeypatch, capsys):
    # the reviewer's case: time_limit too short for any success
    from weaverbots.cli import main
    from weaverbots.reproduce import study as ST

    tiny = ST.StudyPlan(full=ST.Grid((6, 12), (1.0, 3.0), (30.0, 180.0)),
                        coarse=ST.Grid((6, 12), (1.0, 3.0), (30.0, 180.0)), orders=1, seeds=1,
                        perturbations=(), alt_sensitivity_robots=None, vector=False)
    monkeypatch.setattr(ST.StudyPlan, "quick", classmethod(lambda cls: tiny))
    code = main(["reproduce", "--out", str(tmp_path / "r"), "--quick", "--trials", "3", "--set", "time_limit=5"])
    err = capsys.readouterr().err
    assert code == 0, err
    text = (tmp_path / "r" / "report.md").read_text()
    assert "mean time over successes rvb n/a" in text and "None" not in text


def _set(**changes):
    """A modifier of the knobs: ``key=value`` where key is ``scenario__rule`` for
    a curve, or a knob name (dict knobs are updated, not replaced)."""
    def mod(k):
        for name, value in changes.items():
            if "__" in name:
                k[tuple(name.split("__"))] = value
            elif isinstance(k.get(name), dict) and isinstance(value, dict):
                k[name] = {**k[name], **value}
            else:
                k[name] = value
        return k
    return mod


same = ramp(0.3, 18)
late = lambda r: 0.99 if r >= 20 else 0.0  # noqa: E731 - a curve that reaches its best only at 20 robots
INC = G.INCONCLUSIVE
CASES = [
    ("fig4-rate", G.PARTLY, _set(leaf2__local=ramp(0.99, 8))),
    ("fig4-rate", G.FAILS, _set(leaf2__exploring=same, leaf2__local=same, leaf2__random=same)),
    ("fig4-robots", G.PARTLY, _set(leaf2__local=ramp(0.99, 8))),
    ("fig4-robots", G.FAILS, _set(leaf2__local=ramp(0.99, 6), leaf2__random=ramp(0.99, 6))),
    ("fig4-robots", INC, _set(leaf2__local=ramp(0.99, 8), leaf2__random=ramp(0.99, 8))),
    ("rvb-improves", G.PARTLY, _set(s3__rvb=ramp(0.5, 18))),
    ("rvb-improves", G.FAILS, _set(s1__rvb=ramp(0.6, 18), s2__rvb=ramp(0.5, 18), s3__rvb=ramp(0.3, 18))),
    ("rvb-improves", INC, _set(s1__rvb=ramp(0.86, 18), s2__rvb=ramp(0.7, 18), s3__rvb=ramp(0.5, 18))),
    ("exploring-falls", G.PARTLY, _set(s3__exploring=ramp(0.7, 18))),
    ("exploring-falls", G.FAILS, _set(s1__exploring=ramp(0.7, 18), s3__exploring=ramp(0.7, 18))),
    ("rvb-near-highest", G.PARTLY, _set(s3__rvb=ramp(0.7, 10))),
    ("rvb-near-highest", G.FAILS, _set(s1__rvb=ramp(0.7, 10), s2__rvb=ramp(0.7, 10), s3__rvb=ramp(0.7, 10))),
    # at the level both reach (exploring's best), rvb reaching it only at 20 robots needs more
    ("rvb-fewer-robots", G.PARTLY, _set(s3__rvb=late)),
    ("rvb-fewer-robots", G.FAILS, _set(s1__rvb=late, s2__rvb=late, s3__rvb=late)),
    ("rvb-fewer-robots", INC, _set(s1__rvb=ramp(0.86, 18), s2__rvb=ramp(0.7, 18), s3__rvb=ramp(0.5, 18))),
    ("rvb-smaller-spread", G.PARTLY, _set(std={("s3", "rvb"): 140.0})),
    ("rvb-smaller-spread", G.FAILS, _set(std={"rvb": 200.0})),
    ("rvb-smaller-spread", INC, _set(std={"rvb": 140.0})),
    ("rvb-less-time", G.PARTLY, _set(time={("s3", "rvb"): 600})),
    ("rvb-less-time", G.FAILS, _set(time={("s1", "rvb"): 600, ("s2", "rvb"): 600, ("s3", "rvb"): 600})),
    ("rvb-less-time", INC, _set(time={("s1", "rvb"): 250, ("s2", "rvb"): 250, ("s3", "rvb"): 250},
                                std={"rvb": 140.0})),
    ("s4-rate", G.FAILS, _set(s4__rvb=ramp(0.5, 12))),
    ("s4-rate", INC, _set(s4__rvb=ramp(0.7, 12))),
    ("s4-more-time", G.PARTLY, _set(s4_time=lambda r, rule: 280 if rule == "rvb" else 60)),
    ("s4-more-time", G.FAILS, _set(s4_time=lambda r, rule: 30 if rule == "rvb" else 60)),
    ("s4-more-time", INC, _set(s4__rvb=ramp(0.7, 12), s4_time=lambda r, rule: 60)),
    ("s4-more-robots", G.PARTLY, _set(s4__rvb=ramp(0.97, 20))),
    ("s4-more-robots", G.FAILS, _set(s4__rvb=ramp(0.97, 10))),
    ("alpha-small", G.PARTLY, _set(alpha_drop={"s4": 0.0})),
    ("alpha-small", G.FAILS, _set(alpha_drop=0.0)),
    ("alpha-small", INC, _set(alpha_drop=0.05)),  # a drop of 0.10: not significantly more than STRONG_DROP
    ("alpha-large", G.PARTLY, _set(alpha_drop={"s4": 0.0})),
    ("alpha-large", G.FAILS, _set(alpha_peak={"s1": 3.0, "s2": 3.0, "s3": 3.0, "s4": 3.0})),
    ("alpha-large", INC, _set(alpha_drop=0.0)),
    ("alpha-optimum", G.PARTLY, _set(alpha_peak={"s4": 3.0})),
    ("alpha-optimum", G.FAILS, _set(alpha_peak={"s1": 3.0, "s2": 3.0, "s3": 3.0, "s4": 3.0})),
    ("ke-s3", G.PARTLY, _set(ke_best={"s2": 30.0, "s3": 90.0})),
    ("ke-s3", G.FAILS, _set(ke_best={"s3": 30.0})),
    ("ke-s3", INC, _set(ke_best={"s3": 90.0})),
    ("ke-s4", G.PARTLY, _set(ke_best={"s1": 30.0})),
    ("ke-s4", G.FAILS, _set(ke_best={"s4": 180.0})),
    ("ke-s4", INC, _set(ke_best={"s4": 90.0})),
    ("ke-s1-s2", G.PARTLY, _set(ke_best={"s2": 180.0})),
    # flat curves measured at disjoint KeBase values: neither similar nor distinguished
    ("ke-s1-s2", G.FAILS, _set(ke_slope={"s1": 0.0, "s2": 0.0}, ke_grid={"s1": KES[:3], "s2": KES[3:]})),
    ("ke-ratio", G.PARTLY, _set(ke_best={"s3": 90.0})),
    ("ke-ratio", G.FAILS, _set(ke_best={"s3": 90.0, "s4": 90.0})),
]


@pytest.mark.parametrize("claim,expected,modify", CASES, ids=[f"{c}-{v}" for c, v, _ in CASES])
def test_each_claim_gives_each_verdict(claim, expected, modify):
    got = verdicts(modify(paper_like()))[claim]
    assert got.verdict == expected, (got.summary, got.parts)
    # the one rule: "does not hold" rests on a contradicted part, "inconclusive" on none
    assert (G.CONTRADICTED in got.parts.values()) == (expected == G.FAILS) or expected == G.PARTLY


def test_every_multi_part_claim_has_a_partly_case_and_every_grade_is_produced():
    single = {"s4-rate"}  # one part: holds or not, nothing between
    covered = {(c, v) for c, v, _ in CASES}
    for c in C.CLAIMS:
        assert (c.id, G.FAILS) in covered
        assert (c.id, G.PARTLY) in covered or c.id in single
    assert {v for _, v, _ in CASES} | {G.HOLDS} == set(G.VERDICTS) - {G.UNTESTED}


def test_the_grade_rule_on_parts():
    S_, X, I, N = G.SUPPORTED, G.CONTRADICTED, G.INCONCLUSIVE, G.NOT_TESTABLE
    assert G.grade({"a": S_, "b": S_}) == G.HOLDS
    assert G.grade({"a": S_, "b": I}) == G.PARTLY and G.grade({"a": S_, "b": N}) == G.PARTLY
    assert G.grade({"a": X, "b": I}) == G.FAILS
    assert G.grade({"a": I, "b": I}) == G.INCONCLUSIVE and G.grade({"a": I, "b": N}) == G.INCONCLUSIVE
    assert G.grade({"a": N, "b": N}) == G.UNTESTED and G.grade({}) == G.UNTESTED
    # a qualifying part counts only where what it qualifies is supported
    q = (("b", "a"),)
    assert G.grade({"a": I, "b": S_}, q) == G.INCONCLUSIVE and G.grade({"a": S_, "b": S_}, q) == G.HOLDS
    assert G.grade({"a": X, "b": S_}, q) == G.FAILS and G.grade({"a": S_, "b": X}, q) == G.PARTLY


def _order(grade, parts):
    return G.Verdict("c", grade, "", parts)


@pytest.mark.parametrize("orders,expected", [
    ([(G.HOLDS, 8), (G.PARTLY, 2)], G.HOLDS),
    ([(G.HOLDS, 4), (G.FAILS, 6)], G.FAILS),  # contradicted in most
    ([(G.HOLDS, 1), (G.INCONCLUSIVE, 9)], G.PARTLY),  # holds in some
    ([(G.PARTLY, 6), (G.FAILS, 4)], G.PARTLY),  # partly in most
    ([(G.PARTLY, 4), (G.INCONCLUSIVE, 6)], G.INCONCLUSIVE),  # holds in none, nothing contradicted
    ([(G.PARTLY, 5), (G.FAILS, 5)], G.FAILS),  # holds in none, most contradict a part
    ([(G.UNTESTED, 3)], G.UNTESTED),
])
def test_the_ensemble_grade_follows_its_fractions(orders, expected):
    parts = {G.HOLDS: {"a": G.SUPPORTED}, G.FAILS: {"a": G.CONTRADICTED}, G.UNTESTED: {},
             G.INCONCLUSIVE: {"a": G.INCONCLUSIVE}}
    vs = []
    for grade, n in orders:
        p = parts.get(grade, {"a": G.SUPPORTED, "b": G.CONTRADICTED if expected == G.FAILS else G.INCONCLUSIVE})
        vs += [_order(grade, p)] * n
    assert G.ensemble_grade(vs) == expected


def test_fig4_robots_against_a_flat_rule_is_not_testable_not_contradicted():
    # the referee's case: local flat at 0.05-0.08, its "plateau" at the fewest robots
    flat = lambda r: 0.05 + 0.03 * (r % 3 == 0)  # noqa: E731
    got = verdicts(_set(leaf2__local=flat)(paper_like()))["fig4-robots"]
    assert got.parts == {"exploring vs local": G.NOT_TESTABLE, "exploring vs random": G.SUPPORTED}
    assert got.verdict == G.PARTLY
    assert "not testable: local in leaf2 is within 0.05 of its best rate" in got.summary
    assert got.tests["exploring vs local"]["p"] is None


def test_fewer_robots_is_compared_at_a_level_both_reach():
    # rvb's best (0.99) comes later than exploring's (0.86, at 18 robots), but rvb
    # reaches exploring's best long before exploring does
    got = verdicts(_set(s1__rvb=lambda r: 0.99 if r >= 20 else 0.9)(paper_like()))["rvb-fewer-robots"]
    v = got.numbers["s1"]
    assert v["level"] == pytest.approx(0.86) and v["a"][0] < v["b"][0] and got.parts["s1"] == G.SUPPORTED
    assert got.numbers["own_best"]["rvb in s1"] == 20  # each at its own best, for comparison with the paper


def test_s4_more_time_is_decided_on_the_means_over_successes():
    # rvb's successes take longer, but exploring fails so often that its
    # restricted mean (failures at the time limit) is the longer one
    k = _set(s4__exploring=ramp(0.4, 12), s4_time=lambda r, rule: (450 if r <= 10 else 300) if rule == "rvb" else 200)
    got = verdicts(k(paper_like()))["s4-more-time"]
    assert got.parts["on average"] == G.SUPPORTED and got.verdict == G.HOLDS
    assert got.numbers["restricted"]["on average"] == G.CONTRADICTED
    assert "disagree on 'on average' (supported on successes, contradicted on the restricted mean)" in got.summary


def test_ke_claims_are_inconclusive_at_the_boundary_and_say_so():
    got = verdicts(_set(ke_best={"s1": 180.0})(paper_like()))
    v = got["ke-s3"]
    assert v.parts == {"vs s1": G.INCONCLUSIVE, "vs s2": G.SUPPORTED} and v.verdict == G.PARTLY
    assert "vs s1: inconclusive at the boundary: s1's optimal range reaches KeBase 180" in v.summary
    assert v.absence  # decided by absence of evidence at the boundary
    r = got["ke-ratio"]  # s3 and s1 both best at the cap: their overlap there is no contradiction
    assert r.parts["s3 vs s1"] == G.INCONCLUSIVE and "boundary" in r.tests["s3 vs s1"]["note"]
    assert not verdicts(paper_like())["ke-s3"].absence


def test_every_part_has_a_p_value_and_a_bh_q_across_the_claims():
    got = C.evaluate(table(paper_like()))
    tests = [t for v in got for t in v.tests.values()]
    assert tests and all(0 <= t["p"] <= 1 and t["p"] <= t["q"] <= 1 for t in tests)
    ps = [t["p"] for t in tests]
    assert np.allclose([t["q"] for t in tests], S.bh(ps))
    near = verdicts(paper_like())["rvb-near-highest"]
    assert near.tests["s1"]["absence"] and near.tests["s1"]["p"] == pytest.approx(
        1 - __import__("scipy").stats.binom.cdf(round(0.99 * N) - 1, N, K.NEAR_PERFECT))


def test_score_test_and_binomial_tests_match_statsmodels_and_scipy():
    from scipy.stats import binom
    from statsmodels.stats.proportion import test_proportions_2indep

    rng = np.random.default_rng(11)
    n1, n2 = rng.integers(20, 600, 200).astype(float), rng.integers(20, 600, 200).astype(float)
    k1, k2 = np.floor(rng.random(200) * (n1 + 1)), np.floor(rng.random(200) * (n2 + 1))
    k1[:5], k2[:5] = 0, 0  # both rates 0: nothing to test
    with np.errstate(all="ignore"):  # statsmodels divides by the zero rates we put in
        ref = test_proportions_2indep(k1, n1, k2, n2, method="score", alternative="larger").pvalue
    ref = np.nan_to_num(ref, nan=1.0)
    same = k1 / n1 == k2 / n2
    ref[same] = np.maximum(ref[same], 0.5)
    assert np.allclose(S.p_larger(k1, n1, k2, n2), ref, rtol=1e-12, atol=1e-14)
    k = np.arange(0, 501, 25)
    assert np.allclose(S.p_rate_above(k, 500, 0.95), binom.sf(k - 1, 500, 0.95), rtol=1e-10, atol=1e-300)
    assert np.allclose(S.p_rate_below(k, 500, 0.6), binom.cdf(k, 500, 0.6), rtol=1e-10, atol=1e-300)


def test_bh_matches_statsmodels():
    from statsmodels.stats.multitest import multipletests

    p = np.array([0.01, 0.04, 0.03, 0.005, 0.5, 0.04, 0.9, 0.0])
    assert np.allclose(S.bh(p), multipletests(p, method="fdr_bh")[1])


def test_summary_follows_the_numbers():
    a = verdicts(paper_like())["exploring-falls"].summary
    b = verdicts(_set(s3__exploring=ramp(0.7, 18))(paper_like()))["exploring-falls"].summary
    assert "s3 0.500" in a and "s3 0.700" in b and a != b


def test_holm_matches_statsmodels():
    from statsmodels.stats.multitest import multipletests

    p = np.array([0.01, 0.04, 0.03, 0.005, 0.5, 0.04])
    assert np.allclose(S.holm(p), multipletests(p, method="holm")[1])


def test_rmst_is_the_mean_with_failures_at_the_limit():
    rng = np.random.default_rng(3)
    t = rng.integers(50, 400, size=300).astype(float)
    ok = rng.random(300) < 0.7
    full = np.where(ok, t, 600.0)
    m, se = S.rmst(ok.sum(), 300, t[ok].mean(), t[ok].std(ddof=1), 600)
    assert m == pytest.approx(full.mean(), rel=1e-12)
    assert se == pytest.approx(full.std(ddof=1) / np.sqrt(300), rel=1e-12)


def test_robots_needed_and_its_interval():
    robots = np.arange(4, 21, 2)
    k = np.array([0, 50, 200, 470, 480, 485, 490, 488, 489])
    assert B.plateau(k / 500, robots, 0.05)[0] == 10
    lo, hi = B.interval(B.plateau_law(B.Law(k, np.full(9, 500)), 0.05), robots)
    assert lo <= 10 <= hi <= 12
    # a curve that falls after its best reaches its highest rate at the best, not at its last count
    assert B.plateau(np.array([0.1, 0.9, 0.5]), np.array([3, 4, 5]), 0.05)[0] == 4
    # rates equal up to rounding count as equal: 0.99 - 0.05 reaches 0.94
    assert B.plateau(np.array([0.94, 0.99]), np.array([1, 2]), 0.05)[0] == 1


def test_robots_needed_for_a_curve_that_rises_and_falls():
    # the reviewer's case: highest at 6 robots (within tol of the best from there), falling after 10
    robots = np.arange(2, 15, 2)
    rates = np.array([0.3, 0.6, 0.9, 0.9, 0.85, 0.8, 0.7])
    assert B.plateau(rates, robots, 0.04)[0] == 6
    assert B.plateau(np.array([[0.3, 0.6, 0.9, 0.9, 0.85, 0.8, 0.7], [0.3, 0.88, 0.9, 0.5, 0.5, 0.5, 0.5]]),
                     robots, 0.04).tolist() == [6, 4]
    assert B.interval(B.plateau_law(B.Law(np.round(rates * 500), np.full(7, 500)), 0.04), robots) == (6, 6)


def test_the_exact_bootstrap_is_the_sampled_one_without_its_monte_carlo_error():
    # 40,000 sampled draws against the computed distribution: every probability
    # within 4.5 of its Monte Carlo standard errors (a false alarm about once in 10^5 per number)
    rng = np.random.default_rng(7)
    n, draws = np.full(9, 500), 40_000
    a = np.array([0, 60, 240, 430, 470, 480, 470, 490, 485])
    b = np.array([0, 10, 90, 250, 390, 440, 455, 470, 480])
    robots = np.arange(4, 21, 2)
    sa, sb = (rng.binomial(n, k / n, size=(draws, 9)) / n for k in (a, b))

    def close(exact, sampled):
        se = np.sqrt(np.maximum(exact * (1 - exact), 1e-12) / draws)
        assert np.all(np.abs(exact - sampled) <= 4.5 * se + 1e-12), (exact, sampled)

    close(B.plateau_law(B.Law(a, n), 0.05), [(B.plateau(sa, robots, 0.05) == r).mean() for r in robots])
    close(B.argmax_law(B.Law(b, n)), np.bincount(np.argmax(sb, axis=1), minlength=9) / draws)
    level = np.minimum(sa.max(axis=1), sb.max(axis=1))[:, None] - 0.05 - B.EPS
    ra, rb = np.argmax(sa >= level, axis=1), np.argmax(sb >= level, axis=1)
    joint = B.common_level_law(B.Law(a, n), B.Law(b, n), 0.05)
    assert joint.sum() == pytest.approx(1.0, abs=1e-12)
    close(np.array([np.triu(joint, 1).sum(), np.trace(joint)]), [(ra < rb).mean(), (ra == rb).mean()])
