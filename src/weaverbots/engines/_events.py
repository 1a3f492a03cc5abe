"""The trial loop, event by event: every point of at most 128 robots (the fast engine's main path).

The loop visits only the steps in which ``N`` changes and takes each
transition through the step schema's pieces (:mod:`._steps`), so it holds
nothing of the model but *when* things happen. With fixed state durations
each kind of event is a first-in-first-out queue of ``(step, robots)``, the
robots of an entry a bit mask: one ``uint64`` up to 64 robots, a pair of
words up to 128, a constant of each compiled loop (:mod:`._robots`):

* **decisions** (S -> F): pushed at a give-up or a turn-back for
  ``t + b_time + s_time``. The return from B (B -> S) changes nothing any
  robot sees and draws nothing, so it has no event of its own. The robots'
  first decisions (:func:`._steps.first_decisions`) are a second source.
* **arrivals** (F -> W, or F -> B at a full object): pushed at a decision step
  for ``t + f_time``;
* **give-ups** (W -> B): pushed at an arrival step for ``t + w_time``. With
  ``reset_wait`` the waiters at a joined object restart their wait: they move
  to the newest entry (the latest step of all) and their bits leave the older
  ones, so the queue stays first-in-first-out.

A rule with memory sets each robot's wait at its join, so a robot that joins
later may give up earlier: its give-ups are instead each waiting robot's own
step ``gs[r]`` beside the mask of the robots waiting and the earliest of their
steps; at that step one pass over the waiting robots takes those due and finds
the next (``reset_wait`` sets a waiter's step again and the earliest is found
anew), and its robots hear their events where the reference has them.

Entries of one queue are pushed in step order, each holds at least one robot
when pushed and a robot is in at most one entry, so a queue holds at most as
many entries as robots (with ``reset_wait``, entries the resets emptied stay in the give-up
queue, but each entry there is a join within the last ``w_time`` steps, and a
robot joins at most once in ``w_time`` steps): a ring of 256 holds them and
the slot past the tail, which holds ``BIG``, so that the head of an empty
queue reads as no step at all. The next step that changes ``N`` is the smaller head of
arrivals and give-ups. The decisions due up to it are taken lazily, just
before it: in step order, robots in index order (the reference's draw order),
each on the snapshot of its step's start, which is the snapshot before that
next step's changes (decisions neither change ``N`` nor read the current
one); an arrival they cause earlier becomes the next step. Then the step's
arrivals and give-ups, in robot index order, so a capacity check (and a
rule's event) sees lower-indexed robots' moves at once, as in the reference.
The completion test runs after arrivals only, at the objects joined.

Conventions: integers are ``int64``; bit-mask arithmetic is ``uint64``
throughout, every constant written as ``np.uint64(...)`` so that no operand is
promoted to ``float64``; sets of robots go through :mod:`._robots`' pieces.
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..rules.memory import EV_FULL, EV_GIVE_UP
from ._jit import inline
from ._imperfect import (breakdowns, broken_by, complete_any, decide as decide_imperfect, imperfections, no_look,
                          perfect, seen_snapshot, turn_leaf)
from ._rules import RULE_ADAPTIVE, RULE_USER, fixed_choice, heading_margin
from ._robots import MAX_ROBOTS, WORD, bit, clear, has, load, meet, minus, most, none, pop, some, store, union
from ._sets import lowest, n_words, word
from ._steps import (BIG, STATUS_OK, STATUS_UNSUPPORTED, arrive, back_to_deciding, bad_target, best_objects,
                     complete, decide, drew, finish_trial, first_decisions, largest, leave, memory_event, memory_join,
                     memory_others_join, memory_start, snapshot, start_trial)

_RING = 256  # entries per queue (more than 128 robots can ever fill)
_ZERO, _ONE = np.uint64(0), np.uint64(1)


def supports(robots: int, n_objects: int) -> bool:
    """Whether this loop runs a point of this size (:mod:`.fast` dispatches on it)."""
    return robots <= MAX_ROBOTS and n_objects >= 1


def pair(robots: int) -> bool:
    """Whether ``robots`` on the field need sets of two words (:mod:`._robots`): the loop's ``pair``."""
    return robots > WORD


# -- the first-in-first-out queues of (step, robots) --------------------------------


@inline
def _step_at(q_t, head):
    """The step of the queue's head, ``BIG`` when it is empty: the slot past the tail holds ``BIG``
    (:func:`_push`, and each trial's start), so reading the head needs no test of emptiness."""
    return q_t[head & (_RING - 1)]


