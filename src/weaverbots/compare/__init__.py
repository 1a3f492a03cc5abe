"""The adaptive-rules study (issue 14): rules over environments, against rvb tuned for each.

* :mod:`.environments`: the environments (s1-s4, random orders, held-out
  generated scenarios) and the ones defaults may be chosen on;
* :mod:`.defaults`: how the adaptive rules' defaults were chosen;
* :mod:`.plan`: what the study runs (:class:`ComparePlan`, the rules);
* :mod:`.tuned`: the yardstick, rvb tuned for each environment;
* :mod:`.measures`: rates, times and regrets per environment and per group;
* :mod:`.stats`: the paired difference clustered by scenario, its interval and test;
* :mod:`.findings`: the headline sentences (held-out environments first);
* :mod:`.report`: ``report.md``;
* :mod:`.study`: :func:`run_compare`, which runs the study and writes its folder.

Example::

    from weaverbots.compare import ComparePlan, run_compare

    res = run_compare("compare", ComparePlan.quick())
    res.summary     # one row per (group, rule)
"""

from .environments import HELDOUT_SEED, Environment, selection, study_environments
from .plan import ComparePlan
from .study import CompareResult, run_compare

__all__ = ["run_compare", "ComparePlan", "CompareResult", "Environment", "study_environments", "selection",
           "HELDOUT_SEED"]
