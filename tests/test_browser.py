"""The animated HTML view in a real browser (headless Chromium via Playwright).

Opened from a file:// URL, as a user opens the file from disk: no server.
The page must load without console or page errors, follow the scrubber as a
user moves it, and show for every robot the state the trace records.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

import weaverbots as wb
from weaverbots.plotting.html import save_html
from weaverbots.plotting.trace_view import robot_positions

LETTERS = "-SFWB"

# The browser (headless Chromium, or a skip saying what is missing): tests/conftest.py.
pytestmark = [pytest.mark.slow, pytest.mark.browser]


class Page:
    """A page of the browser with its console errors and page errors collected."""

    def __init__(self, browser, path: Path):
        self.page = browser.new_page(viewport={"width": 1200, "height": 860})
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(f"console: {m.text}") if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"page: {e}"))
        # Anything but the file itself would be a network fetch: record and refuse it.
        self.requests: list[str] = []

        def route(r):
            if not r.request.url.startswith("file://"):
                self.requests.append(r.request.url)
                return r.abort()
            return r.continue_()

        self.page.route("**/*", route)
        self.page.goto(path.resolve().as_uri())
        self.page.wait_for_function("window.weaverbotsView && window.weaverbotsView.ready", timeout=20_000)

    def scrub_to(self, step: int) -> None:
        """Move the scrubber as a user does: set its value, fire an input event."""
        self.page.eval_on_selector(
            "#scrubber", "(el, v) => { el.value = String(v); el.dispatchEvent(new Event('input', {bubbles: true})); }",
            step)

    def dom_states(self) -> list[str]:
        return self.page.eval_on_selector_all(
            "#robot-rows tr[data-robot]",
            "rows => rows.sort((a, b) => a.dataset.robot - b.dataset.robot).map(r => r.dataset.state)")

    def dom_targets(self) -> list[int]:
        return [int(x) for x in self.page.eval_on_selector_all(
            "#robot-rows tr[data-robot]",
            "rows => rows.sort((a, b) => a.dataset.robot - b.dataset.robot).map(r => r.dataset.target)")]

    def close(self) -> None:
        self.page.close()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """s3, rvb, 20 robots, seed 1: completes at time 175, robots 18 and 19 released late."""
    tr = wb.trace_trial(wb.load_scenario("s3").params(rule="rvb", robots=20), seed=1)
    path = save_html(tr, tmp_path_factory.mktemp("view") / "s3.html", "s3")
    return tr, path


def test_scrubber_shows_the_trace_states(browser, small, tmp_path):
    tr, path = small
    assert tr.result.success and tr.result.time == 175
    page = Page(browser, path)
    try:
        api_steps = page.page.evaluate("window.weaverbotsView.steps")
        assert api_steps == tr.steps
        assert page.page.get_attribute("#scrubber", "max") == str(tr.steps - 1)
        x, y = robot_positions(tr)
        for step in (0, 37, 120, 172, tr.steps - 1):
            page.scrub_to(step)
            expected = [LETTERS[c] for c in tr.state[step]]
            assert page.page.evaluate("window.weaverbotsView.getStep()") == step
            assert page.dom_states() == expected, f"step {step}"
            assert page.page.evaluate("window.weaverbotsView.robotStates()") == expected
            assert page.dom_targets() == tr.target[step].tolist()
            assert page.page.text_content("#step-label") == f"step {step} of {tr.steps - 1}"
            # the JavaScript geometry is the Python one (robot_positions)
            pos = page.page.evaluate("window.weaverbotsView.robotPositions()")
            for r, p in enumerate(pos):
                if p is None:
                    assert math.isnan(x[step, r])
                else:
                    assert p == pytest.approx([x[step, r], y[step, r]], abs=1e-5)
        # before the completion step the label says when; at it, who and where
        page.scrub_to(100)
        assert page.page.text_content("#completion-label") == "completes at step 174"
        page.scrub_to(174)
        label = page.page.text_content("#completion-label")
        assert label.startswith("complete at step 174 (time 175): robots ") and label.endswith("at object 7")
        assert page.page.eval_on_selector_all("tr.finisher", "r => r.length") == 3

        # step buttons move one step each way
        page.page.click("#step-back")
        assert page.page.evaluate("window.weaverbotsView.getStep()") == 173
        page.page.click("#step-fwd")
        page.page.click("#step-fwd")
        assert page.page.evaluate("window.weaverbotsView.getStep()") == 175 - 1  # the last row: clamped

        page.scrub_to(172)
        shot = tmp_path / "view.png"
        page.page.screenshot(path=str(shot), full_page=True)
        _assert_not_blank(shot)
        assert page.errors == [] and page.requests == []
    finally:
        page.close()


def test_play_advances_and_stops_at_the_end(browser, small):
    tr, path = small
    page = Page(browser, path)
    try:
        page.page.select_option("#speed", "200")
        page.page.click("#play")
        page.page.wait_for_function("window.weaverbotsView.getStep() > 10", timeout=10_000)
        assert page.page.text_content("#play") == "Pause"
        page.page.wait_for_function(f"window.weaverbotsView.getStep() === {tr.steps - 1} && "
                                    "!window.weaverbotsView.isPlaying()", timeout=20_000)
        assert page.page.text_content("#play") == "Play"
        assert page.page.evaluate("document.getElementById('scrubber').value") == str(tr.steps - 1)
        assert page.errors == []
    finally:
        page.close()


def test_hundred_robots_thousand_steps(browser, tmp_path):
    # n0 above the swarm size (capacity unlimited): the trial runs the full 1,000 steps.
    params = wb.load_scenario("s1").params(rule="rvb", robots=100, n0=101, capacity=0, time_limit=1000)
    tr = wb.trace_trial(params, seed=0)
    assert tr.steps == 1000
    path = save_html(tr, tmp_path / "big.html", "s1")
    assert path.stat().st_size < 3_000_000
    t0 = time.perf_counter()
    page = Page(browser, path)
    load = time.perf_counter() - t0
    try:
        # all 1,000 steps rendered one after another, as a scrub through the trial
        elapsed = page.page.evaluate(
            "() => { const v = window.weaverbotsView, t = performance.now();"
            " for (let i = 0; i < v.steps; i++) v.setStep(i); return performance.now() - t; }")
        for step in (0, 499, 999):
            page.scrub_to(step)
            assert page.dom_states() == [LETTERS[c] for c in tr.state[step]]
        page.page.screenshot(path=str(tmp_path / "big.png"))
        _assert_not_blank(tmp_path / "big.png")
        assert page.errors == []
        print(f"100 robots x 1000 steps: {path.stat().st_size / 1e6:.2f} MB, load {load:.2f} s, "
              f"1000 setStep renders {elapsed / 1000:.2f} s")
        # generous bounds: a page that takes this long is unusable, not just slow
        assert load < 15 and elapsed < 30_000
    finally:
        page.close()


def _assert_not_blank(png: Path) -> None:
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    assert img.shape[0] > 400 and img.shape[1] > 600
    assert img.std() > 15
    sat = img.max(axis=2) - img.min(axis=2)
    assert (sat > 80).mean() > 0.002  # coloured robots and objects, not just text
