"""The leaf: its outline, its K edge sectors, and the room on each sector's edge.

The leaf is an ellipse with semi-axes ``a`` (along x) and ``b`` centred at the
origin (a circle when they are equal). Sector ``i`` of ``K`` spans the polar
angles ``2 pi (i +- 1/2) / K``, so its middle lies at ``phi_i = 2 pi i / K``,
where the model puts object ``i`` and where every rule's geometry (rvb's
nearest object) expects it.

Room (*capacity emerges from geometry*): a gripping robot takes
``footprint = 2 robot_radius + grip_gap`` of the edge, so a sector whose edge
is ``L`` long has ``floor(L / footprint)`` slots, spread evenly along it. On an
ellipse the sectors' edges differ in length, and so does their room. A robot
grips a slot with its gripper on the edge: its centre stands
``robot_radius + gripper_reach`` inside, along the edge's inward normal.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

#: Points per sector used to measure the edge's length (the error is far below a millimetre).
ARC_SAMPLES = 65


def radius_at(a: float, b: float, phi: np.ndarray | float) -> np.ndarray:
    """The ellipse's distance from its centre in the polar direction ``phi``."""
    return a * b / np.hypot(b * np.cos(phi), a * np.sin(phi))


@dataclass(frozen=True)
class Leaf:
    """The leaf's geometry for one parameter set (built by :func:`leaf_of`).

    Attributes
    ----------
    a, b : float
        Semi-axes (m).
    sectors : int
        ``K``.
    arc : tuple of float
        Each sector's edge length (m).
    slots : tuple of int
        Each sector's room: robots that can grip it side by side.
    slot_goal : ndarray, shape (K, S, 2)
        Where a gripping robot's centre stands at each slot (NaN past a
        sector's room; ``S`` is the largest room).
    slot_edge : ndarray, shape (K, S, 2)
        The slot's point on the edge.
    middle_goal : ndarray, shape (K, 2)
        Where a robot's centre stands with its gripper at the middle of the sector's edge.
    middle_edge : ndarray, shape (K, 2)
        The middle of each sector's edge.
    """

    a: float
    b: float
    sectors: int
    arc: tuple
    slots: tuple
    slot_goal: np.ndarray
    slot_edge: np.ndarray
    middle_goal: np.ndarray
    middle_edge: np.ndarray

    def outline(self, points: int = 240) -> np.ndarray:
        """The outline as ``points`` (x, y) rows, counterclockwise from sector 0's middle."""
        t = 2 * math.pi * np.arange(points) / points
        return np.column_stack([self.a * np.cos(t), self.b * np.sin(t)])

    def boundaries(self) -> np.ndarray:
        """The (x, y) points where the sectors meet on the edge, shape (K, 2): before sector ``i``'s middle."""
        phi = 2 * math.pi * (np.arange(self.sectors) - 0.5) / self.sectors
        r = radius_at(self.a, self.b, phi)
        return np.column_stack([r * np.cos(phi), r * np.sin(phi)])

    def outside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where a point is on or beyond the edge."""
        return (x / self.a) ** 2 + (y / self.b) ** 2 >= 1.0


def _normal(a: float, b: float, p: np.ndarray) -> np.ndarray:
    """Outward unit normals of the ellipse at edge points ``p`` (rows x, y)."""
    n = np.column_stack([p[:, 0] / a**2, p[:, 1] / b**2])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@functools.lru_cache(maxsize=256)
def _leaf(a: float, b: float, sectors: int, footprint: float, inset: float, count: int | None) -> Leaf:
    k = np.arange(sectors)
    half = math.pi / sectors
    arcs, rooms, edges = [], [], []
    for i in range(sectors):
        phi = 2 * math.pi * i / sectors + np.linspace(-half, half, ARC_SAMPLES)
        r = radius_at(a, b, phi)
        pts = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
        seg = np.hypot(*np.diff(pts, axis=0).T)
        along = np.concatenate([[0.0], np.cumsum(seg)])
        arcs.append(float(along[-1]))
        room = int(math.floor(along[-1] / footprint + 1e-9)) if count is None else count
        rooms.append(room)
        edges.append((pts, along))
    width = max(rooms) if rooms else 0
    slot_edge = np.full((sectors, max(width, 1), 2), np.nan)
    for i, (pts, along) in enumerate(edges):
        n = rooms[i]
        if n <= 0:
            continue
        # slots spread evenly along the edge, each in the middle of its share
        s = (np.arange(n) + 0.5) * along[-1] / n
        slot_edge[i, :n, 0] = np.interp(s, along, pts[:, 0])
        slot_edge[i, :n, 1] = np.interp(s, along, pts[:, 1])
    slot_goal = np.full_like(slot_edge, np.nan)
    for i in range(sectors):
        n = rooms[i]
        if n > 0:
            e = slot_edge[i, :n]
            slot_goal[i, :n] = e - inset * _normal(a, b, e)
    phi = 2 * math.pi * k / sectors
    r = radius_at(a, b, phi)
    middle_edge = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    middle_goal = middle_edge - inset * _normal(a, b, middle_edge)
    for arr in (slot_edge, slot_goal, middle_edge, middle_goal):
        arr.setflags(write=False)
    return Leaf(a, b, sectors, tuple(arcs), tuple(rooms), slot_goal, slot_edge, middle_goal, middle_edge)


def leaf_of(params, sectors: int | None = None) -> Leaf:
    """The leaf of an :class:`~weaverbots.embodied.config.EmbodiedParams` (cached).

    In the ideal configuration robots take no room: every sector has
    ``capacity`` slots (all at its middle; 0 means as many as there are robots).
    ``sectors``: the same leaf and robots cut into this many sectors instead
    of one per object (how a robot would fit another cut).
    """
    sectors = params.n_objects if sectors is None else sectors
    if params.ideal:
        count = params.capacity if params.capacity else params.robots
        return _leaf(params.leaf_a, params.leaf_b, sectors, 1.0, 0.0, count)
    return _leaf(params.leaf_a, params.leaf_b, sectors, params.footprint,
                 params.robot_radius + params.gripper_reach, None)
