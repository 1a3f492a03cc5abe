"""The embodied trial: the model's state machine made physical, event by event, physics only while robots drive.

Time is counted in physics steps (*ticks*) of ``dt`` seconds; a model step is
``ticks_per_step`` of them. Each robot is in one of the model's states:

* **S** (scan): released at ``r * release_interval`` steps (put at the free
  place nearest to the centre), or back from B, the robot turns once on the
  spot at ``scan_rate``; its height sensor reads each sector as the heading
  passes it (:mod:`.sensors`). At the end of the turn the sensor model gives
  the rule its values and **the rule chooses**: the very rule object the
  discrete engines call (built in, adaptive, or a user's), with the model's
  events for a rule with memory. A choice that is not a sector's index is an error.
* **F** (forward): it turns on the spot to face the chosen sector's middle
  (timed from its wheels' speed and acceleration), then drives there
  (:mod:`.controller`, with reactive avoidance; :mod:`.world`, the physics).
  At ``approach_distance`` from its goal it measures the sector's free length:
  it takes the free slot nearest to it and drives there, and *arrives* when
  its gripper reaches the edge; with no free slot it turns back (the model's
  ``full``). A trip with no progress for ``stuck_time`` is turned back too.
* **W** (wait): it grips and lifts; the sector's height is ``U_i N_i``. It
  gives up after ``w_time`` steps (or the wait its rule set, for a rule with
  memory), and goes to B.
* **B** (back): it reverses toward the centre, and scans again where it stops:
  within ``home_radius`` of the centre, within twice that when a robot behind
  blocks it, or wherever it is stuck.

Within a tick, transitions happen robot by robot in index order (as in the
model); after them come ``reset_wait`` and the memory rules' ``others_join``,
then the completion test: ``n0`` robots gripping a best sector (``U_i == max
U``) end the trial, whose time consumption in model steps is ``ceil(tick /
ticks_per_step)``. A trial not complete at ``time_limit`` steps fails.

Nothing moves while no robot drives (robots in S and W stand still, and a
turn on the spot moves nothing a disc could touch), so the trial jumps from
one timed event to the next and steps the physics only while someone is in
F's drive or in B.

Randomness (``docs/embodied.md``, "Randomness"): the trial's own stream, as
in the discrete engines: first the ``shuffled`` layout, then at every scan's
end, in tick order and robot order within a tick, the sensor model's draws
and then the rule's. The physics draws nothing: a trial run again gives the
same trajectory, bit for bit.
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numpy as np

from ..errors import ParameterError, RuleError
from ..model import TrialBatch, TrialResult, lay_out
from ..rng import PointSeed, TrialRandom, point_seed_of, resolve_point_seed, trial_key
from ..rules import registry
from ..rules.memory import TrialMemory, memory_of
from . import trace as tr
from .config import EmbodiedParams
from .controller import Drive, turn_time, wheel_speeds, wrap
from .geometry import leaf_of
from .sensors import Scan, perceived, sensor_model
from .world import World

#: The model's state codes (:class:`weaverbots.model.State`), as plain ints on the hot path.
OFF, S, F, W, B = 0, 1, 2, 3, 4
#: "No event due".
NEVER = 1 << 62
#: A robot arrives when its centre is this close to its goal (m).
ARRIVE_TOL = 0.01
#: Getting this much closer to the goal (m) counts as progress (stuck detection).
PROGRESS = 0.01
#: Free distance (m) to a robot behind at which a robot going back counts as blocked.
BLOCKED_GAP = 0.02
#: Clearance (m) between a released robot and the robots already on the field.
RELEASE_CLEARANCE = 0.005
#: A robot cruises (see Trial._cruise) with its wheels within this fraction of full speed ...
CRUISE_WHEELS = 0.01
#: ... and its heading within this many radians of its goal.
CRUISE_ERROR = 0.01
#: "Never", in steps.
_FAR = 1 << 30
#: F's parts: turning to face the sector, driving to its middle, driving to the slot it took.
TURN, APPROACH, TO_SLOT = 0, 1, 2
#: What a drive signals: an arrival of some kind, a trip given up.
_ARRIVED, _STUCK = 1, 2


def _meet(dist: float, ahead: float, reach: float, run: float) -> int:
    """Steps before a robot driving straight ``run`` a step could have another within ``reach``.

    The other is ``dist`` away, ``ahead`` of it along its path, and may go
    anywhere at the same top speed: after ``s`` metres of our robot's path it
    is within ``s`` of where it was, so it can be within ``reach`` once
    ``|q - s m| - s < reach``, first at ``s = (dist^2 - reach^2) / (2 (ahead + reach))``
    (never when it is that far behind).
    """
    if dist <= reach:
        return 0
    if ahead + reach <= 0.0:
        return _FAR
    return math.floor((dist * dist - reach * reach) / (2.0 * (ahead + reach)) / run) - 1


class _WaitingRobot(NamedTuple):
    """What :meth:`TrialMemory.step_end` reads of a robot."""

    index: int
    state: int
    target: int


def release_spots(p: EmbodiedParams) -> list[tuple[float, float]]:
    """Places near the centre where released robots are put: the centre, then rings outward."""
    pitch = 2.0 * p.robot_radius + 0.01
    spots = [(0.0, 0.0)]
    ring = 1
    while ring * pitch < 2.0 * p.home_radius + 4 * pitch:
        n = int(2 * math.pi * ring)
        spots += [(ring * pitch * math.cos(2 * math.pi * k / n), ring * pitch * math.sin(2 * math.pi * k / n))
                  for k in range(n)]
        ring += 1
    return spots


class Trial:
    """One embodied trial: robots' state in lists (robot index order), sectors' in arrays.

    :meth:`run` plays it to its end; :meth:`snapshot` is what a view's frame shows.
    """

    def __init__(self, p: EmbodiedParams, rng: TrialRandom, recorder: tr.Recorder | None = None):
        self.p, self.rng, self.rec = p, rng, recorder
        rule = registry.get(p.rule)
        self.choose = rule.choose
        mrule = memory_of(rule)
        self.units = lay_out(p, rng)  # the shuffled layout draws first, as in the discrete engines
        K, R = self.units.size, p.robots
        self.mem = None if mrule is None else TrialMemory(mrule, p, K)
        self.sensor = sensor_model(p.sensor)
        self.best = np.flatnonzero(self.units == self.units.max()).tolist()
        self.leaf = leaf_of(p)
        self.drive_c = Drive.of(p)
        self.k = p.ticks_per_step
        self.dt = p.dt
        self.limit = p.time_limit * self.k
        self.scan_ticks = p.s_time * self.k if p.ideal else max(1, round(360.0 / p.scan_rate / self.dt))
        self.stuck_ticks = max(1, math.ceil(p.stuck_time / self.dt - 1e-9))
        self.N = [0] * K
        self.V = [0.0] * K
        self.U = self.units.tolist()
        e = self.leaf.middle_edge
        self.edge = list(zip(e[:, 0].tolist(), e[:, 1].tolist()))
        self.middle = [tuple(g) for g in self.leaf.middle_goal.tolist()]
        self.slot_goal = [[tuple(g) for g in self.leaf.slot_goal[i, :n].tolist()] for i, n in enumerate(self.leaf.slots)]
        self.owner = [[-1] * n for n in self.leaf.slots]
        self.mode = [OFF] * R
        self.phase = [TURN] * R
        self.due = [r * p.release_interval * self.k for r in range(R)]
        self.target = [-1] * R
        self.slot = [-1] * R
        nan = math.nan
        self.x, self.y, self.th = [nan] * R, [nan] * R, [0.0] * R
        self.vl, self.vr = [0.0] * R, [0.0] * R
        self.gx, self.gy = [0.0] * R, [0.0] * R
        self.ideal_v = [(0.0, 0.0)] * R
        self.best_d, self.best_tick = [0.0] * R, [0] * R
        self.scan_start, self.scan_heading = [0] * R, [0.0] * R
        self.read_tick: list[list[int]] = [[]] * R
        self.reading: list[list[float]] = [[]] * R
        self.bearing: list[list[float]] = [[]] * R
        self.scanning: set[int] = set()
        self.movers: list[int] = []
        self.placed = 0
        self.world = World(R, p.robot_radius, p.robot_mass, p.wheel_accel, p.wheel_base, self.dt,
                           collide=not p.ideal)
        #: each robot's velocity and turn rate after the last step (the motion of the next one)
        self.bvx, self.bvy, self.bw = [0.0] * R, [0.0] * R, [0.0] * R
        self.hot = self.world.hot()
        self.spots = None if p.ideal else release_spots(p)
        self.physics_steps = 0
        self.joined: set[int] = set()
        #: the tick from which each driving robot's controller runs again (see _cruise)
        self.hold = [0] * R
        #: a cruising robot's controller keeps full speed beyond this distance from its goal
        self.brake = max(p.wheel_speed**2 / (2 * p.wheel_accel), p.wheel_speed * self.dt) + ARRIVE_TOL

    # -- transitions ---------------------------------------------------------------

    def _log(self, t: int, r: int, kind: str, sector: int = -1) -> None:
        if self.rec is not None:
            self.rec.event(t, r, kind, sector)

    def _lift(self, i: int, change: int, t: int) -> None:
        """Sector ``i`` gains (loses) a gripping robot at tick ``t``; scans reading it from ``t`` on see it."""
        self.N[i] += change
        v = self.V[i] = self.U[i] * self.N[i]
        for r in self.scanning:
            if self.read_tick[r][i] >= t:
                self.reading[r][i] = v

    def _release(self, r: int, t: int) -> None:
        x = y = 0.0
        if self.spots is not None:
            p, xs, ys = self.p, self.x, self.y
            room = (2 * p.robot_radius + RELEASE_CLEARANCE) ** 2
            for sx, sy in self.spots:
                if all(not (xs[j] - sx) ** 2 + (ys[j] - sy) ** 2 < room for j in range(p.robots)):
                    x, y = sx, sy
                    break
            else:  # the centre is packed: the outermost place (contacts sort it out)
                x, y = self.spots[-1]
        self.x[r], self.y[r], self.th[r] = x, y, 0.0
        self.placed += 1
        self.world.place(r, x, y, 0.0)
        self._log(t, r, tr.RELEASE)
        self._start_scan(r, t)

    def _start_scan(self, r: int, t: int) -> None:
        self.mode[r] = S
        self.target[r] = -1
        self.scan_start[r] = t
        self.scan_heading[r] = self.th[r]
        K = self.units.size
        two_pi = 2 * math.pi
        n = self.scan_ticks
        if self.p.ideal:
            # a point at the centre, facing sector 0, that reads the whole leaf at once at the
            # start of its scan's last step: the discrete model's snapshot
            bearing = [two_pi * i / K for i in range(K)]
            self.read_tick[r] = [t + n - self.k] * K
        else:
            x, y, th = self.x[r], self.y[r], self.th[r]
            bearing = [(math.atan2(ey - y, ex - x) - th) % two_pi for ex, ey in self.edge]
            self.read_tick[r] = [t + min(int(b / two_pi * n), n - 1) for b in bearing]
        self.bearing[r] = bearing
        self.reading[r] = list(self.V)
        self.scanning.add(r)
        self.due[r] = t + self.scan_ticks

    def _decide(self, r: int, t: int) -> None:
        p = self.p
        self.scanning.discard(r)
        step = t // self.k
        scan = Scan(np.array(self.reading[r]), np.array(self.bearing[r]), r, step)
        values = perceived(self.sensor, scan, self.rng, p)
        g = self.choose(values, self.rng, p) if self.mem is None else self.mem.choose(r, values, self.rng, step)
        K = self.units.size
        if isinstance(g, bool) or not (isinstance(g, (int, np.integer)) and 0 <= g < K):
            raise RuleError(f"rule {p.rule!r} returned {g!r}; a rule must return a sector's index in 0..{K - 1}")
        g = int(g)
        self.target[r] = g
        self.mode[r] = F
        self.phase[r] = TURN
        self._log(t, r, tr.CHOOSE, g)
        gx, gy = self.gx[r], self.gy[r] = self.middle[g]
        face = math.atan2(gy - self.y[r], gx - self.x[r])
        if p.ideal:  # no body: it faces its goal at once, and its trip is timed
            self.th[r] = face
            self._drive(r, t, p.f_time)
            return
        turn = wrap(face - self.th[r])
        self.th[r] += turn
        self.world.turn(r, self.th[r])
        ticks = math.ceil(turn_time(turn, p) / self.dt - 1e-9)
        if ticks == 0:
            self._drive(r, t)
        else:
            self.due[r] = t + ticks

    def _drive(self, r: int, t: int, steps: int = 0) -> None:
        """Start driving (F to its goal, or B); an ideal trip lasts ``steps`` model steps exactly."""
        self.vl[r] = self.vr[r] = 0.0
        self.hold[r] = 0
        self.best_d[r] = math.hypot(self.gx[r] - self.x[r], self.gy[r] - self.y[r])
        self.best_tick[r] = t
        if self.mode[r] == F:
            self.phase[r] = APPROACH
        if self.p.ideal:
            span = steps * self.k * self.dt
            self.ideal_v[r] = ((self.gx[r] - self.x[r]) / span, (self.gy[r] - self.y[r]) / span)
            self.due[r] = t + steps * self.k
        else:
            self.due[r] = NEVER
        self.world.drive(r)
        self.movers.append(r)
        self.movers.sort()
        self._log(t, r, tr.DRIVE, self.target[r])

    def _stop(self, r: int, x: float, y: float) -> None:
        self.movers.remove(r)
        self.vl[r] = self.vr[r] = 0.0
        self.bvx[r] = self.bvy[r] = self.bw[r] = 0.0
        self.x[r], self.y[r] = x, y
        self.world.stand(r, x, y, self.th[r])

    def _room(self, r: int, t: int) -> bool:
        """The sector's free length: take the free slot nearest to the robot, or find none."""
        g = self.target[r]
        owners = self.owner[g]
        free = [s for s, o in enumerate(owners) if o < 0]
        if not free:
            return False
        goals = self.slot_goal[g]
        if self.p.ideal:
            s = free[0]
        else:
            x, y = self.x[r], self.y[r]
            s = min(free, key=lambda s: (goals[s][0] - x) ** 2 + (goals[s][1] - y) ** 2)
        owners[s] = r
        self.slot[r] = s
        self.gx[r], self.gy[r] = goals[s]
        self.best_d[r] = math.hypot(self.gx[r] - self.x[r], self.gy[r] - self.y[r])
        self.best_tick[r] = t
        self.hold[r] = 0
        self.phase[r] = TO_SLOT
        self._log(t, r, tr.ROOM, g)
        return True

    def _turn_back(self, r: int, t: int, kind: str) -> None:
        """F ends without gripping (no room, or stuck): back to the centre."""
        g = self.target[r]
        if self.slot[r] >= 0:
            self.owner[g][self.slot[r]] = -1
            self.slot[r] = -1
        self._log(t, r, kind, g)
        if self.mem is not None:
            self.mem.full(r, t // self.k)
        self._back(r, t)

    def _back(self, r: int, t: int) -> None:
        self.mode[r] = B
        self.gx[r] = self.gy[r] = 0.0
        if self.p.ideal:
            self._drive(r, t, self.p.b_time)
        elif r not in self.movers:
            self._drive(r, t)
        else:  # turned back while driving: it reverses from where it is
            self.hold[r] = 0
            self.best_d[r] = math.hypot(self.x[r], self.y[r])
            self.best_tick[r] = t
            self._log(t, r, tr.DRIVE, self.target[r])

    def _arrive(self, r: int, t: int) -> None:
        g = self.target[r]
        if self.p.ideal and not self._room(r, t):
            self._stop(r, self.gx[r], self.gy[r])
            self._turn_back(r, t, tr.FULL)
            return
        self._stop(r, *self.slot_goal[g][self.slot[r]])
        self.mode[r] = W
        self._lift(g, 1, t)
        self.joined.add(g)
        wait = self.p.w_time
        if self.mem is not None:
            self.mem.join(r, g, self.N[g], t // self.k)
            wait = self.mem.wait[r]
        self.due[r] = t + wait * self.k
        self._log(t, r, tr.JOIN, g)

    def _give_up(self, r: int, t: int) -> None:
        g = self.target[r]
        if self.mem is not None:  # it senses its sector with itself still there
            self.mem.give_up(r, self.N[g], t // self.k)
        self._lift(g, -1, t)
        self.owner[g][self.slot[r]] = -1
        self.slot[r] = -1
        self._log(t, r, tr.GIVE_UP, g)
        self._back(r, t)

    def _home(self, r: int, t: int, kind: str) -> None:
        if self.p.ideal:
            self.x[r] = self.y[r] = 0.0
        self._stop(r, self.x[r], self.y[r])
        self._log(t, r, kind, self.target[r])
        self._start_scan(r, t)

    def _transition(self, r: int, t: int, signal: int) -> None:
        """Robot ``r``'s transition at tick ``t``: timed (``signal`` 0) or signalled by its drive."""
        m = self.mode[r]
        if m == OFF:
            self._release(r, t)
        elif m == S:
            self._decide(r, t)
        elif m == W:
            self._give_up(r, t)
        elif m == F:
            if self.p.ideal:
                self._arrive(r, t)
            elif signal == 0:  # the turn on the spot is done
                self._drive(r, t)
            elif signal == _STUCK:
                self._turn_back(r, t, tr.STUCK)
            elif self.phase[r] == APPROACH:
                if not self._room(r, t):
                    self._turn_back(r, t, tr.FULL)
            else:
                self._arrive(r, t)
        else:  # B
            self._home(r, t, tr.STUCK if signal == _STUCK else tr.HOME)

    def _after_transitions(self, t: int) -> None:
        """``reset_wait``, then ``others_join`` for the memory rules (as the discrete engines, at a step's end)."""
        joined = self.joined
        if self.p.reset_wait:
            for r in range(self.p.robots):
                if self.mode[r] == W and self.target[r] in joined:
                    wait = self.p.w_time if self.mem is None else self.mem.wait[r]
                    self.due[r] = t + wait * self.k
        if self.mem is not None:
            robots = [_WaitingRobot(r, self.mode[r], self.target[r]) for r in range(self.p.robots)]
            self.mem.step_end(robots, np.asarray(self.N), t // self.k)
        self.joined = set()

    # -- motion -------------------------------------------------------------------

    def _physics(self, t: int) -> dict[int, int]:
        """One physics step of every driving robot; what their drives signal at ``t + 1`` (robot -> signal)."""
        p, world, movers = self.p, self.world, self.movers
        x, y, th = self.x, self.y, self.th
        if p.ideal:
            for r in movers:
                world.set_velocity(r, *self.ideal_v[r], 0.0)
            world.step()
            self.physics_steps += 1
            for r in movers:
                x[r], y[r], _ = world.pose(r)
            return {}
        c, mode, phase, gx, gy, vls, vrs = self.drive_c, self.mode, self.phase, self.gx, self.gy, self.vl, self.vr
        set_v, set_w, get_p, get_a, get_v, get_w, step = self.hot
        bodies, controls = world.raw, world.controls_raw
        bvx, bvy, bw = self.bvx, self.bvy, self.bw
        cos, sin, hypot = math.cos, math.sin, math.hypot
        dt, base = self.dt, p.wheel_base
        hold = self.hold
        gaps = {}
        # where every robot will be when this step's commands act (standing ones stay)
        px = [xj + vj * dt for xj, vj in zip(x, bvx)]
        py = [yj + vj * dt for yj, vj in zip(y, bvy)]
        for r in movers:
            if hold[r] > t:  # cruising with nothing in reach: it holds its command
                continue
            if phase[r] == TO_SLOT and mode[r] == F:
                # its neighbours at the edge are no obstacle to the slot it took
                skip = (r, *(o for o in self.owner[self.target[r]] if o >= 0 and mode[o] == W))
            else:
                skip = (r,)
            # a command acts from the next step on: steer from where the robots will be then
            h = th[r] + bw[r] * dt
            vl, vr, front, seen = wheel_speeds(c, px[r], py[r], h, gx[r], gy[r], mode[r] == B, vls[r], vrs[r],
                                               px, py, skip)
            gaps[r] = front if seen else None
            vls[r], vrs[r] = vl, vr
            v = 0.5 * (vl + vr)
            ctl = controls[r]
            set_v(ctl, (v * cos(h), v * sin(h)))
            set_w(ctl, (vr - vl) / base)
        step()
        self.physics_steps += 1
        t1 = self.t1 = t + 1
        out: dict[int, int] = {}
        home, approach, best_d, best_tick = p.home_radius, p.approach_distance, self.best_d, self.best_tick
        for r in movers:
            body = bodies[r]
            at, vel = get_p(body), get_v(body)
            x[r] = xr = at.x
            y[r] = yr = at.y
            th[r] = get_a(body)
            bvx[r], bvy[r], bw[r] = vel.x, vel.y, get_w(body)
            if hold[r] > t1:  # nothing it could meet, and no goal it could reach, before then
                best_tick[r] = t1
                continue
            d = hypot(gx[r] - xr, gy[r] - yr)
            if d < best_d[r] - PROGRESS:
                best_d[r], best_tick[r] = d, t1
            gap = gaps.get(r)
            if gap is None:
                gap = math.inf
            if mode[r] == B:
                arrived = d <= home or (d <= 2 * home and gap < BLOCKED_GAP)
            elif phase[r] == APPROACH:
                arrived = d <= approach
            else:
                arrived = d <= ARRIVE_TOL
            if arrived:
                out[r] = _ARRIVED
            elif t1 - best_tick[r] >= self.stuck_ticks:
                out[r] = _STUCK
            elif r in gaps and gaps[r] is None:  # its sensor saw nobody
                hold[r] = t1 + self._cruise(r, d)
        return out

    def _cruise(self, r: int, d: float) -> int:
        """Physics steps robot ``r`` may drive on without its controller: 0 unless it cruises.

        A robot cruises when both wheels turn at nearly full speed with its
        heading within ``CRUISE_ERROR`` of its goal and nothing within the
        obstacle sensor's reach. It then drives straight at full speed, not
        steered, until its controller might have to act: its goal comes near
        (the approach, the braking distance, or B's home radius), a robot is
        released, or another robot could come within the sensor's reach ahead
        of it (one beside the path further than that never touches it). A
        robot that stands (scanning, gripping,
        turning on the spot) is taken to stand until its next timed event and
        then to close in at full speed; a driving one, to close in at full
        speed from now.
        """
        c = self.drive_c
        vl, vr = self.vl[r], self.vr[r]
        if abs(vl - vr) > CRUISE_WHEELS * c.vmax or min(abs(vl), abs(vr)) < c.vmax * (1.0 - CRUISE_WHEELS):
            return 0
        reverse = self.mode[r] == B
        back = math.pi if reverse else 0.0
        th, xr, yr = self.th[r], self.x[r], self.y[r]
        if abs(wrap(math.atan2(self.gy[r] - yr, self.gx[r] - xr) + back - th)) > CRUISE_ERROR:
            return 0
        run = c.vmax * self.dt
        # (B's blocked test needs a robot within reach, which the hold rules out below)
        near = self.p.home_radius if reverse else (
            self.p.approach_distance if self.phase[r] == APPROACH else self.brake)
        n = math.floor((d - near) / run) - 1
        if self.placed < self.p.robots:
            n = min(n, self.due[self.placed] - self.t1)
        mx, my = math.cos(th + back), math.sin(th + back)
        reach = c.contact + c.avoid
        xs, ys, mode, due, moving = self.x, self.y, self.mode, self.due, self.movers
        for j in range(self.p.robots):
            if n <= 0:
                return 0
            if j == r or mode[j] == OFF:
                continue
            rx, ry = xs[j] - xr, ys[j] - yr
            dist = math.hypot(rx, ry)
            a = rx * mx + ry * my
            if j in moving:
                n = min(n, _meet(dist, a, reach, run))
                continue
            # standing: does the straight path bring it within the sensor's reach, ahead?
            lat = abs(rx * my - ry * mx)
            if lat >= reach or a <= 0.0:
                ahead = math.inf  # behind, or beside and out of reach of the path
            else:
                ahead = math.floor((a - math.sqrt(reach * reach - lat * lat)) / run) - 1
            stands = due[j] - self.t1
            if ahead <= stands:
                n = min(n, ahead)
            else:  # after its event it may drive too, from where it stands
                n = min(n, stands + max(0, _meet(math.hypot(rx - stands * run * mx, ry - stands * run * my),
                                                 a - stands * run, reach, run)))
        if n <= 0:
            return 0
        v = -c.vmax if reverse else c.vmax
        self.vl[r] = self.vr[r] = v
        self.world.set_velocity(r, v * math.cos(th), v * math.sin(th), 0.0)
        return n

    def snapshot(self, tick: int) -> tuple:
        """The world as a view's frame at ``tick`` (scanning robots' headings as far into their turn)."""
        th = list(self.th)
        for r in self.scanning:
            th[r] = tr.scan_heading(self.scan_heading[r], self.scan_start[r], tick, self.scan_ticks)
        return (tick, list(self.mode), list(self.target), list(self.x), list(self.y), th, list(self.N),
                list(self.V))

    # -- the trial ----------------------------------------------------------------

    def run(self) -> tuple[TrialResult, int]:
        """Play the trial; its result and the last tick it reached."""
        p, due, rec = self.p, self.due, self.rec
        units = tuple(self.units.tolist())
        t = 0
        signals: dict[int, int] = {}
        while t <= self.limit:
            if signals or min(due) == t:
                for r in sorted({r for r in range(p.robots) if due[r] == t} | set(signals)):
                    self._transition(r, t, 0 if due[r] == t else signals[r])
                if self.joined:
                    self._after_transitions(t)
                    done = [i for i in self.best if self.N[i] >= p.n0]
                    if done:
                        return TrialResult(True, max(1, -(-t // self.k)), done[0], units, self.rng.draws), t
            if rec is not None:
                rec.frames_until(t, self)
            if self.movers:
                signals = self._physics(t)
                t += 1
            else:
                signals = {}
                nxt = min(due)
                if rec is not None:
                    rec.frames_until(min(nxt, self.limit + 1) - 1, self)
                t = nxt
        return TrialResult(False, None, -1, units, self.rng.draws), self.limit


#: One embodied trial at a time in a process: pymunk is not safe to step from several threads at once
#: (a sweep never asks it to; a Dask worker with several threads might), and the GIL would serialise them anyway.
_ONE_AT_A_TIME = threading.Lock()


def simulate_trial(params: EmbodiedParams, rng: TrialRandom, recorder: tr.Recorder | None = None) -> Trial:
    """Run one embodied trial on a given random stream; the finished :class:`Trial` (``.result``, ``.last``)."""
    if not isinstance(params, EmbodiedParams):
        raise ParameterError("params", type(params).__name__,
                             "allowed: EmbodiedParams (weaverbots.embodied.EmbodiedParams.from_model(params))")
    with _ONE_AT_A_TIME:
        run = Trial(params, rng, recorder)
        try:
            run.result, run.last = run.run()
        finally:  # its pymunk objects out of the space now, in this thread, while no other steps (World.close)
            run.world.close()
            run.world = run.hot = None
    return run


def trial_stream(params: EmbodiedParams, seed: int, trial: int = 0) -> TrialRandom:
    """The random stream of trial ``trial`` of the point ``(params, seed)``."""
    return TrialRandom(trial_key(point_seed_of(params, seed), trial))


def run_trial(params: EmbodiedParams, seed: int = 0, trial: int = 0) -> TrialResult:
    """Trial ``trial`` of the embodied point ``(params, seed)``: exactly that trial of :func:`run_trials`.

    Parameters
    ----------
    params : EmbodiedParams
        The embodied point.
    seed : int
        The root seed.
    trial : int
        The trial's index within the point.

    Returns
    -------
    TrialResult
        Its time in model steps (``step_seconds`` each).
    """
    return simulate_trial(params, trial_stream(params, seed, trial)).result


def trace_trial(params: EmbodiedParams, seed: int = 0, trial: int = 0, frame_seconds: float | None = 0.5
                ) -> tr.EmbodiedTrace:
    """Run one trial and record it: its events, and a frame every ``frame_seconds`` (None: no frames).

    Recording changes nothing: a trial traced or not has the same outcome and trajectory.

    Parameters
    ----------
    params : EmbodiedParams
        The embodied point.
    seed, trial : int
        The root seed and the trial's index.
    frame_seconds : float or None
        Seconds between two recorded frames (rounded to whole physics steps).
    """
    every = None if frame_seconds is None else max(1, round(frame_seconds / params.dt))
    rec = tr.Recorder(every)
    run = simulate_trial(params, trial_stream(params, seed, trial), rec)
    trace = rec.finish(run, run.result, run.last)
    trace.seed, trace.trial = seed, trial
    return trace


def run_trials(params: EmbodiedParams, trials: int, seed: int = 0, first: int = 0, *,
               point_seed: PointSeed | None = None) -> TrialBatch:
    """Trials ``first .. first + trials - 1`` of an embodied point, as a :class:`~weaverbots.model.TrialBatch`.

    Times are in model steps, so the batch is measured (and stored) as a
    discrete point's is.

    Parameters
    ----------
    params : EmbodiedParams
        The embodied point.
    trials : int
        How many trials.
    seed : int
        The root seed.
    first : int
        The index of the first trial.
    point_seed : PointSeed, optional
        The point's seed, as a sweep computed it (as for the discrete engines).
    """
    pseed = resolve_point_seed(params, seed, point_seed)
    batch = TrialBatch.empty(trials, first)
    for j in range(trials):
        batch.record(j, simulate_trial(params, TrialRandom(trial_key(pseed, first + j))).result)
    return batch
