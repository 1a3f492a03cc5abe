"""Per-point measures over a point's trials (MODEL.md section 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .model import TrialBatch
from .statistics import wilson_interval


@dataclass(frozen=True)
class PointMeasures:
    """What a point's trials tell (MODEL.md section 6, plus the median).

    Time statistics are over successful trials only; ``time_std`` is the sample
    standard deviation (``ddof=1``), NaN with fewer than two successes.
    ``finish_counts`` maps an object index (as laid out) to how many trials
    finished there; ``finish_unit_counts`` maps a state unit to the same, which
    stays meaningful when the layout is shuffled.

    Attributes
    ----------
    trials, successes : int
        Trials run and trials that succeeded.
    completion_rate : float
        ``successes / trials``.
    ci_low, ci_high : float
        Its 95% Wilson interval (:func:`~weaverbots.statistics.wilson_interval`).
    time_mean, time_std, time_median : float
        Time consumption over the successful trials (steps).
    finish_counts : dict of int to int
        Trials finished at each object index, as laid out.
    finish_unit_counts : dict of float to int
        Trials finished at an object of each state unit.
    """

    trials: int
    successes: int
    completion_rate: float
    ci_low: float
    ci_high: float
    time_mean: float
    time_std: float
    time_median: float
    finish_counts: dict = field(default_factory=dict)
    finish_unit_counts: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The measures as JSON-ready values (NaN as None, keys as text)."""
        return {
            "trials": self.trials,
            "successes": self.successes,
            "completion_rate": self.completion_rate,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "time_mean": _none_if_nan(self.time_mean),
            "time_std": _none_if_nan(self.time_std),
            "time_median": _none_if_nan(self.time_median),
            "finish_counts": {str(k): v for k, v in self.finish_counts.items()},
            "finish_unit_counts": {_unit_key(k): v for k, v in self.finish_unit_counts.items()},
        }


def _unit_key(u: float) -> str:
    return str(int(u)) if float(u).is_integer() else repr(float(u))


def _none_if_nan(x: float):
    return None if isinstance(x, float) and math.isnan(x) else x


def summarise(batch: TrialBatch) -> PointMeasures:
    """The measures of a point from its trials' outcomes.

    A sweep calls this once per point, so it avoids ``np.unique`` where a
    ``bincount`` or a single comparison does (its plain twin in
    ``tests/test_measures.py`` is held to the same answers).

    Parameters
    ----------
    batch : TrialBatch
        The outcomes of the point's trials.
    """
    n = len(batch)
    ok = batch.success
    times = batch.time[ok]
    k = int(times.size)
    lo, hi = wilson_interval(k, n)
    mean = std = median = math.nan
    finish_counts: dict = {}
    unit_counts: dict = {}
    if k:
        mean = float(times.mean())
        if k >= 2:
            std = float(times.std(ddof=1))
        t = np.sort(times)
        half = k // 2
        median = float(t[half]) if k % 2 else (float(t[half - 1]) + float(t[half])) / 2.0
        counts = np.bincount(batch.finished_at[ok])
        nz = counts.nonzero()[0]
        finish_counts = dict(zip(nz.tolist(), counts[nz].tolist()))
        units = batch.finished_unit[ok]
        if (units == units[0]).all():  # the usual case: one best unit
            unit_counts = {float(units[0]): k}
        else:
            vals, cnt = np.unique(units, return_counts=True)
            unit_counts = dict(zip(vals.tolist(), cnt.tolist()))
    return PointMeasures(
        trials=n,
        successes=k,
        completion_rate=k / n if n else math.nan,
        ci_low=lo,
        ci_high=hi,
        time_mean=mean,
        time_std=std,
        time_median=median,
        finish_counts=finish_counts,
        finish_unit_counts=unit_counts,
    )
