"""The fast engine is the reference engine's twin: identical outcomes, trial for trial.

The reference engine is the naive twin (STYLE.md): every comparison below runs
both engines on the same points and seeds and asserts every trial's success,
time consumption, object and unit finished at are equal.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import threading
import time
import warnings
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numba import config as numba_config, njit

import weaverbots as wb
from weaverbots import rng as pyrng
from weaverbots.engines import _compile, _events, _rules, _steps, fast, reference
from weaverbots.engines.fast import (
    ReferenceFallbackWarning, below, kernel_rule, next_double, next_u64,
)

from strategies import param_sets

# -- the random stream ---------------------------------------------------------


def _keys(count: int, seed: int = 1) -> list[int]:
    r = random.Random(seed)
    edge = [0, 1, 2**63 - 1, 2**63, 2**64 - 1, pyrng.GOLDEN, (2**64 - pyrng.GOLDEN) % 2**64]
    return edge + [r.getrandbits(64) for _ in range(count)]


def test_mix64_and_trial_key_match_rng_py():
    for key in _keys(500):
        assert int(fast.mix64(np.uint64(key))) == pyrng.mix64(key)
        for trial in (0, 1, 7, 2**31, 2**40 + 3):
            assert int(fast.trial_key(np.uint64(key), trial)) == pyrng.trial_key(key, trial)


def test_draws_match_trial_random():
    for key in _keys(300, seed=2):
        py = pyrng.TrialRandom(key)
        state = np.array([key], dtype=np.uint64)
        for j in range(6):
            assert int(next_u64(state)) == py.next_u64()
            assert next_double(state) == py.random()
            for k in (1, 2, 3, 15, 1000, 2**40 + 1):
                assert int(below(state, k)) == py.below(k)
            assert int(state[0]) == py.state


# -- randomly drawn configurations ----------------------------------------------

#: Unit levels: small integers give exact ties of V = U * N across levels
#: (4 * 2 == 8 * 1); 0.1 and 0.3 give the inexact 0.1 * 3 != 0.3.
_LEVELS = [1.0, 2.0, 3.0, 4.0, 8.0, 0.5, 1.5, 0.1, 0.3, 18.0]


def _draw_config(i: int):
    r = random.Random(20261213 + i)
    kind = r.random()
    n_obj = r.choice([1, 2, 3, 5, 8, 15, 15, 15, 20, 31])
    if kind < 0.1:  # many best: all equal
        units = [r.choice(_LEVELS)] * n_obj
    elif kind < 0.2:  # a few best among many
        top = r.choice(_LEVELS)
        units = [top if r.random() < 0.3 else r.choice([u for u in _LEVELS if u < top] or [top])
                 for _ in range(n_obj)]
    else:
        levels = r.sample(_LEVELS, r.randint(1, 5))
        units = [r.choice(levels) for _ in range(n_obj)]
    large = i % 40 == 39
    n0 = r.randint(1, 5)
    capacity = r.choice([0, 0, n0, n0 + 1, n0 + r.randint(2, 6)])
    s_time, f_time = r.randint(1, 5), r.randint(1, 5)
    release = r.choice([0, 1, r.randint(0, 15)])
    # Every configuration can succeed (a failing trial whose dynamics are wrong
    # still shows in its draws, but one that can never succeed tests less): the
    # first n0 robots, released (n0 - 1) * release apart, could all be waiting
    # at the best object by step (n0 - 1) * release + s_time + f_time.
    earliest = (n0 - 1) * release + s_time + f_time
    p = wb.Params(
        state_units=units,
        rule=r.choice(["random", "local", "exploring", "rvb", "rvb"]),
        robots=r.randint(60, 120) if large else r.randint(n0, 40),
        layout=r.choice(["leaf", "given", "shuffled"]),
        n0=n0,
        capacity=capacity,
        s_time=s_time,
        f_time=f_time,
        w_time=(n0 - 1) * release + r.choice([1, 2, r.randint(1, 40), r.randint(20, 200)]),
        b_time=r.randint(1, 5),
        release_interval=release,
        time_limit=earliest + r.choice([0, r.randint(1, 60), r.randint(50, 300),
                                        r.randint(200, 600), r.randint(200, 600)]),
        alpha=r.choice([0.0, 0.3, 1.0, 1.0, 1.5, 2.0, r.uniform(0, 3)]),
        ke_base=r.choice([180.0, 180.0, 90.0, 1e-3, r.uniform(0.1, 180)]),
        reset_wait=r.random() < 0.4,
        rvb_on_equal=r.random() < 0.4,
    )
    seed = r.randint(0, 2**32)
    first = r.choice([0, 0, r.randint(1, 10**6)])
    trials = 2 if large else 6
    return p, seed, first, trials


def _assert_same(a: wb.TrialBatch, b: wb.TrialBatch, what) -> None:
    for name in ("success", "time", "finished_at"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=f"{name} of {what}")
    np.testing.assert_array_equal(a.finished_unit, b.finished_unit, err_msg=f"finished_unit of {what}")
    assert a.first == b.first


def general_kernel():
    """Within this context the fast engine runs every point on the general loop
    (engines/_general.py), which it otherwise keeps for more than 128 robots on the field."""
    return mock.patch.object(_events, "supports", lambda robots, n_objects: False)


@contextlib.contextmanager
def loops_run():
    """The compiled loops the fast engine runs in this context, one ``(loop, rule code, wide)`` a call
    (``(loop, rule code, wide, "pair")`` for the event loop with sets of robots in two words).

    A loop that refuses its point (``STATUS_UNSUPPORTED``) fails the test.
    """
    original = _compile.entry_point
    used = []

    def spy(loop, code, wide, imperfect=False, pair=False):
        run, trials = original(loop, code, wide, imperfect, pair)

        def checked(*args):
            used.append((loop, code, wide, "pair") if pair else (loop, code, wide))
            status = run(*args)
            assert status != _steps.STATUS_UNSUPPORTED
            return status

        return checked, trials

    with mock.patch.object(_compile, "entry_point", spy):
        yield used


def twin(p: wb.Params, trials: int, seed: int = 0, first: int = 0, what=None) -> wb.TrialBatch:
    """Run both engines; assert identical outcomes and draws, trial for trial.

    The fast engine runs twice, as dispatched (the event loop up to 128 robots on the field)
    and on the general loop, so both of its loops are compared, and each time
    the loop that ran is checked. Equal draw counts catch wrong dynamics that
    do not change an outcome (a failing trial that should have failed
    otherwise). Returns the fast batch.
    """
    what = what if what is not None else (p, seed, first)
    ref_draws = np.zeros(trials, dtype=np.uint64)
    b = reference.run_trials(p, trials, seed, first, out_draws=ref_draws)
    a = None
    for kernel in ("dispatched", "general"):
        fast_draws = np.zeros(trials, dtype=np.uint64)
        with general_kernel() if kernel == "general" else contextlib.nullcontext(), loops_run() as used:
            got = fast.run_trials(p, trials, seed, first, out_draws=fast_draws)
        loop = "events" if kernel == "dispatched" and fast.on_field(p) <= 128 else "general"
        pair = loop == "events" and fast.on_field(p) > 64  # (sets of robots in two words)
        assert [u[0] for u in used] == [loop] and used[0][2] == (p.n_objects > 64), (kernel, used, what)
        assert (used[0][3:] == ("pair",)) == pair, (kernel, used, what)
        _assert_same(got, b, (kernel, what))
        np.testing.assert_array_equal(fast_draws, ref_draws, err_msg=f"draws of {kernel}, {what}")
        if a is None:
            a = got
    return a


@pytest.mark.parametrize("i", range(240))
def test_identical_outcomes_random_configurations(i):
    p, seed, first, trials = _draw_config(i)
    twin(p, trials, seed, first)


def test_random_configurations_mostly_succeed():
    """At least a third of the trials compared above succeed, and most configurations do."""
    ok = total = configs_ok = 0
    for i in range(240):
        p, seed, first, trials = _draw_config(i)
        b = fast.run_trials(p, trials, seed, first)
        ok += int(b.success.sum())
        total += trials
        configs_ok += bool(b.success.any())
    assert ok >= total / 3
    assert configs_ok >= 240 * 2 / 3


def test_draw_counts_are_those_of_the_stream():
    """``out_draws`` is the number of draws, not some other function of the stream."""
    p = _s3(robots=5, layout="shuffled")
    draws = np.zeros(3, dtype=np.uint64)
    fast.run_trials(p, 3, 7, out_draws=draws)
    for k in range(3):
        res = reference.simulate_trial(p, reference.trial_stream(p, 7, k))
        assert res.draws == int(draws[k]) > p.n_objects - 1  # the shuffle draws N - 1


def test_configurations_cover_the_model():
    configs = [_draw_config(i)[0] for i in range(240)]
    assert {p.rule for p in configs} == {"random", "local", "exploring", "rvb"}
    assert {p.layout for p in configs} == {"leaf", "given", "shuffled"}
    assert {p.reset_wait for p in configs} == {True, False}
    assert {p.rvb_on_equal for p in configs} == {True, False}
    assert any(p.capacity == 0 for p in configs) and any(p.capacity > 0 for p in configs)
    assert any(p.release_interval == 0 for p in configs)
    assert any(len(set(p.state_units)) == 1 and p.n_objects > 1 for p in configs)
    assert min(p.robots for p in configs) == 1 and max(p.robots for p in configs) >= 60


@pytest.mark.parametrize("name", ["leaf2", "s1", "s2", "s3", "s4"])
@pytest.mark.parametrize("rule", ["random", "local", "exploring", "rvb"])
def test_identical_outcomes_on_the_scenarios(name, rule):
    p = wb.load_scenario(name).params(rule=rule, robots=12)
    twin(p, 6, 11, what=(name, rule))


def test_rvb_variants_and_shuffled_on_s3():
    base = wb.load_scenario("s3").params(rule="rvb", robots=9)
    for changes in ({"reset_wait": True}, {"rvb_on_equal": True}, {"layout": "shuffled"},
                    {"capacity": 0}, {"alpha": 0.5, "ke_base": 30.0}, {"release_interval": 0}):
        p = base.replace(**changes)
        twin(p, 8, 5, what=changes)


@pytest.mark.parametrize("changes", [
    {"robots": 64}, {"robots": 65}, {"robots": 64, "release_interval": 0},
    {"robots": 65, "release_interval": 0, "capacity": 0},
    {"robots": 5, "w_time": 40_000, "time_limit": 3000},   # waits longer than the trial
    {"robots": 5, "w_time": 70_000, "time_limit": 3000},
    {"robots": 6, "release_interval": 700, "time_limit": 4000, "w_time": 300},
    {"robots": 40, "s_time": 1, "f_time": 1, "b_time": 1, "w_time": 1, "n0": 1, "capacity": 1},
])
def test_event_queue_boundaries(changes):
    """Both loops' queues of next steps (event queues up to 64 robots, the scan above) and their edges."""
    for layout in ("leaf", "shuffled"):
        p = wb.load_scenario("s3").params(**{"rule": "rvb", "robots": 12, "layout": layout,
                                             "reset_wait": layout == "shuffled", **changes})
        twin(p, 4, 8, what=changes)


