"""The event-driven kernel of the fast engine: up to 64 robots and 64 objects.

A twin of :mod:`.reference` like :func:`weaverbots.engines._kernels._run_chunk`,
with the same arguments, the same outcomes and the same draws, trial for
trial, built for the common case of a small swarm (issue 15). Everything it
calls lives in this file, so Numba's disk cache (``cache=True``), which is
invalidated by a change of the file holding a cached function, stays right.

With fixed state durations, each kind of event is a first-in-first-out queue
of ``(step, robots)``, the robots of an entry a ``uint64`` bit mask:

* **decisions** (S -> F): pushed at a give-up or a turn-back for
  ``t + b_time + s_time``. The return from B (B -> S) changes nothing any
  robot sees and draws nothing, so it has no event of its own. The robots'
  first decisions (``release + s_time - 1``) are a second, precomputed source.
* **arrivals** (F -> W, or F -> B at a full object): pushed at a decision step
  for ``t + f_time``;
* **give-ups** (W -> B): pushed at an arrival step for ``t + w_time``. With
  ``reset_wait`` the waiters at a joined object restart their wait: they move
  to the newest entry (the latest step of all) and their bits leave the older
  ones, so the queue stays first-in-first-out.

Entries of one queue are pushed in step order, each holds at least one robot
when pushed and a robot is in at most one entry, so a ring of 128 entries
never overflows. The next step that changes ``N`` is the smaller head of
arrivals and give-ups. The decisions due up to it are taken lazily, just
before it: in step order, robots in index order (the reference's draw order),
each on the snapshot of its step's start, which is the snapshot before that
next step's changes (decisions neither change ``N`` nor read the current
one); an arrival they cause earlier becomes the next step. Then the step's
arrivals and give-ups, in robot index order, so a capacity check sees
lower-indexed robots' moves at once, as in the reference. The completion test
runs after arrivals only, at the best objects joined.

Decision summaries (``Vmax``, ``Vmin``, the objects at ``Vmax`` as a bit mask,
``Ke``) are recomputed at the first decision after ``N`` changed, in one pass
over a bit mask of the lifted objects.
``rvb``'s target ``floor(b + theta N / 360 + 1/2) mod N`` (the reference's
operations, eqs. 3-5) is found through a line in the draw: ``y = q A + b + B``
with ``q`` the draw's top 53 bits lies within ``1e-12`` of the exact heading
(in object spacings, plus ``N``), so where ``y`` is farther than ``1e-9`` from
an integer the floors agree; elsewhere the reference's operations decide. A
table wraps the heading modulo ``N``.

Conventions as in :mod:`._kernels`: integers are ``int64``; random-stream and
bit-mask arithmetic is ``uint64`` throughout, every constant written as
``np.uint64(...)`` so that no operand is promoted to ``float64``.
"""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit
from numba import config as _numba_config
from numba.cpython.unsafe.numbers import trailing_zeros  # cttz; Numba is pinned

from ._kernels import (
    ENTRY_SIGNATURE, KERNEL_SIGNATURE,
    RULE_EXPLORING, RULE_LOCAL, RULE_RANDOM, RULE_RVB, RULE_USER,
    STATUS_BAD_TARGET, STATUS_OK,
)

if _numba_config.DISABLE_JIT:  # kernels run as Python (coverage): a Python twin of cttz
    def trailing_zeros(m):  # noqa: F811
        m = int(m)
        return (m & -m).bit_length() - 1

#: Returned when called beyond its limits (the caller dispatches, so never).
STATUS_UNSUPPORTED = 2
#: Largest swarm and number of objects (one bit each in a ``uint64``).
MAX_ROBOTS = MAX_OBJECTS = 64

_KW = dict(nogil=True, cache=True, error_model="numpy")

_GOLDEN = 0x9E3779B97F4A7C15
# GOLDEN is odd: its inverse modulo 2**64 turns a state difference into draws.
_GOLDEN_INV = pow(_GOLDEN, -1, 1 << 64)
_RING = 128  # entries per queue (more than 64 robots can ever fill)
_TWO_M53 = 1.0 / 9007199254740992.0
_EPS = 1e-9  # margin of the rvb heading's fast path (its error is below 1e-12)


