"""Engines that run the model.

* ``reference``: plain Python, one step at a time: the executable specification.
* ``fast``: compiled with Numba; identical outcomes, trial for trial (the default).

Every engine exposes ``run_trials(params, trials, seed, first) -> TrialBatch``
where trial ``i`` of a point uses the random stream ``trial_key(point_seed(seed,
params), i)``, so outcomes never depend on chunking, workers or the engine.
The engines are imported on first use: importing this package compiles nothing
and does not import Numba.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

from ..errors import ParameterError
from ..measures import PointMeasures, summarise
from ..model import TrialBatch
from ..params import Params

ENGINES = ("fast", "reference")
DEFAULT_ENGINE = "fast"

#: Fewer trials than this are not worth a thread of their own.
MIN_PIECE = 64


def check_engine(engine: str) -> str:
    if engine not in ENGINES:
        raise ParameterError("engine", engine, f"allowed: {', '.join(ENGINES)}")
    return engine


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _check_workers(workers) -> int:
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "allowed: a positive integer, or None for all cores")
    return workers


def run_trials(params: Params, trials: int, seed: int = 0, first: int = 0,
               engine: str = DEFAULT_ENGINE, workers: int | None = 1) -> TrialBatch:
    """Trials ``first .. first + trials - 1`` of the point ``(params, seed)``.

    Parameters
    ----------
    params : Params
    trials : int
        Number of trials, >= 1.
    seed : int
        Root seed, >= 0.
    first : int
        Index of the first trial.
    engine : str
        ``fast`` or ``reference``; both give identical outcomes.
    workers : int or None
        Threads for the fast engine (None: all cores), each running a piece of
        consecutive trials (a few pieces per thread, for balance); outcomes do
        not depend on it. The reference engine always runs on one thread.
    """
    check_engine(engine)
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ParameterError("trials", trials, "allowed: a positive integer")
    workers = _check_workers(workers)
    if engine == "reference":
        from . import reference

        return reference.run_trials(params, trials, seed, first)
    from . import fast

    pieces = 1 if workers == 1 else min(4 * workers, max(1, trials // MIN_PIECE))
    if pieces == 1:
        return fast.run_trials(params, trials, seed, first)
    # every trial owns its stream, so a point's trials split into consecutive
    # pieces give the same batch; the kernel releases the GIL, so threads overlap
    size = -(-trials // pieces)
    with ThreadPoolExecutor(max_workers=min(workers, pieces)) as pool:
        parts = list(pool.map(lambda o: fast.run_trials(params, min(size, trials - o), seed, first + o),
                              range(0, trials, size)))
    return TrialBatch.concat(parts)


def run_point(params: Params, trials: int = 500, seed: int = 0,
              engine: str = DEFAULT_ENGINE, workers: int | None = None) -> PointMeasures:
    """The measures of MODEL.md section 6 for ``trials`` trials of one point.

    ``workers=None`` uses all cores (fast engine only).
    """
    return summarise(run_trials(params, trials, seed, 0, engine, workers))
