"""The study's numbers: completion-rate curves, breaking points, and the comparisons the report states.

Every curve pools a rule's trials over the study's environments (scenarios,
robot counts, layouts), which every level runs alike: the rate at a level is
successes over trials there, with a Wilson interval
(:func:`weaverbots.statistics.wilson_interval`). Treating the pooled trials
as one binomial sample overstates their variance (the environments are a
fixed, stratified design), so the intervals and tests are conservative.

The **breaking point** of a rule under an imperfection is the first level, in
the order from ideal to worst, at which the rate is significantly at least
:data:`~.plan.MARGIN` below its level-0 rate: the one-sided score test of
``p0 - p > MARGIN`` (:func:`weaverbots.reproduce.stats.p_larger`), its
p-values over the imperfection's levels Holm-corrected
(:func:`weaverbots.reproduce.stats.holm`) at :data:`~.plan.LEVEL`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import statistics as _stats
from ..reproduce.stats import holm, p_larger
from .plan import LEVEL, MARGIN, Degradation

NOT_REACHED = "not reached"


@dataclass
class Curve:
    """One rule's completion rate over one imperfection's levels."""

    successes: np.ndarray
    trials: np.ndarray
    rates: np.ndarray
    low: np.ndarray
    high: np.ndarray
    p_adjusted: np.ndarray  #: Holm-adjusted p-values of levels 1.. (NaN at level 0)
    breaking: int | None  #: index of the breaking level, None if not reached

    def breaking_point(self, levels):
        return NOT_REACHED if self.breaking is None else levels[self.breaking]

    @property
    def mean_drop(self) -> float:
        """The level-0 rate minus the mean rate over the other levels."""
        return float(self.rates[0] - self.rates[1:].mean()) if self.rates.size > 1 else 0.0


def curve(successes, trials) -> Curve:
    """The curve of pooled ``successes`` / ``trials`` per level (level 0 first), with its breaking point."""
    k = np.asarray(successes, dtype=np.int64)
    n = np.asarray(trials, dtype=np.int64)
    rates = k / n
    bounds = np.array([_stats.wilson_interval(int(a), int(b)) for a, b in zip(k, n)])
    p = p_larger(np.full(k.size - 1, k[0]), np.full(k.size - 1, n[0]), k[1:], n[1:], margin=MARGIN)
    adjusted = np.concatenate([[np.nan], holm(p)])
    hits = np.flatnonzero(adjusted[1:] < LEVEL)
    return Curve(k, n, rates, bounds[:, 0], bounds[:, 1], adjusted, int(hits[0]) + 1 if hits.size else None)


def curves(rows: pd.DataFrame, degradation: Degradation, rules, layout: str | None = None) -> dict[str, Curve]:
    """Each rule's curve under ``degradation`` from the study's per-environment rows.

    ``layout`` keeps the environments of one layout only (``leaf``: the paper's reading).
    """
    part = rows[rows["degradation"] == degradation.name]
    if layout is not None:
        part = part[part["layout"] == layout]
    out = {}
    for rule in rules:
        mine = part[part["rule"] == rule].groupby("level_index")[["successes", "trials"]].sum()
        mine = mine.reindex(range(len(degradation.levels)))
        out[rule] = curve(mine["successes"].to_numpy(), mine["trials"].to_numpy())
    return out


def rank_graceful(found: dict[str, Curve]) -> list[str]:
    """Rules from the most graceful: latest breaking point first ("not reached" latest), then smallest mean drop.

    Only rules whose ideal rate is at least :data:`~.plan.MARGIN` are ranked:
    a rule that cannot lose ``MARGIN`` cannot break, which says nothing of how it degrades.
    """
    def key(rule):
        c = found[rule]
        return (-(c.breaking if c.breaking is not None else c.rates.size), c.mean_drop)

    return sorted((r for r in found if found[r].rates[0] >= MARGIN), key=key)


@dataclass
class Advantage:
    """rvb's completion rate minus exploring's at one level: the difference, its 95% interval, its one-sided p."""

    level: object
    diff: float
    low: float
    high: float
    p: float

    @property
    def verdict(self) -> str:
        if self.low > 0:
            return "holds"
        if self.high < 0:
            return "reversed"
        return "not shown"


def advantage(a: Curve, b: Curve, index: int, level) -> Advantage:
    """``a``'s rate minus ``b``'s at level ``index``: Newcombe's interval, the score test of ``> 0``."""
    k1, n1, k2, n2 = (int(x[index]) for x in (a.successes, a.trials, b.successes, b.trials))
    low, high = _stats.newcombe_diff(k1, n1, k2, n2)
    p = float(p_larger(k1, n1, k2, n2)[0])
    return Advantage(level, k1 / n1 - k2 / n2, low, high, p)
