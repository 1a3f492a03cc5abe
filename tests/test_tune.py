"""weaverbots tune: the search space, objectives, resuming after kill -9, Dask, bad input."""

from __future__ import annotations

import json
import math
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from weaverbots.cli import main
from weaverbots.experiments import expand_grid, run_sweep
from weaverbots.statistics import wilson_interval
from weaverbots.tuning import parse_space, tune
from weaverbots.tuning.confirm import compare
from weaverbots.tuning.objectives import Estimate

SPACE = ["alpha=0.25..3", "ke_base=10..180"]


# -- pieces -------------------------------------------------------------------


def test_space_forms():
    a, k, w, lay = parse_space(["alpha=0.25..3:log", "ke_base=10..180", "w_time=50..300",
                                "layout=leaf,shuffled"])
    assert (a.kind, a.low, a.high, a.log) == ("float", 0.25, 3.0, True)
    assert (k.kind, k.log) == ("float", False)
    assert (w.kind, w.low, w.high) == ("int", 50, 300)  # an integer parameter stays whole
    assert (lay.kind, lay.choices) == ("categorical", ("leaf", "shuffled"))
    assert parse_space(["alpha=1..2:int"])[0].kind == "int"


def test_objective_estimates_on_constructed_rows():
    from weaverbots.tuning.objectives import OBJECTIVES

    a = {"successes": 40, "trials": 50, "time_mean": 200.0, "time_std": 30.0, "time_limit": 600}
    b = {"successes": 0, "trials": 50, "time_mean": math.nan, "time_std": math.nan, "time_limit": 600}
    rate = OBJECTIVES["rate"].estimate([a, b])
    assert (rate.value, rate.successes, rate.trials) == (0.4, 40, 100)
    assert (rate.low, rate.high) == pytest.approx(wilson_interval(40, 100))
    assert math.isnan(OBJECTIVES["time"].estimate([a, b]).value)  # a point without success: undefined
    t = OBJECTIVES["time"].estimate([a])
    assert t.value == 200.0 and t.se == pytest.approx(30.0 / math.sqrt(40))
    r = OBJECTIVES["restricted-time"].estimate([a, b])
    assert r.value == pytest.approx(((40 * 200 + 10 * 600) / 50 + 600) / 2)
    assert r.low < r.value < r.high
    # two spread successes: the normal interval would reach below 0 steps; it stops at 0
    few = {"successes": 2, "trials": 50, "time_mean": 245.7, "time_std": 197.0, "time_limit": 600}
    f = OBJECTIVES["time"].estimate([few])
    assert f.se == pytest.approx(197.0 / math.sqrt(2)) and f.value - 1.96 * f.se < 0
    assert f.low == 0.0 and f.high == pytest.approx(245.7 + 1.959964 * 197.0 / math.sqrt(2), rel=1e-5)


def test_compare_rates_with_fishers_exact_test():
    def est(s, n):
        return Estimate(s / n, math.nan, *wilson_interval(s, n), s, n)

    from weaverbots.tuning.objectives import OBJECTIVES

    rate = OBJECTIVES["rate"]
    assert compare(rate, est(1000, 1000), est(1000, 1000)) == 1.0
    assert compare(rate, est(990, 1000), est(985, 1000)) > 0.05  # within noise
    assert compare(rate, est(990, 1000), est(900, 1000)) < 1e-10


