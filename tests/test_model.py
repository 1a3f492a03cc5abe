"""The robot state machine, capacity, release, completion: hand-checked timelines
(MODEL.md sections 2-4). Traces record the situation at the end of each step."""

from __future__ import annotations

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.model import leaf_layout, lay_out
from weaverbots.rng import TrialRandom


def P(**kw):
    base = dict(state_units=[1, 2], rule="test-always0", robots=1)
    base.update(kw)
    return wb.Params(**base)


def letters(trace, robot):
    return "".join("-SFWB"[c] for c in trace.state[:, robot])


def test_leaf_layout_matches_model_example():
    assert leaf_layout([1] * 7 + [4] * 7 + [8]) == [1, 1, 1, 1, 4, 4, 4, 8, 4, 4, 4, 4, 1, 1, 1]


def test_leaf_layout_small_cases():
    assert leaf_layout([5]) == [5]
    assert leaf_layout([2, 1]) == [1, 2]
    assert leaf_layout([3, 1, 2]) == [1, 3, 2]


def test_given_and_shuffled_layouts():
    p = P(state_units=[3, 1, 2], layout="given")
    assert lay_out(p, TrialRandom(0)).tolist() == [3, 1, 2]
    ps = P(state_units=list(range(1, 11)), layout="shuffled")
    perms = {tuple(lay_out(ps, TrialRandom(k)).tolist()) for k in range(50)}
    assert len(perms) > 45  # a fresh permutation for (nearly) every stream
    assert all(sorted(pm) == list(range(1, 11)) for pm in perms)


def test_single_robot_full_cycle_timings():
    # One robot, n0 = 2: never finishes, so it cycles S F W B with exact timings.
    tr = wb.trace_trial(P(n0=2, capacity=0, layout="given", time_limit=400), seed=0)
    s = letters(tr, 0)
    # released at 0: S during 0..1 (decides at 1), F 2..4 (arrives at 4)
    assert s[0] == "S" and tr.timer[0, 0] == 1
    assert s[1] == "F" and tr.timer[1, 0] == 0  # decided at step 1
    assert s[2:4] == "FF" and tr.timer[3, 0] == 2
    assert s[4] == "W" and tr.occupancy[4, 0] == 1 and tr.occupancy[3, 0] == 0
    # waits w_time = 150 steps after arriving: gives up at step 154
    assert s[5:154] == "W" * 149 and tr.timer[153, 0] == 149
    assert s[154] == "B" and tr.occupancy[154, 0] == 0
    # B during 155..157, back in S at the end of 157, decides again at 159
    assert s[155:158] == "BBS"
    assert s[158:160] == "SF"
    assert [d[0] for d in tr.decisions][:3] == [1, 159, 317]
    assert tr.steps == 400 and not tr.result.success


def test_durations_are_parameters():
    tr = wb.trace_trial(P(n0=2, s_time=1, f_time=2, w_time=5, b_time=4, time_limit=40), seed=0)
    s = letters(tr, 0)
    # decide at 0; F 1..2 (arrive 2); W until 2+5=7; B 8..11; S at 11, decide 12
    assert s[:13] == "FFWWWWWBBBBSF"


def test_release_schedule():
    tr = wb.trace_trial(P(robots=4, n0=5, capacity=0, release_interval=10, time_limit=60), seed=0)
    for r in range(4):
        s = letters(tr, r)
        assert s[: 10 * r] == "-" * (10 * r)
        assert s[10 * r] == "S"


def test_release_interval_zero_releases_all_at_once():
    tr = wb.trace_trial(P(robots=5, n0=6, capacity=0, release_interval=0, time_limit=10), seed=0)
    assert set(tr.state[0].tolist()) == {wb.State.S}


def test_capacity_turns_robots_back():
    # Four robots released together all choose object 0 at step 1 and arrive at 4.
    p = P(robots=4, n0=3, capacity=3, release_interval=0, time_limit=20, layout="given")
    tr = wb.trace_trial(p, seed=0)
    assert tr.occupancy[4, 0] == 3
    assert letters(tr, 3)[4] == "B"  # the fourth found it full and turned back
    assert [letters(tr, r)[4] for r in range(3)] == ["W"] * 3


def test_capacity_zero_is_unlimited():
    p = P(robots=4, n0=5, capacity=0, release_interval=0, time_limit=20, layout="given")
    tr = wb.trace_trial(p, seed=0)
    assert tr.occupancy[4, 0] == 4


def test_completion_time_at_best_object():
    # Three robots go to object 1 (the best, unit 2) arriving at 4, 14, 24.
    p = P(rule="test-always1", robots=3, n0=3, layout="given")
    res = wb.run_trial(p, seed=0)
    assert (res.success, res.time, res.finished_at, res.finished_unit) == (True, 25, 1, 2.0)


def test_completion_needs_the_best_object():
    p = P(rule="test-always0", robots=3, n0=3, layout="given", time_limit=100)
    res = wb.run_trial(p, seed=0)
    assert not res.success and res.time is None and res.finished_at == -1


