"""A hostile user's corpus: nothing a user types loses a result or ends in a traceback.

Every case runs the real command line in a process of its own and must end
with exit status 2, exactly one stderr line, starting ``error:`` and naming
the field or file at fault, no traceback; a case given a results store also
leaves that store as it was (integrity check, row count and bytes).

Starting Python and importing the package costs about a second, which ~150
cases cannot each pay. So the cases run in one driver process (this file run
as a script, below) that imports the command line once and *forks* a child
per case: each child is a fresh process with its own standard streams, runs
``weaverbots.cli.main`` exactly as the console script does (``sys.argv``,
``SystemExit``, exit handlers) and ends with its exit status. A few cases
that need a real console script (signals, interpreter shutdown) start one.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import socket
import sqlite3
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not hasattr(os, "fork") or not hasattr(os, "mkfifo"),
                                reason="the corpus driver forks, and some cases need FIFOs")

HERE = Path(__file__).resolve()
PY = sys.executable

#: Seconds a single case may take before it counts as a hang.
CASE_TIMEOUT = 30


#: Invocations the driver runs before forking, to warm it up; each fails before writing anything.
WARM_UP = [
    ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--trace", "/dev/full"],
    ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--trials", "5", "--csv", "/dev/full"],
    ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--scheduler", "foo://x:1"],
    ["view", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--out", "/nonexistent-folder/v.png"],
    ["view", "--trace", "/nonexistent-folder/t.json", "--out", "/nonexistent-folder/v.png"],
    ["export", "/nonexistent-folder", "--csv", "/dev/full"],
    ["scenarios", "frob"],
    ["reproduce", "--trials", "0", "--out", "/nonexistent-folder/r"],
    ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--space", "alpha=0..2", "--trials", "0"],
]


# -- the driver (this file run as a script) ----------------------------------------


#: What the commands import lazily, imported once by the driver for all the children.
IMPORTS = ["pandas", "distributed", "matplotlib.backends.backend_agg", "weaverbots.engines.fast",
           "weaverbots.plotting.chart", "weaverbots.plotting.render", "weaverbots.reproduce",
           "weaverbots.rules.plugins", "weaverbots.storage", "weaverbots.tracefile"]


def _driver(spec_file: str) -> None:  # pragma: no cover - runs in its own process
    """Run every case of ``spec_file`` in a forked child; write their outcomes beside it.

    The spec is the list of cases, or ``{"cases": [...], "imports": [...], "warm_up": [...]}``
    for a corpus that needs less (or more) imported and warmed up than this one.
    """
    import importlib

    import weaverbots.cli as cli

    cli.click_command()
    spec = json.loads(Path(spec_file).read_text())
    if isinstance(spec, list):
        spec = {"cases": spec}
    for name in spec.get("imports", IMPORTS):
        importlib.import_module(name)

    # A command's first run in a process costs ten times its later ones (lazy
    # imports, caches): run each once here, failing before it writes anything,
    # so that every child starts warm.
    import contextlib
    import io

    for argv in spec.get("warm_up", WARM_UP):
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            cli.main(argv)
    import gc

    # What the children inherit stays out of their garbage collector: it would
    # touch, and so copy, every page of the parent's heap in each child.
    gc.collect()
    gc.freeze()
    cases = spec["cases"]
    results = {}
    running: dict[int, tuple[str, float]] = {}
    pending = list(cases)
    parallel = max(1, min(2, len(os.sched_getaffinity(0))))

    def start(case):
        out = Path(case["dir"]) / f".{case['id']}.out"
        err = Path(case["dir"]) / f".{case['id']}.err"
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            code = 70
            try:
                os.chdir(case["dir"])
                fd_in = os.open(os.devnull, os.O_RDONLY)
                os.dup2(fd_in, 0)
                os.dup2(os.open(out, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 1)
                os.dup2(os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 2)
                os.environ.update(case.get("env", {}))
                signal.alarm(CASE_TIMEOUT)
                sys.argv = ["weaverbots", *case["args"]]
                try:
                    cli.main()
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else 1
                import atexit

                atexit._run_exitfuncs()
                sys.stdout.flush()
                sys.stderr.flush()
            except BaseException:  # the driver's own failure: visible as a traceback in the case's stderr
                import traceback

                traceback.print_exc()
                sys.stderr.flush()
            os._exit(code)
        running[pid] = (case["id"], time.monotonic())

    while pending or running:
        while pending and len(running) < parallel:
            start(pending.pop(0))
        pid, status, usage = os.wait4(-1, 0)
        cid, t0 = running.pop(pid)
        d = Path(next(c["dir"] for c in cases if c["id"] == cid))
        results[cid] = {
            "code": os.waitstatus_to_exitcode(status),
            "out": (d / f".{cid}.out").read_text(errors="replace"),
            "err": (d / f".{cid}.err").read_text(errors="replace"),
            "seconds": time.monotonic() - t0,
            "cpu": usage.ru_utime + usage.ru_stime,
        }
    Path(spec_file + ".out").write_text(json.dumps(results))


if __name__ == "__main__":  # pragma: no cover
    _driver(sys.argv[1])
    sys.exit(0)


# -- fixtures ---------------------------------------------------------------------

TRACE_OK = None  # filled by the fixture: a valid trace's dict


def _store_state(folder: Path) -> tuple:
    """A store's integrity check, row count and bytes (for a damaged one, what SQLite says instead)."""
    path = folder / "results.sqlite"
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    try:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    except sqlite3.DatabaseError as exc:
        return str(exc), None, digest
    try:
        integrity = " ".join(r[0] for r in con.execute("PRAGMA integrity_check").fetchall())
    except sqlite3.DatabaseError as exc:
        integrity = str(exc)
    try:
        rows = con.execute("SELECT count(*) FROM points").fetchone()[0]
    except sqlite3.DatabaseError as exc:
        rows = str(exc)
    finally:
        con.close()
    return integrity, rows, digest


