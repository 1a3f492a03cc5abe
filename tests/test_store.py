"""The results store: reuse, all-or-nothing points, kill -9, other runs' stores, export."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import signal
import sqlite3
import subprocess
import sys
import threading
import time
import warnings

import pandas as pd
import pytest

import weaverbots as wb
from weaverbots.cli import main
from weaverbots.experiments import expand_grid, run_sweep, sweep
from weaverbots.experiments import keeper as keeper_module
from weaverbots.storage import MANIFEST_FILE, STORE_FILE, StoreError, open_store

CLI = [sys.executable, "-c", "from weaverbots.cli import main; main()"]
TRIALS = 12
GRID = {"scenarios": "s1", "rules": ["exploring", "rvb"], "robots": "4..6"}
#: Columns that say when and by which run a point was computed, not what it is.
CIRCUMSTANCE = ("run_id", "computed_at", "reused")


def _content(df) -> list[tuple]:
    """A frame's rows without their circumstances, comparable and sorted."""
    cols = [c for c in df.columns if c not in CIRCUMSTANCE]
    rows = []
    for r in df[cols].to_dict(orient="records"):
        rows.append(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v)
                                for k, v in r.items()}, sort_keys=True, default=list))
    return sorted(rows)


def _fingerprint(folder) -> tuple:
    """Bytes of every file in a store folder: to prove that nothing changed."""
    return tuple(sorted((p.name, hashlib.sha256(p.read_bytes()).hexdigest())
                        for p in folder.iterdir() if p.is_file()))


def test_store_is_sqlite_in_wal_mode_with_its_manifest(tmp_path):
    out = tmp_path / "run"
    df = sweep(GRID, trials=TRIALS, seed=3, out=out, workers=1)
    con = sqlite3.connect(out / STORE_FILE)
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert con.execute("SELECT count(*) FROM points").fetchone()[0] == 6
    assert dict(con.execute("SELECT key, value FROM meta"))["seed"] == "3"
    con.close()
    with open_store(out) as st:
        runs = st.runs()
        assert st.seed == 3 and st.trials == TRIALS
        stored = st.to_dataframe()
        assert _content(stored) == _content(df)
    assert set(stored["run_id"]) == {1} and stored["computed_at"].is_monotonic_increasing
    assert "reused" not in stored.columns and list(stored.columns[:3]) == ["scenario", "rule", "robots"]
    assert len(runs) == 1
    run = runs[0]
    assert run["status"] == "complete" and run["started_at"] <= run["ended_at"]
    assert (run["points_total"], run["points_computed"], run["points_reused"]) == (6, 6, 0)
    assert run["grid"]["robots"] == [4, 5, 6] and run["version"] == wb.__version__
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    assert manifest["seed"] == 3 and manifest["runs"][0]["ended_at"] == run["ended_at"]


def test_rerun_computes_only_missing_points(tmp_path):
    out = tmp_path / "run"
    first = sweep({**GRID, "robots": "4..5"}, trials=TRIALS, out=out, workers=1)
    second = sweep(GRID, trials=TRIALS, out=out, workers=1)
    assert list(second["reused"]) == [True, True, False, True, True, False]
    assert _content(second[second["reused"]]) == _content(first)
    third = sweep(GRID, trials=TRIALS, out=out, workers=1)
    assert third["reused"].all()
    assert _content(third) == _content(second)
    with open_store(out) as st:
        assert len(st) == 6
        assert [(r["points_computed"], r["points_reused"]) for r in st.runs()] == [(4, 0), (2, 4), (0, 6)]


def test_cli_rerun_says_how_many_it_reused(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4..6", "--trials", str(TRIALS),
            "--out", str(out), "--workers", "1"]
    assert main(args[:6] + ["4..5"] + args[7:]) == 0
    capsys.readouterr()
    assert main(args) == 0
    assert "3 points: computed 1, reused 2 from" in capsys.readouterr().out
    assert main(args + ["--json"]) == 0
    got = capsys.readouterr()
    assert [r["reused"] for r in json.loads(got.out)] == [True, True, True]
    assert "computed 0, reused 3" in got.err
    with open_store(out) as st:
        assert "--robots 4..6" in st.runs()[-1]["command"]


