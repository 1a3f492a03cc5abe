"""The imperfections of real robots in compiled code (``docs/imperfections.md``), draw for draw.

The twins of :mod:`weaverbots.engines.sensing` (the sensor),
:class:`weaverbots.rng.RobotRandom` (the robot's timer and its turning
error), the paper's and the adaptive rules on *perceived* values
(:mod:`weaverbots.rules.builtin`, :mod:`weaverbots.rules.adaptive`), and the
breakdowns and the reshuffle of :mod:`weaverbots.engines.reference`. The
trial loop calls them only for a point with an imperfection on; its ideal
path (the summaries of :mod:`._rules`) is untouched.

The stream is threaded as a local ``uint64`` (``s, x = draw(s)``), as in
:mod:`._draws`. A point's imperfections reach the loop as one ``float64``
array (:func:`imperfections_of`, indices :data:`SENSE_NOISE` ...).
"""

from __future__ import annotations

import math

import numpy as np

from ..rng import TWO_M32, TWO_M53, TWO_PI
from ..rules.adaptive import LAST_KE, STANDOUT
from ..rules.memory import EV_CHOOSE
from . import _adaptive, _robots
from ._draws import mix64
from ._jit import inline, leaf
from ._rules import RULE_ADAPTIVE, RULE_RVB, RULE_USER
from ._sets import ONE, ZERO, empty, lowest, n_words, pop_lowest, word
from ._steps import BIG, best_objects

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M32 = np.uint64(0xFFFFFFFF)

#: Slots of the imperfections array (:func:`imperfections_of`).
(SENSE_NOISE, SENSE_STEP, SENSE_THRESHOLD, SENSE_RANGE, HEADING_NOISE, RNG_BITS, RNG_BIAS, FAIL_RATE,
 FAIL_LEAVE, RESHUFFLE_AT) = range(10)
SIZE = 10


def imperfections_of(params) -> np.ndarray:
    """A point's imperfections as the loop reads them (``fail_mode`` as 1.0 for ``leave``)."""
    return np.array([params.sense_noise, params.sense_step, params.sense_threshold, params.sense_range,
                     params.heading_noise, params.rng_bits, params.rng_bias, params.fail_rate,
                     1.0 if params.fail_mode == "leave" else 0.0, params.reshuffle_at], dtype=np.float64)


# -- draws -------------------------------------------------------------------------------


@leaf
def draw64(s):
    """One 64-bit draw: the new state and its output."""
    s = s + _GOLDEN
    return s, mix64(s)


@leaf
def uniform(s):
    """:meth:`weaverbots.rng.TrialRandom.random` on state ``s``."""
    s, x = draw64(s)
    return s, np.float64(np.int64(x >> np.uint64(11))) * TWO_M53


@leaf
def normal(s):
    """:meth:`weaverbots.rng.TrialRandom.normal`: Box-Muller on one draw's two 32-bit halves."""
    s, x = draw64(s)
    u1 = np.float64(np.int64(x >> np.uint64(32)) + 1) * TWO_M32
    u2 = np.float64(np.int64(x & _M32)) * TWO_M32
    return s, math.sqrt(-2.0 * math.log(u1)) * math.cos(TWO_PI * u2)


@leaf
def timer(s, bits, bias):
    """:meth:`weaverbots.rng.RobotRandom.random`: the robot's timer of ``bits`` bits, skewed by ``bias``."""
    s, x = draw64(s)
    if bits == 0:
        u = np.float64(np.int64(x >> np.uint64(11))) * TWO_M53
    else:  # the top bits times 2**-bits, exactly: shifted up to 53 bits (no power computed)
        u = np.float64(np.int64((x >> np.uint64(64 - bits)) << np.uint64(53 - bits))) * TWO_M53
    if bias != 0.0:
        u = u ** (1.0 + bias)
    return s, u


@leaf
def timer_pick(s, k, bits, bias):
    """:meth:`weaverbots.rng.RobotRandom.below`: ``min(floor(u k), k - 1)``; no draw when ``k <= 1``."""
    if k <= 1:
        return s, np.int64(0)
    s, u = timer(s, bits, bias)
    j = np.int64(u * k)
    if j >= k:
        j = k - 1
    return s, j


