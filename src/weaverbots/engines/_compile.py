"""How the fast engine's trial loops are compiled and cached: the one place that says it.

**What is compiled.** An *entry point* is one trial loop (:mod:`._events`,
:mod:`._general`) specialised by its ``specialise(key)`` for one rule code:
the rule is a constant of the compiled code, so the loop calls the rule's
compiled twin directly (inlined, no function pointer) and holds only that
rule's work. Everything the loops call is a *piece* (``inline="always"``,
in :mod:`._draws`, :mod:`._rules`, :mod:`._adaptive`, :mod:`._steps` and the
loops' own modules): Numba inlines it into each entry point, where a call
would cost a reference count per array argument; :mod:`._inlining` inlines
them level by level, pruning first, so that a loop compiles only the pieces
its constants lead to. A user's kernel is the one
thing called through a pointer (a ``FunctionType`` argument), as it is not
known when the loop is compiled.

**What is cached, and why it is never stale.** Only the entry points (and
the placeholder kernels, which call nothing) are compiled with
``cache=True``. Numba invalidates a cached function when *its own file*
changes, not when a file it inlines from does; so each entry point is a
closure whose ``key`` holds :func:`digest`, a hash of every source its code
is made of (:data:`SOURCES`): Numba's cache is keyed by the closure's
contents, and a change of any of those files makes a new key. Pieces are
never cached on their own; a test that calls one from Python compiles it.
The cache lives in ``engines/__pycache__`` (or ``NUMBA_CACHE_DIR``). Each
specialisation has a name of its own (:func:`cache_name`), so its own index
file: Numba's index is read, extended and rewritten without a lock, and two
processes saving different overloads of one index at once could leave an
entry naming the other's code. With one overload per index, processes that
race can only save the same code.

**The first run compiles in parallel.** A cold cache costs a few seconds of
compiling per specialisation. :func:`prepare` takes the specialisations a
run will need (a sweep's, :func:`weaverbots.engines.fast.prepare`) and, where
two or more are not on disk, compiles them on the run's cores at once: this
process some, helper processes (:func:`_helper`)
the rest, into the same cache, from which this process then loads them. A
helper that fails costs nothing but time: what it did not save is compiled
here, on first use, as without it.

**How they are called.** :func:`entry_point` compiles (or loads) the one
overload of :data:`ENTRY_SIGNATURE` on first use and returns its entry point,
which :mod:`.fast` calls directly, without the dispatcher's per-call type
matching (which would cost more than a small chunk of trials); its arguments
must have exactly these types.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
from numba import cfunc, njit, types
from numba import config as _numba_config

from ..errors import RuleError
from . import _events, _general
from ._inlining import DistinctArrays, PrunedInlining
from ._jit import KERNEL_SIGNATURE, MEMORY_KERNEL_SIGNATURE
from ._rules import RULE_MEMORY, RULE_USER
from ._steps import MEMORY, OBJECTS, STATUS_UNSUPPORTED, memory_arrays, object_arrays

#: The files the entry points are compiled from (relative to the package):
#: the loops, their pieces, and the modules whose constants they hold.
SOURCES = ("engines/_compile.py", "engines/_inlining.py", "engines/_events.py", "engines/_general.py", "engines/_steps.py",
           "engines/_rules.py", "engines/_adaptive.py", "engines/_imperfect.py", "engines/_draws.py", "engines/_jit.py",
           "engines/_sets.py", "engines/_robots.py", "rng.py", "rules/memory.py", "rules/adaptive.py")

KERNEL_SIGNATURE_TEXT = ("kernel(values: float64[::1], state: uint64[::1], alpha: float64, "
                         "ke_base: float64, rvb_on_equal: bool) -> int64")
MEMORY_KERNEL_SIGNATURE_TEXT = ("kernel(event: int64, t: int64, memory: float64[::1], values: float64[::1], "
                                "occupancy: int64, state: uint64[::1], rule_params: float64[::1]) -> int64")

#: The trial loops, by name, and their kind in an entry's key.
LOOPS = {"events": _events, "general": _general}
_KIND = {"events": 0, "general": 1}

_POINT = (
    types.float64[::1], types.boolean,            # base_units, shuffled
    types.uint64, types.int64, types.int64,       # pseed, first, count
    types.int64, types.int64, types.int64,        # robots, n0, capacity
    types.int64, types.int64, types.int64, types.int64,  # s, f, w, b times
)
_RULE = (types.float64, types.float64, types.boolean, types.boolean)  # alpha, ke_base, reset_wait, rvb_on_equal
_OUT = (
    types.int64[::1], types.int64[::1], types.float64[::1],  # out_time, out_at, out_unit
    types.uint64[::1],                            # out_draws (empty: not counted)
    types.int64[::1],                             # err
)
#: The point's imperfections (engines/_imperfect.py, imperfections_of): the general loop reads them.
_IMPERFECTIONS = types.float64[::1]
_KERNELS = (types.FunctionType(KERNEL_SIGNATURE),         # kernel: a user's rule, else a placeholder
            types.FunctionType(MEMORY_KERNEL_SIGNATURE))  # mkernel: a user's memory rule, else a placeholder


def loop_signature(loop: str):
    """Signature of a compiled trial loop: the point, then its work arrays (allocated by the entry)."""
    return types.int64(types.int64, *_KERNELS, types.float64[::1], *_POINT, types.int64, *_RULE, *_OUT,
                       OBJECTS, MEMORY, LOOPS[loop].OWN, _IMPERFECTIONS)


def entry_signature(loop: str):
    """Signature of an entry point: the loop to run (a function pointer), the rule and the point.

    ``(loop, rule, kernel, mkernel, rparams, msize, base_units, shuffled, pseed,
    first, count, robots, n0, capacity, s_time, f_time, w_time, b_time,
    release_interval, time_limit, alpha, ke_base, reset_wait, rvb_on_equal,
    out_time, out_at, out_unit, out_draws, err)``.
    """
    return types.int64(types.FunctionType(loop_signature(loop)), types.int64, *_KERNELS,
                       types.float64[::1], types.int64, *_POINT, types.int64, types.int64, *_RULE, *_OUT,
                       _IMPERFECTIONS)


#: The rule codes of a user's kernel, which may raise. A ``cfunc`` cannot pass an exception
#: up (it prints "Exception ignored" and goes on), so their loops (each loop specialised for
#: the code, the general loop too) are compiled as dispatchers: handed to the entry as a
#: ``FunctionType``, a dispatcher is called in Numba's own calling convention, which carries
#: the kernel's exception to the caller (:mod:`weaverbots.rules.usercode` turns it into one
#: line). Every other loop stays a ``cfunc``: a dispatcher costs about 0.2 ms a call to pass.
USER_CODES = (RULE_USER, RULE_MEMORY)

_lock = threading.Lock()
_compiled: dict = {}


def digest() -> int:
    """A 60-bit hash of :data:`SOURCES`: part of every compiled loop's and entry's cache key."""
    value = _compiled.get("digest")
    if value is None:
        root = Path(__file__).resolve().parent.parent
        h = hashlib.sha256()
        for name in SOURCES:
            h.update(name.encode() + b"\0" + (root / name).read_bytes())
        value = _compiled["digest"] = int(h.hexdigest()[:15], 16)
    return value


def _entry(key):
    """The entry of loop kind ``key[0]`` (``key = (kind, digest)``): allocate the work arrays, run the loop."""
    KIND = key[0]

    def run(loop, rule, kernel, mkernel, rparams, msize, base_units, shuffled, pseed, first, count,
            robots, n0, capacity, s_time, f_time, w_time, b_time, release_interval, time_limit,
            alpha, ke_base, reset_wait, rvb_on_equal, out_time, out_at, out_unit, out_draws, err, imp):
        n = base_units.size
        if n < 1 or key[1] < 0:  # (key[1], the digest, keys the cache)
            return STATUS_UNSUPPORTED
        if KIND == 0:
            own = _events.own_arrays(n, robots, release_interval, s_time, time_limit)
        else:
            own = _general.own_arrays(n, robots, release_interval, s_time, time_limit)
        return loop(rule, kernel, mkernel, rparams, base_units, shuffled, pseed, first, count,
                    robots, n0, capacity, s_time, f_time, w_time, b_time, time_limit,
                    alpha, ke_base, reset_wait, rvb_on_equal, out_time, out_at, out_unit, out_draws, err,
                    object_arrays(base_units), memory_arrays(rule, robots, msize, n), own, imp)

    return run


#: A loop's imperfections (its key's last field, :func:`imperfection_kind`): none (the ideal loop); a robot's
#: senses only (its sensor, timer and body: what it decides); any, breakdowns and the leaf's turn among them.
IDEAL, SENSES, ANY = 0, 1, 2
_KIND_NAMES = {IDEAL: "ideal", SENSES: "senses", ANY: "imperfect"}


def imperfection_kind(params) -> int:
    """Which loop a point's imperfections need (:data:`IDEAL`, :data:`SENSES`, :data:`ANY`).

    A loop compiled for a robot's senses alone holds no code of the breakdowns
    and the leaf's turn, which every step of the loop would otherwise visit.
    """
    if not params.imperfect:
        return IDEAL
    return ANY if params.fail_rate > 0.0 or params.reshuffle_at > 0 else SENSES


def entry_point(loop: str, code: int, wide: bool, imperfect: int = IDEAL, pair: bool = False):
    """``(run, trials)``: the entry of ``loop`` (``"events"``, ``"general"``) and its compiled loop for rule ``code``.

    Both are built, or loaded from the disk cache, on first call. ``code`` -1
    (the general loop only) leaves the rule to the call's ``rule`` argument;
    a user's rule (:data:`USER_CODES`) takes its own, in both loops.
    ``imperfect``: the loop with the robots' imperfections (``engines/_imperfect.py``) of that
    kind (:func:`imperfection_kind`), compiled apart, so that the ideal loop holds none of their code.
    ``pair`` (the event loop only): sets of robots in two words, for more than 64 robots on the field.
    Call ``run(trials, rule, ...)`` with exactly :func:`entry_signature`'s types.
    """
    key = (loop, code, wide, imperfect, pair)
    found = _compiled.get(key)
    if found is None:
        with _lock:
            found = _compiled.get(key)
            if found is None:
                run = _compiled.get(loop)
                if run is None:
                    run = _entry((_KIND[loop], digest()))
                    if not _numba_config.DISABLE_JIT:
                        disp = njit(entry_signature(loop), nogil=True, cache=True, error_model="numpy",
                                    pipeline_class=PrunedInlining)(run)
                        run = disp.overloads[disp.signatures[0]].entry_point
                    _compiled[loop] = run
                found = _compiled[key] = (run, _loop(loop, code, wide, imperfect, pair))
    return found


def _loop(loop: str, code: int, wide: bool, imperfect: int, pair: bool = False):
    """The compiled loop of one specialisation (:func:`entry_point`), built or loaded from the disk cache."""
    trials = _specialised(loop, code, wide, imperfect, pair)
    if _numba_config.DISABLE_JIT:  # the loops run as Python (coverage)
        return trials
    options = dict(cache=True, error_model="numpy", _nrt=False, pipeline_class=PrunedInlining)
    if code in USER_CODES:  # a dispatcher: the entry calls it in Numba's own convention
        return njit(loop_signature(loop), nogil=True, **options)(trials)
    # A built-in rule's loop gets arrays that never overlap: its work arrays are
    # the entry's own allocations, each new (object_arrays, memory_arrays, own_arrays),
    # and the caller's outputs are new arrays of their own (TrialBatch.empty, err);
    # the arrays shared between calls (no parameters, no draws, an ideal point's
    # imperfections) are only read, or empty. It hands no array to code that could
    # keep it (a user's kernel runs only in the loops above). So its arrays may be
    # declared not to alias, which lets LLVM keep values in registers across stores
    # (exploring 1.1x, rvb 1.01x, measured interleaved on the paper workload).
    options["pipeline_class"] = DistinctArrays
    return cfunc(loop_signature(loop), nopython=True, **options)(trials)


def cache_name(loop: str, code: int, wide: bool, imperfect: int, pair: bool = False) -> str:
    """The name a specialisation is cached under (its own index file), e.g. ``run_events.c3.one.ideal``
    (``run_events.c3.one.ideal.pair`` with sets of robots in two words)."""
    return f"run_{loop}.c{code}.{'wide' if wide else 'one'}.{_KIND_NAMES[int(imperfect)]}{'.pair' if pair else ''}"


def _specialised(loop: str, code: int, wide: bool, imperfect: int, pair: bool = False):
    """The Python function of one specialisation, named for its own cache entry."""
    trials = LOOPS[loop].specialise((code, bool(wide), digest(), int(imperfect), bool(pair)))
    trials.__qualname__ = f"{trials.__qualname__}.{cache_name(loop, code, wide, imperfect, pair)}"
    return trials


def on_disk(loop: str, code: int, wide: bool, imperfect: int, pair: bool = False) -> bool:
    """Whether the specialisation's cache index is on disk (so that loading it costs no compile)."""
    from numba.core.caching import FunctionCache

    try:
        return os.path.exists(FunctionCache(_specialised(loop, code, wide, imperfect, pair))._cache_file._index_path)
    except Exception:  # no cache folder Numba can use: nothing to prepare
        return True


