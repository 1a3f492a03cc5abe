"""The fast engine is the reference's twin with the imperfections on: outcomes and draws, trial for trial."""

from __future__ import annotations

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.engines import fast, reference
from weaverbots.params import IMPERFECTIONS

SCENARIOS = {n: wb.load_scenario(n) for n in ("s1", "s3", "leaf2")}
RULES = ("random", "local", "exploring", "rvb", "exploring-wait", "rvb-wait", "rvb-failures", "rvb-selftune",
         "rvb-adaptive")
#: Each imperfection with the values drawn for it (levels mild enough that most points still finish).
LEVELS = {"sense_noise": (0.1, 0.5, 1.5), "sense_step": (1.0, 2.0, 5.0), "sense_threshold": (1.0, 3.0, 9.0),
          "sense_range": (30.0, 72.0, 120.0), "heading_noise": (5.0, 30.0), "rng_bits": (1, 4, 16),
          "rng_bias": (0.5, 3.0), "fail_rate": (0.001, 0.01, 0.05), "reshuffle_at": (5, 60, 190)}


def _configurations(count: int, seed: int):
    """Random points, each with a random set of imperfections; every imperfection in many of them."""
    rng = np.random.default_rng(seed)
    for case in range(count):
        kw = {"rule": str(rng.choice(RULES)), "robots": int(rng.integers(3, 17))}
        for name, values in LEVELS.items():
            if rng.random() < 0.4:
                kw[name] = values[int(rng.integers(len(values)))]
        if "fail_rate" in kw:
            kw["fail_mode"] = str(rng.choice(["stop", "leave"]))
        for name, value in (("reset_wait", True), ("layout", "shuffled"), ("rvb_on_equal", True),
                            ("w_time", int(rng.integers(10, 120))), ("capacity", int(rng.choice([0, 5]))),
                            ("time_limit", int(rng.integers(50, 400)))):
            if rng.random() < 0.25:
                kw[name] = value
        yield case, SCENARIOS[str(rng.choice(list(SCENARIOS)))].params(**kw)


@pytest.mark.slow
def test_ten_random_configurations_with_imperfections_are_twins():
    """The edit-test loop's share of the test below: 10 random points of 24 trials (fixed seed), the
    same outcome and draws in each trial; among them breakdowns both ways, a reshuffle, noise and range."""
    seen = set()
    for case, p in _configurations(10, seed=32):
        da, db = np.zeros(24, np.uint64), np.zeros(24, np.uint64)
        a = fast.run_trials(p, 24, seed=case, out_draws=da)
        b = reference.run_trials(p, 24, seed=case, out_draws=db)
        assert a.equals(b) and np.array_equal(da, db), p
        seen |= {name for name in IMPERFECTIONS if getattr(p, name) != wb.Params.__dataclass_fields__[name].default}
        if p.fail_rate > 0:
            seen.add(p.fail_mode)
    assert {"stop", "leave", "reshuffle_at", "sense_noise", "sense_range"} <= seen, seen


@pytest.mark.slow
@pytest.mark.parametrize("seed", [21, 22, 23])
def test_random_configurations_with_every_imperfection_are_twins(seed):
    """50 random points of 24 trials: the same outcome and the same number of draws in each trial.

    The points' mean completion rate is held between 0.15 and 0.85 (fixed seeds), so the comparison
    covers successes and failures alike, and every imperfection is on in at least 7 of them.
    """
    rates, on = [], dict.fromkeys(IMPERFECTIONS, 0)
    for case, p in _configurations(50, seed=seed):
        da, db = np.zeros(24, np.uint64), np.zeros(24, np.uint64)
        a = fast.run_trials(p, 24, seed=case, out_draws=da)
        b = reference.run_trials(p, 24, seed=case, out_draws=db)
        assert a.equals(b) and np.array_equal(da, db), p
        rates.append(a.success.mean())
        for name in IMPERFECTIONS:
            on[name] += getattr(p, name) != wb.Params.__dataclass_fields__[name].default
    assert 0.15 < np.mean(rates) < 0.85, np.mean(rates)
    assert min(on.values()) >= 7, on


@pytest.mark.parametrize("rule, sets", [
    ("rvb", dict(alpha=500.0)),  # Rv**alpha overflows: Ke is 0 (Python's floats raised OverflowError)
    ("rvb-selftune", dict(alpha=300.0, ke_base=180.0)),
    ("rvb-wait", dict(wait_gamma=1000.0)),  # the stand-out's power overflows: the longest wait
    ("rvb", dict(sense_noise=1000.0)),  # exp overflows: the perceived value is inf
    ("exploring", dict(sense_noise=5.0, sense_step=1e-17)),  # V / step past 2**63: a float floor, not an int
    ("local", dict(state_units=[1e300, 2e300, 1.0, 2.0], sense_step=1.0)),  # U N is inf, and so its floor
    ("rvb", dict(heading_noise=360.0, sense_noise=3.0)),  # the largest turning error allowed
])
def test_values_at_the_edge_of_the_floats_are_twins(rule, sets):
    """Where a power, an exponential or a floor leaves the finite floats both engines take C's
    results (inf, a float floor), trial for trial, and the reference raises nothing."""
    p = SCENARIOS["s3"].params(rule=rule, robots=8, **sets)
    da, db = np.zeros(30, np.uint64), np.zeros(30, np.uint64)
    assert fast.run_trials(p, 30, seed=1, out_draws=da).equals(reference.run_trials(p, 30, seed=1, out_draws=db))
    np.testing.assert_array_equal(da, db)


@pytest.mark.parametrize("sets", [dict(sense_noise=0.3, sense_range=90.0), dict(rng_bits=4, heading_noise=10.0),
                                  dict(fail_rate=0.003, fail_mode="leave", reshuffle_at=150)])
def test_a_swarm_beyond_64_robots_with_imperfections_is_a_twin(sets):
    """70 robots on the field: the event loop with sets of robots in two words (engines/_robots.py)."""
    p = SCENARIOS["s3"].params(rule="rvb", robots=70, time_limit=300, release_interval=2, **sets)
    assert fast._loop_key(p, 3)[0] == "events" and fast._loop_key(p, 3)[4]
    da, db = np.zeros(8, np.uint64), np.zeros(8, np.uint64)
    assert fast.run_trials(p, 8, seed=3, out_draws=da).equals(reference.run_trials(p, 8, seed=3, out_draws=db))
    np.testing.assert_array_equal(da, db)


def test_a_users_kernel_rule_gets_the_perceived_values_and_the_turning_error_in_both_engines():
    from numba import njit

    from weaverbots.rules import registry
    from weaverbots.rules.compiled import kernel_rule

    @njit
    def highest(values, state, alpha, ke_base, rvb_on_equal):
        return np.int64(np.argmax(values))

    kernel_rule("twin-highest", highest, replace=True)
    try:
        p = SCENARIOS["s1"].params(rule="twin-highest", robots=12, sense_noise=0.5, heading_noise=20.0,
                                   fail_rate=0.002)
        assert fast.run_trials(p, 40, seed=1).equals(reference.run_trials(p, 40, seed=1))
    finally:
        registry.unregister("twin-highest")
