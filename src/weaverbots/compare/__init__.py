"""The adaptive-rules study (issue 14): rules over environments, against rvb tuned for each.

* :mod:`.environments`: the environments (s1-s4, random orders, held-out
  generated scenarios) and the ones defaults may be chosen on;
* :mod:`.defaults`: how the adaptive rules' defaults were chosen;
* :mod:`.study`: :func:`run_compare`, the measures, regrets, tests and report.

Example::

    from weaverbots.compare import ComparePlan, run_compare

    res = run_compare("compare", ComparePlan.quick())
    res.summary     # one row per (group, rule)
"""

from .environments import HELDOUT_SEED, Environment, selection, study_environments
from .study import ComparePlan, CompareResult, run_compare

__all__ = ["run_compare", "ComparePlan", "CompareResult", "Environment", "study_environments", "selection",
           "HELDOUT_SEED"]
