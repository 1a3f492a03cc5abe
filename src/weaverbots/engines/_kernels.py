"""Compiled kernels of the fast engine (Numba), the twin of :mod:`.reference`.

Everything the chunk kernel calls lives in this one file on purpose: Numba's
on-disk cache (``cache=True``) is invalidated by a change of the file that
holds the cached function, not by changes in other files it calls into.

The kernel is made of small compiled pieces, each testable on its own (and
reusable by other kernels): the random stream (a port of
:mod:`weaverbots.rng`); the snapshot's summary (:func:`summarise`, with
:func:`lift` and :func:`unlift` keeping the lifted objects); the rules
(:func:`rule_random`, :func:`rule_local`, :func:`rule_exploring`,
:func:`rule_rvb`, dispatched by :func:`decide`), each drawing exactly as
:mod:`weaverbots.rules.builtin`; the queue of next transitions (the timing
wheel :func:`wheel_put`, :func:`wheel_take`, :func:`wheel_move`,
:func:`wheel_next`, or a scan of the next steps); and the chunk of trials
:func:`_run_chunk` that strings them together.

Nothing here is compiled at import. :func:`chunk_kernel` builds the cached
dispatcher of :func:`_run_chunk` on first use; the small helpers are compiled
with it (or on their first call from Python).

Conventions: every kernel takes only arrays and scalars; integers are
``int64``; random-stream arithmetic is ``uint64`` throughout, with every
constant written as ``np.uint64(...)`` so that no operand is ever promoted to
``float64`` (Numba promotes mixed ``int64``/``uint64`` arithmetic to float).
"""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit, types
from numba import config as _numba_config
from numba.cpython.unsafe.numbers import trailing_zeros  # cttz; Numba is pinned

from ..rng import GOLDEN

if _numba_config.DISABLE_JIT:  # kernels run as Python (coverage): a Python twin of cttz
    def trailing_zeros(m):  # noqa: F811
        m = int(m)
        return (m & -m).bit_length() - 1

# Robot state codes inside the kernel (S/F/W/B of Fig. 7; "off" robots are
# handled as S robots whose first decision is due at release + s_time - 1).
_S, _F, _W, _B = 1, 2, 3, 4

#: Rule codes understood by the chunk kernel.
RULE_RANDOM, RULE_LOCAL, RULE_EXPLORING, RULE_RVB, RULE_USER = 0, 1, 2, 3, 4
BUILTIN_RULE_CODES = {
    "random": RULE_RANDOM,
    "local": RULE_LOCAL,
    "exploring": RULE_EXPLORING,
    "rvb": RULE_RVB,
}

#: Status codes returned by the chunk kernel.
STATUS_OK, STATUS_BAD_TARGET = 0, 1

_KW = dict(nogil=True, cache=True, error_model="numpy")
# The chunk kernel's pieces allocate nothing, so they are compiled without
# Numba's reference counting (``_nrt=False``, an option of the pinned Numba):
# with it, every call (inlined or not) counts references to its array
# arguments with atomic operations, which made the kernel twice as slow.
_PIECE = dict(_KW, _nrt=False)

#: "Never": later than any step.
_BIG = np.iinfo(np.int64).max

# Every draw adds GOLDEN to a stream's state; GOLDEN is odd, so it has an
# inverse modulo 2**64 and the number of draws between two states is exact.
_GOLDEN_INV = pow(GOLDEN, -1, 1 << 64)


# -- the random stream (a port of weaverbots.rng) ------------------------------


@njit(**_KW)
def mix64(z):
    """The SplitMix64 finaliser (:func:`weaverbots.rng.mix64`), on ``uint64``."""
    z = np.uint64(z)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(**_KW)
def trial_key(pseed, trial):
    """Starting state of trial ``trial``'s stream (:func:`weaverbots.rng.trial_key`)."""
    x = np.uint64(trial) * np.uint64(0xD1B54A32D192ED03) + np.uint64(0x9E3779B97F4A7C15)
    return mix64(np.uint64(pseed) ^ mix64(x))


@njit(**_KW)
def next_u64(state):
    """The next 64-bit output of the stream held in ``state[0]`` (advances it)."""
    s = state[0] + np.uint64(0x9E3779B97F4A7C15)
    state[0] = s
    return mix64(s)


