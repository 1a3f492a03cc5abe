"""Hypothesis strategies shared by the tests: random but valid parameter sets."""

from __future__ import annotations

from hypothesis import strategies as st

import weaverbots as wb


@st.composite
def param_sets(draw, levels=(1.0, 2.0, 3.0, 4.0, 8.0, 0.5), max_objects=12, max_robots=14, max_n0=4,
               max_state_time=4, max_w_time=40, max_release=6, max_time_limit=150):
    """A valid :class:`weaverbots.Params` drawn over every rule, layout and variant."""
    n0 = draw(st.integers(1, max_n0))
    return wb.Params(
        state_units=draw(st.lists(st.sampled_from(levels), min_size=1, max_size=max_objects)),
        rule=draw(st.sampled_from(["random", "local", "exploring", "rvb"])),
        robots=draw(st.integers(1, max_robots)),
        layout=draw(st.sampled_from(["leaf", "given", "shuffled"])),
        n0=n0,
        capacity=draw(st.sampled_from([0, n0, n0 + 1, n0 + 3])),
        s_time=draw(st.integers(1, max_state_time)),
        f_time=draw(st.integers(1, max_state_time)),
        w_time=draw(st.integers(1, max_w_time)),
        b_time=draw(st.integers(1, max_state_time)),
        release_interval=draw(st.integers(0, max_release)),
        time_limit=draw(st.integers(1, max_time_limit)),
        alpha=draw(st.floats(0.0, 3.0)),
        ke_base=draw(st.floats(1e-3, 180.0)),
        reset_wait=draw(st.booleans()),
        rvb_on_equal=draw(st.booleans()),
    )
