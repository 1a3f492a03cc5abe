"""One seed, one trial: the same seed gives the same trial; others differ."""

from __future__ import annotations

import numpy as np

import weaverbots as wb
from weaverbots.rng import GOLDEN, TrialRandom, mix64, point_seed, trial_key


def params(**kw):
    return wb.load_scenario("s3").params(rule="rvb", robots=12, **kw)


def test_same_seed_same_trace():
    a, b = wb.trace_trial(params(), 7), wb.trace_trial(params(), 7)
    assert a.result == b.result
    assert a.decisions == b.decisions
    np.testing.assert_array_equal(a.state, b.state)


def test_different_seeds_give_different_trials():
    decisions = {tuple(wb.trace_trial(params(), s).decisions) for s in range(20)}
    assert len(decisions) == 20


def test_the_streams_of_trials_and_points_never_overlap():
    """Every stream walks one Weyl sequence (state += GOLDEN, mod 2**64), so two
    streams share draws when their starting states lie within a trial's draws of
    each other along it. Distinct keys alone would prove nothing (trial_key is a
    bijection of the trial index): this measures the gaps. 3 points x 2,000
    trials, 6,000 starts: by chance the smallest gap is about 2**64 / 6000**2,
    5e11 draws; a trial draws a few thousand at most."""
    golden_inverse = pow(GOLDEN, -1, 1 << 64)
    starts = [(trial_key(point_seed(p.canonical_json(), 0), i) * golden_inverse) % (1 << 64)
              for p in (params(), params(w_time=151), params(alpha=0.5)) for i in range(2000)]
    starts.sort()
    gaps = [b - a for a, b in zip(starts, starts[1:])] + [starts[0] + (1 << 64) - starts[-1]]
    assert min(gaps) > 10**9, min(gaps)


def test_point_seed_depends_on_parameters_and_seed():
    p = params()
    assert point_seed(p.canonical_json(), 0) == point_seed(params().canonical_json(), 0)
    assert point_seed(p.canonical_json(), 0) != point_seed(p.canonical_json(), 1)
    assert point_seed(p.canonical_json(), 0) != point_seed(params(w_time=151).canonical_json(), 0)


def test_run_trial_is_trial_i_of_the_point():
    p = wb.load_scenario("s1").params(rule="exploring", robots=8)
    batch = wb.run_trials(p, 6, seed=3, engine="reference")
    for i in range(6):
        r = wb.run_trial(p, 3, i)
        assert batch.success[i] == r.success
        assert batch.time[i] == (r.time if r.success else -1)


def test_chunking_does_not_change_outcomes():
    p = wb.load_scenario("s2").params(rule="rvb", robots=9)
    whole = wb.run_trials(p, 12, seed=5, engine="reference")
    parts = [wb.run_trials(p, 5, 5, first=0, engine="reference"),
             wb.run_trials(p, 7, 5, first=5, engine="reference")]
    assert wb.TrialBatch.concat(parts[::-1]).equals(whole)


def test_splitmix64_known_values():
    # SplitMix64 seeded with 0: the reference sequence (Vigna's splitmix64.c).
    r = TrialRandom(0)
    assert [r.next_u64() for _ in range(3)] == [
        0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]
    assert mix64(0) == 0


def test_uniform_draws_are_uniform():
    r = TrialRandom(12345)
    u = np.array([r.random() for _ in range(20000)])
    assert 0.0 <= u.min() and u.max() < 1.0
    # mean 0.5, sd of mean = 0.2887 / sqrt(20000) = 0.002; 5 sd tolerance
    assert abs(u.mean() - 0.5) < 0.01
    counts = np.bincount([r.below(7) for _ in range(14000)], minlength=7)
    assert np.all(np.abs(counts - 2000) < 200)  # sd ~ 41; ~5 sd
