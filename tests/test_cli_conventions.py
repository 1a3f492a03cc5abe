"""One command-line convention (weaverbots.cli._common): every command's shared
options spelled, described and checked the same, JSON in one encoder, progress
on standard error only, and no folder written that the user did not name.

The commands are walked from the app itself, so a new command is held to the
convention the moment it is registered.
"""

from __future__ import annotations

import inspect
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from weaverbots.cli import _common, click_command, main

#: Shared option -> the help every command gives it (``--rule`` and ``--out`` have two forms).
SHARED = {
    "--json": (_common.JSON_HELP,),
    "--quiet": (_common.QUIET_HELP,),
    "--workers": (_common.WORKERS_HELP,),
    "--engine": (_common.ENGINE_HELP,),
    "--scheduler": (_common.SCHEDULER_HELP,),
    "--seed": (_common.SEED_HELP,),
    "--rule": (_common.RULES_HELP, _common.RULE_HELP),
    "--out": (_common.OUT_FOLDER_HELP, _common.STUDY_FOLDER_HELP),
}
METAVAR = {"--workers": "N", "--engine": "fast|reference", "--scheduler": "ADDRESS", "--seed": "N",
           "--rule": "RULE"}
#: Commands that run no trial, and so have no --engine.
NO_TRIALS = {"scenarios", "export", "firmware", "embodied"}  # embodied: its own engine only
#: Commands that always write a folder: their --out is required.
WRITE_A_FOLDER = {"reproduce", "conjecture", "compare", "embodied", "robustness"}


def _commands():
    return dict(click_command().commands)


def _option(cmd, flag):
    for p in cmd.params:
        if flag in getattr(p, "opts", ()):
            return p
    return None


def _help_entries(name: str, capsys) -> dict[str, str]:
    """``--flag`` -> its description as ``NAME --help`` prints it (whitespace removed: wrapping differs)."""
    assert main([name, "--help"]) == 0
    text = capsys.readouterr().out
    entries: dict[str, str] = {}
    flag = None
    for line in text.split("Options:", 1)[1].splitlines():
        m = re.match(r"^  (--[\w-]+)(?: ([^ ]+))?\s*(.*)$", line)
        if m:
            flag = m.group(1)
            entries[flag] = m.group(3)
        elif flag and line.startswith("   "):
            entries[flag] += line
    return {k: re.sub(r"\s+", "", v) for k, v in entries.items()}


def _squeeze(text: str) -> str:
    return re.sub(r"\s+", "", text)


def test_every_commands_help_spells_and_describes_the_shared_options_alike(capsys):
    seen = set()
    for name, cmd in _commands().items():
        entries = _help_entries(name, capsys)
        for flag, helps in SHARED.items():
            param = _option(cmd, flag)
            if param is None:
                assert flag not in entries
                continue
            if flag == "--out" and param.metavar != "DIR":  # a file (view): required, its own help
                assert param.metavar == "FILE" and param.required, name
                continue
            seen.add(flag)
            assert param.opts == [flag], (name, flag, param.opts)  # no other spelling, no short alias
            assert param.help in helps, (name, flag, param.help)
            assert entries[flag].startswith(_squeeze(param.help)), (name, flag, entries[flag])
            if flag in METAVAR:
                assert param.metavar == METAVAR[flag], (name, flag, param.metavar)
        if name not in NO_TRIALS:
            assert _option(cmd, "--engine") is not None, f"{name} runs trials but has no --engine"
        if _option(cmd, "--workers") is not None:
            assert _option(cmd, "--quiet") is not None, f"{name} shows progress but has no --quiet"
    assert seen == set(SHARED)