@leaf
def lifetime(s, release, rate_log, never):
    """A robot's breakdown step (:func:`weaverbots.engines.reference.lifetimes`): ``(s, step)``."""
    s, u = uniform(s)
    life = math.log1p(-u) / rate_log
    return s, release + (np.int64(life) if life < never else never)


# -- the sensor ------------------------------------------------------------------------


@leaf
def in_range(offset, n, sense_range):
    """:func:`weaverbots.engines.sensing.in_range`. Python's ``offset % n`` is ``offset`` on
    ``[0, n)`` and ``offset + n`` (rounded) on ``(-n, 0)``, where every offset of an object from a
    heading in ``[0, n)`` lies: so taken there by a compare, without the division."""
    if 0.0 <= offset < n:
        d = offset
    elif -n < offset < 0.0:
        d = offset + n
    else:
        d = offset % n
    d = min(d, n - d)
    return 360.0 * d <= sense_range * n


@inline
def perceive(values, units, occ, lifted, wide, s, imp, heading):
    """The perceived values of the snapshot ``U N`` into ``values`` (:func:`weaverbots.engines.sensing.perceive`).

    ``lifted`` is the set of objects with ``N_i > 0`` (:mod:`._sets`): only they
    can be seen, so only they are visited, in index order (the twin's draw order).
    """
    n = units.size
    noise, step, threshold, srange = imp[SENSE_NOISE], imp[SENSE_STEP], imp[SENSE_THRESHOLD], imp[SENSE_RANGE]
    every = srange >= 180.0
    for i in range(n):
        values[i] = 0.0
    for w in range(n_words(lifted, wide)):
        x = word(lifted, w, wide)
        while x != ZERO:
            i, x = pop_lowest(x, w)
            v = units[i] * occ[i]  # eq. 2
            if v > 0.0 and (every or in_range(i - heading, n, srange)):
                if noise != 0.0:
                    s, z = normal(s)
                    v *= math.exp(noise * z)
                if step != 0.0:
                    v = step * np.floor(v / step + 0.5)  # (a float: no integer to overflow)
                if v >= threshold:
                    values[i] = v
    return s


@inline
def exact_sensor(imp):
    return (imp[SENSE_NOISE] == 0.0 and imp[SENSE_STEP] == 0.0 and imp[SENSE_THRESHOLD] == 0.0
            and imp[SENSE_RANGE] >= 180.0)


@inline
def shared_sensor(imp):
    """Whether every robot perceives the same values of a snapshot, drawing nothing: no noise and
    every object in range (a resolution and a threshold are the same for all)."""
    return imp[SENSE_NOISE] == 0.0 and imp[SENSE_RANGE] >= 180.0


# -- the rules on perceived values (rules/builtin.py, through the robot's timer) ------------


@inline
def look(values, lifted, wide, alpha, ke_base):
    """What the rules read of the perceived values: ``(lifted, vmax, vmin, at_top, ke)``.

    Only the objects of the set ``lifted`` (:mod:`._sets`) may hold a value > 0
    (:func:`perceive`), so only they are read. The tuple's ``lifted`` counts the
    values > 0, ``vmax`` and ``vmin`` are their largest
    and smallest (0 and inf when none), ``at_top`` counts the values equal to
    the largest of all (``vmax``, or 0 when nothing is lifted); ``ke`` is eq. 4's
    ``KeBase / Rv**alpha`` (``Rv = vmax / vmin``, eq. 3) where two are lifted, else -1:
    the same for every robot of a shared sensor, so computed once per snapshot.
    """
    k = 0
    vmax = 0.0
    vmin = np.inf
    top = 0
    for w in range(n_words(lifted, wide)):
        x = word(lifted, w, wide)
        while x != ZERO:
            i, x = pop_lowest(x, w)
            v = values[i]
            if v > 0.0:
                k += 1
                if v > vmax:
                    vmax = v
                    top = 0
                if v == vmax:
                    top += 1
                vmin = min(vmin, v)
    ke = -1.0
    if k >= 2:
        rv = vmax / vmin  # eq. 3
        ke = ke_base / (rv if alpha == 1.0 else rv**alpha)  # eq. 4 (pow(rv, 1) is rv)
    return k, vmax, vmin, (top if k > 0 else values.size), ke


