"""The command line: outcomes, JSON, traces, and one clear error line for bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import weaverbots as wb
from weaverbots.cli import main


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


SIM = ["simulate", "--scenario", "s3", "--rule", "rvb", "--robots", "12", "--seed", "1"]


def test_version_names_the_package_python_numpy_and_numba(capsys):
    import platform
    from importlib.metadata import version

    code, out, err = run(["--version"], capsys)
    assert code == 0 and err == ""
    assert out == (f"weaverbots {wb.__version__} (Python {platform.python_version()}, NumPy {version('numpy')}, "
                   f"Numba {version('numba')})\n")
    assert run(["--version", "sweep", "--trials", "0"], capsys)[:2] == (0, out)  # eager: before the command


def test_simulate_prints_outcome(capsys):
    code, out, err = run(SIM, capsys)
    r = wb.run_trial(wb.load_scenario("s3").params(rule="rvb", robots=12), seed=1)
    assert code == 0 and err == ""
    assert f"time consumption {r.time} steps" in out
    assert f"finished at object {r.finished_at} (state unit {r.finished_unit:g}" in out
    assert "layout leaf: [1, 3, 5, 8, 8, 12, 15, 18, 15, 12, 12, 8, 5, 3, 1]" in out


def test_simulate_json(capsys):
    code, out, _ = run(SIM + ["--json", "--set", "w_time=100", "--set", "layout=given"], capsys)
    d = json.loads(out)
    p = wb.load_scenario("s3").params(rule="rvb", robots=12, w_time=100, layout="given")
    r = wb.run_trial(p, seed=1)
    assert code == 0
    assert d["success"] == r.success and d["time"] == r.time
    assert d["state_units"] == list(r.state_units)
    assert d["params"] == p.to_dict() and d["params"]["w_time"] == 100
    assert set(d) >= {"success", "time", "finished_at", "state_units", "params", "layout"}


def test_simulate_list_value(capsys):
    code, out, _ = run(["simulate", "--scenario", "s1", "--rule", "local", "--robots", "4",
                        "--set", "state_units=[1,1,4,8]", "--set", "layout=given", "--json"], capsys)
    assert code == 0 and json.loads(out)["state_units"] == [1, 1, 4, 8]


def test_simulate_trace_file(tmp_path, capsys):
    path = tmp_path / "trace.json"
    code, out, _ = run(SIM + ["--trace", str(path)], capsys)
    assert code == 0
    d = json.loads(path.read_text())
    tr = wb.trace_trial(wb.load_scenario("s3").params(rule="rvb", robots=12), seed=1)
    assert d["steps"] == tr.steps == d["result"]["time"]
    assert len(d["state"]) == tr.steps and len(d["state"][0]) == 12
    assert d["occupancy"][-1] == tr.occupancy[-1].tolist()
    from weaverbots.tracefile import read_trace

    back = read_trace(path)
    assert (back.state == tr.state).all() and back.result.time == tr.result.time


def test_a_trace_shows_the_engines_outcome_checked(tmp_path, capsys, monkeypatch):
    """The reference engine records the steps; the outcome is also --engine's (fast
    by default) and must be the trace's, or nothing is written (mutation tried:
    traced_trial without the comparison: the second half fails)."""
    import weaverbots.engines as engines

    path = tmp_path / "trace.json"
    code, out, _ = run(SIM + ["--trace", str(path), "--json"], capsys)
    assert code == 0 and json.loads(out)["engine"] == "fast" and path.is_file()
    real = engines.run_trials

    def off_by_one(*args, **kw):
        batch = real(*args, **kw)
        batch.time[0] += 1
        return batch

    monkeypatch.setattr(engines, "run_trials", off_by_one)
    other = tmp_path / "other.json"
    code, out, err = run(SIM + ["--trace", str(other)], capsys)
    assert code == 1 and out == "" and not other.exists()
    assert err.startswith("error: internal error (RuntimeError: the fast engine's outcome (True, 214, 7) differs "
                          "from the reference engine's trace (True, 213, 7)")
    code, out, _ = run(SIM + ["--trace", str(other), "--engine", "reference", "--json"], capsys)
    assert code == 0 and json.loads(out)["engine"] == "reference"  # nothing else run, nothing to compare


def test_scenarios_list_and_show(capsys):
    code, out, _ = run(["scenarios"], capsys)
    assert code == 0
    for name in ("leaf2", "s1", "s2", "s3", "s4"):
        assert name in out
    code, out, _ = run(["scenarios", "show", "s4", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["params"]["state_units"] == [1, 1, 2, 2, 4, 4, 5, 5, 6, 6, 8, 8, 8, 8, 8]
    assert d["params"]["w_time"] == 150 and d["params"]["ke_base"] == 180.0


def test_user_scenario_file(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\nstate_units = [1, 2, 9]\nlayout = "given"\nw_time = 80\n')
    code, out, _ = run(["simulate", "--scenario", str(f), "--rule", "exploring", "--robots", "5", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["scenario"] == "mine"
    assert d["state_units"] == [1, 2, 9] and d["params"]["w_time"] == 80


def test_plugin_rule(tmp_path, capsys):
    plug = tmp_path / "myrule.py"
    plug.write_text(
        "import weaverbots\n"
        "@weaverbots.register_rule('tip-seeker', replace=True)\n"
        "def tip(values, rng, params):\n"
        "    return values.size // 2\n"
    )
    code, out, _ = run(["--plugin", str(plug), "simulate", "--scenario", "s1", "--rule", "tip-seeker",
                        "--robots", "3", "--engine", "reference", "--json"], capsys)
    d = json.loads(out)
    wb.rules.unregister("tip-seeker")
    assert code == 0 and d["success"] and d["finished_at"] == 7 and d["time"] == 25


@pytest.mark.parametrize("text, says", [
    ("def broken(:\n", "is not valid Python (line 1"),
    ("import weaverbots_no_such_module\n", "failed while being imported (ModuleNotFoundError"),
])
def test_a_broken_plugin_is_one_error_line(tmp_path, capsys, text, says):
    plug = tmp_path / "broken.py"
    plug.write_text(text)
    code, out, err = run(["--plugin", str(plug), "scenarios"], capsys)
    assert code == 2 and out == ""
    assert err.startswith("error: plugin: ") and says in err and len(err.strip().splitlines()) == 1


BAD = [
    (["--scenario", "nope"], "scenario", "nope"),
    (["--rule", "best"], "rule", "best"),
    (["--set", "layout=spiral"], "layout", "spiral"),
    (["--set", "colour=red"], "colour", "red"),
    (["--set", "w_time=long"], "w_time", "long"),
    (["--set", "w_time=2.5"], "w_time", "2.5"),
    (["--set", "ke_base=0"], "ke_base", "0"),
    (["--set", "ke_base=181"], "ke_base", "181"),
    (["--set", "s_time=0"], "s_time", "0"),
    (["--set", "b_time=-3"], "b_time", "-3"),
    (["--robots", "0"], "robots", "0"),
    (["--set", "n0=0"], "n0", "0"),
    (["--set", "capacity=2"], "capacity", "2"),
    (["--set", "state_units=[]"], "state_units", "[]"),
    (["--set", "state_units=[1,0]"], "state_units", "0"),
    (["--set", "state_units=[1,inf]"], "state_units", "inf"),
    (["--set", "state_units=[1,x]"], "state_units", "x"),
    (["--set", "reset_wait=maybe"], "reset_wait", "maybe"),
    (["--set", "alpha=nan"], "alpha", "nan"),
    (["--seed", "-1"], "seed", "-1"),
    (["--engine", "turbo"], "engine", "turbo"),
    (["--robots", "many"], "robots", "many"),
    (["--seed", "x"], "seed", "x"),
]


def _args(override):
    base = {"--scenario": "s1", "--rule": "rvb", "--robots": "5"}
    rest = []
    it = iter(override)
    for k in it:
        v = next(it)
        if k in base:
            base[k] = v
        else:
            rest += [k, v]
    return ["simulate"] + [x for kv in base.items() for x in kv] + rest


@pytest.mark.parametrize("override,field,value", BAD, ids=[b[1] + "=" + b[2] for b in BAD])
def test_bad_input_one_error_line(override, field, value, capsys, tmp_path):
    trace = tmp_path / "t.json"
    code, out, err = run(_args(override) + ["--trace", str(trace)], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert field in lines[0] and value in lines[0], lines[0]
    assert "Traceback" not in err
    assert not trace.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text,field", [
    ("state_units = [1, 2\n", "malformed"),
    ("name = 'x'\n", "state_units"),
    ("state_units = [1, 2]\nspeed = 3\n", "speed"),
    ("state_units = [1, 'a']\n", "state_units"),
    ("state_units = [1, 2]\nke_base = 500\n", "ke_base"),
    ("state_units = [1, 2]\nn0 = 4\ncapacity = 2\n", "capacity"),
])
def test_bad_scenario_file(tmp_path, capsys, text, field):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    code, _, err = run(["simulate", "--scenario", str(f), "--rule", "rvb", "--robots", "3"], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ")
    assert field in lines[0] and str(f) in lines[0]


def test_a_scenario_file_that_takes_a_built_in_name_must_be_that_scenario(tmp_path, capsys):
    # A file named s3 with other state units ran, and its rows read "s3" beside the paper's s3.
    from importlib import resources

    edited = tmp_path / "s3.toml"
    edited.write_text('name = "s3"\nstate_units = [1, 2, 3]\n')
    code, _, err = run(["simulate", "--scenario", str(edited), "--rule", "rvb", "--robots", "3"], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: scenario in "), err
    assert "name: 's3' is not allowed" in lines[0] and "differs in state_units" in lines[0]
    copy = tmp_path / "copy" / "s3.toml"  # the built-in file itself, copied: the same scenario
    copy.parent.mkdir()
    copy.write_text(resources.files("weaverbots.scenarios").joinpath("data", "s3.toml").read_text())
    assert wb.load_scenario(str(copy)).resolved() == wb.load_scenario("s3").resolved()


def test_two_scenarios_of_one_name_in_a_sweep_are_refused(tmp_path, capsys):
    for folder, units in (("a", "[1, 2, 3]"), ("b", "[1, 2, 4]"), ("c", "[1, 2, 3]")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "m.toml").write_text(f'name = "mine"\nstate_units = {units}\n')
    out = tmp_path / "sw"
    args = ["sweep", "--rule", "rvb", "--robots", "3", "--trials", "5", "--out", str(out)]
    code, _, err = run(args + ["--scenario", str(tmp_path / "a" / "m.toml"), "--scenario",
                               str(tmp_path / "b" / "m.toml")], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "'mine' names both" in lines[0] and "state_units" in lines[0], err
    assert not out.exists()
    same = [tmp_path / "a" / "m.toml", tmp_path / "c" / "m.toml"]  # two files, one scenario: one point
    from weaverbots.experiments import expand_grid

    points = expand_grid([str(p) for p in same], "rvb", [3])
    assert [p.scenario for p in points] == ["mine"]


def test_missing_scenario_file(capsys, tmp_path):
    code, _, err = run(["simulate", "--scenario", str(tmp_path / "no.toml"), "--rule", "rvb", "--robots", "3"], capsys)
    assert code == 2 and err.startswith("error: scenario") and "no.toml" in err


def test_unwritable_trace_path(capsys, tmp_path):
    code, _, err = run(SIM + ["--trace", str(tmp_path / "missing" / "t.json")], capsys)
    assert code == 2 and err.startswith("error: trace") and "does not exist" in err


@pytest.mark.slow
def test_console_script_end_to_end(tmp_path):
    """The installed `weaverbots` script: exit status and stderr as a user sees them."""
    exe = Path(sys.executable).with_name("weaverbots")
    ok = subprocess.run([str(exe)] + SIM + ["--json"], capture_output=True, text=True)
    assert ok.returncode == 0 and json.loads(ok.stdout)["params"]["robots"] == 12
    bad = subprocess.run([str(exe), "simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "3",
                          "--set", "ke_base=0"], capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr == "error: ke_base: 0.0 is not allowed; allowed: degrees in (0, 180]\n"
