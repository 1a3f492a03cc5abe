"""The compare study: environments kept apart, measures and regrets from the rows, the report, the CLI."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from weaverbots.compare import ComparePlan, HELDOUT_SEED, run_compare, selection, study_environments
from weaverbots.compare.defaults import SELECTION_SEED

TINY = dataclasses.replace(ComparePlan.quick(), scenarios=("s1",), trials=40, tune_budget=2, tune_trials=20,
                           confirm_top=1, confirm_trials=20)


def test_held_out_scenarios_are_never_in_the_selection():
    held = {e.scenario.name for e in study_environments() if e.group == "generated"}
    chosen_on = {e.scenario.name for e in selection()}
    assert held and not held & chosen_on
    assert all(e.group != "generated" for e in selection())
    # the random orders the defaults were chosen on are not the study's
    study_orders = {e.layout_seed for e in study_environments() if e.layout == "fixed"}
    assert study_orders and not study_orders & {e.layout_seed for e in selection() if e.layout == "fixed"}
    assert HELDOUT_SEED != 0 and SELECTION_SEED != 14


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp") / "study"
    return out, run_compare(out, TINY, rules=["exploring", "rvb", "rvb-wait"], figures=False)


@pytest.mark.slow
def test_the_study_computes_regret_from_its_rows(tiny):
    out, res = tiny
    r = res.results
    assert set(r["group"]) == {"paper", "random orders", "generated"}
    assert set(r["rule"]) == {"exploring", "rvb", "rvb-wait", "rvb-tuned", "rvb-shortwait"}
    assert any("fixed short wait" in h for h in res.headline)
    for env, part in r.groupby("environment"):
        tuned = part[part["rule"] == "rvb-tuned"].iloc[0]
        for row in part.itertuples():
            assert row.regret == pytest.approx(tuned.rate - row.rate)
            assert row.regret_low <= row.regret <= row.regret_high
            assert row.rate == pytest.approx(row.successes / row.trials)
    # the tuned point is the tuned parameters, re-run on the study's own trials
    tuned = r[r["rule"] == "rvb-tuned"]
    saved = json.loads((out / "tuned.json").read_text())["tuned"]
    for row in tuned.itertuples():
        assert row.ke_base == pytest.approx(saved[row.environment]["ke_base"])
    assert (out / "report.md").read_text().count("held-out") >= 1
    assert any("smallest regret" in h for h in res.headline)


@pytest.mark.slow
def test_the_short_wait_control_is_rvb_with_the_short_fixed_wait(tiny):
    # rvb-shortwait must be rvb itself with w_time = round(w_time * wait_base), here
    # round(150 * 0.05) = 8 steps, run on the study's trials: recompute each of its rows
    from weaverbots.engines import run_point

    _, res = tiny
    envs = {e.label: e for e in study_environments(TINY.robots, TINY.orders, TINY.generated, TINY.scenarios)}
    short = res.results[res.results["rule"] == "rvb-shortwait"]
    assert len(short) == len(envs)
    for row in short.itertuples():
        p = envs[row.environment].params("rvb-wait")
        wait = math.floor(p.w_time * p.wait_base + 0.5)
        assert wait == 8
        expected = run_point(envs[row.environment].params("rvb", w_time=wait), TINY.trials, 14)
        assert row.successes == expected.successes and row.time_mean == pytest.approx(expected.time_mean, nan_ok=True)


@pytest.mark.slow
def test_a_rerun_reuses_the_tuning_and_the_store(tiny):
    out, res = tiny
    again = run_compare(out, TINY, rules=["exploring", "rvb", "rvb-wait"], figures=False)
    assert again.tuned == res.tuned
    assert again.results.equals(res.results)


def test_a_folder_of_other_files_is_refused(tmp_path):
    from weaverbots._io import OutputError

    (tmp_path / "mine.txt").write_text("keep")
    with pytest.raises(OutputError, match="holds files but no weaverbots-study.json"):
        run_compare(tmp_path, TINY)
    assert (tmp_path / "mine.txt").read_text() == "keep"


def test_a_folder_that_cannot_be_made_or_holds_a_link_is_refused_before_anything_runs(tmp_path):
    # The shared folder check (weaverbots.study_folder.claim): compare's own copy let both through.
    from weaverbots._io import OutputError

    (tmp_path / "file.txt").write_text("keep")
    with pytest.raises(OutputError, match="cannot be made"):
        run_compare(tmp_path / "file.txt" / "study", TINY)
    study = tmp_path / "study"
    study.mkdir()
    (study / "tuned.json").symlink_to(tmp_path / "file.txt")
    with pytest.raises(OutputError, match="not a regular file"):
        run_compare(study, TINY)
    assert (tmp_path / "file.txt").read_text() == "keep" and sorted(p.name for p in study.iterdir()) == ["tuned.json"]


def test_cli_bad_input_is_one_error_line(tmp_path, capsys):
    from weaverbots.cli import main

    for args, field in ((["--rule", "nope"], "rule"), (["--seed", "-1"], "seed"), (["--trials", "x"], "trials")):
        code = main(["compare", "--out", str(tmp_path / "o"), *args])
        err = capsys.readouterr().err
        assert code == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:") and field in lines[0]
        assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("rates,why", [([0.5], "1 cluster, at least 2 needed"),
                                       ([0.5, 0.7], "every cluster's mean difference is the same")])
def test_an_uncomputed_clustered_test_is_reported_as_not_tested(rates, why):
    # Constructed rows: rvb-wait equal to rvb in every environment, or only one scenario.
    import pandas as pd

    from weaverbots.compare.findings import headline
    from weaverbots.compare.measures import group_summary
    from weaverbots.compare.plan import TUNED

    rows = []
    for i, rate in enumerate(rates):
        for rule, r in (("rvb", rate), (TUNED, rate + 0.1), ("rvb-wait", rate)):
            rows.append({"group": "generated", "environment": f"g{i}/12", "cluster": f"g{i}", "rule": rule,
                         "rate": r, "time_mean": 100.0, "restricted_time": 200.0, "regret": rate + 0.1 - r,
                         "vs_rvb_low": -0.05, "vs_rvb_high": 0.05})
    summary = group_summary(pd.DataFrame(rows))
    wait = summary[(summary.group == "generated") & (summary.rule == "rvb-wait")].iloc[0]
    assert math.isnan(wait.p) and wait.untested == why
    text = " ".join(headline(summary, pd.DataFrame(rows)))
    assert f"rvb-wait against rvb at its defaults (held out): rate difference +0.000 (not tested: {why})" in text


def test_the_rules_a_user_asked_for_each_get_a_finding():
    # compare --rule exploring named exploring in no finding: only the adaptive rules had one.
    import pandas as pd

    from weaverbots.compare.findings import headline
    from weaverbots.compare.measures import group_summary
    from weaverbots.compare.plan import TUNED

    def rows_of(environments):
        rows = []
        for i in range(environments):
            for rule, r in (("rvb", 0.6), (TUNED, 0.7), ("exploring", 0.4 + 0.01 * i), ("rvb-wait", 0.6)):
                rows.append({"group": "generated", "environment": f"g{i}/12", "cluster": f"g{i}", "rule": rule,
                             "rate": r, "time_mean": 100.0, "restricted_time": 200.0, "regret": 0.7 - r,
                             "vs_rvb_low": -0.05, "vs_rvb_high": 0.05})
        return pd.DataFrame(rows)

    rows = rows_of(3)
    summary = group_summary(rows)
    default = " ".join(headline(summary, rows))
    asked = " ".join(headline(summary, rows, ["exploring", "rvb"]))
    assert "rvb-wait against rvb at its defaults" in default and "exploring against rvb" not in default
    assert "exploring against rvb at its defaults (held out): rate difference -0.190" in asked
    assert "rvb-wait against rvb" not in asked and "rvb against rvb" not in asked
    assert "(3 environments, 3 scenarios as clusters;" in asked
    one = rows_of(1)
    assert "(1 environment, 1 scenario as a cluster;" in " ".join(headline(group_summary(one), one))


def test_the_clustered_test_counts_a_scenario_once_and_matches_a_mixed_model():
    # Three robot counts per scenario move together: the test's unit is the scenario.
    import numpy as np
    import pandas as pd
    import statsmodels.formula.api as smf

    from weaverbots.compare.stats import clustered

    rng = np.random.default_rng(5)
    clusters = pd.Series([f"g{i}" for i in range(6) for _ in range(3)], index=[f"e{j}" for j in range(18)])
    diff = pd.Series(np.repeat(rng.normal(0.02, 0.05, 6), 3) + rng.normal(0, 0.01, 18), index=clusters.index)
    got = clustered(diff, clusters)
    means = diff.groupby(clusters).mean()
    assert got["clusters"] == 6 and got["mean"] == pytest.approx(diff.mean())
    from scipy import stats

    assert got["p"] == pytest.approx(stats.ttest_1samp(means, 0).pvalue)
    # 18 environments taken as independent would claim far more certainty
    assert got["p"] > stats.ttest_1samp(diff, 0).pvalue
    # the same standard error as a random-intercept mixed model (REML) on the balanced design
    import warnings

    with warnings.catch_warnings():  # statsmodels' boundary check is spurious here: the SEs agree below
        warnings.simplefilter("ignore")
        fit = smf.mixedlm("d ~ 1", pd.DataFrame({"d": diff, "g": clusters}), groups="g").fit(reml=True)
    se = (got["high"] - got["mean"]) / stats.t(5).ppf(0.975)
    assert fit.bse["Intercept"] == pytest.approx(se, rel=1e-4)


@pytest.mark.parametrize("regrets, says", [
    ([0.05, 0.10, 0.10], "exploring has the smallest regret (the tuned rvb's rate minus its own): +0.050"),
    ([0.10, 0.10, 0.20], "exploring and rvb-wait share the smallest regret (the tuned rvb's rate minus its own): "
                         "+0.100 each (95% CIs exploring [+0.050, +0.150]; rvb-wait [+0.050, +0.150]"),
])
def test_the_smallest_regret_names_every_rule_that_has_it(regrets, says):
    """A tie at the smallest regret (common in a quick study) names each rule at it; one of them was named
    as if it alone had it."""
    import pandas as pd

    from weaverbots.compare.findings import _regret_sentence
    from weaverbots.compare.plan import HELD_OUT, TUNED

    rules = ["exploring", "rvb-wait", "rvb"]
    summary = pd.DataFrame([{"group": HELD_OUT, "rule": r, "regret": g, "regret_low": g - 0.05,
                             "regret_high": g + 0.05, "clusters": 6, "rate": 0.9 - g} for r, g in zip(rules, regrets)]
                           + [{"group": HELD_OUT, "rule": TUNED, "regret": 0.0, "regret_low": 0.0,
                               "regret_high": 0.0, "clusters": 6, "rate": 0.9}])
    part = pd.DataFrame({"environment": ["a", "b"], "cluster": ["a", "b"]})
    sentence = _regret_sentence(summary, part, HELD_OUT)
    assert says in sentence, sentence
    assert sentence.endswith("rvb at its defaults: " + f"{regrets[2]:+.3f} (95% CI [{regrets[2] - 0.05:+.3f}, "
                             f"{regrets[2] + 0.05:+.3f}]).")