def test_a_point_is_stored_once(tmp_path):
    out = tmp_path / "run"
    sweep({**GRID, "robots": "4"}, trials=TRIALS, out=out, workers=1)
    with open_store(out) as st:
        assert len(st) == 2
        stored = next(iter(st.lookup(st.keys())[0].values()))
        assert st.put_many([stored]) == 0
        assert st.put_many(list(st.lookup(st.keys())[0].values())) == 0
        assert len(st) == 2
        wrong = {**stored, "seed": 99}
        with pytest.raises(StoreError, match="does not belong"):
            st.put_many([wrong])
        # A row without its identity is an error, not quietly dropped (with
        # the rows of its transaction).
        with pytest.raises(sqlite3.IntegrityError):
            st.put_many([{**stored, "params_json": "{}"}, {**stored, "params_json": None}])
        assert len(st) == 2


@pytest.mark.parametrize("change", [{"seed": 1}, {"trials": TRIALS + 1}])
def test_another_runs_store_is_an_error_that_touches_nothing(tmp_path, change):
    out = tmp_path / "run"
    sweep(GRID, trials=TRIALS, out=out, workers=1)
    before = _fingerprint(out)
    kwargs = {"trials": TRIALS, "seed": 0, **change}
    with pytest.raises(StoreError, match="another run"):
        sweep(GRID, out=out, workers=1, **kwargs)
    assert _fingerprint(out) == before


def test_cli_other_store_error_leaves_store_untouched(tmp_path, capsys):
    out = tmp_path / "run"
    sweep(GRID, trials=TRIALS, out=out, workers=1)
    before = _fingerprint(out)
    code = main(["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4", "--trials", str(TRIALS),
                 "--seed", "9", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: out:") and "seed=0" in err and "seed=9" in err and err.count("\n") == 1
    assert _fingerprint(out) == before
    # Bad input of any kind with a good store: nothing is written either.
    for bad in (["--robots", "3.."], ["--trials", "0"], ["--set", "nope=1"]):
        argv = ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4", "--trials", str(TRIALS),
                "--out", str(out), *bad]
        assert main(argv) == 2
        assert _fingerprint(out) == before
    capsys.readouterr()


def test_something_else_in_out_is_an_error(tmp_path):
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / STORE_FILE).write_bytes(b"not a database, just bytes" * 100)
    before = _fingerprint(junk)
    with pytest.raises(StoreError, match="is damaged or not a results store .file is not a database.; "
                                         "nothing was changed; .*move the file aside"):
        sweep(GRID, trials=TRIALS, out=junk)
    assert _fingerprint(junk) == before
    other = tmp_path / "other"
    other.mkdir()
    con = sqlite3.connect(other / STORE_FILE)
    con.execute("CREATE TABLE meta (key TEXT, value TEXT)")
    con.commit()
    con.close()
    before = _fingerprint(other)
    with pytest.raises(StoreError, match="incompatible"):
        sweep(GRID, trials=TRIALS, out=other)
    assert _fingerprint(other) == before
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(StoreError, match="is a file"):
        sweep(GRID, trials=TRIALS, out=afile)
    with pytest.raises(StoreError, match="holds no results store"):
        open_store(tmp_path / "nothing-here")
    with pytest.raises(StoreError, match="cannot create a results store"):
        sweep(GRID, trials=TRIALS, out=afile / "below-a-file")


