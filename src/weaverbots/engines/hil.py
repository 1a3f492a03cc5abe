"""Hardware in the loop: the engines run a point with every decision made by the compiled C controller.

The controller (:mod:`weaverbots.firmware`, ``docs/firmware.md``) is built for
the host with the strict flags of :data:`weaverbots.firmware.generate.STRICT`
and loaded through cffi; this is the only module that imports cffi. It is
reached through the public rule interfaces, so both engines drive it as they
drive any rule:

* a rule without memory is a compiled rule kernel
  (:func:`weaverbots.rules.compiled.kernel_rule`) whose Numba body calls the
  C function in nopython mode; the reference engine runs the same kernel;
* an adaptive rule is a compiled memory kernel
  (:func:`weaverbots.rules.memory.memory_kernel_rule`): the C robot
  (``wb_robot``, 12 bytes) lives in the robot's memory row, and each event
  of the step schema is one call into C.

The controller draws its 16-bit numbers from the trial's own stream (the top
16 bits of each 64-bit draw), and :func:`run_trials` runs the point's own
streams: trial ``i`` in the loop sees exactly the numbers trial ``i`` of the
simulated point sees.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
import threading

import cffi
import numpy as np

from ..errors import RuleError
from ..firmware.generate import (FirmwareConfig, FirmwareError, build_host_library, cffi_declarations, configure,
                                 timer16_rule)
from ..model import TrialBatch
from ..rng import PointSeed, TrialRandom, point_seed_of, trial_key
from ..rules.compiled import kernel_rule
from ..rules.memory import memory_kernel_rule

__all__ = ["Controller", "controller", "hil_rule", "run_trials", "run_timer16_trials", "library", "check_heights"]


#: What the C side returns for a scan that is not whole heights, of another length, or
#: for a kernel called with other parameters than it was built for.
NOT_HEIGHTS, OTHER_SECTORS, OTHER_PARAMETERS = -2, -3, -4

_ffi = cffi.FFI()
_ffi.cdef(cffi_declarations())
_lock = threading.RLock()
_lib = None
_controllers: dict[tuple, "Controller"] = {}
_rules: dict[tuple, str] = {}


def library():
    """``(ffi, lib)``: the host build of the controller, compiled on first use (once per process)."""
    global _lib
    with _lock:
        if _lib is None:
            with tempfile.TemporaryDirectory(prefix="weaverbots-hil-") as tmp:
                # once loaded, the library stays mapped: its file may go
                _lib = _ffi.dlopen(str(build_host_library(tmp)))
    return _ffi, _lib


def _key(config: FirmwareConfig) -> tuple:
    return (tuple(sorted(config.struct_values().items())), config.tune)


class Controller:
    """The compiled controller configured for one parameter set: a ``wb_params`` in C memory.

    Parameters
    ----------
    config : FirmwareConfig
        From :func:`weaverbots.firmware.configure`.
    """

    def __init__(self, config: FirmwareConfig):
        ffi, self.lib = library()
        self.config = config
        self.params = ffi.new("wb_params *")
        for name, value in config.struct_values().items():
            setattr(self.params, name, value)
        if config.tune:
            self._tables = (ffi.new("uint32_t[]", [k for k, _, _ in config.tune]),
                            ffi.new("uint8_t[]", [u for _, u, _ in config.tune]),
                            ffi.new("uint8_t[]", [d for _, _, d in config.tune]))
            self.params.tune_k, self.params.tune_up, self.params.tune_down = self._tables
        #: the address of the parameters, which the compiled kernels are built with
        self.address = int(ffi.cast("uintptr_t", self.params))

    def choose(self, values: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Decisions of a rule without memory on scans ``values`` (one row each).

        ``states`` (``uint64``, one per row) are the rows' stream states, each
        advanced by one draw per 16-bit number. Returns the sectors and the
        ``wb_detail`` of each decision (heading and wait, times 2^32).

        Parameters
        ----------
        values : ndarray of float64, shape (m, N)
            The scans, one row per decision.
        states : ndarray of uint64, shape (m,)
            Each row's stream state (advanced in place).
        """
        values = np.ascontiguousarray(np.atleast_2d(values), dtype=np.float64)
        m, n = values.shape
        if states.dtype != np.uint64 or states.shape != (m,) or not states.flags.c_contiguous:
            raise ValueError(f"states must be a contiguous uint64 array of shape ({m},)")
        targets = np.empty(m, dtype=np.int64)
        details = np.zeros((m, 2), dtype=np.uint64)
        status = self.lib.wb_hil_choose_many(
            self.address, _ffi.from_buffer("double[]", values), m, n, _ffi.from_buffer("uint64_t[]", states),
            _ffi.from_buffer("int64_t[]", targets), _ffi.from_buffer("uint64_t[]", details))
        if status == NOT_HEIGHTS:
            raise FirmwareError("values", values.tolist()[:1], "allowed: whole heights 0..65535")
        if status == OTHER_SECTORS:
            raise FirmwareError("values", n, f"allowed: scans of {self.config.sectors} sectors")
        return targets, details


def controller(config: FirmwareConfig) -> Controller:
    """The one :class:`Controller` of ``config`` in this process (the kernels hold its address).

    Parameters
    ----------
    config : FirmwareConfig
        The rule and parameters the C library is built for.
    """
    key = _key(config)
    with _lock:
        if key not in _controllers:
            _controllers[key] = Controller(config)
        return _controllers[key]