@njit(**_KW)
def _mix64(z):
    """The SplitMix64 finaliser (:func:`weaverbots.rng.mix64`)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(**_KW)
def _top53(s):
    """Advance the stream state ``s``; return it and the draw's top 53 bits as a float."""
    s = s + np.uint64(_GOLDEN)
    return s, np.float64(np.int64(_mix64(s) >> np.uint64(11)))


@njit(**_KW)
def _below(s, k):
    """``rng.below(k)`` on state ``s``: ``(new state, floor(u k))``; no draw when ``k <= 1``."""
    if k <= 1:
        return s, np.int64(0)
    s, q = _top53(s)
    j = np.int64(q * _TWO_M53 * k)
    if j >= k:
        j = k - 1
    return s, j


@njit(**_KW)
def _nth_bit(m, j):
    """Index of the ``j``-th (from 0, ascending) set bit of ``m``."""
    for _ in range(j):
        m &= m - np.uint64(1)
    return np.int64(trailing_zeros(m))


@njit(**_KW)
def _heading(q, b, ke, line_a, line_b, n):
    """``floor(b + theta N / 360 + 1/2) + N`` for ``theta = Ke (2 q 2**-53 - 1)`` (eq. 5).

    The reference's operations (:func:`weaverbots.rules.builtin.nearest_object`
    before its modulo), through the line ``y = q A + (b + B)``, ``A = 2 Ke N /
    360 * 2**-53``, ``B = 1/2 + N - Ke N / 360`` (the line's coefficients per
    snapshot): ``y`` is within ``1e-12`` of the exact value, and so are the
    reference's own rounded steps, so where ``y`` is farther than ``1e-9``
    from an integer both floors agree; nearer, the reference's operations
    decide. ``|theta| <= 180`` keeps the result in ``[0, 3N)``.
    """
    y = q * line_a + (b + line_b)
    g = np.int64(y)  # y > 0: truncation is the floor
    frac = y - g
    if frac < _EPS or frac > 1.0 - _EPS:
        theta = ke * (2.0 * (q * _TWO_M53) - 1.0)
        g = math.floor(b + theta * n / 360.0 + 0.5) + n
    return g


