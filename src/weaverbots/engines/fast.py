"""The fast engine: the model compiled with Numba, trial for trial the reference's twin.

:func:`run_trials` gives exactly the outcomes of
:func:`weaverbots.engines.reference.run_trials` (success, time consumption,
object and unit finished at), seed for seed: it runs the same step schema
(Fig. 8, MODEL.md section 4) and consumes each trial's SplitMix64 stream in the
reference's order, with the same ``uint64`` and ``float64`` arithmetic
(:mod:`weaverbots.rng`, eqs. 3-5 of the paper). One trial loop does it for
every rule: event by event up to 128 robots (:mod:`._events`), by a scan of
the robots' next steps beyond (:mod:`._general`), both through the step
schema's pieces (:mod:`._steps`); ``docs/fast-engine.md`` tells how.

The loops are compiled on first use, not at import, and cached on disk
(:mod:`._compile`), so later processes load them in a fraction of a second.
They release the GIL, so callers may run :func:`run_trials` from several
threads at once (:func:`weaverbots.engines.run_trials` does, with ``workers``).

A rule with a compiled kernel (:func:`weaverbots.rules.compiled.kernel_rule`,
re-exported here with the draw helpers :func:`next_double`, :func:`below` and
:func:`next_u64` a kernel draws through; see ``docs/rules.md``) runs at full
speed, and so does a compiled rule with memory. A rule without one (plain
Python) still runs: it falls back to the reference engine with a
:class:`ReferenceFallbackWarning`.
"""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np

from ..checks import check_first, check_trials
from ..errors import ParameterError, RuleError
from ..model import TrialBatch, base_units
from ..params import Params, defaults
from ..rng import PointSeed, resolve_point_seed
from ..rules import registry
from ..rules.adaptive import BUILTIN_KERNEL
from ..rules.compiled import kernel_choose, kernel_rule
from ..rules.memory import memory_of
from . import _compile, _events, _imperfect
from ._compile import KERNEL_SIGNATURE
from ._draws import below, mix64, next_double, next_u64, trial_key
from ._rules import BUILTIN_RULE_CODES, RULE_ADAPTIVE, RULE_MEMORY, RULE_USER
from ._steps import STATUS_BAD_TARGET, STATUS_DREW, STATUS_OK

__all__ = [
    "run_trials", "prepare", "kernel_rule", "kernel_choose", "ReferenceFallbackWarning",
    "next_u64", "next_double", "below", "mix64", "trial_key", "KERNEL_SIGNATURE",
]

#: Largest trial index and time_limit the kernel's int64 arithmetic takes.
_MAX_STEP = 2**62

#: The memory kernels the engines hold, by the name a rule gives (rules/adaptive.py).
_NAMED_MEMORY_KERNELS = {BUILTIN_KERNEL: RULE_ADAPTIVE}


class ReferenceFallbackWarning(UserWarning):
    """A rule without a compiled kernel ran on the reference engine instead."""


# Warnings already shown (one per rule and process, under the default filter).
_fallback_registry: dict = {}


def _rule_of(params: Params):
    """``(code, kernel, mkernel, rparams, msize)`` of the point's rule, or None to fall back.

    ``kernel`` and ``mkernel`` are a user's compiled kernels where the rule has
    one, else placeholders; ``rparams`` and ``msize`` a memory rule's
    parameters and numbers per robot.
    """
    rule = registry.get(params.rule)
    kernel, mkernel = _compile.placeholders()
    memory = memory_of(rule)
    if memory is not None:  # a rule with memory
        compiled = memory.compiled(params)
        if compiled is None:
            return None
        k, rparams = compiled
        code = _held_code(rule, compiled)
        if isinstance(k, str):  # a kernel the engines hold, by name
            if code is None:
                raise RuleError(f"rule {params.rule!r}: no memory kernel is named {k!r}; "
                                f"allowed: {', '.join(sorted(_NAMED_MEMORY_KERNELS))}")
        else:
            code = RULE_MEMORY
            mkernel = _compile.compiled_kernel(params.rule, k, _compile.MEMORY_KERNEL_SIGNATURE,
                                               _compile.MEMORY_KERNEL_SIGNATURE_TEXT, "memory kernel")
        return code, kernel, mkernel, np.ascontiguousarray(rparams, dtype=np.float64), int(memory.size)
    code = _held_code(rule, None)
    if code is None:
        if rule.kernel is None:
            return None
        code = RULE_USER
        kernel = _compile.compiled_kernel(params.rule, rule.kernel, KERNEL_SIGNATURE,
                                          _compile.KERNEL_SIGNATURE_TEXT)
    return code, kernel, mkernel, _NO_PARAMS, 1


