"""The parametric bootstrap of the robots a curve needs, computed exactly.

Several claims are about where a completion-rate curve levels off: the
fewest robots from which a rule reaches its highest rate ("reaches the
maximum with fewer robots"), or where a KeBase curve peaks. Their
uncertainty comes from a parametric bootstrap: every point's successes
redrawn from its binomial, ``Binomial(trials, successes / trials)``, the
curves independently of each other.

Such a bootstrap is usually sampled, and its probabilities then carry a
Monte Carlo error (about 0.012 at 400 draws, near a probability of 0.95).
Here its distribution is *computed*, not sampled: the statistics involved
(the first point within ``tol`` of a curve's maximum, the point of the
maximum) are functions of the points' maxima and of which points cross a
threshold, and the probability of each outcome is a sum over the possible
values ``v`` of the maximum of products of the points' binomial CDFs at
``v`` and at ``v - tol``. The answer is the limit of infinitely many draws:
no Monte Carlo error (values of the maximum rarer than
:data:`NEGLIGIBLE` are left out: the probabilities move by less than
1e-9), for well under a millisecond per comparison
(``tests/test_claims.py`` checks it against a sampled bootstrap of 20,000
draws, within their Monte Carlo error).

Every rate is compared with the others with a slack of :data:`EPS` (far
below the 1 / trials between two possible rates), so that ``0.99 - 0.05``
and ``0.94`` count as equal, as they are.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .stats import ALPHA

#: Slack of every comparison of rates (see the module docstring).
EPS = 1e-9


def plateau(rates, robots, tol: float) -> np.ndarray:
    """Robots needed to reach the highest rate: the fewest robots whose rate is
    within ``tol`` of the curve's best (not below it by more than sampling error).

    What comes after does not matter: a curve that rises and then falls
    (crowding) reaches its highest rate where it first comes within ``tol`` of
    it, not at the last count measured. ``rates`` has the robot counts (in
    ascending order) on its last axis (any leading axes are other curves);
    returns one robot count per curve."""
    rates = np.atleast_2d(np.asarray(rates, float))
    ok = rates >= rates.max(axis=-1, keepdims=True) - tol - EPS
    return np.asarray(robots)[np.argmax(ok, axis=-1)]


#: Values the maximum of a curve takes with a smaller probability than this are
#: left out of the sums (the answer moves by less than 1e-9).
NEGLIGIBLE = 1e-12


class Law:
    """The bootstrap law of one curve: each point's rate ``Y_j = X_j / n_j``
    with ``X_j ~ Binomial(n_j, k_j / n_j)``, independent.

    ``le(v)`` and ``lt(v)`` are ``P(Y_j <= v)`` and ``P(Y_j < v)`` for every
    value of ``v`` (rows) and point ``j`` (columns), read from each point's
    CDF, tabulated once; ``low`` is a rate the curve's maximum stays above but
    with probability :data:`NEGLIGIBLE`."""

    def __init__(self, successes, trials):
        k = np.asarray(successes, float)
        n = np.asarray(trials, float).astype(np.int64)
        self.k, self.n, self.size = k, n, k.size
        top = int(n.max()) if k.size else 0
        lf = _log_factorials(top)
        c = np.arange(top + 1)[None, :]
        nn = n[:, None]
        p = (k / np.maximum(n, 1))[:, None]
        inside = c <= nn
        with np.errstate(divide="ignore", invalid="ignore"):
            logpmf = (lf[nn] - lf[c] - lf[np.where(inside, nn - c, 0)]
                      + c * np.log(p) + (nn - c) * np.log1p(-p))
        pmf = np.where(inside, np.exp(np.nan_to_num(logpmf, nan=-np.inf)), 0.0)
        # rates of 0 and 1: all the mass at one count (0 * log 0 is NaN above)
        pmf[(p[:, 0] <= 0.0)] = c[0] == 0
        ones = p[:, 0] >= 1.0
        pmf[ones] = c[0] == nn[ones]
        cdf = np.cumsum(pmf, axis=1)
        cdf /= cdf[np.arange(k.size), n][:, None]  # exactly 1 at X = n (rounding of the sum)
        cdf[~inside] = 1.0
        # a column of zeros in front: index -1 + 1 = 0 reads P(X <= -1) = 0
        self._cdf = np.concatenate([np.zeros((k.size, 1)), cdf], axis=1)
        self._top = top
        # the maximum is at least every point's rate: below the largest of their lower tails only negligibly
        first = np.argmax(cdf > NEGLIGIBLE, axis=1) if k.size else np.zeros(0, int)
        self.low = float((first / np.maximum(n, 1)).max()) if k.size else 0.0

    def _at(self, counts) -> np.ndarray:
        """``P(X_j <= counts[., j])`` (counts below 0 give 0, above n_j give 1)."""
        idx = np.clip(counts, -1, self._top).astype(np.int64) + 1
        return np.take_along_axis(self._cdf.T, idx, axis=0)

    def le(self, v) -> np.ndarray:
        return self._at(np.floor((np.asarray(v, float)[:, None] + EPS) * self.n[None, :]))

    def lt(self, v) -> np.ndarray:
        return self._at(np.ceil((np.asarray(v, float)[:, None] - EPS) * self.n[None, :]) - 1)

    def values(self) -> np.ndarray:
        """Every rate a point of this curve can take that its maximum takes but negligibly rarely."""
        if not self.size:
            return np.zeros(0)
        ns = np.unique(self.n)
        v = np.arange(ns[0] + 1) / ns[0] if ns.size == 1 else np.unique(np.concatenate([np.arange(m + 1) / m for m in ns]))
        return v[v >= self.low - EPS]


@lru_cache(maxsize=8)
def _log_factorials(top: int) -> np.ndarray:
    """``log(m!)`` for ``m = 0 .. top`` (a study has one trial count: one table)."""
    return np.concatenate([[0.0], np.cumsum(np.log(np.arange(1, top + 1, dtype=float)))])


def _excl_cumprod(x: np.ndarray) -> np.ndarray:
    """Product over the columns before each column (1 for the first)."""
    out = np.ones_like(x)
    out[:, 1:] = np.cumprod(x[:, :-1], axis=1)
    return out


def _excl_revcumprod(x: np.ndarray) -> np.ndarray:
    """Product over the columns after each column (1 for the last)."""
    return _excl_cumprod(x[:, ::-1])[:, ::-1]


def _first_reach(law: Law, v: np.ndarray, tol: float, tops: tuple) -> dict:
    """``P(R = j and the maximum M is ...)`` for each value ``v`` (rows) and point
    ``j`` (columns), where ``R`` is the first point with ``Y_j >= v - tol``,
    for each of ``tops``:

    * ``"eq"``: ``M = v``;  ``"ge"``: ``M >= v``;  ``"gt"``: ``M > v``.

    The points before ``j`` are below the threshold; ``j`` is at or above it;
    the condition on ``M`` falls on ``j`` and the points after it."""
    below = law.lt(v - tol)                       # P(Y_i < v - tol)
    before = _excl_cumprod(below)
    at_or_above = 1.0 - below                     # P(Y_j >= v - tol)
    le, lt = law.le(v), law.lt(v)
    band_le = np.maximum(le - below, 0.0) * _excl_revcumprod(le)   # v - tol <= Y_j <= v, the rest <= v
    band_lt = np.maximum(lt - below, 0.0) * _excl_revcumprod(lt)   # v - tol <= Y_j < v, the rest < v
    tail = {"eq": band_le - band_lt,               # all <= v, not all < v
            "ge": at_or_above - band_lt,           # not all < v
            "gt": at_or_above - band_le}           # not all <= v
    return {t: before * np.maximum(tail[t], 0.0) for t in tops}


def plateau_law(law: Law, tol: float) -> np.ndarray:
    """The bootstrap distribution of :func:`plateau`: ``P(R = j)`` for every point ``j``."""
    if not law.size:
        return np.zeros(0)
    return _first_reach(law, law.values(), tol, ("eq",))["eq"].sum(axis=0)


def common_level_law(la: Law, lb: Law, tol: float) -> np.ndarray:
    """The joint bootstrap distribution of the robots two curves need to reach a
    level both reach: the smaller of their two maxima, within ``tol``.

    Returns the matrix ``P(R_a = i, R_b = j)``: ``R_a`` is the first point of
    ``a`` whose rate is at least ``min(M_a, M_b) - tol``, and so ``R_b``. The
    level is that of each draw (the two curves' maxima in it), so the
    comparison is draw by draw."""
    va, vb = la.values(), lb.values()
    if la.n.min() == la.n.max() == lb.n.min() == lb.n.max():  # one grid of rates: the longer tail has both
        v = va if va.size >= vb.size else vb
    else:
        v = np.union1d(va, vb)
    a, b = _first_reach(la, v, tol, ("eq", "gt")), _first_reach(lb, v, tol, ("eq", "ge"))
    # M_a = v <= M_b (level v), or M_b = v < M_a (level v)
    return a["eq"].T @ b["ge"] + a["gt"].T @ b["eq"]


def argmax_law(law: Law) -> np.ndarray:
    """The bootstrap distribution of the curve's best point (the first of equal
    best rates, as ``numpy.argmax``): ``P(best = j)`` for every point ``j``."""
    if not law.size:
        return np.zeros(0)
    v = law.values()
    le, lt = law.le(v), law.lt(v)
    return (_excl_cumprod(lt) * (le - lt) * _excl_revcumprod(le)).sum(axis=0)


def interval(probs, values) -> tuple:
    """95% percentile interval of a discrete distribution (``probs`` over ``values``,
    ascending): the smallest values whose CDF reaches ``ALPHA / 2`` and ``1 - ALPHA / 2``,
    as ``numpy.percentile(..., method="lower")`` gives on a sample."""
    values = np.asarray(values)
    order = np.argsort(values, kind="stable")
    cdf = np.cumsum(np.asarray(probs, float)[order])
    cdf /= cdf[-1]
    lo = values[order][np.searchsorted(cdf, ALPHA / 2 - EPS)]
    hi = values[order][min(np.searchsorted(cdf, 1 - ALPHA / 2 - EPS), len(values) - 1)]
    return lo.item(), hi.item()
