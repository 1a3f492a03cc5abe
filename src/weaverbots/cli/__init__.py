"""The ``weaverbots`` command line: a thin layer over the library.

Each command lives in its own module and registers itself on :data:`app`.
Every user mistake becomes one ``error:`` line on stderr and exit status 2.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import os
import re
import signal
import sys
import threading
import traceback
import warnings

import typer

try:  # typer >= 0.26 carries its own copy of click
    from typer._click import exceptions as _cx
except ImportError:  # pragma: no cover - older typer on real click
    from click import exceptions as _cx

from ..errors import Terminated, WeaverbotsError
from . import _common
from ._common import app, err_console  # noqa: F401

#: Modules that add commands to ``app``, imported in this order.
_COMMAND_MODULES = (
    "scenarios",
    "simulate",
    "sweep",
    "reproduce",
    "view",
    "tune",
    "compare",
    "robustness",
    "firmware",
    "embodied",
    "explore",
)


def _load_commands() -> None:
    for name in _COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns (and exits with) the status.

    Exit status: 0 done; 2 a user's mistake (one ``error:`` line on stderr,
    naming the field, the value and what is allowed); 130 interrupted by
    Ctrl-C and 143 by SIGTERM (both handled alike: finished work is kept and
    one line says so); 1 an internal error (a bug: one line, and the traceback
    with ``--debug``). See ``docs/errors.md``.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    _common.state.debug = _debug_requested(args)
    _common.state.quiet = False  # set by --quiet while the command line is parsed
    _printable_paths()
    previous = _install_sigterm()
    try:
        # Warnings (e.g. a plain Python rule falling back to the reference
        # engine) are held back and printed, one line each, once the command
        # has succeeded: after an error, the one error line is all there is.
        with warnings.catch_warnings(record=True) as caught:
            _check_environment()
            code = _run(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if code == 0:
        # Each once: a warning said "once per process" comes again wherever a
        # library resets the warnings filters in between (Optuna, Dask do).
        for text in dict.fromkeys(" ".join(str(w.message).split()) for w in caught):
            sys.stderr.write(f"warning: {text}\n")
    if argv is None:
        if code != 0:
            # the one line is all there is: a thread still ending (an interrupted study's) warns no more
            warnings.simplefilter("ignore")
            _leave_stuck_threads(code)
        sys.exit(code)
    return code


def _leave_stuck_threads(code: int) -> None:
    """Exit now if a worker thread still runs: after an error or an interrupt a sweep does not
    wait for its threads (a user's rule may never return), and Python would wait for them at exit.
    Whatever was kept is committed and closed by then; the one line is said."""
    import time

    deadline = time.monotonic() + 0.5  # a thread finishing its chunk normally: a moment to end
    for t in threading.enumerate():
        if t is not threading.main_thread() and not t.daemon:
            t.join(max(0.0, deadline - time.monotonic()))
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


_click_command = None


def click_command():
    """The click command of :data:`app`, built once (building it reads every option's type hints)."""
    global _click_command
    if _click_command is None:
        _load_commands()
        _click_command = typer.main.get_command(app)
    return _click_command


def _debug_requested(args: list[str]) -> bool:
    # --debug is a root option; it is looked for here as well so that an error
    # while the command line itself is parsed can show its traceback too.
    return "--debug" in args or os.environ.get("WEAVERBOTS_DEBUG", "") not in ("", "0")


def _install_sigterm():
    """Turn SIGTERM into :class:`~weaverbots.errors.Terminated` (the Ctrl-C path)."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def on_sigterm(signum, frame):
        raise Terminated()

    try:
        return signal.signal(signal.SIGTERM, on_sigterm)
    except (ValueError, OSError):  # pragma: no cover - not the main thread
        return None


def _usable_folder(path: str) -> str | None:
    """Why ``path`` cannot be a folder this process writes into (None: it can)."""
    p = os.path.abspath(path)
    if os.path.exists(p):
        if not os.path.isdir(p):
            return "is not a folder"
        return None if os.access(p, os.W_OK | os.X_OK) else "is not writable"
    parent = os.path.dirname(p)
    while not os.path.exists(parent) and parent != os.path.dirname(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent) or not os.access(parent, os.W_OK | os.X_OK):
        return f"cannot be made (in {parent!r})"
    return None


def _check_environment() -> None:
    """What the environment holds that would otherwise end in another program's lines or a traceback.

    * ``NUMBA_CACHE_DIR`` that is a file or not writable: Numba would fail to
      cache a kernel (``RuntimeError: cannot cache function``). It is unset for
      this run (Numba then caches where it can: beside the package, or in the
      user's cache), with one warning.
    * matplotlib's own log lines (a configuration folder in a read-only
      ``HOME``, the font cache being built) would add lines to the one a
      command prints: they are silenced. It finds a folder of its own.
    """
    import logging

    logging.getLogger("matplotlib").setLevel(logging.ERROR)
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if cache and "numba" not in sys.modules:
        why = _usable_folder(cache)
        if why is not None:
            del os.environ["NUMBA_CACHE_DIR"]
            warnings.warn(f"NUMBA_CACHE_DIR {cache!r} {why}; ignored: Numba caches its compiled code in its "
                          "default places (set it to a writable folder, or unset it)")


def _printable_paths() -> None:
    """A path that is not UTF-8 (its bytes held as surrogates) printed as ``\\udcff`` where the output's
    encoding is strict, not an internal error: the command's lines and its one error line get through."""
    for stream in (sys.stdout, sys.stderr):
        if getattr(stream, "errors", None) == "strict":
            with contextlib.suppress(AttributeError, ValueError, OSError):
                stream.reconfigure(errors="backslashreplace")


#: The options that name a file or folder to write or read: an empty value is refused, not taken as ".".
_PATH_OPTIONS = ("--out", "--csv", "--parquet", "--trace", "--plugin")


def _options_of(command) -> dict:
    """A click command's options by each of their spellings (``--out``, ``-o``)."""
    return {o: p for p in command.params if p.param_type_name == "option" for o in p.opts}


def _check_options(command, args: list[str]) -> list:
    """What click would take silently, refused before it reads the line: one pass over the options.

    * an empty path (``--out ''``, an unset variable): it would read as the
      current folder, and a command would write there unasked;
    * an option that takes one value given twice (``--seed 1 --seed 2``):
      click keeps the last, so the run would not be the one asked for.
      Repeatable options (``--set``, ``--rule``, ``--space``) take several;
      a flag given twice means what it means once.

    The root's options are read until the command's name, then the command's;
    each option's value is skipped, so a value that looks like an option or a
    command is not taken for one. Returns the commands named on the line, the
    root first (for :func:`_usage`: click's parser says no command's name).
    """
    options = _options_of(command)
    named = [command]
    seen: dict[str, str] = {}
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--":
            return named
        if a in getattr(command, "commands", {}):
            command = command.commands[a]  # (its options from here on)
            named.append(command)
            options = _options_of(command)
            seen = {}
            i += 1
            continue
        name, eq, value = a.partition("=")
        p = options.get(name)
        if p is None or getattr(p, "is_flag", False) or getattr(p, "count", False):
            i += 1
            continue
        given = bool(eq) or i + 1 < len(args)  # (a missing value is click's to name)
        if not eq:  # its value is the next argument
            value = args[i + 1] if i + 1 < len(args) else ""
            i += 1
        i += 1
        if given and not value and name in _PATH_OPTIONS:
            raise WeaverbotsError(f"{name[2:]}: '' is not allowed; allowed: a path (an empty value is not one)")
        if getattr(p, "multiple", False):
            continue
        if p.name in seen:
            raise WeaverbotsError(f"{name.lstrip('-')}: given twice ({seen[p.name]!r} and {value!r}); "
                                  "allowed: once (only the repeatable options, such as --set and --rule, take several)")
        seen[p.name] = value
    return named


def _run(args: list[str]) -> int:
    named: list = []  # the commands on the line (_check_options)
    try:
        _load_commands()
        # The click command is driven here, not through ``app()``: typer's own
        # main turns Ctrl-C into a bare exit 130 and a broken pipe into exit 1
        # before this function could say what happened.
        command = click_command()
        named = _check_options(command, args)
        with command.make_context("weaverbots", args) as ctx:
            rv = command.invoke(ctx)
        return rv if isinstance(rv, int) else 0
    except _cx.NoArgsIsHelpError as exc:  # bare `weaverbots`
        print(exc.ctx.get_help())
        return 0
    except _cx.UsageError as exc:
        _error(_usage(exc, named), exc)
        return 2
    except WeaverbotsError as exc:
        _error(str(exc), exc)
        return 2
    except Terminated as exc:
        _error(_interrupted("terminated by SIGTERM", exc), exc)
        return 143
    except (KeyboardInterrupt, typer.Abort) as exc:
        _error(_interrupted("interrupted", exc), exc)
        return 130
    except typer.Exit as exc:
        return exc.exit_code
    except BrokenPipeError:
        # The reader of our standard output went away (`| head`): stop quietly, as
        # shell tools do; further writes to the dead pipe must not raise again.
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:
        _error(_os_error(exc), exc)
        return 2
    except MemoryError as exc:
        _error("memory: this command needs more memory than this machine can give; nothing was written; "
               "allowed: fewer robots, trials or points per command", exc)
        return 2
    except Exception as exc:
        import sqlite3

        if isinstance(exc, RuntimeError) and str(exc).startswith("cannot cache function"):
            _error("numba: cannot cache the compiled engine (no writable cache folder: "
                   f"{' '.join(str(exc).split())[:160]}); allowed: NUMBA_CACHE_DIR set to a writable folder", exc)
            return 2
        if isinstance(exc, sqlite3.DatabaseError):
            _error(f"store: {' '.join(str(exc).split())} (sqlite3 {type(exc).__name__}); rerun with --debug "
                   "for the details", exc)
            return 2
        _error(f"internal error ({type(exc).__name__}: {' '.join(str(exc).split())[:200]}); this is a bug in "
               "weaverbots: please report it with the output of the same command with --debug", exc)
        return 1


def _usage(exc, named: list) -> str:
    """Click's usage errors in this command line's form: the field, what is wrong, what is allowed.

    A missing option, argument or value, an unknown option or command, a
    stray argument (click says "Missing option '--out'.", "No such option:
    --scenaro", "No such command 'nosuch'."...); any other keeps click's own
    words. ``named``: the commands on the line (:func:`_check_options`; the
    parser's own errors carry no context).
    """
    ctx = getattr(exc, "ctx", None)
    where = " ".join(["weaverbots", *(c.name for c in named[1:])])
    if isinstance(exc, _cx.MissingParameter) and exc.param is not None:
        p = exc.param
        if p.param_type_name == "option":
            flag = p.opts[0]
            meta = f" {p.metavar}" if p.metavar else ""
            return f"{flag.lstrip('-')}: missing; allowed: {flag}{meta} (`{where} --help` says more)"
        name = p.metavar or p.name.upper()
        return f"{p.name}: missing; allowed: `{where} {name}` (`{where} --help` says more)"
    if isinstance(exc, _cx.NoSuchOption):
        maybe = f" (did you mean {' or '.join(exc.possibilities)}?)" if exc.possibilities else ""
        return f"{exc.option_name}: no such option of `{where}`; allowed: the options `{where} --help` lists{maybe}"
    message = exc.format_message()
    if isinstance(exc, _cx.BadOptionUsage) and message.endswith("requires an argument."):
        params = named[-1].params if named else ()
        meta = next((f" {p.metavar}" for p in params if exc.option_name in getattr(p, "opts", ()) and p.metavar), "")
        return (f"{exc.option_name.lstrip('-')}: no value given; allowed: {exc.option_name}{meta} "
                f"(`{where} --help` says more)")
    extra = re.fullmatch(r"Got unexpected extra argument\(s\) \((.*)\)", message)
    if extra:
        return (f"{extra[1]}: not an option or a value of `{where}`; allowed: the options `{where} --help` lists, "
                "each followed by its value")
    unknown = re.fullmatch(r"No such command ('.*?')\.(?: Did you mean ('.*?')\?)?", message)
    if ctx is not None and hasattr(ctx.command, "list_commands") and unknown:
        maybe = f" (did you mean {unknown[2]}?)" if unknown[2] else ""
        return f"command: {unknown[1]} is not one; allowed: {', '.join(ctx.command.list_commands(ctx))}{maybe}"
    return message


def _interrupted(what: str, exc: BaseException) -> str:
    notes = getattr(exc, "__notes__", None) or []
    return "; ".join([what, *notes])


def _os_error(exc: OSError) -> str:
    where = f"{exc.filename!r}: " if getattr(exc, "filename", None) else ""
    if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
        return (f"disk: {where}the disk is full ({os.strerror(exc.errno)}); "
                "allowed: free some space, or write elsewhere")
    return f"file: {where}{exc.strerror or exc}"


def _error(message: str, exc: BaseException | None = None) -> None:
    if exc is not None and _common.state.debug:
        traceback.print_exception(exc)
    # One line: the message's own line breaks would split it.
    text = " ".join(str(message).split())
    if text.startswith("error:"):
        text = text[len("error:"):].strip()
    sys.stderr.write(f"error: {text}\n")
    sys.stderr.flush()
