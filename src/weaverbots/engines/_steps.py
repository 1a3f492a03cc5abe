"""The step schema's pieces (Fig. 8, MODEL.md section 4), written once for every trial loop.

A trial loop (:mod:`._events`, event by event; :mod:`._general`, by a scan
of the robots' next steps) decides *when* each robot makes its transitions;
what a transition does is written here, once, and both loops call it:

* :func:`start_trial`: the trial's stream (:func:`._draws.trial_key`), the
  ``shuffled`` layout (:func:`lay_out`, before any other draw) and empty
  objects; :func:`first_decisions`, each robot's release;
* :func:`snapshot` and :func:`decide`: the end of S, the rule's choice on the
  snapshot of the step's start (the paper's rules and the built-in rules
  with memory through their compiled twins, :mod:`._rules` and
  :mod:`._adaptive`; a user's kernel through its function pointer);
* :func:`arrive` (the end of F: a join, or a turn-back at a full object) and
  :func:`leave` (the end of W), on the objects;
* for rules with memory (:func:`has_memory`), the robot's events where the
  reference has them: :func:`memory_start`, :func:`memory_join` (which sets
  the robot's wait), :func:`memory_event` (``full``, ``give_up``) and
  :func:`memory_others_join`;
* :func:`completed_at`, the completion test, and :func:`finish_trial`, the
  outcome and the draws made.

Every loop returns one of the ``STATUS_*`` codes below, with the same meaning
everywhere; :func:`bad_target` and :func:`drew` fill ``err`` for the caller's
message.
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..rules.memory import EV_CHOOSE, EV_JOIN, EV_OTHERS_JOIN, EV_START
from . import _adaptive
from ._draws import draws_made, pick, trial_key
from ._jit import inline
from ._rules import RULE_ADAPTIVE, RULE_MEMORY, RULE_RANDOM, RULE_RVB, RULE_USER, paper_rule, summarise
from ._sets import ONE, ZERO, add, empty, lowest, n_words, remove, word


#: What a trial loop returns: done; a rule returned no object index (``err``:
#: trial, value); a memory kernel drew outside ``choose`` (``err``: trial, 0);
#: a point beyond the loop's limits (the caller dispatches, so never).
STATUS_OK, STATUS_BAD_TARGET, STATUS_DREW, STATUS_UNSUPPORTED = range(4)

#: "Never": later than any step.
BIG = np.iinfo(np.int64).max


# -- the work arrays (allocated by a loop's entry, which then runs the loop) ----------

_F8, _I8, _U8 = types.float64[::1], types.int64[::1], types.uint64[::1]
#: :func:`object_arrays`: units, occ, the sets' words, snap, values, wrap, rng.
OBJECTS = types.Tuple((_F8, _I8, types.UniTuple(_U8, 4), _F8, _F8, _I8, _U8))
#: :func:`memory_arrays`: memory, wait, sensed, arrivals, scratch, no_values.
MEMORY = types.Tuple((types.float64[:, ::1], _I8, _I8, _I8, _U8, _F8))


@inline
def object_arrays(base_units):
    """The objects' work arrays (:data:`OBJECTS`).

    ``units`` as laid out in a trial; ``occ``, ``N_i``; the words of four
    sets of objects where they are wide (:mod:`._sets`): those at ``max U``,
    those with ``N_i > 0``, those joined in the current step and the
    summary's objects at ``Vmax`` (:mod:`._rules`);
    ``snap``, the snapshot for a kernel, and ``values``, its copy handed to
    one decision; ``wrap``, ``k mod N`` on ``[0, 3N)``; ``rng``, the stream
    as a kernel holds it.
    """
    n = base_units.size
    wrap = np.empty(3 * n, np.int64)
    for k in range(3 * n):
        wrap[k] = k % n
    nw = (n + 63) >> 6
    words = (np.zeros(nw, np.uint64), np.zeros(nw, np.uint64), np.zeros(nw, np.uint64), np.zeros(nw, np.uint64))
    return (base_units.copy(), np.zeros(n, np.int64), words, np.empty(n, np.float64), np.empty(n, np.float64),
            wrap, np.empty(1, np.uint64))


# -- a trial's start and end ------------------------------------------------------


@inline
def largest(units):
    """``max U``: the best objects' state unit."""
    umax = units[0]
    for i in range(1, units.size):
        if units[i] > umax:
            umax = units[i]
    return umax


