"""What the views draw, computed from a :class:`~weaverbots.engines.reference.Trace`.

Pure NumPy, no matplotlib, so it is cheap to test: the behaviour chart's bars
(:func:`behaviour_segments`), the completion mark (:func:`completion`), the
lane of each waiting robot at its object (:func:`wait_slots`) and the robots'
positions in the working zone (:func:`robot_positions`), which the GIF/MP4
animation draws and the HTML view recomputes in JavaScript (the browser test
holds the two together); and, for a rule with memory, what each robot
remembers (:func:`memory_columns`, the HTML view's extra table columns).

Time convention: row ``t`` of a trace is the situation at the *end* of step
``t``; a segment covering rows ``start .. stop - 1`` is drawn over
``[start, stop)`` on the time axis, so a trial that completes in step ``t``
ends at ``x = t + 1``, its time consumption.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import STATE_LETTERS, State

#: Radius (zone radius = 1) at which the first robot waiting at an object stands.
WAIT_RADIUS = 0.86
#: Radial spacing of further robots at the same object (shrunk if many fit).
SLOT_SPACING = 0.075
#: Radius of the ring at the centre where scanning robots stand.
SCAN_RADIUS = 0.1
#: Sideways offset of the forward (+) and backward (-) lanes, as a fraction of
#: half the angle between two objects, so outgoing and returning robots do not overlap.
LANE_OFFSET = 0.3


@dataclass(frozen=True)
class Segment:
    """A stretch of consecutive steps in which one robot does one thing.

    Attributes
    ----------
    robot : int
        Robot index (0-based, release order).
    state : str
        ``"S"``, ``"F"``, ``"W"`` or ``"B"``.
    target : int
        The object it moves to, works at or leaves; -1 in S.
    start, stop : int
        Rows ``start .. stop - 1`` of the trace (steps), drawn over ``[start, stop)``.
    slot : int
        For W: the lane within the object's row (0 = first robot there), so
        robots waiting together are stacked, not overdrawn; 0 otherwise.
    """

    robot: int
    state: str
    target: int
    start: int
    stop: int
    slot: int = 0

    @property
    def length(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class Completion:
    """Where and when a successful trial completed.

    Attributes
    ----------
    step : int
        The step ``t`` in which ``n0`` robots were first at a best object.
    time : int
        Time consumption, ``step + 1``.
    target : int
        The object the swarm finished at.
    robots : tuple of int
        The robots working there at the end of that step.
    """

    step: int
    time: int
    target: int
    robots: tuple[int, ...]


def behaviour_segments(trace) -> list[Segment]:
    """Run-length encode each robot's (state, target) over the trace's rows.

    Off-field rows (before release) give no segment. Waiting segments get a
    ``slot``: at each object, in order of arrival (ties by robot index), the
    lowest lane not taken by a robot still waiting there.

    Returns
    -------
    list of Segment
        Sorted by start, then robot.
    """
    state = np.asarray(trace.state)
    target = np.asarray(trace.target)
    T, R = state.shape
    raw: list[list] = []
    for r in range(R):
        s, g = state[:, r], target[:, r]
        if T == 0:
            continue
        # a new segment wherever the state or the target changes
        change = np.flatnonzero((s[1:] != s[:-1]) | (g[1:] != g[:-1])) + 1
        starts = np.concatenate(([0], change))
        stops = np.concatenate((change, [T]))
        for a, b in zip(starts.tolist(), stops.tolist()):
            code = int(s[a])
            if code == State.OFF:
                continue
            raw.append([r, STATE_LETTERS[code], int(g[a]) if code != State.S else -1, a, b, 0])
    raw.sort(key=lambda x: (x[3], x[0]))
    busy: dict[int, list[int]] = {}  # object -> stop row of the robot in each lane
    for seg in raw:
        if seg[1] != "W":
            continue
        lanes = busy.setdefault(seg[2], [])
        for k, stop in enumerate(lanes):
            if stop <= seg[3]:
                lanes[k] = seg[4]
                seg[5] = k
                break
        else:
            lanes.append(seg[4])
            seg[5] = len(lanes) - 1
    return [Segment(*x) for x in raw]


def completion(trace) -> Completion | None:
    """The completion of a successful trial, None for a failed one."""
    res = trace.result
    if res is None or not res.success:
        return None
    step = int(res.time) - 1
    k = int(res.finished_at)
    row_s, row_g = np.asarray(trace.state)[step], np.asarray(trace.target)[step]
    robots = tuple(int(r) for r in np.flatnonzero((row_s == State.W) & (row_g == k)))
    return Completion(step, int(res.time), k, robots)


def best_objects(trace) -> list[int]:
    """Indices (as laid out) of the objects with the largest state unit."""
    u = np.asarray(trace.state_units)
    return [int(i) for i in np.flatnonzero(u == u.max())] if u.size else []


def wait_slots(trace, segments: list[Segment] | None = None) -> np.ndarray:
    """Lane of each robot at its object at every row: int16 array (T, R), -1 unless in W."""
    T, R = np.asarray(trace.state).shape
    slots = np.full((T, R), -1, dtype=np.int16)
    for seg in segments if segments is not None else behaviour_segments(trace):
        if seg.state == "W":
            slots[seg.start:seg.stop, seg.robot] = seg.slot
    return slots


def object_angles(n: int) -> np.ndarray:
    """Drawing angle (radians, counterclockwise from +x) of each object.

    The paper places object ``i`` at ``360 i / N`` degrees; the views turn the
    circle so that object 0 is at the bottom, which puts the ``leaf`` layout's
    tip (the middle index) at the top, like a leaf seen tip up.
    """
    return -math.pi / 2 + 2 * math.pi * np.arange(n) / max(n, 1)


def slot_spacing(max_slots: int) -> float:
    """Radial spacing of waiting robots, shrunk so that ``max_slots`` fit inside the zone."""
    return min(SLOT_SPACING, 0.6 / max(max_slots, 1))


def robot_positions(trace, slots: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each robot's position in the working zone (radius 1) at every row.

    * S: on a small ring at the centre (angle by robot index);
    * F: on the object's outgoing lane, radius rising as ``(timer + 1) / (f_time + 1)``
      of the way to the waiting place;
    * W: at the object, radially stacked by :func:`wait_slots`;
    * B: on the returning lane, radius falling as ``1 - (timer + 1) / (b_time + 1)``;
    * off the field: NaN.

    Returns
    -------
    x, y : ndarray of float64, shape (T, R)
    """
    state = np.asarray(trace.state)
    timer = np.asarray(trace.timer, dtype=np.float64)
    target = np.asarray(trace.target)
    T, R = state.shape
    p = trace.params
    n = len(trace.state_units)
    if slots is None:
        slots = wait_slots(trace)
    max_slots = int(slots.max()) + 1 if slots.size and slots.max() >= 0 else 1
    spacing = slot_spacing(max_slots)
    ang = object_angles(n)
    lane = LANE_OFFSET * math.pi / max(n, 1)
    phi = np.where(target >= 0, ang[np.clip(target, 0, None)], 0.0)
    rad = np.full((T, R), np.nan)
    theta = np.zeros((T, R))

    s = state == State.S
    rad[s] = SCAN_RADIUS
    theta[s] = np.broadcast_to(2 * math.pi * np.arange(R) / max(R, 1), (T, R))[s]
    f = state == State.F
    rad[f] = WAIT_RADIUS * (timer[f] + 1) / (p.f_time + 1)
    theta[f] = phi[f] + lane
    w = state == State.W
    rad[w] = WAIT_RADIUS - spacing * slots[w]
    theta[w] = phi[w]
    b = state == State.B
    rad[b] = WAIT_RADIUS * (1 - (timer[b] + 1) / (p.b_time + 1))
    theta[b] = phi[b] - lane
    return rad * np.cos(theta), rad * np.sin(theta)


