"""Shared pieces of the command line: the app, the shared options, option parsing, output.

The shared options
------------------
Every command spells an option that several commands have through one
definition here, so that its name, metavar, help text, checks and error line
are the same everywhere (``tests/test_cli_conventions.py`` walks every
command's ``--help`` and holds them to it). A command declares each with one
line; the value it receives is already checked and converted::

    from ._common import (STUDY_KEPT, STUDY_RESUME, Engine, Json, OutFolder, Quiet, Rules, Seed, Workers, app,
                          emit_json, kept_on_interrupt)

    @app.command("robustness")
    def robustness_cmd(
        out: OutFolder = ...,          # --out DIR, required (refused by the library if not this command's)
        rule: Rules = [],              # --rule, repeatable and comma lists: a list of known rule names
        seed: Seed = "0",              # an int in 0..2**63-1 (the default is the command's own)
        workers: Workers = None,       # an int in 1..MAX_WORKERS, or None: all cores
        engine: Engine = None,         # "fast" or "reference", or None: the package's default (fast)
        json_out: Json = False,        # --json
        quiet: Quiet = False,          # --quiet: no progress on standard error
    ) -> None:
        ...
        with kept_on_interrupt(out, STUDY_KEPT, STUDY_RESUME), \
                trial_progress("robustness", json_out) as bar:   # from ._progress
            res = run_robustness(out, ..., progress=bar)
        if json_out:
            emit_json(res.to_json())

The library function behind a command that writes a study folder claims it
with one call before it writes anything, and creates it (its mark first)
just before its first write (:mod:`weaverbots.study_folder`)::

    from ..study_folder import claim

    def run_robustness(out, plan, seed, ...):
        study = claim(out, "robustness", {"seed": seed, "plan": asdict(plan)},   # kind, key settings
                      outputs=OUTPUTS, folders=("store",))   # refused here: another kind, key, or files
        ...                                                   # every other check first
        folder = study.create()                               # the mark, then the work

``kept_on_interrupt`` makes the one line of Ctrl-C or SIGTERM say what the
folder keeps and that a rerun continues. A user's rule needs nothing of a
command: every call into it is wrapped where it is registered
(:mod:`weaverbots.rules.usercode`), so its failures are one error line
naming it, wherever it runs.

A required option (``OutFolder``, or a required ``Rules``) takes ``...`` as its default.
``OneRule`` is ``--rule`` for a command that runs one rule (``simulate``,
``view``, ``tune``): the same parsing, two names are refused, and the
command receives a list of at most one name. ``Scheduler``
is ``--scheduler ADDRESS`` (checked at once, without the network);
``StudyFolder`` an optional ``--out DIR`` that a rerun resumes from (``sweep``,
``tune``). A command whose ``--out`` is a folder it always writes uses
``OutFolder``: ``--out`` is then required, never a folder in the current
directory the user did not name.

A new command's module goes into ``_COMMAND_MODULES`` (``cli/__init__.py``),
and the conventions test holds it to all of this at once; a command that
runs no trials, or one that always writes a folder, is named in that test's
``NO_TRIALS`` or ``WRITE_A_FOLDER``.

The rest of the convention:

* ``--json`` output goes through :func:`emit_json` only: one encoder, UTF-8
  (non-ASCII characters as they are, whatever the locale), NaN as ``null``.
* Progress goes to standard error, never to standard output, and only for a
  person at a terminal (:mod:`weaverbots.cli._progress`); ``--quiet`` turns it
  off, with the notes a command prints on standard error (``note``); errors
  and warnings are always printed.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import sys
from pathlib import Path
from typing import Annotated, Any, Optional

import typer
from rich.console import Console as _RichConsole

from ..errors import ParameterError, WeaverbotsError
from ..params import names, parse_value

app = typer.Typer(
    name="weaverbots",
    help="Swarms of very simple robots that find and gather at the best object "
    "through sematectonic stigmergy (weaver-ant leaf curling, rvb).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


class Console(_RichConsole):
    """Rich's console, whose broken pipe (``| head``) is the command line's: exit 141, quietly.

    Rich's own ends the program with exit status 1, which means an internal
    error here (docs/errors.md), and says nothing.
    """

    def on_broken_pipe(self) -> None:
        self.quiet = True
        raise BrokenPipeError(errno.EPIPE, os.strerror(errno.EPIPE))


console = Console(markup=False, highlight=False)
err_console = Console(stderr=True, markup=False, highlight=False)


def said_beside(out) -> Console:
    """Where the lines saying what a command wrote to ``out`` go: standard error when ``out`` is
    standard output (``-``, ``/dev/stdout``), where they would be mixed into what was written."""
    from .._io import is_stdout

    return err_console if is_stdout(out) else console


class _State:
    """Settings of this invocation that every command shares (reset by :func:`weaverbots.cli.main`)."""

    debug: bool = False
    quiet: bool = False


state = _State()


def _show_version(value: bool) -> None:
    """``--version``: this package's version, and Python's, NumPy's and Numba's (outcomes depend on
    Numba's, which is pinned), for a bug report or a paper's methods; then exit."""
    if not value:
        return
    import platform
    from importlib.metadata import PackageNotFoundError, version

    from .. import __version__

    def of(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    console.print(f"weaverbots {__version__} (Python {platform.python_version()}, NumPy {of('numpy')}, "
                  f"Numba {of('numba')})", soft_wrap=True)
    raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", is_eager=True, callback=_show_version,
                                 help="Print the version (and Python's, NumPy's and Numba's) and exit."),
    plugin: list[Path] = typer.Option(
        [], "--plugin", metavar="FILE.py",
        help="Import a Python file before running (to register your own decision rules; "
             "its rules also run on worker processes and Dask workers). Repeatable.",
    ),
    debug: bool = typer.Option(
        False, "--debug",
        help="On an error, also print the full traceback (of a plugin's own code too) before the error line.",
    ),
) -> None:
    from ..rules.plugins import load_plugin

    state.debug = state.debug or debug
    for path in plugin:
        load_plugin(path)


# --- the shared options ------------------------------------------------------------------

#: Most local workers a command accepts: more threads or processes than this
#: only cost memory on any machine this runs on.
MAX_WORKERS = 4096

JSON_HELP = "Print the result as JSON on standard output (UTF-8) instead of text."
QUIET_HELP = "No progress bar and no notes on standard error (errors and warnings are still printed)."
WORKERS_HELP = f"Local workers: threads, or processes for the reference engine (default: all cores; at most {MAX_WORKERS})."
ENGINE_HELP = "Engine: fast or reference (default: fast). Outcomes are identical, trial for trial."
SCHEDULER_HELP = "Run on a Dask cluster, e.g. tcp://127.0.0.1:8786 (the same numbers as locally)."
SEED_HELP = "Root seed: an integer from 0 to 2**63 - 1."
RULES_HELP = ("Decision rules: random, local, exploring, rvb, the adaptive ones or a registered rule; "
              "repeatable or comma-separated (--rule exploring,rvb).")
RULE_HELP = "Decision rule: random, local, exploring, rvb, the adaptive ones or a registered rule (one)."
OUT_FOLDER_HELP = ("Output folder (required): new, empty, or one this command wrote with the same settings "
                   "(another study's folder, or one of other files, is refused).")
STUDY_FOLDER_HELP = "Folder to keep the work in; a rerun with the same folder reuses it (without it, nothing is written)."


def _quiet(value: bool) -> bool:
    state.quiet = bool(value)
    return value


def _workers(value: Optional[str]) -> Optional[int]:
    return None if value is None else int_option("workers", value, 1, MAX_WORKERS)


def _engine(value: Optional[str]) -> Optional[str]:
    if value is None:
        return None
    from ..engines import check_engine

    return check_engine(value)


def _scheduler(value: Optional[str]) -> Optional[str]:
    if value is not None:
        from ..experiments.execution import check_address

        check_address(value)  # no Dask, no network: a bad address is refused before any work
    return value


def _seed(value: str) -> int:
    return int_option("seed", value, 0)


def _rules(values: list[str]) -> list[str]:
    return parse_rules(values)


def _one_rule(ctx: typer.Context, values: list[str]) -> list[str]:
    # Declared as a list so that a repeated --rule is seen (and refused) rather
    # than the last one silently winning; typer hands a list on as a list.
    rules = parse_rules(values)
    if len(rules) > 1:
        raise ParameterError("rule", ",".join(rules), f"{len(rules)} rules; allowed: one rule, "
                                                      f"{ctx.info_name} runs one (weaverbots sweep runs several)")
    return rules


Json = Annotated[bool, typer.Option("--json", help=JSON_HELP)]
Quiet = Annotated[bool, typer.Option("--quiet", help=QUIET_HELP, callback=_quiet)]
Workers = Annotated[Optional[str], typer.Option("--workers", metavar="N", help=WORKERS_HELP, callback=_workers)]
Engine = Annotated[Optional[str], typer.Option("--engine", metavar="fast|reference", help=ENGINE_HELP,
                                               callback=_engine)]
Scheduler = Annotated[Optional[str], typer.Option("--scheduler", metavar="ADDRESS", help=SCHEDULER_HELP,
                                                  callback=_scheduler)]
Seed = Annotated[str, typer.Option("--seed", metavar="N", help=SEED_HELP, callback=_seed)]
Rules = Annotated[list[str], typer.Option("--rule", metavar="RULE", help=RULES_HELP, callback=_rules)]
OneRule = Annotated[list[str], typer.Option("--rule", metavar="RULE", help=RULE_HELP, callback=_one_rule)]
OutFolder = Annotated[Path, typer.Option("--out", metavar="DIR", help=OUT_FOLDER_HELP)]
StudyFolder = Annotated[Optional[Path], typer.Option("--out", metavar="DIR", help=STUDY_FOLDER_HELP)]


def parse_rules(values: list[str]) -> list[str]:
    """``--rule`` values (repeated, comma lists) -> known rule names, in order, each once.

    Plugins are loaded before a command's options are parsed, so their rules are known here.
    """
    from ..rules import registry

    out: list[str] = []
    for v in values:
        for part in v.split(","):
            name = part.strip()
            if not name:
                raise ParameterError("rule", v, "an empty name; allowed: names separated by commas, "
                                                "e.g. exploring,rvb")
            registry.get(name)  # an unknown rule: one error line naming it and the known ones
            if name not in out:
                out.append(name)
    return out


def emit_json(obj: Any) -> None:
    """Print ``obj`` as the command's JSON output: :func:`to_json`, in UTF-8, on standard output."""
    text = to_json(obj) + "\n"
    out = sys.stdout
    buffer = getattr(out, "buffer", None)
    if buffer is None:  # a text-only stream (an embedding application's)
        out.write(text)
        return
    out.flush()  # what was printed before goes first
    # a path that is not UTF-8 (its bytes as surrogates) as JSON's own escape, "\\udcff"
    buffer.write(text.encode("utf-8", "backslashreplace"))
    buffer.flush()


def note(message: str) -> None:
    """A note for the person running the command, on standard error (not with ``--quiet``)."""
    if not state.quiet:
        err_console.print(message, soft_wrap=True)


def check_outputs(csv, parquet, json_out: bool, store=None) -> None:
    """Check a command's table outputs before any work (see :func:`weaverbots._io.check_output`).

    Refused besides: a file inside the results store folder ``store`` that the
    store uses (even before the store exists), and two outputs that would both
    go to standard output.
    """
    from .._io import OutputError, check_output, is_stdout

    to_stdout = [f"--{name}" for name, p in (("csv", csv), ("parquet", parquet)) if is_stdout(p)]
    if json_out:
        to_stdout.append("--json")
    if len(to_stdout) > 1:
        raise OutputError(f"{to_stdout[0]}: '-' cannot share standard output with {', '.join(to_stdout[1:])}; "
                          "allowed: one output on standard output, the others to files")
    seen = {}
    for path, field in ((csv, "csv"), (parquet, "parquet")):
        if path is None:
            continue
        if store is not None and not is_stdout(path):
            import os

            from .._io import _STORE_NAMES

            inside = os.path.realpath(Path(path).parent) == os.path.realpath(store)
            if inside and Path(path).name in _STORE_NAMES:
                raise OutputError(f"{field}: {str(path)!r} is a file of the results store {str(store)!r}, "
                                  "which an output never replaces; nothing was written; allowed: a file "
                                  "outside the store's own names (results.sqlite*, manifest.json)")
        target = check_output(path, field)
        if target.kind == "file" and target.path in seen:
            raise OutputError(f"{field}: {str(path)!r} is also the --{seen[target.path]} file; "
                              "allowed: two different files")
        seen[target.path] = field


#: What a study command keeps in its folder when interrupted, and how it goes on (:func:`kept_on_interrupt`).
STUDY_KEPT = "what was finished is kept in {out} (its results stores and records)"
STUDY_RESUME = "rerun the same command to continue from there"


@contextlib.contextmanager
def kept_on_interrupt(out, kept: str = "the points finished so far are stored in {out}",
                      resume: str = "rerun the same command to compute the rest"):
    """Ctrl-C or SIGTERM inside: the one line the command line prints says what was kept and how to go on.

    ``kept`` names what a study keeps in its folder ``out`` (``{out}`` is its
    name); without ``out`` nothing was kept, and the line says so.
    """
    try:
        yield
    except KeyboardInterrupt as exc:
        exc.add_note(f"{kept.format(out=repr(str(out)))}; {resume}" if out is not None
                     else "nothing was kept (no --out)")
        raise


def protect_inputs(*paths) -> None:
    """Mark the files a command reads (scenario files...) so that no output replaces them."""
    from .._io import protect

    for p in paths:
        if p is not None and str(p) != "-" and Path(str(p)).is_file():
            protect(p)


def split_top_level(text: str, sep: str = ",") -> list[str]:
    """Split on ``sep`` outside brackets: ``[1,2],[1,4]`` -> ``['[1,2]', '[1,4]']``."""
    parts, depth, cur = [], 0, []
    for ch in text:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
            if depth < 0:
                raise ParameterError("--set", text, "unbalanced ']'")
        if ch == sep and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    if depth != 0:
        raise ParameterError("--set", text, "unbalanced '['")
    parts.append("".join(cur))
    return parts


def parse_set_item(item: str) -> tuple[str, str]:
    """``name=value`` -> ``(name, value text)``; the name must be a parameter."""
    if "=" not in item:
        raise ParameterError("--set", item, "allowed: name=value, e.g. --set w_time=100")
    name, text = item.split("=", 1)
    name = name.strip()
    if not name:  # (`--set =1`: the error would name an empty field)
        raise ParameterError("--set", item, "allowed: name=value with a parameter's name, e.g. --set w_time=100")
    if name not in names():
        raise ParameterError(name, text, f"unknown parameter; known: {', '.join(names())}")
    if not text.strip():
        raise ParameterError(name, text, "a value is required after '='")
    return name, text


def parse_sets(items: list[str]) -> dict[str, Any]:
    """``--set name=value`` options (one value each) into a dict of typed values."""
    out: dict[str, Any] = {}
    for item in items:
        name, text = parse_set_item(item)
        if name in out:  # (the last was kept, silently)
            raise ParameterError(name, text, f"set twice (and to {out[name]!r}); allowed: one value here, "
                                             "once (a sweep takes several)")
        out[name] = parse_value(name, text)
    return out


def parse_set_lists(items: list[str]) -> dict[str, list[Any]]:
    """``--set name=v1,v2,...`` options into lists of typed values (for sweeps).

    Brackets group: ``state_units=[1,2],[1,4]`` is two values.
    """
    out: dict[str, list[Any]] = {}
    for item in items:
        name, text = parse_set_item(item)
        values = [parse_value(name, part) for part in split_top_level(text)]
        out.setdefault(name, []).extend(values)
    return out


def to_json(obj: Any) -> str:
    """The JSON text of every ``--json`` output: indented, non-ASCII as it is, NaN and infinities as null."""
    return json.dumps(_clean(obj), indent=2, ensure_ascii=False, allow_nan=False)


def _clean(obj: Any) -> Any:
    if isinstance(obj, float) and (math.isnan(obj) or math.isinf(obj)):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def fmt_units(units) -> str:
    return "[" + ", ".join(f"{u:g}" for u in units) + "]"


def int_option(field: str, text: str, minimum: int = 0, maximum: int | None = None) -> int:
    """An integer command-line value, with our error line (names the value).

    It is :func:`weaverbots.checks.int_from_text`, which the explorer's inputs
    share: ASCII digits only, held to :mod:`weaverbots.limits` and to
    ``maximum`` if given.
    """
    from ..checks import int_from_text

    return int_from_text(field, text, minimum, maximum)
