"""Limits on what one command may ask of this machine, checked before anything is allocated.

A number a user types can be far beyond what the machine holds: ``--robots
99999999999999999999``, ``--trials 100000000000000000000``, ``--robots
1..1000000000``. Each command estimates, from its parameters alone, the
memory it will need and refuses with a :class:`~weaverbots.errors.ParameterError`
naming the field, the value and the limit when the estimate exceeds the memory
available, instead of being killed by the kernel half-way. The estimates are
upper bounds measured on the engines (the bytes per robot, trial and step
below); they need not be exact, only safe and quick.

Integers the engines and the results store hold are 64-bit: a seed, a trial
count or a robot count beyond :data:`MAX_INT` is refused outright (SQLite's
INTEGER is signed 64-bit, and the fast engine's arithmetic is ``int64``).
"""

from __future__ import annotations

import os

from .errors import ParameterError

#: Largest integer a results store (SQLite INTEGER) and the engines hold exactly.
MAX_INT = 2**63 - 1

#: Largest trial index (``--trial``): the fast engine's int64 step arithmetic
#: takes trial indices up to 2**62.
MAX_TRIAL = 2**62 - 1

#: Bytes a trial's outcome takes in a sweep (time, finished_at, unit, success,
#: and the copy that joins a point's chunks).
BYTES_PER_TRIAL = 64

#: Bytes a robot takes in the engines while a trial runs: six int64 arrays in
#: the fast kernel, one Python object in the reference engine (the larger).
BYTES_PER_ROBOT = 400

#: Bytes one robot-step takes in a recorded trace (measured peak about 36, and
#: about as much again while it is written as JSON or drawn).
BYTES_PER_ROBOT_STEP = 80

#: Bytes a sweep spends on one point besides its trials (its Params, identity,
#: seed, row of results and the DataFrame row).
BYTES_PER_POINT = 4096


#: Requests this small are never checked against the system's memory.
_SURELY_FITS = 64 * 2**20


def available_memory() -> int:
    """Bytes this process may still allocate: the memory the system has available,
    within the process's own address-space limit, if any."""
    avail = None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
            avail = 8 * 2**30
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            avail = min(avail, soft)
    except (ImportError, ValueError, OSError):  # pragma: no cover - not POSIX
        pass
    return int(avail)


def _size(n: float) -> str:
    for unit in ("bytes", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"  # pragma: no cover


def check_int(field: str, value: int, maximum: int = MAX_INT, why: str | None = None) -> int:
    """``value`` if it is at most ``maximum``, else a :class:`ParameterError`."""
    if value > maximum:
        if why is None:
            why = ("the largest integer a results store and the engines hold" if maximum == MAX_INT
                   else "the largest this option takes")
        raise ParameterError(field, value, f"allowed: at most {maximum} ({why})")
    return value


def check_memory(field: str, value, need: float, per: float, what: str) -> None:
    """Refuse when ``need`` bytes exceed what is available.

    Parameters
    ----------
    field, value
        What the user gave (named in the message).
    need : float
        The estimate, in bytes.
    per : float
        Bytes per unit of ``value``, to say how far ``value`` may go.
    what : str
        What a unit is, e.g. "robots" (for the limit).
    """
    if need <= _SURELY_FITS:
        return  # the usual case, without reading the system's figures
    have = available_memory()
    if need > have:
        most = max(0, int(have // per)) if per > 0 else 0
        raise ParameterError(field, value, f"it needs about {_size(need)} of memory and this machine has "
                                           f"{_size(have)} available; allowed: at most about {most:,} {what}")


def check_trials(trials: int, field: str = "trials") -> int:
    """A point's trial count: 64-bit, and its outcomes must fit in memory."""
    check_int(field, trials)
    check_memory(field, trials, trials * BYTES_PER_TRIAL, BYTES_PER_TRIAL, "trials per point")
    return trials


def check_robots(robots: int, field: str = "robots", *, steps: int | None = None) -> int:
    """A robot count: 64-bit and within memory; with ``steps``, a recorded trace of that many steps too."""
    check_int(field, robots)
    check_memory(field, robots, robots * BYTES_PER_ROBOT, BYTES_PER_ROBOT, "robots")
    if steps is not None:
        per = BYTES_PER_ROBOT + BYTES_PER_ROBOT_STEP * steps
        if BYTES_PER_ROBOT_STEP * steps * 3 > available_memory():
            # even a few robots cannot be traced that long: it is the trial's length that is too much
            check_memory("time_limit", steps, robots * per, BYTES_PER_ROBOT_STEP * robots,
                         f"steps in a trace of {robots} robots")
        check_memory(field, robots, robots * per, per, f"robots in a trace of up to {steps} steps")
    return robots


def check_points(count: int, field: str, value) -> int:
    """A sweep's number of points (before they are built) must fit in memory."""
    check_memory(field, value, count * BYTES_PER_POINT, BYTES_PER_POINT, "points in one sweep")
    return count


def check_field(field: str, value: int) -> int:
    """The limit of an integer command-line option by its name (others: 64-bit only)."""
    name = field.lstrip("-")
    if name == "trials":
        return check_trials(value, field)
    if name == "robots":
        return check_robots(value, field)
    return check_int(field, value)