def frame_steps(steps: int, max_frames: int) -> np.ndarray:
    """The rows an animation shows: every row if they fit, else evenly subsampled.

    The last row (the completion, or the time limit) is always included.
    """
    if steps <= 0:
        return np.zeros(0, dtype=np.int64)
    if max_frames < 1:
        max_frames = 1
    if steps <= max_frames:
        return np.arange(steps)
    stride = math.ceil(steps / max_frames)
    rows = np.arange(0, steps, stride)
    if rows[-1] != steps - 1:
        rows = np.append(rows[: max_frames - 1], steps - 1)
    return rows


def value_scale(trace) -> tuple[float, float]:
    """``(scale, threshold)`` for drawing values: the completion threshold
    ``n0 * max U``, and the value that fills a bar or axis.

    The scale is the largest value reached, raised to the threshold when that
    is within reach (at most 1.5 times higher); a threshold far out of reach
    (``n0`` above the swarm) would flatten everything else.
    """
    value = np.asarray(trace.value)
    vmax = float(value.max()) if value.size else 0.0
    units = np.asarray(trace.state_units)
    thr = float(trace.params.n0 * units.max()) if units.size else 0.0
    scale = max(thr, vmax) if (vmax == 0 or thr <= 1.5 * vmax) else vmax
    return max(scale, 1e-9), thr


def outcome_text(trace) -> str:
    """``success at step 109 (time 110), object 7 (U=8), robots 1, 6, 7`` or the failure."""
    c = completion(trace)
    if c is None:
        return f"not finished within time_limit={trace.params.time_limit} steps"
    u = trace.state_units[c.target]
    who = ", ".join(str(r) for r in c.robots)
    return f"success: time {c.time} (step {c.step}), object {c.target} (U={float(u):g}), robots {who}"


def memory_columns(trace) -> tuple[list[str], np.ndarray] | None:
    """A memory rule's shown numbers: their names and a ``(T, R, M)`` array; None without memory.

    The names are what the rule's :meth:`~weaverbots.rules.memory.MemoryRule.display`
    gives (the adaptive rules: ``Ke``, the Ke of the robot's last decision,
    -1 when it went to a random unlifted object; and ``k``, ``fails`` or
    ``standout`` where the rule uses them).
    """
    memory = getattr(trace, "memory", None)
    if not memory or not memory[0]:
        return None
    names = list(memory[0][0])
    return names, np.array([[[r[n] for n in names] for r in step] for step in memory], dtype=np.float64)
