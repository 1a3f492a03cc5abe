"""``weaverbots scenarios``: list the built-in scenarios, or show one."""

from __future__ import annotations

from typing import Optional

import typer
from rich.table import Table

from .. import scenarios as scen
from ._common import Json, app, console, emit_json, fmt_units


@app.command("scenarios")
def scenarios_cmd(
    action: Optional[str] = typer.Argument(None, metavar="[show]", help="'show' to print one scenario"),
    name: Optional[str] = typer.Argument(None, metavar="[NAME_OR_FILE]"),
    json_out: Json = False,
) -> None:
    """List the built-in scenarios; `scenarios show NAME` prints one with its resolved parameters."""
    if action is None:
        items = scen.builtin_scenarios()
        if json_out:
            emit_json([{"name": s.name, "title": s.title, "paper": s.paper, "state_units": s.overrides["state_units"]}
                       for s in items])
            return
        table = Table(title="Built-in scenarios")
        for col in ("name", "paper", "objects", "state units", "title"):
            table.add_column(col)
        for s in items:
            u = s.overrides["state_units"]
            table.add_row(s.name, s.paper, str(len(u)), fmt_units(u), s.title)
        console.print(table)
        return
    if action != "show":
        from ..errors import WeaverbotsError

        raise WeaverbotsError(f"scenarios: {action!r} is not an action; allowed: show")
    if name is None:
        from ..errors import WeaverbotsError

        raise WeaverbotsError("scenarios show: a scenario NAME_OR_FILE is required")
    s = scen.load_scenario(name)
    resolved = s.resolved()
    if json_out:
        emit_json({"name": s.name, "title": s.title, "paper": s.paper, "source": s.source, "params": resolved})
        return
    console.print(f"{s.name}: {s.title}" + (f" ({s.paper})" if s.paper else ""))
    console.print(f"source: {s.source}")
    table = Table(show_header=True)
    table.add_column("parameter")
    table.add_column("value")
    table.add_column("from")
    for key, value in resolved.items():
        shown = fmt_units(value) if key == "state_units" else str(value).lower() if isinstance(value, bool) else str(value)
        table.add_row(key, shown, "scenario" if key in s.overrides else "default")
    table.add_row("rule", "(given per run: random, local, exploring, rvb, ...)", "")
    table.add_row("robots", "(given per run; the paper sweeps 3..20)", "")
    console.print(table)
