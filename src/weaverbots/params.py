"""The model's parameters: one frozen, validated dataclass (MODEL.md section 9).

Every name here is the name a user meets everywhere: the Python API, scenario
files, ``--set name=value`` on the command line and the columns of results.
Values are validated on construction; nothing is silently clamped.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import operator
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from .errors import ParameterError
from .limits import check_int

LAYOUTS = ("leaf", "given", "shuffled", "fixed")

#: Parameters that are integers, with their smallest allowed value.
_INT_MIN = {
    "robots": 1,
    "n0": 1,
    "capacity": 0,
    "s_time": 1,
    "f_time": 1,
    "w_time": 1,
    "b_time": 1,
    "release_interval": 0,
    "time_limit": 1,
    "layout_seed": 0,
    "rng_bits": 0,
    "reshuffle_at": 0,
}
_BOOLS = ("reset_wait", "rvb_on_equal")
_FLOATS = ("alpha", "ke_base", "tune_step", "fail_growth", "wait_base", "wait_gamma",
           "sense_noise", "sense_step", "sense_threshold", "sense_range", "heading_noise",
           "rng_bias", "fail_rate")
_STRINGS = ("layout", "rule", "fail_mode")
#: How a robot that breaks down fails (``fail_mode``, docs/imperfections.md).
FAIL_MODES = ("stop", "leave")
#: The largest ``rng_bits``: a 16-bit timer, as the firmware's (docs/firmware.md).
MAX_RNG_BITS = 16
#: The imperfections of real robots (issue 21, ``docs/imperfections.md``), each
#: ideal at its default.
IMPERFECTIONS: tuple[str, ...] = ("sense_noise", "sense_step", "sense_threshold", "sense_range",
                                  "heading_noise", "rng_bits", "rng_bias", "fail_rate", "fail_mode",
                                  "reshuffle_at")

#: Parameters added after the seed material was frozen (MODEL.md section 10).
#: At its default such a parameter is left out of :meth:`Params.canonical_json`,
#: so every point that existed before it keeps its seed and so the outcome of
#: every trial. A parameter added later goes here, with its default.
ADDED: tuple[str, ...] = ("layout_seed", "tune_step", "fail_growth", "wait_base", "wait_gamma",
                          *IMPERFECTIONS)
#: Parameters that only some rules read. Away from its default such a value is
#: refused for a rule that declares it does not read it
#: (:func:`weaverbots.rules.memory.parameters_read`): it would change the
#: point's seed, and so its trials, without changing the rule.
RULE_PARAMETERS: tuple[str, ...] = ("tune_step", "fail_growth", "wait_base", "wait_gamma")


@dataclass(frozen=True)
class Params:
    """One parameter set of the model (a "point").

    Attributes
    ----------
    state_units : tuple of float
        ``U_i``, one per object, in scenario order (sets ``N``). Larger is easier.
    layout : str
        How the units are placed on the circle: ``leaf``, ``given``,
        ``shuffled`` (a fresh order per trial) or ``fixed`` (one random order
        for every trial of the point, drawn from ``layout_seed``).
    robots : int
        Number of robots.
    rule : str
        Name of a registered decision rule (``random``, ``local``,
        ``exploring``, ``rvb`` or a user's own).
    n0 : int
        Robots needed at the same time at a best object to finish.
    capacity : int
        Robots that fit on one object; 0 means unlimited.
    s_time, f_time, w_time, b_time : int
        Durations of the states S, F, W, B in steps.
    release_interval : int
        Steps between robot releases; robot ``r`` starts at ``r * release_interval``.
    time_limit : int
        Steps before a trial fails.
    alpha : float
        Exponent of eq. 4, ``Ke = KeBase / Rv ** alpha``.
    ke_base : float
        KeBase of eq. 4 in degrees, in (0, 180].
    reset_wait : bool
        Variant: a waiting robot restarts its wait when another robot joins.
    rvb_on_equal : bool
        Variant: ``rvb`` also explores around the best when all visible values
        are equal (``Rv = 1``).
    layout_seed : int
        Seed of the ``fixed`` layout's order (:func:`weaverbots.model.fixed_order`);
        must stay 0 under any other layout, where it would change the point's
        seed without changing its layout.
    tune_step, fail_growth, wait_base, wait_gamma : float
        Parameters of the adaptive rules beyond the paper
        (:mod:`weaverbots.rules.adaptive`, ``docs/adaptive.md``); the paper's
        rules ignore them.
    sense_noise, sense_step, sense_threshold, sense_range : float
        The height sensor's imperfections: a log-normal factor of sigma
        ``sense_noise`` on every perceived value, rounding to a multiple of
        ``sense_step``, values below ``sense_threshold`` seen as unlifted, and
        only objects within ``sense_range`` degrees of the heading the robot
        returned from seen at all (``docs/imperfections.md``).
    heading_noise : float
        Sigma in degrees of the normal turning error added to every heading a
        rule turns to.
    rng_bits, rng_bias : int, float
        The robot's random source: uniform numbers of ``rng_bits`` bits (0: a
        full double) skewed to ``u ** (1 + rng_bias)``.
    fail_rate, fail_mode : float, str
        Per robot-step probability of a breakdown, and what a broken robot
        does: ``stop`` (freezes where it is) or ``leave`` (is removed).
    reshuffle_at : int
        The step at which the state units are re-permuted among the objects
        (0: never).
    """

    state_units: tuple[float, ...]
    rule: str
    robots: int
    layout: str = "leaf"
    n0: int = 3
    capacity: int = 3
    s_time: int = 2
    f_time: int = 3
    w_time: int = 150
    b_time: int = 3
    release_interval: int = 10
    time_limit: int = 600
    alpha: float = 1.0
    ke_base: float = 180.0
    reset_wait: bool = False
    rvb_on_equal: bool = False
    layout_seed: int = 0
    # chosen on the tuning scenarios only: weaverbots.compare.defaults, docs/adaptive.md
    tune_step: float = 1.0
    fail_growth: float = 0.5
    wait_base: float = 0.05
    wait_gamma: float = 0.25
    # the imperfections of real robots (issue 21, docs/imperfections.md): ideal at their defaults
    sense_noise: float = 0.0
    sense_step: float = 0.0
    sense_threshold: float = 0.0
    sense_range: float = 180.0
    heading_noise: float = 0.0
    rng_bits: int = 0
    rng_bias: float = 0.0
    fail_rate: float = 0.0
    fail_mode: str = "stop"
    reshuffle_at: int = 0

    def __post_init__(self) -> None:
        # Normalise types first, then check. Frozen: the fields are set in the instance's
        # dict, as object.__setattr__ would (a study builds thousands of points).
        d = self.__dict__
        d["state_units"] = _coerce_units(d["state_units"])
        for name in _INT_MIN:
            d[name] = _coerce_int(name, d[name])
        for name in _FLOATS:
            d[name] = _coerce_float(name, d[name])
        for name in _BOOLS:
            d[name] = _coerce_bool(name, d[name])
        for name in _STRINGS:
            d[name] = _coerce_str(name, d[name])
        self._validate()

    def _validate(self) -> None:
        for name, low in _INT_MIN.items():
            value = getattr(self, name)
            if value < low:
                what = "a positive integer" if low == 1 else f"an integer >= {low}"
                raise ParameterError(name, value, f"allowed: {what}")
        if self.layout not in LAYOUTS:
            raise ParameterError("layout", self.layout, f"allowed: {', '.join(LAYOUTS)}")
        if self.layout_seed and self.layout != "fixed":
            raise ParameterError("layout_seed", self.layout_seed,
                                 f"allowed: 0 unless layout is fixed (layout is {self.layout})")
        if not (0.0 < self.ke_base <= 180.0):
            raise ParameterError("ke_base", self.ke_base, "allowed: degrees in (0, 180]")
        if not (math.isfinite(self.alpha) and self.alpha >= 0.0):
            raise ParameterError("alpha", self.alpha, "allowed: a finite number >= 0")
        for name in ("tune_step", "fail_growth", "wait_gamma"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ParameterError(name, getattr(self, name), "allowed: a finite number >= 0")
        if not (math.isfinite(self.wait_base) and self.wait_base > 0.0):
            raise ParameterError("wait_base", self.wait_base, "allowed: a finite number > 0")
        self._validate_imperfections()
        if 1 <= self.capacity < self.n0:
            raise ParameterError(
                "capacity",
                self.capacity,
                f"allowed: 0 (unlimited) or at least n0={self.n0}, "
                "or the task could never finish",
            )
        from .rules import registry  # only the rule check needs the registry

        if self.rule not in registry:
            raise ParameterError(
                "rule", self.rule, f"allowed: {', '.join(registry.names())}"
            )
        check_rule_parameters(self.rule, {n: getattr(self, n) for n in RULE_PARAMETERS})
        if self.rng_bits or self.rng_bias:
            _check_timer_rule(self)

    def _validate_imperfections(self) -> None:
        for name in ("sense_noise", "sense_step", "sense_threshold", "rng_bias"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(name, value, "allowed: a finite number >= 0 (0: ideal)")
        # a turn's sigma past the whole circle blurs nothing more (and keeps a heading's floor in range)
        if not (math.isfinite(self.heading_noise) and 0.0 <= self.heading_noise <= 360.0):
            raise ParameterError("heading_noise", self.heading_noise, "allowed: degrees in [0, 360] (0: ideal)")
        if not (0.0 < self.sense_range <= 180.0):
            raise ParameterError("sense_range", self.sense_range,
                                 "allowed: degrees in (0, 180] (180: the whole zone)")
        if self.rng_bits > MAX_RNG_BITS:
            raise ParameterError("rng_bits", self.rng_bits,
                                 f"allowed: 0 (a full double) or 1..{MAX_RNG_BITS} bits")
        if not (0.0 <= self.fail_rate < 1.0):
            raise ParameterError("fail_rate", self.fail_rate,
                                 "allowed: a probability per robot and step in [0, 1)")
        if self.fail_mode not in FAIL_MODES:
            raise ParameterError("fail_mode", self.fail_mode, f"allowed: {', '.join(FAIL_MODES)}")
        if self.fail_mode != _DEFAULTS["fail_mode"] and self.fail_rate == 0.0:
            # as layout_seed: it would change the point's seed without changing a trial
            raise ParameterError("fail_mode", self.fail_mode,
                                 f"allowed: {_DEFAULTS['fail_mode']} unless fail_rate > 0 (fail_rate is 0)")

    @functools.cached_property
    def imperfect(self) -> bool:
        """True when any imperfection of real robots is away from its ideal default."""
        return any(getattr(self, name) != _DEFAULTS[name] for name in IMPERFECTIONS)

    # -- derived values -------------------------------------------------------

    @property
    def n_objects(self) -> int:
        """``N``, the number of objects."""
        return len(self.state_units)

    # -- conversion -----------------------------------------------------------

    def replace(self, **changes: Any) -> "Params":
        """A copy with some parameters changed (validated again).

        Parameters
        ----------
        **changes
            New values by MODEL.md name; an unknown name is an error.
        """
        unknown = set(changes) - set(names())
        if unknown:
            bad = sorted(unknown)[0]
            raise ParameterError(bad, changes[bad], f"unknown parameter; known: {', '.join(names())}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every parameter by its MODEL.md name, JSON-ready."""
        # Every field is a scalar but the units: no need for asdict's deep copy,
        # which cost most of an engine call's overhead (about 40 us a point).
        d = {name: getattr(self, name) for name in names()}
        d["state_units"] = list(self.state_units)
        return d

    @functools.cached_property
    def _canonical(self) -> str:
        d = self.to_dict()
        for name in ADDED:
            if d[name] == _DEFAULTS[name]:
                del d[name]
        return json.dumps(d, sort_keys=True, separators=(",", ":"))

    def canonical_json(self) -> str:
        """A canonical text of the parameters: sorted keys, no spaces.

        Two parameter sets with equal values give the same text, so it serves
        as the point's identity in seeds and in the results store. Parameters
        in :data:`ADDED` are left out while at their default (MODEL.md
        section 10: a new parameter at its default stays out of the seed).
        Computed once per (immutable) parameter set.
        """
        return self._canonical

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "Params":
        """Build from a mapping of MODEL.md names; unknown names are an error.

        Parameters
        ----------
        values : mapping
            Parameter values by MODEL.md name (``state_units``, ``rule`` and
            ``robots`` required, the others defaulted).
        """
        known = set(names())
        for key in values:
            if key not in known:
                raise ParameterError(
                    key, values[key], f"unknown parameter; known: {', '.join(names())}"
                )
        for required, what in (("state_units", "a list of positive numbers"),
                               ("rule", "a rule name"), ("robots", "a positive integer")):
            if required not in values:
                raise ParameterError(required, None, f"required: {what}")
        return cls(**dict(values))