def test_completion_counts_only_simultaneous_work():
    # w_time shorter than the release gap: robot 0 (arrived at 4) has left by the
    # time robot 1 arrives at 14. (time_limit 16 stops robot 0's second visit at 17.)
    p = P(rule="test-always1", robots=3, n0=2, layout="given", w_time=5, time_limit=16)
    assert not wb.run_trial(p).success
    assert wb.run_trial(p.replace(time_limit=30)).time == 18  # robot 0 back at 17
    assert wb.run_trial(p.replace(w_time=12)).time == 15  # overlap from 14


def test_give_up_happens_before_the_completion_test():
    # Robot 0 arrives at 4, gives up at 4 + w_time; robot 1 arrives at 14.
    # With w_time = 10 robot 0 leaves in step 14, the step robot 1 arrives:
    # robot 0 (lower index) gives up first, then robot 1 arrives: no overlap.
    p = P(rule="test-always1", robots=2, n0=2, layout="given", w_time=10, time_limit=22)
    assert not wb.run_trial(p).success
    assert wb.run_trial(p.replace(w_time=11)).time == 15


def test_reset_wait_restarts_the_wait_of_those_waiting():
    p = P(robots=2, n0=3, capacity=0, layout="given", time_limit=200)
    plain = wb.trace_trial(p)
    reset = wb.trace_trial(p.replace(reset_wait=True))
    # Robot 0 arrives at 4; robot 1 joins it at 14.
    assert letters(plain, 0)[154] == "B"  # 4 + 150
    assert letters(reset, 0)[154] == "W"
    assert reset.timer[14, 0] == 0 and plain.timer[14, 0] == 10
    assert letters(reset, 0)[164] == "B"  # restarted at 14: 14 + 150
    assert letters(reset, 1)[164] == "B"


def test_time_limit_bounds_the_trial():
    p = P(robots=2, n0=3, time_limit=37)
    tr = wb.trace_trial(p)
    assert tr.steps == 37 and not tr.result.success


def test_decisions_see_the_snapshot_of_the_step_start():
    """A robot deciding in the step another robot arrives does not see the arrival.

    Robot 0 decides at step 1 and arrives at 4; robot 1, released at 3,
    decides at 4; robot 2, released at 6, decides at 7, the step robot 1
    arrives. Each decision sees the values as they were when its step began.
    """
    seen = []

    def record_and_go_to_5(values, rng, params):
        seen.append(values.copy())
        return 5

    wb.register_rule("test-record", record_and_go_to_5, replace=True)
    try:
        p = wb.Params(state_units=[1.0] * 4 + [3.0] + [2.0] * 3, rule="test-record", robots=3,
                      release_interval=3, n0=4, capacity=0, time_limit=9, layout="given")
        tr = wb.trace_trial(p)
    finally:
        wb.rules.unregister("test-record")
    assert [(t, r) for t, r, _ in tr.decisions] == [(1, 0), (4, 1), (7, 2)]
    assert tr.occupancy[4, 5] == 1 and tr.occupancy[7, 5] == 2  # the arrivals happened
    assert not seen[0].any() and not seen[1].any()  # robot 0's arrival at 4 unseen at 4
    assert seen[2].tolist() == [0.0] * 5 + [2.0] + [0.0] * 2  # robot 1's at 7 unseen at 7


def test_same_step_arrivals_are_unseen_by_both_engines():
    """With ``local``, a robot seeing a lifted object goes there; one deciding in the
    arrival's step picks at random, in both engines."""
    p = wb.Params(state_units=[1.0] * 29 + [2.0], rule="local", robots=3, release_interval=3,
                  n0=3, capacity=0, time_limit=9, layout="given")
    followed_blind = 0
    for seed in range(60):
        first, second, third = (d[2] for d in wb.trace_trial(p, seed).decisions)
        assert third == first  # at step 7 robot 0's object is lifted: local goes there
        followed_blind += second == first  # at step 4 nothing was lifted yet: 1 in 30
    assert followed_blind < 12  # about 2 expected; 60 if the arrival were seen
    from weaverbots.engines import fast, reference

    q = p.replace(time_limit=600, n0=2, robots=12, w_time=20)  # release 3 apart: many such steps
    a, b = fast.run_trials(q, 40, 1), reference.run_trials(q, 40, 1)
    assert a.equals(b) and a.success.sum() >= 4


def test_values_are_units_times_occupancy():
    p = wb.load_scenario("s3").params(rule="rvb", robots=12)
    tr = wb.trace_trial(p, seed=5)
    np.testing.assert_array_equal(tr.value, tr.occupancy * tr.state_units[None, :])


def test_trial_result_of_run_trial_equals_trace():
    p = wb.load_scenario("s1").params(rule="exploring", robots=10)
    for seed in range(5):
        assert wb.run_trial(p, seed) == wb.trace_trial(p, seed).result
