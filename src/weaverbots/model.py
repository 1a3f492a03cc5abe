"""The robot-object system of the paper (section 4.1, Figs. 7 and 8; MODEL.md 2-4).

This module holds the pieces of the model: the layout of objects around the
circle, the robot's four timed states, and the outcome of a trial. The step
schema that moves them (Fig. 8) is :func:`weaverbots.engines.reference.run_trial`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .params import Params
from .rng import TrialRandom


class State(enum.IntEnum):
    """The robot's states (Fig. 7). ``OFF``: not yet released onto the field."""

    OFF = 0
    S = 1  #: scan the whole zone from the centre, then choose a target
    F = 2  #: move forward to the chosen object
    W = 3  #: work at the object and wait for help; give up after w_time
    B = 4  #: move backward to the centre


#: One letter per state code, as written in traces.
STATE_LETTERS = "-SFWB"


def leaf_layout(units) -> list[float]:
    """The ``leaf`` layout: a single pliable tip flanked by stiffer sides.

    With ``v`` the units sorted ascending: ``v[0:-1:2] + [v[-1]] + reversed(v[1:-1:2])``.
    For ``[1]*7+[4]*7+[8]`` this gives ``[1,1,1,1,4,4,4,8,4,4,4,4,1,1,1]``.

    Parameters
    ----------
    units : sequence of float
        The state units, in any order.
    """
    v = sorted(units)
    return v[0:-1:2] + [v[-1]] + list(reversed(v[1:-1:2]))


def _fisher_yates(units: list, rng: TrialRandom) -> list:
    """Permute ``units`` in place: for ``i`` from ``N-1`` down to 1,
    ``j = rng.below(i + 1)``, swap ``i`` and ``j``."""
    for i in range(len(units) - 1, 0, -1):
        j = rng.below(i + 1)
        units[i], units[j] = units[j], units[i]
    return units


def fixed_order(units, layout_seed: int) -> list[float]:
    """The ``fixed`` layout: one random order of ``units`` (scenario order),
    the same for every trial of a point.

    The order is a function of the units and ``layout_seed`` alone, never of a
    trial's stream (so no trial's draws change): the Fisher-Yates shuffle of
    :func:`lay_out`, driven by a SplitMix64 stream whose key is BLAKE2b of
    ``layout_seed`` and the units' canonical text. The package's own generator,
    rather than NumPy's, so the order cannot change with a NumPy release.

    Parameters
    ----------
    units : sequence of float
        The state units in the scenario's order.
    layout_seed : int
        The seed of the order (the parameter ``layout_seed``).
    """
    import hashlib
    import json

    units = [float(u) for u in units]
    h = hashlib.blake2b(digest_size=8, person=b"weaverbots-lay")
    h.update(json.dumps([int(layout_seed), units], separators=(",", ":")).encode())
    return _fisher_yates(units, TrialRandom(int.from_bytes(h.digest(), "little")))


def base_units(params: Params) -> list[float]:
    """The state units as placed around the circle before any trial starts.

    ``leaf`` and ``fixed`` give their order, ``given`` the scenario order;
    ``shuffled`` starts from the scenario order, which each trial then permutes
    (:func:`lay_out`). Both engines lay out a point through this function.

    Parameters
    ----------
    params : Params
        The point: its ``state_units``, ``layout`` and ``layout_seed``.
    """
    if params.layout == "leaf":
        return leaf_layout(params.state_units)
    if params.layout == "fixed":
        return fixed_order(params.state_units, params.layout_seed)
    return list(params.state_units)


def lay_out(params: Params, rng: TrialRandom) -> np.ndarray:
    """The state units as placed around the circle for one trial.

    ``shuffled`` draws a Fisher-Yates permutation of the scenario order from the
    trial's stream, *before* anything else in the trial: for ``i`` from ``N-1``
    down to 1, ``j = rng.below(i + 1)``, swap ``i`` and ``j``. Every other
    layout is :func:`base_units` and draws nothing.

    Parameters
    ----------
    params : Params
        The point.
    rng : TrialRandom
        The trial's stream (drawn from only under ``shuffled``).
    """
    units = base_units(params)
    if params.layout == "shuffled":
        _fisher_yates(units, rng)
    return np.asarray(units, dtype=np.float64)


