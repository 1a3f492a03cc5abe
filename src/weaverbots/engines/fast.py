"""The fast engine: the model compiled with Numba, trial for trial the reference's twin.

:func:`run_trials` gives exactly the outcomes of
:func:`weaverbots.engines.reference.run_trials` (success, time consumption,
object and unit finished at), seed for seed: it runs the same step schema
(Fig. 8, MODEL.md section 4) and consumes each trial's SplitMix64 stream in the
reference's order, with the same ``uint64`` and ``float64`` arithmetic
(:mod:`weaverbots.rng`, eqs. 3-5 of the paper). The kernel skips steps in
which no robot makes a transition (event jumping) and decides on a summary of
each value snapshot; see :func:`weaverbots.engines._kernels._run_chunk`.

The kernel is compiled on first use, not at import, and cached on disk, so
later processes load it in a fraction of a second. It releases the GIL:
``workers > 1`` runs chunks of trials on a thread pool, and callers may run
:func:`run_trials` from their own threads. Outcomes never depend on
``workers`` or chunking, since every trial owns its stream.

Writing a rule the fast engine can run
--------------------------------------
A rule's compiled twin is a Numba function with the signature::

    kernel(values, state, alpha, ke_base, rvb_on_equal) -> int

* ``values``: ``float64[::1]``, the snapshot ``V_i = U_i * N_i`` (eq. 2), one
  per object, object ``i`` at ``360 * i / N`` degrees. Read it, do not write it.
* ``state``: ``uint64[::1]`` of length 1, the trial's random stream. Draw only
  through :func:`next_double` (uniform on [0, 1)), :func:`below` (uniform on
  ``{0..k-1}``, no draw when ``k == 1``) and :func:`next_u64`.
* ``alpha``, ``ke_base``, ``rvb_on_equal``: the point's parameters.
* return the index of the chosen object, in ``0 .. N-1``.

Register it with :func:`kernel_rule`, which also makes the Python twin the
reference engine runs, calling the same kernel on the same stream::

    import numpy as np
    from numba import njit
    from weaverbots.engines.fast import below, kernel_rule

    @njit
    def lowest_lifted(values, state, alpha, ke_base, rvb_on_equal):
        best = -1
        for i in range(values.size):
            if values[i] > 0 and (best < 0 or values[i] < values[best]):
                best = i
        if best < 0:
            return below(state, values.size)
        return best

    kernel_rule("lowest-lifted", lowest_lifted)

A rule registered without a kernel (plain Python) still runs under the fast
engine: it falls back to the reference engine with a
:class:`ReferenceFallbackWarning`.
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..errors import ParameterError, RuleError
from ..model import TrialBatch, base_units
from ..params import Params
from ..rng import GOLDEN, MASK64, point_seed
from ..rules import registry
from ..rules.memory import memory_of
from . import _kernels, default_workers
from ._kernels import KERNEL_SIGNATURE, below, mix64, next_double, next_u64, trial_key

__all__ = [
    "run_trials", "kernel_rule", "kernel_choose", "ReferenceFallbackWarning",
    "next_u64", "next_double", "below", "mix64", "trial_key", "KERNEL_SIGNATURE",
]

_SIGNATURE_TEXT = ("kernel(values: float64[::1], state: uint64[::1], alpha: float64, "
                   "ke_base: float64, rvb_on_equal: bool) -> int64")

#: Largest trial index and time_limit the kernel's int64 arithmetic takes.
_MAX_STEP = 2**62

#: Chunks smaller than this are not worth a thread.
MIN_CHUNK = 64

# GOLDEN is odd, so the number of draws between two states is recoverable.
_GOLDEN_INV = pow(GOLDEN, -1, 1 << 64)


class ReferenceFallbackWarning(UserWarning):
    """A rule without a compiled kernel ran on the reference engine instead."""


class kernel_choose:
    """The Python twin of a rule kernel: ``choose(values, rng, params)``.

    Runs ``kernel`` on the reference engine's :class:`~weaverbots.rng.TrialRandom`
    by handing it the stream's state as a ``uint64[1]`` array and taking back
    the advanced state, so both engines make the same draws.

    Parameters
    ----------
    kernel : numba dispatcher
        ``kernel(values, state, alpha, ke_base, rvb_on_equal) -> int``.
    """

    def __init__(self, kernel):
        self.kernel = kernel
        self.__doc__ = getattr(kernel, "__doc__", None)

    def __call__(self, values, rng, params) -> int:
        state = np.array([rng.state], dtype=np.uint64)
        target = self.kernel(np.array(values, dtype=np.float64), state,
                             float(params.alpha), float(params.ke_base),
                             bool(params.rvb_on_equal))
        new = int(state[0])
        rng.draws += ((new - rng.state) * _GOLDEN_INV) & MASK64
        rng.state = new
        return int(target)


def kernel_rule(name: str, kernel, *, description: str = "", replace: bool = False):
    """Register a compiled rule under ``name`` for both engines.

    Parameters
    ----------
    name : str
        The rule's name.
    kernel : numba dispatcher
        ``kernel(values, state, alpha, ke_base, rvb_on_equal) -> int``, see the
        module docstring.
    description : str
        One line for listings (default: the kernel's docstring's first line).
    replace : bool
        Allow replacing a user rule of the same name.

    Returns
    -------
    Rule
    """
    choose = kernel_choose(kernel)
    if not description:
        description = (getattr(kernel, "__doc__", None) or "").strip().split("\n")[0]
    return registry.register(name, choose, kernel=kernel, description=description,
                             replace=replace)


@functools.lru_cache(maxsize=4096)
def _cached_point_seed(params: Params, seed: int, alpha_sign: float) -> int:
    return point_seed(seed, params.canonical_json())


def _point_seed(params: Params, seed: int) -> int:
    """:func:`weaverbots.rng.point_seed` of the point, memoised (its JSON text is slow).

    Equal parameters have equal canonical text, except ``alpha`` of 0.0 and
    -0.0, which are equal but print differently: the sign is part of the key.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        return point_seed(seed, "")  # raises the ParameterError
    return _cached_point_seed(params, seed, math.copysign(1.0, params.alpha))


