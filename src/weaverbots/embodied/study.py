"""The paper's section-5 experiment, run in the embodied world and held against the discrete model.

The paper plans to test W-AntBots on a rubber leaf "reinforced on the bottom
side so that it has up to 12 different sectors with a number of different
stiffness's", varying "the number and stiffness of the leaf edge sectors,
number of robots, different time-limit, different values of KeBase and
alpha". The study runs that experiment here:

* the 12-sector leaf under three stiffness sets (:data:`.plan.SETS`: one like s1,
  one like s3, one with many best sectors), under the ``leaf`` layout;
* robots :attr:`EmbodiedPlan.robots` (4 to 16), rules exploring, rvb, local and
  the best adaptive rule of the compare study (:data:`BEST_ADAPTIVE`);
* at 12 robots, the time limit, KeBase and alpha moved one at a time
  (KeBase and alpha for the rules that read them);

each point in the embodied world (``engine="embodied"``) and in the
discrete model at its defaults, both through the results store (resumable,
on Dask with ``scheduler``), and beside them the discrete model under the
fitted mapping (:mod:`.mapping`). Per point: both completion rates with
their 95% Wilson intervals, the difference with its 95% Newcombe interval,
the mean completion times and their difference with a 95% Welch interval.
The report's sentences are computed from these (:mod:`.report`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from .._io import write_text
from ..study_folder import StudyFolder, claim
from ..experiments import run_sweep
from ..rules import code_identity
from ..statistics import newcombe_diff
from . import ENGINE
from .config import PROVENANCE, EmbodiedParams
from .mapping import Mapping, apply, fit
from .plan import LEVEL, OUTPUTS, EmbodiedPlan, StudyPoint, check_plan, study_points
from .timings import Timings, measure

@dataclass
class EmbodiedResult:
    """The study's table, its mapping and timings, and its computed findings."""

    points: pd.DataFrame
    mapping: Mapping
    timings: dict
    findings: list = field(default_factory=list)
    ranking: dict = field(default_factory=dict)
    out: Path | None = None
    figures: list = field(default_factory=list)


#: Trials in one task of the embodied sweep (a point's trials split so; its outcomes do not depend on it).
EMBODIED_CHUNK = 20


def claim_folder(out: str | Path, plan: EmbodiedPlan, seed: int) -> StudyFolder:
    """Claim ``out`` for the study of ``plan`` and ``seed`` (:func:`weaverbots.study_folder.claim`);
    nothing is written: a folder that is not new, empty or this study's is refused."""
    key = {"seed": seed, "plan": json.loads(json.dumps(asdict(plan)))}
    return claim(out, "embodied", key, outputs=OUTPUTS, folders=("store-embodied", "store-discrete"))


def _welch(m1, s1, n1, m2, s2, n2) -> tuple[float, float, float]:
    """Difference of two means with its 95% Welch interval (NaN where undefined)."""
    from scipy import stats

    d = m1 - m2
    if min(n1, n2) < 2 or any(map(math.isnan, (m1, s1, m2, s2))):
        return d, math.nan, math.nan
    v1, v2 = s1 * s1 / n1, s2 * s2 / n2
    se = math.sqrt(v1 + v2)
    if se == 0:
        return d, d, d
    df = (v1 + v2) ** 2 / (v1 * v1 / (n1 - 1) + v2 * v2 / (n2 - 1))
    half = stats.t.ppf(1 - LEVEL / 2, df) * se
    return d, d - half, d + half


