"""Outcomes are frozen (MODEL.md section 10): 300 points pinned trial for trial.

``data/pinned_outcomes.json`` holds, for 300 points (the paper's four rules,
the five built-in scenarios, the three layouts, robot counts from 3 to 40 and
non-default values of every parameter the model has), the outcomes of 40
trials each as computed at the commit the file names, before the engines were
refactored: the number of successes, the sum of the successful times and a
SHA-256 digest of every trial's time, object and unit finished at. The file
is data, never regenerated: a change that alters any trial of any of these
points fails here. The fast engine recomputes every point, on each of its
kernels; the reference
engine recomputes the first trials of a sample spread over rules and layouts
and must agree with the fast engine on each.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.engines import _events, fast, reference

_DATA = json.loads((Path(__file__).parent / "data" / "pinned_outcomes.json").read_text())
POINTS = _DATA["points"]


def digest(batch: wb.TrialBatch) -> str:
    """SHA-256 of the little-endian bytes of time, finished_at and finished_unit."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(batch.time, dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(batch.finished_at, dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(batch.finished_unit, dtype="<f8").tobytes())
    return h.hexdigest()


def _params(point: dict) -> wb.Params:
    return wb.Params.from_mapping(point["params"])


def test_the_pinned_points_cover_rules_layouts_and_variants():
    """The file is what the docstring says (so the test below means something)."""
    assert len(POINTS) == 300
    rules = {p["params"]["rule"] for p in POINTS}
    layouts = {p["params"]["layout"] for p in POINTS}
    scenarios = {p["scenario"] for p in POINTS}
    assert rules == {"random", "local", "exploring", "rvb"}
    assert layouts == {"leaf", "given", "shuffled"}
    assert scenarios == {"leaf2", "s1", "s2", "s3", "s4"}
    defaults = wb.Params(state_units=(1.0, 2.0), rule="random", robots=3).to_dict()
    varied = {k for p in POINTS for k, v in p["params"].items()
              if k not in ("state_units", "rule", "robots", "layout") and v != defaults[k]}
    assert {"reset_wait", "rvb_on_equal", "capacity", "alpha", "ke_base", "n0",
            "release_interval", "time_limit", "w_time", "s_time", "f_time", "b_time"} <= varied
    successes = [p["successes"] for p in POINTS]
    # both outcomes are pinned: points that always fail and points that mostly succeed
    assert sum(s == 0 for s in successes) > 20 and sum(s >= 30 for s in successes) > 20


@pytest.mark.parametrize("kernel", ["dispatched", "general"])
def test_fast_engine_gives_the_pinned_outcomes(kernel, monkeypatch):
    """Both kernels of the fast engine: as dispatched (the event kernel for
    small points) and the general chunk kernel for every point."""
    if kernel == "general":
        monkeypatch.setattr(_events, "supports", lambda robots, n_objects: False)
    changed = []
    for point in POINTS:
        batch = fast.run_trials(_params(point), point["trials"], point["seed"], point["first"])
        got = (int(batch.success.sum()), int(batch.time[batch.success].sum()), digest(batch))
        want = (point["successes"], point["time_sum"], point["sha256"])
        if got != want:
            changed.append(f"{point['scenario']} {point['params']['rule']} "
                           f"robots={point['params']['robots']}: {want[:2]} -> {got[:2]}")
    assert not changed, f"{len(changed)} pinned points changed, e.g. {changed[:5]}"


@pytest.mark.parametrize("index", range(3, len(POINTS), 25))
def test_reference_engine_agrees_on_a_sample(index):
    """The reference engine's first trials of every 25th point equal the fast engine's."""
    point = POINTS[index]
    params, trials = _params(point), 4
    ref = reference.run_trials(params, trials, point["seed"], point["first"])
    got = fast.run_trials(params, trials, point["seed"], point["first"])
    np.testing.assert_array_equal(ref.time, got.time)
    np.testing.assert_array_equal(ref.finished_at, got.finished_at)
    np.testing.assert_array_equal(ref.finished_unit, got.finished_unit)