@dataclass
class Robot:
    """One robot: a finite-state machine with timed states (Fig. 7).

    ``timer`` counts the steps spent in the current state, the current step
    included; the transition happens in the step in which it reaches the
    state's duration (W: ``w_time``), and the new state's count starts with the
    next step.

    Attributes
    ----------
    index : int
        The robot's number, from 0; robots act in this order within a step.
    release_step : int
        The step at which it is released, in S (``index * release_interval``).
    state : State
        Its state now.
    timer : int
        Steps spent in ``state``, the current one included.
    target : int
        The chosen object, from the decision until back in S; -1 when none.
    """

    index: int
    release_step: int
    state: State = State.OFF
    timer: int = 0
    #: the chosen object, from the decision until back in S; -1 when none
    target: int = -1

    def enter(self, state: State) -> None:
        """Change to ``state``, whose count of steps starts afresh.

        Parameters
        ----------
        state : State
            The new state.
        """
        self.state = state
        self.timer = 0


@dataclass(frozen=True)
class TrialResult:
    """The outcome of one trial (MODEL.md section 6).

    Attributes
    ----------
    success : bool
        At least ``n0`` robots worked at once at a best object within ``time_limit``.
    time : int or None
        Time consumption ``t + 1`` of the step ``t`` that completed the task;
        None on failure.
    finished_at : int
        Index (as laid out) of the object the swarm finished at, -1 on failure.
        If several best objects complete in the same step, the lowest index.
    state_units : tuple of float
        The state units as laid out for this trial.
    draws : int
        How many 64-bit random draws the trial used.
    """

    success: bool
    time: int | None
    finished_at: int
    state_units: tuple[float, ...]
    draws: int = 0

    @property
    def finished_unit(self) -> float | None:
        """State unit of the object finished at (None on failure)."""
        return self.state_units[self.finished_at] if self.finished_at >= 0 else None

    def to_dict(self) -> dict:
        """The outcome as JSON-ready values (``simulate --json``); ``finished_at`` is None on failure."""
        return {
            "success": self.success,
            "time": self.time,
            "finished_at": self.finished_at if self.finished_at >= 0 else None,
            "finished_unit": self.finished_unit,
            "state_units": list(self.state_units),
        }


@dataclass
class TrialBatch:
    """Outcomes of consecutive trials ``first, first + 1, ...`` of one point.

    Attributes
    ----------
    first : int
        Index of the first trial.
    success : ndarray of bool
    time : ndarray of int64
        Time consumption, -1 on failure.
    finished_at : ndarray of int64
        Object index (as laid out in that trial), -1 on failure.
    finished_unit : ndarray of float64
        State unit of that object, NaN on failure (meaningful across trials
        even when the layout is shuffled).
    """

    first: int
    success: np.ndarray
    time: np.ndarray
    finished_at: np.ndarray
    finished_unit: np.ndarray

    @classmethod
    def empty(cls, trials: int, first: int = 0) -> "TrialBatch":
        """A batch of ``trials`` failed trials, to be filled in.

        Parameters
        ----------
        trials : int
            How many trials.
        first : int
            Index of the first.
        """
        return cls(
            first,
            np.zeros(trials, dtype=bool),
            np.full(trials, -1, dtype=np.int64),
            np.full(trials, -1, dtype=np.int64),
            np.full(trials, np.nan, dtype=np.float64),
        )

    def record(self, k: int, result: "TrialResult") -> None:
        """Fill in trial ``k`` of the batch (counted from ``first``) from one trial's result.

        Parameters
        ----------
        k : int
            The trial's place in the batch.
        result : TrialResult
            What the trial gave; a failure leaves the batch's failed entry.
        """
        self.success[k] = result.success
        if result.success:
            self.time[k] = result.time
            self.finished_at[k] = result.finished_at
            self.finished_unit[k] = result.finished_unit

    def __len__(self) -> int:
        return self.success.size

    @classmethod
    def concat(cls, batches: list["TrialBatch"]) -> "TrialBatch":
        """Join batches of consecutive trials (in any order) into one.

        Parameters
        ----------
        batches : list of TrialBatch
            Batches that, sorted by ``first``, follow each other without gap or
            overlap (else ``ValueError``).
        """
        batches = sorted(batches, key=lambda b: b.first)
        for a, b in zip(batches, batches[1:]):
            if a.first + len(a) != b.first:
                raise ValueError("batches are not consecutive")
        return cls(
            batches[0].first if batches else 0,
            np.concatenate([b.success for b in batches]),
            np.concatenate([b.time for b in batches]),
            np.concatenate([b.finished_at for b in batches]),
            np.concatenate([b.finished_unit for b in batches]),
        )

    def equals(self, other: "TrialBatch") -> bool:
        """Trial-for-trial identical outcomes.

        Parameters
        ----------
        other : TrialBatch
            The batch to compare with (NaN units compare equal).
        """
        return (
            self.first == other.first
            and np.array_equal(self.success, other.success)
            and np.array_equal(self.time, other.time)
            and np.array_equal(self.finished_at, other.finished_at)
            and np.array_equal(self.finished_unit, other.finished_unit, equal_nan=True)
        )
