"""The reproduction end to end: outputs, a rerun from the store, what-if runs,
the report following the numbers, and bad input to its options."""

from __future__ import annotations

import json
import os

import pytest

from weaverbots._io import OutputError

from weaverbots.cli import main
from weaverbots.reproduce import CLAIMS, claim_score, evaluate_claims, reproduce
from weaverbots.reproduce import grades as G
from weaverbots.reproduce.figures import FIGURES
from weaverbots.reproduce.report import output_names
from weaverbots.reproduce.study import Grid, StudyPlan, contexts, study_points

#: A plan small enough for a test: every context kind, few points.
TINY = StudyPlan(full=Grid((6, 12, 18), (0.25, 1.0, 3.0), (30.0, 180.0)),
                 coarse=Grid((6, 12, 18), (0.25, 1.0, 3.0), (30.0, 180.0)), orders=2, seeds=2,
                 perturbations=(("capacity", 0), ("alpha", 1.5)), alt_sensitivity_robots=None)


@pytest.mark.slow
def test_study_contexts_cover_every_reading_perturbation_and_seed():
    plan = StudyPlan()
    keys = [c.key for c in contexts(plan)]
    assert keys[:2] == ["leaf", "shuffled"] and len(keys) == len(set(keys))
    assert sum(k.startswith("fixed:") for k in keys) == 32 >= 32
    # stability where the headline is: both readings on their full grid at every root seed
    seeds = [c for c in contexts(plan) if c.kind == "seed"]
    assert sorted(c.key for c in seeds) == ["leaf/seed+1", "leaf/seed+2", "shuffled/seed+1", "shuffled/seed+2"]
    assert {c.grid for c in seeds} == {"full"} and {c.layout for c in seeds} == {"leaf", "shuffled"}
    sp = study_points(plan)
    full_leaf = {(e.part, e.scenario, e.params.rule, e.params.robots) for e in sp.entries if e.context == "leaf"}
    assert full_leaf == {(e.part, e.scenario, e.params.rule, e.params.robots) for e in sp.entries
                         if e.context == "leaf/seed+2"}
    fixed = {e.params.layout_seed for e in sp.entries if e.params.layout == "fixed"}
    assert fixed == set(range(32))
    # alpha and ke_base perturbations move only Figs. 10-13's curves
    alpha15 = [e for e in sp.entries if e.context == "set:alpha=1.5"]
    assert {e.params.alpha for e in alpha15 if e.part == "curve" and e.params.rule == "rvb"} == {1.5}
    assert {e.params.alpha for e in alpha15 if e.part == "alpha"} == set(plan.coarse.alphas)


@pytest.mark.slow
def test_reproduction_end_to_end_and_rerun(tmp_path, capsys):
    import matplotlib

    matplotlib.rcParams["font.size"] = 5.5  # a caller's own setting, which the figures must leave alone
    before = dict(matplotlib.rcParams)
    out = tmp_path / "rep"
    res = reproduce(out, trials=30, seed=0, plan=TINY)
    assert dict(matplotlib.rcParams) == before
    matplotlib.rcdefaults()
    for name in output_names():
        assert (out / name).is_file() and (out / name).stat().st_size > 100, name
    report = (out / "report.md").read_text()
    first = report.index("## Claims x readings")
    assert first < report.index("## The claims, one by one") < report.index("## Provenance")
    for c in CLAIMS:
        assert c.id in report and c.words[:40] in report
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(FIGURES) and "https://" not in page
    data = json.loads((out / "claims.json").read_text())
    assert [c["id"] for c in data["claims"]] == [c.id for c in CLAIMS]
    one = data["claims"][0]
    assert set(one["readings"]) == {"leaf", "shuffled"} and len(one["fixed_orders"]["orders"]) == 2
    assert one["readings"]["leaf"]["verdict"] in G.VERDICTS and one["test"]
    assert {r: set(v) for r, v in one["seeds"].items()} == {"leaf": {"0", "1"}, "shuffled": {"0", "1"}}
    check_the_verdicts_a_referee_reads(data)
    csv = (out / "points.csv").read_text().splitlines()
    assert len(csv) == len(res.points) + 1 and "layout_seed" in csv[0]
    # a rerun takes every point from the stores and draws nothing again
    mtime = os.stat(out / "fig12_s3.png").st_mtime_ns
    again = reproduce(out, trials=30, seed=0, plan=TINY)
    assert again.computed == 0 and again.reused == len(again.points)
    assert os.stat(out / "fig12_s3.png").st_mtime_ns == mtime
    assert [v.summary for v in again.verdicts["leaf"]] == [v.summary for v in res.verdicts["leaf"]]


