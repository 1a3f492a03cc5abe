"""``weaverbots compare``: the adaptive rules against rvb tuned for each environment.

A thin layer over :func:`weaverbots.compare.run_compare`. Example::

    weaverbots compare --out compare            # the study (under 1.5 minutes of CPU; see the README)
    weaverbots compare --out compare-q --quick  # a first look in seconds, not a result
"""

from __future__ import annotations

from typing import Optional

import typer

from ._common import (STUDY_KEPT, STUDY_RESUME, Engine, Json, OutFolder, Quiet, Rules, Seed, Workers, app, console,
                      emit_json, int_option, kept_on_interrupt)
from ._progress import message_progress

@app.command("compare")
def compare_cmd(
    out: OutFolder = ...,
    quick: bool = typer.Option(False, "--quick", help="A small plan: a first look or a test, not a result."),
    trials: Optional[str] = typer.Option(None, "--trials", metavar="N", help="Trials per point (default 500)."),
    seed: Seed = "14",
    rule: Rules = [],
    workers: Workers = None,
    engine: Engine = None,
    no_figures: bool = typer.Option(False, "--no-figures", help="Skip the figures."),
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """Compare rules over s1-s4, random orders and held-out generated scenarios, against a tuned rvb.

    Without --rule: the paper's four rules and the adaptive ones. --out holds
    the store, tuned.json, results.csv, summary.csv, the figures and
    report.md. --json prints the summary and the findings.
    """
    import dataclasses

    from ..compare import ComparePlan, run_compare

    plan = ComparePlan.quick() if quick else ComparePlan()
    if trials is not None:
        plan = dataclasses.replace(plan, trials=int_option("trials", trials, 2))
    with kept_on_interrupt(out, STUDY_KEPT, STUDY_RESUME), message_progress(json_out) as say:
        res = run_compare(out, plan, seed=seed, rules=rule or None, workers=workers, progress=say,
                          figures=not no_figures, engine=engine)
    if json_out:
        emit_json({"summary": res.summary.to_dict(orient="records"), "findings": res.headline, "tuned": res.tuned})
        return
    for line in res.headline:
        console.print(line)
    console.print(f"report: {out / 'report.md'}; tables: {out / 'results.csv'}, {out / 'summary.csv'}")
