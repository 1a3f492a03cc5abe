"""The firmware generator: the C controller configured for a parameter set (``docs/firmware.md``).

The C sources beside this module (``weaverbots.h``, ``weaverbots.c``, and the
host-only ``weaverbots_hil.c``) are package data. This module

* turns a :class:`~weaverbots.params.Params` into the controller's integer
  parameters (:func:`configure`), refusing what the C form cannot represent;
* writes ``weaverbots_config.h`` (the constants and tables), a host test
  harness and an example Arduino-class sketch (:func:`write_firmware`);
* builds the library with a C compiler, for the hardware-in-the-loop driver
  (:func:`build_host_library`) and for its sizes (:func:`measure_sizes`);
* evaluates the model's own rule on the same 16-bit random numbers the C code
  draws (:class:`Timer16`, :func:`decide16`), and says when a decision falls
  in the rounding band of the fixed-point arithmetic (:func:`heading_error`,
  :func:`wait_error`), where the two may differ.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from .._io import OutputError, ensure_folder, write_text
from ..study_folder import StudyFolder, claim
from ..errors import ParameterError, WeaverbotsError
from ..rng import RobotRandom
from ..rules import registry
from ..rules.adaptive import ADAPTIVE, FAILS, K_MAX, K_MIN, LAST_KE, STANDOUT, Adaptive
from ..rules.builtin import exploration_angle, exploration_coefficient, power, sees_a_better_object
from ..rules.memory import MemoryRule, memory_rule

#: The C library (package data), and the host-only hardware-in-the-loop harness.
LIBRARY = ("weaverbots.h", "weaverbots.c")
HIL_SOURCE = "weaverbots_hil.c"
HIL_HEADER = "weaverbots_hil.h"
CONFIG = "weaverbots_config.h"
HARNESS = "weaverbots_test.c"
SKETCH_FOLDER = "weaverbots_robot"
SKETCH = f"{SKETCH_FOLDER}.ino"
#: The flags CI compiles the library with: warnings are errors.
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
CORTEX_M0PLUS = ("-mcpu=cortex-m0plus", "-mthumb")

#: Rule codes and feature bits of weaverbots.h.
RULE_CODES = {"random": 0, "local": 1, "exploring": 2, "rvb": 3}
ON_EQUAL, SELFTUNE, FAILURES, WAIT, RESET_WAIT = 0x01, 0x02, 0x04, 0x08, 0x10
#: The largest number of sectors (weaverbots.h's WB_MAX_SECTORS) and of self-tuned scales.
MAX_SECTORS = 254
MAX_TUNE = 255
#: Largest height the C scan takes (uint16_t).
MAX_HEIGHT = 65535
#: Parameters of the robot's controller (the others are the task's or the swarm's).
CONTROLLER_PARAMETERS = ("alpha", "ke_base", "rvb_on_equal", "reset_wait", "s_time", "f_time", "w_time",
                         "b_time", "time_limit", "tune_step", "fail_growth", "wait_base", "wait_gamma")

#: Largest error of the C code's log2 (wb_log2_q16, over every height 1..65535) and of its
#: 2^-x (wb_exp2_neg_q16, over every x = f / 2^16), in units of the function's value;
#: tests/test_firmware.py measures both exhaustively and holds them to these.
LOG2_ERROR = 1.0 * 2.0**-16
EXP2_ERROR = 1.05 * 2.0**-16

_Q16, _Q24, _Q32 = 2.0**16, 2.0**24, 2.0**32


def _curve_tables() -> tuple[list[int], list[int]]:
    """The 257-entry tables of weaverbots.c: the curvature of log2(1+x) (times 2^16) and of 2^-x (times 2^17)."""
    log2 = [math.floor((math.log2(1.0 + i / 256.0) - i / 256.0) * _Q16 + 0.5) for i in range(257)]
    exp2 = [math.floor((1.0 - i / 512.0 - 2.0 ** (-i / 256.0)) * 2.0**17 + 0.5) for i in range(257)]
    return log2, exp2


LOG2_CURVE, EXP2_CURVE = _curve_tables()


class FirmwareError(ParameterError):
    """A rule or parameter the C controller cannot represent."""


def _fixed(name: str, value: float, bits: int, limit: float, shown: float | None = None, what: str = "") -> int:
    """``value`` times ``2**bits``, rounded to the nearest integer, refused at or above ``limit``.

    ``shown`` and ``what``: the parameter as the user gave it, where ``value``
    is a product of it (the wait's ``w_time * wait_base``), and the limit said
    in its terms.
    """
    if not value < limit:
        raise FirmwareError(name, value if shown is None else shown,
                            f"allowed in the C controller: {what or f'below {limit:g}'} "
                            f"(it is held as an integer times 2^-{bits})")
    return math.floor(value * 2.0**bits + 0.5)


def self_tuning_scales(tune_step: float) -> list[float]:
    """Every value the self-tuned scale ``k`` takes in floating point, ascending.

    ``k`` starts at 1 and moves by ``min(K_MAX, k (1 + tune_step))`` and
    ``max(K_MIN, k / (1 + tune_step))`` (:class:`~weaverbots.rules.adaptive.Adaptive`);
    enumerating them with the same double arithmetic lets the C controller
    keep ``k`` as an index into tables, exact to the bit.
    """
    seen, todo = {1.0}, [1.0]
    while todo:
        k = todo.pop()
        for nxt in (min(K_MAX, k * (1.0 + tune_step)), max(K_MIN, k / (1.0 + tune_step))):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
                if len(seen) > MAX_TUNE:
                    raise FirmwareError("tune_step", tune_step,
                                        f"allowed in the C controller: a step whose self-tuned scale takes at "
                                        f"most {MAX_TUNE} values in floating point (this one takes more; "
                                        "e.g. 0.25, 0.5, 1, 2)")
    return sorted(seen)


@dataclass(frozen=True)
class FirmwareConfig:
    """The controller's integer parameters for one parameter set (``wb_params`` of weaverbots.h).

    Made by :func:`configure`; the names of ``wb_params`` in brackets.

    Attributes
    ----------
    params : Params
        The parameter set it was made from.
    rule_code, features : int
        The base rule's code (``rule``: random, local, exploring, rvb) and the
        feature bits (``features``: rvb on equal values, reset wait, the
        adaptive rules' self-tuning, failures and value-dependent wait).
    sectors : int
        ``N``, the objects around the border (``sectors``).
    ticks : tuple of int
        ``s_time``, ``f_time``, ``w_time`` and ``b_time`` in ticks (``s_ticks`` .. ``b_ticks``).
    wait_cap : int
        ``time_limit + 1``, the longest value-dependent wait (0 without one).
    alpha_q16 : int
        ``alpha`` of eq. 4 times 2^16.
    ke_q16 : int
        ``KeBase N / 360``, Ke at ``Rv = 1`` in sectors, times 2^16.
    fail_q24 : int
        ``fail_growth`` times 2^24.
    wait_q16, gamma_q16 : int
        ``w_time wait_base`` and ``wait_gamma`` times 2^16.
    tune_k : tuple of float
        The self-tuned scales ``k`` a robot can reach, in order (empty without self-tuning).
    tune : tuple of (int, int, int)
        For each of them: ``k`` times 2^24, and the index after a wait that
        ended alone and after others joined (``tune_k``, ``tune_up``, ``tune_down``).
    tune_start : int
        The index of ``k = 1``, where every robot starts.
    """

    params: object
    rule_code: int
    features: int
    sectors: int
    ticks: tuple[int, int, int, int]
    wait_cap: int
    alpha_q16: int
    ke_q16: int
    fail_q24: int
    wait_q16: int
    gamma_q16: int
    tune_k: tuple[float, ...] = ()
    tune: tuple[tuple[int, int, int], ...] = ()  # (k times 2^24, index up, index down)
    tune_start: int = 0

    @property
    def rule(self) -> str:
        """The rule's name."""
        return self.params.rule

    @property
    def adaptive(self) -> Adaptive | None:
        """The adaptive rule it is, or None for one of the paper's."""
        return ADAPTIVE[self.rule][0] if self.rule in ADAPTIVE else None

    def struct_values(self) -> dict[str, int]:
        """The fields of ``wb_params`` but the tables, by name."""
        s, f, w, b = self.ticks
        return {"rule": self.rule_code, "features": self.features, "sectors": self.sectors,
                "tune_start": self.tune_start, "s_ticks": s, "f_ticks": f, "w_ticks": w, "b_ticks": b,
                "wait_cap": self.wait_cap, "alpha_q16": self.alpha_q16, "ke_q16": self.ke_q16,
                "fail_q24": self.fail_q24, "wait_q16": self.wait_q16, "gamma_q16": self.gamma_q16}

    # -- the rounding band --------------------------------------------------------

    def heading_error(self, vmax: float, vmin: float, scale: float = 1.0, fails: float = 0.0) -> float:
        """A bound, in sectors, on how far the C heading is from the model's (eq. 5, step 5).

        For a scan whose lifted values run from ``vmin`` to ``vmax``, with the
        robot's Ke scale ``scale`` (1 for the paper's rvb) and its run of
        lonely waits ``fails``. The model goes to ``floor(x)`` of its heading
        ``x = b + theta_e N / 360 + 1/2``; the C code to ``floor`` of its own,
        within this bound of ``x``. So they agree unless ``x`` lies within it
        of a whole number (the rounding band).

        Parameters
        ----------
        vmax, vmin : float
            The largest and smallest lifted values of the scan.
        scale : float
            The robot's self-tuned scale of Ke.
        fails : float
            The robot's run of waits that ended alone.
        """
        p = self.params
        alpha, alpha_c = p.alpha, self.alpha_q16 / _Q16
        s, s_c = p.ke_base * self.sectors / 360.0, self.ke_q16 / _Q16
        # k (at most 16) and fail_growth are held times 2^24, rounded: the error of
        # k (1 + fail_growth f) is at most 2^-25 (1 + fail_growth f) + k f 2^-25
        dscale = 2.0**-25 * (16.0 * scale + 17.0 * fails + 1.0)
        if vmax == vmin:  # Rv = 1: log2 is exactly 0 and 2^0 exactly 1
            return abs(s_c - s) * scale + s * dscale + 4.0 * scale * 2.0**-32 + 2.0**-31 + 1e-9
        d = math.log2(vmax / vmin)
        g = 2.0 ** (-alpha * d)
        dy = alpha_c * 2.0 * LOG2_ERROR + abs(alpha_c - alpha) * d + 2.0**-16  # alpha log2 Rv
        whole = max(0, math.floor(alpha * d - dy))
        dg = math.log(2.0) * g * 2.0**dy * dy + EXP2_ERROR * 2.0**-whole
        dk = (abs(s_c - s) * g + s_c * dg) * scale + s * g * dscale + 4.0 * scale * 2.0**-32
        return dk + 2.0**-31 + 1e-9  # + the heading's own rounding, and the double arithmetic's

    def wait_error(self, s: float) -> float:
        """A bound, in ticks, on how far the C value-dependent wait is from the model's before rounding.

        Parameters
        ----------
        s : float
            The stand-out of the robot's object in its scan.
        """
        p = self.params
        gamma, gamma_c = p.wait_gamma, self.gamma_q16 / _Q16
        base, base_c = p.w_time * p.wait_base, self.wait_q16 / _Q16
        d = math.log2(s)
        x = 2.0 ** (gamma * d)
        if d == 0.0:  # s = 1: 2^0 is exact, and so is the model's x = w_time wait_base
            return abs(base_c - base)
        dy = gamma_c * 2.0 * LOG2_ERROR + abs(gamma_c - gamma) * d + 2.0**-16
        dx = math.log(2.0) * x * 2.0**dy * dy + 2.0 * EXP2_ERROR * 2.0 ** math.floor(gamma * d + dy)
        return abs(base_c - base) * x + base_c * dx + 2.0**-31 + 1e-9 * base * x

    def max_heading_error(self) -> float:
        """The largest :meth:`heading_error` of the paper's rvb over every ratio ``Vmax / Vmin`` a scan can hold."""
        return max(self.heading_error(2.0 ** (j / 256.0), 1.0) for j in range(0, 16 * 256 + 1))


def rule_code(rule: str) -> tuple[int, int]:
    """The C controller's rule code and feature bits of a rule, or a :class:`FirmwareError`."""
    if rule in RULE_CODES:
        return RULE_CODES[rule], 0
    if rule in ADAPTIVE:
        a = ADAPTIVE[rule][0]
        return RULE_CODES["rvb" if a.rvb else "exploring"], (
            (SELFTUNE if a.selftune else 0) | (FAILURES if a.failures else 0) | (WAIT if a.wait else 0))
    what = "it has no C form" if rule in registry else "it is not a known rule"
    raise FirmwareError("rule", rule, f"{what}; allowed (rules with a C form): {', '.join([*RULE_CODES, *ADAPTIVE])}")


def configure(params) -> FirmwareConfig:
    """The controller for ``params`` (its rule and the parameters of :data:`CONTROLLER_PARAMETERS`).

    Parameters
    ----------
    params : Params
        The parameter set: the rule and the values the robot holds.

    Raises
    ------
    FirmwareError
        A rule with no C form, or a value the C integers cannot hold; one
        line naming the field, the value and what is allowed.
    """
    code, features = rule_code(params.rule)
    if params.rvb_on_equal and code == RULE_CODES["rvb"]:
        features |= ON_EQUAL
    if params.reset_wait:
        features |= RESET_WAIT
    n = params.n_objects
    if n > MAX_SECTORS:
        raise FirmwareError("sectors", n, f"allowed in the C controller: at most {MAX_SECTORS}")
    ticks = []
    for name in ("s_time", "f_time", "w_time", "b_time"):
        value = getattr(params, name)
        if value > 65535:
            raise FirmwareError(name, value, "allowed in the C controller: at most 65535 ticks (uint16_t)")
        ticks.append(value)
    wait_cap = 0
    if features & WAIT:
        if params.time_limit + 1 > 65535:
            raise FirmwareError("time_limit", params.time_limit,
                                "allowed in the C controller with a value-dependent wait: at most 65534 "
                                "(the longest wait, time_limit + 1, is a uint16_t)")
        wait_cap = params.time_limit + 1
    tune_k: tuple[float, ...] = ()
    tune: tuple[tuple[int, int, int], ...] = ()
    start = 0
    if features & SELFTUNE:
        ks = self_tuning_scales(params.tune_step)
        index = {k: i for i, k in enumerate(ks)}
        tune_k = tuple(ks)
        tune = tuple((math.floor(k * _Q24 + 0.5), index[min(K_MAX, k * (1.0 + params.tune_step))],
                      index[max(K_MIN, k / (1.0 + params.tune_step))]) for k in ks)
        start = index[1.0]
    uses = lambda flag: bool(features & flag)  # noqa: E731
    return FirmwareConfig(
        params=params, rule_code=code, features=features, sectors=n, ticks=tuple(ticks), wait_cap=wait_cap,
        alpha_q16=_fixed("alpha", params.alpha, 16, 256.0) if code == RULE_CODES["rvb"] else 0,
        ke_q16=math.floor(params.ke_base * n / 360.0 * _Q16 + 0.5) if code == RULE_CODES["rvb"] else 0,
        fail_q24=_fixed("fail_growth", params.fail_growth, 24, 256.0) if uses(FAILURES) else 0,
        wait_q16=_fixed("wait_base", params.w_time * params.wait_base, 16, 65536.0, params.wait_base,
                        f"w_time * wait_base below 65536, so wait_base below {65536.0 / params.w_time:g} at "
                        f"w_time={params.w_time}") if uses(WAIT) else 0,
        gamma_q16=_fixed("wait_gamma", params.wait_gamma, 16, 256.0) if uses(WAIT) else 0,
        tune_k=tune_k, tune=tune, tune_start=start,
    )


# -- the model on the C code's 16-bit random numbers ---------------------------------


class Timer16(RobotRandom):
    """A trial's stream as the robot's timer gives it: each number is the top 16 bits of one 64-bit draw.

    :class:`weaverbots.rng.RobotRandom` at ``rng_bits=16`` (``random()`` is
    ``r / 2**16``, ``below(k)`` is ``floor(r k / 2**16)``, no draw when
    ``k == 1``, as in weaverbots.c), so the model's rules
    (:mod:`weaverbots.rules.builtin`) run unchanged on the same numbers as
    the C code; and ``drawn`` lists the numbers drawn.

    Parameters
    ----------
    rng : TrialRandom
        The trial's stream.
    """

    __slots__ = ("drawn",)

    def __init__(self, rng):
        super().__init__(rng, bits=16)
        self.drawn: list[int] = []

    def sample(self) -> int:
        """The next 16-bit number: the top 16 bits of one draw."""
        r = self.stream.next_u64() >> 48
        self.drawn.append(r)
        return r

    def random(self) -> float:
        """A number on [0, 1) from one 16-bit sample: ``r / 2**16`` (:func:`weaverbots.rng.timer_uniform`)."""
        return self.sample() * 2.0**-16


@dataclass
class Decision:
    """One decision of the model on 16-bit numbers: the target, and whether it fell in the rounding band."""

    target: int
    in_band: bool
    heading: float | None = None  # rvb: the model's x = b + theta_e N / 360 + 1/2, in sectors
    wait: float | None = None     # value-dependent wait before rounding, in ticks


def _near(x: float, boundary_offset: float, bound: float) -> bool:
    """``x`` within ``bound`` of ``k + boundary_offset`` for a whole ``k``."""
    y = x - boundary_offset
    return abs(y - round(y)) < bound


def decide16(config: FirmwareConfig, values: np.ndarray, rng, memory: np.ndarray | None = None,
             t: int = 0) -> Decision:
    """The model's own rule, evaluated on :class:`Timer16` numbers of ``rng``, and its rounding band.

    Parameters
    ----------
    config : FirmwareConfig
        The controller.
    values : ndarray of float64
        The scan.
    rng : TrialRandom
        The stream the 16-bit numbers are taken from (:class:`Timer16`).
    memory : ndarray of float64, optional
        The robot's memory, for an adaptive rule (updated as the rule's
        ``choose`` updates it).
    t : int
        The step.
    """
    params = config.params
    timer = Timer16(rng)
    adaptive = config.adaptive
    scale, fails = 1.0, 0.0
    if adaptive is None:
        target = registry.get(params.rule).choose(values, timer, params)
    else:
        scale = adaptive.scale(memory, params)
        fails = float(memory[FAILS]) if adaptive.failures else 0.0
        target = adaptive.choose(values, timer, params, memory, t)
    decision = Decision(int(target), False)
    lifted = values[values > 0.0]
    explored = config.rule_code == RULE_CODES["rvb"] and (
        sees_a_better_object(values) or (params.rvb_on_equal and lifted.size >= 2))
    if explored:
        vmax, vmin = float(lifted.max()), float(lifted.min())
        ties = np.flatnonzero(values == vmax)
        b = int(ties[(timer.drawn[0] * ties.size) >> 16]) if ties.size > 1 else int(ties[0])
        if adaptive is None:
            ke = exploration_coefficient(vmax / vmin, params.alpha, params.ke_base)
        else:
            ke = float(memory[LAST_KE])
        u = timer.drawn[-1] * 2.0**-16
        x = b + exploration_angle(ke, u) * values.size / 360.0 + 0.5
        decision.heading = x
        decision.in_band = _near(x, 0.0, config.heading_error(vmax, vmin, scale, fails))
    if adaptive is not None and adaptive.wait:
        s = float(memory[STANDOUT])
        w = params.w_time * params.wait_base * power(s, params.wait_gamma)
        decision.wait = w
        if w < params.time_limit + 1 and _near(w, 0.5, config.wait_error(s)):
            decision.in_band = True
    return decision


class BandCounter:
    """Counts the decisions of a :func:`timer16_rule` that fell in the rounding band."""

    def __init__(self) -> None:
        self.in_band = 0
        self.decisions = 0

    def reset(self) -> None:
        self.in_band = self.decisions = 0

    def count(self, decision: Decision) -> int:
        self.decisions += 1
        self.in_band += decision.in_band
        return decision.target


class _Timer16Memory(MemoryRule):
    """An adaptive rule whose decisions are :func:`decide16`'s (its other events are the rule's own)."""

    def __init__(self, config: FirmwareConfig, counter: BandCounter):
        self.config, self.counter, self.base = config, counter, config.adaptive
        self.size = self.base.size

    def reads(self):
        return self.base.reads()

    def start(self, memory, params):
        self.base.start(memory, params)

    def choose(self, values, rng, params, memory, t):
        return self.counter.count(decide16(self.config, values, rng, memory, t))

    def join(self, memory, occupancy, t, params):
        return self.base.join(memory, occupancy, t, params)

    def full(self, memory, t, params):
        self.base.full(memory, t, params)

    def others_join(self, memory, occupancy, t, params):
        self.base.others_join(memory, occupancy, t, params)

    def give_up(self, memory, occupancy, t, params):
        self.base.give_up(memory, occupancy, t, params)


_timer16_rules: dict[str, tuple[str, BandCounter]] = {}


def timer16_rule(config: FirmwareConfig) -> tuple[str, BandCounter]:
    """Register the model's rule on 16-bit numbers (:func:`decide16`) for ``config``: its name and band counter.

    A plain Python rule (the reference engine runs it): the simulator making
    the controller's decisions in floating point, on the same numbers.
    """
    text = repr(sorted(config.struct_values().items())) + repr(config.tune)
    name = "timer16-" + config.rule + "-" + hashlib.blake2b(text.encode(), digest_size=4).hexdigest()
    if name not in _timer16_rules:
        counter = BandCounter()
        if config.adaptive is None:
            registry.register(name, lambda values, rng, params: counter.count(decide16(config, values, rng)),
                              description=f"{config.rule} on 16-bit random numbers", replace=True)
        else:
            memory_rule(name, _Timer16Memory(config, counter), description=f"{config.rule} on 16-bit random numbers",
                        replace=True)
        _timer16_rules[name] = (name, counter)
    return _timer16_rules[name]


# -- files ------------------------------------------------------------------------


def _source(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def _c_list(values, per_line: int = 12) -> str:
    items = [str(int(v)) for v in values]
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return "{ \\\n    " + ", \\\n    ".join(lines) + " \\\n}"


def config_header(config: FirmwareConfig) -> str:
    """``weaverbots_config.h``: the parameters as constants, and the tables."""
    p = config.params
    v = config.struct_values()
    rule_macro = {0: "WB_RANDOM", 1: "WB_LOCAL", 2: "WB_EXPLORING", 3: "WB_RVB"}[config.rule_code]
    flags = [name for flag, name in ((ON_EQUAL, "WB_ON_EQUAL"), (SELFTUNE, "WB_SELFTUNE"),
                                     (FAILURES, "WB_FAILURES"), (WAIT, "WB_WAIT"),
                                     (RESET_WAIT, "WB_RESET_WAIT")) if config.features & flag]
    read = [f"{name}={getattr(p, name)!r}" for name in CONTROLLER_PARAMETERS]
    lines = [
        "/* weaverbots_config.h: generated by `weaverbots firmware`; do not edit (generate again). */",
        f"/* rule {p.rule}, {config.sectors} sectors; {', '.join(read)} */",
    ]
    if config.rule_code == RULE_CODES["rvb"]:
        lines.append(f"/* the C heading is within {config.max_heading_error():.3g} of a sector of the "
                     "model's (docs/firmware.md) */")
    lines += [
        "#ifndef WEAVERBOTS_CONFIG_H",
        "#define WEAVERBOTS_CONFIG_H",
        "",
        f"#define WB_RULE {rule_macro}",
        f"#define WB_FEATURES ({' | '.join(flags) if flags else '0u'})",
        f"#define WB_SECTORS {v['sectors']}u",
        f"#define WB_S_TICKS {v['s_ticks']}u",
        f"#define WB_F_TICKS {v['f_ticks']}u",
        f"#define WB_W_TICKS {v['w_ticks']}u",
        f"#define WB_B_TICKS {v['b_ticks']}u",
        f"#define WB_WAIT_CAP {v['wait_cap']}u",
        f"#define WB_ALPHA_Q16 {v['alpha_q16']}ul /* alpha = {p.alpha!r} */",
        f"#define WB_KE_Q16 {v['ke_q16']}ul /* KeBase N / 360 = {p.ke_base * config.sectors / 360.0!r} sectors */",
        f"#define WB_FAIL_Q24 {v['fail_q24']}ul",
        f"#define WB_WAIT_Q16 {v['wait_q16']}ul",
        f"#define WB_GAMMA_Q16 {v['gamma_q16']}ul",
        f"#define WB_TUNE_LEN {len(config.tune)}",
        f"#define WB_TUNE_START {v['tune_start']}u",
    ]
    if config.tune:
        lines += [
            f"#define WB_TUNE_K {_c_list([k for k, _, _ in config.tune], 6)}",
            f"#define WB_TUNE_UP {_c_list([u for _, u, _ in config.tune])}",
            f"#define WB_TUNE_DOWN {_c_list([d for _, _, d in config.tune])}",
        ]
    lines += [
        "",
        "/* log2(1 + i/256) - i/256 times 2^16, and 1 - x/2 - 2^-x at x = i/256 times 2^17 */",
        f"#define WB_LOG2_CURVE {_c_list(LOG2_CURVE)}",
        f"#define WB_EXP2_CURVE {_c_list(EXP2_CURVE)}",
        "",
        "#endif /* WEAVERBOTS_CONFIG_H */",
        "",
    ]
    return "\n".join(lines)


@dataclass
class Vector:
    """One decision of the host harness: a scan, the 16-bit numbers to draw, the expected sector."""

    heights: list[int]
    draws: list[int]
    target: int
    wait: int | None = None


class _Replay:
    """A stream that hands out given 64-bit numbers (the harness's 16-bit numbers, shifted up)."""

    def __init__(self, draws: list[int]):
        self.draws = list(draws)

    def next_u64(self) -> int:
        return self.draws.pop(0) << 48


def golden_vectors(config: FirmwareConfig, count: int = 64, seed: int = 23) -> list[Vector]:
    """Scans and 16-bit numbers with the model's decision, none in the rounding band (for the harness)."""
    gen = np.random.default_rng(seed)
    out: list[Vector] = []
    n = config.sectors
    while len(out) < count:
        heights = gen.integers(0, 4, n) * gen.integers(1, 19, n) * (gen.random(n) < 0.4)
        draws = [int(x) for x in gen.integers(0, 65536, 2)]
        memory = None
        if config.adaptive is not None:
            memory = np.zeros(config.adaptive.size)
            config.adaptive.start(memory, config.params)
        stream = _Replay(draws)
        decision = decide16(config, heights.astype(np.float64), stream, memory)
        if decision.in_band:
            continue
        used = draws[:len(draws) - len(stream.draws)]
        wait = None
        if config.adaptive is not None and config.adaptive.wait:
            wait = config.adaptive.join(memory, 1, 0, config.params)
        out.append(Vector([int(h) for h in heights], used, decision.target, wait))
    return out


def harness_source(config: FirmwareConfig, vectors: list[Vector]) -> str:
    """``weaverbots_test.c``: checks the library's decisions on the host against the model's."""
    n = config.sectors
    rows = []
    for v in vectors:
        draws = v.draws + [0] * (2 - len(v.draws))
        wait = -1 if v.wait is None else v.wait
        rows.append(f"    {{{{{', '.join(map(str, v.heights))}}}, {{{draws[0]}, {draws[1]}}}, "
                    f"{len(v.draws)}, {v.target}, {wait}}},")
    return _source("harness.c.in").replace("@SECTORS@", str(n)).replace("@COUNT@", str(len(vectors))) \
        .replace("@VECTORS@", "\n".join(rows)).replace("@RULE@", config.rule)


def sketch_source(config: FirmwareConfig) -> str:
    """The example sketch for an Arduino-class board."""
    return _source("sketch.ino.in").replace("@RULE@", config.rule).replace("@SECTORS@", str(config.sectors))


def output_names() -> tuple[str, ...]:
    return (*LIBRARY, CONFIG, HARNESS)


def check_out(out: str | os.PathLike) -> StudyFolder:
    """Claim, before anything is written, the ``--out`` folder (:func:`weaverbots.study_folder.claim`).

    A firmware folder has no key settings: a rerun writes the files of the
    configuration it is given (the rule, the sectors, the parameters) over
    the ones there.
    """
    study = claim(out, "firmware", {}, outputs=output_names(), folders=(SKETCH_FOLDER,))
    p = study.path
    sketch = p / SKETCH_FOLDER
    if sketch.exists() or sketch.is_symlink():
        if sketch.is_symlink() or not sketch.is_dir():
            raise OutputError(f"out: {str(sketch)!r} exists and is not a folder; allowed: a folder written "
                              "by weaverbots firmware")
        for entry in sketch.iterdir():
            if entry.name not in (SKETCH, *LIBRARY, CONFIG) or entry.is_symlink() or not entry.is_file():
                raise OutputError(f"out: {str(entry)!r} was not written by weaverbots firmware; nothing was "
                                  "written; allowed: a new or empty folder, or a folder written by weaverbots "
                                  "firmware")
    return study


def write_firmware(config: FirmwareConfig, out: str | os.PathLike) -> list[Path]:
    """Write the library, its configuration, the host harness and the sketch into ``out``.

    The folder is checked first (:func:`check_out`); on a refusal nothing is written.

    Parameters
    ----------
    config : FirmwareConfig
        The controller (:func:`configure`).
    out : path
        A new or empty folder, or one this function wrote before.

    Returns
    -------
    list of Path
        The files written.
    """
    study = check_out(out)
    files = {name: _source(name) for name in LIBRARY}
    files[CONFIG] = config_header(config)
    harness = harness_source(config, golden_vectors(config))
    sketch = sketch_source(config)
    folder = study.create()
    ensure_folder(folder / SKETCH_FOLDER)
    written = []
    for name, text in files.items():
        written.append(write_text(folder / name, text))
        written.append(write_text(folder / SKETCH_FOLDER / name, text))
    written.append(write_text(folder / HARNESS, harness))
    written.append(write_text(folder / SKETCH_FOLDER / SKETCH, sketch))
    return written


# -- compiling --------------------------------------------------------------------


class ToolchainError(WeaverbotsError):
    """A C compiler that is missing or fails."""


def _run(cmd: list[str], cwd: Path) -> str:
    try:
        done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    except FileNotFoundError:
        raise ToolchainError(f"compiler: {cmd[0]!r} was not found; allowed: a C99 compiler on PATH "
                             "(gcc, or the one CC names)") from None
    if done.returncode != 0:
        first = (done.stderr.strip().splitlines() or [""])[0]
        raise ToolchainError(f"compiler: {' '.join(cmd[:1])} failed: {first}")
    return done.stdout


def _lay_out(folder: Path, config: FirmwareConfig, extra: tuple[str, ...] = ()) -> None:
    for name in (*LIBRARY, *extra):
        (folder / name).write_text(_source(name), encoding="utf-8")
    (folder / CONFIG).write_text(config_header(config), encoding="utf-8")


def cffi_declarations() -> str:
    """The declarations of weaverbots.h and weaverbots_hil.h as cffi's ``cdef`` reads them.

    Comments, preprocessor lines and the C++ guard removed: the headers stay
    the one statement of the API.
    """
    text = "\n".join(_source(name) for name in ("weaverbots.h", HIL_HEADER))
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    lines = [line for line in text.splitlines()
             if not line.lstrip().startswith("#") and line.strip() not in ('extern "C" {', "}")]
    return "\n".join(lines)


def default_config() -> FirmwareConfig:
    """The controller of the paper's rvb on 15 sectors (what the host library is built with)."""
    from ..params import Params  # late: params sits above the rules this module reads

    return configure(Params(state_units=(1.0,) * 15, rule="rvb", robots=1))


def host_compiler() -> str:
    return os.environ.get("CC", "gcc")


def build_host_library(folder: str | os.PathLike) -> Path:
    """The host build (with the hardware-in-the-loop harness) as a shared library in ``folder``.

    Compiled with :data:`STRICT` (warnings are errors). The parameters are
    passed at run time (``wb_params``), so one build serves every point.
    """
    folder = Path(folder)
    _lay_out(folder, default_config(), (HIL_SOURCE, HIL_HEADER))
    lib = folder / "libweaverbots.so"
    _run([host_compiler(), *STRICT, "-O2", "-fPIC", "-shared", "weaverbots.c", HIL_SOURCE, "-o", lib.name], folder)
    return lib


@dataclass
class Sizes:
    """The compiled size of the library for one target."""

    target: str
    flags: str
    text: int
    data: int
    bss: int
    robot_bytes: int
    helpers: list[str] = field(default_factory=list)  # routines it calls from the compiler's runtime
    linked: int | None = None  # .text of the library linked alone with those routines (libgcc)

    def line(self) -> str:
        """One line for ``weaverbots firmware --sizes`` and the README."""
        with_helpers = "" if not self.helpers else (
            f"; {self.linked} linked with libgcc's {', '.join(self.helpers)}" if self.linked is not None
            else f"; plus libgcc's {', '.join(self.helpers)}")
        return (f"{self.target}, {self.flags}: .text {self.text} B, .data {self.data} B, .bss {self.bss} B"
                f"{with_helpers}; RAM per robot {self.robot_bytes} B (wb_robot)")


def _sizes(cc: str, size: str, nm: str, flags: tuple[str, ...], target: str, config: FirmwareConfig) -> Sizes:
    with tempfile.TemporaryDirectory(prefix="weaverbots-sizes-") as tmp:
        folder = Path(tmp)
        _lay_out(folder, config)
        (folder / "probe.c").write_text('#include "weaverbots.h"\nchar wb_robot_probe[sizeof(wb_robot)];\n')
        _run([cc, *STRICT, *flags, "-Os", "-c", "weaverbots.c", "-o", "wb.o"], folder)
        _run([cc, *STRICT, *flags, "-c", "probe.c", "-o", "probe.o"], folder)
        text, data, bss = (int(x) for x in _run([size, "wb.o"], folder).splitlines()[1].split()[:3])
        probe = [line.split() for line in _run([nm, "-S", "probe.o"], folder).splitlines()]
        robot = next(int(f[1], 16) for f in probe if f and f[-1] == "wb_robot_probe")
        helpers = sorted(f[-1] for f in (line.split() for line in _run([nm, "-u", "wb.o"], folder).splitlines()) if f)
        linked = None
        if helpers:  # what the library costs in flash with them: linked alone, every function kept
            try:
                _run([cc, *flags, "-Os", "-nostdlib", "-nostartfiles", "-Wl,-e,wb_config", "wb.o", "-lgcc",
                      "-o", "wb.elf"], folder)
                linked = int(_run([size, "wb.elf"], folder).splitlines()[1].split()[0])
            except ToolchainError:
                linked = None
    return Sizes(target, " ".join((*flags, "-Os")), text, data, bss, robot, helpers, linked)


def measure_sizes(config: FirmwareConfig | None = None) -> tuple[list[Sizes], list[str]]:
    """Sizes of the library for the host (``-Os``) and, where arm-none-eabi-gcc is installed, a Cortex-M0+.

    Parameters
    ----------
    config : FirmwareConfig, optional
        The controller to build (default: rvb at the model's defaults).

    Returns
    -------
    (sizes, skipped)
        The sizes, and for each target that could not be measured a line saying why.
    """
    config = config or default_config()
    out, skipped = [], []
    host = host_compiler()
    out.append(_sizes(host, "size", "nm", (), f"host ({host})", config))
    if shutil.which("arm-none-eabi-gcc"):
        out.append(_sizes("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", CORTEX_M0PLUS,
                          "Cortex-M0+ (arm-none-eabi-gcc)", config))
    else:
        skipped.append("Cortex-M0+: arm-none-eabi-gcc is not installed (Debian: apt-get install gcc-arm-none-eabi)")
    return out, skipped