def check_the_verdicts_a_referee_reads(data: dict) -> None:
    """What claims.json must show in every context (issue 18): no "does not hold"
    without a contradicted part, no "inconclusive" with one; every part with a p
    has its Benjamini-Hochberg q; every bootstrap's Monte Carlo error within
    0.005; each ensemble grade as its fractions say."""
    for key, vs in data["contexts"].items():
        for v in vs:
            contradicted = G.CONTRADICTED in v["parts"].values()
            assert contradicted or v["verdict"] != G.FAILS, (key, v["claim"])
            assert not contradicted or v["verdict"] != G.INCONCLUSIVE, (key, v["claim"])
            for part, t in v["tests"].items():
                assert (t["p"] is None) == (t.get("q") is None), (key, v["claim"], part)
                assert t.get("mc_error", 0.0) <= 0.005
    for c in data["claims"]:
        f, grade = c["fixed_orders"]["fractions"], c["fixed_orders"]["verdict"]
        assert grade != G.HOLDS or f.get(G.HOLDS, 0) >= 0.8
        assert grade != G.PARTLY or f.get(G.HOLDS, 0) > 0 or f.get(G.PARTLY, 0) > 0.5
        assert grade not in (G.FAILS, G.INCONCLUSIVE) or f.get(G.HOLDS, 0) == 0 or f.get(G.FAILS, 0) > 0.5
        moved = c["parts_that_move"]
        assert c["stable"] == (not moved and all(len(set(v.values())) == 1 for v in c["seeds"].values()))


def test_a_claim_is_unstable_when_a_part_moves_with_the_seed():
    from weaverbots.reproduce.readings import ClaimAcross

    a = ClaimAcross("x", seeds={"leaf": {0: G.PARTLY, 1: G.PARTLY}},
                    seed_parts={"leaf": {0: {"s1": G.SUPPORTED, "s2": G.INCONCLUSIVE},
                                         1: {"s1": G.SUPPORTED, "s2": G.CONTRADICTED}}})
    assert a.moved() == {"leaf": {"s2": {0: G.INCONCLUSIVE, 1: G.CONTRADICTED}}}
    assert a.stability_sentence() == ("Unstable: under leaf partly holds at seed 0, 1 (parts that move: s2: "
                                      "inconclusive at 0, contradicted at 1).")


def test_what_if_alpha_zero_breaks_the_rvb_claims():
    # alpha = 0: Ke = KeBase = 180 always, so rvb explores the whole circle and
    # is no better than exploring; its claims must not hold, the report must say so.
    base = {v.claim: v for v in evaluate_claims(seed=1, trials=300)}
    zero = {v.claim: v for v in evaluate_claims({"alpha": 0}, seed=1, trials=300)}
    for claim in ("rvb-improves", "rvb-near-highest"):
        assert base[claim].verdict == G.HOLDS, base[claim].summary
        assert zero[claim].verdict == G.FAILS, zero[claim].summary
        assert zero[claim].summary != base[claim].summary
    assert claim_score(list(zero.values())) < claim_score(list(base.values()))


