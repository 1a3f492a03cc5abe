"""``weaverbots sweep`` and ``weaverbots export``: parameter sweeps and their results store.

A thin layer over :func:`weaverbots.experiments.run_sweep` and
:mod:`weaverbots.storage`: it parses the grid, shows progress on a terminal,
and prints a table or JSON. Examples::

    weaverbots sweep --scenario s1 --scenario s3 --rule exploring,rvb --robots 3..20 \
        --trials 500 --out results/
    weaverbots sweep --scenario s1 --rule rvb --robots 3..20:2 --set alpha=0.5,1,1.5 --json
    weaverbots sweep --scenario s1 --rule rvb --robots 4,8 --set state_units=[1,2],[1,4]
    weaverbots sweep ... --scheduler tcp://127.0.0.1:8786      # on a Dask cluster
    weaverbots export results/ --csv points.csv --parquet points.parquet

Rerunning a sweep with the same ``--out`` computes only the points missing
from the store and says how many it reused. Export is its own command, so
that a store filled by many sweeps (or by ``weaverbots reproduce``) can be
exported whole; ``sweep --csv/--parquet`` writes just that sweep's points.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Optional

import typer

from ..errors import WeaverbotsError
from .._io import is_stdout
from ._common import (Engine, Json, Quiet, Rules, Scheduler, Seed, StudyFolder, Workers, app, check_outputs,
                      console, emit_json, fmt_units, int_option, kept_on_interrupt, note, parse_set_lists,
                      protect_inputs)
from ._progress import trial_progress


def _command_line(scenario, rule, robots, trials, seed, sets, out, workers, scheduler, engine) -> str:
    args = ["weaverbots", "sweep"]
    for s in scenario:
        args += ["--scenario", s]
    for r in rule:
        args += ["--rule", r]
    for r in robots:
        args += ["--robots", r]
    args += ["--trials", str(trials), "--seed", str(seed)]
    for s in sets:
        args += ["--set", s]
    if out is not None:
        args += ["--out", str(out)]
    if workers is not None:
        args += ["--workers", str(workers)]
    if scheduler is not None:
        args += ["--scheduler", scheduler]
    args += ["--engine", engine]
    return shlex.join(args)


def _fmt(x: float, spec: str = ".1f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _table(df, varying: list[str], title: str):
    from rich.table import Table

    table = Table(title=title)
    cols = ["scenario", "rule", "robots", *varying, "successes", "rate", "95% CI", "time mean",
            "time std", "stored"]
    for c in cols:
        table.add_column(c, justify="left" if c in ("scenario", "rule") else "right")
    for r in df.itertuples(index=False):
        rd = r._asdict()
        extra = [fmt_units(rd[v]) if v == "state_units" else str(rd[v]) for v in varying]
        table.add_row(rd["scenario"], rd["rule"], str(rd["robots"]), *extra,
                      f"{rd['successes']}/{rd['trials']}", _fmt(rd["completion_rate"], ".3f"),
                      f"[{_fmt(rd['ci_low'], '.3f')}, {_fmt(rd['ci_high'], '.3f')}]",
                      _fmt(rd["time_mean"]), _fmt(rd["time_std"]),
                      "reused" if rd["reused"] else "new")
    return table


def _json_rows(df) -> list[dict]:
    rows = []
    for rec in df.to_dict(orient="records"):
        rec["state_units"] = list(rec["state_units"])
        rows.append(rec)
    return rows


@app.command("sweep")
def sweep_cmd(
    scenario: list[str] = typer.Option(..., "--scenario", metavar="NAME_OR_FILE",
                                       help="Built-in scenario or a .toml file. Repeatable."),
    rule: Rules = ...,
    robots: list[str] = typer.Option(..., "--robots", metavar="SPEC",
                                     help="Robot counts: 3..20, 4,8,12, 3..20:2, 3..6,10. Repeatable."),
    trials: str = typer.Option("500", "--trials", metavar="N", help="Trials per point."),
    seed: Seed = "0",
    set_: list[str] = typer.Option([], "--set", metavar="NAME=V1,V2,...",
                                   help="Sweep a parameter over values; a list keeps its brackets: "
                                   "state_units=[1,2],[1,4] is two values. Repeatable."),
    out: StudyFolder = None,
    workers: Workers = None,
    scheduler: Scheduler = None,
    engine: Engine = None,
    csv: Optional[Path] = typer.Option(None, "--csv", metavar="FILE", help="Also write the points as CSV (- for standard output)."),
    parquet: Optional[Path] = typer.Option(None, "--parquet", metavar="FILE", help="Also write the points as Parquet."),
    chunk_trials: str = typer.Option("5000", "--chunk-trials", metavar="N", help="Largest number of trials in one task."),
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """Sweep a grid (scenarios x rules x robots x each --set list) and report every point.

    --out is a results store folder: points already there are reused, each
    new one is stored as it finishes. --json prints a list, one object per point.
    """
    from ..engines import DEFAULT_ENGINE
    from ..experiments import Grid, run_sweep

    engine = DEFAULT_ENGINE if engine is None else engine
    trials = int_option("trials", trials, 1)
    chunk_trials = int_option("chunk-trials", chunk_trials, 1)
    protect_inputs(*scenario)
    check_outputs(csv, parquet, json_out, store=out)
    sets = parse_set_lists(set_)
    grid = Grid.make(scenario, rule, ",".join(robots), sets)
    points = grid.points()
    command = _command_line(scenario, rule, robots, trials, seed, set_, out, workers, scheduler, engine)

    with kept_on_interrupt(out), trial_progress("sweep", json_out) as bar:
        df = run_sweep(points, trials, seed, store=out, workers=workers, scheduler=scheduler,
                       engine=engine, progress=bar, chunk_trials=chunk_trials, command=command,
                       grid=grid.to_dict())

    if csv is not None or parquet is not None:
        from ..storage import export_table

        export_table(df, csv=csv, parquet=parquet)
    reused = int(df["reused"].sum())
    summary = (f"{_points(len(df))}: computed {len(df) - reused}, reused {reused} from {out}"
               if out is not None else f"{_points(len(df))} computed")
    if is_stdout(csv) or is_stdout(parquet):
        note(summary)  # standard output holds the table written there
        return
    if json_out:
        emit_json(_json_rows(df))
        if out is not None:
            note(summary)
        return
    varying = [name for name, vals in grid.sets if len(vals) > 1]
    title = (f"{_points(len(df))}, {trials} trials each, seed {seed}, engine {engine}")
    # Piped to a file, Rich would squeeze the table into 80 columns: give it room.
    if console.is_terminal:
        console.print(_table(df, varying, title))
    else:
        from ._common import Console

        Console(width=160, markup=False, highlight=False).print(_table(df, varying, title))
    console.print(summary)


@app.command("export")
def export_cmd(
    folder: Path = typer.Argument(..., metavar="DIR", help="A results store folder (sweep --out)."),
    csv: Optional[Path] = typer.Option(None, "--csv", metavar="FILE", help="Write every stored point as CSV (- for standard output)."),
    parquet: Optional[Path] = typer.Option(None, "--parquet", metavar="FILE", help="Write every stored point as Parquet."),
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """Export a results store's points to CSV and/or Parquet, or print its manifest (--json)."""
    from ..storage import export_table, open_store

    if csv is None and parquet is None and not json_out:
        raise WeaverbotsError("export: nothing to do; allowed: --csv FILE, --parquet FILE and/or --json")
    check_outputs(csv, parquet, json_out, store=folder)
    with open_store(folder, readonly=True) as store:
        df = store.to_dataframe()
        manifest = store.manifest()
    written = export_table(df, csv=csv, parquet=parquet)
    if json_out:
        emit_json(manifest)
        return
    for path in written:
        if not is_stdout(path):
            message = f"wrote {_points(len(df))} to {path}"
            if is_stdout(csv) or is_stdout(parquet):
                note(message)  # standard output holds the table written there
            else:
                console.print(message)


def _points(n: int) -> str:
    """``1 point``, ``8 points``."""
    return f"{n} point{'' if n == 1 else 's'}"
