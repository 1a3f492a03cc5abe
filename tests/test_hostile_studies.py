"""A hostile user's corpus for the study commands, users' rules and interrupts (issue 25).

Written from docs/errors.md's promise: one line on stderr starting with the
words given here, exit status 2, no traceback, and every file on disk as it
was (each study folder's files compared byte for byte, before and after).

The cases run through the driver of ``tests/test_hostile.py`` (one process
imports the command line once and forks a child per case), with a light
warm-up: the not-slow table costs a few seconds of CPU in all. Cases that
run a study, start worker processes, send signals or need a fresh process
(its environment read at start) are marked slow.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import test_hostile as H

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the corpus driver forks")

MARK = "weaverbots-study.json"
QUICK_TUNE = ["--space", "alpha=0..2", "--budget", "2", "--batch", "2", "--trials", "5", "--confirm-top", "1",
              "--confirm-trials", "5", "--workers", "1", "--no-figures"]
TUNE = ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--space", "alpha=0..2", "--trials", "10"]
SWEEP = ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--trials", "3"]
MEM_SIM = ["--plugin", "mem_boom.py", "simulate", "--scenario", "s1", "--rule", "mboom", "--robots", "12",
           "--set", "release_interval=0",
           "--set", "capacity=3", "--engine", "reference"]

# -- the user's code ---------------------------------------------------------------

#: A rule with memory that fails at the event named by $BOOM (each on a line of its own).
MEM_BOOM = '''import os, sys
from weaverbots.rules.memory import MemoryRule, memory_rule

BOOM = os.environ.get("BOOM", "")


class Boom(MemoryRule):
    size = 1

    def start(self, memory, params):
        if BOOM == "start":
            raise ValueError("boom at start")

    def choose(self, values, rng, params, memory, t):
        if BOOM == "choose":
            raise ValueError("boom at choose")
        if BOOM == "exit":
            sys.exit(4)
        if BOOM == "memory":
            raise MemoryError()
        if BOOM == "kbint":
            raise KeyboardInterrupt
        return rng.below(values.size)

    def join(self, memory, occupancy, t, params):
        if BOOM == "join":
            raise ValueError("boom at join")
        return 0 if BOOM == "badwait" else None

    def full(self, memory, t, params):
        if BOOM == "full":
            raise ValueError("boom at full")

    def others_join(self, memory, occupancy, t, params):
        if BOOM == "others_join":
            raise ValueError("boom at others_join")

    def give_up(self, memory, occupancy, t, params):
        if BOOM == "give_up":
            raise ValueError("boom at give_up")

    def display(self, memory, params):
        return {"m": "not a number"} if BOOM == "display" else {"m": float(memory[0])}


memory_rule("mboom", Boom())
'''

PLUGINS = {
    "mem_boom.py": MEM_BOOM,
    "p_own_adaptive.py": ("from weaverbots.rules.memory import MemoryRule, memory_rule\n\n"
                          "class Mine(MemoryRule):\n    def choose(self, values, rng, params, memory, t):\n"
                          "        return 0\n\nmemory_rule('rvb-selftune', Mine())\n"),
    "p_replace_wait.py": "import weaverbots\nweaverbots.register_rule('rvb-wait', lambda v, r, p: 0, replace=True)\n",
    "p_good.py": "import weaverbots\n\n@weaverbots.register_rule('zero')\ndef zero(values, rng, params):\n    return 0\n",
    "p_hang.py": ("import time\nimport weaverbots\n\n@weaverbots.register_rule('hang5')\n"
                  "def hang5(values, rng, params):\n    if params.robots == 5:\n        time.sleep(10**6)\n"
                  "    return rng.below(values.size)\n"),
    "p_kernel_boom.py": ("import numba\nfrom weaverbots.rules.compiled import kernel_rule\n\n\n"
                         "@numba.njit(cache=False)\ndef kboom(values, state, alpha, ke_base, rvb_on_equal):\n"
                         "    if values.max() > 0.0:\n        raise ValueError('kernel exploded')\n    return 0\n\n\n"
                         "kernel_rule('kboom', kboom)\n"),
    "p_mine_v1.py": "import weaverbots\n\n@weaverbots.register_rule('mine')\ndef mine(values, rng, params):\n    return 0\n",
    "p_mine_v2.py": ("import weaverbots\n\n@weaverbots.register_rule('mine')\ndef mine(values, rng, params):\n"
                     "    return rng.below(values.size)\n"),
}


def _line(text: str, needle: str) -> int:
    """The line of ``text`` that holds ``needle`` (the line a message must name)."""
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def _rule_error(event: str, needle: str) -> str:
    at = "in its memory display" if event == "display" else f"at its {event} event"
    return f"error: rule 'mboom' (mem_boom.py, line {_line(MEM_BOOM, needle)}), {at}"


# -- the study folders of the world -------------------------------------------------


def _mark(folder: Path, kind: str, key, files: dict | None = None) -> Path:
    """A study folder as its command leaves it: the mark, then its files."""
    from weaverbots.study_folder import claim

    claim(folder, kind, key).create()
    for name, text in (files or {}).items():
        (folder / name).write_text(text)
    return folder


def _tune_key(seed: int = 0) -> dict:
    from weaverbots.tuning.study import make_spec

    return make_spec("s1", "rvb", "3", ["alpha=0..2"], objectives=["rate"], trials=10, seed=seed).record()


def _tuned(plan, seed: int) -> dict:
    """A valid tuned.json of compare's quick plan (rvb at its defaults for every environment)."""
    from weaverbots.compare.environments import study_environments
    from weaverbots.compare.tuned import tuned_key

    envs = study_environments(plan.robots, plan.orders, plan.generated, plan.scenarios)
    entry = {"alpha": 1.0, "ke_base": 180.0, "rate_confirmed": 0.5, "from": "defaults"}
    return {"key": tuned_key(plan, seed), "tuned": {e.label: dict(entry) for e in envs}}


