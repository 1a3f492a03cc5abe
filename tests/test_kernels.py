"""The fast engine's compiled pieces, each against the Python it ports, on hand-built cases.

Every rule kernel must pick the object :mod:`weaverbots.rules.builtin` picks
*and* leave the stream where it leaves it (the same draws), on snapshots built
to hit each branch of MODEL.md section 5: nothing lifted, one object lifted,
equal lifted values, distinct values, ties at the maximum, every object
lifted, and the inexact ``0.1 * 3 != 0.3``. The queue and bookkeeping pieces
are checked against a direct computation.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

import weaverbots as wb
from weaverbots.engines import _kernels as K
from weaverbots.engines.fast import below
from weaverbots.model import lay_out
from weaverbots.rng import TrialRandom
from weaverbots.rules import builtin

#: (units, occupancy) pairs: V = U * N is the snapshot a robot scans.
SNAPSHOTS = {
    "nothing lifted": ([1, 1, 2, 1, 1], [0, 0, 0, 0, 0]),
    "one lifted": ([1, 1, 2, 1, 1], [0, 0, 1, 0, 0]),
    "equal lifted": ([1, 2, 1, 1, 2, 1, 1, 1], [0, 1, 0, 0, 1, 0, 0, 0]),
    "distinct": ([1, 2, 4, 1, 8, 1, 1, 1], [0, 1, 0, 0, 1, 0, 0, 0]),
    "ties at the max": ([4, 1, 8, 2, 8, 1, 4], [2, 0, 1, 3, 1, 0, 2]),
    "all lifted, equal": ([3, 3, 3, 3], [1, 1, 1, 1]),
    "all lifted, distinct": ([1, 2, 3, 4, 5, 6], [1, 1, 1, 1, 1, 1]),
    "inexact product": ([0.1, 0.3, 1, 1, 1], [3, 1, 0, 0, 0]),
    "one object": ([5], [2]),
}

RULES = {
    "random": (K.RULE_RANDOM, builtin.choose_random),
    "local": (K.RULE_LOCAL, builtin.choose_local),
    "exploring": (K.RULE_EXPLORING, builtin.choose_exploring),
    "rvb": (K.RULE_RVB, builtin.choose_rvb),
}

VARIANTS = [
    {}, {"rvb_on_equal": True}, {"alpha": 0.5}, {"alpha": 2.0, "ke_base": 20.0},
    {"alpha": 0.0, "ke_base": 1e-3},
]


def _summary(units, occ, rule_code, params):
    """The kernel's view of a snapshot: lifted objects, then :func:`summarise`."""
    units = np.asarray(units, dtype=np.float64)
    occ = np.asarray(occ, dtype=np.int64)
    lifted = np.empty(units.size, np.int64)
    n_lifted = 0
    for g in np.flatnonzero(occ)[::-1]:  # in descending order, to exercise the insertion
        n_lifted = K.lift(lifted, n_lifted, g)
    ties = np.empty(units.size, np.int64)
    n_ties, vmax, vmin, ke = K.summarise(units, occ, lifted, n_lifted, ties,
                                         rule_code == K.RULE_RVB, params.alpha, params.ke_base)
    return units, occ, lifted, n_lifted, ties, n_ties, vmax, vmin, ke


def _kernel_pick(rule_code, summary, state, params):
    """Each rule kernel called as :func:`_run_chunk` calls it."""
    units, occ, lifted, n_lifted, ties, n_ties, vmax, vmin, ke = summary
    n = units.size
    if rule_code == K.RULE_RANDOM:
        return K.rule_random(n, state)
    if rule_code == K.RULE_LOCAL:
        return K.rule_local(n, n_lifted, ties, n_ties, state)
    if rule_code == K.RULE_EXPLORING:
        return K.rule_exploring(n, lifted, n_lifted, ties, n_ties, vmax, vmin, state)
    return K.rule_rvb(n, lifted, n_lifted, ties, n_ties, vmax, vmin, ke, params.rvb_on_equal, state)


@njit
def _largest_else_random(values, state, alpha, ke_base, rvb_on_equal):
    """A user kernel: the first largest value if positive, else a random object."""
    best = 0
    for i in range(values.size):
        if values[i] > values[best]:
            best = i
    if values[best] > 0.0:
        return best
    return below(state, values.size)


def _decide(code, summary, state, params, kernel=_largest_else_random):
    units, occ = summary[0], summary[1]
    values = np.empty(units.size, np.float64)
    return K.decide(code, kernel, units, occ, values, *summary[2:], state,
                    params.alpha, params.ke_base, params.rvb_on_equal)


def test_decide_runs_a_user_kernel_on_the_snapshot():
    for name, (units, occ) in SNAPSHOTS.items():
        params = wb.Params(state_units=units, rule="random", robots=3)
        summary = _summary(units, occ, K.RULE_USER, params)
        values = np.asarray(units, dtype=float) * np.asarray(occ)
        for key in range(20):
            state = np.array([key], dtype=np.uint64)
            twin = np.array([key], dtype=np.uint64)
            assert _decide(K.RULE_USER, summary, state, params) == \
                _largest_else_random(values, twin, 1.0, 180.0, False), name
            assert state[0] == twin[0]


