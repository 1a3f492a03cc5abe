"""The paper's rules in compiled code (:mod:`weaverbots.rules.builtin`, pick for pick).

What a robot sees of the snapshot ``V_i = U_i N_i`` (eq. 2) is, for these
rules, its summary: the lifted objects ``P`` (``N_i > 0``, a set the loops
keep as ``N`` changes, :mod:`._sets`), ``Vmax``, ``Vmin``, the objects at
``Vmax`` (ascending) and, for ``rvb``, ``Ke`` (eq. 4) and the line of its
heading (:func:`heading`). A trial loop recomputes the summary
(:func:`summarise`) at the first decision after ``N`` changed; the rule
kernels below decide on it, each drawing exactly what its Python twin draws.
``tests/test_kernels.py`` holds each to its twin on hand-built snapshots.

The summary is a tuple ``(n_lifted, n_ties, vmax, vmin, ke, line_a, line_b)``
beside the set ``lifted`` and the array ``ties`` (one slot per object, its
first ``n_ties`` the objects at ``Vmax``); the geometry of a point is
``(wrap, eps)``: ``wrap[k] = k mod N`` for ``k`` in ``[0, 3N)`` and the margin
of the heading's line. ``wide`` is the set representation (:mod:`._sets`).

``rvb``'s target ``floor(b + theta N / 360 + 1/2) mod N`` (the reference's
operations, eqs. 3-5) is found through a line in the draw: ``y = q A + b + B``
with ``q`` the draw's top 53 bits lies within ``2e-15 N`` of the exact heading
(in object spacings, plus ``N``), so where ``y`` is farther than ``eps`` from
an integer the floors agree; elsewhere the reference's operations decide.
"""

from __future__ import annotations

import math

import numpy as np

from ..rng import TWO_M53
from ._draws import draw53, pick
from ._jit import inline, leaf
from ._sets import ONE, ZERO, add, empty, lowest, n_words, nth, word

#: Rule codes: the paper's rules, a user's compiled rule, and the rules with memory
#: (the built-in adaptive ones, :mod:`._adaptive`, and a user's memory kernel).
RULE_RANDOM, RULE_LOCAL, RULE_EXPLORING, RULE_RVB, RULE_USER, RULE_ADAPTIVE, RULE_MEMORY = range(7)
BUILTIN_RULE_CODES = {"random": RULE_RANDOM, "local": RULE_LOCAL, "exploring": RULE_EXPLORING,
                      "rvb": RULE_RVB}

#: The heading's margin up to 64 objects; it grows with N, as the line's error does.
_EPS = 1e-9


# -- eqs. 3-5 ---------------------------------------------------------------------


@leaf
def heading_margin(n):
    """The margin ``eps`` of :func:`heading`'s line for ``n`` objects."""
    return _EPS * max(1.0, n / 64.0)


@leaf
def exploration(vmax, vmin, alpha, ke_base):
    """Eqs. 3-4: ``Ke = KeBase / Rv**alpha`` with ``Rv = Vmax / Vmin``."""
    rv = vmax / vmin
    # pow(rv, 1) is rv exactly, so skip the call
    return ke_base / (rv if alpha == 1.0 else rv**alpha)


@leaf
def line(ke, n):
    """The coefficients ``(A, B)`` of :func:`heading`'s line for ``Ke`` and ``n`` objects."""
    spacing = n / 360.0  # objects per degree
    return 2.0 * ke * spacing * TWO_M53, 0.5 + n - ke * spacing


@leaf
def heading(q, b, ke, line_a, line_b, n, eps):
    """``floor(b + theta N / 360 + 1/2) + N`` for ``theta = Ke (2 q 2**-53 - 1)`` (eq. 5).

    The reference's operations (:func:`weaverbots.rules.builtin.nearest_object`
    before its modulo), through the line ``y = q A + (b + B)``, ``A = 2 Ke N /
    360 * 2**-53``, ``B = 1/2 + N - Ke N / 360`` (:func:`line`): ``y`` is
    within ``2e-15 N`` of the exact value, and so are the reference's own
    rounded steps, so where ``y`` is farther than ``eps`` from an integer
    both floors agree; nearer, the reference's operations decide.
    ``|theta| <= 180`` keeps the result in ``[0, 3N)``.
    """
    y = q * line_a + (b + line_b)
    g = np.int64(y)  # y > 0: truncation is the floor
    frac = y - g
    if frac < eps or frac > 1.0 - eps:
        theta = ke * (2.0 * (q * TWO_M53) - 1.0)
        g = math.floor(b + theta * n / 360.0 + 0.5) + n
    return g


# -- the summary -------------------------------------------------------------------


