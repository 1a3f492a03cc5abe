"""Compiled kernels of the fast engine (Numba), the twin of :mod:`.reference`.

Everything the chunk kernel calls lives in this one file on purpose: Numba's
on-disk cache (``cache=True``) is invalidated by a change of the file that
holds the cached function, not by changes in other files it calls into.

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


# -- one chunk of trials ---------------------------------------------------------


def _run_chunk(rule, kernel, base_units, shuffled, pseed, first, count,
               robots, n0, capacity, s_time, f_time, w_time, b_time,
               release_interval, time_limit, alpha, ke_base, reset_wait,
               rvb_on_equal, out_time, out_at, out_unit, err):
    """Run trials ``first .. first + count - 1`` of a point (MODEL.md sections 2-5).

    The step schema of Fig. 8 with event jumping. Every robot's next transition
    step is known (``nxt``: entering a state at step ``t`` schedules its end at
    ``t + duration``; a robot released at ``r * release_interval`` makes its
    first decision ``s_time - 1`` steps later). Steps in which no robot makes a
    transition are skipped: in them nothing changes, no draw is made, and the
    completion test gives the answer of the step before (false). The queue of
    next transitions is a timing wheel of bit masks for up to 64 robots, a scan
    of ``nxt`` per event step for more.

    Within a step with transitions, the due robots are taken in index order.
    The decisions (S -> F) are made in a first pass, so they all see the
    snapshot ``V_i = U_i N_i`` (eq. 2) of the step's start, and they draw from
    the stream in robot order, as in the reference. The other transitions are
    applied in a second pass, in robot order, so an arrival's capacity check
    sees the arrivals and give-ups of lower-indexed robots at once. Decisions
    neither change ``N`` nor depend on the current one, so splitting the step
    into these passes gives the reference's outcome. Then ``reset_wait`` and
    the completion test, which can only newly hold at an object joined in this
    step (``N_i`` grows only by arrivals).

    The built-in rules decide on a summary of the snapshot: the lifted objects
    (kept sorted as ``N`` changes), ``Vmax``, ``Vmin`` and the objects at
    ``Vmax``, recomputed at the first decision after ``N`` changed, and ``Ke``
    at the first ``rvb`` exploration on it. ``rvb`` follows eqs. 3-5:
    ``Rv = Vmax / Vmin``, ``Ke = KeBase / Rv**alpha``, ``theta_e = Ke (2u - 1)``,
    target ``floor(b + theta_e N / 360 + 1/2) mod N``, in the reference's
    floating-point operations and order.

    Parameters
    ----------
    rule : int
        A ``RULE_*`` code; ``RULE_USER`` calls ``kernel``.
    kernel : first-class function
        ``kernel(values, state, alpha, ke_base, rvb_on_equal) -> int64``.
    base_units : float64[:]
        State units as laid out (``leaf``/``given``), or in scenario order
        when ``shuffled``.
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
    err : int64[2]
        On a bad user-rule target: ``(trial, target)``.

    Returns
    -------
    int
        ``STATUS_OK`` or ``STATUS_BAD_TARGET``.
    """
    n = base_units.size
    big = np.iinfo(np.int64).max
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
    nf = np.float64(n)

    # Event queue. Up to 64 robots: a timing wheel, one bit per robot in the
    # slot of its next transition step (modulo a power of two longer than any
    # state), so finding the next event step and its robots in index order costs
    # a few word operations. More robots: a scan of ``nxt`` per event step.
    longest = max(max(s_time, f_time), max(w_time, b_time))
    size = 1
    while size <= longest:
        size *= 2
    use_wheel = robots <= 64 and size <= 65536
    wheel = np.zeros(size if use_wheel else 1, np.uint64)
    mask = size - 1
    one = np.uint64(1)
    zero = np.uint64(0)

    for k in range(count):
        rng[0] = trial_key(pseed, first + k)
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
        for r in range(robots):
            st[r] = _S
            tgt[r] = -1
            if release_interval > 0 and r > (time_limit - 1) // release_interval:
                nxt[r] = big  # released after the time limit (and no overflow)
            else:
                nxt[r] = r * release_interval + s_time - 1  # first decision
        released = 0  # robots [0, released) are on the field (and in the queue)
        # summary of the snapshot (recomputed when dirty)
        dirty = True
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
            nd = 0
            newmin = big
            if use_wheel:
                m = wheel[t & mask]
                wheel[t & mask] = zero
                while m != zero:
                    due[nd] = trailing_zeros(m)
                    nd += 1
                    m &= m - one
            else:
                for r in range(released):
                    x = nxt[r]
                    if x == t:
                        due[nd] = r
                        nd += 1
                    elif x < newmin:
                        newmin = x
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
                if rule == RULE_USER:
                    for i in range(n):
                        values[i] = units[i] * occ[i]
                    g = kernel(values, rng, alpha, ke_base, rvb_on_equal)
                    if g < 0 or g >= n:
                        err[0] = first + k
                        err[1] = g
                        return STATUS_BAD_TARGET
                elif rule == RULE_RANDOM:
                    g = below(rng, n)
                else:
                    if dirty:
                        n_ties = 0
                        vmax = -1.0
                        vmin = np.inf
                        for a in range(n_lifted):  # ascending, so ties are too
                            i = lifted[a]
                            v = units[i] * occ[i]   # eq. 2
                            if v > vmax:
                                vmax = v
                                ties[0] = i
                                n_ties = 1
                            elif v == vmax:
                                ties[n_ties] = i
                                n_ties += 1
                            if v < vmin:
                                vmin = v
                        dirty = False
                        ke = -1.0  # eq. 4 not yet evaluated for this snapshot
                    if rule == RULE_LOCAL:
                        if n_lifted > 0:
                            g = ties[below(rng, n_ties)]
                        else:
                            g = below(rng, n)
                    elif (n_lifted >= 2 and vmax > vmin) or (
                            rule == RULE_RVB and rvb_on_equal and n_lifted >= 2):
                        b = ties[below(rng, n_ties)]
                        if rule == RULE_EXPLORING:
                            g = b
                        else:
                            if ke < 0.0:
                                rv = vmax / vmin                  # eq. 3
                                # eq. 4; pow(rv, 1) is rv exactly, so skip the call
                                ke = ke_base / (rv if alpha == 1.0 else rv**alpha)
                            theta = ke * (2.0 * next_double(rng) - 1.0)  # eq. 5
                            g = math.floor(b + theta * nf / 360.0 + 0.5)
                            # Python's g % n; |theta| <= 180 keeps g in [-n, 2n)
                            if g < 0:
                                g += n
                            elif g >= n:
                                g -= n
                            if g < 0 or g >= n:  # cannot happen; kept exact anyway
                                g = g % n
                    elif n_lifted == n:  # random unlifted, none unlifted
                        g = below(rng, n)
                    else:
                        # the j-th unlifted object: step over the lifted ones
                        g = below(rng, n - n_lifted)
                        for a in range(n_lifted):
                            if lifted[a] > g:
                                break
                            g += 1
                tgt[r] = g
                st[r] = _F
                x = t + f_time
                nxt[r] = x
                if use_wheel:
                    wheel[x & mask] |= one << np.uint64(r)
                elif x < newmin:
                    newmin = x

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
                        if occ[g] == 1:  # newly lifted: insert, keeping order
                            a = n_lifted
                            while a > 0 and lifted[a - 1] > g:
                                lifted[a] = lifted[a - 1]
                                a -= 1
                            lifted[a] = g
                            n_lifted += 1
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
                    if occ[g] == 0:  # no longer lifted: remove, keeping order
                        a = 0
                        while lifted[a] != g:
                            a += 1
                        n_lifted -= 1
                        while a < n_lifted:
                            lifted[a] = lifted[a + 1]
                            a += 1
                    st[r] = _B
                    x = t + b_time
                else:  # B: back at the centre
                    st[r] = _S
                    tgt[r] = -1
                    x = t + s_time
                nxt[r] = x
                if use_wheel:
                    wheel[x & mask] |= one << np.uint64(r)
                elif x < newmin:
                    newmin = x

            if narr > 0:
                if reset_wait:
                    # scan: newmin stays a lower bound, these give-ups only move later
                    x = t + w_time
                    for r in range(released):
                        if st[r] == _W and joined[tgt[r]] == t and nxt[r] != x:
                            if use_wheel:
                                wheel[nxt[r] & mask] &= ~(one << np.uint64(r))
                                wheel[x & mask] |= one << np.uint64(r)
                            nxt[r] = x
                # completion can only be reached at an object joined in this step
                done = -1
                for a in range(narr):
                    g = jl[a]
                    if units[g] == umax and occ[g] >= n0 and (done < 0 or g < done):
                        done = g
                if done >= 0:
                    result_t = t + 1
                    result_at = done
                    break

            # the next step in which some robot makes a transition
            release = nxt[released] if released < robots else big
            if use_wheel:
                stop = min(time_limit, release)
                t += 1
                while t < stop and wheel[t & mask] == zero:
                    t += 1
            else:
                t = min(newmin, release)

        if use_wheel:  # leave the wheel empty for the next trial
            for r in range(released):
                wheel[nxt[r] & mask] = zero
        out_time[k] = result_t
        out_at[k] = result_at
        out_unit[k] = units[result_at] if result_at >= 0 else np.nan
    return STATUS_OK


#: Signature of a user rule's kernel.
KERNEL_SIGNATURE = types.int64(
    types.float64[::1], types.uint64[::1], types.float64, types.float64, types.boolean
)

_CHUNK_SIGNATURE = types.int64(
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
    therefore have exactly the types of ``_CHUNK_SIGNATURE``. ``placeholder``
    is :func:`no_user_rule` as a C callback, the cheapest value to pass for
    ``kernel`` when a built-in rule runs.
    """
    if not _compiled and _numba_config.DISABLE_JIT:
        _compiled["run"], _compiled["placeholder"] = _run_chunk, no_user_rule
    if not _compiled:
        with _lock:
            if not _compiled:
                from numba import cfunc

                disp = njit(_CHUNK_SIGNATURE, **_KW)(_run_chunk)
                placeholder = cfunc(KERNEL_SIGNATURE, nopython=True, cache=True)(no_user_rule)
                _compiled["run"] = disp.overloads[disp.signatures[0]].entry_point
                _compiled["placeholder"] = placeholder
    return _compiled["run"], _compiled["placeholder"]
