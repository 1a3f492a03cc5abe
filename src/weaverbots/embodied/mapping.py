"""The fitted mapping: the discrete model's durations and room that best reproduce the embodied world.

The discrete model gives each state a fixed number of steps and each object a
fixed room; the embodied world lets them emerge. The mapping asks which
``s_time``, ``f_time``, ``b_time`` and ``capacity`` make the discrete
model's completion rates closest to the embodied ones, over every point of a
study (sets, rules, robots), with every other parameter as the points have it
(``w_time``, ``time_limit``, ``release_interval`` in steps of
``step_seconds``).

Candidates come from the measured trip times (:mod:`.timings`), in steps:
``s_time`` the scan's median, ``f_time`` and ``b_time`` the median trip out
(to a grip or turned back) and back, each rounded and one step either side,
and ``capacity`` the leaf's smallest room and one more. The score of a
candidate is the binomial log-likelihood of the embodied successes under its
discrete rates (each from its own sweep point; a rate of 0 or 1 is taken as
half a trial from it, so one point cannot rule a candidate out); the best
score is the fitted mapping.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..params import Params

#: The parameters the mapping fits.
FITTED = ("s_time", "f_time", "b_time", "capacity")


@dataclass(frozen=True)
class Mapping:
    """The fitted discrete parameters and how well each candidate did."""

    best: dict
    measured: dict  #: the medians the candidates came from, in steps
    scores: list = field(default_factory=list)  #: (candidate, log-likelihood), best first
    default_score: float = math.nan  #: the log-likelihood of the model's own defaults

    def to_dict(self) -> dict:
        return {"best": self.best, "measured": self.measured, "default_score": self.default_score,
                "candidates": [{"params": c, "log_likelihood": s} for c, s in self.scores]}


def candidates(summary: dict, slots: Sequence[int], n0: int) -> tuple[list[dict], dict]:
    """Candidate ``(s_time, f_time, b_time, capacity)`` around the measured medians (see the module docstring)."""
    med = {"s_time": summary["scan"]["median_steps"], "f_time": summary["out_all"]["median_steps"],
           "b_time": summary["back"]["median_steps"]}
    if any(v is None for v in med.values()):
        raise ValueError("no trips measured: the mapping needs trials in which robots travel")
    s = [max(1, round(med["s_time"]))]
    f = sorted({max(1, round(med["f_time"]) + k) for k in (-1, 0, 1)})
    b = sorted({max(1, round(med["b_time"]) + k) for k in (-1, 0, 1)})
    room = max(min(slots), n0)
    caps = [room, room + 1]
    out = [dict(zip(FITTED, c)) for c in itertools.product(s, f, b, caps)]
    return out, {**med, "capacity": min(slots)}


def log_likelihood(successes, trials, rates) -> float:
    """Binomial log-likelihood of ``successes`` of ``trials`` under ``rates`` (0 and 1 moved half a trial in)."""
    k, n, p = (np.asarray(x, float) for x in (successes, trials, rates))
    p = np.clip(p, 0.5 / n, 1.0 - 0.5 / n)
    return float(np.sum(k * np.log(p) + (n - k) * np.log1p(-p)))


def apply(params: Params, mapping: dict) -> Params:
    """A model point with the mapping's durations and room."""
    return params.replace(**mapping)


def fit(embodied: Sequence[tuple[int, int]], model_points: Sequence[Params], summary: dict,
        slots: Sequence[int], run_rates) -> Mapping:
    """Fit the mapping.

    Parameters
    ----------
    embodied : sequence of (successes, trials)
        The embodied points' outcomes.
    model_points : sequence of Params
        Their discrete twins (at the model's defaults), in the same order.
    summary : dict
        :meth:`.timings.Timings.summary` of the study's timing trials.
    slots : sequence of int
        The leaf's room per sector.
    run_rates : callable
        ``run_rates(list of Params) -> list of completion rates`` (a sweep).
    """
    cands, measured = candidates(summary, slots, min(p.n0 for p in model_points))
    k = [e[0] for e in embodied]
    n = [e[1] for e in embodied]
    defaults = {name: getattr(model_points[0], name) for name in FITTED}
    grid = cands + ([defaults] if defaults not in cands else [])
    points = [apply(p, c) for c in grid for p in model_points]
    rates = run_rates(points)
    m = len(model_points)
    scored = [(c, log_likelihood(k, n, rates[i * m:(i + 1) * m])) for i, c in enumerate(grid)]
    default_score = next(s for c, s in scored if c == defaults)
    ranked = sorted(((c, s) for c, s in scored if c in cands), key=lambda cs: -cs[1])
    return Mapping(dict(ranked[0][0]), measured, ranked, default_score)