_NO_PARAMS = np.zeros(0, dtype=np.float64)


def on_field(params: Params) -> int:
    """The robots that take part in a trial of the point: those released before its time limit.

    Robot ``r`` leaves the base at step ``r * release_interval``; one released
    at or after the limit never does, so it makes no transition and no draw,
    and the trial is the same without it. The loops run only these robots
    (with ``n0`` and ``capacity`` shortened to the same effect, below), so a
    point of the paper's scenarios (a robot every 10 steps, 600 steps) never
    runs more than 60 and stays in the event loop whatever its swarm's size.
    With breakdowns every robot draws its breakdown step, released or not
    (:func:`._imperfect.breakdowns`): all of them run.
    """
    if params.release_interval <= 0 or params.fail_rate > 0.0:
        return params.robots
    return min(params.robots, (params.time_limit - 1) // params.release_interval + 1)


def _loop_key(params: Params, code: int) -> tuple[str, int, bool, int, bool]:
    """``(loop, code, wide, imperfect, pair)``: the compiled loop that runs the point
    (:func:`._compile.entry_point`)."""
    # up to 128 robots on the field: event by event (sets of robots in two words beyond 64);
    # beyond, the scan (one loop for every rule)
    wide = params.n_objects > 64  # sets of objects in more than one word (engines/_sets.py)
    # a point with imperfections runs in loops compiled with them (the ideal ones hold none of their code),
    # the event loop's without the breakdowns' and the leaf's code where neither is on
    imperfect = _compile.imperfection_kind(params)
    robots = on_field(params)
    if _events.supports(robots, params.n_objects):
        return "events", code, wide, imperfect, _events.pair(robots)
    general = _compile.ANY if imperfect else _compile.IDEAL  # (one loop: it visits every robot at each step)
    return "general", code if code in _compile.USER_CODES else -1, wide, general, False


def prepare(points, workers: int) -> None:
    """Compile the loops that ``points`` (:class:`~weaverbots.params.Params`) need, on ``workers`` cores at once.

    A sweep calls it before its first chunk: on a cold cache the loops of
    its rules compile side by side (:func:`._compile.prepare`) instead of one
    after another in the first chunks; on a warm one it costs a look at the
    cache. Points of a user's or a plain-Python rule are left as they are.
    """
    keys = set()
    for params in points:
        rule = registry.get(params.rule)
        memory = memory_of(rule)
        compiled = memory.compiled(params) if memory is not None else None
        code = None if memory is not None and compiled is None else _held_code(rule, compiled)
        if code is not None:
            keys.add(_loop_key(params, code))
    _compile.prepare(keys, workers)


def _held_code(rule, compiled) -> int | None:
    """The code of a rule whose loop is the engines' own, or None (a user's kernel or memory kernel, plain Python).

    ``compiled``: a memory rule's ``compiled(params)`` (None for a rule without memory, or one without it).
    """
    if compiled is not None:
        return _NAMED_MEMORY_KERNELS.get(compiled[0]) if isinstance(compiled[0], str) else None
    return BUILTIN_RULE_CODES.get(rule.name) if rule.builtin else None


def run_trials(params: Params, trials: int, seed: int = 0, first: int = 0,
               out_draws: np.ndarray | None = None, *, point_seed: PointSeed | None = None) -> TrialBatch:
    """Trials ``first .. first + trials - 1`` of the point ``(params, seed)``, on one thread.

    Trial ``i`` uses the stream ``trial_key(point_seed_of(params, seed), i)``,
    exactly as :func:`weaverbots.engines.reference.run_trials`. The arguments
    are :func:`weaverbots.engines.run_trials`'s (without ``engine`` and
    ``workers``), and ``out_draws``, a ``uint64`` array of length ``trials``
    that receives each trial's number of draws from its stream (to compare
    the engines draw for draw); not counted when omitted.

    Parameters
    ----------
    params : Params
        The point.
    trials : int
        How many trials.
    seed : int
        The root seed.
    first : int
        The index of the first trial (a chunk of a point starts past 0).
    out_draws : ndarray of uint64, optional
        Receives each trial's number of draws from its stream.
    point_seed : PointSeed, optional
        The point's seed, when the caller has it (checked to be this point's).
    """
    trials, first = check_trials(trials), check_first(first)
    pseed = resolve_point_seed(params, seed, point_seed)
    if first + trials > _MAX_STEP:
        raise ParameterError("first", first, f"allowed: first + trials at most {_MAX_STEP}")
    if params.time_limit > _MAX_STEP:
        raise ParameterError("time_limit", params.time_limit,
                             f"allowed in the fast engine: at most {_MAX_STEP}")
    if out_draws is not None and (out_draws.dtype != np.uint64 or out_draws.shape != (trials,)):
        raise ValueError(f"out_draws must be a uint64 array of shape ({trials},)")
    rule = _rule_of(params)
    if rule is None:
        # one line, once per rule: where the call came from would not help
        warnings.warn_explicit(
            f"rule {params.rule!r} has no compiled kernel; running it on the reference "
            "engine (slow). See weaverbots.rules.compiled to write one.",
            ReferenceFallbackWarning, "weaverbots", 0, module="weaverbots",
            registry=_fallback_registry)
        from . import reference

        return reference.run_trials(params, trials, seed, first, out_draws, point_seed=pseed)
    code, kernel, mkernel, rparams, msize = rule
    run, loop = _compile.entry_point(*_loop_key(params, code))
    base = np.ascontiguousarray(base_units(params), dtype=np.float64)
    batch = TrialBatch.empty(trials, first)
    if out_draws is None:
        out_draws = _NO_DRAWS
    # Values past what can matter are shortened to a value with the same effect,
    # so that any integer a Params holds fits the kernel's int64 arithmetic:
    # a state lasting longer than the trial never ends within it (time_limit + 1
    # does the same); robot 1 released at or after the limit never starts
    # (release_interval = time_limit does the same); n0 > robots can never be
    # met (robots + 1), and a capacity of robots never turns anyone back; the
    # robots never released take no part (on_field).
    limit = params.time_limit
    robots = on_field(params)
    lasts = tuple(min(getattr(params, name), limit + 1)
                  for name in ("s_time", "f_time", "w_time", "b_time"))
    err = np.zeros(2, dtype=np.int64)
    # exact argument types: ``run`` is the compiled entry point, no dispatcher
    status = run(
        loop, code, kernel, mkernel, rparams, msize, base, params.layout == "shuffled", np.uint64(pseed),
        first, trials, robots, min(params.n0, robots + 1), min(params.capacity, robots),
        *lasts, min(params.release_interval, limit), limit,
        float(params.alpha), float(params.ke_base),
        bool(params.reset_wait), bool(params.rvb_on_equal),
        batch.time, batch.finished_at, batch.finished_unit, out_draws, err,
        _imperfect.imperfections_of(params) if params.imperfect else _IDEAL,
    )
    if status != STATUS_OK:
        raise _error(status, err, params)
    np.greater_equal(batch.time, 0, out=batch.success)
    return batch


_NO_DRAWS = np.empty(0, dtype=np.uint64)
#: The imperfections of an ideal point (none on), as the loops take them.
_IDEAL = _imperfect.imperfections_of(SimpleNamespace(**defaults()))


def _error(status: int, err: np.ndarray, params: Params) -> Exception:
    """What a loop's ``status`` (not ``STATUS_OK``) means, as the exception to raise."""
    if status == STATUS_BAD_TARGET:
        return RuleError(f"rule {params.rule!r} returned {int(err[1])} in trial {int(err[0])}; "
                         f"a rule must return an object index in 0..{params.n_objects - 1}")
    if status == STATUS_DREW:
        return RuleError(f"rule {params.rule!r} drew from the stream outside its choose event "
                         f"in trial {int(err[0])}; only EV_CHOOSE may draw")
    # STATUS_UNSUPPORTED: the dispatch above never asks a loop beyond its limits
    return RuntimeError(f"a trial loop refused the point (status {status})")