@inline
def _nth_top(values, lifted, wide, x, j):
    """The index of the ``j``-th (from 0) object whose value is ``x > 0``, ascending: only the objects
    of ``lifted`` can hold a value > 0 (:func:`perceive`), so only they are visited."""
    for w in range(n_words(lifted, wide)):
        y = word(lifted, w, wide)
        while y != ZERO:
            i, y = pop_lowest(y, w)
            if values[i] == x:
                if j == 0:
                    return np.int64(i)
                j -= 1
    return np.int64(-1)


@inline
def _nth_zero(values, lifted, wide, j):
    """The index of the ``j``-th (from 0) object whose value is 0: ``j``, stepped over the objects of
    ``lifted`` with a value > 0 at or below it, ascending (:func:`._rules.random_unlifted`'s walk; a
    lifted object perceived as 0 is one of the zeros)."""
    g = np.int64(j)
    for w in range(n_words(lifted, wide)):
        y = word(lifted, w, wide)
        while y != ZERO:
            i, y = pop_lowest(y, w)
            if values[i] > 0.0:
                if i > g:
                    return g
                g += 1
    return g


@inline
def best_object(values, seen, lifted, wide, s, bits, bias):
    """:func:`weaverbots.rules.builtin.best_object`: the largest value, ties by the timer."""
    s, j = timer_pick(s, seen[3], bits, bias)
    if seen[0] > 0:
        return s, _nth_top(values, lifted, wide, seen[1], j)
    return s, _nth_zero(values, lifted, wide, j)  # nothing seen: every value is the largest, 0


@inline
def random_unlifted(values, seen, lifted, wide, s, bits, bias):
    """:func:`weaverbots.rules.builtin.random_unlifted` through the timer."""
    zeros = values.size - seen[0]
    if zeros == 0:
        return timer_pick(s, values.size, bits, bias)
    s, j = timer_pick(s, zeros, bits, bias)
    return s, _nth_zero(values, lifted, wide, j)


@leaf
def nearest_object(b, theta, n):
    """:func:`weaverbots.rules.builtin.nearest_object` (Python's modulo; within one turn either way of
    ``[0, n)``, as every turn of at most 180 degrees is, by a compare instead of a division)."""
    g = np.int64(math.floor(b + theta * n / 360.0 + 0.5))
    if 0 <= g < n:
        return g
    if n <= g < 2 * n:
        return g - n
    if -n <= g < 0:
        return g + n
    return g % n


@inline
def turn_to(b, theta, n, s, sigma):
    """:func:`weaverbots.rules.builtin.turn_to` with the turning error of sigma ``sigma``: ``(s, object)``."""
    if sigma != 0.0:
        s, z = normal(s)
        theta = theta + sigma * z
    return s, nearest_object(b, theta, n)


@inline
def explore(values, seen, lifted, wide, scale, s, bits, bias, sigma):
    """rvb's steps 1-5 (eqs. 3-5), ``Ke`` times the robot's factor ``scale`` (1 for rvb), at most 180.

    Returns ``(s, object, Ke)``; ``Ke <= KeBase <= 180`` at ``scale = 1``, so
    the bound changes nothing for rvb. ``seen[4]`` is eq. 4's ``Ke`` (:func:`look`).
    """
    s, b = best_object(values, seen, lifted, wide, s, bits, bias)
    ke = min(180.0, seen[4] * scale)  # (KeBase / Rv**alpha) * scale, the twin's order
    s, u = timer(s, bits, bias)
    s, g = turn_to(b, ke * (2.0 * u - 1.0), values.size, s, sigma)  # eq. 5, the body's turn
    return s, g, ke


@inline
def paper_rule(code, values, seen, lifted, wide, rvb_on_equal, s, bits, bias, sigma):
    """The paper's rule ``code`` (0 random, 1 local, 2 exploring, 3 rvb) on ``values``: ``(s, object, aimed)``.

    ``seen`` is :func:`look` of ``values``.
    """
    n = values.size
    if code == 0:
        s, g = timer_pick(s, n, bits, bias)
        return s, g, False
    k, vmax, vmin = seen[0], seen[1], seen[2]
    if code == 1:
        if k > 0:
            s, g = best_object(values, seen, lifted, wide, s, bits, bias)
        else:
            s, g = timer_pick(s, n, bits, bias)
        return s, g, False
    if k >= 2 and (vmax > vmin or (code == 3 and rvb_on_equal)):
        if code == 3:
            s, g, ke = explore(values, seen, lifted, wide, 1.0, s, bits, bias, sigma)
            return s, g, True
        s, g = best_object(values, seen, lifted, wide, s, bits, bias)
        return s, g, False
    s, g = random_unlifted(values, seen, lifted, wide, s, bits, bias)
    return s, g, False


