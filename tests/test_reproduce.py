"""The paper reproduction: the quick study end to end, and the verdict logic on
made-up results whose answer is known."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from weaverbots.cli import main
from weaverbots.reproduce import claims as C
from weaverbots.reproduce.report import FIGURES
from weaverbots.reproduce.study import StudyPlan, fixed_random_order, study_points


# -- verdict logic on synthetic tables -------------------------------------------

ROBOTS = list(range(3, 21))


def rows(scenario, rule, rates, times=None, stds=None, layout="leaf", alpha=1.0, ke_base=180.0, robots=ROBOTS):
    out = []
    for i, r in enumerate(robots):
        rate = rates(r) if callable(rates) else rates[i]
        out.append(dict(scenario=scenario, rule=rule, robots=r, layout_label=layout, alpha=alpha,
                        ke_base=ke_base, completion_rate=rate, ci_low=max(0, rate - .04),
                        ci_high=min(1, rate + .04), trials=500, successes=int(rate * 500),
                        time_mean=(times(r) if callable(times) else 200.0) if times is not None else 200.0,
                        time_std=(stds(r) if callable(stds) else stds) if stds is not None else 100.0))
    return out


def ramp(top, at):
    """Rate rising linearly from 0 at 3 robots to ``top`` at ``at`` robots, flat after."""
    return lambda r: top * min(1.0, (r - 3) / (at - 3))


def paper_like():
    """A table shaped as the paper describes it: every claim should hold."""
    data = []
    data += rows("leaf2", "exploring", ramp(0.99, 8))
    data += rows("leaf2", "local", ramp(0.5, 8))
    data += rows("leaf2", "random", ramp(0.3, 15))
    for s, ex_top, rv_at in (("s1", 0.85, 12), ("s2", 0.7, 10), ("s3", 0.55, 10)):
        data += rows(s, "exploring", ramp(ex_top, 17), times=lambda r: 250.0, stds=140.0)
        data += rows(s, "rvb", ramp(0.98, rv_at), times=lambda r: 220.0, stds=90.0)
    data += rows("s4", "exploring", ramp(0.7, 14), times=lambda r: 120.0, stds=80.0)
    data += rows("s4", "rvb", ramp(0.97, 16), times=lambda r: 170.0, stds=90.0)
    # Fig. 14: advantage peaks at alpha 1 (1.5 in s4)
    for s in ("s1", "s2", "s3", "s4"):
        peak = 1.5 if s == "s4" else 1.0
        base = [d for d in data if d["scenario"] == s and d["rule"] == "exploring" and d["robots"] == 12][0]
        for a in (0.25, 0.5, 1.0, 1.5, 2.0, 3.0):
            rate = min(1.0, base["completion_rate"] + 0.3 - 0.25 * abs(np.log2(a / peak)))
            data += rows(s, "rvb", [rate], alpha=a, robots=[12])
        # Fig. 15: best KeBase 180 in s3, 90 in s1/s2, 60 in s4
        best = {"s1": 90, "s2": 90, "s3": 180, "s4": 60}[s]
        for k in (10.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0):
            rate = 0.95 - 0.004 * abs(k - best)
            data += rows(s, "rvb", [rate], ke_base=k, robots=[12])
    # layout: advantage only under leaf
    for s in ("s1", "s2", "s3", "s4"):
        for lay in ("shuffled", "fixed-random"):
            data += rows(s, "exploring", ramp(0.6, 15), layout=lay)
            data += rows(s, "rvb", ramp(0.6, 15), layout=lay)
    df = pd.DataFrame(data)
    # rows with default alpha/ke_base at 12 robots appear several times: keep the curve's
    return df.drop_duplicates(["scenario", "rule", "robots", "layout_label", "alpha", "ke_base"])


def by_claim(df):
    return {v.claim: v for v in C.all_verdicts(df, 12)}


def test_every_claim_holds_on_paper_like_results():
    got = by_claim(paper_like())
    bad = {k: (v.verdict, v.measured) for k, v in got.items() if v.verdict != C.HOLDS}
    assert bad == {}


def test_claims_fail_when_rvb_is_no_better():
    df = paper_like()
    for s in ("s1", "s2", "s3"):
        ex = df[(df.scenario == s) & (df.rule == "exploring") & (df.layout_label == "leaf")
                & (df.alpha == 1.0) & (df.ke_base == 180.0)].set_index("robots")
        m = (df.scenario == s) & (df.rule == "rvb") & (df.alpha == 1.0) & (df.ke_base == 180.0) & (df.layout_label == "leaf")
        df.loc[m, "completion_rate"] = ex.loc[df.loc[m, "robots"], "completion_rate"].to_numpy() * 0.9
    got = by_claim(df)
    assert got["rvb-near-highest"].verdict == C.FAILS
    assert got["fig4"].verdict == C.HOLDS  # untouched


def test_exploring_falls_partly_when_thresholds_missed():
    df = paper_like()
    m = (df.scenario == "s3") & (df.rule == "exploring")
    df.loc[m, "completion_rate"] = df.loc[m, "completion_rate"] * (0.7 / 0.55)  # best 0.70, not < 0.6
    v = C.exploring_falls(df)
    assert v.verdict == C.PARTLY and "s3 0.70" in v.measured


def test_fig4_fails_when_exploring_is_poor():
    df = paper_like()
    m = (df.scenario == "leaf2") & (df.rule == "exploring")
    df.loc[m, "completion_rate"] = 0.2
    assert C.fig4(df).verdict == C.FAILS


def test_robots_to_reach_plateau():
    c = pd.DataFrame({"robots": [3, 4, 5, 6, 7], "completion_rate": [0.1, 0.9, 0.5, 0.93, 0.95]})
    assert C.robots_to_reach(c) == 6  # 0.9 at 4 dips after, so the plateau starts at 6


def test_alpha_optimum_detects_wrong_peak():
    df = paper_like()
    at12 = (df.rule == "rvb") & (df.robots == 12) & (df.ke_base == 180.0)
    df.loc[at12, "completion_rate"] = 0.5
    df.loc[at12 & (df.alpha == 3.0), "completion_rate"] = 1.0  # now alpha 3 is best everywhere
    v = C.alpha_optimum(df, 12)
    assert v.verdict == C.FAILS


def test_layout_claim_fails_when_advantage_everywhere():
    df = paper_like()
    m = (df.rule == "rvb") & (df.layout_label != "leaf")
    df.loc[m, "completion_rate"] = 1.0
    assert C.layout_dependence(df).verdict == C.FAILS


# -- the study -----------------------------------------------------------------


def test_study_points_are_unique_and_cover_the_figures():
    pts = study_points(StudyPlan())
    keys = [(p.params.canonical_json(), p.layout_label) for p in pts]
    assert len(keys) == len(set(keys))
    leaf2 = [p for p in pts if p.scenario == "leaf2"]
    assert {p.params.rule for p in leaf2} == {"random", "local", "exploring"}
    assert sorted({p.params.robots for p in leaf2}) == list(range(3, 21))
    alphas = {p.params.alpha for p in pts if p.params.rule == "rvb" and p.params.robots == 12}
    assert {0.25, 1.0, 3.0} <= alphas


def test_fixed_random_order_is_a_fixed_permutation():
    a, b = fixed_random_order("s3"), fixed_random_order("s3")
    assert a == b and sorted(a) == sorted([1, 1, 3, 3, 5, 5, 8, 8, 8, 12, 12, 12, 15, 15, 18])


def test_quick_reproduction_end_to_end(tmp_path, capsys):
    out = tmp_path / "rep"
    code = main(["reproduce", "--out", str(out), "--quick", "--trials", "16", "--json"])
    got = json.loads(capsys.readouterr().out)
    assert code == 0
    for stem, _ in FIGURES.values():
        for ext in ("png", "svg"):
            f = out / f"{stem}.{ext}"
            assert f.is_file() and f.stat().st_size > 5000, f
    report = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    verdicts = got["verdicts"]
    assert len(verdicts) == 14
    for v in verdicts:
        assert v["statement"] in report and v["verdict"] in C.__dict__.values()
    assert page.count("data:image/png;base64,") == len(FIGURES)
    assert "http://" not in page and "https://" not in page
    assert got["computed"] == got["points"] and got["reused"] == 0
    # a rerun reuses every point from the store
    code = main(["reproduce", "--out", str(out), "--quick", "--trials", "16", "--json"])
    again = json.loads(capsys.readouterr().out)
    assert code == 0 and again["reused"] == again["points"] and again["computed"] == 0
    assert [v["measured"] for v in again["verdicts"]] == [v["measured"] for v in verdicts]


def test_reproduce_bad_input(tmp_path, capsys):
    code = main(["reproduce", "--out", str(tmp_path / "x"), "--trials", "0"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: trials") and "0" in err
    assert not (tmp_path / "x").exists()