@inline
def lay_out(units, base_units, s):
    """The ``shuffled`` layout: Fisher-Yates on ``base_units`` into ``units``; the new state.

    For ``i`` from ``N-1`` down to 1, ``j = below(i + 1)``, swap (:func:`weaverbots.model.lay_out`).
    """
    n = base_units.size
    for i in range(n):
        units[i] = base_units[i]
    for i in range(n - 1, 0, -1):
        s, j = pick(s, i + 1)
        tmp = units[i]
        units[i] = units[j]
        units[j] = tmp
    return s


@inline
def best_objects(units, umax, words, wide):
    """The objects at ``umax`` as ``units`` lays them out: a set (:mod:`._sets`, in ``words[0]`` where wide)."""
    best = empty(words[0], wide)
    for i in range(units.size):
        if units[i] == umax:
            best = add(best, i, wide)
    return best


@inline
def start_trial(pseed, trial, base_units, umax, units, shuffled, moved, occ, words, wide, best):
    """Trial ``trial``: ``(key, state, best, lifted, joined, ties)``; no robot at any object.

    ``key`` and ``state``: the stream's start and its state after the layout;
    the sets (:mod:`._sets`, ``words`` their arrays where wide): the objects at
    ``umax`` as laid out, and three empty ones, the lifted objects, those
    joined in the current step (the loops empty it after each step with a
    join) and the summary's ties. ``moved``: the trial before may have moved
    the objects (the leaf's reshuffle): they are put back first. ``best``:
    the objects at ``umax`` in the given layout (:func:`best_objects`, found
    once per call of a loop): sets of several words keep it where the layout
    does not change (1,000 objects ran 1.04-1.06x as fast, interleaved); a
    set of one word is found anew as the objects are emptied, as before
    (keeping it too made ``rvb-wait`` and ``local`` 0.9x as fast).
    """
    if moved:
        for i in range(units.size):
            units[i] = base_units[i]
    key = trial_key(pseed, trial)
    s = key
    if shuffled:
        s = lay_out(units, base_units, s)
    if wide and not (shuffled or moved):
        for i in range(occ.size):
            occ[i] = 0
    else:
        best = empty(words[0], wide)
        for i in range(occ.size):
            occ[i] = 0
            if units[i] == umax:
                best = add(best, i, wide)
    return key, s, best, empty(words[1], wide), empty(words[2], wide), empty(words[3], wide)


@inline
def back_to_deciding(b_time, s_time, time_limit):
    """Steps from a turn-back or a give-up to the robot's next decision: B for ``b_time``, then S
    for ``s_time`` (the return B -> S changes nothing anyone sees and draws nothing, so the loops
    give it no step of its own); shortened past the limit, where no decision comes, so that no
    step overflows."""
    return min(b_time, time_limit + 1 - s_time) + s_time


@inline
def first_decisions(robots, release_interval, s_time, time_limit):
    """Each robot's first decision (released at ``r * release_interval``, in S for ``s_time``).

    ``BIG`` for robots released at or after the time limit (no overflow), and
    one ``BIG`` more at the end, so that a loop over releases needs no bound check.
    """
    rel = np.empty(robots + 1, np.int64)
    for r in range(robots):
        if release_interval > 0 and r > (time_limit - 1) // release_interval:
            rel[r] = BIG
        else:
            rel[r] = r * release_interval + s_time - 1
    rel[robots] = BIG
    return rel


