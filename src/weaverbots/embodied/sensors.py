"""The height sensor: what a scan reads, and the one hook that turns it into what the rule is given.

During S a robot turns once on the spot; its infra-red height sensor reads
each sector as the robot's heading sweeps past it, so sector ``i`` is read at
its own moment and shows its height then (``V_i = U_i * N_i``, in state
units), not a snapshot of the whole leaf. At the end of the turn the robot
holds a :class:`Scan`; the trial's **sensor model** makes the values the
decision rule is given::

    values = model.perceive(scan, rng, params)

That call is the only place a sensor's imperfection can enter: noise, a
resolution, a threshold below which a lift goes unseen, a limited field of
view are each a model registered here (:func:`register_sensor`) and chosen
by a point's ``sensor`` parameter; the rule itself never changes. The model
``imperfect`` is the discrete engines' own sensor
(:func:`weaverbots.engines.sensing.perceive`) with the point's
``sense_noise``, ``sense_step``, ``sense_threshold`` and ``sense_range``. A model may draw from the trial's stream ``rng``
(its draws come before the rule's, in the order of ``docs/embodied.md``,
"Randomness"); the ideal model draws nothing and returns the readings as they are.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..errors import ParameterError


@dataclass(frozen=True)
class Scan:
    """What one full turn of the height sensor read.

    Attributes
    ----------
    values : ndarray of float64, shape (K,)
        Each sector's true height (state units) when the sensor passed it.
    bearing : ndarray of float64, shape (K,)
        Each sector's middle as the robot saw it: the angle (radians,
        counterclockwise, in [0, 2 pi)) from the heading it started the turn
        with, i.e. from the heading it came back with.
    robot : int
        The robot's index.
    t : int
        The model step in which the scan ended.
    """

    values: np.ndarray
    bearing: np.ndarray
    robot: int
    t: int


class SensorModel(Protocol):
    """A sensor model: ``perceive(scan, rng, params) -> values`` (float64, shape (K,), >= 0)."""

    def perceive(self, scan: Scan, rng, params) -> np.ndarray: ...


class IdealSensor:
    """Reads every height exactly (no draw)."""

    def perceive(self, scan: Scan, rng, params) -> np.ndarray:
        return scan.values


class ImperfectSensor:
    """The discrete model's sensor (:func:`weaverbots.engines.sensing.perceive`), with the point's
    ``sense_noise``, ``sense_step``, ``sense_threshold`` and ``sense_range``.

    The range is measured from the heading the robot came back with, as the
    scan's bearings are: sector ``i`` is ``bearing_i K / (2 pi)`` sector
    spacings from it. Its noise draws come from the trial's stream, before the rule's.
    """

    def perceive(self, scan: Scan, rng, params) -> np.ndarray:
        from ..engines.sensing import perceive

        offsets = scan.bearing * (scan.values.size / (2.0 * np.pi))
        return perceive(scan.values, rng, params, offsets)


#: The name of the sensor model that perceives through the point's ``sense_*`` parameters.
IMPERFECT = "imperfect"
_SENSORS: dict[str, SensorModel] = {"ideal": IdealSensor(), IMPERFECT: ImperfectSensor()}


def register_sensor(name: str, model: SensorModel, *, replace: bool = False) -> None:
    """Make a sensor model available as ``sensor=name``.

    A model registered in this process only is unknown to spawned worker
    processes and Dask workers (register it in a plugin file: ``weaverbots
    --plugin FILE.py`` runs there too).

    Parameters
    ----------
    name : str
        The model's name, without spaces.
    model : SensorModel
        An object with ``perceive(scan, rng, params) -> values``.
    replace : bool
        Replace a model already registered under ``name`` (else an error).
    """
    if not isinstance(name, str) or not name or any(c.isspace() for c in name):
        raise ParameterError("sensor", name, "allowed: a name without spaces")
    if name in _SENSORS and not replace:
        raise ParameterError("sensor", name, "already registered; pass replace=True to replace it")
    if not callable(getattr(model, "perceive", None)):
        raise ParameterError("sensor", model, "allowed: an object with perceive(scan, rng, params)")
    _SENSORS[name] = model


def sensor_names() -> list[str]:
    return list(_SENSORS)


def sensor_model(name: str) -> SensorModel:
    try:
        return _SENSORS[name]
    except KeyError:
        raise ParameterError("sensor", name, f"allowed: {', '.join(_SENSORS)}") from None


def perceived(model: SensorModel, scan: Scan, rng, params) -> np.ndarray:
    """The values a rule is given: the model's output, checked (a model's mistake is named, not passed on)."""
    if type(model) is IdealSensor:  # the readings as they are: nothing to check
        out = scan.values
        out.setflags(write=False)
        return out
    out = np.asarray(model.perceive(scan, rng, params), dtype=np.float64)
    if out.shape != scan.values.shape or not np.all(np.isfinite(out)) or np.any(out < 0.0):
        raise ParameterError("sensor", params.sensor, f"its perceive returned {out!r}; allowed: "
                             f"{scan.values.size} finite values >= 0, one per sector")
    out.setflags(write=False)
    return out
