"""The adaptive rules beyond the paper: their pieces, their parameters and the engines' twin test."""

from __future__ import annotations

import random

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.engines import fast, reference
from weaverbots.errors import ParameterError
from weaverbots.rules import registry
from weaverbots.rules.adaptive import ADAPTIVE, COMPANY, FAILS, K, K_MAX, K_MIN, STANDOUT, standout, wait_for
from weaverbots.rules.memory import memory_of

RULES = list(ADAPTIVE)
S3 = [1, 1, 3, 3, 5, 5, 8, 8, 8, 12, 12, 12, 15, 15, 18]


def _params(**kw):
    base = dict(state_units=S3, rule="rvb-selftune", robots=12)
    base.update(kw)
    return wb.Params(**base)


# -- the pieces -------------------------------------------------------------------


def test_rules_are_registered_under_their_names():
    assert set(RULES) <= set(registry.names())
    assert all(memory_of(registry.get(name)) is not None for name in RULES)
    assert memory_of(registry.get("rvb")) is None


def test_standout_is_the_target_over_the_least_lifted():
    values = np.array([0.0, 2.0, 8.0, 4.0])
    assert standout(values, 2) == 4.0
    assert standout(values, 1) == 1.0
    assert standout(values, 0) == 1.0  # unlifted


def test_wait_grows_with_standout_and_is_cut_at_the_limit():
    p = _params(rule="rvb-wait", w_time=100, wait_base=0.5, wait_gamma=1.0, time_limit=600)
    assert wait_for(1.0, p) == 50
    assert wait_for(3.0, p) == 150
    assert wait_for(100.0, p) == 601  # past the limit: never ends within the trial
    assert wait_for(1.0, _params(rule="rvb-wait", w_time=1, wait_base=0.1)) == 1  # at least one step
    assert wait_for(9.0, _params(rule="rvb-wait", wait_base=0.5, wait_gamma=0.0)) == 75  # gamma 0: a fixed shorter wait


def test_selftune_widens_after_waits_alone_and_narrows_with_company():
    rule = ADAPTIVE["rvb-selftune"][0]
    p = _params(tune_step=1.0)
    m = np.zeros(rule.size)
    rule.start(m, p)
    assert m[K] == 1.0
    rule.join(m, 1, 0, p)
    rule.give_up(m, 1, 10, p)  # alone all along
    assert m[K] == 2.0 and m[FAILS] == 1.0
    rule.join(m, 1, 20, p)
    rule.others_join(m, 2, 21, p)
    rule.others_join(m, 3, 22, p)  # narrows once per wait
    assert m[K] == 1.0 and m[FAILS] == 0.0 and m[COMPANY] == 1.0
    rule.give_up(m, 1, 30, p)  # the others left first: not a wait that ended alone
    assert m[K] == 1.0
    for _ in range(10):
        rule.join(m, 1, 0, p)
        rule.give_up(m, 1, 0, p)
    assert m[K] == K_MAX
    for _ in range(10):
        rule.join(m, 1, 0, p)
        rule.others_join(m, 2, 0, p)
    assert m[K] == K_MIN


def test_failures_widen_ke_and_company_resets_them(fixed_random):
    rule = ADAPTIVE["rvb-failures"][0]
    p = _params(rule="rvb-failures", fail_growth=1.0, alpha=1.0, ke_base=40.0)
    m = np.zeros(rule.size)
    rule.start(m, p)
    values = np.zeros(15)
    values[[3, 7]] = [2.0, 8.0]  # Rv = 4, Ke = 10
    rule.choose(values, fixed_random(u=1.0), p, m, 0)
    assert m[4] == 10.0  # the Ke of the decision, shown by the trial views
    m[FAILS] = 3.0
    rule.choose(values, fixed_random(u=1.0), p, m, 0)
    assert m[4] == 40.0
    rule.join(m, 2, 0, p)  # found company
    assert m[FAILS] == 0.0


def test_wait_rule_remembers_the_standout_of_its_target(fixed_random):
    rule = ADAPTIVE["exploring-wait"][0]
    p = _params(rule="exploring-wait", w_time=100, wait_base=0.5, wait_gamma=1.0)
    m = np.zeros(rule.size)
    values = np.zeros(15)
    values[[3, 7]] = [2.0, 8.0]
    assert rule.choose(values, fixed_random(), p, m, 0) == 7
    assert m[STANDOUT] == 4.0
    assert rule.join(m, 1, 0, p) == 200


