"""Sets of objects as bit masks: one ``uint64`` up to 64 objects, a row of words beyond.

Every piece takes ``wide``, a constant of the loop that calls it (Numba drops
the other branch before typing): ``False``, the set is one ``uint64``, a
value the loop keeps in a register; ``True``, it is a ``uint64`` array of
``(N + 63) // 64`` words from the loop's work arrays, changed in place. Each
piece that changes a set returns it (the new value, or the same array), so a
loop writes ``s = add(s, i, wide)`` either way. Members are visited in
ascending order::

    for w in range(n_words(s, wide)):
        x = word(s, w, wide)
        while x != ZERO:
            i = (w << 6) + lowest(x)
            x &= x - ONE

(with ``wide`` false the outer loop runs once and disappears from the code).
"""

from __future__ import annotations

import numpy as np

from ._jit import inline, trailing_zeros

ZERO, ONE = np.uint64(0), np.uint64(1)


@inline
def empty(words, wide):
    """An empty set (``words``: the array a wide set lives in)."""
    if wide:
        for w in range(words.size):
            words[w] = ZERO
        return words
    return ZERO


@inline
def add(s, i, wide):
    """``s`` with ``i``."""
    if wide:
        s[i >> 6] |= ONE << np.uint64(i & 63)
        return s
    return s | (ONE << np.uint64(i))


@inline
def remove(s, i, wide):
    """``s`` without ``i``."""
    if wide:
        s[i >> 6] &= ~(ONE << np.uint64(i & 63))
        return s
    return s & ~(ONE << np.uint64(i))


@inline
def has(s, i, wide):
    """Whether ``i`` is in ``s``."""
    if wide:
        return (s[i >> 6] >> np.uint64(i & 63)) & ONE != ZERO
    return (s >> np.uint64(i)) & ONE != ZERO


@inline
def n_words(s, wide):
    """How many words ``s`` has."""
    if wide:
        return s.size
    return 1


@inline
def word(s, w, wide):
    """Word ``w`` of ``s``: its members ``64 w`` to ``64 w + 63``."""
    if wide:
        return s[w]
    return s


@inline
def lowest(x):
    """The lowest member of a non-empty word (its index within the word)."""
    return np.int64(trailing_zeros(x))


@inline
def pop_lowest(x, w):
    """The lowest member of ``x``, the bits of word ``w``, as an index of the set, and ``x`` without
    it: ``(index, rest)``."""
    return (w << 6) + lowest(x), x & (x - ONE)


@inline
def nth(s, j, wide):
    """The ``j``-th member of ``s`` (from 0, ascending); ``s`` has more than ``j`` members."""
    for w in range(n_words(s, wide)):
        x = word(s, w, wide)
        while x != ZERO:
            if j == 0:
                return (w << 6) + lowest(x)
            j -= 1
            x &= x - ONE
    return -1