@pytest.mark.slow
def test_cli_what_if_header_and_json(tmp_path, capsys, monkeypatch):
    import weaverbots.reproduce as R

    monkeypatch.setattr(R.StudyPlan, "quick", classmethod(lambda cls: TINY))
    # the figures are the end-to-end test's; here only the header and the JSON matter
    monkeypatch.setattr("weaverbots.reproduce.figures.start_figures", lambda out, long, plan: None)
    out = tmp_path / "w"
    code = main(["reproduce", "--out", str(out), "--quick", "--trials", "20", "--seed", "3",
                 "--set", "capacity=0", "--set", "w_time=120", "--json"])
    got = json.loads(capsys.readouterr().out)
    assert code == 0 and got["overrides"] == {"capacity": 0, "w_time": 120} and got["seed"] == 3
    report = (out / "report.md").read_text()
    assert "capacity=0, w_time=120" in report and "--set capacity=0 --set w_time=120" in report
    assert {c["claim"] for c in got["claims"]} == {c.id for c in CLAIMS}


@pytest.mark.parametrize("args,field", [
    (["--set", "robots=3"], "robots"),
    (["--set", "layout=shuffled"], "layout"),
    (["--set", "capacity=1"], "capacity"),
    (["--set", "nonsense=1"], "nonsense"),
    (["--set", "w_time"], "--set"),
    (["--seed", "-1"], "seed"),
    (["--trials", "0"], "trials"),
])
def test_bad_input_one_error_line_exit_2_nothing_written(tmp_path, capsys, args, field):
    out = tmp_path / "x"
    code = main(["reproduce", "--out", str(out), "--quick", *args])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"error: {field}") and err.count("\n") == 1, err
    assert not out.exists()