@pytest.mark.parametrize("rule", list(RULES))
@pytest.mark.parametrize("snapshot", list(SNAPSHOTS))
def test_rule_kernels_pick_and_draw_as_builtin(rule, snapshot):
    units, occ = SNAPSHOTS[snapshot]
    code, choose = RULES[rule]
    values = np.asarray(units, dtype=float) * np.asarray(occ)
    values.setflags(write=False)
    seen = set()
    for changes in VARIANTS:
        params = wb.Params(state_units=units, rule=rule, robots=3, **changes)
        summary = _summary(units, occ, code, params)
        for key in range(150):
            rng = TrialRandom(key * 0x9E3779B97F4A7C15 + 12345)
            state = np.array([rng.state], dtype=np.uint64)
            want = choose(values, rng, params)
            got = _kernel_pick(code, summary, state, params)
            state2 = np.array([TrialRandom(key * 0x9E3779B97F4A7C15 + 12345).state], dtype=np.uint64)
            got2 = _decide(code, summary, state2, params)
            assert got == want == got2, (rule, snapshot, changes, key)
            assert int(state[0]) == rng.state == int(state2[0]), "the same draws"
            seen.add(int(got))
    # the case is not degenerate: a random choice shows several answers
    if rule == "random" and len(units) > 1:
        assert len(seen) == len(units)


def test_summary_of_a_snapshot():
    units, occ = SNAPSHOTS["ties at the max"]  # V = 8, 0, 8, 6, 8, 0, 8
    params = wb.Params(state_units=units, rule="rvb", robots=3, alpha=0.5)
    _, _, lifted, n_lifted, ties, n_ties, vmax, vmin, ke = _summary(units, occ, K.RULE_RVB, params)
    assert lifted[:n_lifted].tolist() == [0, 2, 3, 4, 6]
    assert ties[:n_ties].tolist() == [0, 2, 4, 6] and (vmax, vmin) == (8.0, 6.0)
    assert ke == builtin.exploration_coefficient(8.0 / 6.0, 0.5, 180.0)
    _, _, _, _, _, _, _, _, ke = _summary(*SNAPSHOTS["one lifted"], K.RULE_RVB, params)
    assert ke == -1.0  # eq. 4 needs two lifted objects


def test_lift_and_unlift_keep_the_lifted_objects_ascending():
    r = np.random.default_rng(4)
    lifted = np.empty(40, np.int64)
    n_lifted, truth = 0, set()
    for _ in range(400):
        g = int(r.integers(40))
        if g in truth:
            n_lifted = K.unlift(lifted, n_lifted, g)
            truth.remove(g)
        else:
            n_lifted = K.lift(lifted, n_lifted, g)
            truth.add(g)
        assert lifted[:n_lifted].tolist() == sorted(truth)


def test_nearest_object_is_builtins():
    r = np.random.default_rng(5)
    for _ in range(3000):
        n = int(r.integers(1, 40))
        b = int(r.integers(n))
        theta = float(r.uniform(-180.0, 180.0))
        assert K.nearest_object(b, theta, n) == builtin.nearest_object(b, theta, n)
    for n in (1, 2, 15):  # the exact half-way headings and the extremes
        for b in range(n):
            for theta in (-180.0, 180.0, 180.0 / n, -180.0 / n, 0.0):
                assert K.nearest_object(b, theta, n) == builtin.nearest_object(b, theta, n)


def test_random_unlifted_is_builtins():
    for units, occ in SNAPSHOTS.values():
        values = np.asarray(units, dtype=float) * np.asarray(occ)
        lifted = np.flatnonzero(occ).astype(np.int64)
        for key in range(200):
            rng = TrialRandom(key)
            state = np.array([key], dtype=np.uint64)
            assert K.random_unlifted(len(units), lifted, lifted.size, state) == \
                builtin.random_unlifted(values, rng)
            assert int(state[0]) == rng.state


def test_shuffle_is_the_models_layout():
    p = wb.Params(state_units=list(range(1, 12)), rule="random", robots=2, layout="shuffled")
    base = np.asarray(p.state_units, dtype=np.float64)
    units = np.empty_like(base)
    for key in range(100):
        state = np.array([key], dtype=np.uint64)
        K.shuffle(units, base, state)
        rng = TrialRandom(key)
        assert units.tolist() == lay_out(p, rng).tolist() and int(state[0]) == rng.state


def test_timing_wheel_gives_robots_in_index_order_at_their_step():
    slots = K.wheel_slots(64, 150)
    assert slots == 256 and K.wheel_slots(65, 150) == 0 and K.wheel_slots(5, 70_000) == 0
    wheel = np.zeros(slots, np.uint64)
    due = np.empty(64, np.int64)
    plan = {3: 10, 0: 10, 63: 10, 7: 200, 5: 12}  # robot -> step, all within 256 steps
    for r, x in plan.items():
        K.wheel_put(wheel, r, x)
    assert K.wheel_next(wheel, 0, 1000) == 10
    assert due[:K.wheel_take(wheel, 10, due)].tolist() == [0, 3, 63]
    assert K.wheel_next(wheel, 10, 1000) == 12
    assert K.wheel_next(wheel, 10, 11) == 11  # nothing before the stop
    K.wheel_move(wheel, 5, 12, 20)
    assert K.wheel_next(wheel, 10, 1000) == 20
    assert due[:K.wheel_take(wheel, 20, due)].tolist() == [5]
    assert K.wheel_next(wheel, 20, 1000) == 200
    assert due[:K.wheel_take(wheel, 200, due)].tolist() == [7]
    assert not wheel.any()


def test_completion():
    units = np.array([1.0, 8.0, 8.0, 2.0])
    occ = np.array([3, 2, 3, 3], dtype=np.int64)
    joined = np.array([3, 0, 2], dtype=np.int64)
    assert K.completed_at(joined, 3, units, 8.0, occ, 3) == 2  # 0 and 3 are not best
    assert K.completed_at(joined, 3, units, 8.0, occ, 2) == 2  # 1 was not joined now
    assert K.completed_at(np.array([2, 1]), 2, units, 8.0, occ, 2) == 1  # the lowest
    assert K.completed_at(joined, 3, units, 8.0, occ, 4) == -1
