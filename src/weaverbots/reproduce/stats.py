"""The statistics behind the verdicts: differences of proportions, restricted
mean time, robots needed to reach the highest rate, family-wise correction.

Everything works on the per-point summaries a sweep stores (``successes``,
``trials``, ``time_mean`` and ``time_std`` over successes): the study never
needs per-trial data. Intervals and tests come from statsmodels and SciPy.

The restricted mean time (RMST, failures counted at ``time_limit``), the
Wilson interval and the Newcombe interval of a difference have their one home
in :mod:`weaverbots.statistics`; this module uses them. Two RMSTs are compared
with a z test (``n = 500``: the normal approximation of a mean is sound). A rule
that fails more often cannot look faster: each failure costs the whole
``time_limit``.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from .. import statistics as _stats

#: Level of every interval and test (95% intervals, one-sided tests at 5%).
ALPHA = _stats.ALPHA
Z = NormalDist().inv_cdf(1 - ALPHA / 2)
#: Parametric bootstrap draws for "robots needed" (seeded: the same numbers every
#: run; each curve draws from its own stream, :func:`curve_seed`).
BOOTSTRAP_DRAWS = 400
BOOTSTRAP_SEED = 20110


def diff_ci(k1, n1, k2, n2):
    """95% interval of ``p1 - p2``: Newcombe's hybrid score interval
    (:func:`weaverbots.statistics.newcombe_diff`).

    Returns ``(diff, low, high)`` as arrays."""
    k1, n1, k2, n2 = (np.asarray(x, float) for x in (k1, n1, k2, n2))
    low, high = _stats.newcombe_diff(k1, n1, k2, n2, alpha=ALPHA)
    return k1 / n1 - k2 / n2, np.asarray(low, float), np.asarray(high, float)


def p_larger(k1, n1, k2, n2):
    """One-sided p-value of ``p1 > p2``: the score test of statsmodels
    ``test_proportions_2indep(method="score", alternative="larger")``.

    Where both rates are 0 (or both 1) there is nothing to test: p = 1."""
    from statsmodels.stats.proportion import test_proportions_2indep

    k1, n1, k2, n2 = (np.atleast_1d(np.asarray(x, float)) for x in (k1, n1, k2, n2))
    with np.errstate(all="ignore"):
        p = test_proportions_2indep(k1, n1, k2, n2, method="score", alternative="larger").pvalue
    p = np.nan_to_num(np.atleast_1d(np.asarray(p, float)), nan=1.0)
    same = (k1 / n1 == k2 / n2)
    p[same] = np.maximum(p[same], 0.5)  # equal rates are never evidence either way
    return p


def holm(pvalues) -> np.ndarray:
    """Holm-adjusted p-values: the same numbers as statsmodels
    ``multipletests(method="holm")`` (a test checks it), computed here because
    ``multipletests`` runs ``gc.collect()`` on every call (about 0.1 s each,
    and the study makes thousands of calls).

    Sorted ascending, the ``i``-th p-value (0-based) of ``m`` is multiplied by
    ``m - i``; the running maximum keeps the adjusted values monotone."""
    p = np.asarray(pvalues, float)
    m = p.size
    if m == 0:
        return p
    order = np.argsort(p, kind="stable")
    adj = np.minimum(1.0, np.maximum.accumulate(p[order] * (m - np.arange(m))))
    out = np.empty(m)
    out[order] = adj
    return out


def rmst(successes, trials, time_mean, time_std, time_limit):
    """Restricted mean time with failures at ``time_limit`` and its standard error
    (:func:`weaverbots.statistics.restricted_mean`). Arrays in, arrays out.

    With a single trial there is no sample variance: the standard error is 0
    there, as :func:`p_mean_smaller` has always been given."""
    mean, se = _stats.restricted_mean(*(np.atleast_1d(np.asarray(x, float))
                                        for x in (successes, trials, time_mean, time_std, time_limit)))
    return mean, np.nan_to_num(se, nan=0.0)


def p_mean_smaller(m1, se1, m2, se2):
    """One-sided z-test p-value of ``mean1 < mean2`` from independent estimates."""
    from scipy.special import ndtr  # the normal CDF as a ufunc (scipy.stats' is slower per call)

    m1, se1, m2, se2 = (np.atleast_1d(np.asarray(x, float)) for x in (m1, se1, m2, se2))
    se = np.sqrt(se1 ** 2 + se2 ** 2)
    with np.errstate(all="ignore"):
        z = (m1 - m2) / se
    p = ndtr(z)
    return np.where(se > 0, p, np.where(m1 < m2, 0.0, 1.0))


def p_welch_smaller(m1, s1, k1, m2, s2, k2):
    """One-sided Welch t-test p-value of ``mean1 < mean2`` over successes only
    (SciPy ``ttest_ind_from_stats``): the paper's own time measure."""
    from scipy import stats as _st

    m1, s1, k1, m2, s2, k2 = (np.atleast_1d(np.asarray(x, float)) for x in (m1, s1, k1, m2, s2, k2))
    ok = (k1 > 1) & (k2 > 1) & (s1 + s2 > 0)
    p = np.ones_like(m1)
    if ok.any():
        p[ok] = _st.ttest_ind_from_stats(m1[ok], s1[ok], k1[ok], m2[ok], s2[ok], k2[ok],
                                         equal_var=False, alternative="less").pvalue
    return p


