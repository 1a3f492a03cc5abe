"""Shared statistics, one home: the Wilson interval of a proportion, the
Newcombe interval of a difference of two proportions, and the restricted mean
time (failures counted at ``time_limit``) with its variance.

``measures``, ``reproduce/``, ``tuning/`` and ``compare/`` all use these; the
module imports nothing of the package, so it sits in the lowest layers.

Restricted mean time with failures counted at ``time_limit``
------------------------------------------------------------
Each trial's time is ``T = t`` on success (``t <= L``) and ``T = L`` on
failure, ``L = time_limit``. With ``k`` successes out of ``n``, success times of
mean ``m`` and sample standard deviation ``s`` (``ddof=1``), and ``p = k / n``:

* the mean of ``T`` over all trials is exactly ``p * m + (1 - p) * L``;
* the sum of squares follows exactly from the two parts,
  ``sum T**2 = (k - 1) * s**2 + k * m**2 + (n - k) * L**2``, so the sample
  variance is ``var T = (sum T**2 - n * mean**2) / (n - 1)`` (NaN for ``n < 2``);
* the standard error of the mean is ``sqrt(var T / n)``.

A rule that fails more often therefore cannot look faster: each failure costs
the whole ``time_limit``.
"""

from __future__ import annotations

import math

import numpy as np

#: Level of every interval (two-sided 95%).
ALPHA = 0.05
#: z for a two-sided 95% interval.
Z95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927).

    Unlike the normal approximation it stays inside [0, 1] and is honest at
    rates of 0 and 1, which the paper's curves reach. Written out rather than
    statsmodels' ``proportion_confint(method="wilson")`` (the same numbers, a
    test checks it) because a sweep computes it once per point and the
    statsmodels call costs far more than the arithmetic.

    Parameters
    ----------
    successes, trials : int
        The count of successes and of trials.
    z : float
        The normal quantile of the interval's level (default: 95%, two-sided).

    Returns
    -------
    (low, high) : tuple of float
        NaN, NaN when ``trials <= 0``.
    """
    if trials <= 0:
        return (math.nan, math.nan)
    p = successes / trials
    z2 = z * z
    denom = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / denom
    # At 0 (or all) successes the bound is exactly 0 (or 1); rounding would
    # leave a speck such as 7e-18.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return (low, high)


def newcombe_diff(k1, n1, k2, n2, alpha: float = ALPHA):
    """Interval of ``k1/n1 - k2/n2``: Newcombe's hybrid score (Wilson) interval,
    statsmodels ``confint_proportions_2indep(method="newcomb", compare="diff")``.

    Parameters
    ----------
    k1, n1, k2, n2 : int or array_like
        Successes and trials of the two independent samples.
    alpha : float
        ``1 - alpha`` is the coverage (0.05: a 95% interval).

    Returns
    -------
    (low, high) : floats for scalar inputs, arrays otherwise.
    """
    from statsmodels.stats.proportion import confint_proportions_2indep

    scalar = all(np.ndim(x) == 0 for x in (k1, n1, k2, n2))
    k1, n1, k2, n2 = (np.asarray(x, float) for x in (k1, n1, k2, n2))
    low, high = confint_proportions_2indep(k1, n1, k2, n2, method="newcomb", compare="diff",
                                           alpha=alpha)
    if scalar:
        return float(low), float(high)
    return np.asarray(low, float), np.asarray(high, float)


def restricted_moments(successes, trials, time_mean, time_std, time_limit):
    """Mean and sample variance (``ddof=1``) of the per-trial time with
    failures counted at ``time_limit``, exactly, from the successes' summary.

    See the module docstring for the formulas. ``time_mean`` is ignored where
    there are no successes and ``time_std`` where there are fewer than two (a
    store holds NaN there).

    Parameters
    ----------
    successes, trials : int or array_like
    time_mean, time_std : float or array_like
        Mean and sample standard deviation of the success times.
    time_limit : int or array_like

    Returns
    -------
    (mean, var) : floats for scalar inputs, arrays otherwise; ``var`` is NaN
        where ``trials < 2``.
    """
    scalar = all(np.ndim(x) == 0 for x in (successes, trials, time_mean, time_std, time_limit))
    k = np.asarray(successes, float)
    n = np.asarray(trials, float)
    L = np.asarray(time_limit, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.where(k > 0, np.nan_to_num(np.asarray(time_mean, float)), 0.0)
        s2 = np.where(k > 1, np.nan_to_num(np.asarray(time_std, float)) ** 2, 0.0)
        mean = (k * m + (n - k) * L) / n
        sum_sq = np.maximum(k - 1, 0) * s2 + k * m ** 2 + (n - k) * L ** 2
        # rounding can leave a tiny negative where every trial took the same time
        var = np.where(n > 1, np.maximum(sum_sq - n * mean ** 2, 0.0) / np.maximum(n - 1, 1), np.nan)
    if scalar:
        return float(mean), float(var)
    return mean, var


def restricted_mean(successes, trials, time_mean, time_std, time_limit):
    """Restricted mean time (failures at ``time_limit``) and its standard error
    ``sqrt(var / n)``; see :func:`restricted_moments`.

    Parameters
    ----------
    successes, trials : int or array_like
    time_mean, time_std : float or array_like
        Mean and sample standard deviation of the success times.
    time_limit : int or array_like

    Returns
    -------
    (mean, se) : floats for scalar inputs, arrays otherwise; ``se`` is NaN
        where ``trials < 2``.
    """
    mean, var = restricted_moments(successes, trials, time_mean, time_std, time_limit)
    with np.errstate(invalid="ignore", divide="ignore"):
        se = np.sqrt(np.asarray(var, float) / np.asarray(trials, float))
    return mean, (float(se) if np.ndim(se) == 0 else se)