def _damage(folder: Path, how: str) -> None:
    """Damage the store in ``folder`` as a crash, a bad disk or a user's hand would."""
    path = folder / "results.sqlite"
    data = bytearray(path.read_bytes())
    if how == "corrupt":  # overwrite the points table's root page: its b-tree is no longer one
        con = sqlite3.connect(path)
        root = con.execute("SELECT rootpage FROM sqlite_master WHERE name = 'points'").fetchone()[0]
        size = con.execute("PRAGMA page_size").fetchone()[0]
        con.close()
        start = (root - 1) * size
        data[start:start + size] = b"\xde\xad" * (size // 2)
        path.write_bytes(bytes(data))
    elif how in ("no_runs", "no_points", "no_meta"):
        con = sqlite3.connect(path)
        con.execute(f"DROP TABLE {how[3:]}")
        con.commit()
        con.close()
    elif how == "garbage":
        path.write_bytes(b"these are not the rows you are looking for\n" * 100)
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "truncated":
        path.write_bytes(bytes(data[: len(data) // 2]))
    else:  # pragma: no cover
        raise ValueError(how)


def _cli(args, cwd, timeout=60, **kw):
    return subprocess.run([PY, "-m", "weaverbots.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, **kw)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A folder with a small results store, a valid trace, plugins, scenario files, odd files."""
    w = tmp_path_factory.mktemp("hostile")
    r = _cli(["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3,4", "--trials", "20", "--out", "store"], w)
    assert r.returncode == 0, r.stderr
    r = _cli(["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--trace", "trace.json"], w)
    assert r.returncode == 0, r.stderr
    files = {
        "my.toml": 'name = "mine"\nstate_units = [1, 2, 4]\n',
        "broken.toml": "state_units = [1, 2\n",
        "blank.toml": 'name = " "\nstate_units = [1, 2, 4]\n',
        "p_raise_import.py": "x = 1\nraise RuntimeError('plugin exploded')\n",
        "p_exit_import.py": "import sys\nsys.exit(3)\n",
        "p_exit0_import.py": "import sys\nsys.exit(0)\n",
        "p_syntax.py": "def f(:\n",
        "p_missing_module.py": "import weaverbots_no_such_module_xyz\n",
        "p_rules.py": (
            "import sys\nimport weaverbots\n\n"
            "@weaverbots.register_rule('boom')\ndef boom(values, rng, params):\n    return 1 // 0\n\n"
            "@weaverbots.register_rule('floaty')\ndef floaty(values, rng, params):\n    return 1.5\n\n"
            "@weaverbots.register_rule('nothing')\ndef nothing(values, rng, params):\n    return None\n\n"
            "@weaverbots.register_rule('faraway')\ndef faraway(values, rng, params):\n    return 999\n\n"
            "@weaverbots.register_rule('quitter')\ndef quitter(values, rng, params):\n    sys.exit('bye')\n\n"
            "@weaverbots.register_rule('keyerr')\ndef keyerr(values, rng, params):\n    return {}['x']\n"
        ),
        "p_good.py": ("import weaverbots\n\n@weaverbots.register_rule('zero')\n"
                      "def zero(values, rng, params):\n    return 0\n"),
        "p_signature.py": ("import weaverbots\n\n@weaverbots.register_rule('twoargs')\n"
                           "def twoargs(values, rng):\n    return 0\n"),
        "p_kernel_float.py": ("import numba\ntry:\n    from weaverbots.rules.compiled import kernel_rule\n"
                              "except ImportError:  # its older home\n"
                              "    from weaverbots.engines.fast import kernel_rule\n\n"
                              "@numba.njit(cache=False)\ndef half(values, state, alpha, ke_base, rvb_on_equal):\n"
                              "    return 1.5\n\nkernel_rule('half', half)\n"),
        "p_hijack.py": "import weaverbots\nweaverbots.register_rule('rvb', lambda v, r, p: 0, replace=True)\n",
        "p_badname.py": "import weaverbots\nweaverbots.register_rule('a b', lambda v, r, p: 0)\n",
        "notutf8.py": None,
        "empty.json": "",
        "notjson.json": "{not json",
        "list.json": "[1, 2, 3]",
        "null.json": "null",
        "number.json": "42",
        "string.json": '"weaverbots-trace"',
        "object.json": "{}",
        "ro.csv": "old\n",
    }
    for name, text in files.items():
        if text is None:
            (w / name).write_bytes(b"\xff\xfe\x00 not utf-8 \x81")
        else:
            (w / name).write_text(text)
    (w / "ro.csv").chmod(0o444)
    (w / "a_dir.csv").mkdir()
    (w / "a_dir.json").mkdir()
    (w / "link.json").symlink_to(w / "store" / "results.sqlite")
    (w / "link.png").symlink_to(w / "store" / "results.sqlite")
    (w / "full.png").symlink_to("/dev/full")  # dangling where there is no /dev/full: those cases skip
    (w / "DANGLING").mkdir()  # a store's file that is a link to nothing: a store made there would be elsewhere
    (w / "DANGLING" / "results.sqlite").symlink_to(w / "never-made.sqlite")
    shutil.copy(w / "store" / "results.sqlite", w / "other.db")
    os.mkfifo(w / "nobody.fifo")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(w / "a.sock"))
    sock.close()
    tr = json.loads((w / "trace.json").read_text())
    global TRACE_OK
    TRACE_OK = tr
    for name, change in _TRACE_BREAKS.items():
        d = json.loads(json.dumps(tr))
        change(d)
        (w / f"t_{name}.json").write_text(json.dumps(d))
    for name, constant in _TRACE_CONSTANTS.items():  # numbers JSON has not, that Python's json reads
        text = json.dumps(tr)
        assert '"value": [[' in text
        (w / f"t_{name}.json").write_text(text.replace('"value": [[', f'"value": [[{constant}, ', 1))
    for name, number in _TRACE_NUMBERS.items():  # in place of the first value: the row stays its width
        text = re.sub(r'"value": \[\[[^,\]]+', f'"value": [[{number}', json.dumps(tr), count=1)
        assert number in text
        (w / f"t_{name}.json").write_text(text)
    return w


def _set(d, key, value):
    d[key] = value


def _first_row(key, value):
    def change(d):
        d[key][0] = value
    return change


_TRACE_BREAKS = {
    "no_format": lambda d: d.pop("format"),
    "other_format": lambda d: _set(d, "format", "weaverbots-results"),
    "version": lambda d: _set(d, "version", 2),
    "no_state": lambda d: d.pop("state"),
    "no_params": lambda d: d.pop("params"),
    "params_list": lambda d: _set(d, "params", [1, 2]),
    "bad_params": lambda d: d["params"].update(robots=0),
    "unknown_param": lambda d: d["params"].update(warp=9),
    "robots_mismatch": lambda d: _set(d, "robots", d["robots"] + 1),
    "objects_mismatch": lambda d: _set(d, "objects", d["objects"] + 2),
    "steps_mismatch": lambda d: _set(d, "steps", d["steps"] + 5),
    "steps_string": lambda d: _set(d, "steps", "many"),
    "short_state_row": _first_row("state", "S"),
    "state_letter": lambda d: d["state"].__setitem__(-1, "X" * d["robots"]),
    "state_number": _first_row("state", 7),
    "timer_short": _first_row("timer", [0]),
    "timer_text": lambda d: d["timer"][0].__setitem__(0, "zero"),
    "target_range": lambda d: d["target"][0].__setitem__(0, 10**6),
    "occupancy_negative": lambda d: d["occupancy"][0].__setitem__(0, -3),
    "value_negative": lambda d: d["value"][0].__setitem__(0, -1.0),
    "units_short": lambda d: _set(d, "state_units", d["state_units"][:2]),
    "units_other": lambda d: _set(d, "state_units", [99.0] * len(d["state_units"])),
    "result_list": lambda d: _set(d, "result", [True]),
    "result_no_time": lambda d: d["result"].pop("time"),
    "result_success_text": lambda d: d["result"].update(success="yes"),
    "decision_short": lambda d: _set(d, "decisions", [[0, 1]]),
    "decision_robot": lambda d: _set(d, "decisions", [[0, 99, 0]]),
    "seed_negative": lambda d: _set(d, "seed", -1),
}


#: Traces with a number JSON does not have in their first value row.
_TRACE_CONSTANTS = {"value_nan": "NaN", "value_infinity": "Infinity", "value_minus_infinity": "-Infinity"}

#: Traces whose first value is a number JSON has but no float or 64-bit integer holds (it read as inf).
_TRACE_NUMBERS = {"value_past_the_floats": "1e400", "value_past_64_bits": "9" * 400}


# -- the corpus ----------------------------------------------------------------------

SIM = ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "3"]
SWEEP = ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--trials", "10"]
VIEW = ["view", "--scenario", "s1", "--rule", "rvb", "--robots", "3"]
TUNE = ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--space", "alpha=0..2"]
BIG = "99999999999999999999"
TWO64 = str(2**64)

#: (id, arguments, what the error line must name, store case?)
CASES: list[tuple[str, list[str], str, bool]] = [
    # -- an output path must not destroy a results store (or an input, or a non-file) --
    ("sweep-csv-into-store", SWEEP + ["--out", "S", "--csv", "S/results.sqlite"], "csv", True),
    ("sweep-parquet-into-store", SWEEP + ["--out", "S", "--parquet", "S/results.sqlite"], "parquet", True),
    ("sweep-csv-manifest", SWEEP + ["--out", "S", "--csv", "S/manifest.json"], "manifest.json", True),
    ("sweep-csv-wal", SWEEP + ["--out", "S", "--csv", "S/results.sqlite-wal"], "results.sqlite-wal", True),
    ("sweep-csv-store-no-out", SWEEP + ["--csv", "S/results.sqlite"], "csv", True),
    ("sweep-parquet-store-no-out", SWEEP + ["--parquet", "S/results.sqlite"], "parquet", True),
    ("export-csv-into-store", ["export", "S", "--csv", "S/results.sqlite"], "csv", True),
    ("export-parquet-into-store", ["export", "S", "--parquet", "S/results.sqlite"], "parquet", True),
    ("export-csv-manifest", ["export", "S", "--csv", "S/manifest.json"], "manifest.json", True),
    ("export-csv-shm", ["export", "S", "--csv", "S/results.sqlite-shm"], "results.sqlite-shm", True),
    ("export-csv-journal", ["export", "S", "--csv", "S/results.sqlite-journal"], "results.sqlite-journal", True),
    ("export-other-db", ["export", "S", "--csv", "other.db"], "other.db", True),
    ("export-symlink-to-store", ["export", "S", "--csv", "link.json"], "link.json", True),
    ("export-same-file-twice", ["export", "S", "--csv", "x.out", "--parquet", "x.out"], "x.out", True),
    ("export-csv-dir", ["export", "S", "--csv", "a_dir.csv"], "a_dir.csv", True),
    ("export-csv-store-dir", ["export", "S", "--csv", "S"], "csv", True),
    ("export-csv-readonly", ["export", "S", "--csv", "ro.csv"], "ro.csv", True),
    ("export-csv-socket", ["export", "S", "--csv", "a.sock"], "a.sock", True),
    ("export-csv-no-folder", ["export", "S", "--csv", "nowhere/x.csv"], "nowhere", True),
    ("export-csv-empty-path", ["export", "S", "--csv", ""], "csv", True),
    ("export-two-stdout", ["export", "S", "--csv", "-", "--parquet", "-"], "csv", True),
    ("export-stdout-and-json", ["export", "S", "--csv", "-", "--json"], "json", True),
    ("export-nothing", ["export", "S"], "export", True),
    ("export-missing-folder", ["export", "nope", "--csv", "x.csv"], "nope", False),
    ("export-file-not-folder", ["export", "my.toml", "--csv", "x.csv"], "my.toml", False),
    ("export-empty-folder", ["export", "a_dir.json", "--csv", "x.csv"], "a_dir.json", False),
    ("sweep-two-stdout", SWEEP + ["--csv", "-", "--json"], "json", False),
    ("simulate-two-stdout", SIM + ["--trace", "-", "--json"], "json", False),
    ("simulate-trace-into-store", SIM + ["--trace", "S/results.sqlite"], "trace", True),
    ("simulate-trace-manifest", SIM + ["--trace", "S/manifest.json"], "trace", True),
    ("simulate-trace-symlink-store", SIM + ["--trace", "link.json"], "link.json", True),
    ("simulate-trace-other-db", SIM + ["--trace", "other.db"], "other.db", False),
    ("simulate-trace-dir", SIM + ["--trace", "a_dir.json"], "a_dir.json", False),
    ("simulate-trace-readonly", SIM + ["--trace", "ro.csv"], "ro.csv", False),
    ("simulate-trace-no-folder", SIM + ["--trace", "nowhere/t.json"], "nowhere", False),
    ("simulate-trace-socket", SIM + ["--trace", "a.sock"], "a.sock", False),
    ("simulate-trace-over-scenario", ["simulate", "--scenario", "my.toml", "--rule", "rvb", "--robots", "3",
                                      "--trace", "my.toml"], "my.toml", False),
    ("simulate-trace-over-plugin", ["--plugin", "p_good.py", "simulate", "--scenario", "s1", "--rule", "zero",
                                    "--robots", "3", "--trace", "p_good.py"], "p_good.py", False),
    ("sweep-csv-over-plugin", ["--plugin", "p_good.py", "sweep", "--scenario", "s1", "--rule", "zero",
                               "--robots", "3", "--trials", "2", "--csv", "p_good.py"], "p_good.py", False),
    ("view-over-trace", ["view", "--trace", "trace.html", "--out", "trace.html"], "trace.html", False),
    ("sweep-csv-over-scenario", ["sweep", "--scenario", "my.toml", "--rule", "rvb", "--robots", "3", "--trials",
                                 "5", "--csv", "my.toml"], "my.toml", False),
    ("view-out-symlink-store", VIEW + ["--out", "link.png"], "link.png", True),
    ("view-out-store", VIEW + ["--out", "S/results.sqlite"], "out", True),
    ("view-out-dir", VIEW + ["--out", "a_dir.csv"], "a_dir.csv", False),
    ("view-out-no-folder", VIEW + ["--out", "nowhere/v.png"], "nowhere", False),
    ("view-out-extension", VIEW + ["--out", "v.bmp"], "out", False),
    ("view-trace-and-out-same", ["view", "--trace", "trace.json", "--out", "trace.json"], "out", False),
    # -- damaged stores: diagnosed, never written to --
    *[(f"{cmd}-{how.replace('_', '-')}-store", args, "S", how)
      for how in ("corrupt", "no_runs", "no_points", "no_meta", "garbage", "empty", "truncated")
      for cmd, args in (("export", ["export", "S", "--csv", "d.csv"]),
                        ("sweep", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3,4",
                                   "--trials", "20", "--out", "S"]),
                        ("sweep-new-points", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3..6",
                                              "--trials", "20", "--out", "S"]))],
    ("export-json-corrupt-store", ["export", "S", "--json"], "S", "corrupt"),
    # -- a full disk is one error line --
    ("export-csv-full-disk", ["export", "S", "--csv", "/dev/full"], "/dev/full", True),
    ("export-parquet-full-disk", ["export", "S", "--parquet", "/dev/full"], "/dev/full", True),
    ("sweep-csv-full-disk", SWEEP + ["--csv", "/dev/full"], "/dev/full", False),
    ("simulate-trace-full-disk", SIM + ["--trace", "/dev/full"], "/dev/full", False),
    ("view-full-disk", VIEW + ["--out", "full.png"], "full.png", False),
    # -- numbers beyond what a machine holds; digits of other scripts --
    ("simulate-robots-huge", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", BIG], "robots", False),
    ("simulate-robots-memory", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "10000000000"],
     "robots", False),
    ("simulate-robots-fullwidth", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "３"], "robots", False),
    ("simulate-robots-arabic", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "٣"], "robots", False),
    ("simulate-robots-float", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "3.5"], "robots", False),
    ("simulate-robots-exp", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "1e3"], "robots", False),
    ("simulate-robots-zero", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "0"], "robots", False),
    ("simulate-robots-negative", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "-4"], "robots", False),
    ("simulate-robots-empty", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", ""], "robots", False),
    ("simulate-seed-2**64", SIM + ["--seed", TWO64], "seed", False),
    ("simulate-seed-negative", SIM + ["--seed", "-1"], "seed", False),
    ("simulate-seed-fullwidth", SIM + ["--seed", "１２"], "seed", False),
    ("simulate-trial-huge", SIM + ["--trial", BIG], "trial", False),
    ("simulate-trial-2**62", SIM + ["--trial", str(2**62)], "trial", False),
    ("simulate-trial-negative", SIM + ["--trial", "-1"], "trial", False),
    ("simulate-trace-robots-memory", ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "100000000",
                                      "--trace", "big.json"], "robots", False),
    ("simulate-trace-time-limit-memory", SIM + ["--set", "time_limit=1000000000000", "--trace", "big.json"],
     "time_limit", False),
    ("view-time-limit-memory", VIEW + ["--set", "time_limit=1000000000000", "--out", "v.png"], "time_limit", False),
    ("simulate-set-robots", SIM + ["--set", "robots=5"], "robots", False),
    ("simulate-set-rule", SIM + ["--set", "rule=random"], "rule", False),
    ("simulate-set-fullwidth", SIM + ["--set", "w_time=１００"], "w_time", False),
    ("simulate-set-fullwidth-units", SIM + ["--set", "state_units=[1,２,4]"], "state_units", False),
    ("simulate-set-nan", SIM + ["--set", "alpha=nan"], "alpha", False),
    ("simulate-set-inf-ke", SIM + ["--set", "ke_base=inf"], "ke_base", False),
    ("sweep-out-empty", SWEEP + ["--out", ""], "out", False),  # an unset variable: not the current folder
    ("sweep-out-equals-empty", SWEEP + ["--out="], "out", False),
    ("firmware-out-empty", ["firmware", "--out", ""], "out", False),  # (it wrote the C files here)
    ("sweep-csv-empty", SWEEP + ["--out", "S", "--csv", ""], "csv", True),
    ("simulate-trace-empty", SIM + ["--trace", ""], "trace", False),
    ("simulate-set-int-past-the-floats", SIM + ["--set", f"alpha={10**400}"], "alpha", False),
    ("simulate-set-units-int-past-the-floats", SIM + ["--set", f"state_units=[1,{10**400}]"], "state_units", False),
    ("sweep-set-int-past-64-bits", SWEEP + ["--set", f"w_time={10**30}", "--out", "S64"], "w_time", False),
    ("simulate-set-unknown", SIM + ["--set", "warp=9"], "warp", False),
    ("simulate-set-no-equals", SIM + ["--set", "w_time"], "--set", False),
    ("simulate-set-no-name", SIM + ["--set", "=1"], "--set", False),
    ("simulate-scenario-twice", SIM + ["--scenario", "s3"], "scenario: given twice", False),  # (the last won)
    ("sweep-seed-twice", SWEEP + ["--seed", "1", "--seed=2", "--out", "S2"], "seed: given twice", False),
    ("simulate-set-twice", SIM + ["--set", "alpha=1", "--set", "alpha=2"], "alpha", False),
    ("sweep-into-a-dangling-store-link", SWEEP + ["--out", "DANGLING"], "is a link to a file that does not exist",
     False),
    ("simulate-set-empty-value", SIM + ["--set", "w_time="], "w_time", False),
    ("simulate-set-float-int", SIM + ["--set", "w_time=1.5"], "w_time", False),
    ("simulate-set-bool", SIM + ["--set", "reset_wait=maybe"], "reset_wait", False),
    ("simulate-set-units-empty", SIM + ["--set", "state_units=[]"], "state_units", False),
    ("simulate-set-units-negative", SIM + ["--set", "state_units=[1,-2]"], "state_units", False),
    ("simulate-set-units-unbalanced", SIM + ["--set", "state_units=[1,2"], "state_units", False),
    ("simulate-set-capacity", SIM + ["--set", "capacity=2"], "capacity", False),
    ("simulate-engine", SIM + ["--engine", "warp"], "engine", False),
    ("simulate-rule-unknown", ["simulate", "--scenario", "s1", "--rule", "nope", "--robots", "3"], "rule", False),
    ("simulate-scenario-unknown", ["simulate", "--scenario", "nope", "--rule", "rvb", "--robots", "3"],
     "nope", False),
    ("simulate-scenario-broken", ["simulate", "--scenario", "broken.toml", "--rule", "rvb", "--robots", "3"],
     "broken.toml", False),
    ("simulate-scenario-blank-name", ["simulate", "--scenario", "blank.toml", "--rule", "rvb", "--robots", "3"],
     "name: ' ' is not allowed", False),
    ("simulate-unknown-option", SIM + ["--warp"], "--warp", False),
    ("simulate-missing-robots", ["simulate", "--scenario", "s1", "--rule", "rvb"], "--robots", False),
    ("sweep-robots-range-huge", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "1..1000000000"],
     "robots", False),
    ("sweep-robots-huge", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", BIG], "robots", False),
    ("sweep-robots-range-end-huge", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", f"3..{BIG}"],
     "robots", False),
    ("sweep-robots-range-step-huge", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots",
                                      f"3..{BIG}:1000000000"], "robots", False),
    ("sweep-robots-memory", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3,50000000000"],
     "robots", False),
    ("sweep-robots-fullwidth", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "３..５"], "robots", False),
    ("sweep-robots-open-range", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3.."], "robots", False),
    ("sweep-robots-backwards", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "5..3"], "robots", False),
    ("sweep-robots-step-zero", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3..9:0"], "robots", False),
    ("sweep-robots-zero", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "0..3"], "robots", False),
    ("sweep-robots-empty-item", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3,,4"], "robots", False),
    ("sweep-grid-memory", ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "1..1000000",
                           "--set", "alpha=" + ",".join(str(i / 100) for i in range(1000))], "points", False),
    ("sweep-trials-1e20", SWEEP[:-2] + ["--trials", "1e20"], "trials", False),
    ("sweep-trials-huge", SWEEP[:-2] + ["--trials", "100000000000000000000"], "trials", False),
    ("sweep-trials-memory", SWEEP[:-2] + ["--trials", "10000000000000"], "trials", False),
    ("sweep-trials-zero", SWEEP[:-2] + ["--trials", "0"], "trials", False),
    ("sweep-trials-fullwidth", SWEEP[:-2] + ["--trials", "５"], "trials", False),
    ("sweep-seed-2**64-out", SWEEP + ["--seed", TWO64, "--out", "newstore"], "seed", False),
    ("sweep-seed-2**63-out", SWEEP + ["--seed", str(2**63), "--out", "newstore"], "seed", False),
    ("sweep-seed-negative", SWEEP + ["--seed", "-5"], "seed", False),
    ("sweep-workers-zero", SWEEP + ["--workers", "0"], "workers", False),
    ("sweep-workers-huge", SWEEP + ["--workers", BIG], "workers", False),
    ("sweep-chunk-zero", SWEEP + ["--chunk-trials", "0"], "chunk-trials", False),
    ("sweep-set-robots", SWEEP + ["--set", "robots=5"], "robots", False),
    ("sweep-set-fullwidth", SWEEP + ["--set", "alpha=０.5"], "alpha", False),
    ("sweep-rule-empty", ["sweep", "--scenario", "s1", "--rule", "rvb,", "--robots", "3"], "rule", False),
    ("sweep-engine", SWEEP + ["--engine", "warp"], "engine", False),
    ("sweep-out-is-file", SWEEP + ["--out", "ro.csv"], "ro.csv", False),
    ("view-robots-10M", ["view", "--scenario", "s1", "--rule", "rvb", "--robots", "10000000", "--out", "v.png"],
     "robots", False),
    ("view-robots-huge", ["view", "--scenario", "s1", "--rule", "rvb", "--robots", BIG, "--out", "v.png"],
     "robots", False),
    ("view-robots-fullwidth", ["view", "--scenario", "s1", "--rule", "rvb", "--robots", "３", "--out", "v.png"],
     "robots", False),
    ("view-seed-negative", VIEW + ["--seed", "-1", "--out", "v.png"], "seed", False),
    ("view-trial-huge", VIEW + ["--trial", BIG, "--out", "v.png"], "trial", False),
    ("view-fps-zero", VIEW + ["--fps", "0", "--out", "v.gif"], "fps", False),
    ("view-frames-huge", VIEW + ["--max-frames", BIG, "--out", "v.gif"], "max-frames", False),
    ("view-set-robots", VIEW + ["--set", "robots=5", "--out", "v.png"], "robots", False),
    ("view-missing-rule", ["view", "--scenario", "s1", "--robots", "3", "--out", "v.png"], "rule", False),
    ("reproduce-trials-huge", ["reproduce", "--trials", "100000000000000000000", "--out", "R"], "trials", False),
    ("reproduce-trials-fullwidth", ["reproduce", "--trials", "４０", "--out", "R"], "trials", False),
    ("reproduce-seed-2**64", ["reproduce", "--seed", TWO64, "--out", "R"], "seed", False),
    ("reproduce-workers-zero", ["reproduce", "--workers", "0", "--out", "R"], "workers", False),
    ("reproduce-engine", ["reproduce", "--engine", "warp", "--out", "R"], "engine", False),
    ("reproduce-out-file", ["reproduce", "--quick", "--out", "my.toml"], "my.toml", False),
    ("reproduce-out-store-file", ["reproduce", "--quick", "--out", "S/results.sqlite"], "S/results.sqlite", True),
    ("tune-budget-huge", TUNE + ["--budget", BIG], "budget", False),
    ("tune-trials-huge", TUNE + ["--trials", BIG], "trials", False),
    ("tune-trials-fullwidth", TUNE + ["--trials", "１０"], "trials", False),
    ("tune-seed-2**64", TUNE + ["--seed", TWO64], "seed", False),
    ("tune-robots-range-huge", ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "1..1000000000",
                                "--space", "alpha=0..2"], "robots", False),
    ("tune-scheduler-scheme", TUNE + ["--scheduler", "foo://x:1"], "scheduler", False),
    ("tune-out-store-file", TUNE + ["--out", "S/results.sqlite"], "S/results.sqlite", True),
    ("scenarios-bad-action", ["scenarios", "frob"], "frob", False),
    ("scenarios-show-missing", ["scenarios", "show"], "scenarios show", False),
    ("scenarios-show-unknown", ["scenarios", "show", "nope"], "nope", False),
    ("scenarios-show-broken", ["scenarios", "show", "broken.toml"], "broken.toml", False),
    # -- the user's own code --
    ("plugin-raises-at-import", ["--plugin", "p_raise_import.py", "scenarios"], "p_raise_import.py", False),
    ("plugin-exits-at-import", ["--plugin", "p_exit_import.py", "scenarios"], "p_exit_import.py", False),
    ("plugin-exits-0-at-import", ["--plugin", "p_exit0_import.py", "scenarios"], "p_exit0_import.py", False),
    ("plugin-syntax", ["--plugin", "p_syntax.py", "scenarios"], "p_syntax.py", False),
    ("plugin-missing-module", ["--plugin", "p_missing_module.py", "scenarios"], "p_missing_module.py", False),
    ("plugin-not-utf8", ["--plugin", "notutf8.py", "scenarios"], "notutf8.py", False),
    ("plugin-missing-file", ["--plugin", "nope.py", "scenarios"], "nope.py", False),
    ("plugin-directory", ["--plugin", "a_dir.csv", "scenarios"], "a_dir.csv", False),
    ("plugin-bad-rule-name", ["--plugin", "p_badname.py", "scenarios"], "p_badname.py", False),
    ("plugin-replaces-paper-rule", ["--plugin", "p_hijack.py", "simulate", "--scenario", "s1", "--rule", "rvb",
                                    "--robots", "3"], "p_hijack.py", False),
    ("plugin-wrong-signature", ["--plugin", "p_signature.py", "scenarios"], "twoargs", False),
    ("rule-raises-simulate", ["--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "boom",
                              "--robots", "3"], "p_rules.py", False),
    ("rule-raises-reference", ["--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "boom",
                               "--robots", "3", "--engine", "reference"], "boom", False),
    ("rule-raises-sweep-threads", ["--plugin", "p_rules.py", "sweep", "--scenario", "s1", "--rule", "boom",
                                   "--robots", "3,4,5", "--trials", "4", "--workers", "2"], "boom", False),
    ("rule-raises-sweep-processes", ["--plugin", "p_rules.py", "sweep", "--scenario", "s1", "--rule", "boom",
                                     "--robots", "3,4", "--trials", "4", "--workers", "2", "--engine", "reference"],
     "p_rules.py", False),
    ("rule-raises-view", ["--plugin", "p_rules.py", "view", "--scenario", "s1", "--rule", "keyerr", "--robots", "3",
                          "--out", "v.png"], "keyerr", False),
    ("rule-raises-trace", ["--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "keyerr",
                           "--robots", "3", "--trace", "kt.json"], "keyerr", False),
    ("rule-returns-float", ["--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "floaty",
                            "--robots", "3"], "floaty", False),
    ("rule-returns-none", ["--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "nothing",
                           "--robots", "3"], "nothing", False),
    ("rule-returns-out-of-range", ["--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "faraway",
                                   "--robots", "3"], "faraway", False),
    ("rule-calls-exit", ["--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "quitter",
                         "--robots", "3"], "quitter", False),
    ("rule-calls-exit-sweep", ["--plugin", "p_rules.py", "sweep", "--scenario", "s1", "--rule", "quitter",
                               "--robots", "3", "--trials", "3"], "quitter", False),
    ("kernel-returns-float-fast", ["--plugin", "p_kernel_float.py", "simulate", "--scenario", "s1", "--rule", "half",
                                   "--robots", "3"], "half", False),
    ("kernel-returns-float-reference", ["--plugin", "p_kernel_float.py", "simulate", "--scenario", "s1", "--rule",
                                        "half", "--robots", "3", "--engine", "reference"], "half", False),
    # -- trace files --
    ("trace-missing", ["view", "--trace", "nope.json", "--out", "v.png"], "nope.json", False),
    ("trace-directory", ["view", "--trace", "a_dir.json", "--out", "v.png"], "a_dir.json", False),
    ("trace-endless-device", ["view", "--trace", "/dev/zero", "--out", "v.png"], "/dev/zero", False),
    ("trace-empty", ["view", "--trace", "empty.json", "--out", "v.png"], "empty.json", False),
    ("trace-not-json", ["view", "--trace", "notjson.json", "--out", "v.png"], "notjson.json", False),
    ("trace-not-utf8", ["view", "--trace", "notutf8.py", "--out", "v.png"], "notutf8.py", False),
    ("trace-list", ["view", "--trace", "list.json", "--out", "v.png"], "list.json", False),
    ("trace-null", ["view", "--trace", "null.json", "--out", "v.png"], "null.json", False),
    ("trace-number", ["view", "--trace", "number.json", "--out", "v.png"], "number.json", False),
    ("trace-string", ["view", "--trace", "string.json", "--out", "v.png"], "string.json", False),
    ("trace-empty-object", ["view", "--trace", "object.json", "--out", "v.png"], "object.json", False),
    ("trace-with-robots", ["view", "--trace", "trace.json", "--robots", "3", "--out", "v.png"], "trace", False),
    ("view-fps-for-a-chart", VIEW + ["--fps", "5", "--out", "v.png"], "fps", False),  # (it was ignored)
    ("trace-with-seed", ["view", "--trace", "trace.json", "--seed", "5", "--out", "v.png"], "trace", False),
    ("trace-with-trial", ["view", "--trace", "trace.json", "--trial", "2", "--out", "v.png"], "trace", False),
    *[(f"trace-{name.replace('_', '-')}", ["view", "--trace", f"t_{name}.json", "--out", "v.html"],
       f"t_{name}.json", False) for name in [*_TRACE_BREAKS, *_TRACE_CONSTANTS]],
    *[(f"trace-{name.replace('_', '-')}", ["view", "--trace", f"t_{name}.json", "--out", "v.png"],
       f"t_{name}.json", False) for name in _TRACE_NUMBERS],
    # -- cluster addresses (malformed: at once, before any work) --
    ("scheduler-port-letters", SWEEP + ["--scheduler", "tcp://127.0.0.1:abc"], "scheduler", False),
    ("scheduler-scheme", SWEEP + ["--scheduler", "foo://127.0.0.1:8786"], "scheduler", False),
    ("scheduler-tls-no-certs", SWEEP + ["--scheduler", "tls://127.0.0.1:1"], "scheduler", False),
    ("scheduler-no-scheme", SWEEP + ["--scheduler", "127.0.0.1:8786"], "scheduler", False),
    ("scheduler-no-host", SWEEP + ["--scheduler", "tcp://:8786"], "scheduler", False),
    ("scheduler-no-port", SWEEP + ["--scheduler", "tcp://127.0.0.1"], "scheduler", False),
    ("scheduler-port-range", SWEEP + ["--scheduler", "tcp://127.0.0.1:99999"], "scheduler", False),
    ("scheduler-port-zero", SWEEP + ["--scheduler", "tcp://127.0.0.1:0"], "scheduler", False),
    ("scheduler-refused", SWEEP + ["--scheduler", "tcp://127.0.0.1:1"], "scheduler", False),
    ("scheduler-empty", SWEEP + ["--scheduler", ""], "scheduler", False),
    ("reproduce-scheduler-scheme", ["reproduce", "--quick", "--scheduler", "foo://x:1", "--out", "R"],
     "scheduler", False),
]


