"""The event-driven trial loop (engines/_events.py) is the reference engine's twin.

For up to 64 robots the fast engine runs ``_events``, for every rule; every
comparison below runs it and the reference engine on the same points and
seeds and asserts each trial's success, time consumption, object and unit
finished at and number of draws are equal, and asserts which loop ran
(the :func:`kernels_used` fixture).
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from numba import njit

import weaverbots as wb
from weaverbots.engines import _compile, _events, _rules, _steps, fast, reference
from weaverbots.rules import builtin

from test_fast_engine import loops_run

_LEVELS = [1.0, 2.0, 3.0, 4.0, 8.0, 0.5, 1.5, 0.1, 0.3, 18.0]


@pytest.fixture
def kernels_used():
    """The compiled loops the fast engine runs, one ``(loop, rule code, wide)`` per call; fails on a refusal."""
    with loops_run() as used:
        yield used


def code_of(rule: str) -> int:
    return _rules.BUILTIN_RULE_CODES[rule]


def _twin(p: wb.Params, trials: int, seed: int, first: int = 0) -> wb.TrialBatch:
    """Run both engines; assert every outcome and every trial's draws agree."""
    draws = np.zeros(trials, dtype=np.uint64)
    got = fast.run_trials(p, trials, seed, first, out_draws=draws)
    for k in range(trials):
        res = reference.run_trial(p, seed, first + k)
        what = (p, seed, first + k)
        assert bool(got.success[k]) == res.success, what
        assert got.time[k] == (res.time if res.success else -1), what
        assert got.finished_at[k] == res.finished_at, what
        assert (got.finished_unit[k] == res.finished_unit if res.success
                else np.isnan(got.finished_unit[k])), what
        assert int(draws[k]) == res.draws, what
    return got


def _config(i: int):
    """A random point within the kernel's limits, biased toward finishing."""
    r = random.Random(15_000 + i)
    n_obj = r.choice([1, 3, 8, 15, 15, 15, 24, 40, 64, 64])
    if r.random() < 0.08:
        units = [r.choice(_LEVELS)] * n_obj  # all best: ties everywhere
    else:
        levels = r.sample(_LEVELS, r.randint(2, 5))
        units = [r.choice(levels) for _ in range(n_obj)]
    robots = r.choice([1, 2, r.randint(3, 20), r.randint(6, 20), r.randint(6, 20), r.randint(20, 64), 64])
    n0 = min(robots, r.choice([1, 2, 3, 3, 4, 5]))
    p = wb.Params(
        state_units=units,
        rule=r.choice(["random", "local", "exploring", "rvb", "rvb"]),
        robots=robots,
        layout=r.choice(["leaf", "given", "shuffled"]),
        n0=n0,
        capacity=r.choice([0, n0, n0, n0 + 1, n0 + r.randint(2, 6)]),
        s_time=r.randint(1, 4),
        f_time=r.randint(1, 4),
        w_time=r.choice([2, r.randint(1, 30), r.randint(30, 200), r.randint(100, 200)]),
        b_time=r.randint(1, 4),
        release_interval=r.choice([0, 1, r.randint(0, 12)]),
        time_limit=r.choice([r.randint(1, 40), r.randint(100, 400), r.randint(200, 600),
                             r.randint(300, 600)]),
        alpha=r.choice([0.0, 0.5, 1.0, 1.0, 2.0, r.uniform(0, 3)]),
        ke_base=r.choice([180.0, 180.0, 45.0, 1e-3, r.uniform(0.1, 180)]),
        reset_wait=r.random() < 0.35,
        rvb_on_equal=r.random() < 0.35,
    )
    return p, r.randint(0, 2**32), r.choice([0, r.randint(1, 10**6)])


@pytest.mark.parametrize("batch", range(8))
def test_identical_outcomes_and_draws_on_random_points(batch, kernels_used):
    configs = [_config(batch * 20 + j) for j in range(20)]
    successes = trials = 0
    for p, seed, first in configs:
        got = _twin(p, 4, seed, first)
        successes += int(got.success.sum())
        trials += len(got)
    # the comparisons mean something only if many trials get to the end
    assert successes >= trials / 3, (successes, trials)
    assert kernels_used == [("events", code_of(p.rule), False) for p, _, _ in configs]


