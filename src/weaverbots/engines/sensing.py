"""The height sensor of real robots: the values a rule is given, from the true ones (``docs/imperfections.md``).

One function, :func:`perceive`, for every caller that scans: the reference
engine, the embodied world's sensor hook (:mod:`weaverbots.embodied.sensors`)
and, as its compiled twin in the fast engine's trial loop, the compiled
engines. For each object ``i`` in index order, with ``V_i`` its true value:

1. **range**: an object farther than ``sense_range`` degrees from the robot's
   reference heading is not seen: it reads 0 (no draw);
2. an unlifted object (``V_i = 0``) reads 0 (no draw: a factor cannot lift it);
3. **noise**: ``V_i' = V_i exp(sense_noise z_i)``, ``z_i`` one standard normal
   (:meth:`weaverbots.rng.TrialRandom.normal`) per seen, lifted object;
4. **resolution**: ``V_i' = sense_step floor(V_i' / sense_step + 1/2)``
   (a multiple of ``sense_step``; none at 0);
5. **threshold**: ``V_i' < sense_threshold`` reads 0 (the lift goes unseen).

At the defaults every value reads exactly and nothing is drawn. The draws
come from the trial's full stream (the sensor's noise is the world's, not the
robot's timer), before the rule's own draws.
"""

from __future__ import annotations

import math

import numpy as np


def sees_all(params) -> bool:
    """True when the sensor sees the whole zone (``sense_range`` 180)."""
    return params.sense_range >= 180.0


def exact(params) -> bool:
    """True when the sensor reads every value as it is (the ideal sensor of the paper)."""
    return (params.sense_noise == 0.0 and params.sense_step == 0.0 and params.sense_threshold == 0.0
            and sees_all(params))


def in_range(offset: float, n: int, sense_range: float) -> bool:
    """Whether an object ``offset`` object spacings from the reference heading is seen.

    The circular distance ``d = min(offset mod n, n - offset mod n)`` spacings
    is ``360 d / n`` degrees; the object is seen when that is at most
    ``sense_range``, compared as ``360 d <= sense_range n`` (exact for whole
    offsets, so an object exactly at the edge of the range is seen).
    """
    d = offset % n
    d = min(d, n - d)
    return 360.0 * d <= sense_range * n


def offsets_from(heading: float, n: int) -> np.ndarray:
    """Each object's offset from the heading ``heading`` (in object spacings), as :func:`perceive` takes them."""
    return np.arange(n, dtype=np.float64) - heading


def _exp(x: float) -> float:
    """``exp(x)`` as C's (the compiled sensor's): ``inf`` where it overflows, where Python's raises."""
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


def perceive(values: np.ndarray, rng, params, offsets: np.ndarray | None = None) -> np.ndarray:
    """The values the rule is given for the true values ``values`` (steps 1-5 of the module docstring).

    Parameters
    ----------
    values : ndarray of float64
        The true values ``V_i``, object ``i`` at ``360 i / N`` degrees.
    rng
        The trial's stream (a :class:`~weaverbots.rng.TrialRandom`): one
        ``normal()`` per seen, lifted object when ``sense_noise > 0``.
    params
        Reads ``sense_noise``, ``sense_step``, ``sense_threshold``, ``sense_range``.
    offsets : ndarray of float64, optional
        Each object's angle from the robot's reference heading, in object
        spacings (:func:`offsets_from`; the embodied world gives the bearings
        its robot measured); only read when ``sense_range < 180``.

    Returns
    -------
    ndarray of float64, read-only; ``values`` itself when the sensor is exact.
    """
    if exact(params):
        return values
    n = values.size
    noise, step, threshold = params.sense_noise, params.sense_step, params.sense_threshold
    every = sees_all(params)
    out = np.zeros(n, dtype=np.float64)
    for i in range(n):
        v = float(values[i])
        if v <= 0.0 or not (every or in_range(float(offsets[i]), n, params.sense_range)):
            continue
        if noise:
            v *= _exp(noise * rng.normal())
        if step:
            v = step * float(np.floor(v / step + 0.5))  # (the compiled sensor's floor: a float, inf stays inf)
        if v < threshold:
            v = 0.0
        out[i] = v
    out.setflags(write=False)
    return out
