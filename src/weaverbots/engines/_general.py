"""The trial loop for any size: more than 128 robots on the field (the event loop's masks hold 128).

It takes every transition through the step schema's pieces (:mod:`._steps`),
as :mod:`._events` does, and differs only in how it finds the robots due: each
robot's next transition step is known (``nxt``: entering a state at step
``t`` schedules its end; a robot released at ``r * release_interval`` makes
its first decision ``s_time - 1`` steps later), and each visited step scans
``nxt`` for the robots due at it, in index order. Steps in which no robot
makes a transition are skipped: in them nothing changes, no draw is made, and
the completion test gives the answer of the step before (false).

The return from B to S changes nothing any robot sees and draws nothing, so
it is no transition of its own: a robot in B is due at its next decision
(``b_time + s_time`` after it turned back or gave up) and decides as a
robot in S does, which spares a visited step, and a scan, per cycle.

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
from ._imperfect import (breakdowns, complete_any, decide as decide_imperfect, imperfections, no_look,
                          perfect, seen_snapshot, turn_leaf)
from ._sets import has
from ._steps import (BIG, STATUS_OK, STATUS_UNSUPPORTED, arrive, back_to_deciding, bad_target, best_objects,
                     complete, decide, drew, finish_trial, first_decisions, largest, has_memory, leave, memory_event,
                     memory_join, memory_others_join, memory_start, snapshot, start_trial)

# Robot state codes (S/F/W/B of Fig. 7; robots not yet released are S robots
# whose first decision is due at their release step + s_time - 1).
_OFF, _S, _F, _W, _B = 0, 1, 2, 3, 4


_I8 = types.int64[::1]
#: The loop's own work arrays (:func:`own_arrays`): st, nxt, tgt, due, pend, rel, and for the
#: imperfections each robot's breakdown step and the heading it came back from.
OWN = types.Tuple((_I8, _I8, _I8, _I8, _I8, _I8, _I8, types.float64[::1]))


@inline
def own_arrays(n, robots, release_interval, s_time, time_limit):
    """Each robot's state, next transition step and chosen object; the robots due in a step, those of
    them not deciding; the robots' first decisions (:data:`OWN`)."""
    return (np.empty(robots, np.int64), np.empty(robots, np.int64), np.empty(robots, np.int64),
            np.empty(robots, np.int64), np.empty(robots, np.int64),
            first_decisions(robots, release_interval, s_time, time_limit),
            np.empty(robots, np.int64), np.empty(robots, np.float64))