@inline
def _push(q_t, q_m, tail, step, robots, pair):
    """Append ``(step, robots)`` and the ``BIG`` past it; the new tail."""
    q_t[tail & (_RING - 1)] = step
    store(q_m, tail & (_RING - 1), robots, pair)
    q_t[(tail + 1) & (_RING - 1)] = BIG
    return tail + 1


# -- the give-ups of robots whose rule sets their wait ---------------------------------
# At most 128 robots wait: one pass over their mask at each give-up step (it takes those
# due and finds the next) costs less than a binary heap's sifts at every join and
# give-up, whose branches on the keys predict badly (the wait rules ran 1.2x as fast).


@inline
def _take_due(gs, wm, t, pair):
    """The waiting robots of ``wm`` whose give-up is at step ``t``, taken out:
    ``(their mask, the robots still waiting, the earliest give-up among those)``.

    With ``t`` -1 (no robot's step) it takes none and finds the earliest of all.
    """
    m = none(pair)
    nxt = BIG
    x = wm
    while some(x, pair):
        r, x = pop(x, pair)
        if gs[r] == t:
            m = union(m, bit(r, pair), pair)
        elif gs[r] < nxt:
            nxt = gs[r]
    return m, minus(wm, m, pair), nxt


# -- the imperfections' events ----------------------------------------------------------


@inline
def _visit(x, turn, after, broken, s, best, units, umax, words, wide, fail, pair):
    """At a visited step ``x``: the leaf turned if ``x`` is its step (``turn``), and the robots broken
    down by ``x`` once a breakdown step (``after``) is passed.

    Returns ``(turned now, turn, after, broken, state, best)``.
    """
    now = False
    if x == turn:
        s, best = turn_leaf(units, s, umax, words, wide)
        turn = BIG
        now = True
    if x >= after:
        broken, after = broken_by(fail, x, pair)
    return now, turn, after, broken, s, best


# -- the loop ------------------------------------------------------------------------

_I8, _U8 = types.int64[::1], types.uint64[::1]
#: The loop's own work arrays (:func:`own_arrays`): tgt, gs, the three
#: queues' steps and robots, waiting, rel, and for the imperfections the heading each
#: robot came back from and its breakdown step.
OWN = types.Tuple((_I8, _I8, _I8, _U8, _I8, _U8, _I8, _U8, _U8, _I8, types.float64[::1], _I8))


@inline
def own_arrays(n, robots, release_interval, s_time, time_limit):
    """The event loop's work arrays (:data:`OWN`).

    Each robot's chosen object; for a rule with memory, its give-up step while
    it waits; the decision, arrival and give-up queues; the robots in W at
    each object; the robots' first decisions; the heading each came back from
    and its breakdown step. A set of robots takes two slots, whichever form
    the loop keeps it in (:mod:`._robots`).
    """
    return (np.zeros(MAX_ROBOTS, np.int64), np.zeros(MAX_ROBOTS, np.int64), np.empty(_RING, np.int64),
            np.empty(2 * _RING, np.uint64), np.empty(_RING, np.int64), np.empty(2 * _RING, np.uint64),
            np.empty(_RING, np.int64), np.empty(2 * _RING, np.uint64), np.zeros(2 * n, np.uint64),
            first_decisions(robots, release_interval, s_time, time_limit), np.empty(MAX_ROBOTS, np.float64),
            np.empty(min(robots, MAX_ROBOTS), np.int64))


@inline
def _join(r, g, capacity, occ, lifted, n_lifted, joined, back, joined_r, waiting, track_waiting, wide, pair):
    """Robot ``r`` arrives at ``g``: :func:`._steps.arrive`, and the loop's own sets of robots.

    Returns ``(whether it joined, lifted, n_lifted, joined, back, joined_r)``:
    a robot turned back at a full object goes into ``back`` (its next
    decision), one that joined into ``joined_r`` and ``waiting[g]``.
    """
    b = bit(r, pair)
    ok, lifted, n_lifted, joined = arrive(g, capacity, occ, lifted, n_lifted, joined, wide)
    if ok:
        joined_r = union(joined_r, b, pair)
        if track_waiting:
            store(waiting, g, union(load(waiting, g, pair), b, pair), pair)
    else:
        back = union(back, b, pair)
    return ok, lifted, n_lifted, joined, back, joined_r


