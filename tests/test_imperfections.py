"""The imperfections of real robots (issue 21, docs/imperfections.md): defaults, definitions, directions."""

from __future__ import annotations

import math

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.cli import main
from weaverbots.engines import reference, run_trials
from weaverbots.engines.reference import lifetimes, simulate_trial, trace_trial
from weaverbots.engines.sensing import in_range, offsets_from, perceive
from weaverbots.errors import ParameterError
from weaverbots.model import State
from weaverbots.params import IMPERFECTIONS, defaults
from weaverbots.rng import RobotRandom, TrialRandom, point_seed_of, trial_key
from weaverbots.rules import registry
from weaverbots.rules.builtin import choose_rvb

S1 = wb.load_scenario("s1")

#: A value away from the default for each imperfection (fail_mode needs a fail_rate).
AWAY = {"sense_noise": dict(sense_noise=0.3), "sense_step": dict(sense_step=2.0),
        "sense_threshold": dict(sense_threshold=3.0), "sense_range": dict(sense_range=90.0),
        "heading_noise": dict(heading_noise=10.0), "rng_bits": dict(rng_bits=8), "rng_bias": dict(rng_bias=1.0),
        "fail_rate": dict(fail_rate=0.01), "fail_mode": dict(fail_rate=0.01, fail_mode="leave"),
        "reshuffle_at": dict(reshuffle_at=100)}


def _p(**kw):
    return S1.params(**{"rule": "rvb", "robots": 12, **kw})


def _keys(p, n, seed=0):
    pseed = point_seed_of(p, seed)
    return [trial_key(pseed, i) for i in range(n)]


# --- the seed material: at the defaults nothing changes -----------------------------------------


def test_every_imperfection_stays_out_of_the_seed_at_its_default_and_enters_it_away():
    assert set(AWAY) == set(IMPERFECTIONS)
    ideal = _p()
    explicit = _p(**{name: defaults()[name] for name in IMPERFECTIONS})
    assert explicit.canonical_json() == ideal.canonical_json() and not explicit.imperfect
    for name, kw in AWAY.items():
        q = _p(**kw)
        assert f'"{name}":' in q.canonical_json() and q.imperfect, name
        assert point_seed_of(q, 0) != point_seed_of(ideal, 0)


@pytest.mark.slow
def test_level_zero_of_every_degradation_is_the_ideal_point_with_its_rows():
    from weaverbots.robustness.plan import DEGRADATIONS

    ideal = _p()
    rows = run_trials(ideal, 40, seed=3, engine="reference")
    for d in DEGRADATIONS:
        assert d.levels[0] == defaults()[d.parameter] and d.changes(d.levels[0]) == {}, d.name
        level0 = _p(**{d.parameter: d.levels[0]})
        assert level0.canonical_json() == ideal.canonical_json(), d.name
        assert run_trials(level0, 40, seed=3, engine="reference").equals(rows), d.name


@pytest.mark.parametrize("name,value,says", [
    ("sense_noise", -0.1, "allowed: a finite number >= 0"),
    ("sense_step", math.inf, "allowed: a finite number >= 0"),
    ("sense_threshold", -1, "allowed: a finite number >= 0"),
    ("heading_noise", -5, "allowed: degrees in [0, 360]"),
    ("heading_noise", 361, "allowed: degrees in [0, 360]"),
    ("rng_bias", -1, "allowed: a finite number >= 0"),
    ("sense_range", 0, "allowed: degrees in (0, 180]"),
    ("sense_range", 181, "allowed: degrees in (0, 180]"),
    ("rng_bits", 17, "allowed: 0 (a full double) or 1..16 bits"),
    ("rng_bits", -1, "allowed: an integer >= 0"),
    ("fail_rate", 1.0, "allowed: a probability per robot and step in [0, 1)"),
    ("fail_mode", "explode", "allowed: stop, leave"),
    ("reshuffle_at", -3, "allowed: an integer >= 0"),
    ("heading_noise", math.nan, "allowed: a number, not NaN"),
    ("sense_noise", "nan", "allowed: a number, not NaN"),
])
def test_bad_values_are_refused_naming_field_value_and_what_is_allowed(name, value, says):
    with pytest.raises(ParameterError, match=name) as info:
        _p(**{name: value})
    assert says in str(info.value)


