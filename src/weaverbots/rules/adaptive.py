"""Rules beyond the paper: robots that adapt from their own experience (``docs/adaptive.md``).

The paper closes with two directions: robots that "automatically adjust these
parameters to suit their environment", and rules that "incorporate the time
dimension into the exploration activity". Each rule here is ``exploring`` or
``rvb`` (:mod:`weaverbots.rules.builtin`, drawing exactly as they do) plus one
or more of three features, each using only what the robot itself senses:

* **self-tuning** (``tune_step``): each robot scales its own Ke by ``k``,
  widening (``k *= 1 + tune_step``) after a wait that ended alone and
  narrowing (``k /= 1 + tune_step``) when others joined it while it waited;
  ``Ke = min(180, k KeBase / Rv**alpha)``, ``k`` kept in ``[1/16, 16]``.
* **failure-driven exploration** (``fail_growth``): ``f``, the robot's run of
  waits that ended alone since it last had company, widens Ke:
  ``Ke = min(180, (1 + fail_growth f) KeBase / Rv**alpha)``.
* **value-dependent wait** (``wait_base``, ``wait_gamma``): a robot waits
  longer at an object that stood out in its scan. With ``s = V_g / Vmin`` the
  stand-out of its target ``g`` over the lifted objects (1 when ``g`` was
  unlifted), its wait is ``round(w_time wait_base s**wait_gamma)``, at least 1.

Memory (five numbers per robot): ``k``, ``f``, ``s``, whether others joined it
in the current wait, and the Ke of its last decision (-1 when it went to a
random unlifted object), which the trial views show.
"""

from __future__ import annotations

import math

import numpy as np

from .builtin import (best_object, exploration_angle, exploration_coefficient, power, random_unlifted,
                      relative_value, sees_a_better_object, turn_to)
from .memory import KernelMemoryRule, MemoryRule, memory_rule

#: Bounds of the self-tuned Ke scale ``k``.
K_MIN, K_MAX = 1.0 / 16.0, 16.0
#: The name under which the fast engine knows these rules' compiled kernel.
BUILTIN_KERNEL = "adaptive"
#: Memory slots.
K, FAILS, STANDOUT, COMPANY, LAST_KE = range(5)
#: The parameters the adaptive rules read.
FIELDS = ("alpha", "ke_base", "rvb_on_equal", "w_time", "time_limit",
          "tune_step", "fail_growth", "wait_base", "wait_gamma")
#: A rule's features (:class:`Adaptive`'s attributes).
FEATURES = ("rvb", "selftune", "failures", "wait")
#: What the compiled twin's parameter array holds, in order: the features (1.0
#: or 0.0), then the values of :data:`FIELDS`. The engines find each by name here.
RULE_PARAMS = FEATURES + FIELDS


def standout(values: np.ndarray, g: int) -> float:
    """``V_g / Vmin`` over the lifted objects; 1 when ``g`` is not lifted.

    Parameters
    ----------
    values : ndarray of float64
        The scan.
    g : int
        The chosen object.
    """
    if values[g] <= 0.0:
        return 1.0
    return float(values[g] / values[values > 0.0].min())


def wait_for(s: float, params) -> int:
    """The value-dependent wait: ``round(w_time wait_base s**wait_gamma)``, in ``1 .. time_limit + 1``.

    A wait past the time limit never ends within the trial, so it is cut there
    (which also keeps it an exact integer).

    Parameters
    ----------
    s : float
        The stand-out of the robot's object in its scan (:func:`standout`).
    params : Params
        The point: its ``w_time``, ``time_limit``, ``wait_base`` and ``wait_gamma``.
    """
    x = params.w_time * params.wait_base * power(s, params.wait_gamma)
    if x >= params.time_limit + 1:
        return params.time_limit + 1
    return max(1, math.floor(x + 0.5))


