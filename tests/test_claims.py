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

from weaverbots.reproduce import checks as K
from weaverbots.reproduce import claims as C
from weaverbots.reproduce import grades as G
from weaverbots.reproduce import stats as S
from weaverbots.reproduce import tables as T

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
        assert "successes only: n/a steps on average" in got["s4-more-time"].summary
        assert "successes only: n/a vs n/a" in got["rvb-less-time"].summary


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
    assert "successes only: n/a" in text and "None" not in text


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
CASES = [
    ("fig4-rate", G.PARTLY, _set(leaf2__local=ramp(0.99, 8))),
    ("fig4-rate", G.FAILS, _set(leaf2__exploring=same, leaf2__local=same, leaf2__random=same)),
    ("fig4-robots", G.PARTLY, _set(leaf2__local=ramp(0.5, 8))),
    ("fig4-robots", G.FAILS, _set(leaf2__local=ramp(0.99, 8), leaf2__random=ramp(0.99, 8))),
    ("rvb-improves", G.PARTLY, _set(s3__rvb=ramp(0.5, 18))),
    ("rvb-improves", G.FAILS, _set(s1__rvb=ramp(0.86, 18), s2__rvb=ramp(0.7, 18), s3__rvb=ramp(0.5, 18))),
    ("exploring-falls", G.PARTLY, _set(s3__exploring=ramp(0.7, 18))),
    ("exploring-falls", G.FAILS, _set(s1__exploring=ramp(0.7, 18), s3__exploring=ramp(0.7, 18))),
    ("rvb-near-highest", G.PARTLY, _set(s3__rvb=ramp(0.7, 10))),
    ("rvb-near-highest", G.FAILS, _set(s1__rvb=ramp(0.7, 10), s2__rvb=ramp(0.7, 10), s3__rvb=ramp(0.7, 10))),
    ("rvb-fewer-robots", G.PARTLY, _set(s3__rvb=ramp(0.99, 18))),
    ("rvb-fewer-robots", G.FAILS, _set(s1__rvb=ramp(0.99, 18), s2__rvb=ramp(0.99, 18), s3__rvb=ramp(0.99, 18))),
    ("rvb-smaller-spread", G.PARTLY, _set(std={("s3", "rvb"): 140.0})),
    ("rvb-smaller-spread", G.FAILS, _set(std={"rvb": 140.0})),
    ("rvb-less-time", G.PARTLY, _set(time={("s3", "rvb"): 600})),
    ("rvb-less-time", G.FAILS, _set(time={("s1", "rvb"): 600, ("s2", "rvb"): 600, ("s3", "rvb"): 600})),
    ("s4-rate", G.FAILS, _set(s4__rvb=ramp(0.7, 12))),
    ("s4-more-time", G.PARTLY, _set(s4_time=lambda r, rule: 280 if rule == "rvb" else 60)),
    ("s4-more-time", G.FAILS, _set(s4__rvb=ramp(0.7, 12), s4_time=lambda r, rule: 60)),
    ("s4-more-robots", G.PARTLY, _set(s4__rvb=ramp(0.97, 20))),
    ("s4-more-robots", G.FAILS, _set(s4__rvb=ramp(0.97, 10))),
    ("alpha-small", G.PARTLY, _set(alpha_drop={"s4": 0.0})),
    ("alpha-small", G.FAILS, _set(alpha_drop=0.0)),
    ("alpha-large", G.PARTLY, _set(alpha_drop={"s4": 0.0})),
    ("alpha-large", G.FAILS, _set(alpha_drop=0.0)),
    ("alpha-optimum", G.PARTLY, _set(alpha_peak={"s4": 3.0})),
    ("alpha-optimum", G.FAILS, _set(alpha_peak={"s1": 3.0, "s2": 3.0, "s3": 3.0, "s4": 3.0})),
    ("ke-s3", G.PARTLY, _set(ke_best={"s1": 180.0})),
    ("ke-s3", G.FAILS, _set(ke_best={"s3": 90.0})),
    ("ke-s4", G.PARTLY, _set(ke_best={"s1": 30.0})),
    ("ke-s4", G.FAILS, _set(ke_best={"s4": 90.0})),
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


def test_every_multi_part_claim_has_a_partly_case():
    single = {"s4-rate"}  # one part: holds or not, nothing between
    covered = {(c, v) for c, v, _ in CASES}
    for c in C.CLAIMS:
        assert (c.id, G.FAILS) in covered
        assert (c.id, G.PARTLY) in covered or c.id in single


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
    est, lo, hi, _ = S.robots_needed(k, np.full(9, 500), robots, 0.05)
    assert est == 10 and lo <= 10 <= hi <= 12
    # a curve that falls after its best reaches its highest rate at the best, not at its last count
    assert S.plateau(np.array([0.1, 0.9, 0.5]), np.array([3, 4, 5]), 0.05)[0] == 4


def test_robots_needed_for_a_curve_that_rises_and_falls():
    # the reviewer's case: highest at 6 robots (within tol of the best from there), falling after 10
    robots = np.arange(2, 15, 2)
    rates = np.array([0.3, 0.6, 0.9, 0.9, 0.85, 0.8, 0.7])
    assert S.plateau(rates, robots, 0.04)[0] == 6
    assert S.plateau(np.array([[0.3, 0.6, 0.9, 0.9, 0.85, 0.8, 0.7], [0.3, 0.88, 0.9, 0.5, 0.5, 0.5, 0.5]]),
                     robots, 0.04).tolist() == [6, 4]
    est, lo, hi, _ = S.robots_needed(np.round(rates * 500), np.full(7, 500), robots, 0.04, seed=1)
    assert (est, lo, hi) == (6, 6, 6)


def test_each_curve_is_bootstrapped_from_its_own_stream():
    k, n, robots = np.array([100, 430, 450, 460]), np.full(4, 500), np.array([4, 8, 12, 16])
    a = S.robots_needed(k, n, robots, 0.05, seed=S.curve_seed("s1", "rvb"))[3]
    b = S.robots_needed(k, n, robots, 0.05, seed=S.curve_seed("s1", "exploring"))[3]
    again = S.robots_needed(k, n, robots, 0.05, seed=S.curve_seed("s1", "rvb"))[3]
    assert (a == again).all()  # the same curve, the same numbers every run
    # the same data under two curves' seeds: independent draws, so they differ in
    # some draws (a shared seed made them equal in every one)
    assert (a != b).any()
    # the claims' Tables seed by curve
    t = T.Tables.from_frame(table(paper_like()))
    c = t.curve("s2", "rvb")
    assert np.array_equal(K.needed(t, "s2", "rvb")[3], S.robots_needed(
        c.successes, c.trials, c.robots, K.PLATEAU_TOLERANCE, seed=S.curve_seed("s2", "rvb"))[3])
