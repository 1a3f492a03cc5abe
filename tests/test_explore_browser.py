"""The explorer in a real browser: ``weaverbots explore --no-browser --port 0`` and headless Chromium.

The page's plotted numbers are read from its Bokeh document (the curves'
sources), never from pixels, and held to what :func:`weaverbots.run_point`
gives for the same parameters. Every request the page makes must go to
127.0.0.1 (no CDN): any other is refused and recorded. With
``WEAVERBOTS_SCREENSHOTS=DIR`` set, the test also saves a screenshot of each
view into DIR (docs/images holds the ones the docs show).
"""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

import weaverbots as wb
from weaverbots.cli import main

SHOTS = os.environ.get("WEAVERBOTS_SCREENSHOTS")

# The browser (headless Chromium, or a skip saying what is missing): tests/conftest.py.
pytestmark = [pytest.mark.slow, pytest.mark.browser]

#: The plotted columns of a rule, from the page's document (null until the first numbers).
CURVE_JS = """rule => {
    const doc = window.Bokeh && Bokeh.documents[0];
    const src = doc && doc.get_model_by_name("curve:" + rule);
    if (!src) return null;
    const out = {};
    for (const c of ["robots", "completion_rate", "ci_low", "ci_high", "successes", "trials", "time_mean"])
        out[c] = Array.from(src.data[c]).map(v => (typeof v === "number" && isNaN(v)) ? null : v);
    return out;
}"""

#: How many updates the curves have had (the last change of each update: plots.Curves).
UPDATES_JS = "Bokeh.documents[0].get_model_by_name('rate-figure').tags[0]"