@pytest.mark.parametrize("rule", ["random", "local", "exploring", "rvb"])
@pytest.mark.parametrize("changes", [
    {"robots": 100, "n0": 20, "capacity": 0, "w_time": 40, "release_interval": 5},
    {"robots": 90, "n0": 5, "capacity": 6, "w_time": 30, "reset_wait": True, "layout": "shuffled",
     "release_interval": 0},
    {"robots": 70, "n0": 4, "capacity": 4, "w_time": 10, "release_interval": 3},
])
def test_long_trials_of_large_swarms(rule, changes):
    """More than 64 robots on the field (the event loop's sets of robots in two words, and the general
    loop) over long trials."""
    p = wb.load_scenario("s2").params(rule=rule, **changes)
    assert fast.on_field(p) == p.robots
    twin(p, 2, 1, what=(rule, changes))


def test_robots_never_released_take_no_part():
    """A robot released at or after the time limit makes no transition and no draw, so the loops run the
    others only: a swarm of the paper's scenarios (a robot every 10 steps, 600 steps) is at most 60 robots
    on the field and runs in the event loop, with the reference's outcomes and draws for the whole swarm
    (``n0`` and ``capacity`` beyond the robots on the field included). With breakdowns every robot draws
    its breakdown step, released or not: all of them run."""
    p = wb.load_scenario("s3").params(rule="rvb", robots=100)
    assert fast.on_field(p) == 60  # robots 0..59 leave the base at steps 0..590
    assert fast.on_field(p.replace(time_limit=601)) == 61  # robot 60 leaves at step 600
    assert fast.on_field(p.replace(robots=30)) == 30
    assert fast.on_field(p.replace(release_interval=0)) == 100
    assert fast.on_field(p.replace(fail_rate=1e-3)) == 100
    for changes in ({}, {"rule": "rvb-wait"}, {"n0": 61, "capacity": 62, "w_time": 400},
                    {"time_limit": 601, "release_interval": 10, "rule": "exploring", "reset_wait": True}):
        twin(p.replace(**changes), 6, 4, what=changes)
    with loops_run() as used:
        fast.run_trials(p.replace(fail_rate=1e-3), 1, 0)
        fast.run_trials(p.replace(fail_rate=1e-3, robots=129), 1, 0)
    assert used == [("events", _rules.RULE_RVB, False, "pair"), ("general", -1, False)]