def test_a_non_regular_output_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "y"
    out.mkdir()
    os.mkfifo(out / "report.md")
    code = main(["reproduce", "--out", str(out), "--quick"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: out") and "report.md" in err
    assert sorted(p.name for p in out.iterdir()) == ["report.md"]


@pytest.mark.parametrize("held, why", [(["results.sqlite", "manifest.json"], "holds a sweep study"),
                                       (["report.md"], "holds files but no weaverbots-study.json"),
                                       (["points.csv", "notes.txt"], "holds files but no weaverbots-study.json")])
def test_a_folder_reproduce_did_not_write_is_refused_and_left_alone(tmp_path, capsys, held, why):
    # a sweep's store folder, or a user's own report.md / points.csv: nothing may be mixed in or replaced
    out = tmp_path / "s"
    out.mkdir()
    for name in held:
        (out / name).write_text("mine")
    code = main(["reproduce", "--out", str(out), "--quick"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: out") and why in err, err
    assert err.count("\n") == 1
    assert sorted(p.name for p in out.iterdir()) == sorted(held)
    assert all((out / name).read_text() == "mine" for name in held)


def test_a_folder_reproduce_wrote_is_accepted_and_marked_first(tmp_path, monkeypatch):
    from weaverbots.study_folder import MARK_FILE, claim

    out = tmp_path / "r"
    out.mkdir()
    # the mark is written before any simulation: an interrupted run is recognised on resume
    seen = {}

    def stop(*a, **k):
        seen["marked"] = (out / MARK_FILE).is_file()
        raise KeyboardInterrupt

    import weaverbots.reproduce as R
    monkeypatch.setattr(R, "run_entries", stop)
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, trials=5, seed=0, plan=TINY, draw=False)
    assert seen == {"marked": True}
    mark = json.loads((out / MARK_FILE).read_text())
    assert mark["kind"] == "reproduce" and mark["written_by"] == "weaverbots reproduce"
    key = R.study_key(5, 0, {}, TINY)
    assert claim(out, "reproduce", key).marked  # the same study: its own folder
    with pytest.raises(OutputError, match="holds a reproduce study of other settings .seed 0 there, 1 here"):
        claim(out, "reproduce", R.study_key(5, 1, {}, TINY))


def test_the_shared_folder_check(tmp_path):
    from weaverbots.study_folder import MARK_FILE, claim

    def check(p, key=None):
        return claim(p, "x", {"seed": 1} if key is None else key, outputs=("a.md",))

    assert check(tmp_path / "new" / "deeper").path == tmp_path / "new" / "deeper"  # made with its parents
    assert not (tmp_path / "new").exists()  # nothing is created by the check
    (tmp_path / "empty").mkdir()
    check(tmp_path / "empty")
    (tmp_path / "file").write_text("x")
    for bad, words in [(tmp_path / "file", "is not a folder"), (tmp_path / "file" / "sub", "is not a folder")]:
        with pytest.raises(OutputError, match=words):
            check(bad)
    own = check(tmp_path / "own").create()
    (own / "a.md").write_text("old")
    assert check(own).marked
    with pytest.raises(OutputError, match="holds a x study of other settings .seed 1 there, 2 here"):
        check(own, {"seed": 2})
    with pytest.raises(OutputError, match="holds a x study, which weaverbots x wrote, not a y study"):
        claim(own, "y", {})
    (own / "a.md").unlink()
    (own / "a.md").mkdir()
    with pytest.raises(OutputError, match="a.md' exists and is not a regular file"):
        check(own)
    odd = tmp_path / "odd"
    odd.mkdir()
    (odd / MARK_FILE).mkdir()  # a mark that is no file marks nothing
    with pytest.raises(OutputError, match=f"{MARK_FILE}' exists and is not a regular file"):
        check(odd)


def test_the_matrix_sentences_follow_the_verdicts():
    from collections import Counter

    from weaverbots.reproduce.readings import ClaimAcross, advantage_sentence, matrix_sentences

    import pandas as pd

    def acr(leaf_holds):
        return [ClaimAcross(c.id, readings={"leaf": G.HOLDS if i < leaf_holds else G.FAILS, "shuffled": G.FAILS},
                            ensemble=dict(Counter({G.FAILS: 3, G.HOLDS: 1})), ensemble_verdict=G.FAILS,
                            fraction_holds=0.25) for i, c in enumerate(CLAIMS)]

    a, b = matrix_sentences(acr(2), 4), matrix_sentences(acr(5), 4)
    assert "Under leaf: 2 hold, 16 do not hold (of 18 claims)" in a[0]
    assert "Under leaf: 5 hold, 13 do not hold" in b[0] and "Under shuffled: 18 do not hold" in b[1]
    assert a[-1].startswith("Of the 2 claims that hold under leaf, under the fixed orders taken together 2 do not hold: ")
    assert b[-1].startswith("Of the 5 claims that hold under leaf, under the fixed orders taken together 5 do not hold: ")
    one = matrix_sentences(acr(1), 4)
    assert "Under leaf: 1 holds, 17 do not hold" in one[0] and one[-1].startswith("Of the 1 claim that holds under leaf")
    # grouped by the ensemble's verdict: a claim that partly holds is not said not to hold
    mixed = acr(3)
    mixed[0].ensemble_verdict, mixed[0].fraction_holds = G.PARTLY, 0.5
    last = matrix_sentences(mixed, 4)[-1]
    assert (f"1 partly holds: {CLAIMS[0].id} (holds under 50% of the orders); 2 do not hold: "
            f"{CLAIMS[1].id} (holds under 25% of the orders), {CLAIMS[2].id} (holds under 25% of the orders).") in last
    assert "Under 4 fixed random orders per scenario: 1 partly holds, 17 do not hold" in matrix_sentences(mixed, 4)[2]
    adv = pd.DataFrame({"context": ["leaf/coarse", "shuffled", "fixed:0", "fixed:1"], "scenario": "s1",
                        "advantage": [0.2, -0.1, -0.05, 0.1]})
    text = advantage_sentence(adv)
    assert "leaf +0.200" in text and "positive in 1 of 2" in text
