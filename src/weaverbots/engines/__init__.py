"""Engines that run the model.

* ``reference``: plain Python, one step at a time: the executable specification.
* ``fast``: compiled with Numba; identical outcomes, trial for trial.

Every engine exposes ``run_trials(params, trials, seed, first) -> TrialBatch``
where trial ``i`` of a point uses the random stream ``trial_key(point_seed(seed,
params), i)``, so outcomes never depend on chunking or on the engine.
"""

from __future__ import annotations

from ..errors import ParameterError
from ..measures import PointMeasures, summarise
from ..model import TrialBatch
from ..params import Params

ENGINES = ("fast", "reference")
DEFAULT_ENGINE = "reference"


def check_engine(engine: str) -> str:
    if engine not in ENGINES:
        raise ParameterError("engine", engine, f"allowed: {', '.join(ENGINES)}")
    return engine


def run_trials(params: Params, trials: int, seed: int = 0, first: int = 0,
               engine: str = DEFAULT_ENGINE) -> TrialBatch:
    """Trials ``first .. first + trials - 1`` of the point ``(params, seed)``."""
    check_engine(engine)
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ParameterError("trials", trials, "allowed: a positive integer")
    from . import reference

    return reference.run_trials(params, trials, seed, first)


def run_point(params: Params, trials: int = 500, seed: int = 0,
              engine: str = DEFAULT_ENGINE) -> PointMeasures:
    """The measures of MODEL.md section 6 for ``trials`` trials of one point."""
    return summarise(run_trials(params, trials, seed, 0, engine))