def _timings(plan: EmbodiedPlan, seed: int, folder: Path | None,
             progress: Callable[[str], None] | None) -> dict[str, Timings]:
    """Trip times per (set, rule) at ``timing_robots``, reusing ``timings.json`` of the same plan and seed."""
    key = {"plan": json.loads(json.dumps(asdict(plan))), "seed": seed,
           "physical": EmbodiedParams(state_units=(1.0,), rule="rvb", robots=1).embodied_dict(),
           "version": _version()}
    codes = {r: c for r in plan.rules if (c := code_identity(r))}
    if codes:  # a user's rule's code: an edited plugin's trips are measured again
        key["rule_code"] = codes
    path = None if folder is None else folder / "timings.json"
    saved: dict = {}
    if path is not None and path.is_file():
        try:
            data = json.loads(path.read_text())
            saved = data["timings"] if data.get("key") == key else {}
        except (ValueError, KeyError):
            saved = {}
    out = {}
    for s, units in plan.sets:
        for r in plan.rules:
            label = f"{s}/{r}"
            if label in saved:
                out[label] = Timings(**{k: (tuple(v) if k == "slots" else v) for k, v in saved[label].items()})
                continue
            if progress:
                progress(f"measuring trips: {label}, {plan.timing_robots} robots, {plan.timing_trials} trials")
            point = StudyPoint(s, units, r, plan.timing_robots, (), plan.changes)
            out[label] = measure(point.embodied(), plan.timing_trials, seed)
            if path is not None:  # kept as it goes: an interrupted study resumes here
                write_text(path, json.dumps({"key": key, "timings": {k: asdict(v) for k, v in out.items()}}))
    return out


def _version() -> str:
    from .. import __version__

    return __version__


def run_embodied(out: str | Path | None, plan: EmbodiedPlan | None = None, *, seed: int = 5,
                 workers: int | None = None, scheduler: Any = None,
                 progress: Callable[[str], None] | None = None, figures: bool = True) -> EmbodiedResult:
    """Run the study (see the module docstring); with ``out``, write its folder and resume from it.

    Parameters
    ----------
    out : path or None
        The study's folder: ``store-embodied`` and ``store-discrete`` (every
        point), ``timings.json``, ``embodied.json``, ``embodied.csv``,
        ``report.md`` and the figures.
    plan : EmbodiedPlan, optional
    seed : int
        Root seed of every sweep and of the timing trials.
    workers, scheduler
        As for :func:`weaverbots.experiments.run_sweep`.
    """
    from .report import findings, ranking, report

    plan = plan or EmbodiedPlan()
    check_plan(plan)
    folder = None
    if out is not None:
        folder = claim_folder(out, plan, seed).create()
    pts = study_points(plan)
    store = (lambda name: None) if folder is None else (lambda name: folder / name)

    def sweep(points, trials, engine, what):
        if progress:
            progress(f"{what}: {len(points)} points of {trials} trials")
        # an embodied trial is dear: small tasks, so that points are stored (and shown) as they finish
        chunk = {"chunk_trials": EMBODIED_CHUNK} if engine == ENGINE else {}
        return run_sweep(points, trials, seed, store=store("store-embodied" if engine == ENGINE else "store-discrete"),
                         workers=workers, scheduler=scheduler, engine=engine, **chunk)

    # the trip times first: timings.json marks the folder as this study's from the start
    timings = _timings(plan, seed, folder, progress)
    emb = sweep([(p.set, p.embodied()) for p in pts], plan.trials, ENGINE, "embodied world")
    dis = sweep([(p.set, p.model()) for p in pts], plan.discrete_trials, None, "discrete model")
    merged = Timings()
    for t in timings.values():
        merged = merged.merge(t)
    step_seconds = pts[0].embodied().step_seconds
    main = [i for i, p in enumerate(pts) if not p.changes]

    def rates(points):
        df = sweep([("mapping", p) for p in points], plan.discrete_trials, None, "fitting the mapping")
        return list(df.completion_rate)

    mapping = fit([(int(emb.successes[i]), plan.trials) for i in main], [pts[i].model() for i in main],
                  merged.summary(step_seconds), merged.slots, rates)
    fitted = sweep([(p.set, apply(p.model(), mapping.best)) for p in pts], plan.discrete_trials, None,
                   "discrete model, fitted mapping")
    table = _table(pts, emb, dis, fitted, plan, step_seconds)
    summaries = {k: v.summary(step_seconds) for k, v in timings.items()}
    result = EmbodiedResult(table, mapping, summaries, out=folder)
    result.ranking = ranking(table)
    result.findings = findings(table, mapping, summaries, result.ranking, plan)
    if folder is not None:
        write_text(folder / "embodied.csv", table.to_csv(index=False))
        if figures:
            from ..plotting import embodied as figs

            result.figures = (figs.save(figs.curves(table), folder, "curves")
                              + figs.save(figs.differences(table), folder, "differences")
                              + figs.save(figs.timings(timings, step_seconds), folder, "timings"))
        write_text(folder / "report.md", report(result, plan, seed))
        write_text(folder / "embodied.json", _json(result, plan, seed))  # last: it marks the folder done
    return result