def specialise(key):
    """The loop for ``key = (rule code or -1, wide, digest)``; -1: the rule is the ``rule`` argument.

    ``wide`` says whether sets of objects take more than one word
    (:mod:`._sets`). It allocates nothing: its entry (:mod:`._compile`) hands
    it its work arrays.
    """
    WIDE = key[1]  # a plain constant of the closure: Numba drops the other form before typing
    IMPERFECT = key[3] != 0  # the point has imperfections (engines/_imperfect.py); else none of their code

    def run_general(rule, kernel, mkernel, rparams, base_units, shuffled, pseed, first, count,
                    robots, n0, capacity, s_time, f_time, w_time, b_time, time_limit,
                    alpha, ke_base, reset_wait, rvb_on_equal, out_time, out_at, out_unit, out_draws, err,
                    objects, mem_arrays, own, imp):
        """Run trials ``first .. first + count - 1`` of a point."""
        code = key[0] if key[0] >= 0 else rule
        mem = has_memory(code)
        wide = WIDE
        n = base_units.size
        units, occ, words, snap, values, wrap, rng = objects
        memory, wait, sensed, arrivals, scratch, no_values = mem_arrays
        st, nxt, tgt, due, pend, rel, fail, came = own
        geo = (wrap, heading_margin(n))
        umax = largest(base_units)
        bs = back_to_deciding(b_time, s_time, time_limit)
        if n < 1 or key[2] < 0:  # (key[2], the digest, keys the cache)
            return STATUS_UNSUPPORTED
        # the imperfections (docs/imperfections.md): all off on the ideal path
        if IMPERFECT:
            perceives, shared, rate_log, leaves, shuffle_at = imperfections(imp, time_limit)
        else:
            perceives, shared, rate_log, leaves, shuffle_at = perfect()
        seen = no_look(n)

        best = best_objects(units, umax, words, wide)  # (found anew in a trial only where the layout moves)
        for k in range(count):
            trial_start, s, best, lifted, joined, ties = start_trial(pseed, first + k, base_units, umax, units,
                                                              shuffled, shuffle_at < BIG, occ, words, wide, best)
            if mem:
                memory_start(code, memory, wait, sensed, arrivals, w_time, mkernel, rparams, scratch, no_values)
            for r in range(robots):
                st[r] = _S
                tgt[r] = -1
                nxt[r] = rel[r]
                fail[r] = BIG
                came[r] = -1.0
            if rate_log < 0.0:  # each robot's breakdown step, before step 0
                s = breakdowns(fail, rel, s_time, time_limit, rate_log, s)
            released = 0  # robots [0, released) are on the field
            n_lifted = 0
            dirty = True
            summary = (0, 0, 0.0, 0.0, -1.0, 0.0, 0.0)
            res_t = -1
            res_at = -1
            turn = shuffle_at  # the step of the reshuffle still to come (BIG: none)
            t = min(rel[0], turn)  # robot 0 decides first (release steps ascend)
            while t < time_limit:
                turned = t == turn
                if turned:  # the leaf is turned: the units move, the robots stay
                    s, best = turn_leaf(units, s, umax, words, wide)
                    dirty = True
                    turn = BIG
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
                    if (st[r] != _S and st[r] != _B) or fail[r] <= t:  # F, W, broken: the second pass
                        pend[npend] = r
                        npend += 1
                        continue
                    if dirty:
                        if not perceives:
                            summary, ties = snapshot(code, units, occ, lifted, n_lifted, ties, snap, rparams,
                                               alpha, ke_base, rvb_on_equal, wide)
                        elif shared:
                            seen = seen_snapshot(units, occ, lifted, wide, snap, imp, alpha, ke_base)
                        dirty = False
                    if perceives:
                        s, g = decide_imperfect(code, t, r, s, units, occ, lifted, wide, snap, seen, values, came,
                                                memory, rng, kernel, mkernel, rparams, alpha, ke_base, rvb_on_equal,
                                                imp)
                    else:
                        s, g = decide(code, t, r, s, summary, lifted, ties, geo, units, occ, snap, values,
                                      memory, rng, kernel, mkernel, rparams, alpha, ke_base, rvb_on_equal, wide)
                    if code >= RULE_USER and (g < 0 or g >= n):
                        return bad_target(err, first + k, g)
                    tgt[r] = g
                    st[r] = _F
                    nxt[r] = t + f_time
                    newmin = min(newmin, nxt[r])

                # breakdowns, arrivals, give-ups, returns, in robot order
                any_joined = False
                for p in range(npend):
                    r = pend[p]
                    g = tgt[r]
                    if fail[r] <= t:  # broke down: stop (frozen; in W it holds g) or leave
                        if leaves:
                            if st[r] == _W:
                                lifted, n_lifted = leave(g, occ, lifted, n_lifted, wide)
                                dirty = True
                            st[r] = _OFF
                            tgt[r] = -1
                        nxt[r] = BIG
                    elif st[r] == _F:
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
                            if leaves:  # it leaves at its breakdown if that comes first
                                nxt[r] = min(nxt[r], fail[r])
                        else:  # full: turn back
                            st[r] = _B
                            nxt[r] = t + bs  # its next decision
                            if mem:
                                memory_event(code, EV_FULL, r, t, 0, memory, mkernel, rparams, scratch, no_values)
                    elif st[r] == _W:  # give up, sensing its object with itself still there
                        if mem:
                            memory_event(code, EV_GIVE_UP, r, t, occ[g], memory, mkernel, rparams, scratch,
                                         no_values)
                        lifted, n_lifted = leave(g, occ, lifted, n_lifted, wide)
                        dirty = True
                        st[r] = _B
                        nxt[r] = t + bs  # its next decision
                    newmin = min(newmin, nxt[r])

                if any_joined:
                    if reset_wait or mem:  # the waiters at an object joined now (broken ones hear nothing)
                        for r in range(released):
                            if st[r] == _W and has(joined, tgt[r], wide) and fail[r] > t:
                                if reset_wait:  # restarts its wait; newmin stays a lower bound
                                    nxt[r] = t + (wait[r] if mem else w_time)
                                    if leaves:
                                        nxt[r] = min(nxt[r], fail[r])
                                if mem:
                                    memory_others_join(code, r, tgt[r], t, occ, memory, sensed, arrivals,
                                                       mkernel, rparams, scratch, no_values)
                if turned:  # every best object is new: all are tested
                    res_t, res_at, joined = complete_any(t, best, occ, n0, words, wide)
                elif any_joined:
                    res_t, res_at, joined = complete(t, joined, best, occ, n0, words, wide)
                if res_t >= 0:
                    break

                # the next step in which some robot makes a transition (or the leaf turns)
                t = min(newmin, nxt[released] if released < robots else BIG, turn)

            if mem and scratch[0] != np.uint64(0):
                return drew(err, first + k)
            finish_trial(k, res_t, res_at, units, trial_start, s, out_time, out_at, out_unit, out_draws)
        return STATUS_OK

    return run_general


