"""Reproduce the paper: run its study, draw its figures, check its claims.

``weaverbots reproduce --out DIR`` (or :func:`reproduce`) runs every point of
:mod:`~weaverbots.reproduce.study` through the results store in ``DIR/store``
(a rerun is instant, an interrupted run resumes), draws Figs. 4, 10-15 and the
layout study into ``DIR``, and writes ``report.md`` and ``report.html`` with a
verdict for every claim of MODEL.md section 8 (:mod:`~weaverbots.reproduce.claims`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .study import StudyPlan, StudyPoint, study_points


@dataclass
class StudyResult:
    """What a reproduction run produced."""

    out: Path
    results: object  #: pandas DataFrame, one row per point, with ``layout_label``
    verdicts: list
    findings: list = field(default_factory=list)
    figures: dict = field(default_factory=dict)  #: figure id -> list of paths
    wall_time: float = 0.0
    computed: int = 0
    reused: int = 0


def run_study_points(points: list[StudyPoint], trials: int, seed: int, store: Path | None,
                     workers: int | None = None, scheduler: str | None = None,
                     engine: str | None = None, progress: Callable | None = None):
    """Run the study's points through the sweep machinery; add the layout labels."""
    from ..experiments.grid import Point
    from ..experiments.runner import run_sweep

    df = run_sweep([Point(p.scenario, p.params) for p in points], trials, seed, store=store,
                   workers=workers, scheduler=scheduler, engine=engine, progress=progress,
                   command=["reproduce"])
    # run_sweep returns one row per point, in the order given.
    df["layout_label"] = [p.layout_label for p in points]
    df["variant_label"] = [p.variant_label for p in points]
    return df


def reproduce(out: str | Path, trials: int = 500, seed: int = 0, *, quick: bool = False,
              workers: int | None = None, scheduler: str | None = None, engine: str | None = None,
              progress: Callable | None = None) -> StudyResult:
    """Run the whole study and write figures and the report into ``out``.

    Parameters
    ----------
    out : path
        Folder for the figures, ``report.md``, ``report.html`` and the store.
    trials : int
        Trials per point (the paper: 500).
    seed : int
        Root seed.
    quick : bool
        A small plan (fewer robot counts and parameter values) for tests.
    workers, scheduler, engine, progress
        As for :func:`weaverbots.experiments.runner.run_sweep`.
    """
    from .._io import OutputError
    from . import report
    from .claims import all_verdicts, findings

    t0 = time.perf_counter()
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"out: {str(out)!r} cannot be created: {exc.strerror}") from None
    plan = StudyPlan.quick() if quick else StudyPlan()
    points = study_points(plan)
    df = run_study_points(points, trials, seed, out / "store", workers, scheduler, engine, progress)
    t_sim = time.perf_counter() - t0
    verdicts = all_verdicts(df, plan.sensitivity_robots)
    figures = report.draw_figures(df, out, plan)
    result = StudyResult(out, df, verdicts, findings(df, plan.alt_sensitivity_robots), figures, computed=int((~df.reused).sum()),
                         reused=int(df.reused.sum()))
    result.wall_time = time.perf_counter() - t0
    report.write_reports(result, plan, trials=trials, seed=seed, quick=quick, sim_time=t_sim)
    result.wall_time = time.perf_counter() - t0
    return result
