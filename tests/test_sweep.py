"""Sweeps: honest rows, the same numbers however the work is spread, the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

import weaverbots as wb
from weaverbots.cli import main
from weaverbots.engines import run_point, run_trials
from weaverbots.experiments import SweepProgress, expand_grid, run_sweep, sweep
from weaverbots.model import TrialBatch
from weaverbots.params import names
from weaverbots.rng import point_seed

#: The command line, run as a separate process.
CLI = [sys.executable, "-c", "from weaverbots.cli import main; main()"]
#: Small, so that the tests are quick on the reference engine too.
TRIALS = 16
MEASURES = ["successes", "completion_rate", "ci_low", "ci_high", "time_mean", "time_std",
            "time_median", "finish_counts", "finish_unit_counts"]


def _by_point(df):
    """{(scenario, canonical params): measures} of a result frame."""
    out = {}
    for r in df.to_dict(orient="records"):
        key = (r["scenario"], json.dumps(r["params"], sort_keys=True))
        out[key] = tuple(None if isinstance(r[m], float) and math.isnan(r[m]) else r[m] for m in MEASURES)
    return out


def test_row_carries_its_parameters_seeds_engine_and_version():
    df = sweep({"scenarios": "s1", "rules": "rvb", "robots": "6"}, trials=TRIALS, seed=7, workers=1,
               engine="reference")
    assert len(df) == 1
    row = df.iloc[0]
    p = wb.load_scenario("s1").params(rule="rvb", robots=6)
    for name in names():
        assert name in df.columns
    assert row["params"] == p.to_dict()
    assert list(row["state_units"]) == list(p.state_units)
    assert (row["scenario"], row["rule"], row["robots"], row["seed"], row["trials"]) == ("s1", "rvb", 6, 7, TRIALS)
    assert row["point_seed"] == f"{point_seed(p.canonical_json(), 7):016x}"
    assert row["engine"] == "reference"
    assert row["version"] == wb.__version__
    assert not row["reused"]
    # The measures are exactly those of the point run on its own.
    m = run_point(p, TRIALS, 7, engine="reference")
    assert row["successes"] == m.successes
    assert row["completion_rate"] == m.completion_rate
    assert (row["ci_low"], row["ci_high"]) == (m.ci_low, m.ci_high)
    assert row["finish_counts"] == m.to_dict()["finish_counts"]
    assert row["time_mean"] == m.time_mean or (math.isnan(row["time_mean"]) and math.isnan(m.time_mean))


def test_a_point_has_the_same_numbers_whatever_else_is_in_the_grid():
    small = sweep({"scenarios": "s1", "rules": "rvb", "robots": "5"}, trials=TRIALS, workers=1)
    big = sweep({"scenarios": ["leaf2", "s1"], "rules": ["exploring", "rvb"], "robots": "4..6"},
                trials=TRIALS, workers=1)
    (key, value), = _by_point(small).items()
    assert _by_point(big)[key] == value
    assert len(big) == 12


def test_same_numbers_with_any_number_of_workers():
    grid = {"scenarios": ["s1", "s3"], "rules": ["exploring", "rvb"], "robots": "5,7"}
    one = sweep(grid, trials=TRIALS, workers=1)
    two = sweep(grid, trials=TRIALS, workers=2)
    assert _by_point(one) == _by_point(two)
    # Rows come back in grid order, not in the order the workers finished.
    assert list(two["robots"]) == [5, 7] * 4


def test_same_numbers_however_trials_are_chunked():
    pts = expand_grid(["s2"], ["rvb", "local"], "6,9")
    whole = run_sweep(pts, 40, 3, workers=1, chunk_trials=5000)
    for chunk in (1, 7, 13):
        assert _by_point(run_sweep(pts, 40, 3, workers=2, chunk_trials=chunk)) == _by_point(whole)


def test_chunks_concatenate_to_the_whole_point():
    p = wb.load_scenario("s1").params(rule="exploring", robots=8)
    whole = run_trials(p, 23, seed=5)
    parts = [run_trials(p, n, seed=5, first=a) for a, n in [(0, 7), (7, 7), (14, 9)]]
    assert TrialBatch.concat(parts[::-1]).equals(whole)


def test_progress_reports_every_point():
    events: list[SweepProgress] = []
    sweep({"scenarios": "s1", "rules": "rvb", "robots": "3..5"}, trials=TRIALS, workers=1,
          progress=events.append)
    assert events[0].points_done == 0 and events[0].trials_done == 0
    assert events[-1].points_done == events[-1].points_total == 3
    assert events[-1].trials_done == events[-1].trials_total == 3 * TRIALS
    assert [e.points_done for e in events] == sorted(e.points_done for e in events)


def test_bad_python_inputs_are_errors_before_any_work(tmp_path):
    grid = {"scenarios": "s1", "rules": "rvb", "robots": "3"}
    for kwargs, field in [({"trials": 0}, "trials"), ({"seed": -1}, "seed"), ({"workers": 0}, "workers"),
                          ({"engine": "turbo"}, "engine"), ({"chunk_trials": 0}, "chunk_trials"),
                          ({"seed": True}, "seed"), ({"trials": 2.0}, "trials"),
                          # beyond what a store's 64-bit integers hold: refused, not stored inexactly
                          ({"seed": 2**63}, "seed"), ({"trials": 2**63}, "trials")]:
        with pytest.raises(wb.ParameterError) as info:
            sweep(grid, **{"trials": TRIALS, "out": tmp_path / "s", **kwargs})
        assert info.value.field == field
        assert not (tmp_path / "s").exists()


# -- command line --------------------------------------------------------------


def _cli_json(capsys, *args):
    code = main(["sweep", *args, "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


def test_cli_json_lists_every_point_with_nan_as_null(capsys):
    rows = _cli_json(capsys, "--scenario", "s1", "--rule", "exploring,rvb", "--robots", "3,6",
                     "--trials", str(TRIALS), "--set", "alpha=0.5,1", "--workers", "1")
    assert len(rows) == 2 * 2 * 2
    assert [(r["rule"], r["robots"], r["alpha"]) for r in rows[:3]] == [
        ("exploring", 3, 0.5), ("exploring", 3, 1.0), ("exploring", 6, 0.5)]
    for r in rows:
        for key in ("scenario", "rule", "robots", "trials", "successes", "completion_rate", "ci_low",
                    "ci_high", "time_mean", "time_std", "params", "seed", "point_seed", "engine", "version"):
            assert key in r
        assert set(r["params"]) == set(names())
        assert r["trials"] == TRIALS
    # 3 robots in s1 almost never finish in 16 trials: time_mean is null, not NaN.
    failed = [r for r in rows if r["successes"] == 0]
    assert failed and all(r["time_mean"] is None and r["time_std"] is None for r in failed)


def test_cli_matches_python_api(capsys):
    rows = _cli_json(capsys, "--scenario", "s3", "--rule", "rvb", "--robots", "8..10:2",
                     "--trials", str(TRIALS), "--seed", "11")
    df = sweep({"scenarios": "s3", "rules": "rvb", "robots": [8, 10]}, trials=TRIALS, seed=11)
    assert [r["successes"] for r in rows] == list(df["successes"])
    assert [r["time_mean"] for r in rows] == [None if math.isnan(x) else x for x in df["time_mean"]]


@pytest.mark.slow
def test_cli_table_and_no_progress_bar_when_piped():
    proc = subprocess.run([*CLI, "sweep", "--scenario", "s1", "--rule", "rvb",
                           "--robots", "5", "--trials", "4"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress bar, no escape codes
    assert "\x1b[" not in proc.stdout
    assert "rvb" in proc.stdout and "1 point computed" in proc.stdout


@pytest.mark.parametrize("args, field", [
    (["--robots", "3.."], "robots"),
    (["--robots", "5..3"], "robots"),
    (["--robots", "a..b"], "robots"),
    (["--robots", "3..20:0"], "robots"),
    (["--robots", ""], "robots"),
    (["--trials", "0"], "trials"),
    (["--set", "speed=1,2"], "speed"),
    (["--set", "alpha="], "alpha"),
    (["--set", "rule=rvb"], "rule"),
    (["--set", "ke_base=90,200"], "ke_base"),
    (["--rule", "rvb,"], "rule"),
    (["--engine", "turbo"], "engine"),
    (["--workers", "0"], "workers"),
    (["--seed", "-1"], "seed"),
])
def test_cli_bad_input_is_one_error_line(capsys, args, field):
    base = {"--scenario": "s1", "--rule": "rvb", "--robots": "3", "--trials": "4"}
    for k, v in zip(args[::2], args[1::2]):
        base[k] = v
    argv = ["sweep"] + [x for kv in base.items() for x in kv]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}:"), err
    assert "allowed" in lines[0] or "required" in lines[0]


@pytest.mark.slow
def test_progress_bar_on_a_terminal_only():
    """On a (pseudo-)terminal the sweep shows a Rich progress bar; piped it shows none (above)."""
    import os
    import pty

    leader, follower = pty.openpty()
    env = {**os.environ, "COLUMNS": "150", "TERM": "xterm"}
    proc = subprocess.Popen([*CLI, "sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4..6",
                             "--trials", "8"], stdin=follower, stdout=follower, stderr=follower, env=env)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(leader)
    assert proc.wait(timeout=120) == 0
    text = b"".join(chunks).decode("utf-8", "replace")
    assert "3/3 points" in text and "trials/s" in text
    assert "3 points computed" in text


def test_json_mode_shows_no_progress_even_on_a_terminal(monkeypatch, capsys):
    from weaverbots.cli import _progress

    monkeypatch.setattr(sys.stdout, "isatty", lambda: True, raising=False)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert _progress.show_progress(json_out=False) is True
    assert _progress.show_progress(json_out=True) is False


@pytest.mark.slow
def test_reference_engine_on_a_process_pool_gives_the_same_numbers():
    grid = {"scenarios": "s1", "rules": ["exploring", "rvb"], "robots": "5,6"}
    serial = sweep(grid, trials=TRIALS, engine="reference", workers=1)
    pooled = sweep(grid, trials=TRIALS, engine="reference", workers=2, chunk_trials=5)
    fast = sweep(grid, trials=TRIALS, engine="fast", workers=2)
    assert _by_point(pooled) == _by_point(serial) == _by_point(fast)
    assert set(pooled["engine"]) == {"reference"} and set(fast["engine"]) == {"fast"}


def test_backend_choice():
    from weaverbots.experiments.execution import choose_backend

    assert choose_backend("fast", 1, None, ["rvb"]) == "serial"
    assert choose_backend("fast", 4, None, ["rvb"]) == "threads"
    assert choose_backend("reference", 4, None, ["rvb", "local"]) == "processes"
    # A user's rule is registered here only: a spawned process would not know it.
    assert choose_backend("reference", 4, None, ["rvb", "test-always0"]) == "threads"
    assert choose_backend("fast", 4, "tcp://127.0.0.1:8786", ["rvb"]) == "dask"


#: A plugin rule whose trials succeed often (always going to the second best,
#: none would: a comparison of engines or backends would then prove nothing).
PLUGIN = (
    "import weaverbots\n"
    "from weaverbots.rules.builtin import choose_exploring\n"
    "@weaverbots.register_rule('test-second-best', replace=True)\n"
    "def second_best(values, rng, params):\n"
    "    # exploring, but one decision in twenty goes to the second best in view\n"
    "    if rng.random() < 0.05:\n"
    "        return sorted(range(values.size), key=lambda i: (-values[i], i))[1]\n"
    "    return choose_exploring(values, rng, params)\n"
)


@pytest.mark.slow
def test_a_plugin_files_rule_runs_in_spawned_processes(tmp_path):
    from weaverbots.experiments.execution import choose_backend
    from weaverbots.rules import plugins

    plug = tmp_path / "second.py"
    plug.write_text(PLUGIN)
    plugin = wb.load_plugin(plug)
    try:
        assert plugin.rules == ("test-second-best",) and plugins.load_plugin(plug) is plugin  # loaded once
        # Processes load the plugin file too, so they can run its rule.
        assert choose_backend("reference", 2, None, ["rvb", "test-second-best"]) == "processes"
        grid = {"scenarios": "s1", "rules": ["test-second-best"], "robots": "5,6"}
        serial = sweep(grid, trials=TRIALS, engine="reference", workers=1)
        pooled = sweep(grid, trials=TRIALS, engine="reference", workers=2, chunk_trials=4)
        assert _by_point(pooled) == _by_point(serial)
        assert (serial["successes"] > 0).all()
    finally:
        wb.rules.unregister("test-second-best")
    # Unregistered since: loading the file again registers the rule afresh.
    assert wb.load_plugin(plug).rules == ("test-second-best",) and "test-second-best" in wb.rules
    wb.rules.unregister("test-second-best")


def test_a_newer_version_of_a_plugin_file_is_the_one_sent(tmp_path):
    from weaverbots.rules.plugins import plugins_for

    old, new = tmp_path / "v1.py", tmp_path / "v2.py"
    old.write_text(PLUGIN)
    new.write_text(PLUGIN.replace("< 0.05", "< 0.5"))
    first = wb.load_plugin(old)
    try:
        second = wb.load_plugin(new)  # re-registers the rule (replace=True)
        assert first.rules == second.rules == ("test-second-best",)
        assert plugins_for(["test-second-best"]) == ([second], [])
        wb.register_rule("test-second-best", lambda values, rng, params: 0, replace=True)
        assert plugins_for(["test-second-best"]) == ([], ["test-second-best"])  # replaced by hand
    finally:
        wb.rules.unregister("test-second-best")


def test_local_runs_tick_while_every_task_computes():
    from weaverbots.experiments.execution import Chunk, pack, run_local

    p = wb.load_scenario("s3").params(rule="rvb", robots=12)
    chunks = [Chunk(i, p, 0, 0, 5000, point_seed(p.canonical_json(), 0)) for i in range(2)]
    tasks = pack(chunks, 5000)
    ticked = list(run_local(tasks, "fast", 2, "threads", tick=0.0005))
    plain = list(run_local(tasks, "fast", 2, "threads"))
    assert [] in ticked and [] not in plain  # each task takes milliseconds: ticks come meanwhile
    done = sorted((c.index, b.time.tolist()) for group in ticked for c, b in group)
    assert done == sorted((c.index, b.time.tolist()) for group in plain for c, b in group)


def test_a_users_rule_sweeps_on_the_reference_engine_with_workers():
    # A rule registered here only (threads, not processes), that draws: most
    # trials succeed, each at its own time, so a chunk computed with the wrong
    # trial indices or seed would change the measures.
    wb.register_rule("test-uniform-here", lambda values, rng, params: rng.below(values.size), replace=True)
    try:
        p = wb.Params(state_units=(1, 2, 4), rule="test-uniform-here", robots=5, layout="given", capacity=0)
        serial = run_sweep([("mine", p)], 30, 0, engine="reference", workers=1)
        pooled = run_sweep([("mine", p)], 30, 0, engine="reference", workers=2, chunk_trials=4)
    finally:
        wb.rules.unregister("test-uniform-here")
    assert 0 < serial["successes"][0] < 30 and serial["time_std"][0] > 0
    assert _by_point(pooled) == _by_point(serial)


def test_a_rule_that_fails_midway_stops_the_sweep_and_keeps_the_points_before(tmp_path):
    """A user's rule that raises at its 250th call (the third point of four): the sweep ends with that error;
    the points finished before it are stored, the run is marked failed, and a
    rerun with a sound rule reuses them."""
    from weaverbots.storage import open_store

    calls = []

    def flaky(values, rng, params):
        calls.append(1)
        if len(calls) == 250:
            raise RuntimeError("the rule broke")
        return rng.below(values.size)

    wb.register_rule("test-flaky", flaky, replace=True)
    try:
        pts = [(f"n{n}", wb.Params(state_units=(1, 2, 4), rule="test-flaky", robots=n, layout="given",
                                   capacity=0)) for n in (3, 4, 5, 6)]
        with pytest.raises(Exception, match="the rule broke"):
            run_sweep(pts, 8, 0, engine="reference", workers=1, store=tmp_path / "s")
        with open_store(tmp_path / "s") as st:
            kept, (run,) = len(st), st.runs()
        assert 0 < kept < 4 and run["status"] == "failed" and run["points_computed"] == kept
        calls.clear()
        calls.extend([1] * 1000)  # past the failing call: sound from now on
        again = run_sweep(pts, 8, 0, engine="reference", workers=1, store=tmp_path / "s")
    finally:
        wb.rules.unregister("test-flaky")
    assert int(again["reused"].sum()) == kept and len(again) == 4


def test_one_point_under_two_labels_is_computed_once_and_reported_under_each(tmp_path, monkeypatch):
    from weaverbots.experiments import execution
    from weaverbots.storage import open_store

    p = wb.load_scenario("s1").params(rule="rvb", robots=6)
    q = p.replace(robots=7)
    computed = []
    real = execution.run_chunk
    monkeypatch.setattr(execution, "run_chunk", lambda params, *a: computed.append(params) or real(params, *a))
    df = run_sweep([("first", p), ("second", p), ("other", q)], TRIALS, 0, workers=1, store=tmp_path / "s")
    assert sorted(x.robots for x in computed) == [6, 7]  # one computation per parameter set
    assert list(df["scenario"]) == ["first", "second", "other"]
    measures = df[MEASURES].to_dict(orient="records")
    assert measures[0] == measures[1] != measures[2]
    with open_store(tmp_path / "s") as st:
        assert len(st) == 2  # the point is stored once, under the label that came first
        assert sorted(st.to_dataframe()["scenario"]) == ["first", "other"]
    computed.clear()
    again = run_sweep([("second", p), ("first", p)], TRIALS, 0, workers=1, store=tmp_path / "s")
    assert computed == [] and list(again["scenario"]) == ["second", "first"] and again["reused"].all()


#: After a process pool, a semaphore the tracker must unlink but cannot (already gone), as after an exit
#: that cut a finalizer short; then the process leaves without its exit handlers.
_GONE_SEMAPHORE = (
    "import os, sys\n"
    "from multiprocessing import resource_tracker\n"
    "if sys.argv[1] == 'sweep':\n"
    "    from weaverbots.experiments import sweep\n"
    "    grid = {'scenarios': 's1', 'rules': ['rvb'], 'robots': '5,6'}\n"
    "    sweep(grid, trials=2, engine='reference', workers=2, chunk_trials=1)\n"
    "else:\n"
    "    resource_tracker.ensure_running()\n"
    "resource_tracker.register('/wb-test-never-made', 'semaphore')\n"
    "os._exit(0)\n"
)


@pytest.mark.slow
def test_a_process_pools_resource_tracker_reports_nothing_after_the_one_error_line():
    # The tracker started by a sweep's process pool still unlinks what is left, without warnings on
    # the command line's stderr (where they came after the one error line). The control: a tracker
    # started as multiprocessing starts it warns of the same semaphore, so the check can fail.
    plain = subprocess.run([sys.executable, "-c", _GONE_SEMAPHORE, "plain"], capture_output=True, text=True,
                           timeout=60)
    assert plain.returncode == 0 and "resource_tracker: There appear to be 1 leaked" in plain.stderr, plain.stderr
    ours = subprocess.run([sys.executable, "-c", _GONE_SEMAPHORE, "sweep"], capture_output=True, text=True,
                          timeout=120)
    assert ours.returncode == 0 and ours.stderr == "", ours.stderr
