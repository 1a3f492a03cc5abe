"""The study's test: a paired difference over environments, clustered.

The environments of a group are not independent: the three robot counts of
one scenario (under one order) share its state units and its layout, so
their differences move together. Each difference is first averaged within
its *cluster* (a scenario, or a scenario under one fixed order), and the
cluster means are then taken as the independent observations: a one-sample
t test and t interval on them, with ``clusters - 1`` degrees of freedom.
With clusters of equal size, as here, this is exactly the fixed-effect test
of a random-intercept model (statsmodels ``MixedLM``, REML; a test checks
the two agree) with the between-cluster variance estimated above zero.
"""

from __future__ import annotations

import math

import pandas as pd

from .plan import LEVEL


def clustered(diff: pd.Series, clusters: pd.Series) -> dict:
    """Mean of the paired differences ``diff`` (indexed by environment) with its
    95% interval and two-sided p-value, clustered by ``clusters`` (the same index).

    Returns ``mean``, ``low``, ``high``, ``p``, ``clusters`` and ``untested`` (why
    no test was computed: fewer than two clusters, or no spread between them)."""
    from scipy import stats

    means = diff.groupby(clusters.loc[diff.index]).mean()
    k = len(means)
    out = {"mean": float(means.mean()) if k else math.nan, "low": math.nan, "high": math.nan, "p": math.nan,
           "clusters": k, "untested": ""}
    if k < 2:
        out["untested"] = f"{k} cluster{'' if k == 1 else 's'}, at least 2 needed"
        return out
    se = float(means.std(ddof=1)) / math.sqrt(k)
    if not se > 0:
        out["untested"] = "every cluster's mean difference is the same"
        return out
    t = stats.t(k - 1)
    out["low"], out["high"] = out["mean"] - t.ppf(1 - LEVEL / 2) * se, out["mean"] + t.ppf(1 - LEVEL / 2) * se
    out["p"] = float(2 * t.sf(abs(out["mean"]) / se))
    return out


def cluster_label(label: str) -> str:
    """An environment's cluster from its label: the scenario and order, without the robot count."""
    return label.rsplit("/", 1)[0]


def _paired(part: pd.DataFrame, rule: str, against: pd.Series) -> pd.Series:
    return part[part["rule"] == rule].set_index("environment")["rate"] - against


def rule_vs(part: pd.DataFrame, rule: str, reference: str) -> dict:
    """``rule``'s completion rate minus ``reference``'s, paired by environment, clustered."""
    ref = part[part["rule"] == reference].set_index("environment")["rate"]
    clusters = part.drop_duplicates("environment").set_index("environment")["cluster"]
    return clustered(_paired(part, rule, ref), clusters)


def n_clusters(part: pd.DataFrame) -> int:
    return int(part["cluster"].nunique())