def test_a_candidate_without_a_standard_error_is_not_tested_rather_than_worse(monkeypatch):
    # A constructed confirmation of the time objective: the best (40
    # successes), one candidate with a single success (its time has no
    # standard error, so no z-test) and one clearly slower (40 successes).
    import types

    import pandas as pd

    from weaverbots.cli.tune import _summary, _table
    from weaverbots.tuning import confirm as cf
    from weaverbots.tuning.objectives import OBJECTIVES

    rows = {1.0: {"successes": 40, "trials": 50, "time_mean": 200.0, "time_std": 30.0, "time_limit": 600},
            2.0: {"successes": 1, "trials": 50, "time_mean": 250.0, "time_std": math.nan, "time_limit": 600},
            3.0: {"successes": 40, "trials": 50, "time_mean": 400.0, "time_std": 30.0, "time_limit": 600}}
    spec = types.SimpleNamespace(seed=0, objectives=(OBJECTIVES["time"],), points=lambda v: [v["alpha"]])
    cands = [{"number": i, "values": {"alpha": a}, "tuned": [100.0 + i]} for i, a in enumerate(rows)]
    monkeypatch.setattr(cf, "select", lambda tuner, top, budget=None: cands)
    monkeypatch.setattr(cf, "evaluate", lambda flat, trials, seed, **kw: [[rows[a] for a in pts] for pts in flat])
    table = cf.confirm([types.SimpleNamespace(spec=spec)], top=3, trials=50)[0].table
    verdict = dict(zip(table.alpha, table.verdict))
    assert verdict == {1.0: "best", 2.0: "not tested", 3.0: "worse"}
    assert not table[table.alpha == 2.0].indistinguishable.iloc[0]
    assert math.isnan(table[table.alpha == 2.0].p_holm.iloc[0])

    res = types.SimpleNamespace(
        spec={"objectives": ["time"], "space": [{"name": "alpha"}], "trials": 50}, confirmed=table,
        best=table[table.best].iloc[0].to_dict(), importances={}, confirm_trials=50, confirm_seed=1,
        trials=pd.DataFrame({"state": ["complete"] * 3}), computed_now=3)
    shown = [c._cells for c in _table(res).columns]
    assert shown[-1] == ["best", "not tested", "worse"]
    line = _summary(res)[0]
    assert "0 of the other 2 candidates not distinguishable" in line
    assert "1 not tested (no standard error of the time: fewer than two successes)" in line


# -- studies --------------------------------------------------------------------


def _key(res):
    """Every evaluation and every confirmed candidate, NaN as None (NaN != NaN)."""
    def plain(df):
        return [{k: None if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
                for r in df.to_dict(orient="records")]

    return plain(res.trials), plain(res.confirmed)


@pytest.mark.slow
def test_tune_finds_the_dense_grids_best_within_its_interval():
    # A small case of the must-show: one dimension, 16 evaluations,
    # against a grid of every 10 degrees; seeds fixed, so this is deterministic.
    res = tune("s3", "rvb", 8, ["ke_base=10..180"], budget=16, trials=200, seed=4, confirm_top=3,
               confirm_trials=400, workers=1)
    grid = run_sweep(expand_grid("s3", "rvb", 8, {"ke_base": list(range(10, 181, 10))}), 400, 4, workers=1)
    best = grid.loc[grid.completion_rate.idxmax()]
    assert res.best["rate"] >= best.ci_low, (res.best, best.to_dict())
    assert len(res.trials) == 16 and (res.trials.state == "complete").all()


@pytest.mark.slow
def test_answer_does_not_depend_on_workers():
    kw = dict(budget=10, trials=60, seed=2, batch=4, confirm_top=2, confirm_trials=60)
    one = tune("s1", "rvb", 6, SPACE, workers=1, **kw)
    two = tune("s1", "rvb", 6, SPACE, workers=2, **kw)
    assert _key(one) == _key(two)


@pytest.mark.slow
def test_pareto_study_writes_its_front_and_a_rerun_reuses_everything(tmp_path):
    out = tmp_path / "pareto"
    kw = dict(objectives=["rate", "restricted-time"], budget=10, trials=60, seed=1, batch=5, confirm_top=4,
              confirm_trials=60, out=out, workers=1)
    res = tune("s2", "rvb", 8, SPACE, **kw)
    t = res.confirmed
    assert t.pareto.any()
    for _, a in t[t.pareto].iterrows():  # no confirmed front member is dominated by another candidate
        assert not ((t.rate >= a.rate) & (t["restricted-time"] <= a["restricted-time"])
                    & ((t.rate > a.rate) | (t["restricted-time"] < a["restricted-time"]))).any()
    for name in ("history", "slices", "slice2d", "pareto"):
        assert (out / f"{name}.png").stat().st_size > 0 and (out / f"{name}.svg").stat().st_size > 0
    again = tune("s2", "rvb", 8, SPACE, figures=False, **kw)
    assert again.computed_now == 0 and _key(again) == _key(res)
    saved = json.loads((out / "result.json").read_text())
    assert saved["evaluations"] == 10 and saved["spec"]["objectives"] == ["rate", "restricted-time"]


def test_a_study_without_any_value_says_so(capsys):
    # 2 robots never finish (n0 = 3): the mean time is undefined everywhere.
    args = ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "2", "--space", SPACE[0], "--objective",
            "time", "--budget", "4", "--batch", "4", "--trials", "10", "--workers", "1"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "no evaluation gave a value for time" in out and "4 without a value" in out


def _count(db, state: str) -> int:
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=0.1)
        try:
            return con.execute("SELECT count(*) FROM trials WHERE state = ?", (state,)).fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:  # not created yet, or locked for a moment
        return 0


