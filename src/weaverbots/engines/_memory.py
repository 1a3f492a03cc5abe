"""The compiled kernel for rules with memory (Numba), the twin of :mod:`.reference`.

Rules with memory (:mod:`weaverbots.rules.memory`) run here, not in the
general kernel of :mod:`._kernels`: their events and per-robot waits would
add branches to the paper's rules' hot path, whose speed is measured. This
kernel keeps the same step schema, so the twin tests hold it to the
reference engine: event jumping over the steps in which no robot makes a
transition, the due robots of a step found by a scan of ``nxt`` in index
order (a wait that depends on the robot breaks the fixed-duration queues of
the general kernel), decisions first on the snapshot of the step's start,
then the other transitions in robot order, then ``reset_wait``, the
``others_join`` events and the completion test.

Up to 64 robots and 64 objects, :func:`_run_memory_events` runs the same
schema event by event, with the machinery of :mod:`._events`: first-in-first-out
queues for the decisions and arrivals, whose durations stay fixed, and a
binary heap for the give-ups, whose waits the rule sets (issue 15).
:func:`run_trials` picks it (:data:`EVENTS`, :func:`supports`).

A memory kernel is one function for all of a robot's events
(:data:`MEMORY_KERNEL_SIGNATURE`); :func:`adaptive_kernel` is the built-in
rules' (:mod:`weaverbots.rules.adaptive`), drawing exactly as their Python.

The random stream's helpers come from :mod:`._kernels`. Numba's disk cache
would not notice a change of them, but they are frozen (changing a draw
would change every stored outcome, MODEL.md section 10).
"""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit, types
from numba.cpython.unsafe.numbers import trailing_zeros  # cttz; Numba is pinned

from ..rules.adaptive import K, K_MAX, K_MIN, FAILS, STANDOUT, COMPANY, LAST_KE
from ..rules.memory import EV_CHOOSE, EV_FULL, EV_GIVE_UP, EV_JOIN, EV_OTHERS_JOIN, EV_START
from ._kernels import _numba_config, below, next_double, trial_key

if _numba_config.DISABLE_JIT:  # kernels run as Python (coverage): a Python twin of cttz
    def trailing_zeros(m):  # noqa: F811
        m = int(m)
        return (m & -m).bit_length() - 1

_KW = dict(nogil=True, cache=True, error_model="numpy")
_S, _F, _W, _B = 1, 2, 3, 4
_BIG = np.iinfo(np.int64).max

#: Status codes of :func:`_run_memory_chunk`.
STATUS_OK, STATUS_BAD_TARGET, STATUS_DREW, STATUS_UNSUPPORTED = 0, 1, 2, 3
_RING = 128  # entries per first-in-first-out queue (more than 64 robots can ever fill)

_GOLDEN_INV = np.uint64(pow(0x9E3779B97F4A7C15, -1, 1 << 64))

#: ``kernel(event, t, memory, values, target, occupancy, state, rule_params) -> int64``.
MEMORY_KERNEL_SIGNATURE = types.int64(
    types.int64, types.int64, types.float64[::1], types.float64[::1], types.int64, types.int64,
    types.uint64[::1], types.float64[::1],
)


# -- the built-in adaptive rules, draw for draw as rules/adaptive.py ----------------