def test_export_csv_and_parquet(tmp_path, capsys):
    out = tmp_path / "run"
    df = sweep(GRID, trials=TRIALS, out=out, workers=1)
    csv, pq = tmp_path / "points.csv", tmp_path / "points.parquet"
    assert main(["export", str(out), "--csv", str(csv), "--parquet", str(pq)]) == 0
    assert "wrote 6 points" in capsys.readouterr().out
    a, b = pd.read_csv(csv), pd.read_parquet(pq)
    for got in (a, b):
        assert len(got) == 6
        assert list(got["successes"]) == list(df["successes"])
        assert list(got["robots"]) == list(df["robots"])
        assert [json.loads(p) for p in got["params"]] == list(df["params"])
        assert list(got["point_seed"]) == list(df["point_seed"])
    assert json.loads(a["state_units"][0]) == list(df["state_units"][0])
    assert list(b["state_units"][0]) == list(df["state_units"][0])
    # NaN is an empty cell in CSV and a null in Parquet.
    nan_rows = df["time_mean"].isna()
    assert (a["time_mean"].isna() == nan_rows).all() and (b["time_mean"].isna() == nan_rows).all()
    assert main(["export", str(out)]) == 2
    assert capsys.readouterr().err.startswith("error: export:")
    assert main(["export", str(tmp_path / "nothing"), "--csv", str(csv)]) == 2
    assert capsys.readouterr().err.startswith("error: store:")


