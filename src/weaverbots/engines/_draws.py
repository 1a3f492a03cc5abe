"""The random stream in compiled code: :mod:`weaverbots.rng`, draw for draw.

A trial's stream is one SplitMix64 state. The trial loops keep it in a local
``uint64`` and thread it through the pieces here, each of which returns the
advanced state with what it drew (``s, q = draw53(s)``), so the state stays in
a register. A rule kernel gets the stream as ``uint64[1]`` (the
interface of :mod:`weaverbots.rules.compiled`) and draws through
:func:`next_u64`, :func:`next_double` and :func:`below` (re-exported by
:mod:`.fast`), which are the same pieces on ``state[0]``.

Every constant is :mod:`weaverbots.rng`'s, as ``np.uint64``, so that no operand
is ever promoted to ``float64`` (Numba promotes mixed ``int64``/``uint64``
arithmetic to float).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..rng import GOLDEN, GOLDEN_INV, MIX1, MIX2, TRIAL_SALT, TWO_M53
from ._jit import leaf

_GOLDEN = np.uint64(GOLDEN)
_GOLDEN_INV = np.uint64(GOLDEN_INV)
_MIX1, _MIX2, _SALT = np.uint64(MIX1), np.uint64(MIX2), np.uint64(TRIAL_SALT)


@leaf
def mix64(z):
    """The SplitMix64 finaliser (:func:`weaverbots.rng.mix64`), on ``uint64``."""
    z = np.uint64(z)
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@leaf
def trial_key(pseed, trial):
    """Starting state of trial ``trial``'s stream (:func:`weaverbots.rng.trial_key`)."""
    return mix64(np.uint64(pseed) ^ mix64(np.uint64(trial) * _SALT + _GOLDEN))


@leaf
def draw53(s):
    """One draw from state ``s``: the new state and the output's top 53 bits, as a float.

    ``q * 2**-53`` is :meth:`weaverbots.rng.TrialRandom.random`.
    """
    s = s + _GOLDEN
    return s, np.float64(np.int64(mix64(s) >> np.uint64(11)))


@leaf
def pick(s, k):
    """:meth:`weaverbots.rng.TrialRandom.below` on state ``s``: ``(new state, floor(u k))``.

    No draw when ``k <= 1`` (a choice among one is no choice).
    """
    if k <= 1:
        return s, np.int64(0)
    s, q = draw53(s)
    j = np.int64(q * TWO_M53 * k)
    if j >= k:
        j = k - 1
    return s, j


@leaf
def draws_made(key, s):
    """How many draws took a stream from state ``key`` to ``s`` (each adds the odd ``GOLDEN``)."""
    return (s - key) * _GOLDEN_INV


# -- the stream as a rule kernel holds it: uint64[1] ----------------------------------


@njit(nogil=True, error_model="numpy")
def next_u64(state):
    """The next 64-bit output of the stream held in ``state[0]`` (advances it).

    Parameters
    ----------
    state : ndarray of uint64, shape (1,)
        The stream's state (advanced by one draw).
    """
    s = state[0] + _GOLDEN
    state[0] = s
    return mix64(s)


@njit(nogil=True, error_model="numpy")
def next_double(state):
    """A float uniform on [0, 1) from the top 53 bits of one draw (``rng.random()``).

    Parameters
    ----------
    state : ndarray of uint64, shape (1,)
        The stream's state (advanced by one draw).
    """
    s, q = draw53(state[0])
    state[0] = s
    return q * TWO_M53


@njit(nogil=True, error_model="numpy")
def below(state, k):
    """An integer uniform on ``{0, ..., k-1}``: ``floor(u * k)``; no draw when ``k <= 1``.

    Parameters
    ----------
    state : ndarray of uint64, shape (1,)
        The stream's state (advanced by one draw when ``k > 1``).
    k : int
        How many integers to choose among.
    """
    s, j = pick(state[0], k)
    state[0] = s
    return j
