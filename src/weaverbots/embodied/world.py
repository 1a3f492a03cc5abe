"""The physics: robots as discs in a pymunk (Chipmunk2D) space, stepped at a fixed time step.

The only module of weaverbots that imports pymunk. Every robot is a dynamic
disc moved by its wheels, modelled as Chipmunk's top-down vehicle is: an
invisible *control body* carries the velocity and turn rate the controller
commands, and two motors tie the robot to it, a pivot joint for the velocity
and a gear joint for the turn, each with a largest force (torque). A driving
robot's motors give ``4 * mass * wheel_accel`` (twice what its acceleration
needs); a standing robot (scanning, gripping, turning on the spot) brakes:
its control body stands still and its motors hold it with ``BRAKE`` times
that. Contacts between robots are Chipmunk's, smooth (no friction: a push is
along the line between centres and never spins a robot), so a driving robot
cannot push a braking one aside, nor pass through it.

Chipmunk integrates positions before it solves contacts and motors, so a
command acts from the step after the one it is given in: the controller
compensates by steering from the pose it predicts one step ahead
(:func:`weaverbots.embodied.controller.wheel_speeds`).

No gravity, no damping. In the ideal configuration the discs collide with
nothing and have no motors: their velocity is set, and they move by it exactly.

The bodies are built through pymunk's API; what happens at every step and at
every start and stop (commanding velocities, reading poses, changing a motor's
force, stepping the space) goes to Chipmunk through pymunk's own cffi
bindings, several times cheaper than pymunk's Python properties (setting 4
robots' velocities: 5 against 35 microseconds, measured while this was
written). That uses pymunk's internals
(``pymunk._chipmunk_cffi``, ``Body._body``, ``Space._space``,
``Constraint._constraint``), which is why pymunk is pinned to one version, as
trajectories depend on it anyway.
"""

from __future__ import annotations

import pymunk
from pymunk._chipmunk_cffi import lib as _cp

#: Chipmunk solver iterations per step (its default; half as many leaves pressed robots overlapping for longer).
ITERATIONS = 10
#: Overlap of two discs Chipmunk lets be (m).
SLOP = 0.001
#: A braking robot's motors hold it with this many times a driving robot's force.
BRAKE = 20.0
#: The collision category of robots.
_ROBOT = 0b1