@inline
def adaptive_rule(values, seen, lifted, wide, memory, r, rvb, scale, rvb_on_equal, s, bits, bias, sigma):
    """:meth:`weaverbots.rules.adaptive.Adaptive.choose` on ``values``: ``(s, object, aimed)``.

    ``seen`` is :func:`look` of ``values``; ``scale`` the robot's factor on
    ``Ke`` (:func:`._adaptive.scale`); the stand-out and the last ``Ke`` go
    into the robot's memory row.
    """
    k, vmax, vmin = seen[0], seen[1], seen[2]
    aimed = False
    if rvb:
        if k >= 2 and (vmax > vmin or rvb_on_equal):
            s, g, ke = explore(values, seen, lifted, wide, scale, s, bits, bias, sigma)
            memory[r, LAST_KE] = ke
            aimed = True
        else:
            s, g = random_unlifted(values, seen, lifted, wide, s, bits, bias)
            memory[r, LAST_KE] = -1.0
    elif k >= 2 and vmax > vmin:
        s, g = best_object(values, seen, lifted, wide, s, bits, bias)
    else:
        s, g = random_unlifted(values, seen, lifted, wide, s, bits, bias)
    memory[r, STANDOUT] = values[g] / vmin if values[g] > 0.0 else 1.0
    return s, g, aimed


@inline
def body_turn(g, aimed, n, s, sigma):
    """The body's turning error on the heading of a chosen object (none after an aimed turn)."""
    if aimed or sigma == 0.0:
        return s, g
    return turn_to(g, 0.0, n, s, sigma)


# -- the leaf that turns -------------------------------------------------------------------


@inline
def reshuffle(units, s):
    """Fisher-Yates on the current ``units`` in place (the ``shuffled`` layout's draws): the new state."""
    for i in range(units.size - 1, 0, -1):
        s, u = uniform(s)
        j = np.int64(u * (i + 1))
        if j >= i + 1:
            j = i
        tmp = units[i]
        units[i] = units[j]
        units[j] = tmp
    return s


@inline
def turn_leaf(units, s, umax, words, wide):
    """The leaf turned at its step (:func:`reshuffle`) and the objects at ``umax`` anew: ``(state, best)``."""
    s = reshuffle(units, s)
    return s, best_objects(units, umax, words, wide)


# -- the loops' side (engines/_events.py, engines/_general.py) --------------------------------


@inline
def imperfections(imp, time_limit):
    """What the loop needs of them: ``(perceives, shared, rate_log, leaves, shuffle_at)``.

    ``perceives``: a decision goes through :func:`decide` (the sensor is not
    exact, or the timer or the turning error is on); ``shared``, every robot
    perceives the same values of a snapshot (:func:`shared_sensor`; :func:`seen_snapshot`
    serves them all); ``rate_log``, ``ln(1 - fail_rate)`` (0: no breakdowns); ``leaves``, ``fail_mode`` is
    ``leave``; ``shuffle_at``, the reshuffle's step (``BIG``: none within the trial).
    """
    perceives = (not exact_sensor(imp) or imp[RNG_BITS] != 0.0 or imp[RNG_BIAS] != 0.0
                 or imp[HEADING_NOISE] != 0.0)
    rate_log = math.log1p(-imp[FAIL_RATE]) if imp[FAIL_RATE] > 0.0 else 0.0
    at = np.int64(imp[RESHUFFLE_AT])
    return perceives, shared_sensor(imp), rate_log, imp[FAIL_LEAVE] != 0.0, (at if 0 < at < time_limit else BIG)


@inline
def perfect():
    """:func:`imperfections` on the ideal path, where every robot is the model's: one constant each.

    The loops' branches on them are pruned before typing (``engines/_inlining.py``
    folds a name unpacked from this tuple into its constant), so the ideal
    loop holds none of the imperfections' code.
    """
    return False, True, 0.0, False, BIG


@inline
def breakdowns(fail, rel, s_time, time_limit, rate_log, s):
    """Each robot's breakdown step into ``fail`` (one draw per robot, in index order); the new state.

    ``rel`` holds the robots' first decisions (release + ``s_time`` - 1, or
    ``BIG`` for a robot never released, which still draws).
    """
    for r in range(fail.size):
        release = rel[r] - (s_time - 1) if rel[r] < BIG else time_limit
        s, fail[r] = lifetime(s, release, rate_log, time_limit + 1)
    return s


