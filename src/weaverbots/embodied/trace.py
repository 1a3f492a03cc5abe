"""What one embodied trial did: its events, and (for the views) where every robot was, frame by frame.

A :class:`Recorder` is handed to a trial (:func:`weaverbots.embodied.engine.trace_trial`);
it keeps every transition as an :class:`Event` and, when asked for frames,
the robots' poses every ``frame_ticks`` physics steps, including the stretches
the trial skipped because nothing moved (robots scanning turn on the spot
there, so their headings are filled in as the turn goes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

#: Event kinds, in the words of the state machine.
RELEASE, CHOOSE, DRIVE, ROOM, FULL, JOIN, GIVE_UP, HOME, STUCK = (
    "release", "choose", "drive", "room", "full", "join", "give_up", "home", "stuck")


class Event(NamedTuple):
    """One transition: at physics step ``tick``, robot ``robot`` did ``kind`` at ``sector`` (-1: none)."""

    tick: int
    robot: int
    kind: str
    sector: int


@dataclass
class EmbodiedTrace:
    """One embodied trial, recorded.

    Frame ``f`` is the world after the transitions of physics step
    ``ticks[f]``, at ``times[f]`` seconds.

    Attributes
    ----------
    params : EmbodiedParams
    state_units : ndarray, shape (K,)
        As laid out.
    ticks : ndarray of int64, shape (F,)
    times : ndarray of float64, shape (F,)
    state : ndarray of uint8, shape (F, R)
        :class:`~weaverbots.model.State` codes (0: not yet released).
    target : ndarray of int16, shape (F, R)
        The chosen sector, -1 when none.
    x, y, heading : ndarray of float64, shape (F, R)
        Poses (m, radians); NaN before release.
    occupancy : ndarray of int32, shape (F, K)
        ``N_i``: robots gripping each sector.
    value : ndarray of float64, shape (F, K)
        ``V_i = U_i N_i``, the heights (state units).
    events : list of Event
    result : TrialResult
    seed, trial : int
    """

    params: object
    state_units: np.ndarray
    ticks: np.ndarray
    times: np.ndarray
    state: np.ndarray
    target: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    occupancy: np.ndarray
    value: np.ndarray
    events: list = field(default_factory=list)
    result: object = None
    seed: int = 0
    trial: int = 0
    physics_steps: int = 0
    #: the leaf's geometry (:class:`weaverbots.embodied.geometry.Leaf`), for the views
    leaf: object = None

    @property
    def steps(self) -> int:
        """Frames (the views' time axis)."""
        return int(self.ticks.size)

    def timer(self) -> np.ndarray:
        """Whole model steps each robot has spent in its current state, at every frame (the views' table)."""
        k = self.params.ticks_per_step
        since = np.zeros(self.state.shape, dtype=np.int64)
        start = np.zeros(self.state.shape[1], dtype=np.int64)
        for f in range(self.state.shape[0]):
            if f:
                changed = (self.state[f] != self.state[f - 1]) | (self.target[f] != self.target[f - 1])
                start[changed] = self.ticks[f]
            since[f] = (self.ticks[f] - start) // k
        return since


class Recorder:
    """Collects a trial's events, and its frames when ``frame_ticks`` is given."""

    def __init__(self, frame_ticks: int | None = None):
        self.events: list[Event] = []
        self.frame_ticks = frame_ticks
        self._next = 0
        self._rows: list[tuple] = []

    def event(self, tick: int, robot: int, kind: str, sector: int = -1) -> None:
        self.events.append(Event(tick, robot, kind, sector))

    def frames_until(self, tick: int, run) -> None:
        """Record every frame due at or before ``tick`` (the world unchanged since the last transition)."""
        if self.frame_ticks is None:
            return
        while self._next <= tick:
            self._rows.append(run.snapshot(self._next))
            self._next += self.frame_ticks

    def finish(self, run, result, last_tick: int) -> EmbodiedTrace:
        if self.frame_ticks is not None and (not self._rows or self._rows[-1][0] < last_tick):
            self._rows.append(run.snapshot(last_tick))
        cols = list(zip(*self._rows)) if self._rows else [[]] * 8
        R, K = run.p.robots, run.units.size
        shape = lambda w: (len(self._rows), w)  # noqa: E731
        ticks = np.asarray(cols[0], dtype=np.int64)
        return EmbodiedTrace(
            params=run.p, state_units=run.units, ticks=ticks, times=ticks * run.p.dt,
            state=np.asarray(cols[1], dtype=np.uint8).reshape(shape(R)),
            target=np.asarray(cols[2], dtype=np.int16).reshape(shape(R)),
            x=np.asarray(cols[3], dtype=np.float64).reshape(shape(R)),
            y=np.asarray(cols[4], dtype=np.float64).reshape(shape(R)),
            heading=np.asarray(cols[5], dtype=np.float64).reshape(shape(R)),
            occupancy=np.asarray(cols[6], dtype=np.int32).reshape(shape(K)),
            value=np.asarray(cols[7], dtype=np.float64).reshape(shape(K)),
            events=self.events, result=result, physics_steps=run.physics_steps, leaf=run.leaf)


def scan_heading(start: float, started: int, tick: int, scan_ticks: int) -> float:
    """A scanning robot's heading ``tick - started`` physics steps into its full turn."""
    return start + 2.0 * math.pi * min(max(tick - started, 0), scan_ticks) / scan_ticks
