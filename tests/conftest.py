"""Shared fixtures: small parameter sets, deterministic test rules, and the browser of the browser tests."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import pytest

# The suite keeps its bytecode (``__pycache__``) even where PYTHONDONTWRITEBYTECODE is set:
# without it pytest rewrites every test module's asserts anew at each run, in each worker
# (collection took 11.9 s instead of 5.6 s here), and each command a test starts compiles
# weaverbots' sources again. Only this process's own writing changes; the files are ignored by git.
sys.dont_write_bytecode = False

import weaverbots as wb  # noqa: E402  (after the line above, so that its bytecode is kept)


class FixedRandom:
    """A stand-in for TrialRandom that returns given values (for rule unit tests)."""

    def __init__(self, u: float = 0.5, pick: int = 0):
        self.u = u
        self.pick = pick
        self.calls = []

    def random(self) -> float:
        self.calls.append("random")
        return self.u

    def below(self, k: int) -> int:
        if k > 1:  # like TrialRandom: a choice among one draws nothing
            self.calls.append(("below", k))
        return min(self.pick, k - 1)

    def choice(self, seq):
        return seq[self.below(len(seq))]


def _always(index):
    def choose(values, rng, params):
        return index

    return choose


@pytest.fixture(scope="session", autouse=True)
def interruptible_children():
    """Commands the tests start take Ctrl-C (SIGINT) as from a terminal, however the suite was started.

    A shell starts a command in the background (``nohup ... &``, ``&`` in a script) with SIGINT
    ignored, and an ignored signal stays ignored across ``exec``: the interrupt tests' commands
    would then never see their SIGINT. A handled one is reset to the default at ``exec``, so a
    handler here gives every command the tests start the disposition a terminal gives it.
    """
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield


@pytest.fixture(scope="session", autouse=True)
def test_rules():
    """Rules that always go to object 0 / 1: make hand-checked timelines exact."""
    for i in (0, 1):
        name = f"test-always{i}"
        if name not in wb.rules:
            wb.register_rule(name, _always(i))
    yield


@pytest.fixture
def fixed_random():
    return FixedRandom


#: The browser tests drive Debian's chromium through playwright (no browser download).
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium for a module's tests, or a skip that says what is missing."""
    if not CHROMIUM.exists():
        pytest.skip("needs Debian's chromium at /usr/bin/chromium (apt-get install chromium; .ci/run installs it)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="needs the playwright package (the test extra)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()
