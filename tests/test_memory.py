"""Rules with memory: the events and their order, the Python and compiled APIs, in both engines."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

import weaverbots as wb
from weaverbots.engines import fast, reference
from weaverbots.errors import RuleError
from weaverbots.rules.memory import (EV_CHOOSE, EV_GIVE_UP, EV_JOIN, EV_OTHERS_JOIN, EV_START, MemoryRule,
                                     memory_kernel_rule, memory_rule)


class Logger(MemoryRule):
    """Always object 0; logs every event with what the robot sensed, and waits ``wait`` steps."""

    size = 1

    def __init__(self, wait=None):
        self.log, self.wait = [], wait

    def start(self, memory, params):
        memory[0] = len(self.log)  # robots start in index order
        self.log.append(("start",))

    def choose(self, values, rng, params, memory, t):
        self.log.append(("choose", int(memory[0]), t))
        return 0

    def join(self, memory, occupancy, t, params):
        self.log.append(("join", int(memory[0]), t, occupancy))
        return self.wait

    def full(self, memory, t, params):
        self.log.append(("full", int(memory[0]), t))

    def others_join(self, memory, occupancy, t, params):
        self.log.append(("others_join", int(memory[0]), t, occupancy))

    def give_up(self, memory, occupancy, t, params):
        self.log.append(("give_up", int(memory[0]), t, occupancy))


@pytest.fixture
def logger():
    rule = Logger(wait=4)
    memory_rule("test-logger", rule, replace=True)
    yield rule
    wb.rules.unregister("test-logger")


def _timeline(**kw):
    base = dict(state_units=[1, 2], rule="test-logger", robots=3, layout="given", n0=3, capacity=0,
                s_time=1, f_time=1, w_time=50, b_time=1, release_interval=1, time_limit=8)
    base.update(kw)
    return wb.Params(**base)


def test_events_come_in_the_order_of_the_step_schema(logger):
    res = reference.run_trial(_timeline())
    assert not res.success
    # robot r is released at step r and decides then (s_time 1), arrives one step later;
    # its wait is the 4 steps join set, not w_time
    assert logger.log == [
        ("start",), ("start",), ("start",),
        ("choose", 0, 0),
        ("join", 0, 1, 1), ("choose", 1, 1),
        ("join", 1, 2, 2), ("choose", 2, 2), ("others_join", 0, 2, 2),
        ("join", 2, 3, 3), ("others_join", 0, 3, 3), ("others_join", 1, 3, 3),
        ("give_up", 0, 5, 3),
        ("give_up", 1, 6, 2),  # robot 0 is back in S at step 6 (b_time 1)
        ("choose", 0, 7), ("give_up", 2, 7, 1),  # robot order within a step
    ]


def test_a_full_object_is_an_event_and_no_others_join(logger):
    reference.run_trial(_timeline(capacity=3, n0=3, robots=4, time_limit=5))
    assert ("full", 3, 4) in logger.log
    assert [e for e in logger.log if e[0] == "others_join" and e[2] == 4] == []


def test_reset_wait_restarts_the_wait_the_rule_set(logger):
    reference.run_trial(_timeline(reset_wait=True, time_limit=9))
    # every robot restarts its 4 steps when robot 2 joins at step 3
    assert [e for e in logger.log if e[0] == "give_up"] == [("give_up", 0, 7, 3), ("give_up", 1, 7, 2),
                                                           ("give_up", 2, 7, 1)]


def test_a_bad_wait_is_a_rule_error():
    memory_rule("test-badwait", Logger(wait=0), replace=True)
    try:
        with pytest.raises(RuleError, match="wait of 0"):
            reference.run_trial(_timeline(rule="test-badwait"))
    finally:
        wb.rules.unregister("test-badwait")


def test_a_plain_python_memory_rule_falls_back_to_the_reference(logger):
    with pytest.warns(fast.ReferenceFallbackWarning):
        batch = fast.run_trials(_timeline(), 2)
    assert batch.equals(reference.run_trials(_timeline(), 2))


def test_memory_rule_objects_are_refused_without_an_engine():
    with pytest.raises(RuleError, match="memory"):
        Logger()(np.zeros(2), None, None)
    with pytest.raises(RuleError, match="MemoryRule"):
        memory_rule("test-notmemory", lambda v, r, p: 0)


# -- the compiled API: the example of docs/rules.md ---------------------------------


@njit
def patient(event, t, memory, values, occupancy, state, rule_params):
    """exploring-like, doubling its wait after each wait that ended alone."""
    w_time = rule_params[0]
    if event == EV_START:
        memory[0] = 1.0  # this robot's wait factor
    elif event == EV_CHOOSE:
        best = -1
        for i in range(values.size):
            if values[i] > 0 and (best < 0 or values[i] > values[best]):
                best = i
        if best < 0:
            return below(state, values.size)
        return best
    elif event == EV_JOIN:
        return np.int64(w_time * memory[0])
    elif event == EV_OTHERS_JOIN:
        memory[0] = 1.0
    elif event == EV_GIVE_UP and occupancy == 1:
        memory[0] = min(8.0, 2.0 * memory[0])
    return 0


from weaverbots.engines.fast import below  # noqa: E402  (the compiled draw, used above)


@pytest.mark.slow
def test_a_compiled_memory_rule_runs_alike_in_both_engines():
    memory_kernel_rule("test-patient", patient, size=1, fields=("w_time",), replace=True)
    try:
        p = wb.Params(state_units=[1, 1, 3, 3, 5, 5, 8, 8, 8, 12, 12, 12, 15, 15, 18], rule="test-patient",
                      robots=8, layout="shuffled", w_time=30)
        from test_adaptive import fast_with_draws, reference_with_draws

        a, d_ref = reference_with_draws(p, 40, 3)
        b, d_fast = fast_with_draws(p, 40, 3)
        assert a.equals(b)
        np.testing.assert_array_equal(d_ref, d_fast)
        traces = [wb.trace_trial(p.replace(robots=r), 3, 0) for r in (1, 4)]  # one robot waits alone
        assert all(tr.memory is not None and len(tr.memory) == tr.steps for tr in traces)
        assert set(traces[0].memory[-1][0]) == {"m0"}
        # memory is used: some robot's wait factor doubled after a wait alone
        assert max(r["m0"] for tr in traces for step in tr.memory for r in step) >= 2.0
    finally:
        wb.rules.unregister("test-patient")


@njit
def draws_at_join(event, t, memory, values, occupancy, state, rule_params):
    """Draws where it may not."""
    if event == EV_JOIN:
        next_double(state)
    return 0


from weaverbots.engines.fast import next_double  # noqa: E402


def test_a_kernel_drawing_outside_choose_is_an_error_in_both_engines():
    memory_kernel_rule("test-drawer", draws_at_join, size=1, replace=True)
    try:
        p = wb.Params(state_units=[1, 2], rule="test-drawer", robots=2)
        with pytest.raises(RuleError, match="choose"):
            reference.run_trials(p, 1)
        with pytest.raises(RuleError, match="choose"):
            fast.run_trials(p, 1)
    finally:
        wb.rules.unregister("test-drawer")


def test_memory_kernel_rule_checks_its_fields_and_size():
    with pytest.raises(RuleError, match="size"):
        memory_kernel_rule("test-x", patient, size=0)
    assert "test-x" not in wb.rules
    memory_kernel_rule("test-x", patient, size=1, fields=("nope",))
    try:
        for engine in (reference, fast):
            with pytest.raises(RuleError, match="'nope' is not a parameter"):
                engine.run_trials(wb.Params(state_units=[1, 2], rule="test-x", robots=2), 1)
    finally:
        wb.rules.unregister("test-x")


def test_the_paper_rules_have_no_memory_in_traces():
    tr = wb.trace_trial(wb.Params(state_units=[1, 2, 4], rule="rvb", robots=3), 0, 0)
    assert tr.memory is None


def test_the_trace_shows_each_robots_ke():
    tr = wb.trace_trial(wb.Params(state_units=[1, 1, 3, 3, 5, 8], rule="rvb-selftune", robots=6), 1, 0)
    assert tr.memory is not None and len(tr.memory) == tr.steps
    assert all(set(row) == {"Ke", "k"} for row in tr.memory[-1])
    assert all(-1.0 == r["Ke"] or 0 < r["Ke"] <= 180 for step in tr.memory for r in step)


def test_memory_goes_through_the_trace_file_and_into_the_view(tmp_path):
    from weaverbots.plotting.html import view_data, view_html
    from weaverbots.tracefile import read_trace, write_trace

    tr = wb.trace_trial(wb.Params(state_units=[1, 1, 3, 3, 5, 8], rule="rvb-adaptive", robots=5), 2, 0)
    path = write_trace(tr, tmp_path / "t.json")
    back = read_trace(path)
    assert back.memory == tr.memory
    data = view_data(back)
    assert data["memory"]["names"] == ["Ke", "k", "standout"]
    assert "robotMemory" in view_html(back)
    plain = wb.trace_trial(wb.Params(state_units=[1, 2], rule="rvb", robots=2), 0, 0)
    assert view_data(plain)["memory"] is None
    assert read_trace(write_trace(plain, tmp_path / "p.json")).memory is None


def test_a_trace_with_bad_memory_is_refused(tmp_path):
    import json as _json

    from weaverbots.tracefile import TraceFileError, read_trace, write_trace

    tr = wb.trace_trial(wb.Params(state_units=[1, 1, 3, 8], rule="rvb-selftune", robots=3), 0, 0)
    path = write_trace(tr, tmp_path / "t.json")
    d = _json.loads(path.read_text())
    d["memory"]["values"][0][0] = ["x", 1.0]
    path.write_text(_json.dumps(d))
    with pytest.raises(TraceFileError, match="'memory' 'values' row 0 robot 0"):
        read_trace(path)


def test_a_memory_rule_from_a_plugin_file_runs(tmp_path):
    path = tmp_path / "memplugin.py"
    path.write_text(
        "from weaverbots.rules.memory import MemoryRule, memory_rule\n"
        "class Always0(MemoryRule):\n"
        "    size = 1\n"
        "    def choose(self, values, rng, params, memory, t):\n"
        "        memory[0] += 1\n"
        "        return 0\n"
        "    def join(self, memory, occupancy, t, params):\n"
        "        return 2\n"
        "memory_rule('test-plugin-memory', Always0(), replace=True)\n")
    wb.load_plugin(str(path))
    try:
        p = _timeline(rule="test-plugin-memory", time_limit=6)
        tr = wb.trace_trial(p)
        assert tr.memory[-1][0]["m0"] == 2.0  # robot 0 decided at steps 0 and 5 (a wait of 2 steps)
    finally:
        wb.rules.unregister("test-plugin-memory")