@pytest.mark.parametrize("name,value", [("tune_step", -0.1), ("fail_growth", float("inf")),
                                        ("wait_base", 0.0), ("wait_gamma", -1.0)])
def test_bad_rule_parameters_are_refused(name, value):
    with pytest.raises(ParameterError, match=name):
        _params(rule="rvb-adaptive" if name != "fail_growth" else "rvb-failures", **{name: value})


def test_rule_parameters_at_their_defaults_stay_out_of_the_seed():
    from weaverbots.params import ADDED, defaults

    text = _params(rule="rvb").canonical_json()
    for name in ADDED:
        assert f'"{name}"' not in text, name
    # each one enters the seed away from its default, for a rule that reads it
    reader = {"layout_seed": dict(rule="rvb", layout="fixed"), "tune_step": dict(rule="rvb-selftune"),
              "fail_growth": dict(rule="rvb-failures"), "wait_base": dict(rule="rvb-wait"),
              "wait_gamma": dict(rule="rvb-wait")}
    for name in reader:  # the imperfections' own test is in test_imperfections.py
        other = defaults()[name] + 1
        assert f'"{name}"' not in _params(**reader[name]).canonical_json(), name
        assert f'"{name}":' in _params(**reader[name], **{name: other}).canonical_json(), name


@pytest.mark.parametrize("rule,name", [("rvb", "tune_step"), ("rvb", "fail_growth"), ("rvb", "wait_base"),
                                       ("exploring", "wait_gamma"), ("rvb-selftune", "wait_base"),
                                       ("rvb-wait", "tune_step"), ("exploring-wait", "fail_growth"),
                                       ("rvb-failures", "tune_step")])
def test_a_rule_parameter_a_rule_does_not_read_is_refused_away_from_its_default(rule, name):
    # It would change the point's seed, and so its trials, without changing the rule.
    from weaverbots.params import defaults

    with pytest.raises(ParameterError, match=name) as exc:
        _params(rule=rule, **{name: 0.75})
    readers = [r for r in RULES if name in memory_of(registry.get(r)).reads()]
    assert readers and all(r in str(exc.value) for r in readers)
    assert _params(rule=rule, **{name: defaults()[name]}).rule == rule  # the default is fine


def test_every_adaptive_rule_reads_the_parameters_of_its_features():
    for name in RULES:
        rule = memory_of(registry.get(name))
        read = rule.reads()
        assert ("tune_step" in read) == rule.selftune and ("fail_growth" in read) == rule.failures
        assert ("wait_base" in read) == ("wait_gamma" in read) == rule.wait
        for p in read & {"tune_step", "fail_growth", "wait_base", "wait_gamma"}:
            _params(rule=name, **{p: 0.75})  # accepted


def test_a_user_memory_rule_declares_what_it_reads(monkeypatch):
    from weaverbots.rules.memory import MemoryRule, memory_rule

    class Reads(MemoryRule):
        size = 1

        def choose(self, values, rng, params, memory, t):
            return 0

        def reads(self):
            return frozenset({"fail_growth"})

    class Silent(Reads):
        def reads(self):
            return None  # says nothing: any value is allowed

    memory_rule("test-reads", Reads())
    memory_rule("test-silent", Silent())
    try:
        assert _params(rule="test-reads", fail_growth=2.0).fail_growth == 2.0
        with pytest.raises(ParameterError, match="tune_step"):
            _params(rule="test-reads", tune_step=2.0)
        assert _params(rule="test-silent", tune_step=2.0).tune_step == 2.0
    finally:
        registry.unregister("test-reads")
        registry.unregister("test-silent")


# -- the twin test: reference against fast, trial for trial and draw for draw -------


