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
from numba import njit

from ._kernels import mix64

inline = njit(inline="always", error_model="numpy")  # (as engines/_jit.py's, once merged)
leaf = njit(nogil=True, error_model="numpy")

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
    else:
        u = np.float64(np.int64(x >> np.uint64(64 - bits))) * (2.0 ** -bits)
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
    """:func:`weaverbots.engines.sensing.in_range`."""
    d = offset % n
    d = min(d, n - d)
    return 360.0 * d <= sense_range * n


@inline
def perceive(values, units, occ, s, imp, heading):
    """The perceived values of the snapshot ``U N`` into ``values`` (:func:`weaverbots.engines.sensing.perceive`)."""
    n = units.size
    noise, step, threshold, srange = imp[SENSE_NOISE], imp[SENSE_STEP], imp[SENSE_THRESHOLD], imp[SENSE_RANGE]
    every = srange >= 180.0
    for i in range(n):
        v = units[i] * occ[i]  # eq. 2
        out = 0.0
        if v > 0.0 and (every or in_range(i - heading, n, srange)):
            if noise != 0.0:
                s, z = normal(s)
                v *= math.exp(noise * z)
            if step != 0.0:
                v = step * math.floor(v / step + 0.5)
            if v >= threshold:
                out = v
        values[i] = out
    return s


@inline
def exact_sensor(imp):
    return (imp[SENSE_NOISE] == 0.0 and imp[SENSE_STEP] == 0.0 and imp[SENSE_THRESHOLD] == 0.0
            and imp[SENSE_RANGE] >= 180.0)


# -- the rules on perceived values (rules/builtin.py, through the robot's timer) ------------


@inline
def lifted_range(values):
    """``(count, max, min)`` of the lifted values (``values > 0``)."""
    k = 0
    vmax = 0.0
    vmin = np.inf
    for v in values:
        if v > 0.0:
            k += 1
            vmax = max(vmax, v)
            vmin = min(vmin, v)
    return k, vmax, vmin


@inline
def best_object(values, s, bits, bias):
    """:func:`weaverbots.rules.builtin.best_object`: the largest value, ties by the timer."""
    vmax = values[0]
    for v in values:
        vmax = max(vmax, v)
    k = 0
    for v in values:
        if v == vmax:
            k += 1
    s, j = timer_pick(s, k, bits, bias)
    for i in range(values.size):
        if values[i] == vmax:
            if j == 0:
                return s, np.int64(i)
            j -= 1
    return s, np.int64(-1)


@inline
def random_unlifted(values, s, bits, bias):
    """:func:`weaverbots.rules.builtin.random_unlifted` through the timer."""
    k = 0
    for v in values:
        if v == 0.0:
            k += 1
    if k == 0:
        return timer_pick(s, values.size, bits, bias)
    s, j = timer_pick(s, k, bits, bias)
    for i in range(values.size):
        if values[i] == 0.0:
            if j == 0:
                return s, np.int64(i)
            j -= 1
    return s, np.int64(-1)


@leaf
def nearest_object(b, theta, n):
    """:func:`weaverbots.rules.builtin.nearest_object` (Python's modulo)."""
    return np.int64(math.floor(b + theta * n / 360.0 + 0.5)) % n


@inline
def turn_to(b, theta, n, s, sigma):
    """:func:`weaverbots.rules.builtin.turn_to` with the turning error of sigma ``sigma``: ``(s, object)``."""
    if sigma != 0.0:
        s, z = normal(s)
        theta = theta + sigma * z
    return s, nearest_object(b, theta, n)


@inline
def explore(values, vmax, vmin, scale, alpha, ke_base, s, bits, bias, sigma):
    """rvb's steps 1-5 (eqs. 3-5), ``Ke`` times the robot's factor ``scale`` (1 for rvb), at most 180.

    Returns ``(s, object, Ke)``; ``Ke <= KeBase <= 180`` at ``scale = 1``, so
    the bound changes nothing for rvb.
    """
    s, b = best_object(values, s, bits, bias)
    ke = min(180.0, ke_base / (vmax / vmin) ** alpha * scale)  # eqs. 3-4
    s, u = timer(s, bits, bias)
    s, g = turn_to(b, ke * (2.0 * u - 1.0), values.size, s, sigma)  # eq. 5, the body's turn
    return s, g, ke


@inline
def paper_rule(code, values, alpha, ke_base, rvb_on_equal, s, bits, bias, sigma):
    """The paper's rule ``code`` (0 random, 1 local, 2 exploring, 3 rvb) on ``values``: ``(s, object, aimed)``."""
    n = values.size
    if code == 0:
        s, g = timer_pick(s, n, bits, bias)
        return s, g, False
    k, vmax, vmin = lifted_range(values)
    if code == 1:
        if k > 0:
            s, g = best_object(values, s, bits, bias)
        else:
            s, g = timer_pick(s, n, bits, bias)
        return s, g, False
    if k >= 2 and (vmax > vmin or (code == 3 and rvb_on_equal)):
        if code == 3:
            s, g, ke = explore(values, vmax, vmin, 1.0, alpha, ke_base, s, bits, bias, sigma)
            return s, g, True
        s, g = best_object(values, s, bits, bias)
        return s, g, False
    s, g = random_unlifted(values, s, bits, bias)
    return s, g, False


@inline
def adaptive_rule(values, memory, r, rvb, scale, alpha, ke_base, rvb_on_equal, s, bits, bias, sigma):
    """:meth:`weaverbots.rules.adaptive.Adaptive.choose` on ``values``: ``(s, object, aimed)``.

    ``scale`` is the robot's factor on ``Ke`` (:func:`._adaptive.scale`); the
    stand-out and the last ``Ke`` go into the robot's memory row.
    """
    k, vmax, vmin = lifted_range(values)
    aimed = False
    if rvb:
        if k >= 2 and (vmax > vmin or rvb_on_equal):
            s, g, ke = explore(values, vmax, vmin, scale, alpha, ke_base, s, bits, bias, sigma)
            memory[r, LAST_KE] = ke
            aimed = True
        else:
            s, g = random_unlifted(values, s, bits, bias)
            memory[r, LAST_KE] = -1.0
    elif k >= 2 and vmax > vmin:
        s, g = best_object(values, s, bits, bias)
    else:
        s, g = random_unlifted(values, s, bits, bias)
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
