"""``weaverbots robustness``: the rules on imperfect robots (issue 21, ``docs/imperfections.md``).

A thin layer over :func:`weaverbots.robustness.run_robustness`. Example::

    weaverbots robustness --out robust            # the study (about 3 minutes on 2 cores; README)
    weaverbots robustness --out robust-q --quick  # a first look in seconds, not a result
"""

from __future__ import annotations

from typing import Optional

import typer

from ._common import (STUDY_KEPT, STUDY_RESUME, Engine, Json, OutFolder, Quiet, Scheduler, Seed, Workers, app,
                      console, emit_json, int_option, kept_on_interrupt)
from ._progress import trial_progress


@app.command("robustness")
def robustness_cmd(
    out: OutFolder = ...,
    quick: bool = typer.Option(False, "--quick", help="A small plan: a first look or a test, not a result."),
    trials: Optional[str] = typer.Option(None, "--trials", metavar="N", help="Trials per point (default 200)."),
    seed: Seed = "21",
    workers: Workers = None,
    scheduler: Scheduler = None,
    engine: Engine = None,
    no_figures: bool = typer.Option(False, "--no-figures", help="Skip the figures."),
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """Sweep every imperfection of real robots over its levels, for exploring, rvb, local and rvb-wait.

    s1 and s3 under the leaf layout and 8 fixed random orders, 12 and 16
    robots. --out holds the store, robustness.json, robustness.csv, the
    figures and report.md; a rerun resumes from the store. --json prints
    robustness.json.
    """
    import dataclasses

    from ..robustness import RobustnessPlan, run_robustness
    from ..robustness.report import graceful_sentence
    from ..robustness.plan import DEGRADATIONS

    plan = RobustnessPlan.quick() if quick else RobustnessPlan()
    if trials is not None:
        plan = dataclasses.replace(plan, trials=int_option("trials", trials, 2))
    with kept_on_interrupt(out, STUDY_KEPT, STUDY_RESUME), trial_progress("robustness", json_out) as bar:
        res = run_robustness(out, plan, seed=seed, workers=workers, scheduler=scheduler, engine=engine,
                             progress=bar, figures=not no_figures)
    if json_out:
        emit_json(res.to_json())
        return
    for d in DEGRADATIONS:
        console.print(graceful_sentence(d, res.curves[d.name]))
    console.print(f"report: {out / 'report.md'}; data: {out / 'robustness.json'}, {out / 'robustness.csv'}")
