"""What a tuning study optimises: measures of a candidate, from its points' rows.

A candidate (one parameter set) is evaluated at one or more points: one per
robot count, and per value of any parameter it is averaged over (e.g. several
fixed random orders). Each objective is a mean over those points, with a
standard error from their trials, so that candidates can be compared by a
stated test (:mod:`weaverbots.tuning.confirm`).

* ``rate``: completion rate, maximised. Pooled over the points (equal trials
  each, so the pooled rate is the mean rate), Wilson interval.
* ``time``: mean time consumption over successful trials, minimised. Undefined
  for a candidate with a point without success (the trial is recorded as
  failed and the sampler ignores it).
* ``restricted-time``: mean time with every failed trial counted at
  ``time_limit`` (the restricted mean of survival analysis, restricted at the
  time limit), minimised. Unlike ``time`` it counts failures against a
  candidate, so a fast but unreliable setting does not win.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from ..errors import ParameterError
from ..statistics import Z95, wilson_interval
from ..statistics import restricted_moments


@dataclass(frozen=True)
class Estimate:
    """An objective's value for one candidate, with what a test needs.

    Attributes
    ----------
    value : float
        The estimate (NaN where undefined).
    se : float
        Its standard error (NaN where undefined).
    low, high : float
        Its 95% interval.
    successes, trials : int
        Pooled over the candidate's points (for the rate's exact test).
    """

    value: float
    se: float
    low: float
    high: float
    successes: int
    trials: int


@dataclass(frozen=True)
class Objective:
    """One objective: its name, direction, label and estimator."""

    name: str
    direction: str  #: ``maximize`` or ``minimize``
    label: str
    estimate: Callable[[Sequence[Mapping[str, Any]]], Estimate]

    def better(self, a: float, b: float) -> bool:
        """Whether value ``a`` is strictly better than ``b``."""
        return a > b if self.direction == "maximize" else a < b

    def sign(self) -> float:
        """+1 to maximise, -1 to minimise (sorting key factor)."""
        return 1.0 if self.direction == "maximize" else -1.0


def _pooled(rows):
    s = sum(int(r["successes"]) for r in rows)
    n = sum(int(r["trials"]) for r in rows)
    return s, n


def _rate(rows) -> Estimate:
    s, n = _pooled(rows)
    p = s / n
    lo, hi = wilson_interval(s, n)
    return Estimate(p, math.sqrt(p * (1 - p) / n), lo, hi, s, n)


def _mean_of(parts, s, n) -> Estimate:
    """The mean over points of per-point (mean, variance of the mean) pairs."""
    if not parts or any(not math.isfinite(m) for m, _ in parts):
        return Estimate(math.nan, math.nan, math.nan, math.nan, s, n)
    k = len(parts)
    value = sum(m for m, _ in parts) / k
    var = sum(v for _, v in parts) / (k * k)
    se = math.sqrt(var) if math.isfinite(var) else math.nan
    half = Z95 * se if math.isfinite(se) else math.nan
    # a time is never negative: the normal interval of a mean of few, spread successes is cut at 0
    # (it printed 245.7 [-27.4, 518.8]); the standard error, which the tests read, is the normal one
    return Estimate(value, se, max(value - half, 0.0), value + half, s, n)


def _time(rows) -> Estimate:
    parts = []
    for r in rows:
        k = int(r["successes"])
        m, sd = float(r["time_mean"]), float(r["time_std"])
        parts.append((m if k > 0 else math.nan, sd * sd / k if k > 1 and math.isfinite(sd) else math.nan))
    return _mean_of(parts, *_pooled(rows))


def _restricted(rows) -> Estimate:
    parts = []
    for r in rows:
        mean, var = restricted_moments(r["successes"], r["trials"], float(r["time_mean"]),
                                       float(r["time_std"]), int(r["time_limit"]))
        parts.append((mean, var / int(r["trials"])))
    return _mean_of(parts, *_pooled(rows))


OBJECTIVES: dict[str, Objective] = {
    "rate": Objective("rate", "maximize", "completion rate", _rate),
    "time": Objective("time", "minimize", "mean time over successes (steps)", _time),
    "restricted-time": Objective("restricted-time", "minimize",
                                 "mean time, failures at time_limit (steps)", _restricted),
}


def parse_objectives(names: Sequence[str] | str) -> tuple[Objective, ...]:
    """Objectives by name (``rate``, ``time``, ``restricted-time``); several make a Pareto study.

    Parameters
    ----------
    names : str or sequence of str
        Objective names, each possibly a comma-separated list.
    """
    items = [names] if isinstance(names, str) else list(names)
    out: list[Objective] = []
    for item in items:
        for name in str(item).split(","):
            name = name.strip()
            if name not in OBJECTIVES:
                raise ParameterError("objective", name, f"allowed: {', '.join(OBJECTIVES)}")
            if any(o.name == name for o in out):
                raise ParameterError("objective", name, "named twice; allowed: each objective once")
            out.append(OBJECTIVES[name])
    if not out:
        raise ParameterError("objective", items, f"allowed: one or more of {', '.join(OBJECTIVES)}")
    return tuple(out)
