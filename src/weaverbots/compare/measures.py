"""The study's measures: per environment (rates, times, regrets) and per group (clustered means)."""

from __future__ import annotations

import pandas as pd

from ..statistics import newcombe_diff, restricted_moments
from .environments import GROUPS, Environment
from .plan import LEVEL, SHORT, TUNED
from .stats import cluster_label, clustered


def environment_rows(df: pd.DataFrame, labels: list[tuple[Environment, str]]) -> pd.DataFrame:
    """One row per (environment, rule) of the sweep's rows ``df`` (in the order of ``labels``):
    rate with its interval, times, and the regret against the tuned rvb (Newcombe interval)."""
    rows = []
    for (env, rule), r in zip(labels, df.itertuples()):
        if r.scenario != env.label or (r.rule != rule and rule not in (TUNED, SHORT)):
            raise RuntimeError(f"row {r.Index} is {r.scenario}/{r.rule}, expected {env.label}/{rule}")
        rtime = restricted_moments(r.successes, r.trials, r.time_mean if r.successes else 0.0,
                                   r.time_std if r.successes > 1 else 0.0, r.time_limit)[0]
        rows.append({"group": env.group, "environment": env.label, "cluster": cluster_label(env.label),
                     "scenario": env.scenario.name, "robots": env.robots, "ratio": env.ratio, "rule": rule,
                     "successes": int(r.successes), "trials": int(r.trials), "rate": float(r.completion_rate),
                     "ci_low": float(r.ci_low), "ci_high": float(r.ci_high), "time_mean": float(r.time_mean),
                     "restricted_time": float(rtime), "alpha": float(r.alpha), "ke_base": float(r.ke_base)})
    res = pd.DataFrame(rows)
    ref = res[res["rule"] == TUNED].set_index("environment")
    base = res[res["rule"] == "rvb"].set_index("environment")
    regret, lo, hi, vs_lo, vs_hi = [], [], [], [], []
    for r in res.itertuples():
        t, b = ref.loc[r.environment], base.loc[r.environment]
        regret.append(t.rate - r.rate)
        a, c = newcombe_diff(int(t.successes), int(t.trials), r.successes, r.trials, alpha=LEVEL)
        lo.append(a)
        hi.append(c)
        a, c = newcombe_diff(r.successes, r.trials, int(b.successes), int(b.trials), alpha=LEVEL)
        vs_lo.append(a)
        vs_hi.append(c)
    res["regret"], res["regret_low"], res["regret_high"] = regret, lo, hi
    res["vs_rvb_low"], res["vs_rvb_high"] = vs_lo, vs_hi
    return res


def group_summary(res: pd.DataFrame) -> pd.DataFrame:
    """One row per (group, rule): mean rate and times, and clustered by scenario (and order)
    the mean regret and the mean difference from rvb at its defaults, with 95% intervals;
    the environments where the rule is significantly better or worse than rvb (Newcombe)."""
    rows = []
    for group in [g for g in GROUPS if g in set(res["group"])] + ["all"]:
        part = res if group == "all" else res[res["group"] == group]
        clusters = part.drop_duplicates("environment").set_index("environment")["cluster"]
        base = part[part["rule"] == "rvb"].set_index("environment")["rate"]
        for rule in dict.fromkeys(part["rule"]):
            sub = part[part["rule"] == rule]
            by_env = sub.set_index("environment")
            reg = clustered(by_env["regret"], clusters)
            vs = ({"mean": 0.0, "low": float("nan"), "high": float("nan"), "p": float("nan"), "untested": "rvb itself"}
                  if rule == "rvb" else clustered(by_env["rate"] - base, clusters))
            rows.append({"group": group, "rule": rule, "environments": len(sub), "clusters": reg["clusters"],
                         "rate": float(sub["rate"].mean()), "time": float(sub["time_mean"].mean()),
                         "restricted_time": float(sub["restricted_time"].mean()),
                         "regret": reg["mean"], "regret_low": reg["low"], "regret_high": reg["high"],
                         "vs_rvb": vs["mean"], "vs_rvb_low": vs["low"], "vs_rvb_high": vs["high"],
                         "better": int((sub["vs_rvb_low"] > 0).sum()), "worse": int((sub["vs_rvb_high"] < 0).sum()),
                         "p": vs["p"], "untested": vs["untested"]})
    return pd.DataFrame(rows)