def check_rule_parameters(rule: str, values: Mapping[str, Any]) -> None:
    """Refuse a rule parameter away from its default for a registered rule that does not read it.

    Parameters
    ----------
    rule : str
        A registered rule's name.
    values : mapping
        Parameter name -> value; names outside :data:`RULE_PARAMETERS` are
        ignored, so a search space's or a ``--set``'s values can be checked
        before any point is built.

    Raises
    ------
    ParameterError
        Naming the parameter, the value and the rules that read it.
    """
    from .rules import registry  # only the rule checks need the registry
    from .rules.memory import parameters_read

    read = parameters_read(registry.get(rule))
    if read is None:
        return
    for name in RULE_PARAMETERS:
        if name in values and values[name] != _DEFAULTS[name] and name not in read:
            readers = [r.name for r in registry if name in (parameters_read(r) or ())]
            raise ParameterError(
                name, values[name],
                f"allowed: only {_DEFAULTS[name]} for rule {rule}, which does not read it "
                f"(read by {', '.join(readers) or 'no registered rule'})")


def _check_timer_rule(params: "Params") -> None:
    """A rule with a compiled kernel of its own draws from the stream directly, past the robot's timer."""
    from .rules import registry
    from .rules.memory import KernelMemoryRule, memory_of

    rule = registry.get(params.rule)
    if (rule.kernel is not None and not rule.builtin) or isinstance(memory_of(rule), KernelMemoryRule):
        name = "rng_bits" if params.rng_bits else "rng_bias"
        raise ParameterError(name, getattr(params, name),
                             f"allowed: only {_DEFAULTS[name]} for rule {params.rule}, whose compiled kernel "
                             "draws from the stream itself, not through the robot's timer")