def specialise(key):
    """The loop for ``key = (rule code, wide, digest, imperfect, pair)``: the rule and the sets' forms are
    constants of its code.

    One compiled function per rule (:mod:`._compile` builds and caches it), so
    that the generated code holds only that rule's decision and, for a rule
    without memory, none of the memory's bookkeeping; ``wide`` says whether
    sets of objects take more than one word (:mod:`._sets`), ``pair`` whether
    sets of robots take two (:mod:`._robots`). It allocates
    nothing: its entry (:mod:`._compile`) hands it its work arrays.
    """
    # Plain constants of the closure: Numba drops the branches they rule out
    # before typing, in this loop and in the pieces it inlines.
    CODE = key[0]
    MEM = CODE >= RULE_ADAPTIVE
    WIDE = key[1]
    IMPERFECT = key[3] != 0  # the point has a robot's imperfections (engines/_imperfect.py); else none of their code
    BREAKS = key[3] == 2  # and breakdowns or the leaf's turn (_compile.ANY); else none of their code
    PAIR = key[4]  # sets of robots in two words (more than 64 robots)

    def run_events(rule, kernel, mkernel, rparams, base_units, shuffled, pseed, first, count,
                   robots, n0, capacity, s_time, f_time, w_time, b_time, time_limit,
                   alpha, ke_base, reset_wait, rvb_on_equal, out_time, out_at, out_unit, out_draws, err,
                   objects, mem_arrays, own, imp):
        """Run trials ``first .. first + count - 1`` of a point, event by event."""
        code = CODE
        mem = MEM
        wide = WIDE
        pair = PAIR
        n = base_units.size
        units, occ, words, snap, values, wrap, rng = objects
        memory, wait, sensed, arrivals, scratch, no_values = mem_arrays
        tgt, gs, d_t, d_m, a_t, a_m, g_t, g_m, waiting, rel, came, fail = own
        geo = (wrap, heading_margin(n))
        umax = largest(base_units)
        ring = _RING - 1
        bs = back_to_deciding(b_time, s_time, time_limit)
        track_waiting = reset_wait or mem
        # the imperfections (docs/imperfections.md): a robot's sensor, timer and body, its breakdown, the
        # leaf turned; all off on the ideal path
        if BREAKS:
            perceives, shared, rate_log, leaves, shuffle_at = imperfections(imp, time_limit)
        elif IMPERFECT:  # a robot's sensor, timer or body, but no breakdown and no turn of the leaf
            perceives, shared = imperfections(imp, time_limit)[:2]
            rate_log, leaves, shuffle_at = perfect()[2:]
        else:
            perceives, shared, rate_log, leaves, shuffle_at = perfect()
        seen = no_look(n)
        if robots > most(pair) or n < 1 or key[2] < 0:  # (key[2], the digest, keys the cache)
            return STATUS_UNSUPPORTED

        best = best_objects(units, umax, words, wide)  # (found anew in a trial only where the layout moves)
        for k in range(count):
            trial_start, s, best, lifted, joined, ties = start_trial(pseed, first + k, base_units, umax, units,
                                                              shuffled, shuffle_at < BIG, occ, words, wide, best)
            if track_waiting:
                clear(waiting, n, pair)
            if mem:
                memory_start(code, memory, wait, sensed, arrivals, w_time, mkernel, rparams, scratch, no_values)
            # broken: the robots broken down by the last step visited; after: the next breakdown (BIG:
            # none); inw: with fail_mode leave, the robots in W (a breakdown there empties a place)
            broken = none(pair)
            after = BIG
            inw = none(pair)
            if IMPERFECT:
                for r in range(robots):
                    came[r] = -1.0
            if BREAKS:
                if rate_log < 0.0:  # each robot's breakdown step, before step 0
                    s = breakdowns(fail, rel, s_time, time_limit, rate_log, s)
                    broken, after = broken_by(fail, -1, pair)
            turn = shuffle_at  # the reshuffle still to come (BIG: none)
            turned = False  # the leaf was turned in the step being visited
            n_lifted = 0
            dirty = True  # the snapshot changed since the last summary
            summary = (0, 0, 0.0, 0.0, -1.0, 0.0, 0.0)
            fixed = -1  # the summary's decision, where it draws nothing (_rules.fixed_choice)
            dh = dt = ah = at = gh = gt = 0
            d_t[0] = a_t[0] = g_t[0] = BIG  # the queues are empty
            wm = none(pair)  # a rule with memory: the robots waiting to give up, each at gs[r]
            gnext = BIG  # the earliest of their give-ups
            nrel = 0
            res_t = -1
            res_at = -1

            while True:
                # t: the next step that changes N (an arrival or a give-up)
                if mem:
                    gstep = gnext
                else:
                    # (entries emptied by resets)
                    while reset_wait and gh != gt and not some(load(g_m, gh & ring, pair), pair):
                        gh += 1
                    gstep = _step_at(g_t, gh)
                t = min(_step_at(a_t, ah), gstep)
                if BREAKS:  # the leaf's turn and, where a breakdown empties a place, each breakdown
                    t = min(t, turn, after if leaves else BIG)

                # Lazy decisions: all those due at steps up to t (and before the
                # limit), in step order, each on the snapshot of its step's start,
                # which is the snapshot before t's changes: one summary for all.
                # An arrival they cause before t becomes t.
                # (rel is indexed unsigned, as wrap is in _rules.explore: a signed index costs a
                # test for a negative one, which LLVM cannot rule out for a counter kept across
                # loops; the compiled rvb loop lost 20 of its 3,033 instructions)
                while True:
                    head = _step_at(d_t, dh)  # (BIG when the queue is empty)
                    dstep = min(rel[np.uint64(nrel)], head)
                    if dstep > t or dstep >= time_limit:
                        break
                    m = none(pair)
                    if head == dstep:
                        m = load(d_m, dh & ring, pair)
                        dh += 1
                    while rel[np.uint64(nrel)] == dstep:
                        m = union(m, bit(nrel, pair), pair)
                        nrel += 1
                    if BREAKS:  # the leaf is turned before the step's decisions
                        now, turn, after, broken, s, best = _visit(dstep, turn, after, broken, s, best, units,
                                                                   umax, words, wide, fail, pair)
                        dirty |= now
                        turned |= now
                        m = minus(m, broken, pair)  # a broken robot decides nothing
                        if not some(m, pair):
                            continue
                    at = _push(a_t, a_m, at, dstep + f_time, m, pair)
                    t = min(t, dstep + f_time)
                    if dirty:
                        if not perceives:
                            summary, ties = snapshot(code, units, occ, lifted, n_lifted, ties, snap, rparams,
                                               alpha, ke_base, rvb_on_equal, wide)
                            fixed = fixed_choice(code, summary, ties, wide)
                        elif shared:  # every robot perceives the snapshot alike (its timer, its body its own)
                            seen = seen_snapshot(units, occ, lifted, wide, snap, imp, alpha, ke_base)
                        dirty = False
                    if fixed >= 0:  # every decision takes this object, drawing nothing
                        while some(m, pair):
                            r, m = pop(m, pair)
                            tgt[r] = fixed
                    while some(m, pair):
                        r, m = pop(m, pair)
                        if perceives:  # through the robot's sensor, timer and body
                            s, g = decide_imperfect(code, dstep, r, s, units, occ, lifted, wide, snap, seen, values,
                                                    came, memory, rng, kernel, mkernel, rparams, alpha, ke_base,
                                                    rvb_on_equal, imp)
                        else:
                            s, g = decide(code, dstep, r, s, summary, lifted, ties, geo, units, occ, snap, values,
                                          memory, rng, kernel, mkernel, rparams, alpha, ke_base, rvb_on_equal,
                                          wide)
                        if code >= RULE_USER and (g < 0 or g >= n):
                            return bad_target(err, first + k, g)
                        tgt[r] = g

                if t >= time_limit:
                    break

                # the step t: arrivals and give-ups (and breakdowns in W), robots in index order
                am = none(pair)
                if _step_at(a_t, ah) == t:
                    am = load(a_m, ah & ring, pair)
                    ah += 1
                gm = none(pair)
                if mem:
                    if gnext == t:
                        gm, wm, gnext = _take_due(gs, wm, t, pair)
                elif gstep == t:
                    gm = load(g_m, gh & ring, pair)
                    gh += 1
                fm = none(pair)  # the robots in W that break down now and leave (fail_mode leave)
                if BREAKS:  # no decision in this step: the leaf is turned now
                    now, turn, after, broken, s, best = _visit(t, turn, after, broken, s, best, units, umax,
                                                               words, wide, fail, pair)
                    dirty |= now
                    turned |= now
                    am = minus(am, broken, pair)  # broken on the way: it never arrives
                    gm = minus(gm, broken, pair)  # stop: it holds its object for ever; leave: it left (or now)
                    if leaves:
                        fm = meet(inw, broken, pair)
                        inw = minus(inw, fm, pair)
                back = gm
                gm = union(gm, fm, pair)
                joined_r = none(pair)
                if mem or (capacity > 0 and some(am, pair) and some(gm, pair)):
                    # interleaved: a lower-indexed give-up frees room for an arrival,
                    # and a rule's events see the robots before them in the step
                    x = union(am, gm, pair)
                    while some(x, pair):
                        r, x = pop(x, pair)
                        g = tgt[r]
                        if has(gm, r, pair):
                            if mem and not has(fm, r, pair):  # it senses its object with itself still there
                                memory_event(code, EV_GIVE_UP, r, t, occ[g], memory, mkernel, rparams, scratch,
                                             no_values)
                            lifted, n_lifted = leave(g, occ, lifted, n_lifted, wide)
                            if track_waiting:
                                store(waiting, g, minus(load(waiting, g, pair), bit(r, pair), pair), pair)
                            continue
                        ok, lifted, n_lifted, joined, back, joined_r = _join(
                            r, g, capacity, occ, lifted, n_lifted, joined, back, joined_r, waiting,
                            track_waiting, wide, pair)
                        if mem and not ok:
                            memory_event(code, EV_FULL, r, t, 0, memory, mkernel, rparams, scratch, no_values)
                        elif mem:
                            memory_join(code, r, g, t, occ, memory, wait, sensed, arrivals, w_time, time_limit,
                                        mkernel, rparams, scratch, no_values)
                            gs[r] = t + wait[r]
                            wm = union(wm, bit(r, pair), pair)
                            gnext = min(gnext, gs[r])
                else:  # the give-ups, then the arrivals: the same outcome, fewer branches
                    x = gm
                    while some(x, pair):
                        r, x = pop(x, pair)
                        g = tgt[r]
                        lifted, n_lifted = leave(g, occ, lifted, n_lifted, wide)
                        if track_waiting:
                            store(waiting, g, minus(load(waiting, g, pair), bit(r, pair), pair), pair)
                    x = am
                    while some(x, pair):
                        r, x = pop(x, pair)
                        ok, lifted, n_lifted, joined, back, joined_r = _join(
                            r, tgt[r], capacity, occ, lifted, n_lifted, joined, back, joined_r, waiting,
                            track_waiting, wide, pair)
                if some(union(gm, joined_r, pair), pair):
                    dirty = True  # N changed
                if some(back, pair):
                    dt = _push(d_t, d_m, dt, t + bs, back, pair)
                if leaves:
                    inw = union(minus(inw, back, pair), joined_r, pair)
                if not some(joined_r, pair) and not (BREAKS and turned):  # (pruned to a constant when ideal)
                    continue

                # after the step's arrivals: reset_wait, others_join, completion (and after the leaf's turn)
                if some(joined_r, pair):
                    wj = joined_r  # the robots waiting at an object joined now
                    if track_waiting:
                        for w in range(n_words(joined, wide)):
                            x = word(joined, w, wide)
                            while x != _ZERO:
                                wj = union(wj, load(waiting, (w << 6) + lowest(x), pair), pair)
                                x &= x - _ONE
                    if BREAKS:
                        wj = minus(wj, broken, pair)  # a broken robot hears nothing
                    if mem:
                        raised = False
                        x = wj
                        while some(x, pair):
                            r, x = pop(x, pair)
                            g = tgt[r]
                            if reset_wait and gs[r] != t + wait[r]:  # restarts its wait: later
                                gs[r] = t + wait[r]
                                raised = True
                            memory_others_join(code, r, g, t, occ, memory, sensed, arrivals, mkernel, rparams,
                                               scratch, no_values)
                        if raised:  # the earliest give-up found anew
                            gnext = _take_due(gs, wm, -1, pair)[2]
                    else:
                        if reset_wait:  # the waiters leave their older entries for the newest
                            moved = minus(wj, joined_r, pair)
                            if some(moved, pair):
                                for e in range(gh, gt):
                                    store(g_m, e & ring, minus(load(g_m, e & ring, pair), moved, pair), pair)
                        gt = _push(g_t, g_m, gt, t + w_time, wj, pair)
                if BREAKS and turned:  # every best object is new: all are tested
                    res_t, res_at, joined = complete_any(t, best, occ, n0, words, wide)
                    turned = False
                else:
                    res_t, res_at, joined = complete(t, joined, best, occ, n0, words, wide)
                if res_t >= 0:
                    break

            if mem and scratch[0] != _ZERO:
                return drew(err, first + k)
            finish_trial(k, res_t, res_at, units, trial_start, s, out_time, out_at, out_unit, out_draws)
        return STATUS_OK

    return run_events