@pytest.mark.slow
@settings(max_examples=60, deadline=None, derandomize=True)
@given(p=param_sets(levels=_LEVELS, max_objects=20, max_robots=70, max_n0=5, max_state_time=5,
                    max_w_time=200, max_release=20, max_time_limit=400), seed=st.integers(0, 2**40), first=st.integers(0, 10**9))
def test_identical_outcomes_hypothesis(p, seed, first):
    """The same property, with shrinking to a small counterexample if it fails."""
    twin(p, 3, seed, first)


def test_huge_durations_release_intervals_and_trial_indices():
    for changes in ({"w_time": 10**15, "robots": 8}, {"release_interval": 10**17, "robots": 50},
                    {"s_time": 10**12, "b_time": 10**18, "release_interval": 2**40},
                    # the largest an integer parameter takes (a store and the engines hold 64 bits)
                    {"release_interval": 2**63 - 1, "robots": 3, "n0": 10**18, "capacity": 2**63 - 1},
                    {"robots": 4, "n0": 4, "capacity": 4, "f_time": 2**63 - 1},
                    {"robots": 5, "n0": 2, "capacity": 5, "release_interval": 300}):
        p = _s3(time_limit=300, **changes)
        for first in (0, 2**62 - 5):
            twin(p, 4, 6, first, what=(changes, first))
    with pytest.raises(wb.ParameterError):
        fast.run_trials(_s3(), 10, first=2**62)
    with pytest.raises(wb.ParameterError, match="at most 9223372036854775807"):
        _s3(f_time=2**63)


