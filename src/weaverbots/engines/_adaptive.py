"""The built-in rules with memory in compiled code (:mod:`weaverbots.rules.adaptive`, draw for draw).

Their decision is the paper's ``exploring`` or ``rvb`` on the same summary,
through the same pieces (:mod:`._rules`), with the robot's own factor on
``Ke``; their events update the robot's memory row and set its wait. The
trial loops call them directly (the rule is a constant of the compiled loop,
:mod:`._compile`), not through a function pointer.

``rp`` is the rule's parameter array, laid out as
:data:`weaverbots.rules.adaptive.RULE_PARAMS` says (the rule's features, then
the parameters it reads); the indices below are derived from that layout,
never written by position.
"""

from __future__ import annotations

import math

import numpy as np

from ..rules.adaptive import COMPANY, FAILS, K, K_MAX, K_MIN, LAST_KE, RULE_PARAMS, STANDOUT
from ..rules.memory import EV_GIVE_UP, EV_JOIN, EV_OTHERS_JOIN, EV_START
from ._jit import inline
from ._rules import explore, line, random_unlifted, rule_exploring


_AT = {name: i for i, name in enumerate(RULE_PARAMS)}
_RVB, _SELFTUNE, _FAILURES, _WAIT = _AT["rvb"], _AT["selftune"], _AT["failures"], _AT["wait"]
_W_TIME, _TIME_LIMIT = _AT["w_time"], _AT["time_limit"]
_TUNE_STEP, _FAIL_GROWTH = _AT["tune_step"], _AT["fail_growth"]
_WAIT_BASE, _WAIT_GAMMA = _AT["wait_base"], _AT["wait_gamma"]


@inline
def explores_around_best(rp):
    """Whether the rule is ``rvb`` (else ``exploring``): its summary needs ``Ke``."""
    return rp[_RVB] != 0.0


@inline
def scale(memory, r, rp):
    """The robot's factor on ``Ke`` (:meth:`weaverbots.rules.adaptive.Adaptive.scale`)."""
    x = 1.0
    if rp[_SELFTUNE] != 0.0:
        x *= memory[r, K]
    if rp[_FAILURES] != 0.0:
        x *= 1.0 + rp[_FAIL_GROWTH] * memory[r, FAILS]
    return x


@inline
def choose(summary, lifted, ties, n, geo, units, occ, memory, r, rp, rvb_on_equal, wide, s):
    """``choose``: ``exploring`` or ``rvb`` with the robot's ``Ke``; the stand-out where the wait reads it.

    Of the reference's memory only what a later event reads is kept: the
    ``Ke`` of the last decision is for the trial views (which run the
    reference), and the stand-out is read by the value-dependent wait alone.
    A robot whose factor is 1 explores with the summary's own ``Ke`` and its
    line (``min(180, Ke * 1)`` is ``Ke``), as ``rvb`` does.
    """
    n_lifted, n_ties, vmax, vmin, ke = summary[0], summary[1], summary[2], summary[3], summary[4]
    if rp[_RVB] != 0.0:
        if n_lifted >= 2 and (vmax > vmin or rvb_on_equal):
            x = scale(memory, r, rp)
            if x == 1.0 and ke <= 180.0:  # min(180, Ke * 1) is Ke: the summary's own line
                line_a, line_b = summary[5], summary[6]
            else:
                ke = min(180.0, ke * x)
                line_a, line_b = line(ke, n)
            s, g = explore(ties, n_ties, ke, line_a, line_b, n, geo, wide, s)
        else:
            s, g = random_unlifted(lifted, n_lifted, n, wide, s)
    else:
        s, g = rule_exploring(summary, lifted, ties, n, wide, s)
    if rp[_WAIT] != 0.0:
        v = units[g] * occ[g]  # eq. 2
        memory[r, STANDOUT] = v / vmin if v > 0.0 else 1.0
    return s, g


@inline
def event(ev, memory, r, occupancy, rp):
    """The events other than ``choose``; at ``join``, the wait (0: ``w_time``)."""
    if ev == EV_START:
        memory[r, K] = 1.0
        memory[r, LAST_KE] = -1.0
    elif ev == EV_JOIN:
        memory[r, COMPANY] = 1.0 if occupancy > 1 else 0.0
        if occupancy > 1:
            memory[r, FAILS] = 0.0
        if rp[_WAIT] != 0.0:  # the value-dependent wait (weaverbots.rules.adaptive.wait_for)
            sd = memory[r, STANDOUT]
            # pow(1, y) is 1 exactly (C99 F.9.4.4), so skip the call: about three joins in
            # four are at an object that does not stand out (unlifted, or at Vmin)
            x = rp[_W_TIME] * rp[_WAIT_BASE] * (1.0 if sd == 1.0 else sd ** rp[_WAIT_GAMMA])
            if x >= rp[_TIME_LIMIT] + 1.0:
                return np.int64(rp[_TIME_LIMIT] + 1.0)
            return max(np.int64(1), np.int64(math.floor(x + 0.5)))
    elif ev == EV_OTHERS_JOIN:
        if memory[r, COMPANY] == 0.0 and rp[_SELFTUNE] != 0.0:
            memory[r, K] = max(K_MIN, memory[r, K] / (1.0 + rp[_TUNE_STEP]))
        memory[r, COMPANY] = 1.0
        memory[r, FAILS] = 0.0
    elif ev == EV_GIVE_UP:
        if occupancy == 1 and memory[r, COMPANY] == 0.0:  # a wait that ended alone
            memory[r, FAILS] += 1.0
            if rp[_SELFTUNE] != 0.0:
                memory[r, K] = min(K_MAX, memory[r, K] * (1.0 + rp[_TUNE_STEP]))
    return np.int64(0)

