"""The statistics behind the verdicts: differences of proportions, restricted
mean time, means over successes, family-wise and false-discovery corrections.

Everything works on the per-point summaries a sweep stores (``successes``,
``trials``, ``time_mean`` and ``time_std`` over successes): the study never
needs per-trial data. Intervals and tests come from statsmodels and SciPy.

The restricted mean time (RMST, failures counted at ``time_limit``), the
Wilson interval and the Newcombe interval of a difference have their one home
in :mod:`weaverbots.statistics`; this module uses them. Two RMSTs are compared
with a z test (``n = 500``: the normal approximation of a mean is sound). A rule
that fails more often cannot look faster: each failure costs the whole
``time_limit``.

The robots needed to reach a rate, and their bootstrap, are in :mod:`.bootstrap`.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from .. import statistics as _stats

#: Level of every interval and test (95% intervals, one-sided tests at 5%).
ALPHA = _stats.ALPHA
Z = NormalDist().inv_cdf(1 - ALPHA / 2)


def diff_ci(k1, n1, k2, n2):
    """95% interval of ``p1 - p2``: Newcombe's hybrid score interval
    (:func:`weaverbots.statistics.newcombe_diff`).

    Returns ``(diff, low, high)`` as arrays."""
    k1, n1, k2, n2 = (np.asarray(x, float) for x in (k1, n1, k2, n2))
    low, high = _stats.newcombe_diff(k1, n1, k2, n2, alpha=ALPHA)
    return k1 / n1 - k2 / n2, np.asarray(low, float), np.asarray(high, float)


def p_larger(k1, n1, k2, n2, margin: float = 0.0):
    """One-sided p-value of ``p1 - p2 > margin``: the score test of statsmodels
    ``test_proportions_2indep(method="score", alternative="larger", value=margin)``.

    At ``margin = 0`` (nearly every call) the test's pooled form is computed
    here, the same numbers as statsmodels (a test checks it to 1e-12) without
    its per-call overhead, which the thousands of calls of a study would pay.
    Where both rates are 0 (or both 1) there is nothing to test: p = 1."""
    from scipy.special import ndtr

    k1, n1, k2, n2 = (np.atleast_1d(np.asarray(x, float)) for x in (k1, n1, k2, n2))
    if margin:
        from statsmodels.stats.proportion import test_proportions_2indep

        with np.errstate(all="ignore"):
            p = test_proportions_2indep(k1, n1, k2, n2, value=margin, method="score", alternative="larger").pvalue
    else:
        with np.errstate(all="ignore"):
            pooled = (k1 + k2) / (n1 + n2)
            var = pooled * (1 - pooled) * (1 / n1 + 1 / n2) * (n1 + n2) / (n1 + n2 - 1)
            p = ndtr(-(k1 / n1 - k2 / n2) / np.sqrt(var))
    p = np.nan_to_num(np.atleast_1d(np.asarray(p, float)), nan=1.0)
    same = (k1 / n1 - k2 / n2 == margin)
    p[same] = np.maximum(p[same], 0.5)  # a difference at the margin is never evidence either way
    return p


def p_rate_above(k, n, rate):
    """One-sided exact binomial p-value of "the rate is above ``rate``": ``P(X >= k)``
    for ``X ~ Binomial(n, rate)`` (SciPy's ``bdtrc``, ``P(X > k - 1)``)."""
    from scipy.special import bdtrc

    return np.atleast_1d(bdtrc(np.asarray(k, float) - 1, np.asarray(n, float).astype(np.int64), rate))


def p_rate_below(k, n, rate):
    """One-sided exact binomial p-value of "the rate is below ``rate``": ``P(X <= k)`` (SciPy's ``bdtr``)."""
    from scipy.special import bdtr

    return np.atleast_1d(bdtr(np.asarray(k, float), np.asarray(n, float).astype(np.int64), rate))


def any_of(p) -> float:
    """One p-value for "significant at some of these tests" (Bonferroni: the
    smallest times their number), how a part made of one test per robot
    count enters the false-discovery correction across claims."""
    p = np.asarray(p, float)
    return float(min(1.0, p.min() * p.size)) if p.size else 1.0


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


def bh(pvalues) -> np.ndarray:
    """Benjamini-Hochberg q-values: the same numbers as statsmodels
    ``multipletests(method="fdr_bh")`` (a test checks it), computed here for the
    reason :func:`holm` is.

    Sorted ascending, the ``i``-th p-value (1-based) of ``m`` is multiplied by
    ``m / i``; the running minimum from the top keeps the q-values monotone."""
    p = np.asarray(pvalues, float)
    m = p.size
    if m == 0:
        return p
    order = np.argsort(p, kind="stable")
    q = np.minimum(1.0, np.minimum.accumulate((p[order] * m / np.arange(1, m + 1))[::-1])[::-1])
    out = np.empty(m)
    out[order] = q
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


def welch_contrast(d, v, df_parts, w) -> tuple:
    """A weighted sum ``sum(w * d)`` of independent differences of means, its
    standard error and its Welch-Satterthwaite degrees of freedom.

    ``v`` is each difference's variance (``s_a**2 / k_a + s_b**2 / k_b``) and
    ``df_parts`` its Satterthwaite denominator (``(s_a**2 / k_a)**2 / (k_a - 1)
    + (s_b**2 / k_b)**2 / (k_b - 1)``; 0 for a normal approximation, which
    gives infinite degrees of freedom). Returns ``(estimate, se, df)``."""
    d, v, df_parts, w = (np.asarray(x, float) for x in (d, v, df_parts, w))
    if d.size == 0:
        return math.nan, math.nan, math.nan
    var = float((w ** 2 * v).sum())
    den = float((w ** 4 * df_parts).sum())
    return float((w * d).sum()), math.sqrt(var), var ** 2 / den if den > 0 else math.inf


def p_t_larger(est, se, df, null: float = 0.0) -> float:
    """One-sided p-value of ``est > null`` from a t statistic with ``df`` degrees of freedom."""
    from scipy.stats import t

    if not (se > 0) or math.isnan(est):
        return 1.0 if math.isnan(est) or est <= null else 0.0
    return float(t.sf((est - null) / se, df))


def t_interval(est, se, df) -> tuple:
    """95% interval ``est +- t(df) se``."""
    from scipy.stats import t

    if not (se > 0):
        return est, est
    h = float(t.ppf(1 - ALPHA / 2, df)) * se
    return est - h, est + h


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


def near_best(successes, trials) -> tuple[np.ndarray, np.ndarray]:
    """Which points are not significantly worse than the best of their curve.

    Each point is tested against the best one (one-sided score test), Holm
    across the curve's points: the "optimal range" with its uncertainty.
    Returns the mask and the Holm-adjusted p-values (1 at the best)."""
    k = np.asarray(successes, float)
    n = np.asarray(trials, float)
    if k.size == 0:
        return np.zeros(0, bool), np.zeros(0)
    i = int(np.argmax(k / n))
    p = p_larger(np.full(k.size, k[i]), np.full(k.size, n[i]), k, n)
    others = np.arange(k.size) != i
    adj = np.ones(k.size)
    if others.any():
        adj[others] = holm(p[others])
    return adj >= ALPHA, adj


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