# -- chunking and workers ---------------------------------------------------------


def _s3(**kw):
    return wb.load_scenario("s3").params(**{"rule": "rvb", "robots": 12, **kw})


def test_outcomes_do_not_depend_on_workers_or_chunking():
    p = _s3(layout="shuffled")
    whole = fast.run_trials(p, 3000, seed=4)
    for workers in (2, 3, 8):
        _assert_same(wb.run_trials(p, 3000, seed=4, workers=workers), whole, workers)
    pieces = [fast.run_trials(p, n, seed=4, first=f) for f, n in ((0, 1), (1, 999), (1000, 2000))]
    _assert_same(wb.TrialBatch.concat(pieces), whole, "pieces")
    _assert_same(wb.run_trials(p, 3000, seed=4, workers=None), whole, "all cores")


def test_a_long_run_goes_in_pieces_of_at_most_max_piece_with_the_same_outcomes(monkeypatch):
    """So that Ctrl-C reaches the caller between two (the slow test below)."""
    import weaverbots.engines as engines

    p = _s3(layout="shuffled")
    whole = fast.run_trials(p, 1000, seed=4)
    monkeypatch.setattr(engines, "MAX_PIECE", 96)
    real, calls = fast.run_trials, []
    monkeypatch.setattr(fast, "run_trials", lambda p, n, *a, **k: calls.append(n) or real(p, n, *a, **k))
    for workers in (1, 2):
        calls.clear()
        _assert_same(wb.run_trials(p, 1000, seed=4, workers=workers), whole, workers)
        assert max(calls) <= 96 and sum(calls) == 1000, calls


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_stops_a_long_run_point_within_a_moment(workers):
    """Before, one compiled call ran all 10**7 trials (40 s; workers=1), or the pool was
    waited for whole (workers=2): both failed here then."""
    code = ("import weaverbots as wb; p = wb.load_scenario('s3').params(rule='rvb', robots=12); "
            f"wb.run_point(p, 2000, workers=1); print('running', flush=True); "
            f"wb.run_point(p, 10**7, workers={workers})")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline() == "running\n"
        time.sleep(4.0)  # into the run, past its arrays' allocation (1-2 s)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        stopped = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "KeyboardInterrupt" in err and stopped < 3.0, (stopped, err[-300:])