@inline
def completed_at(joined, best, occ, n0, wide):
    """The lowest best object joined in this step that holds ``n0`` robots; or -1.

    Completion can newly hold only at an object joined in this step (``N_i``
    grows only by arrivals).
    """
    for w in range(n_words(joined, wide)):
        x = word(joined, w, wide) & word(best, w, wide)
        while x != ZERO:
            g = (w << 6) + lowest(x)
            x &= x - ONE
            if occ[g] >= n0:
                return g
    return -1


@inline
def complete(t, joined, best, occ, n0, words, wide):
    """End of step ``t`` with a join: ``(time consumption, object, joined)``, -1 and -1 when not complete.

    The completion test (:func:`completed_at`); the set of objects joined in
    the step comes back empty for the next one.
    """
    done = completed_at(joined, best, occ, n0, wide)
    return (t + 1 if done >= 0 else -1), done, empty(words[2], wide)


@inline
def finish_trial(k, res_t, res_at, units, key, s, out_time, out_at, out_unit, out_draws):
    """Write trial ``k``'s outcome (-1 and NaN when it failed) and, when counted, its draws."""
    out_time[k] = res_t
    out_at[k] = res_at
    out_unit[k] = units[res_at] if res_at >= 0 else np.nan
    if out_draws.size > 0:
        out_draws[k] = draws_made(key, s)


@inline
def bad_target(err, trial, g):
    """A rule returned ``g``, no object index: ``STATUS_BAD_TARGET``."""
    err[0] = trial
    err[1] = g
    return STATUS_BAD_TARGET


@inline
def drew(err, trial):
    """A memory kernel drew outside ``choose``: ``STATUS_DREW``."""
    err[0] = trial
    err[1] = 0
    return STATUS_DREW


# -- the rule's choice (S -> F) ---------------------------------------------------------


@inline
def has_memory(code):
    """Whether rule ``code`` keeps memory and hears its robot's events."""
    return code >= RULE_ADAPTIVE


@inline
def snapshot(code, units, occ, lifted, n_lifted, ties, snap, rparams, alpha, ke_base, rvb_on_equal, wide):
    """What the decisions of one step see: ``(summary, ties)`` (:func:`._rules.summarise`).

    For a kernel, the snapshot itself, ``snap = U N``, and no summary; the
    ``random`` rule sees nothing.
    """
    if code == RULE_USER or code == RULE_MEMORY:
        for i in range(units.size):
            snap[i] = units[i] * occ[i]  # eq. 2
        return (n_lifted, 0, 0.0, 0.0, -1.0, 0.0, 0.0), ties
    if code == RULE_RANDOM:
        return (n_lifted, 0, 0.0, 0.0, -1.0, 0.0, 0.0), ties
    rvb = code == RULE_RVB or (code == RULE_ADAPTIVE and _adaptive.explores_around_best(rparams))
    return summarise(units, occ, lifted, n_lifted, ties, wide, rvb, alpha, ke_base, rvb_on_equal)


@inline
def decide(code, t, r, s, summary, lifted, ties, geo, units, occ, snap, values, memory, rng,
           kernel, mkernel, rparams, alpha, ke_base, rvb_on_equal, wide):
    """Robot ``r``'s choice at step ``t``, on its step's snapshot: ``(new state, object)``.

    A kernel's result is returned unchecked (the loop checks it); a kernel gets
    a fresh copy of the snapshot, which it may write, and the stream as ``rng``.
    """
    if code <= RULE_RVB:
        return paper_rule(code, summary, lifted, ties, units.size, geo, rvb_on_equal, wide, s)
    if code == RULE_ADAPTIVE:
        return _adaptive.choose(summary, lifted, ties, units.size, geo, units, occ, memory, r, rparams,
                                rvb_on_equal, wide, s)
    for i in range(snap.size):
        values[i] = snap[i]
    rng[0] = s
    if code == RULE_USER:
        g = kernel(values, rng, alpha, ke_base, rvb_on_equal)
    else:
        g = mkernel(EV_CHOOSE, t, memory[r], values, 0, rng, rparams)
    return rng[0], g