def test_a_point_runs_in_the_loop_its_imperfections_need():
    """The event loop of a robot's senses alone holds no code of the breakdowns and the leaf's turn (which
    its every step would visit); a point with either takes the loop with all of them; beyond 64 robots on
    the field, the event loop's sets of robots take two words, and beyond 128 the general loop has one form
    for every imperfection."""
    from weaverbots.engines import _compile, fast

    p = S1.params(rule="rvb", robots=12)
    assert fast._loop_key(p, 3) == ("events", 3, False, _compile.IDEAL, False)
    for kw in (dict(sense_noise=0.1), dict(sense_step=1.0), dict(sense_threshold=2.0), dict(sense_range=90.0),
               dict(heading_noise=5.0), dict(rng_bits=4), dict(rng_bias=0.5)):
        assert fast._loop_key(p.replace(**kw), 3) == ("events", 3, False, _compile.SENSES, False), kw
    for kw in (dict(fail_rate=1e-3), dict(fail_rate=1e-3, fail_mode="leave"), dict(reshuffle_at=100),
               dict(reshuffle_at=100, rng_bits=4)):
        assert fast._loop_key(p.replace(**kw), 3) == ("events", 3, False, _compile.ANY, False), kw
    crowd = p.replace(robots=100, release_interval=1)  # 100 robots on the field
    assert fast._loop_key(crowd.replace(rng_bits=4), 3) == ("events", 3, False, _compile.SENSES, True)
    assert fast._loop_key(crowd, 3) == ("events", 3, False, _compile.IDEAL, True)
    crowd = crowd.replace(robots=129)
    assert fast._loop_key(crowd.replace(rng_bits=4), 3) == ("general", -1, False, _compile.ANY, False)
    assert fast._loop_key(crowd, 3) == ("general", -1, False, _compile.IDEAL, False)
    assert [_compile.cache_name("events", 3, False, k) for k in (0, 1, 2)] == [
        "run_events.c3.one.ideal", "run_events.c3.one.senses", "run_events.c3.one.imperfect"]
    assert _compile.cache_name("events", 3, False, 0, True) == "run_events.c3.one.ideal.pair"


def test_a_fail_mode_without_breakdowns_is_refused():
    with pytest.raises(ParameterError, match="fail_mode.*unless fail_rate > 0"):
        _p(fail_mode="leave")


def test_a_rule_with_its_own_compiled_draws_refuses_the_timer():
    from numba import njit

    from weaverbots.rules.compiled import kernel_rule

    @njit
    def first(values, state, alpha, ke_base, rvb_on_equal):
        return 0

    name = "imperfections-first"
    kernel_rule(name, first, replace=True)
    try:
        with pytest.raises(ParameterError, match="rng_bits.*draws from the stream itself"):
            _p(rule=name, rng_bits=8)
        assert _p(rule=name, heading_noise=5.0).imperfect  # the body's error applies to any rule
    finally:
        registry.unregister(name)


@pytest.mark.parametrize("sets", ["sense_noise=-1", "rng_bits=17", "fail_rate=1", "sense_range=0",
                                  "fail_mode=explode"])
