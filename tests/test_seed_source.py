"""One source for a point's seed, handed to the engines; one home per count check.

A sweep computes each point's seed once (``rng.point_seed``) for its rows, its
store and its Dask keys, and every chunk hands that same value to the engine,
which checks it belongs to the point instead of hashing again.
"""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

import weaverbots as wb
from weaverbots import checks, engines, rng
from weaverbots.engines import fast, reference
from weaverbots.errors import ParameterError
from weaverbots.experiments.runner import run_sweep


def _points():
    # Two points that succeed in most trials at times of their own, so that a
    # chunk run under another seed would change the measures.
    s3 = wb.load_scenario("s3")
    return [("a", s3.params(rule="rvb", robots=6)), ("b", s3.params(rule="rvb", robots=7))]


@pytest.mark.parametrize("engine, module", [("reference", reference), ("fast", fast)])
def test_a_sweeps_rows_carry_the_seed_the_engine_ran_with_and_no_chunk_hashes_again(monkeypatch, engine, module):
    calls, hashes = [], []
    real_run, real_hash = module.run_trials, rng.point_seed

    def spy(params, trials, seed, first=0, *a, point_seed=None, **kw):
        calls.append((params.canonical_json(), first, trials, point_seed))
        return real_run(params, trials, seed, first, *a, point_seed=point_seed, **kw)

    monkeypatch.setattr(module, "run_trials", spy)
    # The runner holds its own reference to rng.point_seed; any other hash of
    # a point (in the engines, through point_seed_of) is counted here.
    monkeypatch.setattr(rng, "point_seed", lambda *a: hashes.append(a) or real_hash(*a))
    df = run_sweep(_points(), 9, 5, engine=engine, workers=1, chunk_trials=4)

    assert hashes == []
    assert len(calls) == 2 * 3  # 9 trials in chunks of at most 4: three per point
    by_identity = {ident: f"{int(ps):016x}" for ident, _, _, ps in calls}
    assert len(by_identity) == 2
    for ident, _, _, ps in calls:
        assert isinstance(ps, rng.PointSeed) and ps.root == 5 and ps.identity == ident
    for _, p in _points():
        row = df[(df.robots == p.robots)].iloc[0]
        assert row["point_seed"] == by_identity[p.canonical_json()] == f"{real_hash(p.canonical_json(), 5):016x}"
    assert sorted((first, n) for _, first, n, _ in calls) == [(0, 3), (0, 3), (3, 3), (3, 3), (6, 3), (6, 3)]
    # and the outcomes are those of the engine computing the seed itself
    monkeypatch.undo()
    for _, p in _points():
        alone = engines.run_trials(p, 9, 5, engine=engine)
        row = df[(df.robots == p.robots)].iloc[0]
        assert row["successes"] == int(alone.success.sum()) and 0 < row["successes"]


@pytest.mark.parametrize("engine", ["reference", "fast"])
def test_a_point_seed_of_another_point_or_root_seed_is_refused(engine):
    p = wb.load_scenario("s3").params(rule="rvb", robots=6)
    other = p.replace(robots=7)
    own = rng.point_seed_of(p, 3)
    base = engines.run_trials(p, 5, 3, engine=engine)
    given = engines.run_trials(p, 5, 3, engine=engine, point_seed=own)
    assert given.time.tolist() == base.time.tolist()
    wrong = [rng.point_seed_of(other, 3),  # another point's
             rng.point_seed_of(p, 4),  # another root seed's
             int(own),  # the right number, but not made by point_seed: where it came from is unknown
             12345]
    for bad in wrong:
        with pytest.raises(ParameterError) as err:
            engines.run_trials(p, 5, 3, engine=engine, point_seed=bad)
        assert str(err.value).startswith("point_seed: ")
        with pytest.raises(ParameterError, match="^point_seed: "):  # the engines' own entry points too
            (fast if engine == "fast" else reference).run_trials(p, 5, 3, point_seed=bad)


