"""The robustness study (issue 21): the rules on robots with the imperfections of ``docs/imperfections.md``.

* :mod:`.plan` - the imperfections, their levels, the rules and environments;
* :mod:`.analysis` - curves, breaking points, rvb against exploring;
* :mod:`.report` - ``report.md``, every sentence from the numbers;
* :mod:`.study` - :func:`run_robustness`, the sweep and the folder.
"""

from .plan import DEGRADATIONS, RULES, Degradation, RobustnessPlan
from .study import RobustnessResult, run_robustness

__all__ = ["DEGRADATIONS", "RULES", "Degradation", "RobustnessPlan", "RobustnessResult", "run_robustness"]