def test_sweep_csv_option_writes_the_grid(tmp_path, capsys):
    csv = tmp_path / "grid.csv"
    assert main(["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4,5", "--trials", "4",
                 "--csv", str(csv), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert list(pd.read_csv(csv)["successes"]) == [r["successes"] for r in rows]


def test_temporaries_of_killed_writers_are_cleared(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = [out / f".{STORE_FILE}.{dead.pid}.tmp", out / f".{STORE_FILE}.{dead.pid}.tmp-wal",
             out / f".{MANIFEST_FILE}.{dead.pid}.tmp"]
    alive = out / f".{MANIFEST_FILE}.{os.getppid()}.tmp"  # its writer may still finish
    mine = out / ".unrelated.123.tmp"  # not ours: never touched
    for f in [*stale, alive, mine]:
        f.write_text("half")
    sweep({**GRID, "robots": "4"}, trials=TRIALS, out=out, workers=1)
    assert not any(f.exists() for f in stale)
    assert alive.exists() and mine.exists()


def _count(path, table: str = "points") -> int:
    """Rows in a table of the store file ``path`` (0 while there is none)."""
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute(f"SELECT count(*) FROM {table}").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:
        return 0  # not created yet


def _wait_for(proc, db, points: int = 0, runs: int = 0) -> None:
    """Wait until the store holds ``points`` points and ``runs`` runs (or the process ends)."""
    deadline = time.monotonic() + 60
    while (_count(db) < points or _count(db, "runs") < runs) and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.002)


@pytest.mark.slow
def test_kill_9_at_any_moment_then_rerun_gives_exactly_the_uninterrupted_rows(tmp_path):
    """SIGKILL a real sweep process at several moments, then finish it; compare row for row."""
    trials = 20
    grid = ["--scenario", "s1", "--scenario", "s3", "--rule", "exploring,rvb", "--robots", "5..7"]
    n_points = 12
    # The slow reference engine, one worker: the sweep lasts long enough to be caught midway.
    args = [*CLI, "sweep", *grid, "--trials", str(trials), "--seed", "4", "--engine", "reference",
            "--workers", "1", "--json"]
    expected = run_sweep(expand_grid(["s1", "s3"], ["exploring", "rvb"], "5..7"), trials, 4,
                         engine="reference", workers=1)
    out = tmp_path / "killed"
    db = out / STORE_FILE
    counts = []
    # Kill moments, each set by what the store holds (never by the clock): as
    # soon as the first run is recorded (no point yet), at the first stored
    # point, and after later commits.
    for kill, wait_points in enumerate([0, 1, 3, 5, 8]):
        proc = subprocess.Popen(args + ["--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _wait_for(proc, db, points=wait_points, runs=kill + 1)
        finished = proc.poll() is not None
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        proc.stderr.close()
        assert not finished, "the sweep ended before it could be killed"
        counts.append(_count(db))
        if db.exists():
            con = sqlite3.connect(db)
            assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
            con.close()
    print("rows stored at each kill:", counts)
    assert counts == sorted(counts) and 0 < counts[-1] < n_points, counts
    done = subprocess.run(args + ["--out", str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)
    assert len(rows) == n_points
    assert sum(r["reused"] for r in rows) == counts[-1]
    with open_store(out) as st:
        stored = st.to_dataframe()
        runs = st.runs()
    assert len(stored) == n_points
    assert stored["params"].map(lambda p: json.dumps(p, sort_keys=True)).is_unique
    assert _content(stored) == _content(expected)
    # The killed runs are in the manifest, honestly unfinished; the last one completed.
    assert runs[-1]["status"] == "complete"
    assert all(r["status"] == "running" and r["ended_at"] is None for r in runs[:-1])
    assert not list(out.glob(".*.tmp*"))  # nothing half-written left behind


@pytest.mark.slow
@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_or_sigterm_keeps_finished_points_and_marks_the_run_interrupted(tmp_path, signum, status):
    out = tmp_path / "run"
    db = out / STORE_FILE
    proc = subprocess.Popen([*CLI, "sweep", "--scenario", "s1", "--scenario", "s3", "--rule", "exploring,rvb",
                             "--robots", "5..7", "--trials", "20", "--engine", "reference", "--workers", "1",
                             "--out", str(out), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(proc, db, points=2)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == status
    assert "the points finished so far are stored in" in stderr and len(stderr.splitlines()) == 1
    assert stdout == ""
    with open_store(out) as st:
        run = st.runs()[-1]
        kept = len(st)
    assert run["status"] == "interrupted" and run["ended_at"] is not None
    assert 2 <= kept < 12 and run["points_computed"] == kept


@pytest.mark.slow
def test_kill_9_of_a_threaded_fast_sweep_then_rerun_gives_the_same_rows(tmp_path):
    """The default path: fast engine on a thread pool, points committed in groups."""
    trials, seed = 3000, 6
    grid = ["--scenario", "s1", "--scenario", "s2", "--scenario", "s3", "--rule", "local,exploring,rvb",
            "--robots", "3..14"]
    n_points = 3 * 3 * 12
    args = [*CLI, "sweep", *grid, "--trials", str(trials), "--seed", str(seed), "--engine", "fast",
            "--workers", "2", "--json"]
    out = tmp_path / "killed"
    db = out / STORE_FILE
    counts = []
    for wait_rows in (1, 20):
        proc = subprocess.Popen(args + ["--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _wait_for(proc, db, points=wait_rows)
        finished = proc.poll() is not None
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        if finished:
            pytest.skip("the machine ran the sweep faster than it could be killed")
        counts.append(_count(db))
    print("rows stored at each kill:", counts)
    assert 0 < counts[-1] < n_points, counts
    done = subprocess.run(args + ["--out", str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert sum(r["reused"] for r in json.loads(done.stdout)) == counts[-1]
    expected = run_sweep(expand_grid(["s1", "s2", "s3"], ["local", "exploring", "rvb"], "3..14"),
                         trials, seed, workers=2)
    with open_store(out) as st:
        stored = st.to_dataframe()
    assert len(stored) == n_points
    assert _content(stored) == _content(expected)


def test_a_new_store_is_made_beside_the_computation_and_its_failure_is_an_error(tmp_path, monkeypatch):
    import weaverbots.storage as storage

    def cannot(*args, **kwargs):
        raise StoreError("out: cannot create a results store in 'new': No space left on device; "
                         "allowed: a folder that can be written")

    monkeypatch.setattr(storage, "open_store", cannot)
    with pytest.raises(StoreError, match="No space left on device"):
        sweep(GRID, trials=TRIALS, out=tmp_path / "new" / "deeper", workers=2)
    assert list(tmp_path.iterdir()) == []  # the folders made for it are gone again: nothing half-made
    # The sweep's workers (threads "weaverbots_N") were stopped and joined on the
    # way out, not left to whenever the abandoned generator is collected.
    assert not [t.name for t in threading.enumerate() if t.name.startswith("weaverbots_")]


def _new_keeper(tmp_path, monkeypatch, grid):
    """The stored records of ``grid``'s points, and a keeper on a new store
    (opened, group commits an hour apart): to feed it those points by hand."""
    import functools

    sweep(grid, trials=TRIALS, out=tmp_path / "a", workers=1)
    with open_store(tmp_path / "a") as st:
        records = sorted(st.lookup(st.keys())[0].values(), key=lambda r: r["params_json"])
    monkeypatch.setattr(keeper_module, "COMMIT_INTERVAL", 3600.0)
    keeper = keeper_module.StoreKeeper(
        functools.partial(open_store, tmp_path / "b", 0, TRIALS, create=True, version="test"),
        dict(command=["test"], grid=None, engine="fast", version="test", points_total=len(records),
             points_reused=0),
        close=True)
    keeper._settle()  # opened beside the caller; wait for it here, to make the test exact
    return keeper, records, tmp_path / "b"


def test_points_are_committed_in_groups_and_the_last_ones_with_the_runs_end(tmp_path, monkeypatch):
    keeper, records, out = _new_keeper(tmp_path, monkeypatch, GRID)
    db = out / STORE_FILE
    keeper.add([dict(records[0])])
    assert _count(db) == 0  # within the interval: held for the next group commit
    monkeypatch.setattr(keeper_module, "COMMIT_INTERVAL", 0.0)
    keeper.add([dict(records[1])])
    assert _count(db) == 2  # the interval is over: committed, with what was held
    monkeypatch.setattr(keeper_module, "COMMIT_INTERVAL", 3600.0)
    keeper.add([dict(r) for r in records[2:]])
    assert _count(db) == 2
    keeper.end("complete")
    assert keeper.committed == 6
    with open_store(out) as st:
        (run,) = st.runs()
        assert len(st) == 6 and set(st.to_dataframe()["run_id"]) == {run["run_id"]}
    assert run["status"] == "complete" and run["points_computed"] == 6
    assert json.loads((out / MANIFEST_FILE).read_text())["points"] == 6


def test_a_new_store_file_is_written_once_in_wal_mode(tmp_path):
    with open_store(tmp_path / "s", 1, 5, create=True, version="test") as st:
        assert st._con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    header = (tmp_path / "s" / STORE_FILE).read_bytes()[:100]
    assert header[:16] == b"SQLite format 3\x00" and header[18:20] == b"\x02\x02"  # WAL, from the first byte
    con = sqlite3.connect(f"{(tmp_path / 's' / STORE_FILE).as_uri()}?mode=ro&immutable=1", uri=True)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert dict(con.execute("SELECT key, value FROM meta"))["trials"] == "5"
    con.close()
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == [STORE_FILE]  # no temporaries left


def test_a_store_that_cannot_be_written_is_a_store_error_and_keeps_its_points(tmp_path):
    out = tmp_path / "run"
    sweep({**GRID, "robots": "4"}, trials=TRIALS, out=out, workers=1)
    other = sqlite3.connect(out / STORE_FILE, isolation_level=None)
    other.execute("BEGIN IMMEDIATE")  # another writer holds the store's write lock
    try:
        with open_store(out) as st:
            st._con.execute("PRAGMA busy_timeout=20")
            stored = list(st.lookup(st.keys())[0].values())
            fresh = [{**r, "params_json": r["params_json"].replace('"robots":4', '"robots":9')} for r in stored]
            with pytest.raises(StoreError, match="cannot write to the results store .*database is locked"):
                st.put_many(fresh)
            with pytest.raises(StoreError, match="database is locked"):
                st.begin_run(command=[], grid=None, engine="fast", version="x", points_total=0, points_reused=0)
    finally:
        other.execute("ROLLBACK")
        other.close()
    with open_store(out) as st:
        assert len(st) == 2 and len(st.runs()) == 1  # nothing lost, nothing half-written


def _keeper_with_a_held_point(tmp_path, monkeypatch):
    """A keeper on a new store, one point committed and one held back."""
    keeper, records, out = _new_keeper(tmp_path, monkeypatch, {**GRID, "robots": "4"})
    monkeypatch.setattr(keeper_module, "COMMIT_INTERVAL", 0.0)
    keeper.add([dict(records[0])])
    monkeypatch.setattr(keeper_module, "COMMIT_INTERVAL", 3600.0)
    keeper.add([dict(records[1])])
    assert _count(out / STORE_FILE) == 1
    return keeper, out


@pytest.mark.parametrize("failure, status", [(StoreError("out: disk full"), "failed"),
                                             (KeyboardInterrupt(), "interrupted")])
def test_when_the_last_commit_fails_the_run_is_still_marked_and_keeps_its_points(tmp_path, monkeypatch,
                                                                                   failure, status):
    keeper, out = _keeper_with_a_held_point(tmp_path, monkeypatch)
    real = keeper.store.finish_run
    calls = []

    def once(*args, **kwargs):  # the first try fails; the fall-back's succeeds
        calls.append(kwargs["status"])
        if len(calls) == 1:
            raise failure
        return real(*args, **kwargs)

    monkeypatch.setattr(keeper.store, "finish_run", once)
    with pytest.raises(type(failure)):
        keeper.end("complete")
    keeper.end("complete")  # ends once: a second call does nothing
    assert calls == ["complete", status]
    with open_store(out) as st:
        (run,) = st.runs()
        assert len(st) == 2
    assert (run["status"], run["points_computed"]) == (status, 2) and run["ended_at"] is not None


def test_a_read_only_store_is_refused_before_any_work(tmp_path):
    out = tmp_path / "run"
    sweep({**GRID, "robots": "4"}, trials=TRIALS, out=out, workers=1)
    with open_store(out, readonly=True) as st:
        with pytest.raises(StoreError, match="read-only"):
            run_sweep(expand_grid("s1", "rvb", "4,5"), TRIALS, 0, store=st)
    with open_store(out) as st:
        assert len(st) == 2 and len(st.runs()) == 1  # no run recorded, no point added


def test_a_store_created_meanwhile_for_another_run_is_refused_untouched(tmp_path, monkeypatch):
    from weaverbots.storage import store as store_module

    out = tmp_path / "run"
    sweep({**GRID, "robots": "4"}, trials=TRIALS, seed=0, out=out, workers=1)
    before = _fingerprint(out)
    # As if this process had checked the folder just before another one made its store there.
    monkeypatch.setattr(store_module, "check_compatible", lambda *args: None)
    with pytest.raises(StoreError, match="holds the store of another run"):
        open_store(out, 1, TRIALS, create=True)
    assert _fingerprint(out) == before


# -- damaged stores, full disks -------------------------------------------------


def _one_point_store(tmp_path, name="run"):
    out = tmp_path / name
    sweep({**GRID, "robots": "4..5"}, trials=TRIALS, out=out, workers=1)
    return out


def _cli_refuses_untouched(out, capsys, match):
    """``sweep --out`` and ``export`` both refuse the store in ``out``: exit 2,
    one error line, not a byte changed."""
    before = _fingerprint(out)
    for args in (["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4", "--trials", str(TRIALS),
                  "--out", str(out), "--json"],
                 ["export", str(out), "--csv", str(out.parent / "points.csv")]):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err, err
        assert re.search(match, err) and "nothing was changed" in err, err
    assert _fingerprint(out) == before
    assert not (out.parent / "points.csv").exists()


def test_a_store_with_damaged_pages_is_refused_untouched(tmp_path, capsys):
    out = _one_point_store(tmp_path)
    path = out / STORE_FILE
    con = sqlite3.connect(path)
    page_size = con.execute("PRAGMA page_size").fetchone()[0]
    (root,) = con.execute("SELECT rootpage FROM sqlite_master WHERE name = 'points'").fetchone()
    con.close()
    data = bytearray(path.read_bytes())
    start = (root - 1) * page_size
    data[start:start + page_size] = b"\xff" * page_size  # the points table's page, overwritten
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="is damaged or not a results store"):
        open_store(out, readonly=True)
    _cli_refuses_untouched(out, capsys, "is damaged")


def test_a_store_missing_a_table_is_refused_untouched(tmp_path, capsys):
    out = _one_point_store(tmp_path)
    con = sqlite3.connect(out / STORE_FILE)
    con.execute("DROP TABLE points")
    con.commit()
    con.close()
    _cli_refuses_untouched(out, capsys, "the points table is missing")


def test_a_file_that_is_not_a_database_is_refused_untouched(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / STORE_FILE).write_bytes(b"SQLite format 3\x00" + b"\x00" * 84 + b"not really" * 500)
    _cli_refuses_untouched(out, capsys, r"file is not a database|is damaged")


@pytest.mark.parametrize("deeper", [False, True])
def test_a_full_disk_while_a_store_is_made_leaves_nothing_behind(tmp_path, monkeypatch, deeper):
    import errno

    from weaverbots.storage import create

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(create.os, "fsync", full)  # the new store file's one sync
    out = tmp_path / "new" / "deep" if deeper else tmp_path / "new"
    with pytest.raises(StoreError, match="No space left on device; nothing was left behind"):
        open_store(out, 0, TRIALS, create=True)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(StoreError, match="No space left on device"):  # the sweep's store, made beside its work
        sweep(GRID, trials=TRIALS, out=out, workers=2)
    assert list(tmp_path.iterdir()) == []


# -- dynamics versions and old stores ---------------------------------------------


def test_rows_of_another_dynamics_version_are_never_reused(tmp_path, monkeypatch):
    from weaverbots import dynamics
    from weaverbots.experiments.runner import StaleRowsWarning

    out = tmp_path / "run"
    first = sweep(GRID, trials=TRIALS, out=out, workers=1)
    assert set(first["dynamics"]) == {1}
    monkeypatch.setattr(dynamics, "DYNAMICS_VERSION", 2)
    with pytest.warns(StaleRowsWarning, match="6 points of this sweep are stored .* under dynamics version 1 "
                                              "only, not this package's 2: computed again"):
        second = sweep(GRID, trials=TRIALS, out=out, workers=1)
    assert not second["reused"].any() and set(second["dynamics"]) == {2}
    with open_store(out) as st:
        stored = st.to_dataframe()
        runs = st.runs()
        assert st.meta["dynamics"] == "1"  # the version of the store's creator
    assert len(stored) == 12 and sorted(stored["dynamics"]) == [1] * 6 + [2] * 6
    assert [r["dynamics"] for r in runs] == [1, 2]
    # The version is in the row's key, not in the point's seed: the same streams.
    assert sorted(stored[stored.dynamics == 1]["point_seed"]) == sorted(stored[stored.dynamics == 2]["point_seed"])
    monkeypatch.setattr(dynamics, "DYNAMICS_VERSION", 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sweep(GRID, trials=TRIALS, out=out, workers=1)["reused"].all()


_FORMAT_1_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs (run_id INTEGER PRIMARY KEY AUTOINCREMENT, started_at TEXT NOT NULL, ended_at TEXT,
    status TEXT NOT NULL, command TEXT, grid TEXT, seed INTEGER NOT NULL, trials INTEGER NOT NULL, engine TEXT,
    version TEXT, points_total INTEGER, points_computed INTEGER, points_reused INTEGER);
CREATE TABLE points (params_json TEXT NOT NULL, seed INTEGER NOT NULL, trials INTEGER NOT NULL,
    scenario TEXT NOT NULL, point_seed TEXT NOT NULL, successes INTEGER, completion_rate REAL, ci_low REAL,
    ci_high REAL, time_mean REAL, time_std REAL, time_median REAL, finish_counts TEXT, finish_unit_counts TEXT,
    engine TEXT NOT NULL, version TEXT NOT NULL, run_id INTEGER, computed_at TEXT NOT NULL,
    PRIMARY KEY (params_json, seed, trials)) WITHOUT ROWID;
"""


def _format_1_store(tmp_path, grid) -> tuple:
    """A store as the package wrote them before dynamics versions (format 1), with
    the points of ``grid``; and the rows of the same sweep today."""
    today = sweep(grid, trials=TRIALS, out=tmp_path / "today", workers=1)
    with open_store(tmp_path / "today") as st:
        records = list(st.lookup(st.keys())[0].values())
    out = tmp_path / "old"
    out.mkdir()
    con = sqlite3.connect(out / STORE_FILE)
    con.executescript(_FORMAT_1_SCHEMA)
    con.executemany("INSERT INTO meta VALUES (?, ?)", [("format", "weaverbots-results"), ("seed", "0"),
                                                      ("trials", str(TRIALS)), ("created_at", "then"),
                                                      ("created_by", "0.1.0")])
    con.execute("INSERT INTO runs (started_at, ended_at, status, seed, trials) VALUES ('then', 'then', "
                "'complete', 0, ?)", (TRIALS,))
    cols = [c for c in records[0] if c != "dynamics"]
    con.executemany(f"INSERT INTO points ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
                    [[json.dumps(r[c], sort_keys=True) if isinstance(r[c], dict) else
                      (None if isinstance(r[c], float) and math.isnan(r[c]) else r[c]) for c in cols]
                     for r in records])
    con.execute("PRAGMA user_version = 1")
    con.commit()
    con.close()
    return out, today


def test_a_store_written_before_dynamics_versions_is_read_and_reused_as_version_1(tmp_path):
    out, today = _format_1_store(tmp_path, GRID)
    with open_store(out, readonly=True) as st:
        old = st.to_dataframe()
        assert st.store_version == 1 and st.manifest()["store_version"] == 1
    assert set(old["dynamics"]) == {1} and _content(old) == _content(today.drop(columns="reused"))
    # Parameters added since (layout_seed) are not in its rows: they take their default.
    assert set(old["layout_seed"]) == {0}
    more = sweep({**GRID, "robots": "4..7"}, trials=TRIALS, out=out, workers=1)
    assert int(more["reused"].sum()) == 6 and len(more) == 8
    with open_store(out) as st:
        assert st.store_version == 1 and len(st) == 8 and st.runs()[-1]["status"] == "complete"
    con = sqlite3.connect(out / STORE_FILE)
    assert con.execute("PRAGMA user_version").fetchone()[0] == 1  # still the old format, readable by the old code
    con.close()


def test_an_old_format_store_is_refused_untouched_by_another_dynamics_version(tmp_path, monkeypatch):
    from weaverbots import dynamics

    out, _ = _format_1_store(tmp_path, {**GRID, "robots": "4"})
    before = _fingerprint(out)
    monkeypatch.setattr(dynamics, "DYNAMICS_VERSION", 2)
    with pytest.raises(StoreError, match="format 1, whose rows are all of dynamics version 1 .* nothing was "
                                         "changed; allowed: a new folder"):
        sweep(GRID, trials=TRIALS, out=out, workers=1)
    assert _fingerprint(out) == before


def test_the_command_line_says_when_stored_rows_are_of_another_dynamics_version(tmp_path, monkeypatch, capsys):
    from weaverbots import dynamics

    out = tmp_path / "run"
    args = ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "4,5", "--trials", str(TRIALS),
            "--out", str(out), "--json"]
    assert main(args) == 0
    capsys.readouterr()
    monkeypatch.setattr(dynamics, "DYNAMICS_VERSION", 2)
    assert main(args) == 0
    captured = capsys.readouterr()
    assert all(not r["reused"] and r["dynamics"] == 2 for r in json.loads(captured.out))
    assert re.search(r"^warning: 2 points of this sweep are stored in .* under dynamics version 1 only, not "
                     r"this package's 2: computed again", captured.err, re.M), captured.err
