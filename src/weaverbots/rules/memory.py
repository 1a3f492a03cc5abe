"""Rules with memory: a small state per robot, read when it chooses and updated at its own events.

A rule of the paper sees only the current scan. A rule with memory also keeps
``size`` numbers per robot (a ``float64`` array, zero at the trial's start)
that it reads when it chooses and updates at the robot's own events, and it
may set the length of the robot's wait. It learns only from what the robot
itself senses: no communication, no global knowledge.

The events of one robot, with what it senses (the order within a step is in
``docs/design.md``, "Memory"):

======================  ============================================================
``start``               the trial starts (before step 0): fill the initial memory
``choose``              end of S: the scan ``values``; return the target object
                        (the only event that may draw from the stream)
``join``                end of F, entering W: the occupancy ``N_i`` of its object,
                        itself included; return the wait in steps (None: ``w_time``)
``full``                end of F, turned back at a full object
``others_join``         end of a step in which other robots joined its object
                        while it waited there: the occupancy now
``give_up``             end of W: the occupancy, itself still included
======================  ============================================================

A Python rule subclasses :class:`MemoryRule` and is registered with
:func:`memory_rule`; it runs on the reference engine (and on the fast engine
by falling back to it). A compiled rule is one Numba function for all events
(:data:`KERNEL_EVENTS`), registered with :func:`memory_kernel_rule`; both
engines run it, the reference through :class:`KernelMemoryRule`. This module
imports no Numba.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import RuleError
from . import Rule, registry
from ..rng import draws_between

__all__ = [
    "MemoryRule", "KernelMemoryRule", "memory_rule", "memory_kernel_rule", "memory_of", "parameters_read",
    "TrialMemory", "EV_START", "EV_CHOOSE", "EV_JOIN", "EV_FULL", "EV_OTHERS_JOIN",
    "EV_GIVE_UP", "KERNEL_EVENTS",
]

#: Event codes a compiled memory kernel receives as its first argument.
EV_START, EV_CHOOSE, EV_JOIN, EV_FULL, EV_OTHERS_JOIN, EV_GIVE_UP = range(6)
KERNEL_EVENTS = {"start": EV_START, "choose": EV_CHOOSE, "join": EV_JOIN, "full": EV_FULL,
                 "others_join": EV_OTHERS_JOIN, "give_up": EV_GIVE_UP}


class MemoryRule:
    """Base class of a decision rule with per-robot memory.

    Subclass it, set :attr:`size` and override :meth:`choose` and any event
    you need; every event gets the robot's own ``memory`` (a ``float64``
    array of length :attr:`size`, changed in place), the step ``t`` and the
    point's ``params``.

    Attributes
    ----------
    size : int
        Numbers kept per robot.
    """

    size: int = 1

    def start(self, memory: np.ndarray, params) -> None:
        """The trial starts: set the initial memory (it is all zeros before).

        Parameters
        ----------
        memory : ndarray of float64, shape (size,)
            The robot's memory, changed in place.
        params : Params
            The point's parameters.
        """

    def choose(self, values: np.ndarray, rng, params, memory: np.ndarray, t: int) -> int:
        """End of S: the target object (as ``choose(values, rng, params)`` of a plain rule).

        Parameters
        ----------
        values : ndarray of float64
            The scan: ``V_i`` of every object, read-only.
        rng : TrialRandom
            The trial's stream, the only randomness a rule may use.
        params : Params
            The point's parameters.
        memory : ndarray of float64, shape (size,)
            The robot's memory, changed in place.
        t : int
            The step.

        Returns
        -------
        int
            The index of the object to move to, in ``0 .. N-1``.
        """
        raise NotImplementedError

    def join(self, memory: np.ndarray, occupancy: int, t: int, params) -> int | None:
        """Entered W at an object now holding ``occupancy`` robots; the wait in steps, or None for ``w_time``.

        Parameters
        ----------
        memory : ndarray of float64, shape (size,)
            The robot's memory, changed in place.
        occupancy : int
            ``N_i`` of the object, the robot counted.
        t : int
            The step.
        params : Params
            The point's parameters.
        """
        return None

    def full(self, memory: np.ndarray, t: int, params) -> None:
        """Turned back at a full object.

        Parameters
        ----------
        memory : ndarray of float64, shape (size,)
            The robot's memory, changed in place.
        t : int
            The step.
        params : Params
            The point's parameters.
        """

    def others_join(self, memory: np.ndarray, occupancy: int, t: int, params) -> None:
        """Others joined its object while it waited.

        Parameters
        ----------
        memory : ndarray of float64, shape (size,)
            The robot's memory, changed in place.
        occupancy : int
            ``N_i`` of its object at the step's end.
        t : int
            The step.
        params : Params
            The point's parameters.
        """

    def give_up(self, memory: np.ndarray, occupancy: int, t: int, params) -> None:
        """The wait ran out.

        Parameters
        ----------
        memory : ndarray of float64, shape (size,)
            The robot's memory, changed in place.
        occupancy : int
            ``N_i`` of its object, the robot itself counted (1: it waited alone).
        t : int
            The step.
        params : Params
            The point's parameters.
        """

    def compiled(self, params):
        """``(kernel, rule_params)`` for the fast engine, or None (plain Python).

        ``kernel`` is a Numba dispatcher, or the name of a kernel the engines
        hold (the built-in rules': ``"adaptive"``).

        Parameters
        ----------
        params : Params
            The point's parameters (``rule_params`` is made from them).
        """
        return None

    def display(self, memory: np.ndarray, params) -> dict[str, float]:
        """What the trial views show of one robot's memory: name -> number.

        Parameters
        ----------
        memory : ndarray of float64, shape (size,)
            The robot's memory.
        params : Params
            The point's parameters.
        """
        return {f"m{j}": float(v) for j, v in enumerate(memory)}

    def reads(self) -> frozenset[str] | None:
        """The parameters this rule reads, or None when it does not say (then it may read any).

        :class:`~weaverbots.params.Params` refuses a rule parameter
        (:data:`weaverbots.params.RULE_PARAMETERS`) away from its default for a
        rule that declares it does not read it: the value would change the
        point's seed, and so its trials, without changing the rule.
        """
        return None

    def __call__(self, values, rng, params) -> int:
        # A memory rule has no memoryless choose; the engines call the events above.
        raise RuleError(f"rule {type(self).__name__}: a rule with memory runs only through an engine")


class KernelMemoryRule(MemoryRule):
    """A compiled memory rule, and its Python twin for the reference engine.

    Parameters
    ----------
    kernel : numba dispatcher
        ``kernel(event, t, memory, values, occupancy, state, rule_params) -> int64``
        (see ``docs/rules.md``).
    size : int
        Numbers kept per robot.
    fields : sequence of str
        Parameter names whose values, as ``float64``, make ``rule_params``
        (after ``constants``).
    constants : sequence of float
        Numbers put first in ``rule_params`` (for example flags of a family of rules).
    shown : sequence of str
        A name for each number of the memory, as the trial views show it (an
        empty name hides that number; none given: ``m0``, ``m1``, ...).
    """

    def __init__(self, kernel, size: int, fields: Sequence[str] = (), constants: Sequence[float] = (),
                 shown: Sequence[str] = ()):
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise RuleError(f"memory size {size!r} is not allowed; allowed: a positive integer")
        for f in fields:
            if not isinstance(f, str):
                raise RuleError(f"memory rule field {f!r} is not a parameter name")
        self.kernel = kernel
        self.size = size
        self.fields = tuple(fields)
        self.constants = tuple(float(c) for c in constants)
        self.shown = tuple(shown)
        self.__doc__ = getattr(kernel, "__doc__", None)

    def reads(self) -> frozenset[str]:
        return frozenset(self.fields)

    def rule_params(self, params) -> np.ndarray:
        """The ``float64`` array the kernel reads its parameters from.

        Parameters
        ----------
        params : Params
            The point's parameters: ``constants``, then the values of ``fields``.
        """
        try:  # checked here, not at registration: rules/ sits below params.py
            values = tuple(float(getattr(params, f)) for f in self.fields)
        except AttributeError as exc:
            raise RuleError(f"memory rule field {exc.name!r} is not a parameter") from None
        return np.array(self.constants + values, dtype=np.float64)

    def compiled(self, params):
        return self.kernel, self.rule_params(params)

    def display(self, memory, params):
        if self.shown:
            return {name: float(memory[j]) for j, name in enumerate(self.shown) if name}
        return super().display(memory, params)

    def _call(self, event, t, memory, values, occupancy, params, rng=None):
        state = np.array([rng.state if rng is not None else 0], dtype=np.uint64)
        before = int(state[0])
        out = self.kernel(np.int64(event), np.int64(t), memory, values, np.int64(occupancy), state,
                          self.rule_params(params))
        after = int(state[0])
        if rng is not None:
            rng.draws += draws_between(before, after)
            rng.state = after
        elif after != before:
            raise RuleError("a memory kernel may draw only at the choose event (EV_CHOOSE)")
        return int(out)

    _NO_VALUES = np.zeros(0, dtype=np.float64)

    def start(self, memory, params):
        self._call(EV_START, 0, memory, self._NO_VALUES, 0, params)

    def choose(self, values, rng, params, memory, t):
        return self._call(EV_CHOOSE, t, memory, np.array(values, dtype=np.float64), 0, params, rng)

    def join(self, memory, occupancy, t, params):
        w = self._call(EV_JOIN, t, memory, self._NO_VALUES, occupancy, params)
        return w if w > 0 else None

    def full(self, memory, t, params):
        self._call(EV_FULL, t, memory, self._NO_VALUES, 0, params)

    def others_join(self, memory, occupancy, t, params):
        self._call(EV_OTHERS_JOIN, t, memory, self._NO_VALUES, occupancy, params)

    def give_up(self, memory, occupancy, t, params):
        self._call(EV_GIVE_UP, t, memory, self._NO_VALUES, occupancy, params)


def memory_rule(name: str, rule: MemoryRule, *, description: str = "", replace: bool = False) -> Rule:
    """Register a rule with memory under ``name``.

    Parameters
    ----------
    name : str
        The rule's name, as ``--rule`` and ``Params(rule=...)`` take it.
    rule : MemoryRule
        An instance of a :class:`MemoryRule` subclass.
    description : str
        One line for ``weaverbots scenarios`` and the help (default: the
        first line of the class's docstring).
    replace : bool
        Replace a rule already registered under ``name`` (else an error).
    """
    if not isinstance(rule, MemoryRule):
        raise RuleError(f"rule {name!r}: a memory rule must be a MemoryRule instance, not {type(rule).__name__}")
    if isinstance(rule.size, bool) or not isinstance(rule.size, int) or rule.size < 1:
        raise RuleError(f"rule {name!r}: memory size {rule.size!r} is not allowed; allowed: a positive integer")
    desc = description or (type(rule).__doc__ or "").strip().split("\n")[0]
    return registry.register(name, rule, description=desc, replace=replace)


def memory_kernel_rule(name: str, kernel, *, size: int, fields: Sequence[str] = ("w_time",),
                       constants: Sequence[float] = (), shown: Sequence[str] = (),
                       description: str = "", replace: bool = False) -> Rule:
    """Register a compiled memory rule for both engines (see ``docs/rules.md``).

    Parameters
    ----------
    name : str
        The rule's name.
    kernel : numba dispatcher
        ``kernel(event, t, memory, values, occupancy, state, rule_params) -> int64``.
    size : int
        Numbers kept per robot.
    fields : sequence of str
        The parameters the kernel reads, in this order, from ``rule_params``.
    constants, shown, description, replace
        As :class:`KernelMemoryRule` and :func:`memory_rule`.
    """
    rule = KernelMemoryRule(kernel, size, fields, constants, shown)
    if not description:
        description = (getattr(kernel, "__doc__", None) or "").strip().split("\n")[0]
    return memory_rule(name, rule, description=description, replace=replace)


def memory_of(rule: Rule) -> MemoryRule | None:
    """The :class:`MemoryRule` of a registered rule, or None for a rule without memory.

    A user's rule is registered wrapped
    (:class:`weaverbots.rules.usercode.UserMemoryRule`, itself a
    :class:`MemoryRule`): the engines call the wrapper, which says whatever
    fails in the user's events as the rule's.

    Parameters
    ----------
    rule : Rule
        A registered rule (``weaverbots.rules.get(name)``).
    """
    return rule.choose if isinstance(rule.choose, MemoryRule) else None


def parameters_read(rule: Rule) -> frozenset[str] | None:
    """The parameters a registered rule reads, or None when it does not declare them.

    The paper's rules read none of the rules' own parameters
    (:data:`weaverbots.params.RULE_PARAMETERS`); a rule with memory says what
    it reads (:meth:`MemoryRule.reads`); a plain Python rule of a user says
    nothing, so any value is allowed for it.

    Parameters
    ----------
    rule : Rule
        A registered rule.
    """
    if rule.builtin:
        return frozenset()
    mem = memory_of(rule)
    return None if mem is None else mem.reads()


class TrialMemory:
    """The memory of every robot in one trial, and the engine's side of its events.

    The reference engine calls one method per event, in the order of the step
    schema; this class keeps what the engine must know besides the rule's own
    numbers: each robot's wait and the arrivals it has sensed at its object.

    Attributes
    ----------
    memory : ndarray, shape (robots, size)
        Every robot's memory, one row each.
    wait : list of int
        Each robot's current wait (``w_time`` unless its rule set one).

    Parameters
    ----------
    rule : MemoryRule
        The point's rule.
    params : Params
        The point's parameters.
    n_objects : int
        The objects of the trial.
    """

    def __init__(self, rule: MemoryRule, params, n_objects: int):
        self.rule = rule
        self.params = params
        self.memory = np.zeros((params.robots, rule.size), dtype=np.float64)
        self.wait = [params.w_time] * params.robots
        self.arrivals = np.zeros(n_objects, dtype=np.int64)  # joins into W per object, this trial
        self.sensed = [0] * params.robots  # arrivals at its object the robot has sensed
        for r in range(params.robots):
            rule.start(self.memory[r], params)

    def choose(self, r: int, values, rng, t: int) -> int:
        """Robot ``r``'s scan ended: its rule's choice (:meth:`MemoryRule.choose`).

        Parameters
        ----------
        r : int
            The robot.
        values : ndarray of float64
            The scan.
        rng : TrialRandom
            The trial's stream.
        t : int
            The step.
        """
        return self.rule.choose(values, rng, self.params, self.memory[r], t)

    def join(self, r: int, target: int, occupancy: int, t: int) -> None:
        """Robot ``r`` entered W at ``target``; its wait is set.

        Parameters
        ----------
        r : int
            The robot.
        target : int
            The object it waits at.
        occupancy : int
            ``N_i`` of the object, the robot counted.
        t : int
            The step.
        """
        self.arrivals[target] += 1
        self.sensed[r] = int(self.arrivals[target])
        w = self.rule.join(self.memory[r], int(occupancy), t, self.params)
        if w is None:
            w = self.params.w_time
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 1:
            raise RuleError(f"rule {self.params.rule!r} set a wait of {w!r}; a wait must be an integer >= 1")
        self.wait[r] = int(w)

    def full(self, r: int, t: int) -> None:
        """Robot ``r`` turned back at a full object.

        Parameters
        ----------
        r : int
            The robot.
        t : int
            The step.
        """
        self.rule.full(self.memory[r], t, self.params)

    def give_up(self, r: int, occupancy: int, t: int) -> None:
        """Robot ``r``'s wait ran out.

        Parameters
        ----------
        r : int
            The robot.
        occupancy : int
            ``N_i`` of its object, the robot counted.
        t : int
            The step.
        """
        self.rule.give_up(self.memory[r], int(occupancy), t, self.params)

    def step_end(self, robots, occupancy, t: int) -> None:
        """``others_join`` for every waiting robot that senses new arrivals at its object, in index order.

        Parameters
        ----------
        robots : sequence of Robot
            The trial's robots (the reference engine's).
        occupancy : ndarray of int
            ``N_i`` of every object at the step's end.
        t : int
            The step.
        """
        for robot in robots:
            if robot.state == 3 and self.arrivals[robot.target] > self.sensed[robot.index]:  # State.W
                self.sensed[robot.index] = int(self.arrivals[robot.target])
                self.rule.others_join(self.memory[robot.index], int(occupancy[robot.target]), t, self.params)

    def shown(self) -> list[dict[str, float]]:
        """Each robot's memory as the trial views show it."""
        return [self.rule.display(self.memory[r], self.params) for r in range(self.params.robots)]