def _draw_config(i: int):
    r = random.Random(14_000 + i)
    n_obj = r.choice([2, 3, 5, 8, 15, 15, 20])
    levels = r.sample([1.0, 2.0, 3.0, 4.0, 8.0, 0.5, 18.0], r.randint(1, 5))
    units = [r.choice(levels) for _ in range(n_obj)]
    n0 = r.randint(1, 3)
    rule = r.choice(RULES)
    kw = dict(
        state_units=units,
        rule=rule,
        robots=r.randint(1, 16),
        layout=r.choice(["leaf", "given", "shuffled"]),
        n0=n0,
        capacity=r.choice([0, n0, n0 + 1, n0 + 3]),
        s_time=r.randint(1, 4),
        f_time=r.randint(1, 4),
        w_time=r.choice([1, r.randint(1, 40), r.randint(20, 150)]),
        b_time=r.randint(1, 4),
        release_interval=r.choice([0, 1, r.randint(0, 12)]),
        time_limit=r.choice([r.randint(1, 60), r.randint(100, 400), r.randint(200, 600)]),
        alpha=r.choice([0.0, 1.0, 1.5, r.uniform(0, 3)]),
        ke_base=r.choice([180.0, 90.0, r.uniform(0.1, 180)]),
        reset_wait=r.random() < 0.3,
        rvb_on_equal=r.random() < 0.3,
        tune_step=r.choice([0.0, 0.25, r.uniform(0, 2)]),
        fail_growth=r.choice([0.0, 0.5, r.uniform(0, 3)]),
        wait_base=r.choice([0.5, r.uniform(0.05, 3)]),
        wait_gamma=r.choice([0.0, 1.0, r.uniform(0, 2)]),
    )
    # a rule parameter the rule does not read stays at its default (the others are refused)
    read = memory_of(registry.get(rule)).reads()
    p = wb.Params(**{k: v for k, v in kw.items() if k in read or k not in wb.params.RULE_PARAMETERS})
    return p, r.randint(0, 2**32), r.choice([0, r.randint(1, 10**5)])


def reference_with_draws(p, trials, seed, first=0):
    """The reference's outcomes of trials ``first ..`` as a TrialBatch, and each trial's draws."""
    batch, draws = wb.TrialBatch.empty(trials, first), np.zeros(trials, dtype=np.uint64)
    for k in range(trials):
        res = reference.simulate_trial(p, reference.trial_stream(p, seed, first + k))
        draws[k] = res.draws
        batch.success[k] = res.success
        if res.success:
            batch.time[k], batch.finished_at[k], batch.finished_unit[k] = res.time, res.finished_at, res.finished_unit
    return batch, draws


def fast_with_draws(p, trials, seed, first=0):
    """The fast engine's outcomes and draw counts; asserts the event loop ran, compiled for the rule."""
    from test_fast_engine import loops_run
    from weaverbots.engines import _rules

    draws = np.zeros(trials, dtype=np.uint64)
    with loops_run() as used:
        batch = fast.run_trials(p, trials, seed, first, out_draws=draws)
    code = _rules.RULE_ADAPTIVE if p.rule in ADAPTIVE else _rules.RULE_MEMORY
    assert used == [("events", code, False)], used
    assert batch.equals(fast.run_trials(p, trials, seed, first))  # counting draws changes nothing
    return batch, draws


@pytest.mark.slow
def test_identical_outcomes_and_draws_on_240_random_configurations():
    trials, successes, total = 3, 0, 0
    for i in range(240):
        p, seed, first = _draw_config(i)
        a, d_ref = reference_with_draws(p, trials, seed, first)
        b, d_fast = fast_with_draws(p, trials, seed, first)
        assert a.equals(b), (i, p, seed, first)
        np.testing.assert_array_equal(d_ref, d_fast, err_msg=f"draws of configuration {i}")
        successes += int(a.success.sum())
        total += trials
    # the test has teeth only where trials get far: most must reach the end of a task
    assert successes >= total / 3, (successes, total)


def test_configurations_cover_every_rule_and_variant():
    configs = [_draw_config(i)[0] for i in range(240)]
    assert {p.rule for p in configs} == set(RULES)
    assert {p.layout for p in configs} == {"leaf", "given", "shuffled"}
    assert {p.reset_wait for p in configs} == {True, False}
    assert any(p.capacity == 0 for p in configs) and any(p.capacity > 0 for p in configs)


@pytest.mark.parametrize("rule", RULES)
def test_identical_outcomes_on_s3_at_twelve_robots(rule):
    p = _params(rule=rule)
    a, d_ref = reference_with_draws(p, 25, 7)
    b, d_fast = fast_with_draws(p, 25, 7)
    assert a.equals(b) and a.success.sum() >= 10
    np.testing.assert_array_equal(d_ref, d_fast)


def test_outcomes_do_not_depend_on_workers_or_chunking():
    from weaverbots import engines

    p = _params(rule="rvb-adaptive")
    whole = engines.run_trials(p, 300, 5, workers=1)
    parts = wb.TrialBatch.concat([engines.run_trials(p, 100, 5, first=f, workers=2) for f in (0, 100, 200)])
    assert whole.equals(parts)