def test_run_trials_from_many_threads_at_once():
    p = _s3()
    expected = fast.run_trials(p, 400, seed=9)
    results = [None] * 6

    def work(k):
        results[k] = fast.run_trials(p, 400, seed=9)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for res in results:
        _assert_same(res, expected, "threads")


def test_engines_entry_points():
    p = _s3()
    assert wb.engines.DEFAULT_ENGINE == "fast"
    m = wb.run_point(p, trials=300, seed=2)
    r = wb.run_point(p, trials=300, seed=2, engine="fast", workers=1)
    assert m == r and m.trials == 300
    with pytest.raises(wb.ParameterError):
        wb.run_trials(p, 10, workers=0)
    with pytest.raises(wb.ParameterError):
        fast.run_trials(p, 0)
    with pytest.raises(wb.ParameterError):
        fast.run_trials(p, 10, seed=-1)


# -- user rules ----------------------------------------------------------------


@njit
def _lowest_lifted_or_explore(values, state, alpha, ke_base, rvb_on_equal):
    """Lowest lifted object, half the time; otherwise a random object."""
    best = -1
    for i in range(values.size):
        if values[i] > 0 and (best < 0 or values[i] < values[best]):
            best = i
    if best < 0 or next_double(state) < 0.5:
        return below(state, values.size)
    return best


@njit
def _near_best(values, state, alpha, ke_base, rvb_on_equal):
    """The best object or a neighbour, ties broken at random."""
    m = values.max()
    if m == 0.0:
        return below(state, values.size)
    count = 0
    for v in values:
        if v == m:
            count += 1
    j = below(state, count)
    for i in range(values.size):
        if values[i] == m:
            if j == 0:
                step = below(state, 3) - 1
                return (i + step) % values.size
            j -= 1
    return -1


@njit
def _out_of_range(values, state, alpha, ke_base, rvb_on_equal):
    return values.size


@pytest.fixture
def user_rules():
    names = []

    def add(name, kernel):
        kernel_rule(name, kernel, replace=True)
        names.append(name)

    yield add
    for name in names:
        wb.rules.unregister(name)


@pytest.mark.slow
def test_compiled_user_rule_agrees_across_engines(user_rules):
    user_rules("test-lowest", _lowest_lifted_or_explore)
    user_rules("test-near-best", _near_best)
    for rule in ("test-lowest", "test-near-best"):
        for changes in ({}, {"layout": "shuffled", "reset_wait": True}, {"capacity": 0, "robots": 25}):
            p = _s3(rule=rule, **changes)
            twin(p, 10, 3, what=(rule, changes))
            # the Python twin counts the kernel's draws like TrialRandom does
            res = reference.run_trial(p, 3, 0)
            assert res.draws > 0


@pytest.mark.slow
def test_kernel_registered_as_its_own_choose_runs_in_both_engines():
    wb.register_rule("test-own-twin", _near_best, kernel=_near_best, replace=True)
    try:
        p = _s3(rule="test-own-twin")
        twin(p, 8, 2, what="own twin")
    finally:
        wb.rules.unregister("test-own-twin")


def test_user_rule_out_of_range_is_an_error_in_both_engines(user_rules):
    user_rules("test-bad", _out_of_range)
    p = _s3(rule="test-bad")
    with pytest.raises(wb.RuleError, match="0..14"):
        fast.run_trials(p, 3)
    with general_kernel(), pytest.raises(wb.RuleError, match="returned 15 in trial 0"):
        fast.run_trials(p, 3)
    with pytest.raises(wb.RuleError, match="0..14"):
        reference.run_trials(p, 3)