@njit(**_KW)
def next_double(state):
    """A float uniform on [0, 1) from the top 53 bits of one draw (``rng.random()``)."""
    return np.float64(next_u64(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(**_KW)
def below(state, k):
    """An integer uniform on ``{0, ..., k-1}``: ``floor(u * k)``; no draw when ``k <= 1``."""
    if k <= 1:
        return np.int64(0)
    j = np.int64(next_double(state) * k)
    if j < k:
        return j
    return np.int64(k - 1)


def no_user_rule(values, state, alpha, ke_base, rvb_on_equal):
    """Placeholder passed as the user kernel when a built-in rule runs (never called)."""
    return np.int64(-1)


# -- the snapshot's summary (what the built-in rules decide on) -------------------
#
# The built-in rules read the snapshot V_i = U_i N_i (eq. 2) only through the
# lifted objects P (N_i > 0, kept ascending as N changes), Vmax, Vmin, the
# objects at Vmax (ascending) and, for rvb, Ke (eq. 4). A kernel recomputes the
# summary at the first decision after N changed.


@njit(**_PIECE)
def lift(lifted, n_lifted, g):
    """Insert object ``g`` into the ascending ``lifted[:n_lifted]``; the new length."""
    a = n_lifted
    while a > 0 and lifted[a - 1] > g:
        lifted[a] = lifted[a - 1]
        a -= 1
    lifted[a] = g
    return n_lifted + 1


@njit(**_PIECE)
def unlift(lifted, n_lifted, g):
    """Remove object ``g`` from the ascending ``lifted[:n_lifted]``; the new length."""
    a = 0
    while lifted[a] != g:
        a += 1
    n_lifted -= 1
    while a < n_lifted:
        lifted[a] = lifted[a + 1]
        a += 1
    return n_lifted


@njit(**_PIECE)
def summarise(units, occ, lifted, n_lifted, ties, rvb, alpha, ke_base):
    """The summary of the snapshot ``V = units * occ`` over ``lifted[:n_lifted]``.

    Writes the objects at ``Vmax`` into ``ties`` (ascending, since ``lifted``
    is) and returns ``(n_ties, vmax, vmin, ke)``: ``vmax`` is -1 and ``vmin``
    inf when nothing is lifted; ``ke`` is eq. 4 (:func:`exploration_coefficient`)
    when ``rvb`` and at least two objects are lifted, else -1.
    """
    n_ties = 0
    vmax = -1.0
    vmin = np.inf
    for a in range(n_lifted):
        i = lifted[a]
        v = units[i] * occ[i]  # eq. 2
        if v > vmax:
            vmax = v
            ties[0] = i
            n_ties = 1
        elif v == vmax:
            ties[n_ties] = i
            n_ties += 1
        if v < vmin:
            vmin = v
    ke = -1.0
    if rvb and n_lifted >= 2:
        ke = exploration_coefficient(vmax, vmin, alpha, ke_base)
    return n_ties, vmax, vmin, ke


@njit(**_PIECE)
def exploration_coefficient(vmax, vmin, alpha, ke_base):
    """Eqs. 3-4: ``Ke = KeBase / Rv**alpha`` with ``Rv = Vmax / Vmin``."""
    rv = vmax / vmin
    # pow(rv, 1) is rv exactly, so skip the call
    return ke_base / (rv if alpha == 1.0 else rv**alpha)


# -- the rules (rules/builtin.py, draw for draw) -----------------------------------


@njit(**_PIECE)
def random_unlifted(n, lifted, n_lifted, state):
    """Uniformly among the unlifted objects, or among all when every one is lifted."""
    if n_lifted == n:
        return below(state, n)
    # the g-th unlifted object: step over the lifted ones
    g = below(state, n - n_lifted)
    for a in range(n_lifted):
        if lifted[a] > g:
            break
        g += 1
    return g


@njit(**_PIECE)
def nearest_object(b, theta, n):
    """The object nearest heading ``phi_b + theta`` degrees: ``floor(b + theta n / 360 + 1/2) mod n``."""
    g = np.int64(math.floor(b + theta * np.float64(n) / 360.0 + 0.5))
    # Python's g % n; |theta| <= 180 keeps g in [-n, 2n)
    if g < 0:
        g += n
    elif g >= n:
        g -= n
    return g


@njit(**_PIECE)
def rule_random(n, state):
    """``random``: any object, uniformly."""
    return below(state, n)


@njit(**_PIECE)
def rule_local(n, n_lifted, ties, n_ties, state):
    """``local``: the largest value (ties at random) if anything is lifted, else random."""
    if n_lifted > 0:
        return ties[below(state, n_ties)]
    return below(state, n)


@njit(**_PIECE)
def rule_exploring(n, lifted, n_lifted, ties, n_ties, vmax, vmin, state):
    """``exploring`` (Fig. 3): the largest value only if a lower one is seen."""
    if n_lifted >= 2 and vmax > vmin:
        return ties[below(state, n_ties)]
    return random_unlifted(n, lifted, n_lifted, state)


@njit(**_PIECE)
def rule_rvb(n, lifted, n_lifted, ties, n_ties, vmax, vmin, ke, rvb_on_equal, state):
    """``rvb`` (Fig. 5, eqs. 3-5): explore around the best object by up to ``Ke``."""
    if n_lifted >= 2 and (vmax > vmin or rvb_on_equal):
        b = ties[below(state, n_ties)]
        theta = ke * (2.0 * next_double(state) - 1.0)  # eq. 5
        return nearest_object(b, theta, n)
    return random_unlifted(n, lifted, n_lifted, state)


@njit(**_PIECE)
def decide(rule, kernel, units, occ, values, lifted, n_lifted, ties, n_ties, vmax, vmin, ke,
           state, alpha, ke_base, rvb_on_equal):
    """One decision (S -> F): the chosen object, drawing as :mod:`weaverbots.rules.builtin`.

    The one-call form of a decision, for kernels that decide seldom (and for
    tests). :func:`_run_chunk` makes the same calls to the rule kernels
    itself: through this function, with its sixteen arguments, the benchmark
    ran about 8% slower.

    Parameters
    ----------
    rule : int
        A ``RULE_*`` code; ``RULE_USER`` calls ``kernel`` on ``values``, which
        it fills with ``units * occ`` first.
    kernel : first-class function
        The user rule's kernel (:data:`KERNEL_SIGNATURE`), else a placeholder.
    units, occ : the snapshot's state units (as laid out) and occupancies ``N``.
    values : float64[n]
        Work array for ``RULE_USER``.
    lifted, n_lifted, ties, n_ties, vmax, vmin, ke :
        The snapshot's summary (:func:`summarise`), read by the built-in rules;
        ``RULE_RANDOM`` and ``RULE_USER`` need none of it.
    state : uint64[1]
        The trial's stream.
    alpha, ke_base, rvb_on_equal : the point's parameters.

    Returns
    -------
    int
        The object index; a user kernel's result is returned unchecked.
    """
    n = units.size
    if rule == RULE_RANDOM:
        return rule_random(n, state)
    if rule == RULE_LOCAL:
        return rule_local(n, n_lifted, ties, n_ties, state)
    if rule == RULE_EXPLORING:
        return rule_exploring(n, lifted, n_lifted, ties, n_ties, vmax, vmin, state)
    if rule == RULE_RVB:
        return rule_rvb(n, lifted, n_lifted, ties, n_ties, vmax, vmin, ke, rvb_on_equal, state)
    for i in range(n):
        values[i] = units[i] * occ[i]
    return kernel(values, state, alpha, ke_base, rvb_on_equal)


# -- scheduling: the queue of next transitions ---------------------------------------
#
# Up to 64 robots: a timing wheel, one bit per robot in the slot of its next
# transition step (modulo a power of two longer than any state), so finding
# the next event step and its robots in index order costs a few word
# operations. More robots: a scan of ``nxt`` per event step.


@njit(**_PIECE)
def wheel_slots(robots, longest):
    """Slots of the timing wheel for states up to ``longest`` steps; 0: scan instead."""
    size = 1
    while size <= longest:
        size *= 2
    if robots <= 64 and size <= 65536:
        return size
    return 0


@njit(**_PIECE)
def wheel_put(wheel, r, x):
    """Queue robot ``r`` for step ``x``."""
    wheel[x & (wheel.size - 1)] |= np.uint64(1) << np.uint64(r)


@njit(**_PIECE)
def wheel_take(wheel, t, due):
    """Move the robots queued for step ``t`` into ``due``, in index order; their number."""
    slot = t & (wheel.size - 1)
    m = wheel[slot]
    wheel[slot] = np.uint64(0)
    nd = 0
    while m != np.uint64(0):
        due[nd] = trailing_zeros(m)
        nd += 1
        m &= m - np.uint64(1)
    return nd


@njit(**_PIECE)
def wheel_move(wheel, r, old, new):
    """Requeue robot ``r`` from step ``old`` to step ``new``."""
    mask = wheel.size - 1
    wheel[old & mask] &= ~(np.uint64(1) << np.uint64(r))
    wheel[new & mask] |= np.uint64(1) << np.uint64(r)


@njit(**_PIECE)
def wheel_next(wheel, t, stop):
    """The first step after ``t`` with a queued robot, or ``stop`` if none comes before it."""
    mask = wheel.size - 1
    t += 1
    while t < stop and wheel[t & mask] == np.uint64(0):
        t += 1
    return t


# -- one trial's pieces ----------------------------------------------------------------


@njit(**_PIECE)
def shuffle(units, base_units, state):
    """The ``shuffled`` layout's Fisher-Yates permutation of ``base_units`` into ``units``."""
    n = base_units.size
    for i in range(n):
        units[i] = base_units[i]
    for i in range(n - 1, 0, -1):
        j = below(state, i + 1)
        tmp = units[i]
        units[i] = units[j]
        units[j] = tmp


@njit(**_PIECE)
def completed_at(joined_now, narr, units, umax, occ, n0):
    """The lowest best object among ``joined_now[:narr]`` holding ``n0`` robots, or -1.

    Completion can newly hold only at an object joined in this step (``N_i``
    grows only by arrivals).
    """
    done = -1
    for a in range(narr):
        g = joined_now[a]
        if units[g] == umax and occ[g] >= n0 and (done < 0 or g < done):
            done = g
    return done


@njit(**_PIECE)
def reset_waits(st, tgt, nxt, joined, released, t, x, wheel, use_wheel):
    """``reset_wait``: every robot waiting at an object joined at step ``t`` gives up at ``x``.

    Under the scan the earliest step stays a lower bound: these give-ups only move later.
    """
    for r in range(released):
        if st[r] == _W and joined[tgt[r]] == t and nxt[r] != x:
            if use_wheel:
                wheel_move(wheel, r, nxt[r], x)
            nxt[r] = x


# -- one chunk of trials ---------------------------------------------------------


def _run_chunk(rule, kernel, base_units, shuffled, pseed, first, count,
               robots, n0, capacity, s_time, f_time, w_time, b_time,
               release_interval, time_limit, alpha, ke_base, reset_wait,
               rvb_on_equal, out_time, out_at, out_unit, out_draws, err):
    """Run trials ``first .. first + count - 1`` of a point (MODEL.md sections 2-5).

    The step schema of Fig. 8 with event jumping. Every robot's next transition
    step is known (``nxt``: entering a state at step ``t`` schedules its end at
    ``t + duration``; a robot released at ``r * release_interval`` makes its
    first decision ``s_time - 1`` steps later). Steps in which no robot makes a
    transition are skipped: in them nothing changes, no draw is made, and the
    completion test gives the answer of the step before (false). The queue of
    next transitions is a timing wheel of bit masks for up to 64 robots, a scan
    of ``nxt`` per event step for more (:func:`wheel_slots`).

    Within a step with transitions, the due robots are taken in index order.
    The decisions (S -> F) are made in a first pass, so they all see the
    snapshot ``V_i = U_i N_i`` (eq. 2) of the step's start, and they draw from
    the stream in robot order, as in the reference. The other transitions are
    applied in a second pass, in robot order, so an arrival's capacity check
    sees the arrivals and give-ups of lower-indexed robots at once. Decisions
    neither change ``N`` nor depend on the current one, so splitting the step
    into these passes gives the reference's outcome. Then ``reset_wait`` and
    the completion test (:func:`completed_at`).

    The built-in rules decide (:func:`decide`) on the snapshot's summary
    (:func:`summarise`), recomputed at the first decision after ``N`` changed.

    Parameters
    ----------
    rule : int
        A ``RULE_*`` code; ``RULE_USER`` calls ``kernel``.
    kernel : first-class function
        ``kernel(values, state, alpha, ke_base, rvb_on_equal) -> int64``.
    base_units : float64[:]
        State units as laid out, or in scenario order when ``shuffled``.
    shuffled : bool
        Draw a Fisher-Yates permutation per trial, before anything else.
    pseed : uint64
        The point's seed (:func:`weaverbots.rng.point_seed`).
    first, count : int
        Trial indices ``first .. first + count - 1``.
    out_time, out_at : int64[count]
        Time consumption and object finished at, -1 on failure.
    out_unit : float64[count]
        State unit finished at, NaN on failure.
    out_draws : uint64[count] or uint64[0]
        Each trial's number of draws (for tests); empty: not counted.
    err : int64[2]
        On a bad user-rule target: ``(trial, target)``.

    Returns
    -------
    int
        ``STATUS_OK`` or ``STATUS_BAD_TARGET``.
    """
    n = base_units.size
    units = base_units.copy()
    umax = base_units.max()
    occ = np.zeros(n, np.int64)           # N_i
    joined = np.empty(n, np.int64)        # last step object i was joined
    ties = np.empty(n, np.int64)          # objects at Vmax, ascending
    lifted = np.empty(n, np.int64)        # objects with N_i > 0, ascending
    values = np.empty(n, np.float64)      # V_i, for user kernels only
    st = np.empty(robots, np.int64)       # state code
    nxt = np.empty(robots, np.int64)      # step of the robot's next transition
    tgt = np.empty(robots, np.int64)      # chosen object, -1 when none
    due = np.empty(robots, np.int64)      # robots making a transition this step
    pend = np.empty(robots, np.int64)     # queued non-decision transitions
    jl = np.empty(robots, np.int64)       # objects joined in this step
    rng = np.empty(1, np.uint64)
    slots = wheel_slots(robots, max(max(s_time, f_time), max(w_time, b_time)))
    use_wheel = slots > 0
    wheel = np.zeros(max(slots, 1), np.uint64)
    summarised = rule != RULE_RANDOM and rule != RULE_USER
    rvb = rule == RULE_RVB
    count_draws = out_draws.size > 0
    # the last robot released before the time limit (beyond it: never, and no overflow)
    last = robots - 1 if release_interval == 0 else min(robots - 1, (time_limit - 1) // release_interval)

    for k in range(count):
        key = trial_key(pseed, first + k)
        rng[0] = key
        if shuffled:
            shuffle(units, base_units, rng)
        for i in range(n):
            occ[i] = 0
            joined[i] = -1
        for r in range(robots):
            st[r] = _S
            tgt[r] = -1
            nxt[r] = r * release_interval + s_time - 1 if r <= last else _BIG  # first decision
        released = 0  # robots [0, released) are on the field (and in the queue)
        dirty = True  # the summary is out of date
        n_lifted = 0
        n_ties = 0
        vmax = 0.0
        vmin = 0.0
        ke = -1.0

        result_t = -1
        result_at = -1
        t = s_time - 1  # robot 0 decides first (release steps ascend)
        while t < time_limit:
            # the robots due at step t, in index order
            if use_wheel:
                nd = wheel_take(wheel, t, due)
                newmin = _BIG
            else:
                # the scan, spelt out here: as a call it cost 5% with 80 robots
                nd = 0
                newmin = _BIG
                for r in range(released):
                    if nxt[r] == t:
                        due[nd] = r
                        nd += 1
                    elif nxt[r] < newmin:
                        newmin = nxt[r]
            # robots released now come last: their indices are the highest yet
            while released < robots and nxt[released] == t:
                due[nd] = released
                nd += 1
                released += 1

            # pass 1: decisions, on the snapshot of the step's start
            npend = 0
            for d in range(nd):
                r = due[d]
                if st[r] != _S:
                    pend[npend] = r
                    npend += 1
                    continue
                if dirty and summarised:
                    n_ties, vmax, vmin, ke = summarise(units, occ, lifted, n_lifted, ties,
                                                       rvb, alpha, ke_base)
                    dirty = False
                # decide(), spelt out: a call through it costs 8% here
                if rule == RULE_RVB:
                    g = rule_rvb(n, lifted, n_lifted, ties, n_ties, vmax, vmin, ke, rvb_on_equal, rng)
                elif rule == RULE_LOCAL:
                    g = rule_local(n, n_lifted, ties, n_ties, rng)
                elif rule == RULE_EXPLORING:
                    g = rule_exploring(n, lifted, n_lifted, ties, n_ties, vmax, vmin, rng)
                elif rule == RULE_RANDOM:
                    g = rule_random(n, rng)
                else:
                    for i in range(n):
                        values[i] = units[i] * occ[i]
                    g = kernel(values, rng, alpha, ke_base, rvb_on_equal)
                if g < 0 or g >= n:
                    err[0] = first + k
                    err[1] = g
                    return STATUS_BAD_TARGET
                tgt[r] = g
                st[r] = _F
                nxt[r] = t + f_time
                if use_wheel:
                    wheel_put(wheel, r, nxt[r])
                elif nxt[r] < newmin:
                    newmin = nxt[r]

            # pass 2: arrivals, give-ups, returns, in robot order
            narr = 0
            for p in range(npend):
                r = pend[p]
                s = st[r]
                if s == _F:
                    g = tgt[r]
                    if capacity > 0 and occ[g] >= capacity:
                        st[r] = _B  # full: turn back
                        x = t + b_time
                    else:
                        occ[g] += 1
                        dirty = True
                        if occ[g] == 1:
                            n_lifted = lift(lifted, n_lifted, g)
                        st[r] = _W
                        x = t + w_time
                        if joined[g] != t:
                            joined[g] = t
                            jl[narr] = g
                            narr += 1
                elif s == _W:  # give up
                    g = tgt[r]
                    occ[g] -= 1
                    dirty = True
                    if occ[g] == 0:
                        n_lifted = unlift(lifted, n_lifted, g)
                    st[r] = _B
                    x = t + b_time
                else:  # B: back at the centre
                    st[r] = _S
                    tgt[r] = -1
                    x = t + s_time
                nxt[r] = x
                if use_wheel:
                    wheel_put(wheel, r, nxt[r])
                elif nxt[r] < newmin:
                    newmin = nxt[r]

            if narr > 0:
                if reset_wait:
                    reset_waits(st, tgt, nxt, joined, released, t, t + w_time, wheel, use_wheel)
                done = completed_at(jl, narr, units, umax, occ, n0)
                if done >= 0:
                    result_t = t + 1
                    result_at = done
                    break

            # the next step in which some robot makes a transition
            release = nxt[released] if released < robots else _BIG
            if use_wheel:
                t = wheel_next(wheel, t, min(time_limit, release))
            else:
                t = min(newmin, release)

        if use_wheel:  # leave the wheel empty for the next trial
            for r in range(released):
                wheel[nxt[r] & (slots - 1)] = np.uint64(0)
        out_time[k] = result_t
        out_at[k] = result_at
        out_unit[k] = units[result_at] if result_at >= 0 else np.nan
        if count_draws:  # every draw adds GOLDEN to the state: count = delta / GOLDEN
            out_draws[k] = (rng[0] - key) * np.uint64(_GOLDEN_INV)
    return STATUS_OK


#: Signature of a user rule's kernel.
KERNEL_SIGNATURE = types.int64(
    types.float64[::1], types.uint64[::1], types.float64, types.float64, types.boolean
)

#: Signature of a chunk kernel's entry point: the general kernel's and the event
#: kernel's (:mod:`._events`), which :mod:`.fast` calls with the same arguments.
ENTRY_SIGNATURE = types.int64(
    types.int64,                          # rule
    types.FunctionType(KERNEL_SIGNATURE),  # kernel
    types.float64[::1],                   # base_units
    types.boolean,                        # shuffled
    types.uint64,                         # pseed
    types.int64, types.int64,             # first, count
    types.int64, types.int64, types.int64,  # robots, n0, capacity
    types.int64, types.int64, types.int64, types.int64,  # s, f, w, b times
    types.int64, types.int64,             # release_interval, time_limit
    types.float64, types.float64,         # alpha, ke_base
    types.boolean, types.boolean,         # reset_wait, rvb_on_equal
    types.int64[::1], types.int64[::1], types.float64[::1],  # outputs
    types.uint64[::1],                    # out_draws
    types.int64[::1],                     # err
)

_lock = threading.Lock()
_compiled: dict = {}


def chunk_kernel():
    """The compiled :func:`_run_chunk` and the placeholder rule kernel, built on first call.

    Returns ``(run, placeholder)``. ``run`` is the entry point of the one
    compiled overload (compiled, or loaded from the disk cache, on first
    call): calling it directly skips the dispatcher's per-call type matching,
    which would cost far more than a small chunk of trials. Its arguments must
    therefore have exactly the types of ``ENTRY_SIGNATURE``. ``placeholder``
    is :func:`no_user_rule` as a C callback, the cheapest value to pass for
    ``kernel`` when a built-in rule runs.
    """
    if not _compiled and _numba_config.DISABLE_JIT:
        _compiled["run"], _compiled["placeholder"] = _run_chunk, no_user_rule
    if not _compiled:
        with _lock:
            if not _compiled:
                from numba import cfunc

                disp = njit(ENTRY_SIGNATURE, **_KW)(_run_chunk)
                placeholder = cfunc(KERNEL_SIGNATURE, nopython=True, cache=True)(no_user_rule)
                _compiled["run"] = disp.overloads[disp.signatures[0]].entry_point
                _compiled["placeholder"] = placeholder
    return _compiled["run"], _compiled["placeholder"]
