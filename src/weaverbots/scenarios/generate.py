"""Generated scenarios: environments beyond the paper's four, deterministic from a seed.

A generated scenario has ``levels`` difficulty levels (3-10) whose state
units rise geometrically from 1 (the hardest) to ``ratio`` (the best; 2:1 to
50:1), and ``objects`` objects (10-30): exactly one best object, as in the
paper's scenarios 1-3, and the others spread over the lower levels, each
level holding at least one. Units are rounded to two decimals (the ratio
first, so that best-to-hardest is exactly the ratio reported).

The same seed always gives the same scenario: every choice is drawn from a
NumPy ``Generator`` seeded with ``[SALT, seed]``, data for the scenario, never
part of any trial's random stream. The state units are listed in ascending
order; the ``leaf`` or ``fixed`` layout places them around the circle.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from . import Scenario

#: Separates these draws from any other use of the same integer seed.
SALT = 0x5CE7A
LEVELS = (3, 10)
RATIOS = (2.0, 50.0)
OBJECTS = (10, 30)


def _check(name: str, value, lo, hi, integer: bool):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not float(value).is_integer()):
        raise ParameterError(name, value, f"allowed: {'an integer' if integer else 'a number'} in {lo}..{hi}")
    if not (lo <= value <= hi) or (isinstance(value, float) and not math.isfinite(value)):
        raise ParameterError(name, value, f"allowed: {lo}..{hi}")
    return int(value) if integer else float(value)


def state_units(levels: int, ratio: float, objects: int, rng: np.random.Generator) -> list[float]:
    """The units of a scenario with these settings, ascending; ``rng`` spreads the objects."""
    ratio = round(ratio, 2)
    values = [1.0] + [round(ratio ** (k / (levels - 1)), 2) for k in range(1, levels - 1)] + [ratio]
    if len(set(values)) != levels:
        raise ParameterError("levels", levels, f"too many levels for ratio {ratio:g}: two round to the same unit")
    spare = objects - 1 - (levels - 1)  # one best object; at least one at each lower level
    counts = 1 + rng.multinomial(spare, [1.0 / (levels - 1)] * (levels - 1))
    units = [v for v, c in zip(values[:-1], counts) for _ in range(int(c))] + [values[-1]]
    return units


def generate_scenario(seed: int, *, levels: int | None = None, ratio: float | None = None,
                      objects: int | None = None, name: str | None = None) -> Scenario:
    """One generated scenario; settings not given are drawn from ``seed``.

    Parameters
    ----------
    seed : int
        Seed of the draws (>= 0).
    levels : int, optional
        Difficulty levels, 3-10 (drawn uniformly).
    ratio : float, optional
        Best-to-hardest state unit ratio, 2-50 (drawn log-uniformly).
    objects : int, optional
        Number of objects, 10-30 (drawn uniformly), at least ``levels``.
    name : str, optional
        Default ``gen<seed>``.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError("seed", seed, "allowed: an integer >= 0")
    rng = np.random.default_rng([SALT, seed])
    # Every draw is made, used or not, so that fixing one setting leaves the others as they were.
    d_levels = int(rng.integers(LEVELS[0], LEVELS[1] + 1))
    d_ratio = float(math.exp(rng.uniform(math.log(RATIOS[0]), math.log(RATIOS[1]))))
    d_objects = int(rng.integers(OBJECTS[0], OBJECTS[1] + 1))
    levels = d_levels if levels is None else _check("levels", levels, *LEVELS, True)
    ratio = d_ratio if ratio is None else _check("ratio", ratio, *RATIOS, False)
    objects = max(d_objects, levels) if objects is None else _check("objects", objects, *OBJECTS, True)
    if objects < levels:
        raise ParameterError("objects", objects, f"allowed: at least one object per level ({levels})")
    units = state_units(levels, ratio, objects, rng)
    r = round(ratio, 2)
    return Scenario(name=name or f"gen{seed}", title=f"Generated: {levels} levels, {r:g}:1, {objects} objects",
                    paper="", overrides={"state_units": units}, source="generated",
                    description=f"generate_scenario({seed}, levels={levels}, ratio={r:g}, objects={objects})")


def generate_scenarios(count: int, seed: int = 0) -> list[Scenario]:
    """``count`` scenarios whose ratios cover 2:1..50:1 evenly on a log scale.

    Scenario ``i`` draws its ratio within the ``i``-th of ``count`` equal slices
    of ``[log 2, log 50]`` (stratified, so a handful of scenarios still spans the
    range) and its levels and objects freely; named ``gen<seed>-<i>``.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ParameterError("count", count, "allowed: a positive integer")
    rng = np.random.default_rng([SALT, seed, count])
    lo, hi = math.log(RATIOS[0]), math.log(RATIOS[1])
    out = []
    for i in range(count):
        ratio = math.exp(lo + (i + rng.uniform()) / count * (hi - lo))
        sub = int(rng.integers(0, 2**31))
        out.append(generate_scenario(sub, ratio=min(max(ratio, RATIOS[0]), RATIOS[1]), name=f"gen{seed}-{i}"))
    return out


def ratio_of(units) -> float:
    """Best-to-hardest ratio of a list of state units."""
    return max(units) / min(units)