def _compiled(rule):
    """The rule's kernel, compiled for :data:`KERNEL_SIGNATURE`, or a clear error."""
    kernel = rule.kernel
    if _kernels._numba_config.DISABLE_JIT:  # kernels run as Python
        return kernel
    if not callable(getattr(kernel, "compile", None)):
        raise RuleError(f"rule {rule.name!r}: its kernel must be a numba @njit function, "
                        f"not {type(kernel).__name__}")
    try:
        kernel.compile(KERNEL_SIGNATURE.args)
    except Exception as exc:
        first_line = (str(exc).strip().splitlines() or [""])[0]
        raise RuleError(
            f"rule {rule.name!r}: its kernel does not compile as {_SIGNATURE_TEXT}: "
            f"{type(exc).__name__}: {first_line}"
        ) from exc
    return kernel


_fallback_registry: dict = {}


def _warn_fallback(message: str) -> None:
    """Warn with :class:`ReferenceFallbackWarning`, once per message and caller.

    The warning points at the first frame outside this package, as a warning
    should. When that frame is not a user's code (the command line's framework,
    a thread pool of the standard library) it is reported as coming from
    ``weaverbots`` itself, so that it prints as one line without a source line
    that would only puzzle.
    """
    import sys
    import sysconfig

    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    frame, level = sys._getframe(1), 2  # level 1 is this function
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package):
        frame, level = frame.f_back, level + 1
    where = os.path.abspath(frame.f_code.co_filename) if frame is not None else ""
    libraries = {sysconfig.get_paths()[k] for k in ("stdlib", "purelib", "platlib")}
    if frame is None or any(where.startswith(lib) for lib in libraries):
        warnings.warn_explicit(message, ReferenceFallbackWarning, "weaverbots", 0,
                               module="weaverbots", registry=_fallback_registry)
    else:
        warnings.warn(message, ReferenceFallbackWarning, stacklevel=level)


def _check_count(name: str, value, low: int):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        what = "a positive integer" if low == 1 else f"an integer >= {low}"
        raise ParameterError(name, value, f"allowed: {what}")
    return int(value)