def test_bad_input_on_the_command_line_is_one_error_line_and_nothing_written(tmp_path, capsys, sets):
    out = tmp_path / "store"
    assert main(["sweep", "--scenario", "s1", "--rule", "rvb", "--robots", "12", "--trials", "5",
                 "--set", sets, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    name = sets.split("=")[0]
    assert err.startswith(f"error: {name}") and err.count("\n") == 1 and "allowed" in err, err
    assert not out.exists()


# --- the sensor --------------------------------------------------------------------------------


def test_the_exact_sensor_returns_the_snapshot_itself_and_draws_nothing():
    v = np.array([0.0, 2.0, 4.0])
    rng = TrialRandom(1)
    assert perceive(v, rng, _p()) is v and rng.draws == 0


def test_sensor_noise_is_a_log_normal_factor_of_median_one_on_lifted_objects_only():
    """Fixed seed; tolerance 0.03 on the log-factor's sigma (0.5) and mean (0) over 4000 x 2 draws."""
    p = _p(sense_noise=0.5)
    v = np.array([0.0, 3.0, 0.0, 8.0])
    rng = TrialRandom(7)
    logs = []
    for _ in range(4000):
        out = perceive(v, rng, p)
        assert out[0] == 0.0 and out[2] == 0.0
        logs.append(np.log(out[[1, 3]] / v[[1, 3]]))
    logs = np.array(logs)
    assert rng.draws == 8000  # one normal per lifted object and scan
    assert abs(logs.mean()) < 0.03 and abs(logs.std() - 0.5) < 0.03


def test_the_sensor_rounds_then_thresholds_and_an_unseen_lift_reads_zero():
    v = np.array([1.0, 4.0, 8.0, 12.0, 0.0])
    assert list(perceive(v, None, _p(sense_step=4.0))) == [0.0, 4.0, 8.0, 12.0, 0.0]
    assert list(perceive(v, None, _p(sense_step=8.0))) == [0.0, 8.0, 8.0, 16.0, 0.0]  # half-way rounds up
    assert list(perceive(v, None, _p(sense_threshold=8.0))) == [0.0, 0.0, 8.0, 12.0, 0.0]


def test_the_sensor_range_is_inclusive_and_circular():
    n = 15  # 24 degrees apart: 72 degrees is 3 spacings
    seen = [i for i in range(n) if in_range(i - 1, n, 72.0)]
    assert seen == [0, 1, 2, 3, 4, 13, 14]
    v = np.arange(1.0, n + 1)
    out = perceive(v, None, _p(sense_range=72.0), offsets_from(1, n))
    assert list(np.flatnonzero(out)) == seen


def test_a_threshold_above_every_value_makes_exploring_the_random_rule_trial_for_trial():
    """Every value reads 0, so exploring goes to a random unlifted object, i.e. any object: below(N)."""
    explore, rand = _p(rule="exploring", sense_threshold=1e9), _p(rule="random", sense_threshold=1e9)
    for key in _keys(explore, 30):
        a, b = simulate_trial(explore, TrialRandom(key)), simulate_trial(rand, TrialRandom(key))
        assert a == b


# --- the body and the timer --------------------------------------------------------------------


def test_rvb_turns_once_with_its_error_and_other_choices_get_the_bodys():
    values = np.array([0.0, 1.0, 0.0, 8.0, 0.0, 0.0, 0.0, 0.0])
    p = _p(heading_noise=30.0)
    stream, copy = TrialRandom(5), TrialRandom(5)
    src = RobotRandom(stream, heading_sigma=30.0)
    g = choose_rvb(values, src, p)
    assert src.aimed and stream.draws == 2  # theta_e, then the error (no tie)
    theta = (2 * copy.random() - 1) * 180.0 / 8.0
    k = math.floor(3 + (theta + 30.0 * copy.normal()) * 8 / 360 + 0.5) % 8
    assert g == k


def test_a_huge_turning_error_sends_local_anywhere():
    """Fixed seed: with sigma 360 degrees (the most allowed) local's targets spread over more objects
    than without (it goes to the one lifted object without error)."""
    p = _p(rule="local", heading_noise=360.0)
    tr = trace_trial(p, seed=1)
    ideal = trace_trial(_p(rule="local"), seed=1)
    assert len({g for _, _, g in tr.decisions}) > len({g for _, _, g in ideal.decisions})


def test_a_one_bit_timer_gives_two_numbers_and_a_skew_favours_low_ones():
    a = RobotRandom(TrialRandom(3), bits=1)
    assert {a.random() for _ in range(200)} == {0.0, 0.5}
    skew = RobotRandom(TrialRandom(9), bias=3.0)
    u = np.array([skew.random() for _ in range(20000)])
    assert abs(u.mean() - 1 / (2 + 3.0)) < 0.01  # E[u**4] = 1/5; fixed seed, tolerance 0.01
    ties = np.bincount([skew.below(4) for _ in range(4000)], minlength=4)
    assert ties[0] > ties[1] > ties[2] > ties[3]


@pytest.mark.slow
def test_sixteen_bits_are_the_firmwares_timer_number_for_number_and_trial_for_trial():
    from weaverbots.engines import hil
    from weaverbots.firmware.generate import Timer16

    mine, theirs = RobotRandom(TrialRandom(11), bits=16), Timer16(TrialRandom(11))
    for k in (1, 2, 3, 7, 15, 1000):
        for _ in range(50):
            assert mine.below(k) == theirs.below(k)
            assert mine.random() == theirs.random()
    for rule in ("exploring", "rvb"):
        p = _p(rule=rule)
        batch, _ = hil.run_timer16_trials(p, 25, seed=4)
        p16 = p.replace(rng_bits=16)
        for i, key in enumerate(_keys(p, 25, seed=4)):
            res = simulate_trial(p16, TrialRandom(key))
            assert (res.success, res.time or -1) == (batch.success[i], batch.time[i]), (rule, i)


# --- breakdowns --------------------------------------------------------------------------------


def _broken_at(p, seed, trial):
    return lifetimes(p, reference.trial_stream(p, seed, trial))  # leaf: the lifetimes are the first draws


def test_a_robot_stopped_in_w_holds_its_object_for_ever_and_counts():
    p = _p(fail_rate=0.01, fail_mode="stop", w_time=40)
    pinned = 0
    for trial in range(6):
        tr = trace_trial(p, seed=2, trial=trial)
        broken = _broken_at(p, 2, trial)
        for r, t in enumerate(broken):
            if t < tr.steps and t > 0 and tr.state[t - 1, r] == State.W:  # in W when it broke down
                g = tr.target[t - 1, r]
                assert (tr.state[t:, r] == State.W).all() and (tr.target[t:, r] == g).all()
                assert (tr.occupancy[t:, g] >= 1).all()
                pinned += 1
        # N_i is exactly the robots in W at i, stopped ones included
        for t in range(tr.steps):
            w = tr.state[t] == State.W
            assert (np.bincount(tr.target[t][w], minlength=p.n_objects) == tr.occupancy[t]).all()
    assert pinned >= 3


def test_a_robot_that_leaves_is_gone_and_never_counted():
    p = _p(fail_rate=0.01, fail_mode="leave")
    left = 0
    for trial in range(6):
        tr = trace_trial(p, seed=2, trial=trial)
        broken = _broken_at(p, 2, trial)
        for r, t in enumerate(broken):
            if t < tr.steps:
                assert (tr.state[t:, r] == 0).all() and (tr.target[t:, r] == -1).all()
                left += 1
        for t in range(tr.steps):
            w = tr.state[t] == State.W
            assert (np.bincount(tr.target[t][w], minlength=p.n_objects) == tr.occupancy[t]).all()
        if tr.result.success:  # the n0 robots at the finish are all alive
            t = tr.steps - 1
            at = (tr.state[t] == State.W) & (tr.target[t] == tr.result.finished_at)
            assert all(broken[r] > t for r in np.flatnonzero(at))
    assert left >= 10


@pytest.mark.slow
def test_breakdowns_lower_the_completion_rate():
    """Fixed seed, 150 trials: rvb on s1 loses more than 0.2 of its rate at fail_rate 0.01 either way."""
    base = run_trials(_p(), 150, seed=1, engine="reference").success.mean()
    for mode in ("stop", "leave"):
        broken = run_trials(_p(fail_rate=0.01, fail_mode=mode), 150, seed=1, engine="reference").success.mean()
        assert broken < base - 0.2, mode


def test_lifetimes_are_geometric():
    """P(L = 0) = p and E[L] = (1 - p) / p; 2000 robots, fixed seed, 10% tolerance."""
    p = _p(robots=2000, fail_rate=0.05, release_interval=0, time_limit=10**6)
    life = np.array(lifetimes(p, TrialRandom(5)))
    assert abs((life == 0).mean() - 0.05) < 0.012 and abs(life.mean() / 19.0 - 1) < 0.1


# --- the leaf that turns -----------------------------------------------------------------------


def test_a_reshuffle_moves_the_units_and_the_finish_is_at_a_best_object_after_it():
    p = _p(reshuffle_at=30)
    moved = 0
    for key in _keys(p, 20):
        res = simulate_trial(p, TrialRandom(key))
        assert sorted(res.state_units) == sorted(S1.params(rule="rvb", robots=12).state_units)
        moved += list(res.state_units) != wb.model.leaf_layout(p.state_units)
        if res.success:
            assert res.finished_unit == max(res.state_units)
    assert moved >= 18


def test_the_reshuffle_draws_at_its_step_before_that_steps_decisions():
    """On the same stream, up to the reshuffle step the trial is the ideal one."""
    p, ideal = _p(reshuffle_at=25), _p()
    for key in _keys(p, 5):
        rec, rec0 = reference._Recorder(), reference._Recorder()
        simulate_trial(p, TrialRandom(key), rec)
        simulate_trial(ideal, TrialRandom(key), rec0)
        assert [d for d in rec.decisions if d[0] < 25] == [d for d in rec0.decisions if d[0] < 25]
        assert [r[3].tolist() for r in rec.rows[:25]] == [r[3].tolist() for r in rec0.rows[:25]]


# --- the embodied world perceives through the same model ----------------------------------------


def test_the_embodied_sensor_hook_is_the_same_sensor_model():
    from weaverbots.embodied.config import EmbodiedParams
    from weaverbots.embodied.sensors import IMPERFECT, Scan, perceived, sensor_model

    base = S1.params(rule="rvb", robots=12)
    p = EmbodiedParams.from_model(base, sensor=IMPERFECT, sense_noise=0.4, sense_step=1.0, sense_range=90.0)
    values = np.array([0.0, 1.0, 4.0, 8.0] + [2.0] * 11)
    bearing = (np.arange(15) - 3) % 15 * (2 * np.pi / 15)  # came back facing sector 3
    got = perceived(sensor_model(IMPERFECT), Scan(values, bearing, 0, 5), TrialRandom(2), p)
    want = perceive(values, TrialRandom(2), p, bearing * 15 / (2 * np.pi))
    assert np.array_equal(got, want) and (got[8:13] == 0).all()  # sectors 8..13 out of range
    with pytest.raises(ParameterError, match="sense_noise.*unless sensor=imperfect"):
        EmbodiedParams.from_model(base, sense_noise=0.4)
    with pytest.raises(ParameterError, match="heading_noise.*does not model it"):
        EmbodiedParams.from_model(base, heading_noise=5.0)
    assert '"sense_noise"' not in EmbodiedParams.from_model(base).canonical_json()
