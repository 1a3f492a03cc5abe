"""MkDocs hooks: the executed examples' environment and the generated CLI reference.

The tutorials' code blocks are run while the site is built (markdown-exec), so
that an example that no longer works fails ``mkdocs build --strict``. They run
in a fresh temporary folder (one for each page), so that what they write (results stores, studies,
firmware) never lands in the checkout, with this Python's ``weaverbots`` first
on the ``PATH`` (the ``console`` blocks run the command line as a user types
it), matplotlib drawing off screen and Rich tables at a fixed width.

A ``console`` block runs its ``$`` lines one at a time and shows each with
what it printed, as a terminal would; a command that exits with another status
than 0 (or, for the last one, than the block's ``returncode``) stops the block
and fails the build. markdown-exec's own console formatter runs the lines as
one shell script, whose status is only the last line's.

``cli.md`` is generated from the Typer app: each command's ``--help`` as it
prints it, so the CLI reference cannot drift from the options.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import markdown_exec
from mkdocs.structure.files import File

_state: dict = {}
_WIDTH = 100  # columns of the commands' output and help


def on_config(config):
    os.environ["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
    os.environ["COLUMNS"] = str(_WIDTH)  # Rich's and click's width when the output is not a terminal
    os.environ["MPLBACKEND"] = "Agg"
    os.environ["NO_COLOR"] = "1"
    markdown_exec.formatters["console"] = _format_console
    return config


def on_pre_build(config):
    _state["cwd"] = os.getcwd()
    _state["tmp"] = tempfile.TemporaryDirectory(prefix="weaverbots-docs-")
    os.chdir(_state["tmp"].name)


def on_page_markdown(markdown, page, config, files):
    """Each page's examples run in a folder of their own: one page's ``--out results`` is not the
    store another page's first sweep would find (and show as reused)."""
    if "tmp" in _state:
        folder = Path(_state["tmp"].name) / page.file.src_uri.replace("/", "__")
        folder.mkdir(exist_ok=True)
        os.chdir(folder)
    return markdown


def _restore():
    if "cwd" in _state:
        os.chdir(_state.pop("cwd"))
    if "tmp" in _state:
        _state.pop("tmp").cleanup()


def on_post_build(config):
    _restore()


def on_build_error(error):
    _restore()


# --- console blocks ---------------------------------------------------------------------


def _run_transcript(code: str, returncode: int = 0, **_ignored) -> str:
    """Each ``$`` line run alone (continuation lines ending in ``\\`` joined), as a transcript."""
    commands, pending = [], ""
    for line in code.splitlines():
        if line.startswith("$ "):
            pending = line[2:]
        elif pending:
            pending += "\n" + line
        else:
            continue
        if not pending.endswith("\\"):
            commands.append(pending)
            pending = ""
    if pending:
        commands.append(pending)
    out = []
    for i, command in enumerate(commands):
        done = subprocess.run(["sh", "-c", command], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, encoding="utf-8", check=False)
        out.append(f"$ {command}\n{done.stdout}")
        wanted = returncode if i == len(commands) - 1 else 0
        if done.returncode != wanted:
            raise markdown_exec.ExecutionError(
                markdown_exec.code_block("console", "".join(out).rstrip("\n")), done.returncode)
    return markdown_exec.code_block("console", "".join(out).rstrip("\n"))


def _format_console(**kwargs):
    kwargs.pop("source", None)  # the transcript shows every command with its output
    kwargs.pop("result", None)
    return markdown_exec.base_format(language="console", run=_run_transcript, **kwargs)


# --- the CLI reference ------------------------------------------------------------------


def _help(words: list[str]) -> str:
    from weaverbots.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = main([*words, "--help"])
    if status != 0:
        raise RuntimeError(f"weaverbots {' '.join(words)} --help exited with {status}")
    return buffer.getvalue().rstrip()


def cli_page() -> str:
    """The CLI reference: ``weaverbots --help`` and each command's."""
    from weaverbots.cli import click_command

    app = click_command()
    lines = [
        "# Command line reference",
        "",
        "Generated while the site is built from the `weaverbots` app itself: each",
        "command's `--help`, as it prints it. What the options that several commands",
        "share mean is on [Usage](usage.md#options-every-command-shares); the errors",
        "they can give are on [Errors](errors.md).",
        "",
        "```text",
        "$ weaverbots --help",
        _help([]),
        "```",
        "",
    ]
    for name in app.commands:  # in the order they are registered, as --help lists them
        lines += [f"## `weaverbots {name}`", "", "```text", f"$ weaverbots {name} --help", _help([name]), "```", ""]
    return "\n".join(lines)


def on_files(files, config):
    files.append(File.generated(config, "cli.md", content=cli_page()))
    return files