def _table(pts: Sequence[StudyPoint], emb, dis, fitted, plan: EmbodiedPlan, step_seconds: float) -> pd.DataFrame:
    rows = []
    for p, e, d, f in zip(pts, emb.itertuples(), dis.itertuples(), fitted.itertuples()):
        ne, nd = plan.trials, plan.discrete_trials
        lo, hi = newcombe_diff(e.successes, ne, d.successes, nd, alpha=LEVEL)
        flo, fhi = newcombe_diff(e.successes, ne, f.successes, nd, alpha=LEVEL)
        dt, dtlo, dthi = _welch(e.time_mean, e.time_std, e.successes, d.time_mean, d.time_std, d.successes)
        rows.append({
            "set": p.set, "rule": p.rule, "robots": p.robots, "varied": p.varied,
            "time_limit": e.time_limit, "ke_base": e.ke_base, "alpha": e.alpha,
            "embodied_successes": int(e.successes), "embodied_trials": ne, "embodied_rate": e.completion_rate,
            "embodied_low": e.ci_low, "embodied_high": e.ci_high, "embodied_time": e.time_mean,
            "embodied_time_s": e.time_mean * step_seconds,
            "discrete_successes": int(d.successes), "discrete_trials": nd, "discrete_rate": d.completion_rate,
            "discrete_low": d.ci_low, "discrete_high": d.ci_high, "discrete_time": d.time_mean,
            "difference": e.completion_rate - d.completion_rate, "difference_low": lo, "difference_high": hi,
            "time_difference": dt, "time_difference_low": dtlo, "time_difference_high": dthi,
            "fitted_rate": f.completion_rate, "fitted_low": f.ci_low, "fitted_high": f.ci_high,
            "fitted_time": f.time_mean, "fitted_difference": e.completion_rate - f.completion_rate,
            "fitted_difference_low": flo, "fitted_difference_high": fhi,
        })
    return pd.DataFrame(rows)


def _json(res: EmbodiedResult, plan: EmbodiedPlan, seed: int) -> str:
    physical = EmbodiedParams(state_units=(1.0,), rule="rvb", robots=1)
    data = {"format": "weaverbots-embodied", "version": 1, "plan": asdict(plan), "seed": seed,
            "sets": {k: list(u) for k, u in plan.sets}, "physical": physical.replace(**{
                k: v for k, v in plan.changes if k in physical.embodied_dict()}).embodied_dict(),
            "provenance": [asdict(src) for src in PROVENANCE], "step_seconds": physical.step_seconds,
            "mapping": res.mapping.to_dict(), "timings": res.timings, "ranking": res.ranking,
            "findings": res.findings, "points": res.points.to_dict(orient="records")}
    return json.dumps(_clean(data), indent=1)


def _clean(obj):
    """JSON-ready: NaN and infinities as null, tuples as lists, NumPy scalars as numbers."""
    if isinstance(obj, float) and (math.isnan(obj) or math.isinf(obj)):
        return None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item"):  # numpy scalars
        return _clean(obj.item())
    return obj
