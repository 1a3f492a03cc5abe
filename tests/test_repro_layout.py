"""The ``fixed`` layout: one random order per point, from ``layout_seed`` alone."""

from __future__ import annotations

import pytest

import weaverbots as wb
from weaverbots.engines import fast, reference
from weaverbots.errors import ParameterError
from weaverbots.model import base_units, fixed_order


@pytest.mark.parametrize("scenario,layout_seed", [("s1", 0), ("s3", 5), ("s4", 31), ("leaf2", 2)])
def test_fixed_layout_twins_agree_trial_for_trial(scenario, layout_seed):
    p = wb.load_scenario(scenario).params(rule="rvb", robots=9, layout="fixed", layout_seed=layout_seed)
    a, b = fast.run_trials(p, 40, seed=4), reference.run_trials(p, 40, seed=4)
    assert a.equals(b)
    # every trial is laid out in the point's one order
    assert wb.run_trial(p, seed=4, trial=7).state_units == tuple(base_units(p))


def test_fixed_order_is_a_permutation_that_depends_on_its_seed_only():
    units = wb.load_scenario("s3").overrides["state_units"]
    orders = {tuple(fixed_order(units, k)) for k in range(32)}
    assert all(sorted(o) == sorted(map(float, units)) for o in orders)
    assert len(orders) == 32  # 15 objects: 32 seeds give 32 distinct orders
    assert fixed_order(units, 3) == fixed_order(list(units), 3)


def test_layout_seed_stays_out_of_existing_points_and_is_refused_elsewhere():
    p = wb.load_scenario("s1").params(rule="rvb", robots=9)
    assert "layout_seed" not in p.canonical_json()
    assert "layout_seed" in p.replace(layout="fixed", layout_seed=1).canonical_json()
    with pytest.raises(ParameterError, match="layout_seed"):
        p.replace(layout_seed=1)