def _adaptive(event, t, memory, values, target, occupancy, state, rp):
    """The adaptive rules' events (:class:`weaverbots.rules.adaptive.Adaptive`).

    ``rp``: the flags ``rvb, selftune, failures, wait``, then the parameters
    of :data:`weaverbots.rules.adaptive.FIELDS`.
    """
    rvb, selftune, failures, wait = rp[0] != 0.0, rp[1] != 0.0, rp[2] != 0.0, rp[3] != 0.0
    alpha, ke_base, rvb_on_equal, w_time, time_limit = rp[4], rp[5], rp[6] != 0.0, rp[7], rp[8]
    tune_step, fail_growth, wait_base, wait_gamma = rp[9], rp[10], rp[11], rp[12]
    if event == EV_START:
        memory[K] = 1.0
        memory[LAST_KE] = -1.0
        return np.int64(0)
    if event == EV_CHOOSE:
        n = values.size
        # the snapshot's lifted objects: count, Vmax (and its ties), Vmin
        n_lifted = 0
        vmax = 0.0
        vmin = np.inf
        for i in range(n):
            v = values[i]
            if v > 0.0:
                n_lifted += 1
                if v > vmax:
                    vmax = v
                if v < vmin:
                    vmin = v
        better = n_lifted >= 2 and vmax > vmin
        if better or (rvb and rvb_on_equal and n_lifted >= 2):
            n_ties = 0
            for i in range(n):
                if values[i] == vmax:
                    n_ties += 1
            j = below(state, n_ties)  # best_object: the j-th object at Vmax
            b = 0
            for i in range(n):
                if values[i] == vmax:
                    if j == 0:
                        b = i
                        break
                    j -= 1
            if rvb:
                rv = vmax / vmin
                ke = ke_base / rv**alpha  # eq. 4
                x = 1.0
                if selftune:
                    x *= memory[K]
                if failures:
                    x *= 1.0 + fail_growth * memory[FAILS]
                ke = min(180.0, ke * x)
                theta = ke * (2.0 * next_double(state) - 1.0)  # eq. 5
                g = np.int64(math.floor(b + theta * np.float64(n) / 360.0 + 0.5)) % n
                memory[LAST_KE] = ke
            else:
                g = np.int64(b)
        else:
            if n_lifted == n:
                g = below(state, n)
            else:  # random unlifted: the j-th object at value 0
                j = below(state, n - n_lifted)
                g = np.int64(0)
                for i in range(n):
                    if values[i] == 0.0:
                        if j == 0:
                            g = np.int64(i)
                            break
                        j -= 1
            if rvb:
                memory[LAST_KE] = -1.0
        memory[STANDOUT] = values[g] / vmin if values[g] > 0.0 else 1.0
        return g
    if event == EV_JOIN:
        memory[COMPANY] = 1.0 if occupancy > 1 else 0.0
        if occupancy > 1:
            memory[FAILS] = 0.0
        if not wait:
            return np.int64(0)  # w_time
        x = w_time * wait_base * memory[STANDOUT] ** wait_gamma
        if x >= time_limit + 1.0:
            return np.int64(time_limit + 1.0)
        return max(np.int64(1), np.int64(math.floor(x + 0.5)))
    if event == EV_OTHERS_JOIN:
        if memory[COMPANY] == 0.0 and selftune:
            memory[K] = max(K_MIN, memory[K] / (1.0 + tune_step))
        memory[COMPANY] = 1.0
        memory[FAILS] = 0.0
        return np.int64(0)
    if event == EV_GIVE_UP:
        if occupancy == 1 and memory[COMPANY] == 0.0:
            memory[FAILS] += 1.0
            if selftune:
                memory[K] = min(K_MAX, memory[K] * (1.0 + tune_step))
    return np.int64(0)


# -- one chunk of trials --------------------------------------------------------------


