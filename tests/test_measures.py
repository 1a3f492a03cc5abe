"""Per-point measures: the Wilson interval, and the fast summarise held to its plain twin."""

from __future__ import annotations

import math

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.measures import PointMeasures, summarise
from weaverbots.statistics import wilson_interval


def plain_summarise(batch) -> PointMeasures:
    """The measures written the obvious way (np.unique, np.median)."""
    n = len(batch)
    ok = batch.success
    k = int(ok.sum())
    times = batch.time[ok].astype(np.float64)
    lo, hi = wilson_interval(k, n)
    idx, cnt = np.unique(batch.finished_at[ok], return_counts=True)
    uidx, ucnt = np.unique(batch.finished_unit[ok], return_counts=True)
    return PointMeasures(
        n, k, k / n if n else math.nan, lo, hi,
        float(times.mean()) if k else math.nan,
        float(times.std(ddof=1)) if k >= 2 else math.nan,
        float(np.median(times)) if k else math.nan,
        {int(i): int(c) for i, c in zip(idx, cnt)},
        {float(u): int(c) for u, c in zip(uidx, ucnt)},
    )


def test_wilson_known_values():
    # Wilson (1927); e.g. 8 of 10 -> [0.490, 0.943]
    lo, hi = wilson_interval(8, 10)
    assert (round(lo, 3), round(hi, 3)) == (0.490, 0.943)
    assert wilson_interval(0, 50)[0] == 0.0 and wilson_interval(50, 50)[1] == 1.0
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


@pytest.mark.parametrize("scenario", ["leaf2", "s1", "s3", "s4"])
@pytest.mark.parametrize("layout", ["leaf", "shuffled"])
def test_summarise_equals_plain_twin(scenario, layout):
    for rule in ("random", "local", "exploring", "rvb"):
        for robots in (2, 3, 5, 12):
            p = wb.load_scenario(scenario).params(rule=rule, robots=robots, layout=layout)
            b = wb.run_trials(p, 300, seed=robots)
            assert summarise(b) == plain_summarise(b)


def test_summarise_by_hand():
    b = wb.TrialBatch(0, np.array([True, False, True, True]), np.array([10, -1, 30, 20]),
                      np.array([2, -1, 2, 5]), np.array([8.0, np.nan, 8.0, 4.0]))
    m = summarise(b)
    assert (m.trials, m.successes, m.completion_rate) == (4, 3, 0.75)
    assert (m.time_mean, m.time_median, m.time_std) == (20.0, 20.0, 10.0)
    assert m.finish_counts == {2: 2, 5: 1} and m.finish_unit_counts == {4.0: 1, 8.0: 2}
    none = summarise(wb.TrialBatch(0, np.zeros(3, bool), np.full(3, -1), np.full(3, -1), np.full(3, np.nan)))
    assert none.successes == 0 and math.isnan(none.time_mean) and none.finish_counts == {}
