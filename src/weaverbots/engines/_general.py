"""The trial loop for any size: more than 64 robots (the event loop's masks hold 64).

It takes every transition through the step schema's pieces (:mod:`._steps`),
as :mod:`._events` does, and differs only in how it finds the robots due: each
robot's next transition step is known (``nxt``: entering a state at step
``t`` schedules its end; a robot released at ``r * release_interval`` makes
its first decision ``s_time - 1`` steps later), and each visited step scans
``nxt`` for the robots due at it, in index order. Steps in which no robot
makes a transition are skipped: in them nothing changes, no draw is made, and
the completion test gives the answer of the step before (false).

Within a visited step the decisions (S -> F) are made first, in robot order,
so they all see the snapshot ``V_i = U_i N_i`` (eq. 2) of the step's start
and draw in the reference's order. The other transitions follow in robot
order, so an arrival's capacity check (and a rule's event) sees the arrivals
and give-ups of lower-indexed robots at once. Decisions neither change ``N``
nor depend on the current one, so splitting the step into these passes gives
the reference's outcome. Then ``reset_wait`` and ``others_join`` and the
completion test.

One compiled loop serves every rule here: the rule code is an argument, not
a constant (these points are rare, and each specialisation costs a compile).
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..rules.memory import EV_FULL, EV_GIVE_UP
from ._jit import inline
from ._rules import RULE_USER, heading_margin
from ._sets import has
from ._steps import (BIG, STATUS_OK, STATUS_UNSUPPORTED, arrive, bad_target, complete,
                     decide, drew, finish_trial, first_decisions, largest, has_memory, leave, memory_event,
                     memory_join, memory_others_join, memory_start, snapshot, start_trial)

# Robot state codes (S/F/W/B of Fig. 7; robots not yet released are S robots
# whose first decision is due at their release step + s_time - 1).
_S, _F, _W, _B = 1, 2, 3, 4


_I8 = types.int64[::1]
#: The loop's own work arrays (:func:`own_arrays`): st, nxt, tgt, due, pend, rel.
OWN = types.Tuple((_I8, _I8, _I8, _I8, _I8, _I8))


@inline
def own_arrays(n, robots, release_interval, s_time, time_limit):
    """Each robot's state, next transition step and chosen object; the robots due in a step, those of
    them not deciding; the robots' first decisions (:data:`OWN`)."""
    return (np.empty(robots, np.int64), np.empty(robots, np.int64), np.empty(robots, np.int64),
            np.empty(robots, np.int64), np.empty(robots, np.int64),
            first_decisions(robots, release_interval, s_time, time_limit))


