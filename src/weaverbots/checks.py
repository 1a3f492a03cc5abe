"""Checks of the counts a user gives a run (trials, first, seed, workers, chunk size), one home each.

The engines, the sweep runner, the command line and the reproduction all
take these values (and :func:`weaverbots.rng.point_seed` checks its seed
here); each is checked here, so the error a user meets names the same field
and says the same thing whichever door the value came in by. A check returns
the value it accepts (``workers=None`` becomes all cores) or raises a
:class:`~weaverbots.errors.ParameterError`. What the machine can hold (64-bit
integers, the memory a point's trials need) is :mod:`weaverbots.limits`'s to
say; these checks apply it, so a seed too large for a results store is
refused before anything is stored, from Python as from the command line.
"""

from __future__ import annotations

import numbers
import os
import re
from typing import Any

from . import limits
from .errors import ParameterError


def check_count(field: str, value: Any, minimum: int = 1, allowed: str | None = None) -> int:
    """``value`` as an int >= ``minimum``, or a :class:`ParameterError`.

    A bool is not a count; a NumPy integer is one (the engines are called
    with them, e.g. a trial index out of an array), and comes back a Python int.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        what = allowed or ("a positive integer" if minimum == 1 else f"an integer >= {minimum}")
        raise ParameterError(field, value, f"allowed: {what}")
    return int(value)


# [0-9], not \d: other scripts' digits (full-width ３) are not numbers here.
_ASCII_INT = re.compile(r"[+-]?[0-9]+")


def int_from_text(field: str, text: str, minimum: int = 0, maximum: int | None = None) -> int:
    """An integer typed by a user (a command-line option, an input of the explorer), or a :class:`ParameterError`.

    Only ASCII digits count (Python's ``int`` would take full-width and other
    scripts' digits, which nobody types on purpose). The value is also held to
    the limits of :mod:`weaverbots.limits` (64-bit; ``trials`` and ``robots``
    within memory) and to ``maximum`` if given.

    Parameters
    ----------
    field : str
        The name the error names (``trials``, ``seed``...).
    text : str
        What the user typed; spaces and tabs around it are ignored.
    minimum : int
        The smallest value allowed.
    maximum : int, optional
        The largest value allowed.
    """
    raw = str(text).strip(" \t")
    if not _ASCII_INT.fullmatch(raw):
        raise ParameterError(field, text, f"allowed: an integer >= {minimum}, in ASCII digits")
    value = int(raw)
    if value < minimum:
        raise ParameterError(field, value, f"allowed: an integer >= {minimum}")
    if maximum is not None:
        limits.check_int(field, value, maximum)
    return limits.check_field(field, value)


def check_trials(trials: Any) -> int:
    """``trials`` as a positive int within :func:`weaverbots.limits.check_trials`, or a :class:`ParameterError`."""
    return limits.check_trials(check_count("trials", trials))


def check_first(first: Any) -> int:
    """``first`` (the index of a chunk's first trial) as an int >= 0, or a :class:`ParameterError`."""
    return check_count("first", first, 0)


def check_seed(seed: Any) -> int:
    """``seed`` as an int from 0 to :data:`weaverbots.limits.MAX_INT`, or a :class:`ParameterError`."""
    return limits.check_int("seed", check_count("seed", seed, 0))


def check_chunk_trials(chunk_trials: Any) -> int:
    """``chunk_trials`` (the largest number of trials in one task) as a positive int."""
    return limits.check_int("chunk_trials", check_count("chunk_trials", chunk_trials))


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
    return limits.check_int("workers", check_count("workers", workers, 1, "a positive integer (threads or processes)"))