def test_random_points_cover_the_model():
    configs = [_config(i)[0] for i in range(160)]
    assert {p.rule for p in configs} == {"random", "local", "exploring", "rvb"}
    assert {p.layout for p in configs} == {"leaf", "given", "shuffled"}
    assert {p.reset_wait for p in configs} == {True, False}
    assert {p.rvb_on_equal for p in configs} == {True, False}
    assert {p.robots for p in configs} >= {1, 64} and max(p.n_objects for p in configs) == 64
    assert any(p.capacity == 0 for p in configs) and any(p.capacity == p.n0 for p in configs)
    assert any(p.release_interval == 0 for p in configs)


@pytest.mark.parametrize("rule", ["random", "local", "exploring", "rvb"])
def test_the_paper_scenarios(rule, kernels_used):
    for name in ("s1", "s2", "s3", "s4"):
        _twin(wb.load_scenario(name).params(rule=rule, robots=12), 3, 4)
    assert kernels_used == [("events", code_of(rule), False)] * 4


@pytest.mark.parametrize("changes", [
    # a give-up and an arrival at one full object in one step: robot order decides
    {"robots": 6, "n0": 2, "capacity": 2, "s_time": 1, "f_time": 1, "b_time": 1, "w_time": 3,
     "release_interval": 0, "state_units": [1.0, 1.0, 2.0], "time_limit": 200},
    {"robots": 64, "release_interval": 0, "capacity": 3, "w_time": 4},   # one group of 64
    {"robots": 64, "state_units": [float(1 + i % 7) for i in range(64)]},  # 64 objects
    {"robots": 40, "reset_wait": True, "w_time": 30, "release_interval": 1},  # many moves
    {"robots": 5, "w_time": 10**9, "time_limit": 3000},  # a wait past the limit
    {"robots": 8, "release_interval": 10**9},  # only robot 0 is ever released
    {"robots": 12, "s_time": 10**12, "b_time": 10**18},  # one decision each at most
    {"robots": 3, "n0": 4, "capacity": 0},  # n0 > robots: can never finish
    {"robots": 10, "state_units": [5.0], "n0": 3},  # one object
])
def test_edges_of_the_event_queues(changes, kernels_used):
    for layout in ("leaf", "shuffled"):
        p = wb.load_scenario("s3").params(**{"rule": "rvb", "robots": 12, "layout": layout, **changes})
        _twin(p, 3, 8, first=2**62 - 5 if "w_time" in changes else 0)
    assert kernels_used == [("events", _rules.RULE_RVB, False)] * 2


@pytest.mark.parametrize("rule", ["rvb", "rvb-selftune"])
def test_many_trials_agree_with_the_general_loop(rule, monkeypatch, kernels_used):
    """Thousands of trials of the issue's workload, where the reference would take minutes:
    the general loop (itself twin-tested in test_fast_engine.py) is the twin here."""
    p = wb.load_scenario("s3").params(rule=rule, robots=12, reset_wait=True, layout="shuffled")
    draws = [np.zeros(3000, np.uint64) for _ in range(2)]
    with monkeypatch.context() as m:  # the general loop, whatever the size
        m.setattr(_events, "supports", lambda robots, n_objects: False)
        general = fast.run_trials(p, 3000, 3, out_draws=draws[0])
    events = fast.run_trials(p, 3000, 3, out_draws=draws[1])  # the event loop
    assert events.equals(general) and np.array_equal(draws[0], draws[1])
    assert 0.2 < events.success.mean() < 0.95
    code = code_of(rule) if rule in _rules.BUILTIN_RULE_CODES else _rules.RULE_ADAPTIVE
    assert kernels_used == [("general", -1, False), ("events", code, False)]


# -- rvb's heading -------------------------------------------------------------------


def _reference_heading(q: int, b: int, ke: float, n: int) -> int:
    """The reference's target for the draw whose top 53 bits are ``q``."""
    u = q * (1.0 / 9007199254740992.0)
    return builtin.nearest_object(b, builtin.exploration_angle(ke, u), n)


def _reference_floor(q: int, b: int, ke: float, n: int) -> int:
    """``nearest_object``'s heading before its modulo (monotone in ``q``)."""
    theta = builtin.exploration_angle(ke, q * (1.0 / 9007199254740992.0))
    return math.floor(b + theta * n / 360.0 + 0.5)


