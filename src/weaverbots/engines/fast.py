"""The fast engine: the model compiled with Numba, trial for trial the reference's twin.

:func:`run_trials` gives exactly the outcomes of
:func:`weaverbots.engines.reference.run_trials` (success, time consumption,
object and unit finished at), seed for seed: it runs the same step schema
(Fig. 8, MODEL.md section 4) and consumes each trial's SplitMix64 stream in the
reference's order, with the same ``uint64`` and ``float64`` arithmetic
(:mod:`weaverbots.rng`, eqs. 3-5 of the paper). The kernel skips steps in
which no robot makes a transition (event jumping) and decides on a summary of
each value snapshot; see :mod:`weaverbots.engines._kernels`.

The kernel is compiled on first use, not at import, and cached on disk, so
later processes load it in a fraction of a second. It releases the GIL, so
callers may run :func:`run_trials` from several threads at once
(:func:`weaverbots.engines.run_trials` does, with ``workers``).

A rule with a compiled kernel (:func:`weaverbots.rules.compiled.kernel_rule`,
re-exported here with the draw helpers :func:`next_double`, :func:`below` and
:func:`next_u64` a kernel draws through; see ``docs/rules.md``) runs at full
speed. A rule without one (plain Python) still runs: it falls back to the
reference engine with a :class:`ReferenceFallbackWarning`.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..checks import check_first, check_trials
from ..errors import ParameterError, RuleError
from ..model import TrialBatch, base_units
from ..params import Params
from ..rng import PointSeed, resolve_point_seed
from ..rules import registry
from ..rules.memory import memory_of
from ..rules.compiled import kernel_choose, kernel_rule
from . import _events, _kernels
from ._kernels import KERNEL_SIGNATURE, below, mix64, next_double, next_u64, trial_key

__all__ = [
    "run_trials", "kernel_rule", "kernel_choose", "ReferenceFallbackWarning",
    "next_u64", "next_double", "below", "mix64", "trial_key", "KERNEL_SIGNATURE",
]

_SIGNATURE_TEXT = ("kernel(values: float64[::1], state: uint64[::1], alpha: float64, "
                   "ke_base: float64, rvb_on_equal: bool) -> int64")

#: Largest trial index and time_limit the kernel's int64 arithmetic takes.
_MAX_STEP = 2**62


class ReferenceFallbackWarning(UserWarning):
    """A rule without a compiled kernel ran on the reference engine instead."""


# Warnings already shown (one per rule and process, under the default filter).
_fallback_registry: dict = {}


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
    from numba.core import types

    # A float result would fail deep in the chunk kernel, and be truncated by the
    # Python twin: refused here, for both engines (the reference engine asks too).
    result = kernel.overloads[KERNEL_SIGNATURE.args].signature.return_type
    if not isinstance(result, types.Integer):
        raise RuleError(f"rule {rule.name!r}: its kernel returns {result}, not an integer; "
                        "allowed: a kernel that returns an object index (int64)")
    return kernel


def run_trials(params: Params, trials: int, seed: int = 0, first: int = 0,
               out_draws: np.ndarray | None = None, *, point_seed: PointSeed | None = None) -> TrialBatch:
    """Trials ``first .. first + trials - 1`` of the point ``(params, seed)``.

    Trial ``i`` uses the stream ``trial_key(point_seed_of(params, seed), i)``,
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
    out_draws : uint64 array of length ``trials``, optional
        Receives each trial's number of draws from its stream (to compare the
        engines draw for draw); not counted when omitted.
    point_seed : PointSeed, optional
        The point's seed from :func:`weaverbots.rng.point_seed_of`, when the
        caller holds it (a sweep); checked to be this point's, not recomputed.

    Returns
    -------
    TrialBatch
    """
    trials, first = check_trials(trials), check_first(first)
    pseed = resolve_point_seed(params, seed, point_seed)
    if first + trials > _MAX_STEP:
        raise ParameterError("first", first, f"allowed: first + trials at most {_MAX_STEP}")
    if params.time_limit > _MAX_STEP:
        raise ParameterError("time_limit", params.time_limit,
                             f"allowed in the fast engine: at most {_MAX_STEP}")
    rule = registry.get(params.rule)
    if params.imperfect:
        # not yet in the compiled trial loop: said once per process, never silently other numbers
        warnings.warn_explicit(
            "the imperfections (sense_*, heading_noise, rng_*, fail_*, reshuffle_at) are not compiled "
            "yet; running on the reference engine (slow, the same outcomes)",
            ReferenceFallbackWarning, "weaverbots", 0, module="weaverbots", registry=_fallback_registry)
        from . import reference

        return reference.run_trials(params, trials, seed, first, out_draws, point_seed=pseed)
    memory = memory_of(rule)
    if memory is not None:  # rules with memory have a kernel of their own (engines._memory)
        from . import _memory

        if out_draws is not None and (out_draws.dtype != np.uint64 or out_draws.shape != (trials,)):
            raise ValueError(f"out_draws must be a uint64 array of shape ({trials},)")
        batch = _memory.run_trials(params, memory, trials, seed, first, out_draws, point_seed=pseed)
        if batch is not None:
            return batch
    if rule.builtin and rule.name in _kernels.BUILTIN_RULE_CODES:
        code, kernel = _kernels.BUILTIN_RULE_CODES[rule.name], None
    elif rule.kernel is not None:
        code, kernel = _kernels.RULE_USER, _compiled(rule)
    else:
        # one line, once per rule: where the call came from would not help
        warnings.warn_explicit(
            f"rule {rule.name!r} has no compiled kernel; running it on the reference "
            "engine (slow). See weaverbots.rules.compiled to write one.",
            ReferenceFallbackWarning, "weaverbots", 0, module="weaverbots",
            registry=_fallback_registry)
        from . import reference

        return reference.run_trials(params, trials, seed, first, out_draws, point_seed=pseed)

    base = np.ascontiguousarray(base_units(params), dtype=np.float64)
    batch = TrialBatch.empty(trials, first)
    if out_draws is None:
        out_draws = np.empty(0, dtype=np.uint64)
    elif out_draws.dtype != np.uint64 or out_draws.shape != (trials,):
        raise ValueError(f"out_draws must be a uint64 array of shape ({trials},)")
    if _events.supports(params.robots, params.n_objects):
        # up to 64 robots and objects: the event kernel (engines/_events.py, issue 15)
        run, placeholder = _events.events_kernel(code), _events.placeholder()
    else:
        run, placeholder = _kernels.chunk_kernel()
    if kernel is None:
        kernel = placeholder
    # Values past what can matter are shortened to a value with the same effect,
    # so that any integer a Params holds fits the kernel's int64 arithmetic:
    # a state lasting longer than the trial never ends within it (time_limit + 1
    # does the same); robot 1 released at or after the limit never starts
    # (release_interval = time_limit does the same); n0 > robots can never be
    # met (robots + 1), and a capacity of robots never turns anyone back.
    limit = params.time_limit
    lasts = tuple(min(getattr(params, name), limit + 1)
                  for name in ("s_time", "f_time", "w_time", "b_time"))
    err = np.zeros(2, dtype=np.int64)
    # exact argument types: ``run`` is the compiled entry point, no dispatcher
    status = run(
        code, kernel, base, params.layout == "shuffled", np.uint64(pseed), first, trials,
        params.robots, min(params.n0, params.robots + 1), min(params.capacity, params.robots),
        *lasts, min(params.release_interval, limit), limit,
        float(params.alpha), float(params.ke_base),
        bool(params.reset_wait), bool(params.rvb_on_equal),
        batch.time, batch.finished_at, batch.finished_unit, out_draws, err,
    )
    if status != _kernels.STATUS_OK:
        raise RuleError(
            f"rule {params.rule!r} returned {int(err[1])} in trial {int(err[0])}; "
            f"a rule must return an object index in 0..{params.n_objects - 1}"
        )
    np.greater_equal(batch.time, 0, out=batch.success)
    return batch
