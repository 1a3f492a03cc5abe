"""``weaverbots reproduce``: the paper's study, its figures and a verdict per claim."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from ._common import app, console, int_option, to_json


@app.command("reproduce")
def reproduce_cmd(
    out: Path = typer.Option(Path("reproduction"), "--out", metavar="DIR",
                             help="Folder for figures, report.md, report.html and the results store."),
    trials: Optional[str] = typer.Option(None, "--trials",
                                         help="Trials per point (default 500, as the paper; 40 with --quick)."),
    seed: str = typer.Option("0", "--seed", help="Root seed."),
    workers: Optional[str] = typer.Option(None, "--workers", help="Local threads (default: all cores)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                            help="Run on a Dask cluster, e.g. tcp://127.0.0.1:8786."),
    engine: Optional[str] = typer.Option(None, "--engine", help="fast (default) or reference."),
    quick: bool = typer.Option(False, "--quick",
                               help="A small plan and 40 trials per point: a first look or a test (seconds)."),
    json_out: bool = typer.Option(False, "--json", help="Print the verdicts as JSON."),
) -> None:
    """Run the paper's whole study: its figures and a claim-by-claim report, in one command.

    Figures 4 and 10-15, the layout and variant studies, report.md and report.html.
    """
    from ..engines import check_engine
    from ..reproduce import reproduce
    from .sweep import _Bar, _show_progress

    trials_n = int_option("trials", trials if trials is not None else ("40" if quick else "500"), 1)
    seed_n = int_option("seed", seed, 0)
    workers_n = None if workers is None else int_option("workers", workers, 1)
    if engine is not None:
        check_engine(engine)
    bar = _Bar() if _show_progress(json_out) else None
    with bar if bar is not None else contextlib.nullcontext():
        res = reproduce(out, trials_n, seed_n, quick=quick, workers=workers_n, scheduler=scheduler,
                        engine=engine, progress=bar)
    if json_out:
        console.print_json(to_json({
            "out": str(res.out), "wall_time": res.wall_time, "points": len(res.results),
            "computed": res.computed, "reused": res.reused, "trials": trials_n, "seed": seed_n,
            "verdicts": [{"claim": v.claim, "figure": v.figure, "statement": v.statement,
                          "measured": v.measured, "verdict": v.verdict, "explanation": v.explanation}
                         for v in res.verdicts],
            "figures": {k: [str(p) for p in v] for k, v in res.figures.items()},
        }))
        return
    table = Table(title="The paper's claims, checked", show_lines=True)
    for col in ("figure", "claim", "verdict"):
        table.add_column(col, overflow="fold")
    for v in res.verdicts:
        table.add_row(v.figure, v.statement, f"{v.verdict}: {v.explanation}")
    console.print(table)
    console.print(f"{len(res.results)} points ({res.computed} computed, {res.reused} reused from the store), "
                  f"{int(res.results.trials.sum()):,} trials, wall time {res.wall_time:.1f} s")
    console.print(f"report: {res.out / 'report.md'} and {res.out / 'report.html'}; figures in {res.out}")