# -- the objects: arrivals (F -> W or F -> B) and give-ups (W -> B) ------------------


@inline
def arrive(g, capacity, occ, lifted, n_lifted, joined, wide):
    """A robot arrives at ``g``: ``(whether it joined, lifted, n_lifted, joined)``.

    It joins (``N_g`` grows at once, so later robots of the step see it, and
    ``g`` goes into ``joined``) unless ``g`` already holds ``capacity`` robots.
    """
    if capacity > 0 and occ[g] >= capacity:
        return False, lifted, n_lifted, joined  # full: turn back
    occ[g] += 1
    if occ[g] == 1:
        lifted = add(lifted, g, wide)
        n_lifted += 1
    return True, lifted, n_lifted, add(joined, g, wide)


@inline
def leave(g, occ, lifted, n_lifted, wide):
    """A robot gives up at ``g`` (``N_g`` falls at once): ``(lifted, n_lifted)``."""
    occ[g] -= 1
    if occ[g] == 0:
        lifted = remove(lifted, g, wide)
        n_lifted -= 1
    return lifted, n_lifted


# -- a rule's memory and its robot's events ------------------------------------------


@inline
def memory_arrays(code, robots, msize, n):
    """The work arrays of a rule with memory (:data:`MEMORY`; empty for a rule without).

    Each robot's numbers (``memory``), its current wait, the arrivals at its
    object it has sensed; the joins at each object in the trial; the stream
    handed to the events that may not draw; the (empty) values they see, as
    in the reference.
    """
    if not has_memory(code):
        robots = n = 0
    return (np.zeros((robots, max(msize, 1)), np.float64), np.empty(robots, np.int64),
            np.zeros(robots, np.int64), np.zeros(n, np.int64), np.zeros(1, np.uint64),
            np.empty(0, np.float64))


@inline
def memory_event(code, ev, r, t, occupancy, memory, mkernel, rparams, scratch, no_values):
    """Event ``ev`` of robot ``r`` for its rule (not ``choose``); the rule's number (a wait at ``join``)."""
    if code == RULE_ADAPTIVE:
        return _adaptive.event(ev, memory, r, occupancy, rparams)
    return mkernel(ev, t, memory[r], no_values, occupancy, scratch, rparams)


@inline
def memory_start(code, memory, wait, sensed, arrivals, w_time, mkernel, rparams, scratch, no_values):
    """Before step 0: every robot's memory zero, then ``start``, in index order."""
    for i in range(arrivals.size):
        arrivals[i] = 0
    for r in range(memory.shape[0]):
        wait[r] = w_time
        sensed[r] = 0
        for j in range(memory.shape[1]):
            memory[r, j] = 0.0
        memory_event(code, EV_START, r, 0, 0, memory, mkernel, rparams, scratch, no_values)


@inline
def memory_join(code, r, g, t, occ, memory, wait, sensed, arrivals, w_time, time_limit,
                mkernel, rparams, scratch, no_values):
    """Robot ``r`` joined ``g``: it senses the arrivals so far, and ``join`` sets its wait."""
    arrivals[g] += 1
    sensed[r] = arrivals[g]
    w = memory_event(code, EV_JOIN, r, t, occ[g], memory, mkernel, rparams, scratch, no_values)
    if w <= 0:
        w = w_time
    wait[r] = min(w, time_limit + 1)  # past the limit: the same, and no overflow


@inline
def memory_others_join(code, r, g, t, occ, memory, sensed, arrivals, mkernel, rparams, scratch, no_values):
    """End of step: robot ``r``, waiting at ``g``, hears ``others_join`` if it senses new arrivals."""
    if arrivals[g] > sensed[r]:
        sensed[r] = arrivals[g]
        memory_event(code, EV_OTHERS_JOIN, r, t, occ[g], memory, mkernel, rparams, scratch, no_values)