def _plain_kernel(address: int, alpha: float, ke_base: float, on_equal: bool):
    from numba import njit

    choose = library()[1].wb_hil_choose
    ffi = _ffi

    @njit(nogil=True)
    def kernel(values, state, alpha_, ke_base_, rvb_on_equal):
        if alpha_ != alpha or ke_base_ != ke_base or rvb_on_equal != on_equal:
            return OTHER_PARAMETERS
        detail = np.empty(2, dtype=np.uint64)
        return choose(address, ffi.from_buffer(values), values.size, ffi.from_buffer(state),
                      ffi.from_buffer(detail))

    return kernel


def _memory_kernel(address: int, rule_params: np.ndarray):
    from numba import njit

    event_fn = library()[1].wb_hil_event
    ffi = _ffi
    expected = rule_params.copy()

    @njit(nogil=True)
    def kernel(event, t, memory, values, occupancy, state, rule_params_):
        if rule_params_.size != expected.size or not np.all(rule_params_ == expected):
            return OTHER_PARAMETERS
        return event_fn(address, event, ffi.from_buffer(memory), ffi.from_buffer(values), values.size,
                        occupancy, ffi.from_buffer(state))

    return kernel


def hil_rule(config: FirmwareConfig) -> str:
    """Register (once per process) the rule whose every decision is the C controller's; its name.

    The name is ``hil-<rule>-<digest of the controller's parameters>``.

    Parameters
    ----------
    config : FirmwareConfig
        The rule and parameters the C library is built for.
    """
    key = _key(config)
    if key in _rules:
        return _rules[key]
    from numba.core import config as numba_config

    if numba_config.DISABLE_JIT:  # run as Python, the kernels would hand cffi untyped buffers
        raise RuleError("hardware in the loop needs Numba's compiler (the kernels call C in nopython "
                        "mode); allowed: NUMBA_DISABLE_JIT unset or 0")
    ctl = controller(config)
    digest = hashlib.blake2b(repr(key).encode(), digest_size=4).hexdigest()
    name = f"hil-{config.rule}-{digest}"
    p = config.params
    adaptive = config.adaptive
    if adaptive is None:
        kernel_rule(name, _plain_kernel(ctl.address, float(p.alpha), float(p.ke_base), bool(p.rvb_on_equal)),
                    description=f"{config.rule}, decided by the C controller", replace=True)
    else:
        fields = tuple(sorted(adaptive.reads()))
        values = np.array([float(getattr(p, f)) for f in fields], dtype=np.float64)
        size = math.ceil(int(ctl.lib.wb_hil_robot_bytes()) / 8)
        memory_kernel_rule(name, _memory_kernel(ctl.address, values), size=size, fields=fields,
                           description=f"{config.rule}, decided by the C controller", replace=True)
    _rules[key] = name
    return name


def check_heights(params) -> None:
    """Refuse a point whose perceived values are not whole heights the C scan takes (0..65535).

    ``V_i = U_i N_i`` is whole for every occupancy only if every ``U_i`` is.

    Parameters
    ----------
    params : Params
        The point.
    """
    most = params.capacity or params.robots
    for u in params.state_units:
        if u != math.floor(u) or u * most > 65535:
            raise FirmwareError("state_units", list(params.state_units),
                                "allowed in the loop: whole numbers whose value times the capacity is at "
                                "most 65535 (the C scan reads whole heights; scale the units)")


def _relabelled(params, hil_params, seed: int) -> PointSeed:
    # the loop runs the simulated point's own streams under the loop rule's parameters
    return PointSeed(int(point_seed_of(params, seed)), seed, hil_params.canonical_json())


def run_trials(params, trials: int, seed: int = 0, first: int = 0, engine: str = "fast",
               workers: int | None = 1) -> TrialBatch:
    """Trials ``first ..`` of the point ``(params, seed)``, every decision made by the C controller.

    Trial ``i`` runs on the stream of trial ``i`` of the point itself, so it
    differs from the simulated trial only where the C code decides otherwise.

    Raises
    ------
    FirmwareError
        A rule or parameter the C controller cannot represent, or state units
        that are not whole heights.

    Parameters
    ----------
    params : Params
        The point.
    trials : int
        How many trials.
    seed : int
        The root seed.
    first : int
        The index of the first trial.
    engine : str
        The engine that runs the world around the controller.
    workers : int, optional
        Threads for the fast engine.
    """
    from . import run_trials as engine_run

    config = configure(params)
    check_heights(params)
    hil_params = params.replace(rule=hil_rule(config))
    return engine_run(hil_params, trials, seed, first, engine, workers,
                      point_seed=_relabelled(params, hil_params, seed))


def run_timer16_trials(params, trials: int, seed: int = 0, first: int = 0) -> tuple[TrialBatch, np.ndarray]:
    """The simulator's own rule on the point's streams seen as 16-bit numbers (the reference engine).

    The same decisions as the controller's, made in floating point
    (:func:`weaverbots.firmware.generate.decide16`). Returns the trials and,
    per trial, whether any of its decisions fell in the rounding band.

    Parameters
    ----------
    params : Params
        The point.
    trials : int
        How many trials.
    seed : int
        The root seed.
    first : int
        The index of the first trial.
    """
    from .reference import simulate_trial

    config = configure(params)
    name, counter = timer16_rule(config)
    p16 = params.replace(rule=name)
    pseed = point_seed_of(params, seed)
    batch = TrialBatch.empty(trials, first)
    band = np.zeros(trials, dtype=bool)
    for k in range(trials):
        counter.reset()
        res = simulate_trial(p16, TrialRandom(trial_key(pseed, first + k)))
        band[k] = counter.in_band > 0
        batch.record(k, res)
    return batch, band