def p_var_smaller(s1, k1, s2, k2):
    """One-sided F-test p-value of ``sd1 < sd2`` over successes (SciPy ``f``).

    Assumes roughly normal success times: a caveat the report states."""
    from scipy import stats as _st

    s1, k1, s2, k2 = (np.atleast_1d(np.asarray(x, float)) for x in (s1, k1, s2, k2))
    ok = (k1 > 1) & (k2 > 1) & (s2 > 0)
    p = np.ones_like(s1)
    f = np.where(ok, s1 ** 2 / np.where(s2 > 0, s2, 1.0) ** 2, 1.0)
    p[ok] = _st.f.cdf(f[ok], k1[ok] - 1, k2[ok] - 1)
    return p


def plateau(rates: np.ndarray, robots: np.ndarray, tol: float) -> np.ndarray:
    """Robots needed to reach the highest rate: the fewest robots whose rate is
    within ``tol`` of the curve's best (not below it by more than sampling error).

    What comes after does not matter: a curve that rises and then falls
    (crowding) reaches its highest rate where it first comes within ``tol`` of
    it, not at the last count measured. ``rates`` has the robot counts (in
    ascending order) on its last axis (any leading axes are bootstrap draws);
    returns one robot count per curve."""
    rates = np.atleast_2d(rates)
    ok = rates >= rates.max(axis=-1, keepdims=True) - tol
    return np.asarray(robots)[np.argmax(ok, axis=-1)]


def curve_seed(*names: str) -> np.random.SeedSequence:
    """The bootstrap seed of one curve: :data:`BOOTSTRAP_SEED` with a stable
    digest (SHA-256, not Python's salted ``hash``) of the curve's names, e.g.
    ``curve_seed("s1", "rvb")``.

    Each curve has its own stream, so two curves' draws are independent, as the
    curves are: comparing them draw by draw (``p_fewer``) is then a comparison
    of two independent bootstraps, not one under a shared coupling of their
    binomial draws. The same names give the same numbers every run."""
    import hashlib

    digest = hashlib.sha256("\x00".join(names).encode()).digest()
    return np.random.SeedSequence([BOOTSTRAP_SEED, int.from_bytes(digest[:8], "little")])


def robots_needed(successes, trials, robots, tol: float, draws: int = BOOTSTRAP_DRAWS,
                  seed=BOOTSTRAP_SEED):
    """Robots needed to reach the highest rate, with a parametric bootstrap.

    The estimate is :func:`plateau` of the measured rates; its uncertainty
    comes from redrawing every point's successes from its binomial
    (``numpy.random.default_rng(seed)``, so the same inputs give the same
    interval; give each curve its own :func:`curve_seed`). Returns
    ``(estimate, low, high, samples)``: a 95% percentile interval and the
    ``draws`` bootstrap estimates."""
    k = np.asarray(successes, float)
    n = np.asarray(trials, float)
    robots = np.asarray(robots)
    est = int(plateau(k / n, robots, tol)[0])
    rng = np.random.default_rng(seed)
    sim = rng.binomial(n.astype(np.int64), k / n, size=(draws, k.size)) / n
    samples = plateau(sim, robots, tol)
    lo, hi = np.percentile(samples, [100 * ALPHA / 2, 100 * (1 - ALPHA / 2)], method="lower")
    return est, int(lo), int(hi), samples


def near_best(successes, trials) -> np.ndarray:
    """Which points are not significantly worse than the best of their curve.

    Each point is tested against the best one (one-sided score test), Holm
    across the curve's points: the "optimal range" with its uncertainty."""
    k = np.asarray(successes, float)
    n = np.asarray(trials, float)
    if k.size == 0:
        return np.zeros(0, bool)
    i = int(np.argmax(k / n))
    p = p_larger(np.full(k.size, k[i]), np.full(k.size, n[i]), k, n)
    others = np.arange(k.size) != i
    keep = np.ones(k.size, bool)
    if others.any():
        keep[others] = holm(p[others]) >= ALPHA
    return keep


def missing(x) -> bool:
    """No number: ``None`` (how :func:`claims._r` stores NaN) or NaN."""
    return x is None or (isinstance(x, (float, np.floating)) and math.isnan(x))


def fmt(x, spec: str = "") -> str:
    """``format(x, spec)``, or ``n/a`` where there is no number (:func:`missing`),
    e.g. a mean over successes where there were none."""
    return "n/a" if missing(x) else format(x, spec)


def fmt_ci(d, lo, hi, digits: int = 2) -> str:
    """``+0.12 [+0.08, +0.16]``; ``n/a`` when any of the three is missing."""
    if any(missing(x) for x in (d, lo, hi)):
        return "n/a"
    return f"{d:+.{digits}f} [{lo:+.{digits}f}, {hi:+.{digits}f}]"