@pytest.mark.slow
def test_kill_9_then_rerun_ends_as_an_uninterrupted_run(tmp_path):
    # The slow reference engine, so that the study is still running when it
    # is killed, triggered by its own record: after the first batch is in it.
    out = tmp_path / "killed"
    args = ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "6", "--space", SPACE[0], "--space",
            SPACE[1], "--budget", "8", "--batch", "4", "--trials", "20", "--seed", "5", "--confirm-top", "2",
            "--confirm-trials", "20", "--workers", "1", "--no-figures", "--json"]
    proc = subprocess.Popen([sys.executable, "-c", "from weaverbots.cli import main; main()", *args,
                             "--engine", "reference", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    db = out / "study.sqlite3"
    deadline = time.monotonic() + 60
    while _count(db, "COMPLETE") < 4:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert 4 <= _count(db, "COMPLETE") < 8  # killed midway
    assert main(args + ["--engine", "reference", "--out", str(out)]) == 0
    assert main(args + ["--out", str(tmp_path / "whole")]) == 0  # fast engine: identical outcomes
    killed = json.loads((out / "result.json").read_text())
    whole = json.loads((tmp_path / "whole" / "result.json").read_text())
    assert killed["best"] == whole["best"] and killed["confirmed"] == whole["confirmed"]
    assert (out / "trials.csv").read_text() == (tmp_path / "whole" / "trials.csv").read_text()


@pytest.mark.slow
def test_tune_on_dask_equals_local():
    distributed = pytest.importorskip("distributed")
    kw = dict(budget=8, trials=40, seed=3, batch=4, confirm_top=2, confirm_trials=40)
    local = tune("s3", "rvb", 8, SPACE, workers=1, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=40) as cluster:
        remote = tune("s3", "rvb", 8, SPACE, scheduler=cluster.scheduler_address, **kw)
    assert _key(remote) == _key(local)


# -- bad input ------------------------------------------------------------------


BASE = ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "6", "--trials", "20"]


@pytest.mark.parametrize("extra, field", [
    (["--space", "speed=1..2"], "speed"),                         # unknown parameter
    (["--space", "alpha=2..1"], "alpha"),                         # empty range
    (["--space", "alpha=1..1"], "alpha"),
    (["--space", "alpha=0.5,1,2"], "alpha"),                      # a list for a numeric field
    (["--space", "layout=leaf..shuffled"], "layout"),             # a range for a name
    (["--space", "ke_base=10..200"], "ke_base"),                  # beyond the model's (0, 180]
    (["--space", "alpha=0..3:log"], "alpha"),
    (["--space", "alpha=1..3:cubic"], "alpha"),
    (["--space", "alpha=1..3", "--budget", "0"], "budget"),
    (["--space", "alpha=1..3", "--objective", "speed"], "objective"),
    (["--space", "alpha=1..3", "--set", "alpha=2"], "alpha"),      # fixed and tuned
    (["--space", "alpha=1..3", "--space", "alpha=1..2"], "alpha"),
    (["--space", "robots=3..9"], "robots"),
    (["--space", "alpha=1..3", "--scheduler", "tcp://127.0.0.1:1"], "scheduler"),  # nothing listens there
    (["--space", "tune_step=0..3"], "tune_step"),                 # rvb does not read it: only noise to tune
    (["--space", "alpha=1..3", "--set", "wait_gamma=0.5"], "wait_gamma"),
])
def test_bad_input_is_one_error_line_and_nothing_written(tmp_path, capsys, extra, field):
    out = tmp_path / "never"
    assert main(BASE + extra + ["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {field}")
    assert not out.exists()


@pytest.mark.slow
def test_refuses_a_foreign_folder_and_a_study_of_other_settings(tmp_path, capsys):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(BASE + ["--space", "alpha=1..3", "--out", str(foreign)]) == 2
    assert capsys.readouterr().err.startswith("error: out:")
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    out = tmp_path / "study"
    small = ["--space", "alpha=1..3", "--budget", "4", "--batch", "4", "--confirm-top", "1", "--confirm-trials",
             "20", "--workers", "1", "--no-figures", "--json"]
    assert main(BASE + small + ["--out", str(out)]) == 0
    capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(BASE[:-1] + ["40"] + small + ["--out", str(out)]) == 2  # other trials per evaluation
    assert "other settings (trials 20 there, 40 here)" in capsys.readouterr().err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


# -- generated scenarios, the conjecture, calibration ----------------------------


def test_generated_scenarios_are_deterministic_and_within_their_ranges():
    from weaverbots.scenarios.generate import generate_scenario, generate_scenarios, ratio_of

    scens = generate_scenarios(6, seed=1)
    assert [s.overrides for s in scens] == [s.overrides for s in generate_scenarios(6, seed=1)]
    ratios = [ratio_of(s.overrides["state_units"]) for s in scens]
    edges = np.geomspace(2, 50, 7)
    assert all(lo <= r <= hi for r, lo, hi in zip(ratios, edges[:-1], edges[1:] + 0.01))  # one per slice
    for s in scens + [generate_scenario(k) for k in range(20)]:
        u = s.overrides["state_units"]
        assert 3 <= len(set(u)) <= 10 and 10 <= len(u) <= 30 and min(u) == 1.0
        assert u.count(max(u)) == 1 and 2 <= max(u) <= 50
        s.params(rule="rvb", robots=8)  # a valid scenario
    g = generate_scenario(7, levels=4, ratio=12.5, objects=20)
    assert len(set(g.overrides["state_units"])) == 4 and max(g.overrides["state_units"]) == 12.5
    from weaverbots.errors import ParameterError

    for bad in ({"levels": 11}, {"ratio": 1.5}, {"objects": 9}, {"levels": 2.5}):
        with pytest.raises(ParameterError):
            generate_scenario(0, **bad)


@pytest.mark.slow
def test_proportionality_verdicts_on_constructed_optima():
    import pandas as pd

    from weaverbots.tuning.conjecture import fit

    # Log-normal scatter of 0.3 around each law; fixed seed, so each verdict
    # is the one its law should give (the 95% intervals cover as expected here).
    rng = np.random.default_rng(1)
    ratio = np.geomspace(2, 50, 16)
    noise = np.exp(rng.normal(0, 0.3, ratio.size))
    cases = {"holds": 3.0 * ratio * noise, "partly holds": 40 * ratio ** 0.4 * noise,
             "does not hold": 60 * noise, "inconclusive": 60 * np.exp(rng.normal(0, 6, ratio.size))}
    for verdict, ke in cases.items():
        t = fit(pd.DataFrame({"layout": "x", "ratio": ratio, "ke_base": ke,
                              "scenario": [f"g{i}" for i in range(ratio.size)]}), "x")
        assert t["verdict"] == verdict, (verdict, t)


def test_conjecture_slope_interval_counts_a_scenario_once_whatever_its_robot_counts():
    import pandas as pd

    from weaverbots.tuning.conjecture import fit

    # The same optima measured at two robot counts (rows repeated per
    # scenario) carry no more information about the slope than one count:
    # standard errors clustered by scenario keep the interval about as wide
    # (only the small-sample factors differ, under 5%), where rows counted
    # as independent would narrow it by about sqrt(2).
    rng = np.random.default_rng(2)
    ratio = np.geomspace(2, 50, 10)
    ke = 20 * ratio ** 0.5 * np.exp(rng.normal(0, 0.4, ratio.size))
    once = pd.DataFrame({"layout": "x", "ratio": ratio, "ke_base": ke, "scenario": [f"g{i}" for i in range(10)]})
    twice = pd.concat([once, once], ignore_index=True)
    a, b = fit(once, "x"), fit(twice, "x")
    assert (b["n"], b["clusters"]) == (20, 10)
    assert b["slope"] == pytest.approx(a["slope"], abs=1e-12)
    width = lambda t: t["slope_high"] - t["slope_low"]  # noqa: E731
    assert width(b) == pytest.approx(width(a), rel=0.05)
    # Two scenarios are too few clusters for a test.
    two = once[once.scenario.isin(["g0", "g9"])]
    assert fit(pd.concat([two, two]), "x")["verdict"] == "not testable"


@pytest.mark.slow
def test_conjecture_study_writes_optima_report_and_figure(tmp_path):
    from weaverbots.tuning.conjecture import ConjecturePlan, run_conjecture

    plan = ConjecturePlan(scenarios=("s1", "s3"), generated=1, robots=(8,), orders=2, budget=4, batch=4,
                          trials=30, confirm_top=2, confirm_trials=30)
    res = run_conjecture(tmp_path / "cj", plan, seed=1, workers=1)
    assert len(res.optima) == 6 and set(res.optima.layout) == {"leaf", "random"}
    assert ((res.optima.ke_low <= res.optima.ke_base) & (res.optima.ke_base <= res.optima.ke_high)).all()
    saved = json.loads((tmp_path / "cj" / "optima.json").read_text())
    assert [r["ke_base"] for r in saved["optima"]] == list(res.optima.ke_base)
    text = (tmp_path / "cj" / "report.md").read_text()
    for t in res.tests:
        assert f"## Layout {t['layout']}: the claim {t['verdict']}" in text
    assert (tmp_path / "cj" / "ke_vs_ratio.svg").stat().st_size > 0


@pytest.mark.slow
def test_calibration_search_and_confirmation_with_a_scoring_hook(tmp_path):
    # A constructed scoring hook with a known answer: claim "wait" holds when
    # w_time >= 200, "reset" when reset_wait is on, "never" never.
    from weaverbots.tuning.calibration import calibrate

    def hook(overrides, seed, trials, layout_seed):
        v = {"wait": "holds" if overrides["w_time"] >= 200 else "does not hold",
             "reset": "holds" if overrides["reset_wait"] else "partly holds", "never": "inconclusive"}
        return sum({"holds": 1, "partly holds": 0.5}.get(x, 0) for x in v.values()), v

    res = calibrate(tmp_path / "cal", hook, ["capacity", "w_time", "alpha", "reset_wait"], budget=16, trials=10,
                    orders=1, confirm_top=2, confirm_trials=10)
    assert res.never == ["never"]
    assert res.json["defaults"]["score"] == 0.5  # w_time 150, reset_wait off
    assert res.best["score"] == 2.0 and set(res.gained) == {"wait", "reset"}
    assert res.distance["w_time"]["changed"] and res.best["w_time"] >= 200
    text = (tmp_path / "cal" / "calibration.md").read_text()
    assert "wait, reset" in text or "reset, wait" in text
    assert "score (selection)" in text and "score (confirmation)" in text and "(chosen)" in text


def test_calibration_chooses_on_selection_data_never_on_the_confirmation(tmp_path):
    # A hook whose claim "x" holds for the largest w_time on the search and the
    # selection data, but for the smallest on the confirmation's fresh orders:
    # the candidate best only on the confirmation must not be chosen.
    from weaverbots.tuning.calibration import calibrate
    from weaverbots.tuning.study import confirm_seed

    calls = []

    def hook(overrides, seed, trials, layout_seed):
        calls.append((seed, layout_seed, overrides["w_time"]))
        w = overrides["w_time"]
        fresh = seed == confirm_seed(0)
        good = (300 - w if fresh else w) / 240  # 0..1 over the plausible range 60..300
        return good, {"x": "holds" if good > 0.5 else "does not hold"}

    res = calibrate(None, hook, ["w_time"], budget=12, trials=10, orders=1, confirm_top=4, confirm_trials=10)
    table = res.candidates[res.candidates.number.notna()]
    assert len(table) == 4
    chosen = table[table.chosen].iloc[0]
    assert chosen.score_select == table.score_select.max()  # the best on the selection data
    # the confirmation's seed scored only the chosen candidate and the defaults, once each
    fresh = [c for c in calls if c[0] == confirm_seed(0) and c[1] == 3]
    assert sorted(w for _, _, w in fresh) == sorted([150, chosen.w_time])
    assert {(s, o) for s, o, _ in calls} == {(0, 1), (res.json["selection"]["seed"], 2), (confirm_seed(0), 3)}
    # had the confirmation chosen, it would have taken the smallest w_time: the hook says so
    assert chosen.w_time == table.w_time.max() and table.w_time.min() < chosen.w_time
    assert hook({"w_time": table.w_time.min()}, confirm_seed(0), 10, 3)[0] > res.best["score"]


def test_calibration_hook_scores_the_reproductions_verdicts():
    from weaverbots.calibrate import claims_hook
    from weaverbots.reproduce.claims import CLAIMS

    score, verdicts = claims_hook(workers=1)({"w_time": 120}, 0, 10, 3)
    assert set(verdicts) == {c.id for c in CLAIMS}
    # an inconclusive claim, like one that does not hold, scores nothing
    assert score == sum({"holds": 1.0, "partly holds": 0.5}.get(v, 0.0) for v in verdicts.values())


@pytest.mark.parametrize("extra, field", [
    (["--budget", "3"], "budget"),                                  # --budget without --calibrate
    (["--calibrate", "--budget", "0"], "budget"),
    (["--calibrate", "--set", "w_time=100"], "set"),
])
def test_reproduce_calibrate_bad_input(tmp_path, capsys, extra, field):
    out = tmp_path / "never"
    assert main(["reproduce", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {field}")
    assert not out.exists()


@pytest.mark.slow
def test_an_edited_plugins_rule_is_another_study(tmp_path, capsys):
    """A tuning study of a user's rule is keyed by the rule's code: after the plugin file changes, its
    folder is refused, never answered with the older code's scores (it was, silently)."""
    plugin = tmp_path / "mine.py"
    plugin.write_text("import weaverbots as wb\n\n\n@wb.register_rule('tuned-mine', replace=True)\n"
                      "def mine(values, rng, params):\n    return 0\n")
    args = ["tune", "--scenario", "s3", "--rule", "tuned-mine", "--robots", "12", "--space", "alpha=0.5..2",
            "--trials", "10", "--budget", "2", "--batch", "2", "--confirm-top", "1", "--confirm-trials", "10",
            "--no-figures", "--workers", "1", "--json", "--out", str(tmp_path / "study")]
    assert main(["--plugin", str(plugin)] + args) == 0
    capsys.readouterr()
    assert main(["--plugin", str(plugin)] + args) == 0  # the same code: its own study, resumed
    capsys.readouterr()
    plugin.write_text(plugin.read_text().replace("return 0", "return 1"))
    assert main(["--plugin", str(plugin)] + args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: out:") and 'other settings (rule_code "plugin mine.py:' in err, err