def test_rvb_heading_is_the_reference_s_even_at_half_way():
    """The line and its exact fallback give ``nearest_object`` at every draw tried: random ones
    and those next to each half-way heading (found by bisection on the reference's own
    arithmetic), where the line alone is sometimes off by one."""
    r = random.Random(7)
    line_alone_wrong = 0
    for _ in range(150):
        n = r.choice([2, 3, 7, 15, 16, 40, 63, 64])
        b = r.randrange(n)
        ke = r.choice([180.0, 90.0, r.uniform(0.01, 180.0), 180.0 / r.uniform(1, 30)])
        spacing = n / 360.0
        line_a = 2.0 * ke * spacing * (1.0 / 9007199254740992.0)
        line_b = 0.5 + n - ke * spacing
        qs = [r.randrange(2**53) for _ in range(5)] + [0, 2**53 - 1]
        lo_m, hi_m = _reference_floor(0, b, ke, n), _reference_floor(2**53 - 1, b, ke, n)
        for m in range(lo_m + 1, hi_m + 1):  # the first draw whose heading reaches m
            lo, hi = 0, 2**53 - 1
            while lo < hi:
                mid = (lo + hi) // 2
                lo, hi = (mid + 1, hi) if _reference_floor(mid, b, ke, n) < m else (lo, mid)
            qs += [c for c in range(lo - 2, lo + 3) if 0 <= c < 2**53]
        eps = _rules.heading_margin(n)
        for q in qs:
            got = _rules.heading(float(q), b, ke, line_a, line_b, n, eps)
            assert 0 <= got < 3 * n
            assert got - n == _reference_floor(q, b, ke, n), (q, b, ke, n)
            assert got % n == _reference_heading(q, b, ke, n), (q, b, ke, n)
            line_alone_wrong += int(q * line_a + (b + line_b)) - n != _reference_floor(q, b, ke, n)
    assert line_alone_wrong > 0  # so the draws tried do reach the fallback's cases


# -- user rules and the limits ---------------------------------------------------------


@njit
def _pick_by_values(values, state, alpha, ke_base, rvb_on_equal):
    """A random lifted object half the time, else any object (two draws)."""
    lifted = 0
    for v in values:
        if v > 0.0:
            lifted += 1
    if lifted == 0 or fast.next_double(state) < 0.5:
        return fast.below(state, values.size)
    j = fast.below(state, lifted)
    for i in range(values.size):
        if values[i] > 0.0:
            if j == 0:
                return i
            j -= 1
    return -1


@njit
def _too_far(values, state, alpha, ke_base, rvb_on_equal):
    return values.size + 2


@pytest.mark.slow
def test_compiled_user_rules_run_in_the_event_loop(kernels_used):
    fast.kernel_rule("test-events-pick", _pick_by_values, replace=True)
    try:
        for changes in ({}, {"layout": "shuffled", "reset_wait": True}, {"robots": 64, "capacity": 0}):
            p = wb.load_scenario("s3").params(**{"rule": "test-events-pick", "robots": 12, **changes})
            _twin(p, 4, 2)
        assert kernels_used == [("events", _rules.RULE_USER, False)] * 3
    finally:
        wb.rules.unregister("test-events-pick")


def test_a_user_rule_out_of_range_is_an_error(kernels_used):
    fast.kernel_rule("test-events-far", _too_far, replace=True)
    try:
        with pytest.raises(wb.RuleError, match="returned 17 in trial 0"):
            fast.run_trials(wb.load_scenario("s3").params(rule="test-events-far", robots=3), 2)
    finally:
        wb.rules.unregister("test-events-far")


@pytest.mark.parametrize("pair", [False, True])
def test_the_loop_refuses_points_beyond_its_limits(pair):
    assert _events.supports(128, 64) and _events.supports(10, 1000) and not _events.supports(129, 10)
    assert not _events.pair(64) and _events.pair(65)
    run, loop = _compile.entry_point("events", _rules.RULE_RANDOM, False, _compile.IDEAL, pair)
    kernel, mkernel = _compile.placeholders()
    out = np.zeros(1, np.int64)
    # sets of robots in one word hold 64 of them, in two 128
    for robots, units in ((129 if pair else 65, np.ones(5)), (10, np.ones(0))):
        status = run(loop, _rules.RULE_RANDOM, kernel, mkernel, np.zeros(0), 1, units, False, np.uint64(1), 0, 1,
                     robots, 3, 3, 2, 3, 150, 3, 10, 600, 1.0, 180.0, False, False, out, out.copy(),
                     np.zeros(1), np.empty(0, np.uint64), np.zeros(2, np.int64), fast._IDEAL)
        assert status == _steps.STATUS_UNSUPPORTED
        assert out[0] == 0  # not run


# -- rules with memory in the event loop ---------------------------------------------

