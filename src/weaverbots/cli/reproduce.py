"""``weaverbots reproduce``: the paper's study, its figures and a verdict per claim."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from ._common import (STUDY_KEPT, STUDY_RESUME, Engine, Json, OutFolder, Quiet, Scheduler, Seed, Workers, app,
                      console, emit_json, int_option, kept_on_interrupt, parse_sets)
from ._progress import trial_progress


@app.command("reproduce")
def reproduce_cmd(
    out: OutFolder = ...,
    trials: Optional[str] = typer.Option(None, "--trials", metavar="N",
                                         help="Trials per point (default 500, as the paper; 40 with --quick)."),
    seed: Seed = "0",
    set_: list[str] = typer.Option([], "--set", metavar="NAME=VALUE",
                                   help="What-if: apply a parameter to every point, e.g. --set capacity=0. "
                                        "Repeatable."),
    workers: Workers = None,
    scheduler: Scheduler = None,
    engine: Engine = None,
    quick: bool = typer.Option(False, "--quick",
                               help="A small plan and 40 trials per point: a first look or a test (seconds)."),
    calibrate: bool = typer.Option(False, "--calibrate",
                                   help="Instead of the study: search the reconstructed settings for the most claims "
                                        "holding under random orders, confirmed on a fresh seed and orders "
                                        "(writes OUT/calibration)."),
    budget: Optional[str] = typer.Option(None, "--budget", metavar="N",
                                         help="With --calibrate: candidates evaluated (default 40; 8 with --quick)."),
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """Run the paper's whole study: every claim judged under every reading of the layout.

    Leaf, shuffled and an ensemble of fixed random orders; each reconstructed
    parameter moved; three root seeds (--seed and the next two). Writes
    report.md, report.html, claims.json, points.csv, the figures and the
    results stores into --out. --json prints the verdicts.
    """
    from ..reproduce import reproduce
    from ..reproduce.study import check_overrides

    if calibrate or budget is not None:
        run_calibration(out, calibrate=calibrate, budget=budget, trials=trials, seed=seed, workers=workers,
                        engine=engine, quick=quick, sets=set_, scheduler=scheduler, json_out=json_out)
        return
    trials_n = int_option("trials", trials if trials is not None else ("40" if quick else "500"), 1)
    overrides = check_overrides(parse_sets(set_))  # all bad input refused before anything is written
    with kept_on_interrupt(out, STUDY_KEPT, STUDY_RESUME), trial_progress("reproduce", json_out) as bar:
        res = reproduce(out, trials_n, seed, quick=quick, overrides=overrides, workers=workers,
                        scheduler=scheduler, engine=engine, progress=bar)
    leaf = {v.claim: v for v in res.verdicts["leaf"]}
    if json_out:
        emit_json({
            "out": str(res.out), "wall_time": res.wall_time, "points": len(res.points),
            "computed": res.computed, "reused": res.reused, "trials": trials_n, "seed": seed,
            "overrides": overrides,
            "claims": [{"claim": a.claim, "leaf": a.readings.get("leaf"), "shuffled": a.readings.get("shuffled"),
                        "fixed_orders": a.ensemble_verdict, "fraction_holds": a.fraction_holds,
                        "stable": a.stable, "summary": leaf[a.claim].summary} for a in res.across],
            "figures": {k: [str(p) for p in v] for k, v in res.figures.items()},
        })
        return
    orders = sum(c.kind == "ensemble" for c in res.contexts)
    table = Table(title="The paper's claims under every reading" + (
        f" (what-if: {', '.join(f'{k}={v}' for k, v in overrides.items())})" if overrides else ""))
    for col in ("claim", "leaf", "shuffled", f"{orders} fixed orders", "seeds"):
        table.add_column(col, overflow="fold")
    for a in res.across:
        table.add_row(a.claim, a.readings.get("leaf", ""), a.readings.get("shuffled", ""),
                      f"{a.ensemble_verdict} ({a.fraction_holds:.0%} hold)" if a.ensemble else "",
                      "stable" if a.stable else "unstable")
    console.print(table)
    console.print(f"{len(res.points)} points ({res.computed} computed, {res.reused} reused from the stores), "
                  f"{int(res.points.trials.sum()):,} trials, wall time {res.wall_time:.1f} s")
    console.print(f"report: {res.out / 'report.md'} and {res.out / 'report.html'}; claims.json, points.csv "
                  f"and figures in {res.out}")


def run_calibration(out: Path, *, calibrate: bool, budget: str | None, trials: str | None, seed: int,
                    workers: int | None, engine: str | None, quick: bool, sets: list[str], scheduler: str | None,
                    json_out: bool) -> None:
    """``weaverbots reproduce --calibrate [--budget N]``: the calibration into ``OUT/calibration``.

    Takes ``reproduce``'s options as typed; every bad one is refused before
    anything is written. Defaults: 40 candidates of 100 trials per point (8
    of 40 with ``--quick``).
    """
    from ..calibrate import calibrate_reconstruction
    from ..errors import ParameterError
    from ..tuning.calibration import summary

    if not calibrate:
        raise ParameterError("budget", budget, "allowed only with --calibrate")
    if sets:
        raise ParameterError("set", sets, "not allowed with --calibrate: the calibration searches the settings itself")
    if scheduler is not None:
        raise ParameterError("scheduler", scheduler, "not allowed with --calibrate: it runs locally")
    if engine is not None:
        from ..engines import check_engine

        check_engine(engine)
    budget_n = int_option("budget", budget if budget is not None else ("8" if quick else "40"), 1)
    trials_n = int_option("trials", trials if trials is not None else ("40" if quick else "100"), 1)
    from ..study_folder import claim

    # OUT is a reproduction's folder (of any settings: the calibration has its own, in OUT/calibration)
    parent = claim(out, "reproduce", None, folders=("calibration",))
    folder = out / "calibration"
    claim(folder, "calibration", None)  # its settings are checked against its record by the calibration
    parent.create()
    with kept_on_interrupt(folder, STUDY_KEPT, STUDY_RESUME):
        res = calibrate_reconstruction(folder, budget_n, trials=trials_n, seed=seed, workers=workers, engine=engine)
    if json_out:
        emit_json(res.json)
        return
    from ._common import Console

    wide = console if console.is_terminal else Console(width=160, markup=False, highlight=False)
    wide.print(summary(res))
    wide.print(f"report: {folder / 'calibration.md'}; candidates: {folder / 'candidates.csv'}")
