"""Tuning: the best parameters for a goal, by Bayesian optimisation on the sweep engine.

* :mod:`.space`: the search space (``--space name=lo..hi[:log|:int]``, ``name=a,b,c``);
* :mod:`.objectives`: completion rate, mean time, the restricted mean time;
* :mod:`.study`: the Optuna study (TPE, one or several objectives), asked in
  batches, every evaluation a point of the results store, resumable exactly;
* :mod:`.confirm`: the top candidates re-evaluated on fresh trials, the best
  with its interval and the set not distinguishable from it;
* :mod:`.run`: :func:`tune`, the whole run, with its tables and figures;
* :mod:`.conjecture`: the paper's conjecture on KeBase and the ratio of state units;
* :mod:`.calibration`: the settings under which the most of the paper's claims hold.

Example::

    from weaverbots.tuning import tune

    res = tune("s3", "rvb", 12, ["alpha=0.25..3", "ke_base=10..180"], budget=40, out="tune-s3")
    res.trials          # every evaluation (DataFrame)
    res.confirmed       # the top candidates on fresh trials, best first
"""

from .objectives import OBJECTIVES, parse_objectives
from .run import TuneResult, tune
from .space import Dimension, parse_space
from .study import StudyError, TuneSpec, Tuner, confirm_seed, make_spec, run_tuners

__all__ = ["tune", "TuneResult", "TuneSpec", "Tuner", "make_spec", "run_tuners", "parse_space", "Dimension",
           "parse_objectives", "OBJECTIVES", "StudyError", "confirm_seed"]
