"""Progress for a person at a terminal: on standard error, never on standard output.

One rule for every command (:func:`show_progress`): a bar is drawn only when
standard output and standard error are both terminals, the output is not
``--json`` and ``--quiet`` was not given. Piped, redirected or under a test,
a command writes its result and nothing else. Each helper is a context
manager that yields the library's ``progress`` callable, or None when no
progress is shown (every library call takes ``progress=None``)::

    with trial_progress("sweep", json_out) as bar:      # SweepProgress events
        df = run_sweep(..., progress=bar)
    with count_progress("tune", json_out) as bar:       # bar(done, total)
        res = tune(..., progress=bar)
    with message_progress(json_out) as say:             # say("tuning rvb for s1 ...")
        res = run_compare(..., progress=say)
"""

from __future__ import annotations

import contextlib
import sys
from typing import Callable, Iterator, Optional

from ._common import err_console, state


def show_progress(json_out: bool) -> bool:
    """True when progress is shown (see the module docstring)."""
    return not json_out and not state.quiet and sys.stdout.isatty() and sys.stderr.isatty()


class _TrialBar:
    """A Rich bar fed by :class:`~weaverbots.experiments.SweepProgress` events, counted in trials."""

    def __init__(self, label: str) -> None:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.progress = Progress(
            TextColumn(label), BarColumn(),
            TextColumn("{task.fields[points]} points"),
            TextColumn("{task.fields[rate]} trials/s"),
            TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(),
            console=err_console, transient=False,
        )
        self.label = label
        self.task = None

    def __call__(self, ev) -> None:
        rate = ev.trials_done / ev.elapsed if ev.elapsed > 0 else 0.0
        fields = {"points": f"{ev.points_done}/{ev.points_total}", "rate": f"{rate:,.0f}"}
        if self.task is None:
            # Counted in trials (what takes the time), so that the time left is
            # estimated from the trial rate.
            self.task = self.progress.add_task(self.label, total=max(ev.trials_total, 1), **fields)
        self.progress.update(self.task, completed=ev.trials_done if ev.trials_total else 1, **fields)


class _CountBar:
    """A Rich bar of ``done`` of ``total`` things (a tune's evaluations), called as ``bar(done, total)``."""

    def __init__(self, label: str, unit: str) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.progress = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TextColumn(unit),
                                 TimeElapsedColumn(), console=err_console, transient=True)
        self.task = None

    def __call__(self, done: int, total: int) -> None:
        if self.task is None:
            self.task = self.progress.add_task("", total=total)
        self.progress.update(self.task, completed=done, total=total)


@contextlib.contextmanager
def _shown(bar, json_out: bool):
    if not show_progress(json_out):
        yield None
        return
    made = bar()
    with made.progress:
        yield made


def trial_progress(label: str, json_out: bool) -> contextlib.AbstractContextManager[Optional[Callable]]:
    """A bar of a sweep's trials (the ``progress`` of ``run_sweep`` and ``reproduce``), or None."""
    return _shown(lambda: _TrialBar(label), json_out)


def count_progress(label: str, json_out: bool, unit: str = "evaluations"
                   ) -> contextlib.AbstractContextManager[Optional[Callable[[int, int], None]]]:
    """A bar of ``done`` of ``total`` (the ``progress`` of ``tune`` and ``run_conjecture``), or None."""
    return _shown(lambda: _CountBar(label, unit), json_out)


@contextlib.contextmanager
def message_progress(json_out: bool) -> Iterator[Optional[Callable[[str], None]]]:
    """A callable that prints each step's message on standard error (``run_compare``'s), or None."""
    if not show_progress(json_out):
        yield None
        return
    yield lambda message: err_console.print(message, soft_wrap=True)
