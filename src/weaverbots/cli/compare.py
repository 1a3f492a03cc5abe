"""``weaverbots compare``: the adaptive rules against rvb tuned for each environment.

A thin layer over :func:`weaverbots.compare.run_compare`. Example::

    weaverbots compare --out compare            # the study (about ten minutes on 2 cores)
    weaverbots compare --out compare-q --quick  # a first look in seconds, not a result
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from ._common import app, console, int_option, to_json


@app.command("compare")
def compare_cmd(
    out: Path = typer.Option(Path("compare"), "--out", metavar="DIR",
                             help="Folder for the store, tuned.json, results.csv, summary.csv, figures and report.md."),
    quick: bool = typer.Option(False, "--quick", help="A small plan: a first look or a test, not a result."),
    trials: Optional[str] = typer.Option(None, "--trials", metavar="N", help="Trials per point (default 500)."),
    seed: str = typer.Option("14", "--seed", metavar="N", help="Root seed of the study's trials."),
    rule: list[str] = typer.Option([], "--rule", metavar="RULE",
                                   help="A rule to compare (repeatable; default: the paper's four and the adaptive ones)."),
    workers: Optional[str] = typer.Option(None, "--workers", metavar="N", help="Local workers (default: all cores)."),
    no_figures: bool = typer.Option(False, "--no-figures", help="Skip the figures."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary and the findings as JSON."),
) -> None:
    """Compare rules over s1-s4, random orders and held-out generated scenarios, against a tuned rvb."""
    import dataclasses

    from ..compare import ComparePlan, run_compare
    from ..rules import registry

    seed_n = int_option("seed", seed, 0)
    workers_n = None if workers is None else int_option("workers", workers, 1)
    plan = ComparePlan.quick() if quick else ComparePlan()
    if trials is not None:
        plan = dataclasses.replace(plan, trials=int_option("trials", trials, 2))
    for r in rule:
        registry.get(r)  # an unknown rule: one error line before any work
    progress = None if json_out else (lambda msg: console.print(msg))
    res = run_compare(out, plan, seed=seed_n, rules=rule or None, workers=workers_n, progress=progress,
                      figures=not no_figures)
    if json_out:
        sys.stdout.write(to_json({"summary": res.summary.to_dict(orient="records"),
                                  "findings": res.headline, "tuned": res.tuned}) + "\n")
        return
    for line in res.headline:
        console.print(line)
    console.print(f"report: {out / 'report.md'}; tables: {out / 'results.csv'}, {out / 'summary.csv'}")