@pytest.mark.skipif(numba_config.DISABLE_JIT, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_kernel_with_wrong_signature_is_a_clear_error():
    @njit
    def two_args(values, state):
        return 0

    wb.register_rule("test-two-args", lambda v, r, p: 0, kernel=two_args, replace=True)
    try:
        with pytest.raises(wb.RuleError, match="does not compile"):
            fast.run_trials(_s3(rule="test-two-args"), 2)
    finally:
        wb.rules.unregister("test-two-args")


def _first_unlifted(values, rng, params):
    """The lowest unlifted object, else a random one (plain Python)."""
    zeros = np.flatnonzero(values == 0)
    return int(zeros[0]) if zeros.size else rng.below(values.size)


@njit
def _first_unlifted_kernel(values, state, alpha, ke_base, rvb_on_equal):
    for i in range(values.size):
        if values[i] == 0.0:
            return i
    return below(state, values.size)


def test_plain_python_rule_falls_back_to_reference_with_a_warning(user_rules):
    draws = np.zeros(6, dtype=np.uint64)
    wb.register_rule("test-plain", _first_unlifted, replace=True)
    try:
        p = _s3(rule="test-plain", robots=20, n0=2)
        with pytest.warns(ReferenceFallbackWarning, match="test-plain.*reference") as rec:
            got = wb.run_trials(p, 6, 1, engine="fast")
        # one line, from "weaverbots", without a puzzling source line
        assert [w.filename for w in rec] == ["weaverbots"]
        assert "\n" not in warnings.formatwarning(rec[0].message, rec[0].category,
                                                  rec[0].filename, rec[0].lineno).strip()
        with pytest.warns(ReferenceFallbackWarning):
            fast.run_trials(p, 6, 1, out_draws=draws)
        # once per rule and process under the default filter
        with warnings.catch_warnings(record=True) as again:
            warnings.simplefilter("default")
            fast.run_trials(p, 2, 1)
            fast.run_trials(p, 2, 1)
        assert len(again) <= 1
    finally:
        wb.rules.unregister("test-plain")
    # What ran is the rule itself: the same dynamics compiled, under the same
    # name (so the same streams), run by the kernel give the same outcomes and draws.
    user_rules("test-plain", _first_unlifted_kernel)
    compiled_draws = np.zeros(6, dtype=np.uint64)
    _assert_same(got, fast.run_trials(p, 6, 1, out_draws=compiled_draws), "fallback")
    np.testing.assert_array_equal(draws, compiled_draws)
    assert got.success.sum() >= 2


# -- large swarms and many objects ---------------------------------------------------


def test_ten_thousand_robots():
    p = _s3(robots=10_000, release_interval=0, time_limit=200)
    b = fast.run_trials(p, 3, seed=1)
    # with every robot released at once, n0 of them land on the tip in one step
    assert b.success.all()
    first_arrival = p.s_time + p.f_time  # time consumption t + 1 of the first arrival step
    assert (b.time == first_arrival).all()
    assert (b.finished_unit == 18.0).all() and (b.finished_at == 7).all()
    q = _s3(robots=10_000, capacity=0, release_interval=1, time_limit=50)
    twin(q, 1, 2, what="10k robots")


def test_ten_thousand_objects():
    r = np.random.default_rng(3)
    units = r.choice([1.0, 2.0, 4.0, 8.0], size=10_000).tolist() + [20.0]
    p = wb.Params(state_units=units, rule="rvb", robots=60, n0=2, release_interval=2,
                  time_limit=400, layout="shuffled")
    b = fast.run_trials(p, 20, seed=5)
    assert b.success.dtype == bool and len(b) == 20
    assert ((b.time >= p.s_time + p.f_time) | ~b.success).all()
    assert (b.time[~b.success] == -1).all() and (b.finished_at[~b.success] == -1).all()
    assert (b.finished_unit[b.success] == 20.0).all()
    assert ((b.finished_at[b.success] >= 0) & (b.finished_at[b.success] < 10_001)).all()
    twin(p, 2, 5, what="10k objects")


_MEMORY_PROBE = """
import resource, weaverbots as wb
from numba.core.runtime import rtsys
from weaverbots.engines import fast
p = wb.load_scenario("s3").params(rule="rvb", robots=12)
fast.run_trials(p, 100)
before = rtsys.get_allocation_stats()
rss = []
for _ in range(4):
    wb.run_trials(p, 50_000, workers=2)
    rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
after = rtsys.get_allocation_stats()
print(after.alloc - before.alloc, after.free - before.free, rss[1], rss[-1])
"""


@pytest.mark.slow
def test_memory_is_flat_however_many_trials_run():
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    out = subprocess.run([sys.executable, "-c", _MEMORY_PROBE], capture_output=True,
                         text=True, check=True, env=env)
    alloc, free, rss_early, rss_late = map(int, out.stdout.split())
    # every allocation the kernel makes (its work arrays, once per chunk) is freed
    assert alloc == free
    assert alloc <= 4 * 8 * 40  # per chunk (4 runs of 8 chunks: its work arrays), not per trial
    assert rss_late - rss_early < 20_000  # kB: repeated runs do not grow the process


def test_point_seed_is_that_of_rng_py():
    """Both engines seed a point from its canonical text, whatever it prints."""
    for alpha in (0.0, -0.0, 0.5):
        twin(_s3(alpha=alpha, robots=5), 5, 3, what=f"alpha {alpha!r}")


# -- laziness ----------------------------------------------------------------------


def test_importing_weaverbots_compiles_nothing():
    code = ("import sys, weaverbots, weaverbots.engines; "
            "print('numba' in sys.modules, 'weaverbots.engines.fast' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_the_cache_key_covers_every_file_the_loops_are_made_of():
    """A compiled loop's cache key hashes ``_compile.SOURCES``; Numba itself sees only the loop's own file.
    So every module of the package that a source imports from is a source too, or a change to it
    would load stale code (``engines/_sets.py`` was missing)."""
    import ast
    from pathlib import Path

    root = Path(_compile.__file__).resolve().parent.parent
    sources = set(_compile.SOURCES)
    for name in sorted(sources):
        package = Path(name).parent
        for node in ast.walk(ast.parse((root / name).read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package
                for _ in range(node.level - 1):
                    base = base.parent
                targets = [node.module] if node.module else [a.name for a in node.names]
                for target in targets:
                    module = f"{base.joinpath(*target.split('.')).as_posix()}.py"
                    if module.startswith("engines/") or module == "rng.py":  # (what the loops are made of)
                        assert module in sources, (name, module)


_PREPARE = """
import sys, weaverbots as wb
from weaverbots.engines import _compile, fast
points = [wb.load_scenario("s1").params(rule=r, robots=8) for r in ("random", "local")]
keys = [fast._loop_key(p, c) for p, c in zip(points, (0, 1))]
print(*[_compile.on_disk(*k) for k in keys])
fast.prepare(points, 2)
print(*[_compile.on_disk(*k) for k in keys])
print(sorted(k for k in _compile._compiled if isinstance(k, tuple)) == keys[:1])
for p in points:
    b = wb.run_trials(p, 300, seed=5, engine="fast", workers=1)
    r = wb.run_trials(p, 300, seed=5, engine="reference", workers=1)
    print(bool((b.time == r.time).all() and (b.finished_at == r.finished_at).all()))
"""


@pytest.mark.slow
@pytest.mark.skipif(numba_config.DISABLE_JIT, reason="compiles into a new cache")
def test_prepare_compiles_a_cold_sweeps_loops_side_by_side(tmp_path):
    """A cold cache: fast.prepare compiles the two loops, one here and one in a helper process, each in its own index."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", _PREPARE], env=env, capture_output=True, text=True, check=True)
    lines = out.stdout.split("\n")
    assert lines[0] == "False False"  # a new cache: neither is on disk
    assert lines[1] == "True True"  # both are, after prepare
    assert lines[2] == "True"  # this process compiled its share only (the other came from the helper)
    assert lines[3:5] == ["True", "True"]  # and the loops give the reference's outcomes
    indexes = sorted(p.name for p in tmp_path.rglob("*.nbi") if "run_events" in p.name)
    assert len(indexes) == 2 and all(".one.ideal" in name for name in indexes)  # one index per loop