def _chunks(trials: int, workers: int) -> list[tuple[int, int]]:
    """Contiguous ``(offset, count)`` pieces, a few per worker for balance."""
    pieces = 1 if workers == 1 else min(4 * workers, max(1, trials // MIN_CHUNK))
    size = -(-trials // pieces)
    return [(o, min(size, trials - o)) for o in range(0, trials, size)]


def run_trials(params: Params, trials: int, seed: int = 0, first: int = 0,
               workers: int | None = 1) -> TrialBatch:
    """Trials ``first .. first + trials - 1`` of the point ``(params, seed)``.

    Trial ``i`` uses the stream ``trial_key(point_seed(seed, params), i)``,
    exactly as :func:`weaverbots.engines.reference.run_trials`.

    Parameters
    ----------
    params : Params
    trials : int
        Number of trials, >= 1.
    seed : int
        Root seed, >= 0.
    first : int
        Index of the first trial, >= 0.
    workers : int or None
        Threads to run chunks of trials on (None: all cores); outcomes do not
        depend on it. The kernel releases the GIL, so callers may also run
        this function from threads of their own with ``workers=1``.

    Returns
    -------
    TrialBatch
    """
    trials = _check_count("trials", trials, 1)
    first = _check_count("first", first, 0)
    if first + trials > _MAX_STEP:
        raise ParameterError("first", first, f"allowed: first + trials at most {_MAX_STEP}")
    if params.time_limit > _MAX_STEP:
        raise ParameterError("time_limit", params.time_limit,
                             f"allowed in the fast engine: at most {_MAX_STEP}")
    workers = default_workers() if workers is None else _check_count("workers", workers, 1)
    rule = registry.get(params.rule)
    memory = memory_of(rule)
    if memory is not None:  # rules with memory have a kernel of their own (engines._memory)
        from . import _memory

        batch = _memory.run_trials(params, memory, trials, seed, first)
        if batch is not None:
            return batch
    if rule.builtin and rule.name in _kernels.BUILTIN_RULE_CODES:
        code, kernel = _kernels.BUILTIN_RULE_CODES[rule.name], None
    elif rule.kernel is not None:
        code, kernel = _kernels.RULE_USER, _compiled(rule)
    else:
        _warn_fallback(f"rule {rule.name!r} has no compiled kernel; running it on the "
                       "reference engine (slow). See weaverbots.engines.fast to write one.")
        from . import reference

        return reference.run_trials(params, trials, seed, first)

    base = np.ascontiguousarray(base_units(params), dtype=np.float64)
    pseed = np.uint64(_point_seed(params, seed))
    batch = TrialBatch.empty(trials, first)
    at, unit, time = batch.finished_at, batch.finished_unit, batch.time
    run, placeholder = _kernels.chunk_kernel()
    if kernel is None:
        kernel = placeholder
    # exact argument types: ``run`` is the compiled entry point, no dispatcher
    shuffled = params.layout == "shuffled"
    # Values past what can matter are shortened to a value with the same effect,
    # so that any integer a Params holds fits the kernel's int64 arithmetic:
    # a state lasting longer than the trial never ends within it (time_limit + 1
    # does the same); robot 1 released at or after the limit never starts
    # (release_interval = time_limit does the same); n0 > robots can never be
    # met (robots + 1), and a capacity of robots never turns anyone back.
    limit = params.time_limit
    lasts = tuple(min(getattr(params, name), limit + 1)
                  for name in ("s_time", "f_time", "w_time", "b_time"))
    ints = (params.robots, min(params.n0, params.robots + 1),
            min(params.capacity, params.robots), *lasts,
            min(params.release_interval, limit), limit)
    floats = (float(params.alpha), float(params.ke_base))
    flags = (bool(params.reset_wait), bool(params.rvb_on_equal))

    def chunk(piece: tuple[int, int]) -> np.ndarray:
        off, count = piece
        err = np.zeros(2, dtype=np.int64)
        status = run(
            code, kernel, base, shuffled, pseed, first + off, count, *ints, *floats, *flags,
            time[off:off + count], at[off:off + count], unit[off:off + count], err,
        )
        return err if status != _kernels.STATUS_OK else None

    pieces = _chunks(trials, workers)
    if len(pieces) == 1:
        errors = [chunk(pieces[0])]
    else:
        with ThreadPoolExecutor(max_workers=min(workers, len(pieces))) as pool:
            errors = list(pool.map(chunk, pieces))
    for err in errors:
        if err is not None:
            raise RuleError(
                f"rule {params.rule!r} returned {int(err[1])} in trial {int(err[0])}; "
                f"a rule must return an object index in 0..{params.n_objects - 1}"
            )
    np.greater_equal(time, 0, out=batch.success)
    return batch