def _run_memory_chunk(kernel, rparams, msize, base_units, shuffled, pseed, first, count,
                      robots, n0, capacity, s_time, f_time, w_time, b_time,
                      release_interval, time_limit, reset_wait,
                      out_time, out_at, out_unit, out_draws, err):
    """Run trials ``first .. first + count - 1`` of a point with a memory rule.

    Arguments as :func:`weaverbots.engines._kernels._run_chunk`'s, with
    ``kernel`` the memory kernel, ``rparams`` its parameters and ``msize``
    the numbers kept per robot. Returns a ``STATUS_*`` code; on an error,
    ``err`` holds ``(trial, value)``.
    """
    n = base_units.size
    units = base_units.copy()
    umax = base_units.max()
    occ = np.zeros(n, np.int64)           # N_i
    joined = np.empty(n, np.int64)        # last step object i was joined
    arrivals = np.empty(n, np.int64)      # joins into W at object i, this trial
    values = np.empty(n, np.float64)      # the snapshot V_i of the step
    st = np.empty(robots, np.int64)
    nxt = np.empty(robots, np.int64)
    tgt = np.empty(robots, np.int64)
    wait = np.empty(robots, np.int64)     # the robot's current wait
    sensed = np.empty(robots, np.int64)   # arrivals at its object it has sensed
    due = np.empty(robots, np.int64)
    jl = np.empty(robots, np.int64)
    memory = np.zeros((robots, max(msize, 1)), np.float64)
    rng = np.empty(1, np.uint64)
    scratch = np.zeros(1, np.uint64)      # the stream handed to events that may not draw
    no_values = np.empty(0, np.float64)   # what the events other than choose see, as in the reference
    count_draws = out_draws.size > 0
    last = robots - 1 if release_interval == 0 else min(robots - 1, (time_limit - 1) // release_interval)

    for k in range(count):
        key = trial_key(pseed, first + k)
        rng[0] = key
        if shuffled:
            for i in range(n):
                units[i] = base_units[i]
            for i in range(n - 1, 0, -1):
                j = below(rng, i + 1)
                tmp = units[i]
                units[i] = units[j]
                units[j] = tmp
        for i in range(n):
            occ[i] = 0
            joined[i] = -1
            arrivals[i] = 0
        for r in range(robots):
            st[r] = _S
            tgt[r] = -1
            wait[r] = w_time
            sensed[r] = 0
            nxt[r] = r * release_interval + s_time - 1 if r <= last else _BIG
            for j in range(memory.shape[1]):
                memory[r, j] = 0.0
            kernel(EV_START, 0, memory[r], no_values, -1, 0, scratch, rparams)

        result_t = -1
        result_at = -1
        t = nxt[0]
        while t < time_limit:
            nd = 0
            for r in range(robots):
                if nxt[r] == t:
                    due[nd] = r
                    nd += 1
            # pass 1: decisions, on the snapshot of the step's start
            snap = False
            for d in range(nd):
                r = due[d]
                if st[r] != _S:
                    continue
                if not snap:
                    for i in range(n):
                        values[i] = units[i] * occ[i]  # eq. 2
                    snap = True
                g = kernel(EV_CHOOSE, t, memory[r], values, -1, 0, rng, rparams)
                if g < 0 or g >= n:
                    err[0] = first + k
                    err[1] = g
                    return STATUS_BAD_TARGET
                tgt[r] = g
                st[r] = _F
                nxt[r] = t + f_time
            # pass 2: arrivals, give-ups, returns, in robot order
            narr = 0
            for d in range(nd):
                r = due[d]
                s = st[r]
                if s == _F and nxt[r] == t:
                    g = tgt[r]
                    if capacity > 0 and occ[g] >= capacity:
                        st[r] = _B  # full: turn back
                        nxt[r] = t + b_time
                        kernel(EV_FULL, t, memory[r], no_values, -1, 0, scratch, rparams)
                    else:
                        occ[g] += 1
                        arrivals[g] += 1
                        sensed[r] = arrivals[g]
                        st[r] = _W
                        if joined[g] != t:
                            joined[g] = t
                            jl[narr] = g
                            narr += 1
                        w = kernel(EV_JOIN, t, memory[r], no_values, -1, occ[g], scratch, rparams)
                        if w <= 0:
                            w = w_time
                        wait[r] = min(w, time_limit + 1)  # past the limit: the same, and no overflow
                        nxt[r] = t + wait[r]
                elif s == _W:  # give up, sensing its object with itself still there
                    g = tgt[r]
                    kernel(EV_GIVE_UP, t, memory[r], no_values, -1, occ[g], scratch, rparams)
                    occ[g] -= 1
                    st[r] = _B
                    nxt[r] = t + b_time
                elif s == _B:  # back at the centre
                    st[r] = _S
                    tgt[r] = -1
                    nxt[r] = t + s_time
            if narr > 0:
                for r in range(robots):
                    if st[r] == _W and joined[tgt[r]] == t:
                        if reset_wait:
                            nxt[r] = t + wait[r]
                        if arrivals[tgt[r]] > sensed[r]:
                            sensed[r] = arrivals[tgt[r]]
                            kernel(EV_OTHERS_JOIN, t, memory[r], no_values, -1, occ[tgt[r]],
                                   scratch, rparams)
                done = -1
                for a in range(narr):
                    g = jl[a]
                    if units[g] == umax and occ[g] >= n0 and (done < 0 or g < done):
                        done = g
                if done >= 0:
                    result_t = t + 1
                    result_at = done
                    break
            t = _BIG
            for r in range(robots):
                if nxt[r] < t:
                    t = nxt[r]

        if scratch[0] != np.uint64(0):
            err[0] = first + k
            err[1] = 0
            return STATUS_DREW
        out_time[k] = result_t
        out_at[k] = result_at
        out_unit[k] = units[result_at] if result_at >= 0 else np.nan
        if count_draws:
            out_draws[k] = (rng[0] - key) * _GOLDEN_INV
    return STATUS_OK


# -- the event-driven path: up to 64 robots and 64 objects (issue 15) -----------------


@njit(**_KW)
def _before(gs, a, b):
    """Whether robot ``a``'s give-up comes before ``b``'s: by step, ties by robot index."""
    return gs[a] < gs[b] or (gs[a] == gs[b] and a < b)


@njit(**_KW)
def _sift_up(hp, pos, gs, i):
    """Move heap entry ``i`` up to its place (its key fell or it is new)."""
    r = hp[i]
    while i > 0:
        p = (i - 1) >> 1
        if not _before(gs, r, hp[p]):
            break
        hp[i] = hp[p]
        pos[hp[i]] = i
        i = p
    hp[i] = r
    pos[r] = i


@njit(**_KW)
def _sift_down(hp, pos, gs, hn, i):
    """Move heap entry ``i`` down to its place (its key grew, or it replaced the root)."""
    r = hp[i]
    while True:
        c = 2 * i + 1
        if c >= hn:
            break
        if c + 1 < hn and _before(gs, hp[c + 1], hp[c]):
            c += 1
        if not _before(gs, hp[c], r):
            break
        hp[i] = hp[c]
        pos[hp[i]] = i
        i = c
    hp[i] = r
    pos[r] = i


def _run_memory_events(kernel, rparams, msize, base_units, shuffled, pseed, first, count,
                       robots, n0, capacity, s_time, f_time, w_time, b_time,
                       release_interval, time_limit, reset_wait,
                       out_time, out_at, out_unit, out_draws, err):
    """:func:`_run_memory_chunk`, event by event, for at most 64 robots and 64 objects.

    The machinery of :mod:`._events` (whose module docstring explains it):
    first-in-first-out queues of ``(step, robot bit mask)`` for decisions
    (``b_time + s_time`` after a give-up or a turn-back, and the robots'
    first decisions) and arrivals (``f_time`` after a decision), whose
    durations are fixed; lazy decisions, each on its own step's snapshot, in
    the reference's draw order. The give-ups are the exception: a rule with
    memory sets each robot's wait at its join, so a robot that joins later
    may give up earlier, and they go into a binary heap of the waiting robots
    keyed by ``(step, robot)``; ``reset_wait`` raises a waiter's key in place.
    The memory events are called as in the reference: ``choose`` at the
    decision's own step, ``full``/``join``/``give_up`` in robot index order
    within a step, then ``reset_wait``, then ``others_join`` in robot order,
    then the completion test; the events other than ``choose`` get, as there,
    no values and target ``-1``. Beyond 64 robots or objects it returns
    ``STATUS_UNSUPPORTED`` without running.
    """
    n = base_units.size
    if robots > 64 or n > 64 or n < 1:
        return STATUS_UNSUPPORTED
    zero = np.uint64(0)
    one = np.uint64(1)
    ring = _RING - 1
    units = base_units.copy()
    umax = base_units.max()
    occ = np.zeros(n, np.int64)           # N_i
    arrivals = np.zeros(n, np.int64)      # joins into W at object i, this trial
    waiting = np.zeros(n, np.uint64)      # robots in W at object i
    snap = np.empty(n, np.float64)        # the snapshot V_i of the decisions' steps
    values = np.empty(n, np.float64)      # its copy handed to a decision (a rule may write it)
    no_values = np.empty(0, np.float64)   # what the other events see, as in the reference
    tgt = np.zeros(robots, np.int64)
    wait = np.empty(robots, np.int64)     # the wait its rule set at its join
    sensed = np.zeros(robots, np.int64)   # arrivals at its object it has sensed
    gs = np.zeros(robots, np.int64)       # its give-up step, while it waits
    hp = np.zeros(robots, np.int64)       # heap of the waiting robots by (gs, robot)
    pos = np.zeros(robots, np.int64)      # each waiting robot's place in hp
    d_t = np.empty(_RING, np.int64)       # decision queue: steps, robots
    d_m = np.empty(_RING, np.uint64)
    a_t = np.empty(_RING, np.int64)       # arrival queue
    a_m = np.empty(_RING, np.uint64)
    memory = np.zeros((robots, max(msize, 1)), np.float64)
    rng = np.empty(1, np.uint64)
    scratch = np.zeros(1, np.uint64)      # the stream handed to events that may not draw
    count_draws = out_draws.size > 0
    last = robots - 1 if release_interval == 0 else min(robots - 1, (time_limit - 1) // release_interval)
    rel = np.empty(robots + 1, np.int64)  # first decision of each robot
    for r in range(robots):
        rel[r] = r * release_interval + s_time - 1 if r <= last else _BIG
    rel[robots] = _BIG
    bs = b_time + s_time                  # back in S and scanning (each at most limit + 1)
    capped = capacity > 0
    best = zero

    for k in range(count):
        key = trial_key(pseed, first + k)
        rng[0] = key
        for i in range(n):
            units[i] = base_units[i]
        if shuffled:
            for i in range(n - 1, 0, -1):
                j = below(rng, i + 1)
                tmp = units[i]
                units[i] = units[j]
                units[j] = tmp
        best = zero
        for i in range(n):
            occ[i] = 0
            arrivals[i] = 0
            waiting[i] = zero
            if units[i] == umax:
                best |= one << np.uint64(i)
        for r in range(robots):
            wait[r] = w_time
            sensed[r] = 0
            for j in range(memory.shape[1]):
                memory[r, j] = 0.0
            kernel(EV_START, 0, memory[r], no_values, -1, 0, scratch, rparams)
        dirty = True
        hn = 0
        dh = dt = ah = at = 0
        nrel = 0
        result_t = -1
        result_at = -1

        while True:
            # t: the next step that changes N (an arrival or a give-up)
            t = a_t[ah & ring] if ah != at else _BIG
            if hn > 0 and gs[hp[0]] < t:
                t = gs[hp[0]]
            # lazy decisions up to t, in step order, robots in index order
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
                if dirty:
                    for i in range(n):
                        snap[i] = units[i] * occ[i]  # eq. 2
                    dirty = False
                while m != zero:
                    r = np.int64(trailing_zeros(m))
                    m &= m - one
                    for i in range(n):
                        values[i] = snap[i]
                    g = kernel(EV_CHOOSE, dstep, memory[r], values, -1, 0, rng, rparams)
                    if g < 0 or g >= n:
                        err[0] = first + k
                        err[1] = g
                        return STATUS_BAD_TARGET
                    tgt[r] = g
            if t >= time_limit:
                break

            # the step's arrivals and give-ups, in robot index order
            am = zero
            if ah != at and a_t[ah & ring] == t:
                am = a_m[ah & ring]
                ah += 1
            gm = zero
            while hn > 0 and gs[hp[0]] == t:
                gm |= one << np.uint64(hp[0])
                hn -= 1
                if hn > 0:
                    hp[0] = hp[hn]
                    _sift_down(hp, pos, gs, hn, 0)
            back = zero
            joined_o = zero
            x = am | gm
            while x != zero:
                r = np.int64(trailing_zeros(x))
                x &= x - one
                bit = one << np.uint64(r)
                g = tgt[r]
                if gm & bit != zero:  # give up, sensing its object with itself still there
                    kernel(EV_GIVE_UP, t, memory[r], no_values, -1, occ[g], scratch, rparams)
                    occ[g] -= 1
                    waiting[g] &= ~bit
                    back |= bit
                elif capped and occ[g] >= capacity:  # full: turn back
                    kernel(EV_FULL, t, memory[r], no_values, -1, 0, scratch, rparams)
                    back |= bit
                else:
                    occ[g] += 1
                    arrivals[g] += 1
                    sensed[r] = arrivals[g]
                    waiting[g] |= bit
                    joined_o |= one << np.uint64(g)
                    w = kernel(EV_JOIN, t, memory[r], no_values, -1, occ[g], scratch, rparams)
                    if w <= 0:
                        w = w_time
                    wait[r] = min(w, time_limit + 1)  # past the limit: the same, and no overflow
                    gs[r] = t + wait[r]
                    hp[hn] = r
                    hn += 1
                    _sift_up(hp, pos, gs, hn - 1)
            if gm != zero or joined_o != zero:
                dirty = True  # N changed
            if back != zero:
                d_t[dt & ring] = t + bs
                d_m[dt & ring] = back
                dt += 1
            if joined_o != zero:
                wj = zero  # the robots waiting at an object joined in this step
                x = joined_o
                while x != zero:
                    wj |= waiting[np.int64(trailing_zeros(x))]
                    x &= x - one
                x = wj
                while x != zero:
                    r = np.int64(trailing_zeros(x))
                    x &= x - one
                    g = tgt[r]
                    if reset_wait and gs[r] != t + wait[r]:  # restarts its wait: a later key
                        gs[r] = t + wait[r]
                        _sift_down(hp, pos, gs, hn, pos[r])
                    if arrivals[g] > sensed[r]:
                        sensed[r] = arrivals[g]
                        kernel(EV_OTHERS_JOIN, t, memory[r], no_values, -1, occ[g], scratch, rparams)
                x = joined_o & best  # completion: only newly possible at a best object joined now
                while x != zero:
                    g = np.int64(trailing_zeros(x))
                    x &= x - one
                    if occ[g] >= n0:
                        result_t = t + 1
                        result_at = g
                        break
                if result_t >= 0:
                    break

        if scratch[0] != np.uint64(0):
            err[0] = first + k
            err[1] = 0
            return STATUS_DREW
        out_time[k] = result_t
        out_at[k] = result_at
        out_unit[k] = units[result_at] if result_at >= 0 else np.nan
        if count_draws:
            out_draws[k] = (rng[0] - key) * _GOLDEN_INV
    return STATUS_OK


_CHUNK_SIGNATURE = types.int64(
    types.FunctionType(MEMORY_KERNEL_SIGNATURE),  # kernel
    types.float64[::1], types.int64,      # rparams, msize
    types.float64[::1], types.boolean,    # base_units, shuffled
    types.uint64, types.int64, types.int64,  # pseed, first, count
    types.int64, types.int64, types.int64,  # robots, n0, capacity
    types.int64, types.int64, types.int64, types.int64,  # s, f, w, b times
    types.int64, types.int64, types.boolean,  # release_interval, time_limit, reset_wait
    types.int64[::1], types.int64[::1], types.float64[::1], types.uint64[::1], types.int64[::1],
)

_lock = threading.Lock()
_compiled: dict = {}


def adaptive_kernel():
    """The compiled :func:`_adaptive` (built on first call)."""
    _build()
    return _compiled["adaptive"]


#: Compiled kernels known by name to the rules (:data:`weaverbots.rules.adaptive.BUILTIN_KERNEL`).
BUILTIN_KERNELS = {"adaptive": adaptive_kernel}


def memory_chunk_kernel():
    """The compiled :func:`_run_memory_chunk`'s entry point (exact argument types, no dispatcher)."""
    _build()
    return _compiled["run"]


#: Whether points within :func:`supports` run the event-driven :func:`_run_memory_events`.
EVENTS = True


def supports(robots: int, n_objects: int) -> bool:
    """Whether :func:`memory_events_kernel` runs a point of this size."""
    return robots <= 64 and 1 <= n_objects <= 64


def memory_events_kernel():
    """The compiled :func:`_run_memory_events`'s entry point (exact argument types, no dispatcher)."""
    _build()
    return _compiled["events"]


def _build():
    # "run" is set last, so a thread that sees it sees everything
    if "run" in _compiled:
        return
    with _lock:
        if "run" in _compiled:
            return
        if _numba_config.DISABLE_JIT:  # kernels run as Python (coverage)
            _compiled["adaptive"], _compiled["events"] = _adaptive, _run_memory_events
            _compiled["run"] = _run_memory_chunk
            return
        _compiled["adaptive"] = njit(MEMORY_KERNEL_SIGNATURE, **_KW)(_adaptive)
        disp = njit(_CHUNK_SIGNATURE, **_KW)(_run_memory_events)
        _compiled["events"] = disp.overloads[disp.signatures[0]].entry_point
        disp = njit(_CHUNK_SIGNATURE, **_KW)(_run_memory_chunk)
        _compiled["run"] = disp.overloads[disp.signatures[0]].entry_point


def run_trials(params, rule, trials: int, seed: int, first: int, out_draws=None, *, point_seed=None):
    """Trials ``first .. first + trials - 1`` of a point whose rule has memory.

    ``rule`` is the point's :class:`~weaverbots.rules.memory.MemoryRule`;
    the caller (:func:`weaverbots.engines.fast.run_trials`) has checked the
    counts and passes the point's seed (``point_seed``, computed when None).
    Returns None when the rule has no compiled kernel.
    """
    from ..errors import RuleError
    from ..model import TrialBatch, base_units
    from ..rng import resolve_point_seed

    compiled = rule.compiled(params)
    if compiled is None:
        return None
    kernel, rparams = compiled
    if isinstance(kernel, str):  # a kernel the engines hold, by name
        kernel = BUILTIN_KERNELS[kernel]()
    if not _numba_config.DISABLE_JIT and MEMORY_KERNEL_SIGNATURE.args not in getattr(kernel, "signatures", ()):
        if not callable(getattr(kernel, "compile", None)):
            raise RuleError(f"rule {params.rule!r}: its memory kernel must be a numba @njit function, "
                            f"not {type(kernel).__name__}")
        try:
            kernel.compile(MEMORY_KERNEL_SIGNATURE.args)
        except Exception as exc:
            first_line = (str(exc).strip().splitlines() or [""])[0]
            raise RuleError(f"rule {params.rule!r}: its memory kernel does not compile as "
                            f"kernel(event: int64, t: int64, memory: float64[::1], values: float64[::1], "
                            f"target: int64, occupancy: int64, state: uint64[::1], rule_params: "
                            f"float64[::1]) -> int64: {type(exc).__name__}: {first_line}") from exc
    # up to 64 robots and objects: event by event; beyond, the scan of every robot
    run = memory_events_kernel() if EVENTS and supports(params.robots, params.n_objects) else memory_chunk_kernel()
    base = np.ascontiguousarray(base_units(params), dtype=np.float64)
    batch = TrialBatch.empty(trials, first)
    if out_draws is None:
        out_draws = np.empty(0, dtype=np.uint64)
    err = np.zeros(2, dtype=np.int64)
    limit = params.time_limit
    lasts = tuple(min(getattr(params, name), limit + 1) for name in ("s_time", "f_time", "w_time", "b_time"))
    status = run(
        kernel, np.ascontiguousarray(rparams, dtype=np.float64), int(rule.size), base,
        params.layout == "shuffled", np.uint64(resolve_point_seed(params, seed, point_seed)), first, trials,
        params.robots, min(params.n0, params.robots + 1), min(params.capacity, params.robots),
        *lasts, min(params.release_interval, limit), limit, bool(params.reset_wait),
        batch.time, batch.finished_at, batch.finished_unit, out_draws, err,
    )
    if status == STATUS_BAD_TARGET:
        raise RuleError(f"rule {params.rule!r} returned {int(err[1])} in trial {int(err[0])}; "
                        f"a rule must return an object index in 0..{params.n_objects - 1}")
    if status == STATUS_DREW:
        raise RuleError(f"rule {params.rule!r} drew from the stream outside its choose event "
                        f"in trial {int(err[0])}; only EV_CHOOSE may draw")
    if status != STATUS_OK:  # STATUS_UNSUPPORTED: supports() dispatches, so never
        raise RuntimeError(f"the memory kernel refused the point (status {status})")
    np.greater_equal(batch.time, 0, out=batch.success)
    return batch
