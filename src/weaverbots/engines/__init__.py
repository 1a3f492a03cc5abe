"""Engines that run the model.

* ``reference``: plain Python, one step at a time: the executable specification.
* ``fast``: compiled with Numba; identical outcomes, trial for trial (the default).

Every engine exposes ``run_trials(params, trials, seed, first) -> TrialBatch``
where trial ``i`` of a point uses the random stream ``trial_key(point_seed_of(params,
seed), i)``, so outcomes never depend on chunking, workers or the engine. A
caller that holds the point's seed already (a sweep, for its rows) passes it
as ``point_seed=``; the engines then check it belongs to ``(params, seed)``
(:func:`weaverbots.rng.resolve_point_seed`) and do not hash again.
The engines are imported on first use: importing this package compiles nothing
and does not import Numba.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from ..checks import check_first, check_trials, check_workers
from ..errors import ParameterError
from ..measures import PointMeasures, summarise
from ..model import TrialBatch
from ..params import Params
from ..rng import PointSeed, resolve_point_seed

ENGINES = ("fast", "reference")
DEFAULT_ENGINE = "fast"

#: Fewer trials than this are not worth a thread of their own.
MIN_PIECE = 64
#: Most trials of one compiled call from :func:`run_trials`: Ctrl-C reaches its caller between two
#: (a call of as many takes a fraction of a second on the paper's points), so that a long
#: ``run_point`` in a notebook can be interrupted, not only waited for.
MAX_PIECE = 1 << 16

#: Engine families beyond the model's (``weaverbots.embodied``), registered by
#: their package when it is imported: name -> (its parameters' type, run_trials).
#: A family sits above this layer, so it is called through here, never imported.
FAMILIES: dict[str, tuple[type, object]] = {}


def register_engine(name: str, params_type: type, run_trials) -> None:
    """Make ``name`` an engine for parameter sets of ``params_type`` (a :class:`Params` subclass).

    ``run_trials(params, trials, seed, first, *, point_seed)`` gives a
    :class:`~weaverbots.model.TrialBatch`. Such an engine holds the GIL (a
    sweep gives it processes, not threads), runs only its own type of
    parameters, and the model's engines do not run those.

    Parameters
    ----------
    name : str
        The engine's name (as ``engine=`` and ``--engine`` take it).
    params_type : type
        The :class:`~weaverbots.params.Params` subclass it runs.
    run_trials : callable
        ``run_trials(params, trials, seed, first, *, point_seed)``, as above.
    """
    FAMILIES[name] = (params_type, run_trials)


def check_engine(engine: str) -> str:
    """``engine`` if it is a known engine's name, else a :class:`~weaverbots.errors.ParameterError`.

    Parameters
    ----------
    engine : str
        ``fast``, ``reference`` or a registered engine family's name.

    Returns
    -------
    str
    """
    if engine not in ENGINES and engine not in FAMILIES:
        raise ParameterError("engine", engine, f"allowed: {', '.join((*ENGINES, *FAMILIES))}")
    return engine


def holds_gil(engine: str) -> bool:
    """True for an engine whose trials run as Python (processes, not threads, run them side by side).

    Parameters
    ----------
    engine : str
        An engine's name.
    """
    return engine == "reference" or engine in FAMILIES


def _check_family(params: Params, engine: str) -> None:
    """An engine family's parameters run on its engine only, and it runs nothing else."""
    for name, (kind, _) in FAMILIES.items():
        if isinstance(params, kind) != (engine == name):
            raise ParameterError("engine", engine, f"allowed: {name} for {kind.__name__} parameters, "
                                 f"and {name} for those only")


def run_trials(params: Params, trials: int, seed: int = 0, first: int = 0,
               engine: str = DEFAULT_ENGINE, workers: int | None = 1, *,
               point_seed: PointSeed | None = None) -> TrialBatch:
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
        consecutive trials (a few pieces per thread, for balance, and at most
        :data:`MAX_PIECE` trials each, so that Ctrl-C reaches the caller);
        outcomes do not depend on it. The reference engine always runs on one
        thread.
    point_seed : PointSeed, optional
        The point's seed, from :func:`weaverbots.rng.point_seed_of` (default:
        computed here); one made for other parameters or another root seed is
        a :class:`~weaverbots.errors.ParameterError`.
    """
    check_engine(engine)
    if FAMILIES:
        _check_family(params, engine)
    trials, first, workers = check_trials(trials), check_first(first), check_workers(workers)
    pseed = resolve_point_seed(params, seed, point_seed)
    if engine in FAMILIES:
        return FAMILIES[engine][1](params, trials, seed, first, point_seed=pseed)
    if engine == "reference":
        from . import reference

        return reference.run_trials(params, trials, seed, first, point_seed=pseed)
    from . import fast

    pieces = 1 if workers == 1 else min(4 * workers, max(1, trials // MIN_PIECE))
    pieces = max(pieces, -(-trials // MAX_PIECE))
    if pieces == 1:
        return fast.run_trials(params, trials, seed, first, point_seed=pseed)
    # every trial owns its stream, so a point's trials split into consecutive
    # pieces give the same batch; the kernel releases the GIL, so threads overlap
    size = -(-trials // pieces)

    def piece(o: int) -> TrialBatch:
        return fast.run_trials(params, min(size, trials - o), seed, first + o, point_seed=pseed)

    if workers == 1:  # (Ctrl-C is seen between two pieces)
        return TrialBatch.concat([piece(o) for o in range(0, trials, size)])
    pool = ThreadPoolExecutor(max_workers=min(workers, pieces))
    try:
        futures = [pool.submit(piece, o) for o in range(0, trials, size)]
        return TrialBatch.concat([f.result() for f in futures])
    finally:
        # after Ctrl-C (it reaches this thread, waiting), the pieces not started are dropped and those
        # running end on their own a moment later, rather than the caller waiting for the whole point
        pool.shutdown(wait=False, cancel_futures=True)


def run_point(params: Params, trials: int = 500, seed: int = 0,
              engine: str = DEFAULT_ENGINE, workers: int | None = None) -> PointMeasures:
    """The measures of MODEL.md section 6 for ``trials`` trials of one point.

    ``workers=None`` uses all cores (fast engine only).

    Parameters
    ----------
    params : Params
        The point.
    trials : int
        How many trials, from trial 0.
    seed : int
        The root seed.
    engine : str
        ``fast``, ``reference`` or a registered engine family's name.
    workers : int, optional
        Threads for the fast engine (None: all cores).

    Returns
    -------
    PointMeasures
    """
    return summarise(run_trials(params, trials, seed, 0, engine, workers))