def _optuna_like(path: Path, studies: dict[str, list[str]], names: tuple = ()) -> None:
    """An SQLite file with these tables and columns (and these study names)."""
    con = sqlite3.connect(path)
    for table, cols in studies.items():
        con.execute(f"CREATE TABLE {table} ({', '.join(cols)})")
    for i, name in enumerate(names):
        con.execute("INSERT INTO studies (study_id, study_name) VALUES (?, ?)", (i + 1, name))
    con.commit()
    con.close()


OPTUNA_TABLES = {"studies": ["study_id", "study_name"], "trials": ["trial_id", "number", "study_id", "state"],
                 "version_info": ["version_info_id", "schema_version"]}


def _fingerprint(root: Path) -> dict:
    """Every file and folder under ``root`` (links not followed): its kind and its bytes' digest."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in sorted(dirnames + filenames):
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_file():
                out[rel] = ("file", hashlib.sha256(p.read_bytes()).hexdigest())
            else:
                out[rel] = ("dir",)
    return out


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """Plugins and study folders of every kind (and of no kind), as the commands leave them."""
    from dataclasses import asdict

    from weaverbots.compare.plan import ComparePlan
    from weaverbots.compare.tuned import tuned_key
    from weaverbots.reproduce import study_key
    from weaverbots.reproduce.study import StudyPlan
    from weaverbots.tuning.conjecture import ConjecturePlan

    w = tmp_path_factory.mktemp("hostile-studies")
    for name, text in PLUGINS.items():
        (w / name).write_text(text)
    quick = ComparePlan.quick()
    _mark(w / "TUNE0", "tune", _tune_key(0), {"trials.csv": "number,state\n"})
    _mark(w / "CONJ", "conjecture", {"plan": asdict(ConjecturePlan.quick()), "seed": 0}, {"optima.csv": "x\n"})
    _mark(w / "REPRO", "reproduce", None)
    _mark(w / "REPRO" / "calibration", "calibration", {"seed": 0}, {"calibration.md": "# mine\n"})
    _mark(w / "REPRO_Q", "reproduce", study_key(40, 0, {}, StudyPlan.quick()), {"report.md": "# verdicts\n"})
    _mark(w / "CMP", "compare", tuned_key(quick, 14), {"tuned.json": json.dumps(_tuned(quick, 14)),
                                                      "results.csv": "rule\n"})
    _mark(w / "FW", "firmware", {}, {"weaverbots_config.h": "/* mine */\n"})
    for name, record in (("TUNE_FOREIGN", {"users": ["id", "name"]}),
                         ("TUNE_SHAPE", {**OPTUNA_TABLES, "studies": ["x"]})):
        _mark(w / name, "tune", _tune_key(0))
        _optuna_like(w / name / "study.sqlite3", record)
    _mark(w / "TUNE_TEXT", "tune", _tune_key(0), {"study.sqlite3": "not a database\n"})
    (w / "LEGACY_CONJ").mkdir()  # a conjecture's folder from before marks: its record's study names
    _optuna_like(w / "LEGACY_CONJ" / "study.sqlite3", OPTUNA_TABLES, ("s1-8-leaf", "s1-12-leaf"))
    (w / "LEGACY_REPRO").mkdir()
    (w / "LEGACY_REPRO" / "reproduce.json").write_text('{"written_by": "weaverbots reproduce"}\n')
    (w / "USERDIR").mkdir()
    (w / "USERDIR" / "notes.txt").write_text("my own notes\n")
    from weaverbots.experiments import sweep

    sweep({"scenarios": "s1", "rules": "rvb", "robots": "3"}, trials=3, out=w / "S", workers=1)  # SWEEP's store
    return w


def _run(world: Path, table, *, warm_up, imports, tag: str, own: dict | None = None) -> dict:
    """Run a table of cases through the driver, each in a folder of links to the world's.

    ``own`` maps a case to the world's folders it writes into: it gets copies of them.
    """
    spec = []
    for cid, args, env, *_ in table:
        d = world / f"cases-{tag}" / cid
        d.mkdir(parents=True, exist_ok=True)  # (a case's own files may be there already)
        for item in world.iterdir():
            if item.name.startswith("cases-") or (d / item.name).exists():
                continue
            if item.name in (own or {}).get(cid, ()):
                shutil.copytree(item, d / item.name)
            else:
                (d / item.name).symlink_to(item)
        spec.append({"id": cid, "args": args, "dir": str(d), "env": env})
    spec_file = world / f"cases-{tag}.json"
    spec_file.write_text(json.dumps({"cases": spec, "imports": imports, "warm_up": warm_up}))
    proc = subprocess.run([H.PY, str(Path(H.__file__)), str(spec_file)], capture_output=True, text=True,
                          timeout=H.CASE_TIMEOUT * len(table))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(Path(str(spec_file) + ".out").read_text())


def _studies(world: Path) -> dict:
    return {p.name: _fingerprint(p) for p in world.iterdir() if p.is_dir() and not p.name.startswith("cases-")}


def _one_error_line(r: dict, prefix: str) -> None:
    lines = r["err"].splitlines()
    assert "Traceback" not in r["err"], r["err"]
    assert r["code"] == 2, (r["code"], r["err"], r["out"][-300:])
    assert len(lines) == 1 and lines[0].startswith(prefix), (prefix, r["err"])


# -- the corpus: fast cases --------------------------------------------------------------


def _holds(folder: str, kind: str) -> str:
    return f"error: out: '{folder}' holds a {kind} study"


def _no_mark(folder: str) -> str:
    return f"error: out: '{folder}' holds files but no {MARK}"


#: (id, arguments, environment, the error line's first words)
CASES = [
    # -- study folders: of another kind, another key, or of no study --
    ("tune-into-conjecture", TUNE + ["--out", "CONJ"], {}, _holds("CONJ", "conjecture")),
    ("tune-into-calibration", TUNE + ["--out", "REPRO/calibration"], {}, _holds("REPRO/calibration", "calibration")),
    ("tune-into-legacy-conjecture", TUNE + ["--out", "LEGACY_CONJ"], {}, _holds("LEGACY_CONJ", "conjecture")),
    ("tune-into-reproduction", TUNE + ["--out", "REPRO"], {}, _holds("REPRO", "reproduce")),
    ("tune-into-sweep-store", TUNE + ["--out", "S"], {}, _holds("S", "sweep")),
    ("tune-into-user-folder", TUNE + ["--out", "USERDIR"], {}, _no_mark("USERDIR")),
    ("tune-other-seed", TUNE + ["--seed", "1", "--out", "TUNE0"], {},
     "error: out: 'TUNE0' holds a tune study of other settings (seed 0 there, 1 here)"),
    ("tune-other-trials", TUNE[:-1] + ["20", "--out", "TUNE0"], {},
     "error: out: 'TUNE0' holds a tune study of other settings (trials 10 there, 20 here)"),
    ("conjecture-into-tune", ["conjecture", "--quick", "--out", "TUNE0"], {}, _holds("TUNE0", "tune")),
    ("conjecture-into-sweep-store", ["conjecture", "--quick", "--out", "S"], {}, _holds("S", "sweep")),
    ("conjecture-into-user-folder", ["conjecture", "--quick", "--out", "USERDIR"], {}, _no_mark("USERDIR")),
    ("conjecture-other-seed", ["conjecture", "--quick", "--seed", "3", "--out", "CONJ"], {},
     "error: out: 'CONJ' holds a conjecture study of other settings"),
    ("compare-into-tune", ["compare", "--quick", "--out", "TUNE0"], {}, _holds("TUNE0", "tune")),
    ("compare-other-seed", ["compare", "--quick", "--seed", "15", "--out", "CMP"], {},
     "error: out: 'CMP' holds a compare study of other settings (seed 14 there, 15 here)"),
    ("compare-other-trials", ["compare", "--quick", "--seed", "14", "--trials", "7", "--out", "CMP"], {},
     "error: out: 'CMP' holds a compare study of other settings (plan.trials "),  # (the setting named, not cut off)
    ("compare-into-sweep-store", ["compare", "--quick", "--out", "S"], {}, _holds("S", "sweep")),
    ("reproduce-into-tune", ["reproduce", "--quick", "--out", "TUNE0"], {}, _holds("TUNE0", "tune")),
    ("reproduce-into-conjecture", ["reproduce", "--quick", "--out", "CONJ"], {}, _holds("CONJ", "conjecture")),
    ("reproduce-other-seed", ["reproduce", "--quick", "--seed", "1", "--out", "REPRO_Q"], {},
     "error: out: 'REPRO_Q' holds a reproduce study of other settings"),
    ("reproduce-into-sweep-store", ["reproduce", "--quick", "--out", "S"], {}, _holds("S", "sweep")),
    ("reproduce-into-compare", ["reproduce", "--quick", "--out", "CMP"], {}, _holds("CMP", "compare")),
    ("calibrate-into-tune", ["reproduce", "--calibrate", "--quick", "--out", "TUNE0"], {}, _holds("TUNE0", "tune")),
    ("calibrate-into-user-folder", ["reproduce", "--calibrate", "--quick", "--out", "USERDIR"], {},
     _no_mark("USERDIR")),
    ("sweep-into-tune", SWEEP + ["--out", "TUNE0"], {}, _holds("TUNE0", "tune")),
    ("sweep-into-conjecture", SWEEP + ["--out", "CONJ"], {}, _holds("CONJ", "conjecture")),
    ("sweep-into-reproduction", SWEEP + ["--out", "REPRO_Q"], {}, _holds("REPRO_Q", "reproduce")),
    ("sweep-into-calibration", SWEEP + ["--out", "REPRO/calibration"], {}, _holds("REPRO/calibration", "calibration")),
    ("sweep-into-compare", SWEEP + ["--out", "CMP"], {}, _holds("CMP", "compare")),
    ("sweep-into-firmware", SWEEP + ["--out", "FW"], {}, _holds("FW", "firmware")),
    ("sweep-into-legacy-reproduction", SWEEP + ["--out", "LEGACY_REPRO"], {}, _holds("LEGACY_REPRO", "reproduce")),
    ("sweep-other-trials", SWEEP[:-1] + ["4", "--out", "S"], {}, "error: out: 'S' holds the store of another run"),
    ("firmware-into-tune", ["firmware", "--out", "TUNE0"], {}, _holds("TUNE0", "tune")),
    ("firmware-into-sweep-store", ["firmware", "--out", "S"], {}, _holds("S", "sweep")),
    ("firmware-into-user-folder", ["firmware", "--out", "USERDIR"], {}, _no_mark("USERDIR")),
    ("csv-over-a-mark", SWEEP + ["--csv", f"TUNE0/{MARK}"], {}, f"error: csv: 'TUNE0/{MARK}' is the mark of a study"),
    # -- tune's study record: never another program's database --
    ("tune-foreign-database", TUNE + ["--out", "TUNE_FOREIGN"], {},
     "error: out: 'TUNE_FOREIGN/study.sqlite3' is not a study record (it has no studies table"),
    ("tune-record-of-another-shape", TUNE + ["--out", "TUNE_SHAPE"], {},
     "error: out: 'TUNE_SHAPE/study.sqlite3' is not a study record (its studies table has the columns x"),
    ("tune-record-not-sqlite", TUNE + ["--out", "TUNE_TEXT"], {},
     "error: out: 'TUNE_TEXT/study.sqlite3' is not a study record (not an SQLite database)"),
    # -- numbers and options, all checked before anything runs or is written --
    ("tune-space-fullwidth", ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--space", "alpha=１..2",
                              "--out", "NEW_T"], {}, "error: alpha: '１..2' is not allowed; '１' is not a number"),
    ("tune-confirm-trials-huge", TUNE + ["--confirm-trials", "100000000000000", "--out", "NEW_T"], {},
     "error: confirm-trials: 100000000000000 is not allowed"),
    ("reproduce-seed-overflows", ["reproduce", "--quick", "--seed", "9223372036854775807", "--out", "NEW_R"], {},
     "error: seed: 9223372036854775807 is not allowed; allowed: at most 9223372036854775805"),
    # -- a rule with memory: every event, its display, sys.exit, memory; weaverbots' own rules kept --
    *[(f"memory-rule-raises-at-{ev}", MEM_SIM, {"BOOM": ev}, _rule_error(ev, f'raise ValueError("boom at {ev}")'))
      for ev in ("start", "choose", "join", "full", "others_join", "give_up")],
    ("memory-rule-calls-exit", MEM_SIM, {"BOOM": "exit"}, _rule_error("choose", "sys.exit(4)") + ", called sys.exit(4)"),
    ("memory-rule-out-of-memory", MEM_SIM, {"BOOM": "memory"},
     _rule_error("choose", "raise MemoryError()") + ", ran out of memory (MemoryError)"),
    ("memory-rule-bad-wait", MEM_SIM, {"BOOM": "badwait"},
     f"error: rule 'mboom' (mem_boom.py, line {_line(MEM_BOOM, 'def join(')}), at its join event, set a wait of 0"),
    ("memory-display-not-a-number", MEM_SIM + ["--trace", "t.json"], {"BOOM": "display"},
     f"error: rule 'mboom' (mem_boom.py, line {_line(MEM_BOOM, 'def display(')}), in its memory display, "
     "returned {'m': 'not a number'}"),
    ("memory-rule-fast-engine", MEM_SIM[:-2], {"BOOM": "choose"}, _rule_error("choose", 'raise ValueError("boom at choose")')),
    ("plugin-registers-an-adaptive-name", ["--plugin", "p_own_adaptive.py", "scenarios"], {},
     "error: plugin: 'p_own_adaptive.py' (p_own_adaptive.py, line 7): rule name 'rvb-selftune' is one of "
     "weaverbots' own rules"),
    ("plugin-replaces-an-adaptive-rule", ["--plugin", "p_replace_wait.py", "simulate", "--scenario", "s1", "--rule",
                                          "rvb-wait", "--robots", "3"], {},
     "error: plugin: 'p_replace_wait.py' (p_replace_wait.py, line 2): rule name 'rvb-wait' is one of weaverbots' own"),
]

#: Runs through the same driver that succeed: what they leave is checked.
OK_CASES = [
    ("export-leaves-no-side-files", ["export", "S", "--csv", "points.csv"], {}, None),
]

FAST_WARM_UP = [
    ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--engine", "reference", "--trace", "/dev/full"],
    ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--trials", "5", "--csv", "/dev/full"],
]
FAST_IMPORTS = ["weaverbots.engines.fast", "weaverbots.engines.reference", "weaverbots.rules.plugins",
                "weaverbots.storage", "weaverbots.tracefile", "weaverbots.study_folder", "weaverbots.tuning.study"]


@pytest.fixture(scope="module")
def fast_corpus(world):
    before = _studies(world)
    results = _run(world, CASES + OK_CASES, warm_up=FAST_WARM_UP, imports=FAST_IMPORTS, tag="fast")
    return results, before, _studies(world)


def test_the_corpus_ids_are_unique():
    ids = [c[0] for c in CASES + OK_CASES + SLOW_CASES]
    assert len(ids) == len(set(ids))


@pytest.mark.parametrize("cid, args, env, prefix", CASES, ids=[c[0] for c in CASES])
@pytest.mark.slow
def test_hostile_study_input_is_one_error_line(fast_corpus, world, cid, args, env, prefix):
    results, _, _ = fast_corpus
    _one_error_line(results[cid], prefix.replace("{world}", str(world)))


@pytest.mark.slow
def test_no_study_folder_changed(fast_corpus):
    _, before, after = fast_corpus
    assert after == before  # every file of every study folder, byte for byte


@pytest.mark.slow
def test_nothing_was_made_for_a_refused_study(fast_corpus, world):
    for cid in ("tune-space-fullwidth", "tune-confirm-trials-huge", "reproduce-seed-overflows"):
        d = world / "cases-fast" / cid
        assert not (d / "NEW_T").exists() and not (d / "NEW_R").exists(), cid


@pytest.mark.slow
def test_an_export_leaves_no_side_files_in_the_store(fast_corpus, world):
    r = fast_corpus[0]["export-leaves-no-side-files"]
    assert r["code"] == 0, r["err"]
    assert sorted(p.name for p in (world / "S").iterdir()) == ["manifest.json", "results.sqlite"]


# -- slow: studies that run, worker processes, a fresh process's environment ----------

SLOW_CASES = [
    ("memory-rule-sweep-processes", ["--plugin", "mem_boom.py", "sweep", "--scenario", "s1", "--rule", "mboom",
                                     "--robots", "3,4", "--trials", "2", "--workers", "2", "--engine", "reference"],
     {"BOOM": "join"}, _rule_error("join", 'raise ValueError("boom at join")')),
    ("memory-rule-interrupt-in-worker", ["--plugin", "mem_boom.py", "sweep", "--scenario", "s1", "--rule", "mboom",
                                         "--robots", "3,4", "--trials", "2", "--workers", "2", "--engine", "reference"],
     {"BOOM": "kbint"}, _rule_error("choose", "raise KeyboardInterrupt") + ", raised KeyboardInterrupt"),
    ("memory-rule-sweep-threads", ["--plugin", "mem_boom.py", "sweep", "--scenario", "s1", "--rule", "mboom",
                                   "--robots", "3,4,5", "--trials", "2", "--workers", "2"],
     {"BOOM": "give_up"}, _rule_error("give_up", 'raise ValueError("boom at give_up")')),
    ("memory-rule-tune", ["--plugin", "mem_boom.py", "tune", "--scenario", "s1", "--rule", "mboom", "--robots", "5",
                          *QUICK_TUNE], {"BOOM": "others_join"},
     _rule_error("others_join", 'raise ValueError("boom at others_join")')),
    ("memory-rule-compare", ["--plugin", "mem_boom.py", "compare", "--quick", "--rule", "mboom", "--no-figures",
                             "--out", "CMP"], {"BOOM": "choose"}, _rule_error("choose", 'raise ValueError("boom at choose")')),
    ("memory-display-view", ["--plugin", "mem_boom.py", "view", "--scenario", "s1", "--rule", "mboom", "--robots", "5",
                             "--out", "v.png"], {"BOOM": "display"},
     f"error: rule 'mboom' (mem_boom.py, line {_line(MEM_BOOM, 'def display(')}), in its memory display"),
    ("kernel-raises-in-fast-engine", ["--plugin", "p_kernel_boom.py", "simulate", "--scenario", "s1", "--rule",
                                      "kboom", "--robots", "3"], {},
     "error: rule 'kboom' (p_kernel_boom.py, line "),
]
SLOW_OK = [
    ("warning-once-under-tune", ["--plugin", "p_good.py", "tune", "--scenario", "s1", "--rule", "zero", "--robots", "3",
                                 *QUICK_TUNE], {}, None),
    ("tune-out-question-mark", ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "3", *QUICK_TUNE,
                                "--out", "mine?v=1"], {}, None),
    ("tune-out-percent", ["tune", "--scenario", "s1", "--rule", "rvb", "--robots", "3", *QUICK_TUNE,
                          "--out", "t%41"], {}, None),
    ("compare-rule-twice", ["compare", "--quick", "--rule", "rvb", "--rule", "rvb", "--no-figures", "--out", "CMP"],
     {}, None),
]


#: A user's own database beside the tune folder ``mine?v=1``: read as the URL ``.../mine`` with a query
#: ``v=1/study.sqlite3``, the record went into it.
USERS_DB = {"people": ["id", "name"]}


@pytest.fixture(scope="module")
def slow_corpus(world):
    own = {"memory-rule-compare": ["CMP"], "compare-rule-twice": ["CMP"]}
    d = world / "cases-slow" / "tune-out-question-mark"
    d.mkdir(parents=True)
    _optuna_like(d / "mine", USERS_DB)
    before = _fingerprint(d)
    results = _run(world, SLOW_CASES + SLOW_OK, warm_up=FAST_WARM_UP, imports=FAST_IMPORTS, tag="slow", own=own)
    return results, before


@pytest.mark.slow
@pytest.mark.parametrize("cid, args, env, prefix", SLOW_CASES, ids=[c[0] for c in SLOW_CASES])
def test_hostile_user_code_is_one_error_line(slow_corpus, cid, args, env, prefix):
    _one_error_line(slow_corpus[0][cid], prefix)


@pytest.mark.slow
def test_what_the_slow_runs_leave(slow_corpus, world):
    results, mine_before = slow_corpus
    r = results["warning-once-under-tune"]
    assert r["code"] == 0 and r["err"].splitlines() == [
        "warning: rule 'zero' has no compiled kernel; running it on the reference engine (slow). "
        "See weaverbots.rules.compiled to write one."], r["err"]
    for cid, folder in (("tune-out-question-mark", "mine?v=1"), ("tune-out-percent", "t%41")):
        d = world / "cases-slow" / cid
        assert results[cid]["code"] == 0, results[cid]["err"]
        assert (d / folder / "study.sqlite3").is_file() and not (d / "tA").exists()  # the folder, as named
    d = world / "cases-slow" / "tune-out-question-mark"
    assert {k: v for k, v in _fingerprint(d).items() if k == "mine"} == {"mine": mine_before["mine"]}
    r = results["compare-rule-twice"]
    assert r["code"] == 0 and r["err"] == "", r["err"]


# -- slow: signals, reruns, a fresh process's environment -------------------------------


def _points(folder: Path) -> tuple[str, int, str]:
    """A store's integrity check, its points, and its last run's status (None before its run is recorded:
    the store is opened beside the computation, so it may exist a moment before its run's row)."""
    con = sqlite3.connect(f"{(folder / 'results.sqlite').resolve().as_uri()}?mode=ro", uri=True)
    try:
        run = con.execute("SELECT status FROM runs ORDER BY run_id DESC LIMIT 1").fetchone()
        return (con.execute("PRAGMA integrity_check").fetchone()[0],
                con.execute("SELECT count(*) FROM points").fetchone()[0],
                None if run is None else run[0])
    finally:
        con.close()


def _wait_for(condition, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "the run never got there"
        time.sleep(0.1)


def _stored(folder: Path, n: int):
    def enough() -> bool:
        try:
            return (folder / "results.sqlite").exists() and _points(folder)[1] >= n
        except sqlite3.DatabaseError:
            return False
    return enough


def _signal_when(args: list[str], cwd: Path, ready, settle: float, sig=signal.SIGINT):
    """Start the command line on ``args``; once ``ready()`` and ``settle`` seconds more, send ``sig``:
    ``(exit status, stdout, stderr, seconds from the signal to the exit)``."""
    proc = subprocess.Popen([H.PY, "-m", "weaverbots.cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: ready() or proc.poll() is not None)
        time.sleep(settle)
        assert proc.poll() is None, proc.communicate()  # still running when signalled
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
        stopped = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    print(f"stopped {stopped:.2f} s after {signal.Signals(sig).name}")
    return proc.returncode, out, err, stopped


def _kept(out: Path, sig=signal.SIGINT) -> list[str]:
    """The one line of an interrupted sweep."""
    what = "terminated by SIGTERM" if sig == signal.SIGTERM else "interrupted"
    return [f"error: {what}; the points finished so far are stored in {str(out)!r}; rerun the same command to "
            "compute the rest"]


@pytest.mark.slow
@pytest.mark.parametrize("engine, sig", [("fast", signal.SIGTERM), ("reference", signal.SIGTERM),
                                         ("reference", signal.SIGINT)],
                         ids=["threads-sigterm", "processes-sigterm", "processes-sigint"])
def test_a_sweep_whose_rule_never_returns_stops_within_5_s(world, tmp_path, engine, sig):
    """Worker threads or processes end with their parent: the finished points stay, the run is marked."""
    out = tmp_path / "store"
    code, _, err, stopped = _signal_when(
        ["--plugin", str(world / "p_hang.py"), "sweep", "--scenario", "s1", "--rule", "hang5", "--robots",
         "3,4,5", "--trials", "2", "--workers", "2", "--engine", engine, "--out", str(out)],
        tmp_path, _stored(out, 2), 0.3, sig)  # robots 3 and 4 are done; robots 5 never returns
    assert stopped < 5.0, stopped
    assert code == 128 + sig and err.splitlines() == _kept(out, sig), err
    assert _points(out) == ("ok", 2, "interrupted")
    children = subprocess.run(["pgrep", "-f", str(world / "p_hang.py")], capture_output=True, text=True).stdout
    assert children.strip() == "", children  # no worker left behind


@pytest.mark.slow
def test_a_sweep_of_one_endless_compiled_chunk_stops_within_5_s(tmp_path):
    """One chunk of a trial that runs for hours (one robot never lifts an object, to a time_limit of
    10**15) is computed in the worker thread, not in the one that takes the signal: before, the
    command line went on until the trial ended (still running 16 s after SIGINT, tried; this test
    failed then)."""
    out = tmp_path / "store"

    def running() -> bool:
        try:
            return (out / "results.sqlite").exists() and _points(out)[2] == "running"
        except sqlite3.DatabaseError:
            return False

    code, _, err, stopped = _signal_when(
        ["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "1", "--trials", "2", "--set",
         "time_limit=1000000000000000", "--out", str(out)],
        tmp_path, running, 5.0)  # past the loading of the compiled loops (1-2 s), into the trial
    assert stopped < 5.0, stopped
    assert code == 130 and err.splitlines() == _kept(out), err
    assert _points(out) == ("ok", 0, "interrupted")


@pytest.mark.slow
def test_simulate_of_an_endless_compiled_trial_stops_within_5_s(tmp_path):
    """``simulate``'s one trial is computed off the thread that takes Ctrl-C, as a sweep's chunks are."""
    code, out, err, stopped = _signal_when(
        ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "1", "--set", "time_limit=1000000000000000"],
        tmp_path, lambda: True, 6.0)  # past the start and the loading of the compiled loops, into the trial
    assert stopped < 5.0, stopped
    assert code == 130 and err.splitlines() == ["error: interrupted"] and out == "", err


def _interrupt_a_study(args: list[str], cwd: Path, out: Path, points: int, store: str = "store") -> None:
    """Ctrl-C once ``points`` points are stored: one line saying what the folder keeps."""
    proc = subprocess.Popen(args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(_stored(out / store, points))
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.splitlines() == [
        f"error: interrupted; what was finished is kept in {str(out)!r} (its results stores and records); "
        "rerun the same command to continue from there"], err


@pytest.mark.slow
def test_an_interrupted_tune_says_what_was_kept_and_resumes(world, tmp_path):
    out = tmp_path / "t"
    args = [H.PY, "-m", "weaverbots.cli", "tune", "--scenario", "s1", "--rule", "rvb", "--robots", "4",
            "--space", "alpha=0..2", "--budget", "40", "--batch", "2", "--trials", "20", "--workers", "1",
            "--confirm-top", "1", "--confirm-trials", "20", "--no-figures", "--out", str(out)]
    _interrupt_a_study(args, tmp_path, out, points=2)
    r = subprocess.run(args[:args.index("40")] + ["4"] + args[args.index("40") + 1:], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr  # (the same study: only --budget changed)


@pytest.mark.slow
def test_an_interrupted_embodied_study_says_what_was_kept_and_nothing_more(tmp_path):
    """The one line of the other studies; a plain Python rule's fallback warning is not printed after it
    (it was, by a thread still ending)."""
    plugin = tmp_path / "plain.py"
    plugin.write_text("import weaverbots as wb\nfrom weaverbots.rules.builtin import choose_rvb\n\n\n"
                      "@wb.register_rule('plain-rvb')\ndef plain(values, rng, params):\n"
                      "    return choose_rvb(values, rng, params)\n")
    out = tmp_path / "e"
    args = [H.PY, "-m", "weaverbots.cli", "--plugin", str(plugin), "embodied", "--quick", "--rule", "plain-rvb",
            "--trials", "2", "--workers", "1", "--no-figures", "--quiet", "--out", str(out)]
    _interrupt_a_study(args, tmp_path, out, points=1, store="store-embodied")


@pytest.mark.slow
def test_a_reproduction_interrupted_then_edited_by_hand_is_judged_again_and_says_so(tmp_path):
    """SIGINT says what was kept; the rerun completes; a claims.json edited by hand (a context taken
    out) is not trusted on the next rerun: the claims are judged again, the file is written anew,
    and one warning says so (docs/errors.md)."""
    out = tmp_path / "r"
    args = [H.PY, "-m", "weaverbots.cli", "reproduce", "--quick", "--trials", "10", "--out", str(out)]
    _interrupt_a_study(args, tmp_path, out, points=1)
    r = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    claims = json.loads((out / "claims.json").read_text())
    written = dict(claims["contexts"])
    del claims["contexts"]["leaf"]
    (out / "claims.json").write_text(json.dumps(claims))
    r = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr.splitlines() == [
        f"warning: {str(out / 'claims.json')!r} is not as weaverbots reproduce wrote it (its verdicts were "
        "changed since they were written): the claims were judged again and the file written anew"], r.stderr
    assert json.loads((out / "claims.json").read_text())["contexts"] == written


@pytest.mark.slow
def test_a_truncated_tuned_json_is_tuned_again_and_says_so(world, tmp_path):
    folder = tmp_path / "CMP"
    shutil.copytree(world / "CMP", folder)
    text = (folder / "tuned.json").read_text()
    (folder / "tuned.json").write_text(text[: len(text) // 2])
    r = subprocess.run([H.PY, "-m", "weaverbots.cli", "compare", "--quick", "--rule", "rvb", "--no-figures",
                        "--out", str(folder)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines()[0].startswith(f"warning: {str(folder / 'tuned.json')!r} is not as weaverbots "
                                               "compare wrote it (Unterminated string"), r.stderr
    assert len(r.stderr.splitlines()) == 1
    assert set(json.loads((folder / "tuned.json").read_text())["tuned"]) == set(json.loads(text)["tuned"])


@pytest.mark.slow
def test_a_stored_point_is_keyed_by_its_rules_code(world, tmp_path):
    """Two plugin files naming their rule alike: neither's stored points are taken for the other's."""
    def run(plugin):
        r = H._cli(["--plugin", str(world / plugin), "sweep", "--scenario", "s1", "--rule", "mine", "--robots", "5",
                    "--trials", "10", "--out", "P", "--json"], tmp_path)
        assert r.returncode == 0, r.stderr
        (row,) = json.loads(r.stdout)
        return row["reused"], row["successes"]

    assert run("p_mine_v1.py") == (False, 0)
    assert run("p_mine_v2.py")[0] is False  # another code: computed, not v1's 0 of 10
    assert run("p_mine_v1.py") == (True, 0)  # the same code again: its own point, reused
    r = H._cli(SWEEP[:-1] + ["10", "--out", "P", "--json"], tmp_path)  # a paper rule beside them: as ever
    assert r.returncode == 0 and json.loads(r.stdout)[0]["reused"] is False


@pytest.mark.slow
def test_a_hostile_environment_is_one_line(world, tmp_path):
    """A read-only HOME (matplotlib's folders), an unusable NUMBA_CACHE_DIR: no other program's lines."""
    env = {**os.environ, "HOME": "/proc", "XDG_CONFIG_HOME": "", "XDG_CACHE_HOME": ""}
    env.pop("MPLCONFIGDIR", None)
    r = subprocess.run([H.PY, "-m", "weaverbots.cli", "view", "--scenario", "s1", "--rule", "rvb", "--robots", "3",
                        "--out", "v.png"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    (tmp_path / "a-file").write_text("x")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "a-file")}
    r = subprocess.run([H.PY, "-m", "weaverbots.cli", "simulate", "--scenario", "s1", "--rule", "rvb", "--robots",
                        "3"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr.splitlines() == [
        f"warning: NUMBA_CACHE_DIR {str(tmp_path / 'a-file')!r} is not a folder; ignored: Numba caches its "
        "compiled code in its default places (set it to a writable folder, or unset it)"], r.stderr


@pytest.mark.slow
def test_an_export_on_a_read_only_disk(world, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    if subprocess.run(["mount", "--bind", "-o", "ro", str(world / "S"), str(ro)], capture_output=True).returncode:
        pytest.skip("no read-only bind mount here (needs root)")
    try:
        r = H._cli(["export", str(ro), "--csv", "-"], tmp_path)
    finally:
        subprocess.run(["umount", str(ro)], capture_output=True)
    assert r.returncode == 0 and r.stderr == "" and r.stdout.startswith("scenario,"), r.stderr