@pytest.fixture(scope="module")
def server():
    """``weaverbots explore --no-browser --port 0``, as a user starts it; its address from its first line."""
    pytest.importorskip("panel", reason="needs Panel (the explore extra; the test extra brings it)")
    proc = subprocess.Popen([sys.executable, "-m", "weaverbots.cli", "explore", "--no-browser", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = re.fullmatch(r"weaverbots explore: (http://127\.0\.0\.1:\d+/) \(Ctrl-C stops it\)\n", line)
        assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
        yield m.group(1)
    finally:
        proc.send_signal(2)  # Ctrl-C: the server stops and says so
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    assert proc.returncode == 0 and err.strip().endswith("explorer stopped"), err


class Page:
    """The explorer's page, with its console errors and every request that would leave 127.0.0.1."""

    def __init__(self, browser, url: str):
        self.context = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
        self.context.grant_permissions(["clipboard-read", "clipboard-write"], origin=url.rstrip("/"))
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.leaving: list[str] = []
        self.page.on("console", lambda m: self.errors.append(f"console: {m.text}") if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"page: {e}"))

        def route(r):
            u = r.request.url
            if u.startswith(("http://127.0.0.1:", "ws://127.0.0.1:", "data:", "blob:", "about:")):
                return r.continue_()
            self.leaving.append(u)
            return r.abort()

        self.page.route("**/*", route)
        self.page.goto(url)
        self.page.wait_for_function(f"({CURVE_JS})('rvb') !== null", timeout=60_000)

    def curve(self, rule: str) -> dict:
        return self.page.evaluate(f"({CURVE_JS})({json.dumps(rule)})")

    def enter(self, css: str, text: str) -> float:
        """Type ``text`` into the input and press Enter; the seconds until the page has all the new curves."""
        before = self.page.evaluate(UPDATES_JS)
        box = self.page.locator(f"{css} input")
        box.fill(text)
        t = time.perf_counter()
        box.press("Enter")
        self.page.wait_for_function(f"({UPDATES_JS}) !== {before}", timeout=60_000)
        return time.perf_counter() - t

    def text(self, css: str) -> str:
        return self.page.locator(css).text_content()

    def tab(self, name: str) -> None:
        self.page.locator(".bk-tab", has_text=name).click()

    def shot(self, name: str) -> None:
        if SHOTS:
            self.page.screenshot(path=str(Path(SHOTS) / f"explore-{name}.png"), full_page=True)

    def close(self) -> None:
        self.context.close()


def _expected(rule: str, changes: dict, robots=range(3, 21), trials=200, seed=0) -> dict:
    """What run_point gives for the view's points (the s3 scenario)."""
    scen = wb.load_scenario("s3")
    out = {c: [] for c in ("completion_rate", "ci_low", "ci_high", "successes", "time_mean")}
    for n in robots:
        m = wb.run_point(scen.params(rule=rule, robots=n, **changes), trials, seed)
        for c in out:
            v = getattr(m, c)
            out[c].append(None if isinstance(v, float) and math.isnan(v) else v)
    return out


def _assert_plotted(page: Page, changes: dict) -> None:
    for rule in ("exploring", "rvb"):
        got, want = page.curve(rule), _expected(rule, changes)
        assert got["robots"] == list(range(3, 21)) and got["trials"] == [200] * 18
        for c, values in want.items():
            assert got[c] == pytest.approx(values, abs=1e-12, nan_ok=True), (rule, c)


def _cli_error(args: list[str], capsys) -> str:
    assert main(args) == 2
    return capsys.readouterr().err.strip()


def test_the_page_follows_its_inputs_with_the_numbers_of_run_point(browser, server, capsys, tmp_path):
    page = Page(browser, server)
    try:
        _assert_plotted(page, {})  # the first view: s3, exploring and rvb, 3..20 robots, 200 trials
        page.shot("curves")

        # change a parameter: the plotted data become run_point's for the new value
        page.enter(".wb-param-alpha", "0.5")
        _assert_plotted(page, {"alpha": 0.5})
        good = page.curve("rvb")

        # an invalid value: the command line's error text, and the last good view stays
        page.page.locator(".wb-param-ke_base input").fill("200")
        page.page.locator(".wb-param-ke_base input").press("Enter")
        page.page.wait_for_selector(".wb-error-line", timeout=20_000)
        expected = _cli_error(["sweep", "--scenario", "s3", "--rule", "exploring,rvb", "--robots", "3..20",
                               "--set", "alpha=0.5", "--set", "ke_base=200"], capsys)
        assert page.text(".wb-error-line") == expected == "error: ke_base: 200.0 is not allowed; allowed: degrees in (0, 180]"
        outline = "e => getComputedStyle(e).outlineStyle"
        assert page.page.locator(".wb-param-ke_base").evaluate(outline) == "solid"  # the input it names
        assert page.page.locator(".wb-param-alpha").evaluate(outline) == "none"
        page.page.wait_for_timeout(300)
        assert page.curve("rvb") == good
        page.shot("error")
        page.page.locator(".wb-param-ke_base input").fill("180")
        page.page.locator(".wb-param-ke_base input").press("Enter")
        page.page.wait_for_selector(".wb-error-line", state="hidden", timeout=20_000)
        assert page.page.locator(".wb-param-ke_base").evaluate(outline) == "none"

        # the update latency, 2 rules x 18 robot counts x 200 trials: the median of 5
        seconds = [page.enter(".wb-param-alpha", v) for v in ("1.5", "0.7", "1", "2", "0.5")]
        with capsys.disabled():  # shown with pytest -s
            print(f"\nexplore update latency (2 rules x 18 robots x 200 trials, input to plotted data): "
                  f"median of 5 {statistics.median(seconds):.3f} s; all {', '.join(f'{s:.3f}' for s in seconds)}")
        _assert_plotted(page, {"alpha": 0.5})

        # copy as command: the line, run, gives the plotted numbers; the button puts it on the clipboard
        from playwright.sync_api import expect

        command = ("weaverbots sweep --scenario s3 --rule exploring --rule rvb --robots 3..20 "
                   "--trials 200 --seed 0 --set alpha=0.5 --engine fast")
        expect(page.page.locator(".wb-command textarea")).to_have_value(command, timeout=20_000)
        page.page.locator(".wb-copy button").click()
        page.page.wait_for_function("async () => (await navigator.clipboard.readText()).startsWith('weaverbots')")
        assert page.page.evaluate("navigator.clipboard.readText()") == command
        csv_file = tmp_path / "swept.csv"
        assert main(shlex.split(command)[1:] + ["--csv", str(csv_file)]) == 0
        capsys.readouterr()
        import pandas as pd

        swept = pd.read_csv(csv_file)
        for rule in ("exploring", "rvb"):
            part = swept[swept["rule"] == rule]
            got = page.curve(rule)
            assert part["successes"].tolist() == got["successes"]
            assert part["ci_high"].tolist() == pytest.approx(got["ci_high"], abs=1e-12)

        # the CSV download is the sweep's CSV, byte for byte
        with page.page.expect_download() as info:
            page.page.locator(".wb-download button, .wb-download a").first.click()
        assert Path(info.value.path()).read_text() == csv_file.read_text()

        # the table
        page.tab("Numbers")
        page.page.wait_for_selector(".wb-table table", timeout=20_000)
        rows = page.page.locator(".wb-table tbody tr").count()
        assert rows == 36
        page.shot("numbers")

        assert page.errors == [] and page.leaving == []
    finally:
        page.close()


def test_a_chosen_trial_shows_views_chart_and_player(browser, server):
    page = Page(browser, server)
    try:
        # the trial's index typed first (as a user's change event: its tab is closed), then a
        # point of the rvb curve chosen as a click on it does (its source's selection): the tab
        # opens on that point's trial 3
        page.page.locator(".wb-trial-index input").evaluate(
            "e => { e.value = '3'; e.dispatchEvent(new Event('change', {bubbles: true})); }")
        page.page.wait_for_timeout(300)
        page.page.evaluate("Bokeh.documents[0].get_model_by_name('curve:rvb').selected.indices = [5]")
        tr = wb.trace_trial(wb.load_scenario("s3").params(rule="rvb", robots=8), seed=0, trial=3)
        # the player is weaverbots view's own page, for this very trial, in a frame of its own
        title = page.page.frame_locator("iframe.wb-player-frame").locator("#title")
        title.filter(has_text="trial 3").wait_for(timeout=60_000)
        assert title.text_content() == "s3 · rule rvb, 8 robots, seed 0, trial 3"
        (player,) = [f for f in page.page.frames if f.url == "about:srcdoc"]
        assert player.evaluate("window.weaverbotsView.ready") is True
        assert player.evaluate("window.weaverbotsView.steps") == tr.steps
        player.evaluate("window.weaverbotsView.setStep(40)")
        assert player.evaluate("window.weaverbotsView.robotStates()") == ["-SFWB"[c] for c in tr.state[40]]
        assert page.page.locator(".wb-chart img").count() == 1
        assert page.text(".wb-trial-line").startswith("s3 · rule rvb · 8 robots · seed 0 · trial 3")
        assert page.page.locator(".wb-trial-robots select").input_value() == "8"
        assert page.page.locator(".wb-trial-rule select").input_value() == "rvb"
        page.shot("trial")
        assert page.errors == [] and page.leaving == []
    finally:
        page.close()


def test_long_work_shows_progress_and_the_latest_inputs_win(browser, server):
    """5000 trials a point take a while: the progress bar shows, the page takes a new input
    meanwhile, and the view ends on the numbers of that latest input (the older work is dropped)."""
    page = Page(browser, server)
    try:
        first = page.curve("rvb")
        box = page.page.locator(".wb-trials input")
        box.fill("5000")
        box.press("Enter")
        page.page.wait_for_selector(".wb-progress progress", state="visible", timeout=30_000)
        box.fill("200")
        box.press("Enter")  # while the 5000 trials are being computed
        page.page.locator(".wb-status-line", has_text="200 trials each").wait_for(timeout=60_000)
        assert page.curve("rvb") == first
        page.page.wait_for_timeout(1000)  # the dropped work, had it been kept, would have arrived by now
        assert page.curve("rvb") == first and "200 trials each" in page.text(".wb-status-line")

        # a new scenario: every parameter input takes its value, and the view is computed for it
        box = page.page.locator(".wb-scenario input")
        box.fill("s1")
        box.press("Enter")
        page.page.locator(".wb-status-line", has_text="s1 (Scenario 1").wait_for(timeout=60_000)
        assert page.page.locator(".wb-param-state_units input").input_value() == "[1,1,1,1,1,1,1,4,4,4,4,4,4,4,8]"
        assert page.errors == [] and page.leaving == []
    finally:
        page.close()
