"""Sets of robots as bit masks the event loop keeps as values: one ``uint64`` up to 64 robots, a pair beyond.

Every piece takes ``pair``, a constant of the loop that calls it (Numba
drops the other branch before typing): ``False``, a set is one ``uint64``;
``True``, a tuple of two, robots 0 to 63 in the first word and 64 to 127 in
the second. Either way a set is a value, never an array: ``b = a`` copies it,
and each piece returns a new set (``m = union(m, bit(r, pair), pair)``). In an
array (a queue's entries, the robots waiting at each object) a set takes
two consecutive slots if ``pair``, else one (:func:`load`, :func:`store`). Members are
visited in ascending order::

    x = m
    while some(x, pair):
        r, x = pop(x, pair)

(with ``pair`` false, ``r = lowest(x); x &= x - 1``: one loop, as over a
``uint64``; a loop over the words around it made the ``exploring`` rule's
decisions 0.77x as fast, measured interleaved).
"""

from __future__ import annotations

import numpy as np

from ._jit import inline, trailing_zeros

ZERO, ONE = np.uint64(0), np.uint64(1)

#: Robots in a word; a set has one word, or two (``pair``).
WORD = 64
#: Largest set: two words.
MAX_ROBOTS = 2 * WORD


@inline
def most(pair):
    """The most robots a set holds."""
    if pair:
        return MAX_ROBOTS
    return WORD


@inline
def none(pair):
    """The empty set."""
    if pair:
        return (ZERO, ZERO)
    return ZERO


@inline
def bit(r, pair):
    """The set of robot ``r`` alone."""
    if pair:
        if r < 64:
            return (ONE << np.uint64(r), ZERO)
        return (ZERO, ONE << np.uint64(r - 64))
    return ONE << np.uint64(r)


@inline
def union(a, b, pair):
    """``a`` with the robots of ``b``."""
    if pair:
        return (a[0] | b[0], a[1] | b[1])
    return a | b


@inline
def minus(a, b, pair):
    """``a`` without the robots of ``b``."""
    if pair:
        return (a[0] & ~b[0], a[1] & ~b[1])
    return a & ~b


@inline
def meet(a, b, pair):
    """The robots in both ``a`` and ``b``."""
    if pair:
        return (a[0] & b[0], a[1] & b[1])
    return a & b


@inline
def has(a, r, pair):
    """Whether robot ``r`` is in ``a``."""
    if pair:
        if r < 64:
            return (a[0] >> np.uint64(r)) & ONE != ZERO
        return (a[1] >> np.uint64(r - 64)) & ONE != ZERO
    return (a >> np.uint64(r)) & ONE != ZERO


@inline
def some(a, pair):
    """Whether ``a`` has a robot."""
    if pair:
        return (a[0] | a[1]) != ZERO
    return a != ZERO


@inline
def pop(a, pair):
    """The lowest robot of the non-empty set ``a``, and ``a`` without it: ``(robot, rest)``."""
    if pair:
        if a[0] != ZERO:
            return np.int64(trailing_zeros(a[0])), (a[0] & (a[0] - ONE), a[1])
        return 64 + np.int64(trailing_zeros(a[1])), (a[0], a[1] & (a[1] - ONE))
    return np.int64(trailing_zeros(a)), a & (a - ONE)


@inline
def load(q, i, pair):
    """The set in slot ``i`` of the array ``q``."""
    if pair:
        return (q[2 * i], q[2 * i + 1])
    return q[i]


@inline
def clear(q, count, pair):
    """Empty the first ``count`` sets in the array ``q``."""
    for i in range(2 * count if pair else count):
        q[i] = ZERO


@inline
def store(q, i, a, pair):
    """Put the set ``a`` in slot ``i`` of the array ``q``."""
    if pair:
        q[2 * i] = a[0]
        q[2 * i + 1] = a[1]
    else:
        q[i] = a