#: The temporary file of a writer killed outright (no process has this id).
STALE = ".stale.csv.999999999-abcdef.tmp"

#: Runs through the same driver that are not hostile: what a success leaves, what --debug adds.
MORE = {
    "ok-export-dash": ["export", "S", "--csv", "-"],
    "ok-export-dev-stdout": ["export", "S", "--csv", "/dev/stdout"],
    "ok-trace-dash": SIM + ["--trace", "-"],
    "ok-stale-temporary": ["export", "S", "--csv", "stale.csv"],
    "debug-traceback": ["--debug", "--plugin", "p_rules.py", "simulate", "--scenario", "s1", "--rule", "boom",
                        "--robots", "3", "--engine", "reference"],
}


def _case_dir(world: Path, cid: str, store_case: bool) -> Path:
    d = world / "cases" / cid
    d.mkdir(parents=True)
    for item in world.iterdir():
        if item.name in ("cases", "store"):
            continue
        (d / item.name).symlink_to(item) if not item.is_symlink() else (d / item.name).symlink_to(os.readlink(item))
    if store_case:
        shutil.copytree(world / "store", d / "S")
        (d / "link.json").unlink()
        (d / "link.json").symlink_to(d / "S" / "results.sqlite")
        if isinstance(store_case, str):
            _damage(d / "S", store_case)
    else:
        (d / "S").symlink_to(world / "store")
    return d