class World:
    """The pymunk space of one trial.

    Parameters
    ----------
    robots : int
    radius, mass : float
        Of each robot's disc.
    accel : float
        The wheels' acceleration (m/s^2), which sets the motors' force.
    wheel_base : float
        Which, with ``accel``, sets the turn motor's torque.
    dt : float
        The fixed time step (s).
    collide : bool
        False: the discs pass through each other and have no motors (the ideal configuration).
    """

    def __init__(self, robots: int, radius: float, mass: float, accel: float, wheel_base: float, dt: float,
                 collide: bool = True):
        self.space = pymunk.Space()
        self.space.iterations = ITERATIONS
        # Chipmunk's default slop (0.1) is in the space's units, here metres: a whole robot
        self.space.collision_slop = SLOP
        self.dt = dt
        self.collide = collide
        moment = pymunk.moment_for_circle(mass, 0.0, radius)
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Circle] = []
        self.controls: list[pymunk.Body] = []
        self.motors: list[tuple] = []
        self._in_space = [False] * robots
        force = 4.0 * mass * accel
        torque = 4.0 * moment * 2.0 * accel / wheel_base
        self._force, self._torque = force, torque
        for _ in range(robots):
            body = pymunk.Body(mass, moment)
            shape = pymunk.Circle(body, radius)
            shape.friction = 0.0
            shape.elasticity = 0.0
            shape.filter = pymunk.ShapeFilter(categories=_ROBOT, mask=_ROBOT if collide else 0)
            self.bodies.append(body)
            self.shapes.append(shape)
            if collide:
                control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
                pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
                gear = pymunk.GearJoint(control, body, 0.0, 1.0)
                for motor in (pivot, gear):
                    motor.max_bias = 0.0  # velocity only: no pull back toward the control body
                    motor.collide_bodies = False
                self.controls.append(control)
                self.motors.append((pivot, gear))
        self._raw = [b._body for b in self.bodies]
        self._ctl = [c._body for c in self.controls] if collide else self._raw
        self._motor_raw = [(p._constraint, g._constraint) for p, g in self.motors]
        self._space = self.space._space

    def place(self, r: int, x: float, y: float, heading: float) -> None:
        """Put robot ``r`` on the field, braking, at ``(x, y)`` facing ``heading``."""
        body = self.bodies[r]
        body.position = (x, y)
        body.angle = heading
        if not self._in_space[r]:
            extra = (self.controls[r], *self.motors[r]) if self.collide else ()
            self.space.add(body, self.shapes[r], *extra)
            self._in_space[r] = True
        self._brake(r, True)

    def close(self) -> None:
        """Take every motor, disc and body out of the space; the world is not stepped again.

        Chipmunk's objects are freed by pymunk's finalizers, which the cycle
        collector may run in any thread, and a body's finalizer takes the body
        out of its space while the space's finalizer takes everything out of
        itself: the two at once in two threads crash the process (cffi drops
        the GIL in each C call). Emptied here, in the thread of the trial and
        under its lock (:func:`weaverbots.embodied.engine.simulate_trial`), each
        finalizer frees only its own object.
        """
        placed = [r for r, there in enumerate(self._in_space) if there]
        bodies = [self.bodies[r] for r in placed]
        if self.collide:  # the motors go first, then the discs, then the bodies they join
            motors = [m for r in placed for m in self.motors[r]]
            bodies += [self.controls[r] for r in placed]
        else:
            motors = []
        if placed:
            self.space.remove(*motors, *[self.shapes[r] for r in placed], *bodies)
        self._in_space = [False] * len(self._in_space)

    def _brake(self, r: int, on: bool) -> None:
        if self.collide:
            k = BRAKE if on else 1.0
            pivot, gear = self._motor_raw[r]
            _cp.cpConstraintSetMaxForce(pivot, k * self._force)
            _cp.cpConstraintSetMaxForce(gear, k * self._torque)

    def drive(self, r: int) -> None:
        """Robot ``r`` starts driving: its motors now follow :meth:`set_velocity`, with a driving force."""
        self._brake(r, False)

    def stand(self, r: int, x: float, y: float, heading: float) -> None:
        """Robot ``r`` stops at ``(x, y)`` facing ``heading``, and brakes."""
        body = self._raw[r]
        _cp.cpBodySetVelocity(body, (0.0, 0.0))
        _cp.cpBodySetAngularVelocity(body, 0.0)
        _cp.cpBodySetPosition(body, (x, y))
        _cp.cpBodySetAngle(body, heading)
        if self.collide:
            ctl = self._ctl[r]
            _cp.cpBodySetVelocity(ctl, (0.0, 0.0))
            _cp.cpBodySetAngularVelocity(ctl, 0.0)
        self._brake(r, True)

    def turn(self, r: int, heading: float) -> None:
        """Set a standing robot's heading (a turn on the spot moves nothing a disc could touch)."""
        _cp.cpBodySetAngle(self._raw[r], heading)

    def set_velocity(self, r: int, vx: float, vy: float, w: float) -> None:
        """Command a driving robot's velocity (m/s) and turn rate (rad/s)."""
        body = self._ctl[r]
        _cp.cpBodySetVelocity(body, (vx, vy))
        _cp.cpBodySetAngularVelocity(body, w)

    def pose(self, r: int) -> tuple[float, float, float]:
        """A robot's position (m) and heading (rad)."""
        body = self._raw[r]
        p = _cp.cpBodyGetPosition(body)
        return p.x, p.y, _cp.cpBodyGetAngle(body)

    def hot(self):
        """The calls of the per-step loop, bound once: ``(command, get_position, get_angle,
        get_velocity, get_turn, step)``; ``command(controls[r], (vx, vy))`` sets a velocity and
        the others take ``raw[r]`` (see :attr:`controls_raw`, :attr:`raw`)."""
        space, dt = self._space, self.dt
        return (_cp.cpBodySetVelocity, _cp.cpBodySetAngularVelocity, _cp.cpBodyGetPosition, _cp.cpBodyGetAngle,
                _cp.cpBodyGetVelocity, _cp.cpBodyGetAngularVelocity, lambda: _cp.cpSpaceStep(space, dt))

    @property
    def raw(self) -> list:
        """The robots' Chipmunk bodies."""
        return self._raw

    @property
    def controls_raw(self) -> list:
        """The bodies whose velocity a command sets (the control bodies; the robots' own, ideally)."""
        return self._ctl

    def step(self) -> None:
        """Advance the space by one fixed time step (nothing is added or removed during it)."""
        _cp.cpSpaceStep(self._space, self.dt)
