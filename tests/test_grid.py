"""Grid expansion: robot ranges, the product of every listed value, bad grids."""

from __future__ import annotations

import pytest

from weaverbots import Params, load_scenario
from weaverbots.cli._common import parse_set_lists
from weaverbots.errors import ParameterError, WeaverbotsError
from weaverbots.experiments import Grid, Point, as_points, expand_grid, parse_robots, split_trials


@pytest.mark.parametrize("spec, expected", [
    ("3..20", list(range(3, 21))),
    ("4,8,12", [4, 8, 12]),
    ("3..20:2", [3, 5, 7, 9, 11, 13, 15, 17, 19]),
    ("3..6,10", [3, 4, 5, 6, 10]),
    ("7", [7]),
    (" 3 .. 5 ", [3, 4, 5]),
    ("5..5", [5]),
    (12, [12]),
    ([3, 9], [3, 9]),
])
def test_parse_robots_lists_and_ranges(spec, expected):
    assert parse_robots(spec) == expected


@pytest.mark.parametrize("spec", ["3..", "5..3", "a..b", "3..20:0", "3..20:-1", "", " ", "0", "3.5",
                                  "-2..3", "3,,4", "..4", []])
def test_parse_robots_rejects_malformed(spec):
    with pytest.raises(ParameterError) as info:
        parse_robots(spec)
    assert info.value.field == "robots"
    assert "allowed" in str(info.value)


def test_grid_is_the_product_in_order():
    pts = expand_grid(["s1", "s3"], ["exploring", "rvb"], "3..5", {"alpha": [0.5, 1.0]})
    assert len(pts) == 2 * 2 * 3 * 2
    got = [(p.scenario, p.params.rule, p.params.robots, p.params.alpha) for p in pts]
    assert got[:4] == [("s1", "exploring", 3, 0.5), ("s1", "exploring", 3, 1.0),
                       ("s1", "exploring", 4, 0.5), ("s1", "exploring", 4, 1.0)]
    assert got[-1] == ("s3", "rvb", 5, 1.0)
    # Every point is the scenario's parameters with the grid's values on top.
    assert pts[0].params == load_scenario("s1").params(rule="exploring", robots=3, alpha=0.5)
    assert all(isinstance(p, Point) and isinstance(p.params, Params) for p in pts)


def test_list_valued_set_keeps_its_brackets():
    one = parse_set_lists(["state_units=[1,2,4,8]"])
    two = parse_set_lists(["state_units=[1,2],[1,4]"])
    assert len(expand_grid("s1", "rvb", "3", one)) == 1
    pts = expand_grid("s1", "rvb", "3", two)
    assert [p.params.state_units for p in pts] == [(1.0, 2.0), (1.0, 4.0)]


def test_set_overrides_scenario_and_repeats_are_dropped():
    pts = expand_grid("s1", "rvb", "3,3,4", {"w_time": [100, 100]})
    assert [(p.params.robots, p.params.w_time) for p in pts] == [(3, 100), (4, 100)]


def test_same_parameters_under_two_scenario_names_are_two_points(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('state_units = [1, 1, 1, 1, 1, 1, 1, 4, 4, 4, 4, 4, 4, 4, 8]\n')
    pts = expand_grid(["s1", str(f)], "rvb", "3")
    assert [p.scenario for p in pts] == ["s1", "mine"]
    assert pts[0].identity == pts[1].identity


@pytest.mark.parametrize("sets, field", [
    ({"nonsense": [1]}, "nonsense"),
    ({"rule": ["rvb"]}, "rule"),
    ({"robots": [3]}, "robots"),
    ({"alpha": []}, "alpha"),
    ({"ke_base": [200]}, "ke_base"),  # out of (0, 180]: caught while expanding, before any work
])
def test_bad_sets_are_errors(sets, field):
    with pytest.raises(ParameterError) as info:
        expand_grid("s1", "rvb", "3", sets)
    assert info.value.field == field


def test_empty_axes_and_unknown_names_are_errors():
    with pytest.raises(ParameterError, match="rule"):
        expand_grid("s1", [], "3")
    with pytest.raises(ParameterError, match="scenario"):
        expand_grid([], "rvb", "3")
    with pytest.raises(ParameterError, match="rule"):
        expand_grid("s1", "no-such-rule", "3")
    with pytest.raises(WeaverbotsError, match="no-such-scenario"):
        expand_grid("no-such-scenario", "rvb", "3")


def test_as_points_accepts_every_form():
    p = load_scenario("s2").params(rule="local", robots=5)
    assert as_points(p) == [Point("custom", p)]
    assert as_points([("s2", p)]) == [Point("s2", p)]
    grid = Grid.make("s2", "local", "5")
    assert as_points(grid) == [Point("s2", p)]
    assert as_points({"scenarios": "s2", "rules": "local", "robots": 5}) == [Point("s2", p)]
    with pytest.raises(ParameterError):
        as_points([])
    with pytest.raises(ParameterError):
        as_points({"scenarios": "s2", "rules": "local"})


def test_grid_to_dict_is_json_ready():
    g = Grid.make(["s1"], ["rvb"], "3..4", {"state_units": [[1, 2]], "alpha": [1.0]})
    assert g.to_dict() == {"scenarios": ["s1"], "rules": ["rvb"], "robots": [3, 4],
                           "sets": {"state_units": [[1, 2]], "alpha": [1.0]}}


@pytest.mark.parametrize("trials, chunk", [(1, 5000), (500, 5000), (5000, 5000), (5001, 5000), (12345, 1000), (10, 3)])
def test_split_trials_covers_every_trial_once(trials, chunk):
    pieces = split_trials(trials, chunk)
    assert pieces[0][0] == 0
    assert all(a + n == b for (a, n), (b, _) in zip(pieces, pieces[1:]))
    assert sum(n for _, n in pieces) == trials
    assert max(n for _, n in pieces) <= chunk
    assert max(n for _, n in pieces) - min(n for _, n in pieces) <= 1


def test_pack_groups_consecutive_chunks_without_splitting_any():
    from weaverbots.experiments.execution import Chunk, pack

    p = load_scenario("s1").params(rule="rvb", robots=3)
    chunks = [Chunk(i, p, 0, 0, n, i) for i, n in enumerate([500, 500, 500, 4000, 6000, 100])]
    tasks = pack(chunks, 1200)
    assert [[c.index for c in t] for t in tasks] == [[0, 1], [2], [3], [4], [5]]
    assert [c for t in tasks for c in t] == chunks  # all, once, in order
    assert pack([], 100) == []
    # Guided, with parallelism: at most max_trials, and at most 1/(2 * workers)
    # of what is left (but one chunk at least), so the last tasks are small.
    many = [Chunk(i, p, 0, 0, 500, i) for i in range(100)]
    tasks = pack(many, 5000, 2)
    sizes = [sum(c.trials for c in t) for t in tasks]
    assert [c for t in tasks for c in t] == many
    assert sizes == [5000] * 7 + [3500, 2500, 2000, 1500, 1000, 1000] + [500] * 7
    left = 50_000
    for size in sizes:
        assert size <= max(500, min(5000, -(-left // 4)))
        left -= size
    assert [len(t) for t in pack(many[:3], 5000, 8)] == [1, 1, 1]
    assert pack(many, 5000) == pack(many, 5000, 0)  # without parallelism: max_trials only