@pytest.fixture(scope="module")
def corpus(world):
    """Run every case (through the driver); their outcomes by id, with the stores before."""
    spec, before = [], {}
    for cid, args, _, store_case in CASES:
        d = _case_dir(world, cid, store_case)
        if store_case:
            before[cid] = _store_state(d / "S")
        spec.append({"id": cid, "args": args, "dir": str(d)})
    for cid, args in MORE.items():  # runs that succeed, or say more than one line
        d = _case_dir(world, cid, True)
        spec.append({"id": cid, "args": args, "dir": str(d)})
    (world / "cases" / "ok-stale-temporary" / STALE).write_text("half")  # its writer is dead
    spec_file = world / "cases.json"
    spec_file.write_text(json.dumps(spec))
    proc = subprocess.run([PY, str(HERE), str(spec_file)], capture_output=True, text=True,
                          timeout=CASE_TIMEOUT * len(CASES))
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads(Path(str(spec_file) + ".out").read_text())
    return results, before


def test_corpus_is_large_and_unique():
    ids = [c[0] for c in CASES]
    assert len(ids) == len(set(ids)) and len(ids) >= 150


@pytest.mark.slow
@pytest.mark.parametrize("cid, args, names, store_case", CASES, ids=[c[0] for c in CASES])
def test_hostile_input_is_one_error_line(corpus, world, cid, args, names, store_case):
    if not os.path.exists("/dev/full") and any("full" in a for a in args):
        pytest.skip("no /dev/full here to stand for a full disk")
    results, before = corpus
    r = results[cid]
    lines = r["err"].splitlines()
    assert "Traceback" not in r["err"], r["err"]
    assert r["code"] == 2, (r["code"], r["err"], r["out"][-500:])
    assert len(lines) == 1 and lines[0].startswith("error: "), r["err"]
    assert names in lines[0], lines[0]
    if store_case:
        after = _store_state(world / "cases" / cid / "S")
        assert after == before[cid]
        if store_case is True:
            assert after[0] == "ok"