@functools.cache
def names() -> tuple[str, ...]:
    """All parameter names, in the order of the dataclass."""
    return tuple(f.name for f in fields(Params))


def defaults() -> dict[str, Any]:
    """The default of every parameter that has one (all but ``state_units``, ``rule``, ``robots``)."""
    return {
        f.name: f.default
        for f in fields(Params)
        if f.default is not dataclasses.MISSING
    }


_DEFAULTS = defaults()


# -- coercion from Python values, TOML values and command-line text -----------


def parse_value(name: str, text: str) -> Any:
    """Parse the text of ``--set name=text`` into the parameter's type.

    A list is written in brackets: ``[1,1,4,8]``.

    Parameters
    ----------
    name : str
        The parameter's name.
    text : str
        Its value as typed.
    """
    if name not in names():
        raise ParameterError(name, text, f"unknown parameter; known: {', '.join(names())}")
    text = text.strip()
    if name == "state_units":
        if not (text.startswith("[") and text.endswith("]")):
            raise ParameterError(name, text, "allowed: a list in brackets, e.g. [1,1,4,8]")
        inner = text[1:-1].strip()
        items = [s.strip() for s in inner.split(",")] if inner else []
        return [_parse_number(name, s) for s in items]
    if name in _INT_MIN or name in _FLOATS:
        return _parse_number(name, text)
    if name in _BOOLS:
        return _coerce_bool(name, text)
    return text


