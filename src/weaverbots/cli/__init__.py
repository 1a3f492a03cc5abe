"""The ``weaverbots`` command line: a thin layer over the library.

Each command lives in its own module and registers itself on :data:`app`.
Every user mistake becomes one ``error:`` line on stderr and exit status 2.
"""

from __future__ import annotations

import importlib
import sys

import typer

try:  # typer >= 0.26 carries its own copy of click
    from typer._click import exceptions as _cx
except ImportError:  # pragma: no cover - older typer on real click
    from click import exceptions as _cx

from ..errors import WeaverbotsError
from ._common import app, err_console  # noqa: F401

#: Modules that add commands to ``app``, imported in this order.
_COMMAND_MODULES = (
    "scenarios",
    "simulate",
    "sweep",
    "reproduce",
    "view",
)


def _load_commands() -> None:
    for name in _COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns (and exits with) the status."""
    _load_commands()
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        rv = app(args=args, prog_name="weaverbots", standalone_mode=False)
        code = rv if isinstance(rv, int) else 0
    except _cx.NoArgsIsHelpError as exc:  # bare `weaverbots`
        print(exc.ctx.get_help())
        code = 0
    except _cx.UsageError as exc:
        _error(exc.format_message())
        code = 2
    except WeaverbotsError as exc:
        _error(str(exc))
        code = 2
    except (KeyboardInterrupt, typer.Abort):
        _error("interrupted")
        code = 130
    except typer.Exit as exc:
        code = exc.exit_code
    if argv is None:
        sys.exit(code)
    return code


def _error(message: str) -> None:
    # One line: the message's own line breaks would split it.
    text = " ".join(str(message).split())
    if text.startswith("error:"):
        text = text[len("error:"):].strip()
    sys.stderr.write(f"error: {text}\n")
    sys.stderr.flush()
