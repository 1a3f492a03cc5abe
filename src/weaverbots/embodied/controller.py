"""The drive controller: a driving robot's wheel speeds from what its sensors tell it.

Each control step (one physics step), every robot in F or B is given wheel
speeds from its own sensing only: where its goal is (it knows its trip's
direction and counts its wheels' turns), and the nearest other robot its
obstacle sensor sees in the direction it moves. One robot, one call, as a
robot's firmware runs it (the shape of an ARGoS or Kilombo controller).

Steering: the robot faces its goal (in B it keeps its back to it and drives
backward); ``omega = K_HEADING * error``, capped at the fastest turn, and it
drives only as fast as the error's cosine allows (off course, it turns first).

Speed: at most ``wheel_speed``, at most ``sqrt(2 wheel_accel d)`` (so it can
brake to a stop at the goal ``d`` away), and at most ``d / dt`` (so it does
not step past it).

Reactive avoidance, stated simply: the obstacle sensor sees the other
robots within ``avoid_range`` of contact on the side the robot drives to. If
its straight way to the goal would pass one closer than contact plus
``CLEARANCE``, it steers along the tangent that passes the nearest such at
that distance, on the side nearer its way (to its right when it is within
``SIDE_ANGLE_DEG`` of head on, so two robots meeting head on both keep right
and pass). The nearest within ``CONE`` degrees of the direction of motion
slows it in proportion to the gap left, and stops it at contact. Steering
along the tangent, not merely away, keeps the turn toward the goal and the
turn away from balancing into a standstill, and never presses into the
robot being passed.

The wheel speeds ``v -+ omega wheel_base / 2`` are scaled into
``+-wheel_speed`` and then changed by at most ``wheel_accel dt`` per step:
that is the differential drive the body then follows (:mod:`.world`).

Why plain floats and not NumPy arrays over the robots: at these sizes (a few
robots driving, a dozen or so on the field) NumPy's cost per call is all
there is. The same law over arrays, measured while this was written, took
1.3 ms a step for 3 driving robots among 12, against 43 microseconds on floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Heading gain (1/s): at the default physics step, an error is corrected in one step.
K_HEADING = 4.0
#: Half-angle (degrees) of the obstacle sensor's view along the direction of motion.
CONE = 40.0
#: Room (m) a robot passing another leaves beyond contact.
CLEARANCE = 0.01
#: Degrees (between its way and an obstacle's direction) under which a robot passes on its right.
SIDE_ANGLE_DEG = 5.0
_COS_CONE = math.cos(math.radians(CONE))
_SIN_SIDE = math.sin(math.radians(SIDE_ANGLE_DEG))
_PI, _TWO_PI = math.pi, 2.0 * math.pi


def wrap(angle: float) -> float:
    """An angle into ``[-pi, pi)``."""
    return (angle + _PI) % _TWO_PI - _PI


@dataclass(frozen=True)
class Drive:
    """The numbers the controller uses, taken once from the parameters."""

    vmax: float
    dt: float
    accel2: float  #: 2 wheel_accel
    step: float  #: wheel_accel dt: the largest change of a wheel's speed in one step
    wmax: float  #: fastest turn (rad/s)
    half: float  #: wheel_base / 2
    contact: float  #: 2 robot_radius: centre distance at contact
    avoid: float  #: avoid_range
    reach: float  #: contact + avoid_range: the obstacle sensor's reach, from centre to centre
    clear: float  #: contact + CLEARANCE: how close a robot passes another, from centre to centre

    @classmethod
    def of(cls, p) -> "Drive":
        contact = 2.0 * p.robot_radius
        return cls(p.wheel_speed, p.dt, 2.0 * p.wheel_accel, p.wheel_accel * p.dt, p.wheel_turn_rate,
                   0.5 * p.wheel_base, contact, p.avoid_range, contact + p.avoid_range, contact + CLEARANCE)


def wheel_speeds(c: Drive, x: float, y: float, th: float, gx: float, gy: float, reverse: bool,
                 vl: float, vr: float, ox: list, oy: list, skip) -> tuple[float, float, float, bool]:
    """One driving robot's wheel speeds for this step, and what its obstacle sensor sees.

    Parameters
    ----------
    c : Drive
    x, y, th : float
        The robot's pose.
    gx, gy : float
        Its goal (where its centre is to stop).
    reverse : bool
        Driving backward (B).
    vl, vr : float
        Its wheel speeds now.
    ox, oy : list of float
        Every robot's position (NaN for one not on the field).
    skip : container of int
        Indices its avoidance does not react to (itself among them).

    Returns
    -------
    vl, vr : float
        The new wheel speeds.
    front : float
        The free distance to the nearest robot ahead, within ``CONE`` degrees
        of the direction of motion (inf: none within reach).
    seen : bool
        Whether the sensor sees any robot within reach on the side it drives to.
    """
    dx, dy = gx - x, gy - y
    d = math.hypot(dx, dy)
    move = th + _PI if reverse else th  # the direction it drives in
    mx, my = math.cos(move), math.sin(move)
    if d > 0.0:  # the direction it wants to drive in
        wx, wy = dx / d, dy / d
    else:
        wx, wy = mx, my
    speed = c.vmax
    brake = math.sqrt(c.accel2 * d)
    if brake < speed:
        speed = brake
    if d / c.dt < speed:
        speed = d / c.dt

    # the obstacle sensor: robots within reach on the side it drives to
    reach, contact, clear = c.reach, c.contact, c.clear
    front = way = math.inf  # the nearest gap ahead, and to the nearest robot in its way
    seen = False
    ux = uy = way_d = 0.0
    j = -1
    for ojx, ojy in zip(ox, oy):
        j += 1
        rx = ojx - x
        if not -reach < rx < reach:  # (NaN, a robot not yet on the field, fails too)
            continue
        ry = ojy - y
        if not -reach < ry < reach or j in skip:
            continue
        ahead = rx * mx + ry * my
        if ahead <= 0.0:
            continue
        dist = math.hypot(rx, ry)
        if dist >= reach:
            continue
        seen = True
        g = dist - contact
        if g < front and ahead >= _COS_CONE * dist:
            front = g
        # in its way: the way to the goal passes closer than contact (plus CLEARANCE) to it
        if g < way and rx * wx + ry * wy > 0.0 and abs(rx * wy - ry * wx) < clear:
            way, ux, uy, way_d = g, rx / dist, ry / dist, dist
    if way < math.inf:
        # pass it along the tangent (at clear from its centre), on the side nearer its way; head on, keep right
        st = clear / way_d if way_d > clear else 1.0
        ct = math.sqrt(1.0 - st * st)
        if ux * wy - uy * wx <= _SIN_SIDE:
            st = -st
        wx, wy = ux * ct - uy * st, uy * ct + ux * st
    if front < math.inf:  # a robot in front: slow down, and stop at contact
        speed *= front / c.avoid if front > 0.0 else 0.0

    cos_err = mx * wx + my * wy
    err = math.atan2(mx * wy - my * wx, cos_err)
    v = speed * cos_err if cos_err > 0.0 else 0.0
    if reverse:
        v = -v
    w = K_HEADING * err
    w = c.wmax if w > c.wmax else -c.wmax if w < -c.wmax else w

    wl, wr = v - w * c.half, v + w * c.half
    al, ar = abs(wl), abs(wr)
    over = al if al > ar else ar
    if over > c.vmax:
        wl, wr = wl * c.vmax / over, wr * c.vmax / over
    s = c.step
    dl, dr = wl - vl, wr - vr
    vl += s if dl > s else -s if dl < -s else dl
    vr += s if dr > s else -s if dr < -s else dr
    return vl, vr, front, seen


def turn_time(angle: float, p) -> float:
    """Seconds to turn on the spot through ``angle`` radians, from rest to rest.

    Both wheels accelerate at ``wheel_accel`` (the turn at ``2 wheel_accel /
    wheel_base`` rad/s^2) up to the fastest turn: a triangular or trapezoidal
    profile.
    """
    a = abs(angle)
    alpha = 2.0 * p.wheel_accel / p.wheel_base
    wmax = p.wheel_turn_rate
    if a <= wmax * wmax / alpha:
        return 2.0 * math.sqrt(a / alpha)
    return a / wmax + wmax / alpha
