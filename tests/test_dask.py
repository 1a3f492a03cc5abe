"""Sweeps on a real Dask cluster (scheduler and two worker processes on 127.0.0.1).

Loopback only: every address here is 127.0.0.1 (the dashboard too, on a free port).
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import time

import pytest

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.slow  # every test starts a local Dask cluster

from weaverbots.cli import main  # noqa: E402
from weaverbots.experiments import SchedulerError, connect, expand_grid, run_sweep  # noqa: E402

TRIALS = 24
MEASURES = ["successes", "completion_rate", "ci_low", "ci_high", "time_mean", "time_std",
            "time_median", "finish_counts", "finish_unit_counts", "point_seed"]


def _cluster():
    return distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                    dashboard_address="127.0.0.1:0", silence_logs=40)


@pytest.fixture(scope="module")
def cluster():
    with _cluster() as c:
        yield c


def _measures(df) -> list[tuple]:
    return [tuple(None if isinstance(v, float) and math.isnan(v) else v for v in row)
            for row in df[["scenario", "rule", "robots", *MEASURES]].itertuples(index=False)]


def test_dask_sweep_equals_local(cluster):
    pts = expand_grid(["s1", "s3"], ["exploring", "rvb"], "4..6")
    local = run_sweep(pts, TRIALS, 2, workers=1)
    remote = run_sweep(pts, TRIALS, 2, scheduler=cluster.scheduler_address)
    assert _measures(remote) == _measures(local)
    assert len(remote) == 12


def test_dask_chunks_of_a_big_point_equal_local(cluster):
    pts = expand_grid("s2", "rvb", "8")
    local = run_sweep(pts, 60, 5, workers=1)
    with distributed.Client(cluster.scheduler_address) as client:
        remote = run_sweep(pts, 60, 5, scheduler=client, chunk_trials=7)  # 9 tasks for one point
    assert _measures(remote) == _measures(local)


def test_cli_scheduler_option_with_a_store(cluster, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["sweep", "--scenario", "leaf2", "--rule", "local,exploring", "--robots", "3..5", "--trials",
            str(TRIALS), "--json", "--out", str(out)]
    assert main(args + ["--scheduler", cluster.scheduler_address]) == 0
    remote = json.loads(capsys.readouterr().out)
    assert main(args[:-2] + ["--workers", "1"]) == 0  # no store: computed locally
    local = json.loads(capsys.readouterr().out)
    keys = ["rule", "robots", "successes", "time_mean", "time_std", "finish_counts", "point_seed"]
    assert [[r[k] for k in keys] for r in remote] == [[r[k] for k in keys] for r in local]
    assert not any(r["reused"] for r in remote)


def test_killing_a_worker_midway_still_gives_identical_results():
    # The slow reference engine and small chunks: tasks are in flight on both
    # workers when one is killed, and Dask runs the lost ones again.
    pts = expand_grid(["s1", "s3"], ["exploring", "rvb"], "5,6")
    expected = run_sweep(pts, 30, 8, engine="reference", workers=1)
    with _cluster() as cluster, distributed.Client(cluster.scheduler_address) as client:
        client.wait_for_workers(2, timeout=30)
        pids = client.run(os.getpid)  # worker address -> process id
        lost: list = []

        def kill_once(ev):
            # Kill the worker of a task being computed right now, once.
            if ev.trials_done > 0 and not lost:
                busy = {a: keys for a, keys in client.processing().items() if keys}
                if busy:
                    addr = sorted(busy)[0]
                    lost.extend(busy[addr])
                    lost.append(pids[addr])
                    os.kill(pids[addr], signal.SIGKILL)

        got = run_sweep(pts, 30, 8, engine="reference", scheduler=client, chunk_trials=5,
                        progress=kill_once)
        assert len(lost) >= 2, "no worker was killed while computing"
        client.wait_for_workers(1, timeout=30)
        assert lost[-1] not in client.run(os.getpid).values()
    assert _measures(got) == _measures(expected)


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_fails_fast():
    address = f"tcp://127.0.0.1:{_closed_port()}"
    t0 = time.monotonic()
    with pytest.raises(SchedulerError, match="unreachable"):
        connect(address, timeout=1.0)
    assert time.monotonic() - t0 < 5


def test_cli_unreachable_scheduler_is_an_error_that_touches_no_store(tmp_path, capsys):
    out = tmp_path / "run"
    t0 = time.monotonic()
    code = main(["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4", "--trials", "4",
                 "--out", str(out), "--scheduler", f"tcp://127.0.0.1:{_closed_port()}"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: scheduler:") and "unreachable" in err and err.count("\n") == 1
    assert time.monotonic() - t0 < 15
    assert not out.exists()
    assert main(["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4", "--trials", "4",
                 "--scheduler", "127.0.0.1"]) == 2
    assert capsys.readouterr().err.startswith("error: scheduler:")


def test_workers_of_another_version_are_refused(cluster, monkeypatch, tmp_path):
    import weaverbots

    monkeypatch.setattr(weaverbots, "__version__", "0.0.0-not-the-workers")
    out = tmp_path / "run"
    with pytest.raises(SchedulerError, match="workers run weaverbots"):
        run_sweep(expand_grid("s1", "rvb", "4"), 4, 0, scheduler=cluster.scheduler_address, store=out)
    assert not out.exists()


def test_a_cluster_without_workers_is_an_error():
    with distributed.LocalCluster(n_workers=0, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=40) as empty:
        t0 = time.monotonic()
        with pytest.raises(SchedulerError, match="no workers"):
            run_sweep(expand_grid("s1", "rvb", "4"), 4, 0, scheduler=empty.scheduler_address)
        assert time.monotonic() - t0 < 15


def _free_port() -> int:
    return _closed_port()


def test_a_scheduler_killed_midway_is_an_error_and_a_rerun_completes(tmp_path):
    """The scheduler process dies (SIGKILL) mid-sweep: a SchedulerError, the store keeps what was done."""
    import subprocess
    import sys
    from pathlib import Path

    from weaverbots.storage import open_store

    dask_cli = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([dask_cli, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--dashboard-address", "127.0.0.1:0"], **quiet)
    worker = subprocess.Popen([dask_cli, "worker", address, "--nworkers", "1", "--nthreads", "1",
                               "--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0"], **quiet)
    pts = expand_grid(["s1", "s3"], ["exploring", "rvb"], "5..7")
    out = tmp_path / "run"
    try:
        with distributed.Client(address, timeout=30) as probe:
            probe.wait_for_workers(1, timeout=30)

        def kill_scheduler(ev):
            if ev.points_done >= 2 and scheduler.poll() is None:
                os.kill(scheduler.pid, signal.SIGKILL)

        with pytest.raises(SchedulerError, match="went away"):
            run_sweep(pts, 20, 1, engine="reference", scheduler=address, store=out, chunk_trials=5,
                      progress=kill_scheduler)
    finally:
        for proc in (worker, scheduler):
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=30)
    with open_store(out) as st:
        kept = len(st)
        assert st.runs()[-1]["status"] == "failed"
    assert 2 <= kept < len(pts)
    done = run_sweep(pts, 20, 1, engine="reference", workers=1, store=out)
    assert int(done["reused"].sum()) == kept
    assert _measures(done) == _measures(run_sweep(pts, 20, 1, engine="reference", workers=1))


def test_a_plugin_files_rule_is_sent_to_the_workers(cluster, tmp_path):
    import weaverbots as wb

    plug = tmp_path / "second.py"
    plug.write_text(
        "import weaverbots\n"
        "from weaverbots.rules.builtin import choose_exploring\n"
        "@weaverbots.register_rule('test-dask-second', replace=True)\n"
        "def second(values, rng, params):\n"
        "    # exploring, but one decision in twenty to the second best: trials succeed, at times of their own\n"
        "    if rng.random() < 0.05:\n"
        "        return sorted(range(values.size), key=lambda i: (-values[i], i))[1]\n"
        "    return choose_exploring(values, rng, params)\n"
    )
    wb.load_plugin(plug)
    try:
        pts = expand_grid(["s1", "s2"], ["test-dask-second", "rvb"], "5,6")
        local = run_sweep(pts, TRIALS, 3, engine="reference", workers=1)
        remote = run_sweep(pts, TRIALS, 3, engine="reference", scheduler=cluster.scheduler_address)
        assert _measures(remote) == _measures(local)
        assert (local["successes"] > 0).all()
    finally:
        wb.rules.unregister("test-dask-second")


def test_a_rule_registered_here_only_is_refused_before_any_work(cluster, tmp_path):
    import weaverbots as wb

    wb.register_rule("test-here-only", lambda values, rng, params: 0)
    out = tmp_path / "run"
    try:
        with pytest.raises(SchedulerError, match="registered in this process only"):
            run_sweep(expand_grid("s1", "test-here-only", "5"), TRIALS, 0, scheduler=cluster.scheduler_address,
                      store=out)
    finally:
        wb.rules.unregister("test-here-only")
    assert not out.exists()  # refused before the store was touched


def test_a_task_that_raises_on_a_worker_ends_the_sweep_with_its_error(cluster, tmp_path):
    """A plugin rule that raises on the workers for one point: the sweep raises
    that error, the run is marked failed with the points finished before kept,
    and the cluster is left fit for the next sweep."""
    import weaverbots as wb
    from weaverbots.storage import open_store

    plug = tmp_path / "broken.py"
    plug.write_text(
        "import weaverbots\n"
        "@weaverbots.register_rule('test-dask-broken', replace=True)\n"
        "def broken(values, rng, params):\n"
        "    if params.robots == 7:\n"
        "        raise ValueError('seven robots are too many for this rule')\n"
        "    return rng.below(values.size)\n"
    )
    wb.load_plugin(plug)
    out = tmp_path / "run"
    try:
        pts = expand_grid("s1", "test-dask-broken", "4..7")
        with pytest.raises(Exception, match="seven robots are too many"):
            run_sweep(pts, TRIALS, 0, engine="reference", scheduler=cluster.scheduler_address, store=out)
        with open_store(out) as st:
            kept, (run,) = len(st), st.runs()
        assert kept < 4 and run["status"] == "failed" and run["points_computed"] == kept
        fine = expand_grid("s1", "test-dask-broken", "4..6")
        assert _measures(run_sweep(fine, TRIALS, 0, engine="reference", scheduler=cluster.scheduler_address)) \
            == _measures(run_sweep(fine, TRIALS, 0, engine="reference", workers=1))
    finally:
        wb.rules.unregister("test-dask-broken")


def test_the_robustness_study_on_a_cluster_is_the_local_one(cluster):
    """Issue 21's ``--scheduler``: the study's points run on the cluster's workers, and every rate,
    interval and breaking point is the one computed here."""
    import dataclasses

    from weaverbots.robustness import RobustnessPlan, run_robustness

    plan = dataclasses.replace(RobustnessPlan.quick(), orders=0, trials=4, rules=("exploring", "rvb"))
    # Here first, on both cores: on a cold cache the study's loops compile once, side by side
    # (fast.prepare), and the cluster's workers load them; run first, each worker compiled them all.
    local = run_robustness(None, plan, workers=2, figures=False)
    remote = run_robustness(None, plan, scheduler=cluster.scheduler_address, figures=False)
    assert remote.to_json() == local.to_json()
    assert remote.rows["successes"].sum() > 0
