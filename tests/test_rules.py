"""Each decision rule on hand-built scans with a known answer (MODEL.md section 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.rng import TrialRandom
from weaverbots.rules.builtin import (
    choose_exploring,
    choose_local,
    choose_random,
    choose_rvb,
    exploration_angle,
    exploration_coefficient,
    nearest_object,
    relative_value,
    sees_a_better_object,
)


def params(**kw):
    base = dict(state_units=[1.0] * 15, rule="rvb", robots=3)
    base.update(kw)
    return wb.Params(**base)


def picks(rule, values, n=400, **kw):
    """The set of objects a rule picks over many independent streams."""
    v = np.asarray(values, dtype=float)
    p = params(state_units=[1.0] * v.size, **kw)
    return {rule(v, TrialRandom(k), p) for k in range(n)}


def test_exploring_equal_values_goes_to_random_unlifted():
    # [0, 2, 2, 0]: two lifted objects but no lower value is visible.
    assert picks(choose_exploring, [0, 2, 2, 0]) == {0, 3}


def test_exploring_two_different_values_goes_to_largest():
    assert picks(choose_exploring, [1, 2, 0]) == {1}


def test_exploring_single_lifted_goes_to_random_unlifted():
    assert picks(choose_exploring, [0, 5, 0, 0]) == {0, 2, 3}


def test_exploring_all_lifted_and_equal_goes_anywhere():
    assert picks(choose_exploring, [3, 3, 3]) == {0, 1, 2}


def test_exploring_breaks_ties_among_largest_at_random():
    assert picks(choose_exploring, [1, 4, 0, 4]) == {1, 3}


def test_local_goes_to_largest_even_without_contrast():
    assert picks(choose_local, [0, 2, 2, 0]) == {1, 2}
    assert picks(choose_local, [0, 0, 7, 0]) == {2}


def test_local_with_nothing_lifted_is_random():
    assert picks(choose_local, [0, 0, 0, 0]) == {0, 1, 2, 3}


def test_random_is_uniform():
    v = np.zeros(5)
    p = params(state_units=[1.0] * 5)
    counts = np.bincount([choose_random(v, TrialRandom(k), p) for k in range(5000)], minlength=5)
    # each expected 1000; binomial sd ~28; 5 sd tolerance
    assert np.all(np.abs(counts - 1000) < 140)


def test_rv_and_ke_equations():
    assert relative_value(np.array([0, 2.0, 8.0, 0])) == 4.0
    # eq. 4: Rv = 4, alpha = 1, KeBase = 180 -> 45 degrees
    assert exploration_coefficient(4.0, 1.0, 180.0) == 45.0
    assert exploration_coefficient(1.0, 1.0, 180.0) == 180.0  # all equal -> KeBase
    assert exploration_coefficient(4.0, 0.5, 180.0) == 90.0
    assert exploration_coefficient(4.0, 2.0, 160.0) == 10.0
    # eq. 5: theta_e = Ke (2u - 1)
    assert exploration_angle(45.0, 0.0) == -45.0
    assert exploration_angle(45.0, 0.5) == 0.0
    assert exploration_angle(45.0, 0.75) == 22.5


def test_nearest_object_wraps_around_zero():
    n = 15  # objects every 24 degrees
    assert nearest_object(0, -10.0, n) == 0
    assert nearest_object(0, -13.0, n) == 14  # -13 deg is nearer 336 than 0
    assert nearest_object(14, 13.0, n) == 0  # 336 + 13 = 349 -> nearer 360 = 0
    assert nearest_object(14, 11.0, n) == 14
    assert nearest_object(7, 180.0, n) == (7 + 8) % n  # 7.5 spacings rounds up
    assert nearest_object(3, -48.0, n) == 1


def test_rvb_goes_to_the_best_when_u_is_one_half(fixed_random):
    v = np.array([0, 1, 8, 0, 0, 0, 0, 0], dtype=float)
    rng = fixed_random(u=0.5)
    assert choose_rvb(v, rng, params(state_units=[1.0] * 8)) == 2
    assert rng.calls == ["random"]  # one best, no tie draw; one draw for theta_e


def test_rvb_exploration_range_shrinks_with_rv(fixed_random):
    n = 8  # 45 degrees apart
    v = np.array([0, 1, 8, 0, 0, 0, 0, 0], dtype=float)  # Rv = 8 -> Ke = 22.5
    p = params(state_units=[1.0] * n)
    # u = 1 - tiny: theta_e just under +22.5 deg = half a spacing: stays at 2
    assert choose_rvb(v, fixed_random(u=0.999999), p) == 2
    v2 = np.array([0, 4, 8, 0, 0, 0, 0, 0], dtype=float)  # Rv = 2 -> Ke = 90
    assert choose_rvb(v2, fixed_random(u=0.999999), p) == 4  # +90 deg = 2 spacings
    assert choose_rvb(v2, fixed_random(u=0.0), p) == 0  # -90 deg


def test_rvb_equal_values_default_goes_to_random_unlifted():
    assert picks(choose_rvb, [0, 2, 2, 0]) == {0, 3}


def test_rvb_on_equal_explores_around_the_best():
    got = picks(choose_rvb, [0, 2, 2, 0, 0, 0, 0, 0], rvb_on_equal=True, n=2000)
    assert got == set(range(8))  # Rv = 1: Ke = 180, any object


def test_rvb_on_equal_with_small_ke_base_stays_near(fixed_random):
    got = picks(choose_rvb, [0, 2, 2, 0, 0, 0, 0, 0], rvb_on_equal=True, ke_base=20.0, n=500)
    assert got == {1, 2}  # +-20 deg < half a spacing (22.5)


def test_rvb_on_equal_needs_two_lifted():
    assert picks(choose_rvb, [0, 2, 0, 0], rvb_on_equal=True) == {0, 2, 3}


def test_sees_a_better_object():
    assert sees_a_better_object(np.array([0, 1, 2.0]))
    assert not sees_a_better_object(np.array([0, 2, 2.0]))
    assert not sees_a_better_object(np.array([0, 0, 2.0]))
    assert not sees_a_better_object(np.zeros(3))


def test_ke_within_bounds_random():
    rng = np.random.default_rng(0)
    for _ in range(1000):
        rv = 1.0 + rng.exponential(5.0)
        alpha = rng.uniform(0, 3)
        ke_base = rng.uniform(1e-3, 180)
        ke = exploration_coefficient(rv, alpha, ke_base)
        assert 0.0 < ke <= ke_base


def test_user_rule_by_name_runs_in_a_trial():
    calls = []

    def go_middle(values, rng, params):
        """Always object N // 2 (where the leaf layout puts the tip)."""
        calls.append(values.copy())
        return values.size // 2

    wb.register_rule("go-middle", go_middle)
    try:
        p = wb.Params(state_units=[1, 1, 1, 5], rule="go-middle", robots=3, release_interval=0)
        res = wb.run_trial(p, seed=0)
        # leaf layout of [1,1,1,5] puts 5 at index 2
        assert res.state_units == (1.0, 1.0, 5.0, 1.0)
        assert (res.success, res.time, res.finished_at) == (True, 5, 2)  # decide at 1, arrive at 4
    finally:
        wb.rules.unregister("go-middle")
    assert calls and all(c.size == 4 for c in calls)