@inline
def summarise(units, occ, lifted, n_lifted, tie_words, wide, rvb, alpha, ke_base, rvb_on_equal):
    """The summary of the snapshot ``V = units * occ`` over the ``n_lifted`` objects of ``lifted``.

    Writes the objects at ``Vmax`` into ``ties``, ascending. ``vmax`` is 0 and
    ``vmin`` inf when nothing is lifted. With ``rvb``, ``Ke`` (eq. 4) and its
    line are computed where ``rvb`` explores (two lifted objects, different
    values or ``rvb_on_equal``), else left at -1.
    """
    n_ties = 0
    ties = empty(tie_words, wide)
    vmax = 0.0
    vmin = np.inf
    for w in range(n_words(lifted, wide)):
        x = word(lifted, w, wide)
        while x != ZERO:
            i = (w << 6) + lowest(x)
            x &= x - ONE
            v = units[i] * occ[i]  # eq. 2
            if v > vmax:
                vmax = v
                ties = empty(tie_words, wide)
                n_ties = 0
            if v == vmax:
                ties = add(ties, i, wide)
                n_ties += 1
            if v < vmin:
                vmin = v
    ke, line_a, line_b = -1.0, 0.0, 0.0
    if rvb and n_lifted >= 2 and (vmax > vmin or rvb_on_equal):
        ke = exploration(vmax, vmin, alpha, ke_base)
        line_a, line_b = line(ke, units.size)
    return (n_lifted, n_ties, vmax, vmin, ke, line_a, line_b), ties


# -- the rules -------------------------------------------------------------------------


@inline
def random_unlifted(lifted, n_lifted, n, wide, s):
    """Uniformly among the unlifted objects, or among all when every one is lifted."""
    if n_lifted == n:
        return pick(s, n)
    # the g-th unlifted object: step over the lifted ones, ascending
    s, g = pick(s, n - n_lifted)
    for w in range(n_words(lifted, wide)):
        x = word(lifted, w, wide)
        while x != ZERO:
            if (w << 6) + lowest(x) > g:
                return s, g
            g += 1
            x &= x - ONE
    return s, g


@inline
def explore(ties, n_ties, ke, line_a, line_b, n, geo, wide, s):
    """Fig. 5 steps 1-5: turn to a best object, vary the heading by up to ``Ke``, take the nearest."""
    s, j = pick(s, n_ties)
    b = nth(ties, j, wide)
    s, q = draw53(s)
    # (the heading indexes wrap unsigned: it is never negative, and a signed index costs a test for it)
    return s, geo[0][np.uint64(heading(q, b, ke, line_a, line_b, n, geo[1]))]


@inline
def rule_random(n, s):
    """``random``: any object, uniformly."""
    return pick(s, n)


@inline
def rule_local(summary, ties, n, wide, s):
    """``local``: the largest value (ties at random) if anything is lifted, else random."""
    n_lifted, n_ties = summary[0], summary[1]
    if n_lifted > 0:
        s, j = pick(s, n_ties)
        return s, nth(ties, j, wide)
    return pick(s, n)


@inline
def rule_exploring(summary, lifted, ties, n, wide, s):
    """``exploring`` (Fig. 3): the largest value only if a lower one is seen."""
    n_lifted, n_ties, vmax, vmin = summary[0], summary[1], summary[2], summary[3]
    if n_lifted >= 2 and vmax > vmin:
        s, j = pick(s, n_ties)
        return s, nth(ties, j, wide)
    return random_unlifted(lifted, n_lifted, n, wide, s)


@inline
def rule_rvb(summary, lifted, ties, n, geo, rvb_on_equal, wide, s):
    """``rvb`` (Fig. 5, eqs. 3-5): explore around the best object by up to ``Ke``."""
    n_lifted, n_ties, vmax, vmin, ke, line_a, line_b = summary
    if n_lifted >= 2 and (vmax > vmin or rvb_on_equal):
        return explore(ties, n_ties, ke, line_a, line_b, n, geo, wide, s)
    return random_unlifted(lifted, n_lifted, n, wide, s)


@inline
def fixed_choice(code, summary, ties, wide):
    """The object every decision of rule ``code`` takes on this summary without a draw; or -1.

    ``local`` (anything lifted) and ``exploring`` (a lower value seen) take the
    object at ``Vmax``, and with one such object ``pick`` among one draws
    nothing: each decision of the snapshot is that object, and the loop sets
    it without deciding robot by robot (the same draws, none). Every other
    rule draws, or may: -1, a constant of its loop.
    """
    n_lifted, n_ties, vmax, vmin = summary[0], summary[1], summary[2], summary[3]
    if n_ties == 1 and ((code == RULE_LOCAL and n_lifted > 0)
                        or (code == RULE_EXPLORING and n_lifted >= 2 and vmax > vmin)):
        return nth(ties, 0, wide)
    return -1


@inline
def paper_rule(code, summary, lifted, ties, n, geo, rvb_on_equal, wide, s):
    """The paper's rule ``code`` on the summary: ``(new state, chosen object)``."""
    if code == RULE_RVB:
        return rule_rvb(summary, lifted, ties, n, geo, rvb_on_equal, wide, s)
    if code == RULE_LOCAL:
        return rule_local(summary, ties, n, wide, s)
    if code == RULE_EXPLORING:
        return rule_exploring(summary, lifted, ties, n, wide, s)
    return rule_random(n, s)
