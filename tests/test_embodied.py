"""The embodied world: its ideal configuration is the discrete model; its physics is deterministic and sane."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.embodied import EmbodiedParams, ideal, register_sensor, run_trial, run_trials, trace_trial
from weaverbots.embodied.geometry import leaf_of
from weaverbots.embodied.validation import POINTS, same_trials, validate
from weaverbots.errors import ParameterError, RuleError
from weaverbots.model import State, TrialBatch

UNITS12 = [1] * 6 + [4] * 5 + [8]


def real(rule="rvb", robots=8, **changes) -> EmbodiedParams:
    """A physical point on the 12-sector leaf, short enough for a test."""
    changes.setdefault("time_limit", 150)
    return EmbodiedParams(state_units=UNITS12, rule=rule, robots=robots, **changes)


# -- the ideal configuration is the discrete model --------------------------------------

TWIN_CASES = [
    dict(scenario="s1", rule="rvb", robots=12),
    dict(scenario="s3", rule="exploring", robots=10),
    dict(scenario="s4", rule="rvb-wait", robots=12),
    dict(scenario="s2", rule="rvb-adaptive", robots=10, reset_wait=True),
    dict(scenario="s1", rule="exploring", robots=14, layout="shuffled", release_interval=0),
    dict(scenario="s4", rule="rvb", robots=9, rvb_on_equal=True, n0=4, capacity=5, w_time=60),
    dict(scenario="leaf2", rule="local", robots=6, s_time=3, f_time=1, b_time=5, capacity=0),
]


@pytest.mark.parametrize("case", TWIN_CASES, ids=lambda c: f"{c['scenario']}-{c['rule']}-{c['robots']}")
def test_the_ideal_world_is_the_discrete_model_trial_for_trial(case):
    """Same stream, same trial: outcome, time, sector and draws, on 20 streams per case (memory rules,
    reset_wait, a shuffled layout, unlimited capacity and other durations among the cases)."""
    case = dict(case)
    params = wb.load_scenario(case.pop("scenario")).params(**case)
    assert same_trials(params, [1000 + 7919 * k for k in range(20)]) == []


@pytest.mark.slow
def test_ideal_completion_rates_agree_with_the_discrete_models():
    """The issue's validation: 8 points (s1, s3; exploring, rvb; 8, 16 robots), 100 ideal trials and
    2000 discrete ones each, every world on its own seeds (seed 0). Tolerance: the Newcombe interval of
    each difference, simultaneous at 95% over the 8 points, contains 0."""
    rows = validate(trials=100, discrete_trials=2000, seed=0)
    assert [(r.scenario, r.rule, r.robots) for r in rows] == list(POINTS)
    assert len(rows) >= 8
    bad = [(r.scenario, r.rule, r.robots, round(r.difference, 3)) for r in rows if not r.agrees]
    assert bad == []
    # and the two worlds' rates are not trivially equal: the comparison has something to compare
    assert len({round(r.discrete_rate, 2) for r in rows}) > 4


# -- determinism --------------------------------------------------------------------------


def test_a_trial_run_again_has_the_same_trajectory_bit_for_bit():
    p = real(robots=8)
    a, b = trace_trial(p, seed=3, trial=2), trace_trial(p, seed=3, trial=2)
    assert a.steps > 50 and a.physics_steps > 50
    for name in ("ticks", "state", "target", "x", "y", "heading", "occupancy", "value"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.events == b.events
    # recording frames changes nothing, and run_trial is that very trial
    bare = trace_trial(p, seed=3, trial=2, frame_seconds=None)
    assert bare.events == a.events and bare.result == a.result == run_trial(p, seed=3, trial=2)


def test_a_points_trials_do_not_depend_on_how_they_are_split():
    p = real(robots=6, time_limit=80)
    whole = run_trials(p, 4, seed=5)
    parts = TrialBatch.concat([run_trials(p, 3, seed=5, first=1), run_trials(p, 1, seed=5, first=0)])
    assert whole.equals(parts)


def test_embodied_points_run_in_sweeps_and_are_stored(tmp_path):
    from weaverbots.experiments import run_sweep

    pts = [("leaf12", real(robots=r, time_limit=60)) for r in (3, 4)]
    first = run_sweep(pts, 3, seed=1, store=tmp_path / "s", engine="embodied", workers=1)
    again = run_sweep(pts, 3, seed=1, store=tmp_path / "s", engine="embodied", workers=1)
    assert list(first.engine) == ["embodied", "embodied"] and list(again.reused) == [True, True]
    assert list(again.successes) == list(first.successes)
    direct = run_trials(pts[1][1], 3, seed=1)
    assert int(direct.success.sum()) == int(first.successes[1])


def test_an_embodied_point_runs_on_its_engine_only():
    p = real(robots=3, time_limit=20)
    with pytest.raises(ParameterError, match="engine"):
        wb.run_trials(p, 1, engine="fast")
    with pytest.raises(ParameterError, match="engine"):
        wb.run_trials(p.model_params(), 1, engine="embodied")
    assert wb.run_trials(p, 1, engine="embodied").equals(run_trials(p, 1))


def test_the_seed_of_an_embodied_point_is_not_its_discrete_twins():
    p = wb.load_scenario("s1").params(rule="rvb", robots=8)
    e = ideal(p)
    assert e.canonical_json() != p.canonical_json() and '"embodied":' in e.canonical_json()
    assert e.model_params() == p


# -- geometry: room emerges from the edge's length -------------------------------------------


def test_a_sectors_room_is_its_edge_over_a_robots_width():
    p = real()
    leaf = leaf_of(p)
    assert leaf.slots == (3,) * 12  # 0.471 m of edge, 0.12 m a robot
    assert math.isclose(sum(leaf.arc), 2 * math.pi * 0.9, rel_tol=1e-4)
    assert leaf_of(EmbodiedParams(state_units=[1] * 15, rule="rvb", robots=3)).slots == (3,) * 15
    assert leaf_of(real(robot_radius=0.09)).slots == (2,) * 12
    ellipse = leaf_of(real(leaf_a=1.2, leaf_b=0.7))
    assert len(set(ellipse.slots)) > 1  # the long sides hold more than the ends
    # a gripping robot's centre stands inside the edge by its radius and reach
    g = leaf.slot_goal[0, :3]
    assert np.allclose(np.hypot(g[:, 0], g[:, 1]), 0.9 - 0.07)


def test_robots_bump_but_never_pass_through_each_other_and_grip_the_edge():
    """At a 0.25 s step two robots meeting at full speed overlap for a step (the positions move before
    Chipmunk resolves the contact) by less than what they close in one step (2 x 0.15 m/s x 0.25 s), and
    no overlap of more than 2 cm lasts beyond the next two steps."""
    tr = trace_trial(real(robots=12, time_limit=200), seed=2, frame_seconds=0.25)
    p, leaf = tr.params, leaf_of(tr.params)
    d = np.hypot(tr.x[:, :, None] - tr.x[:, None, :], tr.y[:, :, None] - tr.y[:, None, :])
    d[:, np.arange(p.robots), np.arange(p.robots)] = np.inf
    overlap = 2 * p.robot_radius - np.nan_to_num(d, nan=np.inf)
    assert overlap.max() < 2 * p.wheel_speed * p.physics_dt
    deep = overlap > 0.02
    assert not (deep[2:] & deep[1:-1] & deep[:-2]).any()
    on = tr.state > 0
    assert np.all(np.hypot(tr.x[on], tr.y[on]) < 0.9)  # on the leaf
    assert np.all(tr.occupancy <= np.array(leaf.slots))
    w = tr.state == State.W
    assert w.any()
    grip = np.hypot(tr.x[w], tr.y[w]) + p.robot_radius + p.gripper_reach
    assert np.allclose(grip, 0.9, atol=1e-9)  # the gripper on the edge, at its slot
    kinds = {e.kind for e in tr.events}
    assert {"release", "choose", "drive", "room", "join", "home"} <= kinds


# -- the sensor-model hook ---------------------------------------------------------------


class Doubling:
    """Reads every height twice as high, and draws once per scan."""

    def perceive(self, scan, rng, params):
        rng.random()
        return 2.0 * scan.values


def test_a_sensor_model_changes_what_the_rule_is_given_and_draws_from_the_trials_stream():
    seen = []

    def recording(values, rng, params):
        seen.append(values.copy())
        return 0

    wb.register_rule("test-recording", recording, replace=True)
    register_sensor("test-doubling", Doubling(), replace=True)
    base = dict(rule="test-recording", robots=6, time_limit=120)
    exact = trace_trial(real(**base), seed=4, frame_seconds=None)
    n = len(seen)
    doubled = trace_trial(real(sensor="test-doubling", **base), seed=4, frame_seconds=None)
    assert n > 3 and len(seen) > n
    assert np.array_equal(seen[n + 3], 2 * seen[3])  # the same trial up to there: twice the heights
    assert doubled.result.draws == exact.result.draws + len(seen) - n


# -- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize("changes, field", [
    (dict(robot_radius=0.5), "robot_radius"),
    (dict(robot_radius=0.3), "robot_radius"),
    (dict(wheel_speed=-0.1), "wheel_speed"),
    (dict(wheel_accel=0.0), "wheel_accel"),
    (dict(physics_dt=0.3), "physics_dt"),
    (dict(capacity=3), "capacity"),
    (dict(f_time=5), "f_time"),
    (dict(sensor="nope"), "sensor"),
    (dict(ideal=True, wheel_speed=1.0), "wheel_speed"),
    (dict(leaf_a=float("nan")), "leaf_a"),
])
def test_bad_physical_parameters_are_refused_naming_the_field(changes, field):
    with pytest.raises(ParameterError) as info:
        real(**changes)
    assert info.value.field == field


@pytest.mark.parametrize("sectors, radius, field", [(200, 0.05, "state_units"), (12, 0.3, "robot_radius"),
                                                   (40, 0.3, "robot_radius")])
def test_a_robot_too_wide_for_its_sector_names_what_to_change(sectors, radius, field):
    # Too many sectors for a robot that fits the paper's 12 is the sectors' count; a robot too wide
    # for even those is its radius.
    with pytest.raises(ParameterError, match="fits a robot|fits a sector") as info:
        EmbodiedParams(state_units=[1] * sectors, rule="rvb", robots=3, robot_radius=radius)
    assert info.value.field == field
    if field == "state_units":
        assert info.value.value == "200 sectors" and "the paper's 12 fit" in str(info.value)


def test_a_leaf_with_no_sector_is_refused():
    with pytest.raises(ParameterError, match="state_units"):
        EmbodiedParams(state_units=[], rule="rvb", robots=3)


def test_a_rule_that_returns_no_sector_is_an_error():
    wb.register_rule("test-none", lambda values, rng, params: None, replace=True)
    with pytest.raises(RuleError, match="returned None"):
        run_trial(real(rule="test-none", robots=2, time_limit=20))


def test_embodied_sweeps_never_run_in_threads():
    from weaverbots.experiments.execution import choose_backend

    assert choose_backend("embodied", 2, None, ["rvb", "rvb-wait"]) == "processes"  # a packaged rule is known there
    wb.register_rule("test-in-process", lambda values, rng, params: 0, replace=True)
    assert choose_backend("embodied", 2, None, ["test-in-process"]) == "serial"
    assert choose_backend("reference", 2, None, ["test-in-process"]) == "threads"  # the reference engine, as before


def test_trials_run_from_several_threads_take_turns_and_give_the_same_outcomes():
    import concurrent.futures as cf

    p = real(robots=5, time_limit=60)
    alone = [run_trials(p, 2, seed=s) for s in range(4)]
    with cf.ThreadPoolExecutor(2) as pool:
        together = list(pool.map(lambda s: run_trials(p, 2, seed=s), range(4)))
    assert all(a.equals(b) for a, b in zip(alone, together))


_GC_STRESS = """
import concurrent.futures as cf, gc
gc.set_threshold(20, 2, 2)  # the cycle collector runs often, in whichever thread allocates
import weaverbots as wb
from weaverbots.embodied import EmbodiedParams
from weaverbots.embodied.engine import run_trials
p = EmbodiedParams.from_model(wb.load_scenario("s3").params(rule="rvb", robots=5, time_limit=40))
with cf.ThreadPoolExecutor(2) as pool:
    list(pool.map(lambda s: run_trials(p, 3, seed=s), range(30)))
print("ok")
"""


@pytest.mark.slow
def test_trials_in_two_threads_survive_the_cycle_collector():
    """pymunk's finalizers run where the collector runs: a finished trial's world is emptied first.

    Before World.close this crashed the process 3 times in 3 (a body's
    finalizer in one thread, its space's in the other, both inside Chipmunk).
    """
    out = subprocess.run([sys.executable, "-c", _GC_STRESS], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "ok"