def test_user_rule_given_layout():
    wb.register_rule("go-last2", lambda v, r, p: v.size - 1)
    try:
        p = wb.Params(state_units=[1, 1, 1, 5], rule="go-last2", robots=3,
                      release_interval=0, layout="given")
        res = wb.run_trial(p, seed=0)
        assert (res.success, res.time, res.finished_at) == (True, 5, 3)
    finally:
        wb.rules.unregister("go-last2")


def test_bad_user_rule_return_is_reported():
    wb.register_rule("bad-index", lambda v, r, p: 99)
    try:
        p = wb.Params(state_units=[1, 2], rule="bad-index", robots=1)
        with pytest.raises(wb.RuleError, match="bad-index"):
            wb.run_trial(p)
    finally:
        wb.rules.unregister("bad-index")


def test_paper_rules_cannot_be_replaced():
    with pytest.raises(wb.RuleError):
        wb.register_rule("rvb", lambda v, r, p: 0)


@pytest.mark.slow
def test_the_compiled_rule_api_imports_no_numba():
    """rules.compiled (kernel_rule and its Python twin) and the reference engine
    need no Numba; the fast engine still re-exports kernel_rule."""
    import subprocess
    import sys

    code = ("import sys; from weaverbots.rules import compiled as c; import weaverbots.engines.reference; "
            "print('numba' in sys.modules, 'weaverbots.engines.fast' in sys.modules); "
            "from weaverbots.engines.fast import kernel_rule; print(kernel_rule is c.kernel_rule)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False", "True"]


def test_draws_between_counts_draws():
    from weaverbots.rules.compiled import draws_between

    rng = TrialRandom(2**64 - 3)
    start = rng.state
    for k in range(1, 40):
        rng.next_u64()
        assert draws_between(start, rng.state) == k
