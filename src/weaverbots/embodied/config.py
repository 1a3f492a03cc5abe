"""The embodied world's parameters: the model's :class:`~weaverbots.params.Params` plus the physical ones.

An :class:`EmbodiedParams` is a :class:`~weaverbots.params.Params` (the rules
read ``alpha``, ``ke_base``, ``w_time`` ... from it unchanged) with the robot,
the leaf and the clock added, all in SI units (metres, kilograms, seconds,
degrees). One parameter maps the model's steps to seconds: ``step_seconds``.
The waits and limits of the model keep their names and their unit, steps:
``w_time`` steps are ``w_time * step_seconds`` seconds, and so are
``release_interval`` and ``time_limit``.

What the model fixes by number and the embodied world makes emerge is left at
its default, and refused away from it: ``s_time`` (the scan takes what a full
turn at ``scan_rate`` takes), ``f_time`` and ``b_time`` (a trip takes what the
path and the other robots let it), ``capacity`` (a sector holds as many robots
as its free length has room for). They would change a point's seed without
changing anything it does. The *ideal* configuration (``ideal=True``) is the
exception: there they time the scan and the trips and count the room, so the
embodied world can be held against the discrete model (``docs/embodied.md``,
"Validation").

Every default and where it comes from is in :data:`PROVENANCE`.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from ..errors import ParameterError
from ..params import IMPERFECTIONS, Params, defaults as model_defaults, names as model_names


@dataclass(frozen=True)
class Source:
    """Where a default comes from: stated by the paper (with its words) or reconstructed (and why)."""

    name: str
    value: str
    unit: str
    stated: bool
    why: str


@dataclass(frozen=True)
class EmbodiedParams(Params):
    """A point of the embodied world: the model's parameters and the physical ones.

    Attributes
    ----------
    capacity : int
        As in the model, but 0 by default: the room on a sector's edge decides
        how many robots grip it. A count (as in the model) with ``ideal=True`` only.
    leaf_a, leaf_b : float
        Semi-axes of the leaf's outline in metres, along x (the direction of
        sector 0) and y; equal for a circle. Sector ``i`` spans the polar
        angles ``360 (i +- 1/2) / K`` degrees, so the rules' geometry (object
        ``i`` at ``360 i / K``) holds unchanged.
    robot_radius, robot_mass : float
        The robot's disc (m, kg).
    wheel_base, wheel_speed, wheel_accel : float
        Distance between the two driven wheels (m), their largest speed (m/s)
        and acceleration (m/s^2).
    gripper_reach, grip_gap : float
        How far the gripper reaches beyond the disc (m), and the clearance kept
        between two robots gripping side by side (m). A robot takes
        ``2 robot_radius + grip_gap`` of a sector's edge.
    scan_rate : float
        Turning rate of the scan, degrees per second (S is one full turn).
    avoid_range : float
        Range of the obstacle sensor beyond contact (m): the reactive avoidance's reach.
    approach_distance : float
        Distance from its goal at which an arriving robot measures the sector's
        free length (m), and either takes the free slot nearest to it or turns back.
    home_radius : float
        A robot going back ends B within this distance of the leaf's centre (m),
        or within twice it when another robot blocks its way.
    stuck_time : float
        Seconds without getting closer to its goal after which a robot gives the
        trip up (in F it turns back; in B it scans where it stands).
    step_seconds : float
        Seconds per step of the model: the one mapping of steps to seconds.
    physics_dt : float
        The fixed physics (and control) time step in seconds; ``step_seconds``
        is a whole number of them.
    ideal : bool
        The ideal configuration: robots that never collide and need no room
        (a sector holds ``capacity``), scan in ``s_time`` steps, and travel
        straight at the speed that takes ``f_time`` (``b_time``) steps.
    sensor : str
        The sensor model that turns the heights a scan reads into the values
        the rule is given (:mod:`weaverbots.embodied.sensors`; ``ideal``: exact).
    """

    #: the room on the edge decides (0, unlimited by count); a count with ideal=true only
    capacity: int = 0
    leaf_a: float = 0.9
    leaf_b: float = 0.9
    robot_radius: float = 0.05
    robot_mass: float = 0.4
    wheel_base: float = 0.08
    wheel_speed: float = 0.15
    wheel_accel: float = 0.3
    gripper_reach: float = 0.02
    grip_gap: float = 0.02
    scan_rate: float = 90.0
    avoid_range: float = 0.08
    approach_distance: float = 0.25
    home_radius: float = 0.2
    stuck_time: float = 15.0
    step_seconds: float = 2.0
    physics_dt: float = 0.25
    ideal: bool = False
    sensor: str = "ideal"

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        for name in _FLOATS:
            set_(name, _coerce_float(name, getattr(self, name)))
        if not isinstance(self.ideal, bool):
            if isinstance(self.ideal, str) and self.ideal.strip().lower() in ("true", "false", "1", "0"):
                set_("ideal", self.ideal.strip().lower() in ("true", "1"))
            elif isinstance(self.ideal, int) and self.ideal in (0, 1):
                set_("ideal", bool(self.ideal))
            else:
                raise ParameterError("ideal", self.ideal, "allowed: true or false")
        if not isinstance(self.sensor, str):
            raise ParameterError("sensor", self.sensor, "allowed: a sensor model's name")
        super().__post_init__()  # the model's checks, then _validate below

    def _validate(self) -> None:
        super()._validate()
        for name in _POSITIVE:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(name, value, f"allowed: a finite number > 0 ({_UNITS[name]})")
        for name in ("grip_gap", "gripper_reach", "avoid_range", "approach_distance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(name, value, f"allowed: a finite number >= 0 ({_UNITS[name]})")
        ratio = self.step_seconds / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ParameterError("physics_dt", self.physics_dt,
                                 f"allowed: step_seconds={self.step_seconds:g} divided by a whole number "
                                 "(a step is a whole number of physics steps)")
        from .sensors import IMPERFECT, sensor_names

        if self.sensor not in sensor_names():
            raise ParameterError("sensor", self.sensor, f"allowed: {', '.join(sensor_names())}")
        for name in IMPERFECTIONS:  # the sensor's through the sensor model; the others not modelled here
            value = getattr(self, name)
            if value != _IDEAL[name] and (self.sensor != IMPERFECT or not name.startswith("sense_")):
                why = (f"unless sensor={IMPERFECT}, which perceives through it" if name.startswith("sense_")
                       else "in the embodied world, which does not model it (the discrete engines do)")
                raise ParameterError(name, value, f"allowed: only {_IDEAL[name]} {why}")
        if self.ideal:
            unused = [n for n in IDEAL_UNUSED if getattr(self, n) != _DEFAULTS[n]]
            if unused:
                n = unused[0]
                raise ParameterError(n, getattr(self, n), f"allowed: only {_DEFAULTS[n]:g} with ideal=true, "
                                     "which has no robot body or drive to use it")
            return
        for name in TIMED_IN_MODEL:
            value, default = getattr(self, name), _MODEL_DEFAULTS[name]
            if value != default:
                raise ParameterError(name, value, f"allowed: only {default} in the embodied world, where it "
                                     f"emerges ({_EMERGES[name]}); it counts with ideal=true")
        self._check_room()

    def _check_room(self) -> None:
        """Robots must fit on the leaf: a disc larger than the leaf is a mistake, not a result."""
        from .geometry import leaf_of

        reach = self.robot_radius + self.gripper_reach
        if 2.0 * reach + self.home_radius >= min(self.leaf_a, self.leaf_b):
            raise ParameterError("robot_radius", self.robot_radius,
                                 f"allowed: a robot that fits between the centre and the edge: "
                                 f"2 (robot_radius + gripper_reach) + home_radius < {min(self.leaf_a, self.leaf_b):g} m "
                                 "(the leaf's smaller semi-axis)")
        leaf = leaf_of(self)
        if max(leaf.slots) < 1:
            width = f"2 robot_radius + grip_gap = {self.footprint:g} m"
            paper = leaf_of(self, PAPER_SECTORS)
            if leaf.sectors > PAPER_SECTORS and max(paper.slots) >= 1:  # the robot fits the paper's sectors
                raise ParameterError("state_units", f"{leaf.sectors} sectors",
                                     f"allowed: few enough sectors that a sector's edge fits a robot "
                                     f"({width}): the longest edge of {leaf.sectors} is {max(leaf.arc):.3g} m, "
                                     f"and the paper's {PAPER_SECTORS} fit")
            raise ParameterError("robot_radius", self.robot_radius,
                                 f"allowed: a robot whose width on the edge ({width}) fits a sector's edge; "
                                 f"the longest is {max(leaf.arc):.3g} m")

    # -- derived values ---------------------------------------------------------

    @property
    def ticks_per_step(self) -> int:
        """Physics steps per model step (``step_seconds / dt``, a whole number)."""
        return round(self.step_seconds / self.dt)

    @property
    def dt(self) -> float:
        """The physics step in seconds: ``physics_dt``, or a whole step in the ideal configuration."""
        return self.step_seconds if self.ideal else self.physics_dt

    @property
    def footprint(self) -> float:
        """The length of edge one gripping robot takes (m)."""
        return 2.0 * self.robot_radius + self.grip_gap

    @property
    def wheel_turn_rate(self) -> float:
        """Fastest turn on the spot, rad/s: both wheels at full speed, opposite ways."""
        return 2.0 * self.wheel_speed / self.wheel_base

    # -- conversion -------------------------------------------------------------

    def replace(self, **changes: Any) -> "EmbodiedParams":
        """A copy with ``changes`` applied, validated again.

        Parameters
        ----------
        **changes
            Model or physical parameters by name (an unknown name is a
            :class:`~weaverbots.errors.ParameterError`).
        """
        unknown = set(changes) - set(all_names())
        if unknown:
            bad = sorted(unknown)[0]
            raise ParameterError(bad, changes[bad], f"unknown parameter; known: {', '.join(all_names())}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every parameter by name: the model's, then the physical ones."""
        d = super().to_dict()
        d.update(self.embodied_dict())
        return d

    def embodied_dict(self) -> dict[str, Any]:
        """The physical parameters alone, by name."""
        return {name: getattr(self, name) for name in names()}

    def model_params(self) -> Params:
        """The model's parameters alone: the discrete point these settings correspond to."""
        return Params.from_mapping(super().to_dict())

    @functools.cached_property
    def _canonical(self) -> str:
        # A family of its own: every model parameter is written out (there is no
        # older seed material to keep), and the physical ones sit under one key,
        # so an embodied point never shares its seed with a discrete one.
        d = super().to_dict()
        for name in IMPERFECTIONS:  # added after this family's seeds: out of them at their defaults
            if d[name] == _IDEAL[name]:
                del d[name]
        d["embodied"] = self.embodied_dict()
        return json.dumps(d, sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "EmbodiedParams":
        """An embodied point from parameters by name, validated.

        Parameters
        ----------
        values : mapping
            Model and physical parameters; ``state_units``, ``rule`` and
            ``robots`` are required.
        """
        known = set(all_names())
        for key in values:
            if key not in known:
                raise ParameterError(key, values[key], f"unknown parameter; known: {', '.join(all_names())}")
        for required, what in (("state_units", "a list of positive numbers"),
                               ("rule", "a rule name"), ("robots", "a positive integer")):
            if required not in values:
                raise ParameterError(required, None, f"required: {what}")
        return cls(**dict(values))

    @classmethod
    def from_model(cls, params: Params, **physical: Any) -> "EmbodiedParams":
        """The embodied point of a model point, with ``physical`` parameters set.

        Unless ``ideal=True``, the model's ``s_time``, ``f_time``, ``b_time``
        and ``capacity`` are not carried over: the embodied world makes them
        emerge (they keep their defaults there).

        Parameters
        ----------
        params : Params
            The model point (an embodied one gives its model parameters).
        **physical
            Physical parameters by name (``ideal=True`` among them).
        """
        values = params.to_dict() if not isinstance(params, EmbodiedParams) else params.model_params().to_dict()
        if not _truthy(physical.get("ideal", False)):
            for name in TIMED_IN_MODEL:
                values.pop(name)
        return cls.from_mapping({**values, **physical})


def ideal(params: Params, **physical: Any) -> EmbodiedParams:
    """The ideal configuration of a model point (``docs/embodied.md``, "Validation").

    Robots that never collide, need no room (a sector holds ``capacity``
    robots), scan in ``s_time`` steps and travel straight at the speed that
    takes ``f_time`` (out) and ``b_time`` (back) steps; the clock ticks once
    a step. Its completion rates are held against the discrete model's.

    Parameters
    ----------
    params : Params
        The model point (an embodied one gives its model parameters).
    **physical
        Physical parameters to set as well.
    """
    base = params.model_params() if isinstance(params, EmbodiedParams) else params
    return EmbodiedParams.from_model(base, ideal=True, **physical)


@functools.cache
def names() -> tuple[str, ...]:
    """The physical parameters' names, in the order of the dataclass."""
    model = set(model_names())
    return tuple(f.name for f in fields(EmbodiedParams) if f.name not in model)


@functools.cache
def all_names() -> tuple[str, ...]:
    """Every parameter of an embodied point: the model's, then the physical ones."""
    return model_names() + names()


_FLOATS = ("leaf_a", "leaf_b", "robot_radius", "robot_mass", "wheel_base", "wheel_speed", "wheel_accel",
           "gripper_reach", "grip_gap", "scan_rate", "avoid_range", "approach_distance", "home_radius",
           "stuck_time", "step_seconds", "physics_dt")
_POSITIVE = ("leaf_a", "leaf_b", "robot_radius", "robot_mass", "wheel_base", "wheel_speed", "wheel_accel",
             "scan_rate", "home_radius", "stuck_time", "step_seconds", "physics_dt")
_UNITS = {"leaf_a": "m", "leaf_b": "m", "robot_radius": "m", "robot_mass": "kg", "wheel_base": "m",
          "wheel_speed": "m/s", "wheel_accel": "m/s^2", "gripper_reach": "m", "grip_gap": "m",
          "scan_rate": "degrees/s", "avoid_range": "m", "approach_distance": "m", "home_radius": "m",
          "stuck_time": "s", "step_seconds": "s", "physics_dt": "s"}
#: The paper's leaf: "up to 12 different sectors" (section 5), the study's sets' length.
PAPER_SECTORS = 12
#: The model's durations and room, which the embodied world makes emerge (used with ideal=true only).
TIMED_IN_MODEL = ("s_time", "f_time", "b_time", "capacity")
_EMERGES = {"s_time": "a full turn at scan_rate", "f_time": "the trip out, driven",
            "b_time": "the trip back, driven", "capacity": "the sector's free length over the robot's width"}
#: Physical parameters the ideal configuration has no use for.
IDEAL_UNUSED = ("robot_radius", "robot_mass", "wheel_base", "wheel_speed", "wheel_accel", "gripper_reach",
                "grip_gap", "scan_rate", "avoid_range", "approach_distance", "home_radius", "stuck_time",
                "physics_dt")
_DEFAULTS = {f.name: f.default for f in fields(EmbodiedParams) if f.name in _FLOATS + ("ideal", "sensor")}
_IDEAL = {name: model_defaults()[name] for name in IMPERFECTIONS}
_MODEL_DEFAULTS = {f.name: f.default for f in fields(EmbodiedParams) if f.name in TIMED_IN_MODEL}


def _truthy(value: Any) -> bool:
    return value is True or (isinstance(value, str) and value.strip().lower() in ("true", "1")) or value == 1


def _coerce_float(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ParameterError(name, value, f"allowed: a number ({_UNITS[name]})")
    if isinstance(value, str):
        try:
            value = float(value) if value.strip().isascii() else math.nan
        except ValueError:
            raise ParameterError(name, value, f"allowed: a number ({_UNITS[name]})") from None
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"allowed: a number ({_UNITS[name]})") from None
    if math.isnan(f):
        raise ParameterError(name, value, f"allowed: a number ({_UNITS[name]})")
    return f + 0.0  # -0.0 is 0.0: one canonical text


#: Every physical default and where it comes from (``stated``: the paper says so, quoted).
PROVENANCE: tuple[Source, ...] = (
    Source("sectors", "12", "", True, "\"that rubber leaf will be reinforced on the bottom side so that it "
           "has up to 12 different sectors with a number of different stiffness's\" (section 5)"),
    Source("drive", "differential", "", True, "\"Each W-AntBot can move forward, backward, turn about its centre "
           "using its 4 wheels with only 2 driven wheels\" (section 5)"),
    Source("sensing", "IR: obstacles, edge, heights", "", True, "\"only 3 types of simple infra-red based sensors "
           "to detect surrounding obstacles, to detect the leaf edges and to 'see' the height of lifted "
           "edges\" (section 5); no communication"),
    Source("leaf_a, leaf_b", "0.9, 0.9", "m", False, "the leaf's size is not given; a circle sized so that a "
           "sector of the paper's 15-object leaf still holds 3 robots side by side (MODEL.md's capacity): "
           "15 x 3 x 0.12 m needs a 0.86 m radius"),
    Source("robot_radius", "0.05", "m", False, "a small 4-wheeled robot with a gripper, 10 cm across "
           "(e-puck 7 cm, Khepera IV 14 cm)"),
    Source("robot_mass", "0.4", "kg", False, "such a robot with its batteries and gripper"),
    Source("wheel_base", "0.08", "m", False, "0.8 of the diameter, as on an e-puck (53 of 70 mm)"),
    Source("wheel_speed", "0.15", "m/s", False, "an e-puck's top speed is 0.13 m/s; a small geared robot's"),
    Source("wheel_accel", "0.3", "m/s^2", False, "full speed in half a second"),
    Source("gripper_reach, grip_gap", "0.02, 0.02", "m", False, "a short 2-DoF gripper; 2 cm between neighbours"),
    Source("scan_rate", "90", "degrees/s", False, "a full IR scan in 4 s, the model's s_time = 2 steps"),
    Source("avoid_range", "0.08", "m", False, "a simple IR proximity sensor's range (e-puck: about 6 cm); two "
           "robots closing at full speed cover it in one physics step, the one a command takes to act"),
    Source("approach_distance", "0.25", "m", False, "the edge sensor's view of a sector's free length, "
           "about two robot lengths away"),
    Source("home_radius", "0.2", "m", False, "room for a few scanning robots at the centre"),
    Source("stuck_time", "15", "s", False, "a trip takes about 6 s; 15 s without progress means blocked"),
    Source("step_seconds", "2", "s", False, "the mapping of steps to seconds: the default robot's trip from "
           "the centre to the edge (about 6 s) is the model's f_time = 3 steps, its scan (4 s) s_time = 2"),
    Source("physics_dt", "0.25", "s", False, "coarse and fixed: at full speed a robot moves 3.75 cm a step, "
           "under its radius, so no contact is missed; 8 physics steps make a model step"),
)
