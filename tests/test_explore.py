"""The explorer without a browser: its inputs are the command line's, its numbers the sweep's.

The page itself, in Chromium, is tests/test_explore_browser.py.
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import socket
import sys

import pytest

import weaverbots as wb
from weaverbots.cli import main
from weaverbots.explore import Form, read_form
from weaverbots.explore import settings as st
from weaverbots.explore import work
from weaverbots.params import names, parse_value


def _sweep_error(args: list[str], capsys) -> str:
    """The one error line of ``weaverbots sweep ARGS``, without its ``error: `` (nothing is computed)."""
    assert main(["sweep", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err[len("error: "):].rstrip("\n")


#: The view the bad inputs go into, and the same as sweep options.
GOOD = Form(scenario="s3", rules=("rvb",), robots="3..5", trials="10")
GOOD_ARGS = ["--scenario", "s3", "--rule", "rvb", "--robots", "3..5", "--trials", "10"]


@pytest.mark.parametrize("change, args", [
    ({"values": {"ke_base": "200"}}, ["--set", "ke_base=200"]),
    ({"values": {"alpha": "abc"}}, ["--set", "alpha=abc"]),
    ({"values": {"w_time": "2.5"}}, ["--set", "w_time=2.5"]),
    ({"values": {"capacity": "2"}}, ["--set", "capacity=2"]),
    ({"values": {"state_units": "[1,0]"}}, ["--set", "state_units=[1,0]"]),
    ({"values": {"layout_seed": "3"}}, ["--set", "layout_seed=3"]),
    ({"values": {"layout": "spiral"}}, ["--set", "layout=spiral"]),
    ({"values": {"rvb_on_equal": "perhaps"}}, ["--set", "rvb_on_equal=perhaps"]),
    ({"values": {"fail_growth": "0.7"}}, ["--set", "fail_growth=0.7"]),  # rvb does not read it
    ({"robots": "5..3"}, ["--robots", "5..3"]),
    ({"trials": "0"}, ["--trials", "0"]),
    ({"trials": "\uff12"}, ["--trials", "\uff12"]),  # a full-width 2
    ({"seed": "-1"}, ["--seed", "-1"]),
    ({"rules": ("rvb", "best")}, ["--rule", "best"]),
    ({"scenario": "no-such-scenario"}, ["--scenario", "no-such-scenario"]),
])
def test_a_bad_input_says_what_the_command_line_says(capsys, change, args):
    """Each input is read by the sweep's own parsing, so the page's error text is the command's
    (the bad option is added to good ones, in place of the good one where it takes one value: the
    sweep's one error line names it)."""
    base = list(GOOD_ARGS)
    if args[0] == "--trials":  # (given twice, the command line refuses the repetition first)
        del base[base.index("--trials"):base.index("--trials") + 2]
    expected = _sweep_error(base + args, capsys)
    with pytest.raises(wb.WeaverbotsError) as info:
        read_form(dataclasses.replace(GOOD, **change))
    assert str(info.value) == expected


def test_every_parameter_but_the_axes_is_an_input_and_has_its_help():
    """Generic over params: a parameter added to Params appears on the page, with the help
    its docstring gives (mutation tried: an undocumented field in Params: this fails)."""
    shown = [i.name for i in st.inputs()]
    assert shown == [n for n in names() if n not in st.AXES]
    kinds = {i.name: i.kind for i in st.inputs()}
    assert kinds["reset_wait"] == kinds["rvb_on_equal"] == "bool" and kinds["layout"] == "choice"
    for name in shown:
        assert st.descriptions().get(name), f"{name} has no description in Params' docstring"
    assert st.descriptions()["alpha"] == "Exponent of eq. 4, Ke = KeBase / Rv ** alpha."


@pytest.mark.parametrize("scenario", wb.builtin_names())
def test_the_inputs_of_a_scenario_read_back_as_its_values(scenario):
    scen = wb.load_scenario(scenario)
    settings = read_form(Form(scenario=scenario, values=st.scenario_values(scen)))
    assert settings.changes == {}  # nothing differs from the scenario: no --set
    resolved = scen.resolved()
    for item in st.inputs():
        text = st.value_text(item.name, resolved[item.name])
        assert parse_value(item.name, text) == (list(resolved[item.name]) if item.name == "state_units"
                                                else resolved[item.name])


def test_value_text_reads_back_as_the_same_float():
    for x in (0.1, 1 / 3, 1e-7, 2.0, 1e16, 123456.789):
        assert float(parse_value("alpha", st.value_text("alpha", x))) == x
    assert st.value_text("state_units", (1.0, 2.5)) == "[1,2.5]"


def _rows(df):
    return [(r["rule"], r["robots"], r["successes"], r["time_mean"]) for r in df.to_dict(orient="records")]


def test_the_copied_command_computes_the_same_numbers(capsys):
    form = Form(scenario="s1", rules=("local", "rvb"), robots="3..6", trials="40", seed="7",
                values={"alpha": "0.50", "w_time": "120", "layout": "fixed", "layout_seed": "2", "reset_wait": True})
    settings = read_form(form)
    assert settings.changes == {"layout": "fixed", "w_time": 120, "alpha": 0.5, "reset_wait": True, "layout_seed": 2}
    command = settings.sweep_command("fast")
    assert command == ("weaverbots sweep --scenario s1 --rule local --rule rvb --robots 3..6 --trials 40 --seed 7 "
                       "--set layout=fixed --set w_time=120 --set alpha=0.5 --set reset_wait=true "
                       "--set layout_seed=2 --engine fast")
    df = work.compute(settings.points, settings.trials, settings.seed, "fast", 1)
    args = shlex.split(command)
    assert main(args[1:] + ["--json"]) == 0
    swept = json.loads(capsys.readouterr().out)
    assert [(r["rule"], r["robots"], r["successes"], r["time_mean"]) for r in swept] == \
        [(a, b, c, None if d != d else d) for a, b, c, d in _rows(df)]
    # and each point is what run_point gives for its parameters
    p = wb.load_scenario("s1").params(rule="rvb", robots=5, alpha=0.5, w_time=120, layout="fixed",
                                       layout_seed=2, reset_wait=True)
    m = wb.run_point(p, 40, 7)
    row = df[(df["rule"] == "rvb") & (df["robots"] == 5)].iloc[0]
    assert (row["successes"], row["ci_low"], row["ci_high"]) == (m.successes, m.ci_low, m.ci_high)


@pytest.mark.slow
def test_a_plugins_rule_is_compared_and_its_file_is_in_the_command(tmp_path, capsys):
    plug = tmp_path / "tip.py"
    plug.write_text("import weaverbots\n"
                    "@weaverbots.register_rule('tip-seeker-x', replace=True)\n"
                    "def tip(values, rng, params):\n"
                    "    return values.size // 2\n")
    wb.load_plugin(plug)
    try:
        from weaverbots.rules.plugins import plugins_for

        settings = read_form(Form(scenario="s1", rules=("tip-seeker-x", "rvb"), robots="3,4", trials="5"))
        paths = [p.path for p in plugins_for(settings.rules)[0]]
        command = settings.sweep_command("reference", paths)
        assert command.startswith(f"weaverbots --plugin {shlex.quote(str(plug))} sweep ")
        df = work.compute(settings.points, 5, 0, "reference", 1)
        assert main(shlex.split(command)[1:] + ["--json"]) == 0
        assert [r["successes"] for r in json.loads(capsys.readouterr().out)] == df["successes"].tolist()
    finally:
        wb.rules.unregister("tip-seeker-x")


def test_pieces_keep_the_points_in_order_within_the_budget():
    points = read_form(Form(robots="1..30")).points
    for trials, budget in ((200, 20_000), (5000, 20_000), (50_000, 20_000), (1, 7)):
        parts = work.pieces(points, trials, budget)
        assert [p for part in parts for p in part] == points
        assert all(len(part) * trials <= budget or len(part) == 1 for part in parts)
        assert all(len(part) == max(1, budget // trials) for part in parts[:-1])


def test_the_csv_of_the_page_is_the_sweeps(tmp_path, capsys):
    from weaverbots.storage import csv_text

    settings = read_form(Form(scenario="s2", rules=("rvb",), robots="3,5", trials="30"))
    df = work.compute(settings.points, settings.trials, settings.seed, "fast", 1)
    assert main(shlex.split(settings.sweep_command("fast"))[1:] + ["--csv", str(tmp_path / "p.csv")]) == 0
    capsys.readouterr()
    assert csv_text(df) == (tmp_path / "p.csv").read_text()


@pytest.mark.slow
def test_a_trials_view_is_views_player_and_chart():
    point = read_form(Form(scenario="s3", rules=("rvb",), robots="20", trials="1")).point("rvb", 20)
    tv = work.trial_view(point, 1, 0)
    tr = wb.trace_trial(point.params, seed=1, trial=0)
    from weaverbots.plotting.html import view_html

    assert tv.player == view_html(tr, "s3")
    assert tv.chart.startswith(b"\x89PNG") and "success: time 175" in tv.outcome
    assert tv.title == "s3 · rule rvb · 20 robots · seed 1 · trial 0"


# ---- the command: bad input is one error line, exit 2 -------------------------------------------


def _one_error_line(args, capsys) -> str:
    assert main(args) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("error: ") and captured.err.count("\n") == 1, captured
    return captured.err


@pytest.mark.slow  # imports Panel: seconds
def test_a_port_in_use_is_one_error_line(capsys):
    pytest.importorskip("panel", reason="needs Panel (the explore extra)")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        err = _one_error_line(["explore", "--no-browser", "--port", str(port)], capsys)
    assert err == (f"error: port: {port} is in use on 127.0.0.1; allowed: a free port (--port N), "
                   "or --port 0 for any free one\n")


def test_a_bad_scenario_file_or_plugin_is_one_error_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("state_units = [1, 2\n")
    err = _one_error_line(["explore", "--no-browser", "--port", "0", "--scenario", str(bad)], capsys)
    assert "malformed TOML" in err and str(bad) in err
    boom = tmp_path / "boom.py"
    boom.write_text("raise RuntimeError('boom')\n")
    err = _one_error_line(["--plugin", str(boom), "explore", "--no-browser", "--port", "0"], capsys)
    assert err.startswith("error: plugin: ") and "RuntimeError: boom" in err
    for args, says in ((["--port", "65536"], "port: 65536 is not allowed"),
                       (["--set", "robots=4"], "robots: '4' is not allowed; set with --robots"),
                       (["--set", "ke_base=0"], "ke_base: 0.0 is not allowed; allowed: degrees in (0, 180]")):
        assert _one_error_line(["explore", "--no-browser", *args], capsys).startswith(f"error: {says}")


def test_without_panel_one_line_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "panel", None)  # import panel raises ImportError
    err = _one_error_line(["explore", "--no-browser", "--port", "0"], capsys)
    assert err == ("error: explore: the app framework Panel is not installed; install it with: "
                   "pip install 'weaverbots[explore]' (or pip install panel)\n")


def test_the_first_view_is_the_one_whose_update_is_measured():
    """2 rules x 18 robot counts x 200 trials (the browser test times its updates)."""
    s = read_form(Form())
    assert (s.rules, s.robots, s.trials, s.seed, s.scenario.name) == (("exploring", "rvb"), tuple(range(3, 21)),
                                                                        200, 0, "s3")
    assert len(s.points) == 36 and s.changes == {}