def test_a_command_that_writes_a_folder_requires_out(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for name, cmd in _commands().items():
        out = _option(cmd, "--out")
        if name in WRITE_A_FOLDER:
            assert out is not None and out.required and out.help == _common.OUT_FOLDER_HELP, name
            assert main([name]) == 2
            assert capsys.readouterr().err == (f"error: out: missing; allowed: --out DIR (`weaverbots {name} "
                                               "--help` says more)\n")
        elif out is not None and out.metavar == "DIR":
            assert not out.required and out.help == _common.STUDY_FOLDER_HELP, name
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder


@pytest.mark.parametrize("args, says", [
    (["export"], "error: folder: missing; allowed: `weaverbots export DIR` (`weaverbots export --help` says more)"),
    (["simulate", "--rule", "rvb"], "error: scenario: missing; allowed: --scenario NAME_OR_FILE "
                                    "(`weaverbots simulate --help` says more)"),
    (["sweep", "--seeds", "3"], "error: --seeds: no such option of `weaverbots sweep`; allowed: the options "
                                "`weaverbots sweep --help` lists (did you mean --seed or --set?)"),
    (["--bogus"], "error: --bogus: no such option of `weaverbots`; allowed: the options `weaverbots --help` lists"),
    (["simualte"], "error: command: 'simualte' is not one; allowed: scenarios, simulate, sweep, export, "
                   "reproduce, view, tune, conjecture, compare, robustness, firmware, embodied, explore "
                   "(did you mean 'simulate'?)"),
    (["sweep", "--scenario"], "error: scenario: no value given; allowed: --scenario NAME_OR_FILE "
                              "(`weaverbots sweep --help` says more)"),
    (["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "2", "extra"],
     "error: extra: not an option or a value of `weaverbots simulate`; allowed: the options `weaverbots simulate "
     "--help` lists, each followed by its value"),
])
def test_what_click_refuses_is_said_as_every_error_is(capsys, args, says):
    """A missing option, argument or value, an unknown option or command, a stray argument: the field,
    then what is allowed (click said "Missing option '--out'.", "No such option: --seeds", "No such
    command 'simualte'.", "Option '--scenario' requires an argument.", "Got unexpected extra argument(s)")."""
    assert main(args) == 2
    assert capsys.readouterr().err == says + "\n"


@pytest.mark.parametrize("flag, value, says", [
    ("--workers", "0", "workers: 0 is not allowed; allowed: an integer >= 1"),
    ("--workers", str(_common.MAX_WORKERS + 1), f"workers: {_common.MAX_WORKERS + 1} is not allowed"),
    ("--engine", "turbo", "engine: 'turbo' is not allowed; allowed: fast, reference"),
    ("--seed", "-1", "seed: -1 is not allowed"),
    ("--scheduler", "foo://x:1", "scheduler: 'foo://x:1' has the scheme 'foo'"),
    ("--rule", "best", "rule: 'best' is not a known rule; known: random, local, exploring, rvb"),
    ("--rule", "rvb,", "rule: 'rvb,' is not allowed; an empty name"),
])
def test_a_shared_option_is_checked_alike_by_every_command(capsys, flag, value, says):
    """The check runs while the command line is parsed, before any other option
    is looked at: the same line from every command that has the option."""
    having = [name for name, cmd in _commands().items() if _option(cmd, flag) is not None]
    assert having
    for name in having:
        assert main([name, flag, value]) == 2, name
        captured = capsys.readouterr()
        assert captured.out == "" and captured.err.startswith(f"error: {says}") and captured.err.count("\n") == 1, \
            (name, captured.err)


def test_rules_are_repeatable_and_comma_lists_and_one_rule_commands_refuse_two(capsys):
    assert _common.parse_rules(["exploring,rvb", "local", "rvb"]) == ["exploring", "rvb", "local"]
    one = [name for name, cmd in _commands().items()
           if _option(cmd, "--rule") is not None and _option(cmd, "--rule").help == _common.RULE_HELP]
    assert sorted(one) == ["firmware", "simulate", "tune", "view"]
    for name in one:
        for args in (["--rule", "rvb,local"], ["--rule", "rvb", "--rule", "local"]):
            assert main([name, *args]) == 2
            err = capsys.readouterr().err
            assert err == (f"error: rule: 'rvb,local' is not allowed; 2 rules; allowed: one rule, {name} runs one "
                           "(weaverbots sweep runs several)\n"), err


def test_no_command_module_imports_another_commands_private_names():
    """Shared pieces live in the cli's own private modules (_common, _progress,
    _trial); reproduce once borrowed sweep's _Bar (mutation tried: that import
    back: this fails)."""
    import ast

    folder = Path(_common.__file__).parent
    commands = {p.stem for p in folder.glob("*.py") if not p.stem.startswith("_")}
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module in commands:
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, f"{path.name} imports {private} from {node.module}"


def test_every_json_output_goes_through_the_one_encoder():
    """--json is written by emit_json alone (mutation tried: a command printing
    through Rich's print_json or json.dumps again: this fails)."""
    for name, cmd in _commands().items():
        if _option(cmd, "--json") is None:
            continue
        source = inspect.getsource(inspect.unwrap(cmd.callback))
        assert "emit_json(" in source, name
        for other in (r"print_json\(", r"json\.dumps\(", r"sys\.stdout\.write\(", r"(?<![.\w])to_json\("):
            assert not re.search(other, source), (name, other)


def _scenario_file(tmp_path: Path) -> Path:
    f = tmp_path / "fourmi.toml"
    f.write_text('name = "fourmi-é"\ntitle = "Élan — œuvre"\nstate_units = [1, 2, 9]\nlayout = "given"\n',
                 encoding="utf-8")
    return f


@pytest.mark.slow
def test_json_is_utf8_with_non_ascii_as_it_is(tmp_path, capsysbinary):
    f = _scenario_file(tmp_path)
    for args in (["scenarios", "show", str(f)],
                 ["simulate", "--scenario", str(f), "--rule", "rvb", "--robots", "4", "--engine", "reference"],
                 ["sweep", "--scenario", str(f), "--rule", "rvb", "--robots", "4", "--trials", "3",
                  "--engine", "reference", "--workers", "1"]):
        assert main([*args, "--json"]) == 0
        raw = capsysbinary.readouterr().out
        assert "fourmi-é".encode() in raw and b"\\u00e9" not in raw, args
        json.loads(raw.decode("utf-8"))
    # whatever the locale says the terminal takes
    proc = subprocess.run([sys.executable, "-m", "weaverbots.cli", "scenarios", "show", str(f), "--json"],
                          capture_output=True, env={"PYTHONIOENCODING": "ascii", "PATH": ""}, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.decode("utf-8"))["title"] == "Élan — œuvre"


def test_json_of_a_path_that_is_not_utf8_is_json_escaped(tmp_path, capsysbinary):
    """A folder named by bytes that are not UTF-8 (Python holds them as surrogates) is written as JSON's
    own escape, which reads back to the same name; it was an internal error (UnicodeEncodeError)."""
    out = Path(os.fsdecode(bytes(tmp_path) + b"/bad\xff"))
    assert main(["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--trials", "3", "--workers", "1",
                 "--engine", "reference", "--out", str(out)]) == 0
    capsysbinary.readouterr()
    assert main(["export", str(out), "--json"]) == 0
    raw = capsysbinary.readouterr().out
    assert b"bad\\udcff" in raw
    assert os.fsencode(json.dumps(json.loads(raw.decode("utf-8")))).count(b"bad") >= 1


@pytest.mark.slow  # (two command lines started: about 2 s each)
@pytest.mark.parametrize("args", [["scenarios", "show", "s3"],
                                  ["simulate", "--scenario", "s1", "--rule", "rvb", "--robots", "3"]])
def test_a_reader_gone_is_exit_141_and_nothing_said(args):
    """Standard output a closed pipe (``| head`` gone): 141 and no line, as shell tools; rich's console
    made it exit 1 (an internal error's status) without a word."""
    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([sys.executable, "-m", "weaverbots.cli", *args], stdout=write,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(write)
    assert (proc.returncode, proc.stderr) == (141, "")


class _FakeCompare:
    headline = ["the finding"]
    tuned: dict = {}

    class summary:  # noqa: N801 - stands in for a DataFrame
        @staticmethod
        def to_dict(orient):
            return [{"rule": "rvb"}]


@pytest.mark.parametrize("quiet", [False, True])
def test_progress_goes_to_standard_error_only(tmp_path, monkeypatch, capsys, quiet):
    """compare printed its progress on standard output; a person at a terminal
    now sees it on standard error, and --quiet hides it."""
    import weaverbots.compare

    def fake_run_compare(out, plan, *, progress=None, **kw):
        assert kw["engine"] == "reference" and kw["workers"] == 2 and kw["seed"] == 5
        if progress is not None:
            progress("tuning rvb for s1-8 (1/54)")
        return _FakeCompare()

    monkeypatch.setattr(weaverbots.compare, "run_compare", fake_run_compare)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True, raising=False)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    args = ["compare", "--out", str(tmp_path / "c"), "--engine", "reference", "--workers", "2", "--seed", "5"]
    assert main(args + (["--quiet"] if quiet else [])) == 0
    captured = capsys.readouterr()
    assert "tuning rvb" not in captured.out and captured.out.startswith("the finding\n")
    assert ("tuning rvb for s1-8 (1/54)" in captured.err) is not quiet
    assert main(args + ["--json"]) == 0  # JSON: the result alone, no progress
    captured = capsys.readouterr()
    assert captured.err == "" and json.loads(captured.out)["findings"] == ["the finding"]
