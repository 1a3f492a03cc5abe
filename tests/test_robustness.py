"""The robustness study (issue 21): its points, its statistics, its folder and its command."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from weaverbots.cli import main
from weaverbots.params import defaults
from weaverbots.robustness import DEGRADATIONS, RobustnessPlan, run_robustness
from weaverbots.robustness.analysis import NOT_REACHED, advantage, curve
from weaverbots.robustness.study import points

TINY = dataclasses.replace(RobustnessPlan.quick(), orders=0, trials=3, rules=("exploring", "rvb"))


def test_every_degradation_has_five_or_more_levels_from_the_ideal_and_a_realistic_one():
    for d in DEGRADATIONS:
        assert len(d.levels) >= 6 and d.levels[0] == defaults()[d.parameter] and d.realistic in d.levels[1:]
        assert len(set(d.levels)) == len(d.levels)


def test_the_ideal_level_is_one_point_shared_by_every_degradation():
    labels, unique = points(TINY)
    level0 = {lab["point"] for lab in labels if lab["level_index"] == 0}
    assert len(level0) == len(TINY.rules)  # one environment: one ideal point per rule
    assert all(not unique[i].imperfect for i in level0)
    assert len(unique) == len(TINY.rules) * (1 + sum(len(d.levels) - 1 for d in DEGRADATIONS))


def test_the_breaking_point_is_the_first_level_significantly_a_margin_below():
    n = np.full(5, 1000)
    c = curve([900, 890, 850, 700, 100], n)  # drops of 0.01, 0.05, 0.2, 0.8
    assert c.breaking == 3 and c.breaking_point([0, 1, 2, 3, 4]) == 3
    assert np.all(np.diff(c.p_adjusted[1:]) <= 0) and np.isnan(c.p_adjusted[0])
    flat = curve([900, 880, 860, 850, 840], n)  # nowhere 0.1 below, by any test
    assert flat.breaking is None and flat.breaking_point([0, 1, 2, 3, 4]) == NOT_REACHED
    assert c.low[0] < 0.9 < c.high[0]


def test_an_advantage_is_held_only_when_its_interval_excludes_zero():
    a, b = curve([900, 700], [1000, 1000]), curve([700, 690], [1000, 1000])
    assert advantage(a, b, 0, 0).verdict == "holds"
    assert advantage(a, b, 1, 1).verdict == "not shown"
    assert advantage(b, a, 0, 0).verdict == "reversed"


@pytest.mark.slow
def test_the_study_writes_its_folder_in_the_issues_shape_and_a_rerun_reuses_the_store(tmp_path):
    out = tmp_path / "robust"
    res = run_robustness(out, TINY, engine="reference", workers=1, figures=False)
    data = json.loads((out / "robustness.json").read_text())
    assert data == res.to_json() and list(data) == ["degradations"]
    assert [d["name"] for d in data["degradations"]] == [d.name for d in DEGRADATIONS]
    for d in data["degradations"]:
        assert set(d) == {"name", "parameter", "levels", "rules"} and set(d["rules"]) == set(TINY.rules)
        for c in d["rules"].values():
            assert set(c) == {"rates", "low", "high", "breaking_point"}
            assert len(c["rates"]) == len(d["levels"])
            assert c["breaking_point"] == NOT_REACHED or c["breaking_point"] in d["levels"][1:]
    # the ideal level is the same rows in every degradation
    ideal = {json.dumps([c["rules"][r]["rates"][0] for r in TINY.rules]) for c in data["degradations"]}
    assert len(ideal) == 1
    report = (out / "report.md").read_text()
    assert "degrades most gracefully" in report or "not ranked" in report
    rows = (out / "robustness.csv").read_text().splitlines()
    assert len(rows) == 1 + len(TINY.rules) * sum(len(d.levels) for d in DEGRADATIONS)
    again = run_robustness(out, TINY, engine="reference", workers=1, figures=False)
    assert again.to_json() == res.to_json()


def test_the_command_refuses_a_folder_of_another_study_and_another_seed(tmp_path, capsys):
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["robustness", "--out", str(other), "--quick", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


@pytest.mark.slow
def test_the_quick_command_writes_every_output(tmp_path, capsys):
    out = tmp_path / "q"
    assert main(["robustness", "--out", str(out), "--quick", "--quiet"]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"robustness.json", "robustness.csv", "report.md", "curves.png", "breaking_points.svg",
            "store"} <= names
    assert "degrades most gracefully" in capsys.readouterr().out