def test_a_point_seed_checked_for_one_point_is_still_refused_for_another():
    p = wb.load_scenario("s3").params(rule="rvb", robots=6)
    own = rng.point_seed_of(p, 3)
    engines.run_trials(p, 2, 3, engine="reference", point_seed=own)  # checked against p now
    for other in (p.replace(robots=7), p.replace(w_time=p.w_time + 1)):
        with pytest.raises(ParameterError, match="^point_seed: "):
            engines.run_trials(other, 2, 3, engine="reference", point_seed=own)


@pytest.mark.parametrize("value", ["-1", str(2**63)])
def test_the_view_commands_seed_errors_are_those_of_checks_py(value, tmp_path, capsys):
    from weaverbots.cli import main

    code = main(["view", "--scenario", "s1", "--rule", "rvb", "--robots", "3", "--seed", value,
                 "--out", str(tmp_path / "v.png")])
    err = capsys.readouterr().err
    with pytest.raises(ParameterError) as want:
        checks.check_seed(int(value))
    assert code == 2 and err == f"error: {want.value}\n" and not (tmp_path / "v.png").exists()


def test_a_point_seed_travels_to_processes_and_workers_with_where_it_came_from():
    p = wb.load_scenario("s3").params(rule="rvb", robots=6)
    own = rng.point_seed_of(p, 3)
    back = pickle.loads(pickle.dumps(own))
    assert type(back) is rng.PointSeed and int(back) == int(own)
    assert (back.root, back.identity) == (3, p.canonical_json())
    assert rng.resolve_point_seed(p, 3, back) is back
    # as text it is the number (kernels' sources, JSON and messages write it so)
    assert str(own) == f"{own}" == json.dumps(own) == str(int(own))


def test_the_engines_checks_are_those_of_checks_py():
    """One home per check: the engines refuse a count with the very words of :mod:`weaverbots.checks`."""
    p = wb.load_scenario("s3").params(rule="rvb", robots=6)

    def message(call):
        with pytest.raises(ParameterError) as err:
            call()
        return str(err.value)

    for bad in (0, -1, True, 2.0):
        assert message(lambda: engines.run_trials(p, 1, workers=bad)) == message(lambda: checks.check_workers(bad))
        assert message(lambda: engines.run_trials(p, bad)) == message(lambda: checks.check_trials(bad))
        assert message(lambda: fast.run_trials(p, bad)) == message(lambda: checks.check_trials(bad))
    for bad in (-1, True, "0"):
        assert message(lambda: engines.run_trials(p, 1, first=bad)) == message(lambda: checks.check_first(bad))
        assert message(lambda: fast.run_trials(p, 1, first=bad)) == message(lambda: checks.check_first(bad))
    for bad in (-1, True, 2**63, "7"):
        assert message(lambda: rng.point_seed(p.canonical_json(), bad)) == message(lambda: checks.check_seed(bad))
    # a NumPy integer is a count (trial indices out of arrays), as before
    batch = fast.run_trials(p, np.int64(3), 0, np.int64(2))
    assert batch.first == 2 and len(batch.time) == 3


def test_workers_none_is_every_core_checks_py_counts(monkeypatch):
    """``workers=None`` runs on :func:`weaverbots.checks.default_workers` threads, not a number of its own."""
    p = wb.load_scenario("s3").params(rule="rvb", robots=6)
    pieces = []
    real = fast.run_trials
    monkeypatch.setattr(fast, "run_trials", lambda *a, **kw: pieces.append(a[1]) or real(*a, **kw))
    for cores in (3, 5):
        monkeypatch.setattr(checks, "default_workers", lambda: cores)
        pieces.clear()
        batch = engines.run_trials(p, 6400, 1, workers=None)
        # a few pieces per thread (engines.MIN_PIECE trials at least), the same trials
        assert len(pieces) == 4 * cores and sum(pieces) == 6400
        assert batch.equals(real(p, 6400, 1))
