"""Checks of the counts a user gives a run (trials, seed, workers, chunk size), one home each.

The sweep runner, the command line and the reproduction all take these
values; each is checked here, so the error a user meets names the same field
and says the same thing whichever door the value came in by. A check returns
the value it accepts (``workers=None`` becomes all cores) or raises a
:class:`~weaverbots.errors.ParameterError`.
"""

from __future__ import annotations

import os
from typing import Any

from .errors import ParameterError


def check_count(field: str, value: Any, minimum: int = 1, allowed: str | None = None) -> int:
    """``value`` as an int >= ``minimum`` (a bool is not a count), or a :class:`ParameterError`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        what = allowed or ("a positive integer" if minimum == 1 else f"an integer >= {minimum}")
        raise ParameterError(field, value, f"allowed: {what}")
    return value


def check_trials(trials: Any) -> int:
    """``trials`` as a positive int, or a :class:`ParameterError`."""
    return check_count("trials", trials)


def check_seed(seed: Any) -> int:
    """``seed`` as an int >= 0, or a :class:`ParameterError`."""
    return check_count("seed", seed, 0)


def check_chunk_trials(chunk_trials: Any) -> int:
    """``chunk_trials`` (the largest number of trials in one task) as a positive int."""
    return check_count("chunk_trials", chunk_trials)


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def check_workers(workers: Any) -> int:
    """``workers`` (None: all cores) as a positive int, or a :class:`ParameterError`."""
    if workers is None:
        return default_workers()
    return check_count("workers", workers, 1, "a positive integer (threads or processes)")
