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
import sys
from pathlib import Path
from typing import Optional

import typer

from ..errors import ParameterError, WeaverbotsError
from .._io import is_stdout
from ._common import (app, check_outputs, console, err_console, fmt_units, int_option, parse_set_lists,
                      protect_inputs, to_json)


def _split_names(values: list[str], field: str) -> list[str]:
    out = []
    for v in values:
        for part in v.split(","):
            if not part.strip():
                raise ParameterError(field, v, f"an empty name; allowed: names separated by commas, e.g. exploring,rvb")
            out.append(part.strip())
    return out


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


def _show_progress(json_out: bool) -> bool:
    """A progress bar only for a person at a terminal."""
    return not json_out and sys.stdout.isatty() and sys.stderr.isatty()


class _Bar:
    """A Rich progress bar fed by :class:`~weaverbots.experiments.SweepProgress` events."""

    def __init__(self) -> None:
        from rich.progress import (BarColumn, Progress, TextColumn, TimeElapsedColumn,
                                   TimeRemainingColumn)

        self.progress = Progress(
            TextColumn("sweep"), BarColumn(),
            TextColumn("{task.fields[points]} points"),
            TextColumn("{task.fields[rate]} trials/s"),
            TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(),
            console=err_console, transient=False,
        )
        self.task = None

    def __enter__(self) -> "_Bar":
        self.progress.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.__exit__(*exc)

    def __call__(self, ev) -> None:
        rate = ev.trials_done / ev.elapsed if ev.elapsed > 0 else 0.0
        fields = {"points": f"{ev.points_done}/{ev.points_total}", "rate": f"{rate:,.0f}"}
        if self.task is None:
            # Progress is counted in trials (what takes the time), so that the
            # time left is estimated from the trial rate.
            self.task = self.progress.add_task("sweep", total=max(ev.trials_total, 1), **fields)
        self.progress.update(self.task, completed=ev.trials_done if ev.trials_total else 1, **fields)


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
    rule: list[str] = typer.Option(..., "--rule", metavar="RULE", help="Decision rule(s): random, local, exploring, rvb; "
                                   "repeatable or comma-separated."),
    robots: list[str] = typer.Option(..., "--robots", metavar="SPEC",
                                     help="Robot counts: 3..20, 4,8,12, 3..20:2, 3..6,10. Repeatable."),
    trials: str = typer.Option("500", "--trials", metavar="N", help="Trials per point."),
    seed: str = typer.Option("0", "--seed", metavar="N", help="Root seed (>= 0)."),
    set_: list[str] = typer.Option([], "--set", metavar="NAME=V1,V2,...",
                                   help="Sweep a parameter over values; a list keeps its brackets: "
                                   "state_units=[1,2],[1,4] is two values. Repeatable."),
    out: Optional[Path] = typer.Option(None, "--out", metavar="DIR",
                                       help="Results store folder: reuse points already there, store each new one."),
    workers: Optional[str] = typer.Option(None, "--workers", metavar="N", help="Local workers (default: all cores)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                            help="Run on a Dask cluster, e.g. tcp://127.0.0.1:8786."),
    engine: Optional[str] = typer.Option(None, "--engine", metavar="fast|reference", help="Engine (default: the package's default, fast)."),
    csv: Optional[Path] = typer.Option(None, "--csv", metavar="FILE", help="Also write the points as CSV (- for standard output)."),
    parquet: Optional[Path] = typer.Option(None, "--parquet", metavar="FILE", help="Also write the points as Parquet."),
    chunk_trials: str = typer.Option("5000", "--chunk-trials", metavar="N", help="Largest number of trials in one task."),
    json_out: bool = typer.Option(False, "--json", help="Print a JSON list, one object per point."),
) -> None:
    """Sweep a grid (scenarios x rules x robots x each --set list) and report every point."""
    from ..engines import DEFAULT_ENGINE, check_engine
    from ..experiments import Grid, run_sweep

    engine = check_engine(DEFAULT_ENGINE if engine is None else engine)
    trials = int_option("trials", trials, 1)
    seed = int_option("seed", seed, 0)
    chunk_trials = int_option("chunk-trials", chunk_trials, 1)
    if workers is not None:
        workers = int_option("workers", workers, 1, 4096)
    if scheduler is not None:
        from ..experiments.execution import check_address

        check_address(scheduler)
    protect_inputs(*scenario)
    check_outputs(csv, parquet, json_out, store=out)
    rules = _split_names(rule, "rule")
    sets = parse_set_lists(set_)
    grid = Grid.make(scenario, rules, ",".join(robots), sets)
    points = grid.points()
    command = _command_line(scenario, rule, robots, trials, seed, set_, out, workers, scheduler, engine)

    try:
        if _show_progress(json_out):
            with _Bar() as bar:
                df = run_sweep(points, trials, seed, store=out, workers=workers, scheduler=scheduler,
                               engine=engine, progress=bar, chunk_trials=chunk_trials, command=command,
                               grid=grid.to_dict())
        else:
            df = run_sweep(points, trials, seed, store=out, workers=workers, scheduler=scheduler,
                           engine=engine, chunk_trials=chunk_trials, command=command, grid=grid.to_dict())
    except KeyboardInterrupt as exc:
        # said in the one line the command line prints for an interrupt
        exc.add_note(f"the points finished so far are stored in {str(out)!r}; rerun the same command to "
                     "compute the rest" if out is not None else "nothing was stored (no --out)")
        raise

    if csv is not None or parquet is not None:
        from ..storage import export_table

        export_table(df, csv=csv, parquet=parquet)
    reused = int(df["reused"].sum())
    note = (f"{len(df)} points: computed {len(df) - reused}, reused {reused} from {out}"
            if out is not None else f"{len(df)} points computed")
    if is_stdout(csv) or is_stdout(parquet):
        err_console.print(note)  # standard output holds the table written there
        return
    if json_out:
        sys.stdout.write(to_json(_json_rows(df)) + "\n")
        if out is not None:
            err_console.print(note)
        return
    varying = [name for name, vals in grid.sets if len(vals) > 1]
    title = (f"{len(df)} points, {trials} trials each, seed {seed}, engine {engine}")
    # Piped to a file, Rich would squeeze the table into 80 columns: give it room.
    if console.is_terminal:
        console.print(_table(df, varying, title))
    else:
        from rich.console import Console

        Console(width=160, markup=False, highlight=False).print(_table(df, varying, title))
    console.print(note)


@app.command("export")
def export_cmd(
    folder: Path = typer.Argument(..., metavar="DIR", help="A results store folder (sweep --out)."),
    csv: Optional[Path] = typer.Option(None, "--csv", metavar="FILE", help="Write every stored point as CSV (- for standard output)."),
    parquet: Optional[Path] = typer.Option(None, "--parquet", metavar="FILE", help="Write every stored point as Parquet."),
    json_out: bool = typer.Option(False, "--json", help="Print the store's manifest as JSON."),
) -> None:
    """Export a results store's points to CSV and/or Parquet, or print its manifest."""
    from ..storage import export_table, open_store

    if csv is None and parquet is None and not json_out:
        raise WeaverbotsError("export: nothing to do; allowed: --csv FILE, --parquet FILE and/or --json")
    check_outputs(csv, parquet, json_out, store=folder)
    with open_store(folder, readonly=True) as store:
        df = store.to_dataframe()
        manifest = store.manifest()
    written = export_table(df, csv=csv, parquet=parquet)
    if json_out:
        sys.stdout.write(to_json(manifest) + "\n")
        return
    for path in written:
        if not is_stdout(path):
            (err_console if is_stdout(csv) or is_stdout(parquet) else console).print(
                f"wrote {len(df)} points to {path}")
