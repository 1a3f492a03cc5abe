"""The robustness study: does each rule, and rvb's advantage, survive the robots one can build?

For every imperfection of :data:`~.plan.DEGRADATIONS`, every level, every
rule of the plan and every environment (each scenario under the ``leaf``
layout and under ``orders`` fixed random orders, at each robot count), one
point of ``trials`` trials, all in one sweep (stored, resumable, local or on
Dask). A point shared by several degradations (their ideal level, which is
the ideal point itself) is run once.

Outputs in the study's folder: ``store`` (every point), ``robustness.json``
(the curves and breaking points, :func:`to_json`), ``robustness.csv`` (one
row per point), the figures (:mod:`weaverbots.plotting.robustness`) and
``report.md`` (:mod:`.report`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from .._io import write_text
from ..experiments import run_sweep
from ..params import Params
from ..scenarios import load_scenario
from ..study_folder import claim
from .analysis import Curve, curves
from .plan import DEGRADATIONS, RobustnessPlan
from .report import report

OUTPUTS = ("robustness.json", "robustness.csv", "report.md", "curves.png", "curves.svg",
           "breaking_points.png", "breaking_points.svg")
KIND = "robustness"


@dataclass
class RobustnessResult:
    """The study's rows and curves.

    Attributes
    ----------
    rows : pandas.DataFrame
        One row per (degradation, level, rule, environment), with its measures.
    curves : dict
        Degradation name -> rule -> :class:`~weaverbots.robustness.analysis.Curve` (pooled).
    plan : RobustnessPlan
    seed : int
        The root seed.
    out : Path or None
        The study's folder.
    figures : list of Path
        The figures written.
    """

    rows: pd.DataFrame
    curves: dict
    plan: RobustnessPlan
    seed: int
    out: Path | None = None
    figures: list = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """``{"degradations": [{"name", "parameter", "levels", "rules": {rule: {"rates", "low", "high",
        "breaking_point"}}}]}``; a breaking point is a level, or ``"not reached"``."""
        out = []
        for d in DEGRADATIONS:
            rules = {}
            for rule, c in self.curves[d.name].items():
                rules[rule] = {"rates": [float(x) for x in c.rates], "low": [float(x) for x in c.low],
                               "high": [float(x) for x in c.high], "breaking_point": c.breaking_point(d.levels)}
            out.append({"name": d.name, "parameter": d.parameter, "levels": list(d.levels), "rules": rules})
        return {"degradations": out}


def environments(plan: RobustnessPlan) -> list[tuple[str, dict]]:
    """``(label, parameters)`` of each environment: scenario, layout and robots."""
    envs = []
    for name in plan.scenarios:
        for order in range(plan.orders + 1):
            layout = {"layout": "leaf"} if order == 0 else {"layout": "fixed", "layout_seed": order}
            for robots in plan.robots:
                label = f"{name}/{'leaf' if order == 0 else f'order{order}'}/{robots}"
                envs.append((label, {"scenario": name, "robots": robots, **layout}))
    return envs


def points(plan: RobustnessPlan) -> tuple[list[dict], list[Params]]:
    """One label per (degradation, level, rule, environment), and the distinct points they run."""
    scenarios = {name: load_scenario(name) for name in plan.scenarios}
    labels, unique, index = [], [], {}
    for d in DEGRADATIONS:
        for i, level in enumerate(d.levels):
            for rule in plan.rules:
                for env, sets in environments(plan):
                    sets = dict(sets)
                    scenario = scenarios[sets.pop("scenario")]
                    p = scenario.params(rule=rule, **sets, **d.changes(level))
                    key = p.canonical_json()
                    if key not in index:
                        index[key] = len(unique)
                        unique.append(p)
                    labels.append({"degradation": d.name, "parameter": d.parameter, "level_index": i,
                                   "level": level, "rule": rule, "environment": env,
                                   "scenario": scenario.name, "robots": sets["robots"], "layout": sets["layout"],
                                   "layout_seed": sets.get("layout_seed", 0), "point": index[key]})
    return labels, unique


def claim_folder(out: str | Path, plan: RobustnessPlan, seed: int):
    """Claim ``out`` for this study (:func:`weaverbots.study_folder.claim`); nothing is written."""
    return claim(out, KIND, {"seed": seed, **plan.key()}, outputs=OUTPUTS, folders=("store",))


def run_robustness(out: str | Path | None, plan: RobustnessPlan | None = None, *, seed: int = 21,
                   workers: int | None = None, scheduler: Any = None, engine: str | None = None,
                   progress: Callable | None = None, figures: bool = True) -> RobustnessResult:
    """Run the study (see the module docstring); with ``out``, write its folder and resume from it.

    Parameters
    ----------
    out : path or None
        The study's folder (resumed from on a rerun: every stored point is reused).
    plan : RobustnessPlan, optional
    seed : int
        Root seed of the study's trials.
    workers, scheduler, engine, progress
        As :func:`weaverbots.experiments.run_sweep`.
    figures : bool
        Draw the figures.
    """
    plan = plan or RobustnessPlan()
    study = claim_folder(out, plan, seed) if out is not None else None
    labels, unique = points(plan)
    folder = study.create() if study is not None else None
    df = run_sweep(unique, plan.trials, seed, store=None if folder is None else folder / "store",
                   workers=workers, scheduler=scheduler, engine=engine, progress=progress)
    if len(df) != len(unique):
        raise RuntimeError(f"the sweep returned {len(df)} rows for {len(unique)} points")
    rows = pd.DataFrame(labels)
    measured = df.iloc[rows["point"].to_numpy()].reset_index(drop=True)
    for col in ("successes", "trials", "completion_rate", "ci_low", "ci_high", "time_mean", "time_std"):
        rows[col] = measured[col].to_numpy()
    rows = rows.drop(columns="point")
    found: dict[str, dict[str, Curve]] = {d.name: curves(rows, d, plan.rules) for d in DEGRADATIONS}
    result = RobustnessResult(rows, found, plan, seed, folder)
    if folder is not None:
        text = json.dumps(result.to_json(), indent=2) + "\n"
        drawn = [folder / name for name in OUTPUTS if name.endswith((".png", ".svg"))]
        # the figures are drawn from robustness.json alone: unchanged (a rerun), they stand
        unchanged = _same_text(folder / "robustness.json", text) and all(p.is_file() for p in drawn)
        write_text(folder / "robustness.json", text)
        write_text(folder / "robustness.csv", rows.to_csv(index=False))
        if figures and unchanged:
            result.figures = drawn
        elif figures:
            from ..plotting import robustness as figs

            result.figures = figs.save(figs.curves(result.to_json()), folder, "curves") + \
                figs.save(figs.breaking_points(result.to_json()), folder, "breaking_points")
        write_text(folder / "report.md", report(result))
    return result


def _same_text(path: Path, text: str) -> bool:
    try:
        return path.is_file() and path.read_text(encoding="utf-8") == text
    except (OSError, UnicodeDecodeError):
        return False
