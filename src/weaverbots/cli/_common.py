"""Shared pieces of the command line: the app, option parsing, output."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import typer
from rich.console import Console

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
console = Console(markup=False, highlight=False)
err_console = Console(stderr=True, markup=False, highlight=False)


class _State:
    """Settings of this invocation that every command shares."""

    debug: bool = False


state = _State()


@app.callback()
def _root(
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
    """JSON with NaN written as null (JSON has no NaN)."""
    return json.dumps(_clean(obj), indent=2)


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


_ASCII_INT = re.compile(r"[+-]?[0-9]+")


def int_option(field: str, text: str, minimum: int = 0, maximum: int | None = None) -> int:
    """An integer command-line value, with our error line (names the value).

    Only ASCII digits count (Python's ``int`` would take full-width and other
    scripts' digits, which nobody types on purpose). The value is also held to
    the limits of :mod:`weaverbots.limits` (64-bit; ``trials`` and ``robots``
    within memory) and to ``maximum`` if given.
    """
    from ..limits import check_field, check_int

    raw = str(text).strip(" \t")
    if not _ASCII_INT.fullmatch(raw):
        raise ParameterError(field, text, f"allowed: an integer >= {minimum}, in ASCII digits")
    value = int(raw)
    if value < minimum:
        raise ParameterError(field, value, f"allowed: an integer >= {minimum}")
    if maximum is not None:
        check_int(field, value, maximum)
    return check_field(field, value)