# -- cases that need a real console script, or that check what a success leaves ---------


@pytest.mark.slow
def test_sigterm_mid_sweep_keeps_points_and_says_so(world):
    """SIGTERM takes Ctrl-C's path: exit 143, one line, finished points kept, the run marked interrupted."""
    out = world / "term_store"
    proc = subprocess.Popen([PY, "-m", "weaverbots.cli", "sweep", "--scenario", "s1", "--rule", "rvb",
                             "--robots", "3..40", "--trials", "100", "--engine", "reference", "--workers", "1",
                             "--out", str(out)], cwd=world, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until the first point is stored
        time.sleep(0.2)
        db = out / "results.sqlite"
        if db.exists():
            con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
            try:
                if con.execute("SELECT count(*) FROM points").fetchone()[0] >= 1:
                    break
            except sqlite3.DatabaseError:
                pass
            finally:
                con.close()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: terminated by SIGTERM") and "rerun" in lines[0], err
    con = sqlite3.connect(out / "results.sqlite")
    try:
        status = con.execute("SELECT status FROM runs ORDER BY run_id DESC LIMIT 1").fetchone()[0]
        points = con.execute("SELECT count(*) FROM points").fetchone()[0]
    finally:
        con.close()
    assert status == "interrupted" and 1 <= points < 38


@pytest.mark.slow
def test_unreachable_scheduler_is_one_line(world):
    """Something that accepts connections but is no scheduler: one line, without Dask's own lines."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    port = srv.getsockname()[1]
    try:
        r = _cli(SWEEP + ["--scheduler", f"tcp://127.0.0.1:{port}"], world, timeout=30)
    finally:
        srv.close()
    lines = r.stderr.splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("error: scheduler:") and "within 5 s" in lines[0]


@pytest.mark.slow
def test_pipes_and_stdout_are_written_in_place(world, corpus):
    """A FIFO stays a FIFO; - and /dev/stdout (a pipe here, a file in the driver) are standard output."""
    fifo = world / "out.fifo"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    r = _cli(["export", "store", "--csv", str(fifo)], world)
    got = reader.communicate(timeout=30)[0].decode()
    assert r.returncode == 0, r.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and got.startswith("scenario,") and len(got.splitlines()) == 3
    r = _cli(["export", "store", "--csv", "/dev/stdout"], world)
    assert r.returncode == 0 and r.stdout.startswith("scenario,") and len(r.stdout.splitlines()) == 3
    results, _ = corpus
    for cid in ("ok-export-dash", "ok-export-dev-stdout"):
        out = results[cid]["out"]
        assert results[cid]["code"] == 0 and out.startswith("scenario,") and len(out.splitlines()) == 3, cid
    assert results["ok-trace-dash"]["code"] == 0
    assert json.loads(results["ok-trace-dash"]["out"])["format"] == "weaverbots-trace"


@pytest.mark.slow
def test_a_debug_flag_shows_the_traceback(corpus):
    r = corpus[0]["debug-traceback"]
    assert r["code"] == 2 and "Traceback" in r["err"] and "ZeroDivisionError" in r["err"]
    assert r["err"].splitlines()[-1].startswith("error: rule 'boom' (p_rules.py, line 6)")


@pytest.mark.slow
def test_a_stale_temporary_of_a_killed_writer_is_removed(world, corpus):
    r = corpus[0]["ok-stale-temporary"]
    d = world / "cases" / "ok-stale-temporary"
    assert r["code"] == 0 and (d / "stale.csv").read_text().startswith("scenario,")
    assert [p.name for p in d.glob(".stale.csv.*")] == []  # the dead writer's temporary, and ours


# -- in-process: a full disk on a regular file --------------------------------------------


def test_a_full_disk_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    import errno

    from weaverbots import _io

    target = tmp_path / "points.csv"
    target.write_text("the old content\n")

    def full(fd, data):
        os.write(fd, bytes(data[:10]))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(_io, "_write_all", full)
    with pytest.raises(_io.OutputError) as info:
        _io.write_text(target, "new,content\n" * 1000, "csv")
    message = str(info.value)
    assert message.startswith("csv: cannot write") and "disk is full" in message and "\n" not in message
    assert target.read_text() == "the old content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["points.csv"]


def test_an_interrupted_write_leaves_no_temporary(tmp_path, monkeypatch):
    from weaverbots import _io

    def interrupted(fd, data):
        raise KeyboardInterrupt

    monkeypatch.setattr(_io, "_write_all", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _io.write_bytes(tmp_path / "x.parquet", b"data", "parquet")
    assert list(tmp_path.iterdir()) == []