def specialise(key):
    """The loop for ``key = (rule code or -1, wide, digest)``; -1: the rule is the ``rule`` argument.

    ``wide`` says whether sets of objects take more than one word
    (:mod:`._sets`). It allocates nothing: its entry (:mod:`._compile`) hands
    it its work arrays.
    """
    WIDE = key[1]  # a plain constant of the closure: Numba drops the other form before typing

    def run_general(rule, kernel, mkernel, rparams, base_units, shuffled, pseed, first, count,
                    robots, n0, capacity, s_time, f_time, w_time, b_time, time_limit,
                    alpha, ke_base, reset_wait, rvb_on_equal, out_time, out_at, out_unit, out_draws, err,
                    objects, mem_arrays, own):
        """Run trials ``first .. first + count - 1`` of a point."""
        code = key[0] if key[0] >= 0 else rule
        mem = has_memory(code)
        wide = WIDE
        n = base_units.size
        units, occ, words, snap, values, wrap, rng = objects
        memory, wait, sensed, arrivals, scratch, no_values = mem_arrays
        st, nxt, tgt, due, pend, rel = own
        geo = (wrap, heading_margin(n))
        umax = largest(base_units)
        if n < 1 or key[2] < 0:  # (key[2], the digest, keys the cache)
            return STATUS_UNSUPPORTED

        for k in range(count):
            trial_start, s, best, lifted, joined, ties = start_trial(pseed, first + k, base_units, umax, units,
                                                              shuffled, occ, words, wide)
            if mem:
                memory_start(code, memory, wait, sensed, arrivals, w_time, mkernel, rparams, scratch, no_values)
            for r in range(robots):
                st[r] = _S
                tgt[r] = -1
                nxt[r] = rel[r]
            released = 0  # robots [0, released) are on the field
            n_lifted = 0
            dirty = True
            summary = (0, 0, 0.0, 0.0, -1.0, 0.0, 0.0)
            res_t = -1
            res_at = -1
            t = rel[0]  # robot 0 decides first (release steps ascend)
            while t < time_limit:
                # the robots due at step t, in index order; the next step of the others
                nd = 0
                newmin = BIG
                for r in range(released):
                    if nxt[r] == t:
                        due[nd] = r
                        nd += 1
                    elif nxt[r] < newmin:
                        newmin = nxt[r]
                while released < robots and nxt[released] == t:  # released now: the highest indices
                    due[nd] = released
                    nd += 1
                    released += 1

                # decisions, on the snapshot of the step's start
                npend = 0
                for d in range(nd):
                    r = due[d]
                    if st[r] != _S:
                        pend[npend] = r
                        npend += 1
                        continue
                    if dirty:
                        summary, ties = snapshot(code, units, occ, lifted, n_lifted, ties, snap, rparams,
                                           alpha, ke_base, rvb_on_equal, wide)
                        dirty = False
                    s, g = decide(code, t, r, s, summary, lifted, ties, geo, units, occ, snap, values,
                                  memory, rng, kernel, mkernel, rparams, alpha, ke_base, rvb_on_equal, wide)
                    if code >= RULE_USER and (g < 0 or g >= n):
                        return bad_target(err, first + k, g)
                    tgt[r] = g
                    st[r] = _F
                    nxt[r] = t + f_time
                    newmin = min(newmin, nxt[r])

                # arrivals, give-ups, returns, in robot order
                any_joined = False
                for p in range(npend):
                    r = pend[p]
                    g = tgt[r]
                    if st[r] == _F:
                        ok, lifted, n_lifted, joined = arrive(g, capacity, occ, lifted, n_lifted, joined, wide)
                        if ok:
                            dirty = True
                            any_joined = True
                            st[r] = _W
                            nxt[r] = t + w_time
                            if mem:
                                memory_join(code, r, g, t, occ, memory, wait, sensed, arrivals, w_time,
                                            time_limit, mkernel, rparams, scratch, no_values)
                                nxt[r] = t + wait[r]
                        else:  # full: turn back
                            st[r] = _B
                            nxt[r] = t + b_time
                            if mem:
                                memory_event(code, EV_FULL, r, t, 0, memory, mkernel, rparams, scratch, no_values)
                    elif st[r] == _W:  # give up, sensing its object with itself still there
                        if mem:
                            memory_event(code, EV_GIVE_UP, r, t, occ[g], memory, mkernel, rparams, scratch,
                                         no_values)
                        lifted, n_lifted = leave(g, occ, lifted, n_lifted, wide)
                        dirty = True
                        st[r] = _B
                        nxt[r] = t + b_time
                    else:  # B: back at the centre
                        st[r] = _S
                        tgt[r] = -1
                        nxt[r] = t + s_time
                    newmin = min(newmin, nxt[r])

                if any_joined:
                    if reset_wait or mem:  # the waiters at an object joined now
                        for r in range(released):
                            if st[r] == _W and has(joined, tgt[r], wide):
                                if reset_wait:  # restarts its wait; newmin stays a lower bound
                                    nxt[r] = t + (wait[r] if mem else w_time)
                                if mem:
                                    memory_others_join(code, r, tgt[r], t, occ, memory, sensed, arrivals,
                                                       mkernel, rparams, scratch, no_values)
                    res_t, res_at, joined = complete(t, joined, best, occ, n0, words, wide)
                    if res_t >= 0:
                        break

                # the next step in which some robot makes a transition
                t = min(newmin, nxt[released] if released < robots else BIG)

            if mem and scratch[0] != np.uint64(0):
                return drew(err, first + k)
            finish_trial(k, res_t, res_at, units, trial_start, s, out_time, out_at, out_unit, out_draws)
        return STATUS_OK

    return run_general


