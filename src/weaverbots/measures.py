"""Per-point measures over a point's trials (MODEL.md section 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .model import TrialBatch

#: z for a two-sided 95% interval.
Z95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927).

    Unlike the normal approximation it stays inside [0, 1] and is honest at
    rates of 0 and 1, which the paper's curves reach.
    """
    if trials <= 0:
        return (math.nan, math.nan)
    p = successes / trials
    z2 = z * z
    denom = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass(frozen=True)
class PointMeasures:
    """What a point's trials tell (MODEL.md section 6, plus the median).

    Time statistics are over successful trials only; ``time_std`` is the sample
    standard deviation (``ddof=1``), NaN with fewer than two successes.
    ``finish_counts`` maps an object index (as laid out) to how many trials
    finished there; ``finish_unit_counts`` maps a state unit to the same, which
    stays meaningful when the layout is shuffled.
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
    """The measures of a point from its trials' outcomes."""
    n = len(batch)
    ok = batch.success
    k = int(ok.sum())
    times = batch.time[ok].astype(np.float64)
    lo, hi = wilson_interval(k, n)
    idx, cnt = np.unique(batch.finished_at[ok], return_counts=True)
    uidx, ucnt = np.unique(batch.finished_unit[ok], return_counts=True)
    return PointMeasures(
        trials=n,
        successes=k,
        completion_rate=k / n if n else math.nan,
        ci_low=lo,
        ci_high=hi,
        time_mean=float(times.mean()) if k else math.nan,
        time_std=float(times.std(ddof=1)) if k >= 2 else math.nan,
        time_median=float(np.median(times)) if k else math.nan,
        finish_counts={int(i): int(c) for i, c in zip(idx, cnt)},
        finish_unit_counts={float(u): int(c) for u, c in zip(uidx, ucnt)},
    )
