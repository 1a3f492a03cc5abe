"""The paper's claims, in one table: each with its words, its test and its check.

:data:`CLAIMS` lists every claim checked: its id, figure, the paper's words and
the line of the seed text they come from, the quantity measured, the test,
and the thresholds (the named constants of :mod:`.checks`, each with its
reason). :func:`evaluate` runs every check on the rows of one context (one
reading of the layout, one root seed, one set of parameters; see
:class:`~.tables.Tables`); :mod:`.grades` says how a check's tests become a
verdict.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import pandas as pd

from . import stats as S
from .checks import (ABOVE, ALPHA_OPT, BELOW, KE_BASE_MAX, NEAR_PERFECT, PLATEAU_TOLERANCE, S4_ROBOTS, S4_ROBOTS_SLACK,
                     SMALL_GROUP, STRONG_DROP, check_alpha_large, check_alpha_optimum, check_alpha_small,
                     check_exploring_falls, check_fig4_rate, check_fig4_robots, check_ke_ratio, check_ke_s1_s2,
                     check_ke_s3, check_ke_s4, check_rvb_fewer_robots, check_rvb_improves, check_rvb_less_time,
                     check_rvb_near_highest, check_rvb_smaller_spread, check_s4_more_robots, check_s4_more_time,
                     check_s4_rate)
from .grades import Verdict, with_q
from .tables import Tables


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and how it is checked."""

    id: str
    figure: str
    words: str  #: the paper's words
    line: int  #: line of the seed text the words start on
    quantity: str  #: what is measured
    test: str  #: the statistical test and how it becomes a verdict
    thresholds: dict  #: name -> (value, reason)
    check: Callable = None

# -- the one table -------------------------------------------------------------

_RATE = "completion rate per robot count, rvb minus exploring, with a 95% Newcomb interval"
_MAJ = "a part holds when significant in the claimed direction at more robot counts than against it"
_PROP_TEST = ("one-sided score tests per robot count (statsmodels test_proportions_2indep), Holm across all the "
              "claim's tests; " + _MAJ)