def _parse_number(name: str, text: str) -> float | int:
    # int() and float() also take other scripts' digits (full-width "３"),
    # which nobody types on purpose: a number here is ASCII.
    if not text.isascii():
        raise ParameterError(name, text, "allowed: a number, in ASCII digits")
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        raise ParameterError(name, text, "allowed: a number") from None


def _coerce_units(value: Any) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ParameterError("state_units", value, "allowed: a non-empty list of positive finite numbers")
    if type(value) is tuple and value and all(type(u) is float and 0.0 < u < math.inf for u in value):
        return value  # (a Params' own units: replace() and a scenario's points)
    units = []
    for u in value:
        if isinstance(u, bool) or not isinstance(u, (int, float)) and not hasattr(u, "__float__"):
            raise ParameterError("state_units", list(value), "allowed: a non-empty list of positive finite numbers")
        try:
            f = float(u)
        except OverflowError:  # an integer past the largest float
            f = math.inf
        if not (math.isfinite(f) and f > 0.0):
            raise ParameterError("state_units", u, "allowed: each unit a positive finite number")
        units.append(f)
    if not units:
        raise ParameterError("state_units", [], "allowed: a non-empty list of positive finite numbers")
    return tuple(units)


def _coerce_int(name: str, value: Any) -> int:
    if type(value) is int:  # the common case (a study builds thousands of points): the checks below, less
        return check_int(name, value)
    if isinstance(value, bool):
        raise ParameterError(name, value, "allowed: an integer")
    if isinstance(value, str):
        value = _parse_number(name, value)
    if isinstance(value, float):
        if not value.is_integer():
            raise ParameterError(name, value, "allowed: an integer")
        return check_int(name, int(value))
    try:
        return check_int(name, operator.index(value))  # (a store and the engines hold 64 bits)
    except TypeError:
        raise ParameterError(name, value, "allowed: an integer") from None


def _coerce_float(name: str, value: Any) -> float:
    if type(value) is float and value == value:  # the common case: a float, not NaN (the checks below)
        return value + 0.0
    if isinstance(value, bool):
        raise ParameterError(name, value, "allowed: a number")
    if isinstance(value, str):
        value = _parse_number(name, value)
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "allowed: a number") from None
    except OverflowError:  # an integer past the largest float (10**400)
        raise ParameterError(name, value, "allowed: a finite number") from None
    if math.isnan(f):
        raise ParameterError(name, value, "allowed: a number, not NaN")
    # -0.0 + 0.0 is 0.0: Params(alpha=-0.0) == Params(alpha=0.0) (and hash alike),
    # so they must have one canonical JSON too, or a point's stored key, its
    # seed and a cache keyed by Params could disagree.
    return f + 0.0


def _coerce_bool(name: str, value: Any) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lower() in ("true", "false", "1", "0", "yes", "no"):
        return value.strip().lower() in ("true", "1", "yes")
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    raise ParameterError(name, value, "allowed: true or false")


def _coerce_str(name: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ParameterError(name, value, "allowed: a name")
    return value