@inline
def broken_by(fail, x, pair):
    """The robots broken down by step ``x`` (``fail[r] <= x``) as a set of robots (:mod:`._robots`,
    two words if ``pair``), and the first breakdown after ``x`` (``BIG``: none)."""
    m = _robots.none(pair)
    after = BIG
    for r in range(fail.size):
        if fail[r] <= x:
            m = _robots.union(m, _robots.bit(r, pair), pair)
        elif fail[r] < after:
            after = fail[r]
    return m, after


@inline
def no_look(n):
    """:func:`look` of nothing lifted, before a trial's first snapshot."""
    return np.int64(0), 0.0, np.inf, np.int64(n), -1.0


@inline
def seen_snapshot(units, occ, lifted, wide, snap, imp, alpha, ke_base):
    """A shared sensor's view of a snapshot (:func:`shared_sensor`): the perceived values into ``snap``
    (``U N``, eq. 2, for an exact sensor) and :func:`look` of them, for every decision on that
    snapshot (the loops recompute it when ``N`` changed). It draws nothing, as each robot's would not
    (no noise, every object in range)."""
    perceive(snap, units, occ, lifted, wide, np.uint64(0), imp, 0.0)
    return look(snap, lifted, wide, alpha, ke_base)


@inline
def decide(code, t, r, s, units, occ, lifted, wide, snap, seen, values, came, memory, rng, kernel, mkernel,
           rparams, alpha, ke_base, rvb_on_equal, imp):
    """Robot ``r``'s choice at step ``t`` through its sensor, its timer and its body: ``(state, object)``.

    The draws of ``docs/design.md``: the first scan's heading, the sensor's
    noise, the rule's, the turning error. With a shared sensor every robot
    sees ``snap`` and ``seen`` (:func:`seen_snapshot`, the loop's); otherwise
    its own perceived values, made here into ``values``. A user's kernel
    gets a copy of what it perceived and the stream (its result unchecked
    here, as :func:`._steps.decide`'s).
    """
    n = units.size
    if shared_sensor(imp):
        if code >= RULE_USER and code != RULE_ADAPTIVE:
            for i in range(n):
                values[i] = snap[i]
        else:
            values = snap
    else:
        if imp[SENSE_RANGE] < 180.0 and came[r] < 0.0:  # the first scan: facing anywhere
            s, u = uniform(s)
            came[r] = n * u
        s = perceive(values, units, occ, lifted, wide, s, imp, came[r])
        seen = look(values, lifted, wide, alpha, ke_base)
    bits, bias, sigma = np.int64(imp[RNG_BITS]), imp[RNG_BIAS], imp[HEADING_NOISE]
    aimed = False
    if code <= RULE_RVB:
        s, g, aimed = paper_rule(code, values, seen, lifted, wide, rvb_on_equal, s, bits, bias, sigma)
    elif code == RULE_ADAPTIVE:
        s, g, aimed = adaptive_rule(values, seen, lifted, wide, memory, r, _adaptive.explores_around_best(rparams),
                                    _adaptive.scale(memory, r, rparams), rvb_on_equal,
                                    s, bits, bias, sigma)
    else:
        rng[0] = s
        if code == RULE_USER:
            g = kernel(values, rng, alpha, ke_base, rvb_on_equal)
        else:
            g = mkernel(EV_CHOOSE, t, memory[r], values, 0, rng, rparams)
        s = rng[0]
        if g < 0 or g >= n:
            return s, g  # the loop refuses it
    s, g = body_turn(g, aimed, n, s, sigma)
    came[r] = g  # its next scan is around the object it comes back from
    return s, g


@inline
def complete_any(t, best, occ, n0, words, wide):
    """The completion test over every best object (after a reshuffle, all are new):
    ``(time consumption, object, joined emptied)``, -1 and -1 when not complete."""
    for w in range(n_words(best, wide)):
        x = word(best, w, wide)
        while x != ZERO:
            g = (w << 6) + lowest(x)
            x &= x - ONE
            if occ[g] >= n0:
                return t + 1, g, empty(words[2], wide)
    return -1, -1, empty(words[2], wide)