def _specialised(RULE):
    """:func:`_run_events` for one rule code: the rule is a constant of the compiled code.

    One compiled function per rule, so that the generated code holds only that
    rule's decision (fewer branches and live values in the hot loop); Numba's
    cache keeps each apart by the closure's contents.
    """

    def _run_events(rule, kernel, base_units, shuffled, pseed, first, count,
                    robots, n0, capacity, s_time, f_time, w_time, b_time,
                    release_interval, time_limit, alpha, ke_base, reset_wait,
                    rvb_on_equal, out_time, out_at, out_unit, out_draws, err):
        """Run trials ``first .. first + count - 1`` of a point, event by event.

        Takes and returns exactly what :func:`weaverbots.engines._kernels._run_chunk`
        does (see there for the parameters), for at most 64 robots and 64 objects;
        beyond that it returns ``STATUS_UNSUPPORTED`` without running.
        """
        n = base_units.size
        if robots > MAX_ROBOTS or n > MAX_OBJECTS or n < 1:
            return STATUS_UNSUPPORTED
        zero = np.uint64(0)
        one = np.uint64(1)
        big = np.iinfo(np.int64).max
        ring = _RING - 1
        units = base_units.copy()
        umax = base_units.max()
        occ = np.zeros(n, np.int64)          # N_i
        waiting = np.zeros(n, np.uint64)     # robots in W at each object (reset_wait)
        values = np.empty(n, np.float64)     # the snapshot handed to a user kernel
        tgt = np.zeros(MAX_ROBOTS, np.int64)  # each robot's chosen object
        rng = np.empty(1, np.uint64)         # the stream, for a user kernel
        d_t = np.empty(_RING, np.int64)      # decision queue: steps, robots
        d_m = np.empty(_RING, np.uint64)
        a_t = np.empty(_RING, np.int64)      # arrival queue
        a_m = np.empty(_RING, np.uint64)
        g_t = np.empty(_RING, np.int64)      # give-up queue
        g_m = np.empty(_RING, np.uint64)
        wrap = np.empty(3 * n, np.int64)     # wrap[k] = (k - n) mod n
        for k in range(3 * n):
            wrap[k] = k % n
        # first decision of each robot (release + s_time - 1); never past the limit
        rel = np.empty(robots + 1, np.int64)
        for r in range(robots):
            if release_interval > 0 and r > (time_limit - 1) // release_interval:
                rel[r] = big
            else:
                rel[r] = r * release_interval + s_time - 1
        rel[robots] = big
        # back in S and scanning: b_time + s_time, shortened past the limit (no overflow)
        bs = min(b_time, time_limit + 1 - s_time) + s_time
        full = ~zero if n == 64 else (one << np.uint64(n)) - one
        nf = np.float64(n)
        spacing = nf / 360.0  # objects per degree
        best = zero
        for i in range(n):
            if units[i] == umax:
                best |= one << np.uint64(i)
        count_draws = out_draws.size > 0
        summarised = RULE != RULE_RANDOM and RULE != RULE_USER
        capped = capacity > 0

        for k in range(count):
            key = np.uint64(pseed) ^ _mix64(
                np.uint64(first + k) * np.uint64(0xD1B54A32D192ED03) + np.uint64(_GOLDEN))
            s = _mix64(key)  # trial_key: the stream's starting state
            key = s
            if shuffled:  # Fisher-Yates, before anything else (weaverbots.model)
                for i in range(n):
                    units[i] = base_units[i]
                for i in range(n - 1, 0, -1):
                    s, j = _below(s, i + 1)
                    tmp = units[i]
                    units[i] = units[j]
                    units[j] = tmp
                best = zero
                for i in range(n):
                    if units[i] == umax:
                        best |= one << np.uint64(i)
            for i in range(n):
                occ[i] = 0
                waiting[i] = zero
            lifted = zero
            dirty = True
            n_lifted = 0
            n_ties = 0
            ties = zero
            vmax = 0.0
            vmin = 0.0
            ke = -1.0
            line_a = 0.0
            line_b = 0.0
            dh = dt = ah = at = gh = gt = 0
            nrel = 0
            res_t = -1
            res_at = -1

            while True:
                # t: the next step that changes N (an arrival or a give-up)
                astep = a_t[ah & ring] if ah != at else big
                while reset_wait and gh != gt and g_m[gh & ring] == zero:  # emptied by resets
                    gh += 1
                gstep = g_t[gh & ring] if gh != gt else big
                t = min(astep, gstep)

                # Lazy decisions: all those due at steps up to t (and before the
                # limit), in step order, each on the snapshot of its step's start,
                # which is the snapshot before t's changes: one summary for all.
                # An arrival they cause before t becomes t.
                while True:
                    dstep = rel[nrel]
                    if dh != dt and d_t[dh & ring] < dstep:
                        dstep = d_t[dh & ring]
                    if dstep > t or dstep >= time_limit:
                        break
                    m = zero
                    if dh != dt and d_t[dh & ring] == dstep:
                        m = d_m[dh & ring]
                        dh += 1
                    while rel[nrel] == dstep:
                        m |= one << np.uint64(nrel)
                        nrel += 1
                    a_t[at & ring] = dstep + f_time
                    a_m[at & ring] = m
                    at += 1
                    if dstep + f_time < t:
                        t = dstep + f_time
                    if summarised and dirty:
                        vmax = 0.0
                        vmin = np.inf
                        ties = zero
                        n_lifted = 0
                        x = lifted
                        while x != zero:
                            i = np.int64(trailing_zeros(x))
                            x &= x - one
                            v = units[i] * occ[i]  # eq. 2
                            n_lifted += 1
                            if v > vmax:
                                vmax = v
                                ties = zero
                                n_ties = 0
                            if v == vmax:
                                ties |= one << np.uint64(i)
                                n_ties += 1
                            if v < vmin:
                                vmin = v
                        dirty = False
                        ke = -1.0  # eq. 4 not yet evaluated on this snapshot
                    while m != zero:
                        r = np.int64(trailing_zeros(m))
                        m &= m - one
                        if RULE == RULE_RVB:
                            if (n_lifted >= 2 and vmax > vmin) or (rvb_on_equal and n_lifted >= 2):
                                s, j = _below(s, n_ties)
                                b = _nth_bit(ties, j)
                                if ke < 0.0:
                                    rv = vmax / vmin  # eq. 3
                                    # eq. 4; pow(rv, 1) is rv exactly, so skip the call
                                    ke = ke_base / (rv if alpha == 1.0 else rv**alpha)
                                    line_a = 2.0 * ke * spacing * _TWO_M53
                                    line_b = 0.5 + nf - ke * spacing
                                s, q = _top53(s)
                                g = wrap[_heading(q, b, ke, line_a, line_b, n)]
                            elif n_lifted == n:  # random unlifted, none unlifted
                                s, g = _below(s, n)
                            else:  # the j-th unlifted object: step over the lifted ones
                                s, g = _below(s, n - n_lifted)
                                x = lifted
                                while x != zero:
                                    if np.int64(trailing_zeros(x)) > g:
                                        break
                                    g += 1
                                    x &= x - one
                        elif RULE == RULE_RANDOM:
                            s, g = _below(s, n)
                        elif RULE == RULE_LOCAL:
                            if n_lifted > 0:
                                s, j = _below(s, n_ties)
                                g = _nth_bit(ties, j)
                            else:
                                s, g = _below(s, n)
                        elif RULE == RULE_EXPLORING:
                            if n_lifted >= 2 and vmax > vmin:
                                s, j = _below(s, n_ties)
                                g = _nth_bit(ties, j)
                            elif n_lifted == n:
                                s, g = _below(s, n)
                            else:
                                s, g = _below(s, n - n_lifted)
                                x = lifted
                                while x != zero:
                                    if np.int64(trailing_zeros(x)) > g:
                                        break
                                    g += 1
                                    x &= x - one
                        else:  # RULE_USER, on a fresh copy of the snapshot
                            for i in range(n):
                                values[i] = units[i] * occ[i]  # eq. 2
                            rng[0] = s
                            g = kernel(values, rng, alpha, ke_base, rvb_on_equal)
                            s = rng[0]
                            if g < 0 or g >= n:
                                err[0] = first + k
                                err[1] = g
                                return STATUS_BAD_TARGET
                        tgt[r] = g

                if t >= time_limit:
                    break

                # the step t: arrivals and give-ups, robots in index order
                am = zero
                gm = zero
                if ah != at and a_t[ah & ring] == t:
                    am = a_m[ah & ring]
                    ah += 1
                if gstep == t:
                    gm = g_m[gh & ring]
                    gh += 1
                back = gm
                joined_r = zero
                joined_o = zero
                if capped and am != zero and gm != zero:
                    # interleaved: a lower-indexed give-up frees room for an arrival
                    x = am | gm
                    while x != zero:
                        r = np.int64(trailing_zeros(x))
                        x &= x - one
                        bit = one << np.uint64(r)
                        g = tgt[r]
                        if gm & bit:
                            occ[g] -= 1
                            if occ[g] == 0:
                                lifted &= ~(one << np.uint64(g))
                            if reset_wait:
                                waiting[g] &= ~bit
                        elif occ[g] >= capacity:
                            back |= bit
                        else:
                            occ[g] += 1
                            lifted |= one << np.uint64(g)
                            joined_r |= bit
                            joined_o |= one << np.uint64(g)
                            if reset_wait:
                                waiting[g] |= bit
                else:
                    x = gm
                    while x != zero:
                        r = np.int64(trailing_zeros(x))
                        x &= x - one
                        g = tgt[r]
                        occ[g] -= 1
                        if occ[g] == 0:
                            lifted &= ~(one << np.uint64(g))
                        if reset_wait:
                            waiting[g] &= ~(one << np.uint64(r))
                    x = am
                    while x != zero:
                        r = np.int64(trailing_zeros(x))
                        x &= x - one
                        bit = one << np.uint64(r)
                        g = tgt[r]
                        if capped and occ[g] >= capacity:
                            back |= bit
                        else:
                            occ[g] += 1
                            lifted |= one << np.uint64(g)
                            joined_r |= bit
                            joined_o |= one << np.uint64(g)
                            if reset_wait:
                                waiting[g] |= bit
                if (gm | joined_r) != zero:
                    dirty = True  # N changed
                if back != zero:
                    d_t[dt & ring] = t + bs
                    d_m[dt & ring] = back
                    dt += 1
                if joined_r != zero:
                    w = joined_r
                    if reset_wait:  # waiters at a joined object restart their wait
                        x = joined_o
                        while x != zero:
                            w |= waiting[np.int64(trailing_zeros(x))]
                            x &= x - one
                        moved = w & ~joined_r
                        if moved != zero:
                            for e in range(gh, gt):
                                g_m[e & ring] &= ~moved
                    g_t[gt & ring] = t + w_time
                    g_m[gt & ring] = w
                    gt += 1
                    # completion: only newly possible at a best object joined now
                    x = joined_o & best
                    while x != zero:
                        g = np.int64(trailing_zeros(x))
                        x &= x - one
                        if occ[g] >= n0:
                            res_t = t + 1
                            res_at = g
                            break
                    if res_t >= 0:
                        break

            out_time[k] = res_t
            out_at[k] = res_at
            out_unit[k] = units[res_at] if res_at >= 0 else np.nan
            if count_draws:  # every draw adds GOLDEN to the state
                out_draws[k] = (s - key) * np.uint64(_GOLDEN_INV)
        return STATUS_OK

    return _run_events


