"""Invariants of the model under random parameters (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import weaverbots as wb
from weaverbots.rules.builtin import exploration_coefficient

from strategies import param_sets


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(p=param_sets(), seed=st.integers(0, 2**32))
def test_trace_invariants(p, seed):
    tr = wb.trace_trial(p, seed)
    W = int(wb.State.W)
    n = p.n_objects
    # occupancy equals the robots in W at each object, at the end of every step
    in_w = tr.state == W
    counted = np.zeros_like(tr.occupancy)
    for t in range(tr.steps):
        np.add.at(counted[t], tr.target[t][in_w[t]], 1)
    np.testing.assert_array_equal(counted, tr.occupancy)
    if p.capacity:
        assert tr.occupancy.max(initial=0) <= p.capacity
    assert tr.occupancy.min(initial=0) >= 0
    # a trial never runs past time_limit, and stops at its completion
    res = tr.result
    assert tr.steps <= p.time_limit
    if res.success:
        assert tr.steps == res.time
        assert res.state_units[res.finished_at] == max(p.state_units)
        assert tr.occupancy[-1, res.finished_at] >= p.n0
        # and not one step earlier
        best = tr.state_units == tr.state_units.max()
        assert not (tr.occupancy[:-1][:, best] >= p.n0).any()
    else:
        assert tr.steps == p.time_limit and res.time is None
    # timers never reach a state's duration at the end of a step
    dur = np.array([0, p.s_time, p.f_time, p.w_time, p.b_time])
    active = tr.state > 0
    assert (tr.timer[active] < dur[tr.state[active]]).all()
    # targets are valid objects whenever a robot is in F, W or B
    moving = tr.state >= int(wb.State.F)
    assert ((tr.target[moving] >= 0) & (tr.target[moving] < n)).all()
    assert (tr.target[tr.state == int(wb.State.S)] == -1).all()


@given(rv=st.floats(1.0, 1e6), alpha=st.floats(0.0, 5.0), ke_base=st.floats(1e-6, 180.0))
def test_ke_stays_within_zero_and_ke_base(rv, alpha, ke_base):
    ke = exploration_coefficient(rv, alpha, ke_base)
    assert 0.0 < ke <= ke_base