CLAIMS: tuple[Claim, ...] = (
    Claim("fig4-rate", "Fig. 4",
          "the exploring rule ... improve the completion rate ... to a near-perfect value of 100% (Fig. 4). "
          "In this graph, the completion rate ... is compared with that of the \"local rule\" and "
          "\"absolutely random\" cases", 284,
          "leaf2: exploring's best rate (Wilson interval); exploring minus local and minus random per robot count",
          "near-perfect when the best point's 95% Wilson interval reaches NEAR_PERFECT; " + _PROP_TEST,
          {"NEAR_PERFECT": (NEAR_PERFECT, "'near-perfect value of 100%': within sampling error of 95% or more")},
          check_fig4_rate),
    Claim("fig4-robots", "Fig. 4",
          "Another advantage of that algorithm is that it reduces the minimum required number of robots, "
          "which are enough to achieve the maximum completion rate", 290,
          "leaf2: robots each rule needs to reach a level both reach (the smaller of the two best rates, within "
          "PLATEAU_TOLERANCE), exploring vs local and random",
          "parametric bootstrap of the robots needed, computed exactly (the level redrawn with the curves); a "
          "part holds when exploring needs fewer with probability >= 95%; not testable where the rule with the "
          "lower best never rises more than PLATEAU_TOLERANCE above its rate at the fewest robots",
          {"PLATEAU_TOLERANCE": (PLATEAU_TOLERANCE, "about the half-width of a 95% interval at 500 trials")},
          check_fig4_robots),
    Claim("rvb-improves", "Figs. 10-12",
          "where there are significant improvement of completion rates achieved by robots employing the new "
          "algorithm over the basic exploring rule", 741,
          _RATE + ", s1-s3", _PROP_TEST, {"ALPHA": (S.ALPHA, "5% family-wise error per claim")},
          check_rvb_improves),
    Claim("exploring-falls", "Figs. 10-12",
          "the maximum completion rate of the swarm using the exploring rule decreases from above 80% to below 60%",
          746, "exploring's best rate in s1 and s3 (Wilson intervals) and the fall between them (Newcomb interval)",
          "s1's interval above ABOVE, s3's below BELOW, the fall's interval above 0",
          {"ABOVE": (ABOVE, "the paper's 80%"), "BELOW": (BELOW, "the paper's 60%")}, check_exploring_falls),
    Claim("rvb-near-highest", "Figs. 10-12",
          "the robots employing the relative-value-based algorithm still achieve almost the highest rate of "
          "success in all cases", 748, "rvb's best rate in s1-s3 (Wilson interval)",
          "each scenario holds when the best point's 95% Wilson interval reaches NEAR_PERFECT",
          {"NEAR_PERFECT": (NEAR_PERFECT, "'almost the highest rate'")}, check_rvb_near_highest),
    Claim("rvb-fewer-robots", "Figs. 10-12",
          "the minimum number of robots which can achieve the maximum completion rate is reduced. While the "
          "exploring rule often requires from 15 to 18 robots ..., the new algorithm only needs 12 robots in "
          "the first case and just 10 robots in the next 2 cases", 751,
          "robots each rule needs to reach a level both reach (the smaller of the two best rates, within "
          "PLATEAU_TOLERANCE), rvb vs exploring, s1-s3",
          "parametric bootstrap, computed exactly; a scenario holds when rvb needs fewer with probability >= 95%",
          {"PLATEAU_TOLERANCE": (PLATEAU_TOLERANCE, "about the half-width of a 95% interval at 500 trials")},
          check_rvb_fewer_robots),
    Claim("rvb-smaller-spread", "Figs. 10-12",
          "as the standard of the relative-value-based graphs is generally smaller than that of the exploring "
          "rule ... the new rule produces a more stable performance", 756,
          "standard deviation of time consumption over successes ('standard' read as that), per robot count "
          "with >= 10 successes for both",
          "one-sided F test of variances per count (SciPy; assumes roughly normal times), Holm across the claim; "
          + _MAJ,
          {"ALPHA": (S.ALPHA, "5% family-wise error per claim")}, check_rvb_smaller_spread),
    Claim("rvb-less-time", "Figs. 10-12",
          "the new rule also slightly reduces the time which the robot swarm needs to complete the tasks, "
          "especially when the swarm has enough robots to reach the highest completion rate", 761,
          "mean time over successful trials (the paper's measure), from the robots rvb needs for its highest "
          "rate on; the restricted mean (failures at time_limit) beside it",
          "one-sided Welch t test of the means over successes per count, Holm across the claim; " + _MAJ
          + "; the restricted mean's z tests, graded alike, are reported beside and a disagreement said",
          {"PLATEAU_TOLERANCE": (PLATEAU_TOLERANCE, "where 'enough robots' starts")}, check_rvb_less_time),
    Claim("s4-rate", "Fig. 13",
          "the relative-value algorithm is also able to improve the completion rate of the swarm in this case",
          774, _RATE + ", s4", _PROP_TEST, {"ALPHA": (S.ALPHA, "5% family-wise error per claim")}, check_s4_rate),
    Claim("s4-more-time", "Fig. 13",
          "it requires the robots to spend longer time on average to finish the task, especially with small "
          "sized groups of robots", 777,
          "mean time over successful trials (the paper's measure), rvb minus exploring, averaged over robot "
          "counts; and small groups minus large; the restricted mean (failures at time_limit) beside it",
          "one-sided Welch t tests of the averaged differences (Welch-Satterthwaite degrees of freedom, "
          "independent points); 'especially small groups' counts only where 'on average' holds; the restricted "
          "mean's z tests are reported beside and a disagreement said",
          {"SMALL_GROUP": (SMALL_GROUP, "'small sized groups': at most 10 robots")}, check_s4_more_time),
    Claim("s4-more-robots", "Fig. 13",
          "it needs quite a large number of robots to guarantee a stable high completion rate (from 16 robots)",
          797, "robots rvb needs to reach its highest rate in s4, against s1-s3 and against 16",
          "exact parametric bootstrap: s4 needs more than each of s1-s3 to reach a level both reach with "
          "probability >= 95%; 16 within the interval of the robots s4 needs for its own best +- slack",
          {"S4_ROBOTS": (S4_ROBOTS, "the paper's 16"), "S4_ROBOTS_SLACK": (S4_ROBOTS_SLACK, "one robot-grid step either side")},
          check_s4_more_robots),
    Claim("alpha-small", "Fig. 14",
          "with small values (<1), alpha reduces strongly the completion rate of the robot swarm", 822,
          "rvb's rate at alpha 1 minus at the smallest alpha, per scenario (Newcomb interval)",
          "one-sided score test of a drop larger than STRONG_DROP (statsmodels, the margin as null), Holm across "
          "scenarios; contradicted where the drop's interval lies below STRONG_DROP",
          {"STRONG_DROP": (STRONG_DROP, "'strongly': a tenth of the rate scale")}, check_alpha_small),
    Claim("alpha-large", "Fig. 14",
          "On the other hand, if alpha is large, the performance of the robots is also negatively affected", 828,
          "rvb's rate at the paper's optimum alpha minus at the largest alpha, per scenario",
          "one-sided score test, Holm across scenarios", {"ALPHA": (S.ALPHA, "5% family-wise error")},
          check_alpha_large),
    Claim("alpha-optimum", "Fig. 14",
          "In the first 3 scenarios, alpha=1 is the optimal value and 1.5 for scenario 4", 829,
          "the alphas whose rate is not significantly below the best one's",
          "score test of each alpha against the best, Holm across alphas; holds when the paper's alpha is among them",
          {"ALPHA_OPT": (ALPHA_OPT, "the paper's optima")}, check_alpha_optimum),
    Claim("ke-s3", "Fig. 15",
          "the optimal value of Kebase in the scenario 3 should be larger, relatively to other cases", 860,
          "the KeBase values not significantly below the best one's (the optimal range), s3 vs s1 and s2",
          "score tests against the best, Holm; a pair holds when s3's range lies wholly above the other's; "
          "inconclusive at the boundary where the other's range reaches KE_BASE_MAX",
          {"ALPHA": (S.ALPHA, "5% family-wise error per curve"),
           "KE_BASE_MAX": (KE_BASE_MAX, "KeBase's allowed maximum: a range reaching it may go on beyond")},
          check_ke_s3),
    Claim("ke-s4", "Fig. 15",
          "The optimal value of this coefficient in scenario 4 (with many \"best\" objects) is slightly shifted "
          "to the left side", 866, "the optimal KeBase range, s4 vs s1 and s2",
          "as ke-s3; a pair holds when s4's range lies wholly below the other's; inconclusive at the boundary "
          "where both overlapping ranges reach KE_BASE_MAX",
          {"ALPHA": (S.ALPHA, "5% family-wise error per curve"),
           "KE_BASE_MAX": (KE_BASE_MAX, "KeBase's allowed maximum: a range reaching it may go on beyond")},
          check_ke_s4),
    Claim("ke-s1-s2", "Fig. 15",
          "In the first 2 scenarios, the optimal range of Kebase is similar and clearly distinguished", 865,
          "the optimal KeBase ranges of s1 and s2",
          "similar: the ranges share a value; distinguished: each range leaves out some KeBase tested",
          {"ALPHA": (S.ALPHA, "5% family-wise error per curve")}, check_ke_s1_s2),
    Claim("ke-ratio", "Fig. 15",
          "the optimal value of KeBase should be proportionally depend on the ratio between state units of the "
          "\"best\" and the \"hardest\" objects", 511,
          "the optimal KeBase range of s3 (18:1) against those of s1, s2, s4 (8:1)",
          "a pair holds when the two ranges share no value; inconclusive at the boundary where both reach "
          "KE_BASE_MAX", {"ALPHA": (S.ALPHA, "5% family-wise error per curve"),
                          "KE_BASE_MAX": (KE_BASE_MAX, "KeBase's allowed maximum: a range reaching it may go on beyond")},
          check_ke_ratio),
)
CLAIM_BY_ID = {c.id: c for c in CLAIMS}


def evaluate(tables: "Tables | pd.DataFrame") -> list[Verdict]:
    """Every claim's verdict on the rows of one context (see :class:`Tables`),
    with the Benjamini-Hochberg ``q`` of every part's test across the claims."""
    t = tables if isinstance(tables, Tables) else Tables.from_frame(tables)
    return with_q([c.check(t) for c in CLAIMS])