from weaverbots.engines.fast import below  # noqa: E402  (the compiled draw)
from weaverbots.rules.adaptive import ADAPTIVE  # noqa: E402
from weaverbots.rules.memory import (EV_CHOOSE, EV_FULL, EV_GIVE_UP, EV_JOIN,  # noqa: E402
                                     EV_OTHERS_JOIN, memory_kernel_rule)


@njit
def _moody(event, t, memory, values, occupancy, state, rule_params):
    """Waits that depend on the robot's history (no first-in-first-out order), choices on its memory.

    memory: joins, others-join events heard, full objects met, last occupancy at a give-up.
    """
    if event == EV_CHOOSE:
        if memory[1] > memory[2]:  # heard company more often than it met full objects: go for the best
            best = 0
            for i in range(values.size):
                if values[i] > values[best]:
                    best = i
            return np.int64(best) if values[best] > 0.0 else below(state, values.size)
        return below(state, values.size)
    if event == EV_JOIN:
        memory[0] += 1.0
        return np.int64(1 + (7 * np.int64(memory[0]) + 3 * occupancy + t) % 41)
    if event == EV_OTHERS_JOIN:
        memory[1] += 1.0
    elif event == EV_FULL:
        memory[2] += 1.0
    elif event == EV_GIVE_UP:
        memory[3] = occupancy
    return np.int64(0)


@pytest.mark.parametrize("changes", [
    {}, {"reset_wait": True}, {"capacity": 2, "n0": 2}, {"capacity": 0, "n0": 4, "reset_wait": True},
    {"layout": "shuffled", "release_interval": 0, "robots": 64}, {"time_limit": 17, "f_time": 1},
])
def test_a_memory_rule_with_its_own_waits_runs_in_the_event_loop(changes, kernels_used):
    memory_kernel_rule("test-events-moody", _moody, size=4, fields=(), replace=True)
    try:
        p = wb.load_scenario("s3").params(**{"rule": "test-events-moody", "robots": 12,
                                             "release_interval": 2, **changes})
        _twin(p, 6, 11)
        assert kernels_used == [("events", _rules.RULE_MEMORY, False)]
    finally:
        wb.rules.unregister("test-events-moody")


@pytest.mark.parametrize("rule", list(ADAPTIVE))
def test_the_adaptive_rules_agree_with_the_general_loop(rule, monkeypatch, kernels_used):
    # the general loop (one step at a time, every robot scanned) on 300 trials
    p = wb.load_scenario("s3").params(rule=rule, robots=12, reset_wait=rule.endswith("wait"))
    draws = np.zeros(300, dtype=np.uint64)
    events = fast.run_trials(p, 300, 5, out_draws=draws)
    monkeypatch.setattr(_events, "supports", lambda robots, n_objects: False)
    scan_draws = np.zeros(300, dtype=np.uint64)
    assert events.equals(fast.run_trials(p, 300, 5, out_draws=scan_draws))
    np.testing.assert_array_equal(draws, scan_draws)
    assert kernels_used == [("events", _rules.RULE_ADAPTIVE, False), ("general", -1, False)]


def test_memory_rules_beyond_64_robots_run_in_the_event_loop_with_pairs(kernels_used):
    """Sets of robots in two words (engines/_robots.py) up to 128 on the field; the general loop beyond."""
    p = wb.load_scenario("s3").params(rule="rvb-wait", robots=65, time_limit=120, release_interval=1)
    _twin(p, 2, 3)
    full = p.replace(robots=128, reset_wait=True, capacity=9, release_interval=0)  # all 128 out at step 0
    assert fast.on_field(full) == 128
    _twin(full, 3, 4)
    _twin(p.replace(robots=129, release_interval=0), 2, 3)
    code = _rules.RULE_ADAPTIVE
    assert kernels_used == [("events", code, False, "pair")] * 2 + [("general", -1, False)]


def test_more_than_64_objects_run_in_the_event_loop_with_wide_sets(kernels_used):
    units = [18.0 if i % 9 == 0 else float(1 + i % 5) for i in range(100)]  # two words, 12 best
    for rule in ("rvb", "exploring", "rvb-adaptive"):
        p = wb.load_scenario("s3").params(rule=rule, robots=24, state_units=units, n0=2, layout="shuffled",
                                          time_limit=1500)
        got = _twin(p, 3, 5)
        assert got.success.all(), rule
    assert [used[0] for used in kernels_used] == ["events"] * 3 and all(used[2] for used in kernels_used)
