"""The shared statistics (weaverbots.statistics) against direct computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from weaverbots import measures, statistics


def test_wilson_interval_matches_statsmodels():
    from statsmodels.stats.proportion import proportion_confint

    for k, n in [(0, 10), (1, 10), (5, 10), (10, 10), (137, 500), (499, 500)]:
        lo, hi = statistics.wilson_interval(k, n)
        elo, ehi = proportion_confint(k, n, alpha=0.05, method="wilson")
        assert lo == pytest.approx(elo, abs=1e-12) and hi == pytest.approx(ehi, abs=1e-12)
    assert statistics.wilson_interval(0, 10)[0] == 0.0 and statistics.wilson_interval(10, 10)[1] == 1.0
    assert all(math.isnan(x) for x in statistics.wilson_interval(0, 0))


@pytest.mark.parametrize("k, n", [(0, 7), (3, 7), (137, 500), (500, 500)])
def test_a_points_interval_is_the_wilson_interval_of_its_successes(k, n):
    """What a sweep row's ci_low/ci_high hold: statsmodels' Wilson interval of
    the point's successes (mutation tried: summarise with z=1.645, or with the
    normal approximation: this fails)."""
    from statsmodels.stats.proportion import proportion_confint

    from weaverbots.model import TrialBatch

    batch = TrialBatch.empty(n)
    batch.success[:k] = True
    batch.time[:k] = np.arange(k) % 50 + 10
    batch.finished_at[:k] = 0
    batch.finished_unit[:k] = 1.0
    m = measures.summarise(batch)
    lo, hi = proportion_confint(k, n, alpha=0.05, method="wilson")
    assert (m.successes, m.trials) == (k, n)
    assert m.ci_low == pytest.approx(max(lo, 0.0), abs=1e-12) and m.ci_high == pytest.approx(min(hi, 1.0), abs=1e-12)


def test_newcombe_diff_scalar_and_array():
    lo, hi = statistics.newcombe_diff(60, 100, 40, 100)
    assert isinstance(lo, float) and lo < 0.2 < hi
    # Newcombe (1998) example 1: 56/70 - 48/80, interval 0.0524 to 0.3339
    lo, hi = statistics.newcombe_diff(56, 70, 48, 80)
    assert lo == pytest.approx(0.0524, abs=5e-5) and hi == pytest.approx(0.3339, abs=5e-5)
    lo, hi = statistics.newcombe_diff([56, 0], [70, 10], [48, 0], [80, 10])
    assert lo.shape == (2,) and lo[0] == pytest.approx(0.0524, abs=5e-5) and lo[1] < 0 < hi[1]


def test_restricted_moments_are_exact():
    rng = np.random.default_rng(3)
    limit = 100
    times = rng.integers(10, limit, size=37).astype(float)
    n = 50  # 13 failures, counted at the limit
    full = np.concatenate([times, np.full(n - times.size, float(limit))])
    mean, var = statistics.restricted_moments(times.size, n, times.mean(), times.std(ddof=1), limit)
    assert isinstance(mean, float)
    assert mean == pytest.approx(full.mean(), rel=1e-12)
    assert var == pytest.approx(full.var(ddof=1), rel=1e-10)
    m2, se = statistics.restricted_mean(times.size, n, times.mean(), times.std(ddof=1), limit)
    assert m2 == mean and se == pytest.approx(math.sqrt(full.var(ddof=1) / n), rel=1e-10)


def test_restricted_moments_edge_cases_and_arrays():
    # no successes: every trial at the limit (the stored mean and sd are NaN)
    assert statistics.restricted_moments(0, 5, math.nan, math.nan, 30) == (30.0, 0.0)
    # one success: its sd is NaN in a store and must not leak
    mean, var = statistics.restricted_moments(1, 2, 10.0, math.nan, 30)
    assert mean == 20.0 and var == pytest.approx(np.var([10.0, 30.0], ddof=1))
    # one trial: no sample variance
    mean, var = statistics.restricted_moments(1, 1, 10.0, math.nan, 30)
    assert mean == 10.0 and math.isnan(var)
    mean, var = statistics.restricted_moments([0, 1], [5, 2], [math.nan, 10.0], [math.nan, math.nan], [30, 30])
    assert list(mean) == [30.0, 20.0] and var[0] == 0.0