_lock = threading.Lock()
_compiled: dict = {}


def _no_user_rule(values, state, alpha, ke_base, rvb_on_equal):
    """Passed as the user kernel when a built-in rule runs (never called)."""
    return np.int64(-1)


def placeholder():
    """:func:`_no_user_rule` as a C callback: the ``kernel`` argument for built-in rules.

    Built here rather than taken from :mod:`._kernels`, so that running this
    kernel does not compile (or load) the general one.
    """
    run = _compiled.get("placeholder")
    if run is None:
        with _lock:
            run = _compiled.get("placeholder")
            if run is None:
                if _numba_config.DISABLE_JIT:
                    run = _no_user_rule
                else:
                    from numba import cfunc

                    run = cfunc(KERNEL_SIGNATURE, nopython=True, cache=True)(_no_user_rule)
                _compiled["placeholder"] = run
    return run


def supports(robots: int, n_objects: int) -> bool:
    """Whether :func:`events_kernel` runs a point of this size."""
    return robots <= MAX_ROBOTS and 1 <= n_objects <= MAX_OBJECTS


def events_kernel(rule: int):
    """The compiled kernel for rule code ``rule``: its entry point, built (or loaded from cache) on first call.

    Called directly, without the dispatcher's per-call type matching, so its
    arguments must have exactly the types of ``ENTRY_SIGNATURE`` of :mod:`._kernels` (those of
    :func:`weaverbots.engines._kernels.chunk_kernel`'s entry point).
    """
    run = _compiled.get(rule)
    if run is None:
        with _lock:
            run = _compiled.get(rule)
            if run is None:
                if _numba_config.DISABLE_JIT:
                    run = _specialised(rule)
                else:
                    disp = njit(ENTRY_SIGNATURE, **_KW)(_specialised(rule))
                    run = disp.overloads[disp.signatures[0]].entry_point
                _compiled[rule] = run
    return run
