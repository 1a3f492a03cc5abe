"""``weaverbots embodied`` and ``weaverbots view --embodied``: outputs, resuming, bad input, the views."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from weaverbots.cli import main
from weaverbots.embodied import EmbodiedParams, trace_trial
from weaverbots.embodied.mapping import candidates, log_likelihood
from weaverbots.embodied.plan import EmbodiedPlan, study_points
from weaverbots.embodied.report import ranking
from weaverbots.embodied.study import run_embodied
from weaverbots.embodied.timings import Timings, measure
from weaverbots.plotting.embodied_view import view_data

TINY = EmbodiedPlan(sets=(("s1-like", (1.0,) * 6 + (4.0,) * 5 + (8.0,)),), robots=(4,), rules=("rvb", "local"),
                    trials=3, discrete_trials=100, variation_robots=4, variations=(("alpha", (2.0,)),),
                    variation_sets=("s1-like",), timing_robots=4, timing_trials=1,
                    changes=(("time_limit", 120),))


@pytest.mark.slow
def test_the_study_writes_its_outputs_and_resumes_from_them(tmp_path):
    out = tmp_path / "e"
    res = run_embodied(out, TINY, seed=1, workers=1, figures=False)
    for name in ("embodied.json", "embodied.csv", "report.md", "timings.json", "store-embodied",
                 "store-discrete"):
        assert (out / name).exists(), name
    table = pd.read_csv(out / "embodied.csv", keep_default_na=False)
    assert len(table) == len(study_points(TINY)) == 3  # 2 rules x 1 count, and rvb at alpha=2 (local reads no alpha)
    assert set(table["varied"]) == {"", "alpha=2"}
    data = json.loads((out / "embodied.json").read_text())
    assert data["findings"] == res.findings and data["mapping"]["best"] == res.mapping.best
    assert set(res.mapping.best) == {"s_time", "f_time", "b_time", "capacity"}
    report = (out / "report.md").read_text()
    assert "Fitted mapping: the discrete model with" in report and "## Where the physical defaults come from" in report
    # a rerun reuses every stored point and the timings: the same table
    again = run_embodied(out, TINY, seed=1, workers=1, figures=False)
    pd.testing.assert_frame_equal(res.points, again.points)
    from weaverbots.storage import open_store

    with open_store(out / "store-embodied", readonly=True) as st:
        assert len(st) == 3
    # each embodied row is the sweep of that very point
    first = res.points.iloc[0]
    assert first.embodied_trials == 3 and 0 <= first.embodied_successes <= 3


def test_a_folder_of_something_else_is_refused_before_any_work(tmp_path):
    (tmp_path / "mine.txt").write_text("mine")
    assert main(["embodied", "--out", str(tmp_path), "--quick"]) == 2
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]


@pytest.mark.parametrize("args, field", [
    (["--units", "[]"], "state_units"),
    (["--set", "robot_radius=0.5"], "robot_radius"),
    (["--set", "wheel_speed=-1"], "wheel_speed"),
    (["--set", "f_time=5"], "f_time"),
    (["--set", "nope=1"], "nope"),
    (["--robots", "0"], "robots"),
    (["--rule", "nope"], "rule"),
])
def test_bad_input_is_one_error_line_and_exit_2(tmp_path, capsys, args, field):
    out = tmp_path / "e"
    assert main(["embodied", "--out", str(out), "--quick", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {field}"), err
    assert not (out / "store-embodied").exists()


def test_a_rule_that_returns_no_sector_is_one_error_line(tmp_path, capsys):
    plugin = tmp_path / "bad.py"
    plugin.write_text("import weaverbots as wb\nwb.register_rule('test-no-sector', lambda v, rng, p: None, "
                      "replace=True)\n")
    out = tmp_path / "e"
    assert main(["--plugin", str(plugin), "embodied", "--out", str(out), "--quick", "--quiet", "--rule", "test-no-sector"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: rule 'test-no-sector' returned None; a rule must return a sector's index in 0..11"]


# -- pieces of the study -------------------------------------------------------------------


def test_trip_times_are_read_from_the_events():
    t = measure(EmbodiedParams(state_units=(1.0,) * 6 + (4.0,) * 5 + (8.0,), rule="rvb", robots=6,
                               time_limit=120), 2, seed=3)
    s = t.summary(2.0)
    assert s["scan"]["n"] > 0 and math.isclose(s["scan"]["median_s"], 4.0)  # a full turn at 90 degrees/s
    finished = len(t.out_grip) + len(t.out_back)  # a trip still under way at the trial's end has no time
    assert finished <= t.choices <= finished + 2 * 6
    assert 0 < s["out_grip"]["median_s"] < 20 and s["slots"] == [3] * 12
    assert t.grips == len(t.out_grip) and t.turn_backs + t.stuck == len(t.out_back)


def test_the_mappings_candidates_come_from_the_measured_medians():
    summary = {"scan": {"median_steps": 2.0}, "out_all": {"median_steps": 3.4}, "back": {"median_steps": 2.6}}
    cands, measured = candidates(summary, [3] * 12, 3)
    assert measured == {"s_time": 2.0, "f_time": 3.4, "b_time": 2.6, "capacity": 3}
    assert {c["f_time"] for c in cands} == {2, 3, 4} and {c["b_time"] for c in cands} == {2, 3, 4}
    assert {c["capacity"] for c in cands} == {3, 4} and {c["s_time"] for c in cands} == {2}
    # the likelihood prefers the rates that made the data, and survives rates of 0 and 1
    assert log_likelihood([8, 2], [10, 10], [0.8, 0.2]) > log_likelihood([8, 2], [10, 10], [0.5, 0.5])
    assert math.isfinite(log_likelihood([3], [10], [0.0]))


def test_ranking_finds_a_significant_reversal():
    def row(rule, ke, kd):
        return {"set": "a", "robots": 8, "varied": "", "rule": rule, "embodied_successes": ke,
                "embodied_trials": 100, "embodied_rate": ke / 100, "discrete_successes": kd,
                "discrete_trials": 1000, "discrete_rate": kd / 1000}

    table = pd.DataFrame([row("x", 80, 200), row("y", 20, 800)])
    rank = ranking(table)
    assert rank["cases"] == 1 and rank["same_best"] == 0 and len(rank["reversals"]) == 1
    assert rank["best_differs"][0]["embodied_best"] == "x" and rank["best_differs"][0]["discrete_best"] == "y"


# -- the views -----------------------------------------------------------------------------


def test_the_view_data_carries_the_world_as_it_was(tmp_path):
    p = EmbodiedParams(state_units=(1.0,) * 6 + (4.0,) * 5 + (8.0,), rule="rvb", robots=5, time_limit=60)
    tr = trace_trial(p, seed=1)
    d = view_data(tr, "leaf12")
    import base64

    x = np.frombuffer(base64.b64decode(d["embodied"]["x"]), dtype="<f4").reshape(tr.steps, 5)
    # a quarter turn clockwise, in units of the larger semi-axis: world (x, y) is view (y, -x)
    assert np.allclose(x, np.asarray(tr.y) / 0.9, equal_nan=True, atol=1e-6)
    assert d["steps"] == tr.steps and len(d["embodied"]["times"]) == tr.steps
    assert np.allclose(d["embodied"]["objects"][0], [0.0, -1.0], atol=1e-4)  # sector 0 at the bottom


def test_view_embodied_writes_html_and_refuses_a_chart(tmp_path, capsys):
    out = tmp_path / "trial.html"
    assert main(["view", "--embodied", "--scenario", "s1", "--rule", "rvb", "--robots", "4", "--set",
                 "time_limit=40", "--set", "robot_radius=0.04", "--out", str(out)]) == 0
    text = out.read_text()
    assert '"embodied":' in text and "weaverbots-data" in text
    assert main(["view", "--embodied", "--scenario", "s1", "--rule", "rvb", "--robots", "4",
                 "--out", str(tmp_path / "t.png")]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith("error: out:")


@pytest.mark.slow
def test_view_embodied_writes_an_mp4(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "trial.mp4"
    assert main(["view", "--embodied", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--set",
                 "time_limit=20", "--max-frames", "8", "--out", str(out)]) == 0
    assert out.stat().st_size > 1000 and out.read_bytes()[4:8] == b"ftyp"


CHROMIUM = Path("/usr/bin/chromium")


@pytest.mark.browser
@pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium at /usr/bin/chromium")
@pytest.mark.slow
def test_the_embodied_player_shows_the_robots_where_the_physics_put_them(tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    p = EmbodiedParams(state_units=(1.0,) * 6 + (4.0,) * 5 + (8.0,), rule="rvb", robots=6, time_limit=80)
    tr = trace_trial(p, seed=2)
    from weaverbots.plotting.embodied_view import render_embodied

    path = render_embodied(tr, tmp_path / "t.html")
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=["--headless", "--no-sandbox",
                                                                         "--disable-gpu"])
        page = browser.new_page()
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.goto(path.resolve().as_uri())
        page.wait_for_function("window.weaverbotsView && window.weaverbotsView.ready", timeout=20_000)
        f = tr.steps // 2
        page.evaluate(f"window.weaverbotsView.setStep({f})")
        shown = page.evaluate("window.weaverbotsView.robotPositions()")
        states = page.evaluate("window.weaverbotsView.robotStates()")
        label = page.text_content("#step-label")
        browser.close()
    assert errors == []
    assert states == ["-SFWB"[s] for s in tr.state[f]]
    for r, xy in enumerate(shown):
        if tr.state[f, r] == 0:
            assert xy is None
        else:
            assert np.allclose(xy, [tr.y[f, r] / 0.9, -tr.x[f, r] / 0.9], atol=1e-5)
    assert label.startswith(f"t = {tr.times[f]:.1f} s")


def test_timings_merge():
    a, b = Timings(scan=[1.0], trials=1, choices=2), Timings(scan=[2.0], trials=2, choices=3, slots=(3,))
    m = a.merge(b)
    assert m.scan == [1.0, 2.0] and m.trials == 3 and m.choices == 5 and m.slots == (3,)


@pytest.mark.slow
def test_embodied_rows_are_the_same_on_two_processes_and_on_dask():
    """A sweep's rows depend on nothing but the points and the seed: not on workers, chunks or where."""
    distributed = pytest.importorskip("distributed")
    from weaverbots.experiments import run_sweep

    pts = [("leaf12", EmbodiedParams(state_units=(1.0,) * 6 + (4.0,) * 5 + (8.0,), rule=r, robots=4,
                                     time_limit=60)) for r in ("rvb", "rvb-wait")]
    cols = ["successes", "completion_rate", "time_mean", "finish_counts", "point_seed"]
    serial = run_sweep(pts, 6, 3, workers=1, engine="embodied")[cols]
    spread = run_sweep(pts, 6, 3, workers=2, engine="embodied", chunk_trials=4)[cols]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=2, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=40) as cluster:
        remote = run_sweep(pts, 6, 3, scheduler=cluster.scheduler_address, engine="embodied", chunk_trials=2)[cols]
    pd.testing.assert_frame_equal(serial, spread)
    pd.testing.assert_frame_equal(serial, remote)


def test_the_time_sentence_is_computed_over_one_set_of_points():
    """Its three numbers come from the points with successes in both worlds, and a negative gap is
    shorter: it said "-9.5 model steps longer (131 against 127)" from three different sets of rows."""
    import math

    from weaverbots.embodied.report import time_sentence

    nan = math.nan
    main = pd.DataFrame({"embodied_time": [120.0, 140.0, 200.0, nan], "discrete_time": [130.0, 150.0, nan, 90.0],
                         "time_difference_low": [-15.0, -12.0, nan, nan], "time_difference_high": [-5.0, -8.0, nan, nan]})
    assert time_sentence(main) == ("Completion takes 10.0 model steps shorter on average embodied (130 against 140 "
                                   "steps, means over the 2 points with successes in both worlds); significantly "
                                   "longer (95% Welch interval) at 0 points, shorter at 2.")
    assert time_sentence(main.iloc[2:]) == ("No point has successes in both worlds: their completion times are "
                                            "not compared.")