def prepare(keys, workers: int) -> None:
    """Compile the specialisations ``keys`` (``(loop, code, wide, imperfect, pair)``) on ``workers`` cores at once.

    Only those neither loaded nor on disk, and only when there are two or
    more of them: this process compiles its share, ``min(workers, cold) - 1``
    helper processes the rest, into the same cache; this process waits for
    them. A user's rule's loops are compiled where they run, as before.
    """
    if _numba_config.DISABLE_JIT or workers < 2:
        return
    cold = [k for k in sorted(set(keys)) if k[1] not in USER_CODES and k not in _compiled and not on_disk(*k)]
    helpers = min(workers, len(cold)) - 1
    if helpers < 1:
        return
    shares = _shares(cold, helpers + 1)
    env = dict(os.environ)
    package_root = str(Path(__file__).resolve().parent.parent.parent)  # where this weaverbots is imported from
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
    procs = []
    try:
        for share in shares[1:]:
            procs.append(subprocess.Popen([sys.executable, "-c", _HELPER, json.dumps(share)],
                                          env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
    except OSError:  # no process to help: each is compiled on first use
        pass
    try:
        for key in shares[0]:
            entry_point(*key)
    finally:
        for proc in procs:
            proc.wait()


#: Rough compile times, relative (measured cold): an event loop, the general loop (every rule at
#: once), and how much more a loop with the imperfections takes.
_COST = {"events": 1.0, "general": 3.0}
_IMPERFECT_COST = 1.5


def _shares(cold, n: int) -> list[list]:
    """``cold`` cut into ``n`` shares of about equal compile time, the longest first (share 0 is this process's)."""
    loads = [0.0] * n
    shares: list[list] = [[] for _ in range(n)]
    cost = {k: _COST[k[0]] * (_IMPERFECT_COST if k[3] else 1.0) for k in cold}
    for key in sorted(cold, key=lambda k: (-cost[k], k)):
        i = loads.index(min(loads))
        shares[i].append(key)
        loads[i] += cost[key]
    return shares


_HELPER = "import sys; from weaverbots.engines import _compile; sys.exit(_compile._helper(sys.argv[1:]))"


def _helper(argv) -> int:
    """A helper of :func:`prepare`: compile the specialisations in ``argv[0]`` (JSON) into the cache."""
    for loop, code, wide, imperfect, pair in json.loads(argv[0]):
        _loop(str(loop), int(code), bool(wide), int(imperfect), bool(pair))  # (the entry: compiled by the caller)
    return 0


def _no_rule(values, state, alpha, ke_base, rvb_on_equal):
    """The ``kernel`` argument when no user rule runs (never called)."""
    return np.int64(-1)


def _no_memory_rule(event, t, memory, values, occupancy, state, rule_params):
    """The ``mkernel`` argument when no user memory rule runs (never called)."""
    return np.int64(-1)


def placeholders():
    """``(kernel, mkernel)`` placeholders, as C callbacks: the cheapest values to pass."""
    pair = _compiled.get("placeholders")
    if pair is None:
        with _lock:
            pair = _compiled.get("placeholders")
            if pair is None:
                if _numba_config.DISABLE_JIT:
                    pair = (_no_rule, _no_memory_rule)
                else:
                    pair = (cfunc(KERNEL_SIGNATURE, nopython=True, cache=True)(_no_rule),
                            cfunc(MEMORY_KERNEL_SIGNATURE, nopython=True, cache=True)(_no_memory_rule))
                _compiled["placeholders"] = pair
    return pair


def compiled_kernel(rule_name: str, kernel, signature, text: str, what: str = "kernel"):
    """A user's ``kernel``, compiled for ``signature``, or a :class:`RuleError` that says why not.

    ``text`` spells the signature for the message; ``what`` names the kernel
    (``"kernel"``, ``"memory kernel"``). A kernel that returns a float is
    refused too: it would fail deep in a loop, and be truncated by its Python
    twin (the reference engine asks the same, through this function).
    """
    if _numba_config.DISABLE_JIT:  # kernels run as Python
        return kernel
    if not callable(getattr(kernel, "compile", None)):
        raise RuleError(f"rule {rule_name!r}: its {what} must be a numba @njit function, "
                        f"not {type(kernel).__name__}")
    if signature.args not in kernel.overloads:
        try:
            kernel.compile(signature.args)
        except Exception as exc:
            first_line = (str(exc).strip().splitlines() or [""])[0]
            raise RuleError(f"rule {rule_name!r}: its {what} does not compile as {text}: "
                            f"{type(exc).__name__}: {first_line}") from exc
    result = kernel.overloads[signature.args].signature.return_type
    if not isinstance(result, types.Integer):
        raise RuleError(f"rule {rule_name!r}: its {what} returns {result}, not an integer; "
                        f"allowed: a {what} that returns an object index (int64)")
    return kernel