class Adaptive(MemoryRule):
    """``exploring`` or ``rvb`` with any of self-tuning, failure-driven exploration and value-dependent wait.

    Parameters
    ----------
    rvb : bool
        Explore around the best object (``rvb``); else go to it (``exploring``).
    selftune, failures, wait : bool
        The features of the module docstring.
    """

    size = 5

    def __init__(self, rvb: bool, selftune: bool = False, failures: bool = False, wait: bool = False):
        self.rvb, self.selftune, self.failures, self.wait = rvb, selftune, failures, wait

    def reads(self) -> frozenset[str]:
        """The parameters of :data:`FIELDS` this rule's features use (the kernel gets all of them)."""
        unused = set()
        if not self.selftune:
            unused.add("tune_step")
        if not self.failures:
            unused.add("fail_growth")
        if not self.wait:
            unused.update(("wait_base", "wait_gamma"))
        return frozenset(FIELDS) - unused


    def start(self, memory, params):
        """At release: the Ke scale ``k`` starts at 1, and no decision has set a Ke yet.

        Parameters
        ----------
        memory : ndarray of float64
            This robot's five numbers (see the module docstring); changed in place.
        params : Params
            The point's parameters.
        """
        memory[K] = 1.0
        memory[LAST_KE] = -1.0

    def scale(self, memory, params) -> float:
        """The robot's factor on Ke (1 for plain rvb).

        Parameters
        ----------
        memory : ndarray of float64
            This robot's five numbers (see the module docstring).
        params : Params
            The point's parameters.
        """
        x = 1.0
        if self.selftune:
            x *= memory[K]
        if self.failures:
            x *= 1.0 + params.fail_growth * memory[FAILS]
        return x

    def choose(self, values, rng, params, memory, t):
        """The base rule's choice, with Ke scaled by the robot's memory; notes the chosen object's stand-out.

        Parameters
        ----------
        values : ndarray of float64
            The scan.
        rng : TrialRandom
            The trial's stream (the same draws as the base rule).
        params : Params
            The point's parameters.
        memory : ndarray of float64
            This robot's five numbers (see the module docstring); changed in place.
        t : int
            The step.

        Returns
        -------
        int
            The chosen object.
        """
        if self.rvb:
            lifted = np.count_nonzero(values > 0.0)
            if sees_a_better_object(values) or (params.rvb_on_equal and lifted >= 2):
                b = best_object(values, rng)
                ke = exploration_coefficient(relative_value(values), params.alpha, params.ke_base)
                ke = min(180.0, ke * self.scale(memory, params))
                g = turn_to(b, exploration_angle(ke, rng.random()), values.size, rng)
                memory[LAST_KE] = ke
            else:
                g = random_unlifted(values, rng)
                memory[LAST_KE] = -1.0
        elif sees_a_better_object(values):
            g = best_object(values, rng)
        else:
            g = random_unlifted(values, rng)
        memory[STANDOUT] = standout(values, g)
        return g

    def join(self, memory, occupancy, t, params):
        """Entering W: notes whether it has company; sets its wait under the value-dependent wait.

        Parameters
        ----------
        memory : ndarray of float64
            This robot's five numbers (see the module docstring); changed in place.
        occupancy : int
            ``N_i`` of its object, itself included.
        t : int
            The step.
        params : Params
            The point's parameters.

        Returns
        -------
        int or None
            Its wait in steps, or None for ``w_time``.
        """
        memory[COMPANY] = 1.0 if occupancy > 1 else 0.0
        if occupancy > 1:
            memory[FAILS] = 0.0
        return wait_for(memory[STANDOUT], params) if self.wait else None

    def others_join(self, memory, occupancy, t, params):
        """Others joined it while it waited: company; self-tuning narrows ``k`` once per wait.

        Parameters
        ----------
        memory : ndarray of float64
            This robot's five numbers (see the module docstring); changed in place.
        occupancy : int
            ``N_i`` of its object now.
        t : int
            The step.
        params : Params
            The point's parameters.
        """
        if memory[COMPANY] == 0.0 and self.selftune:
            memory[K] = max(K_MIN, memory[K] / (1.0 + params.tune_step))
        memory[COMPANY] = 1.0
        memory[FAILS] = 0.0

    def give_up(self, memory, occupancy, t, params):
        """The end of its wait: one that ended alone counts a failure and, self-tuning, widens ``k``.

        Parameters
        ----------
        memory : ndarray of float64
            This robot's five numbers (see the module docstring); changed in place.
        occupancy : int
            ``N_i`` of its object, itself still included.
        t : int
            The step.
        params : Params
            The point's parameters.
        """
        if occupancy == 1 and memory[COMPANY] == 0.0:  # a wait that ended alone
            memory[FAILS] += 1.0
            if self.selftune:
                memory[K] = min(K_MAX, memory[K] * (1.0 + params.tune_step))

    def compiled(self, params):
        """The compiled twin's name and its numbers: the feature flags (``FEATURES``), then the values of ``FIELDS``.

        Parameters
        ----------
        params : Params
            The point's parameters.
        """
        # the compiled twin lives in the engines (weaverbots.engines._adaptive), named here
        return BUILTIN_KERNEL, np.array([float(getattr(self, name)) for name in FEATURES]
                                        + [float(getattr(params, name)) for name in FIELDS])

    def display(self, memory, params):
        """What the trial views show of a robot: the Ke of its last decision, and ``k``, ``fails`` or ``standout`` where its rule uses them.

        Parameters
        ----------
        memory : ndarray of float64
            This robot's five numbers (see the module docstring).
        params : Params
            The point's parameters.
        """
        shown = {"Ke": float(memory[LAST_KE])}
        if self.selftune:
            shown["k"] = float(memory[K])
        if self.failures:
            shown["fails"] = float(memory[FAILS])
        if self.wait:
            shown["standout"] = float(memory[STANDOUT])
        return shown


#: The built-in adaptive rules: name -> (rule, one line).
ADAPTIVE = {
    "exploring-wait": (Adaptive(rvb=False, wait=True),
                       "exploring, waiting longer at an object that stood out in the scan"),
    "rvb-wait": (Adaptive(rvb=True, wait=True),
                 "rvb, waiting longer at an object that stood out in the scan"),
    "rvb-failures": (Adaptive(rvb=True, failures=True),
                     "rvb whose Ke widens with the robot's run of waits that ended alone"),
    "rvb-selftune": (Adaptive(rvb=True, selftune=True),
                     "rvb whose robots tune their own Ke scale from their waits"),
    "rvb-adaptive": (Adaptive(rvb=True, selftune=True, wait=True),
                     "self-tuning rvb with the value-dependent wait"),
}

for _name, (_rule, _line) in ADAPTIVE.items():
    memory_rule(_name, _rule, description=_line)

__all__ = ["Adaptive", "ADAPTIVE", "KernelMemoryRule", "standout", "wait_for"]
