"""The study's findings, each sentence computed from its tables.

The headline is on the held-out environments alone (the generated scenarios,
never used to choose any default), each effect with its 95% interval and
p-value clustered by scenario (:mod:`.stats`). Pooled results over every
environment, including those the defaults were chosen on, come after it,
labelled as secondary.
"""

from __future__ import annotations

import math

import pandas as pd

from .plan import HELD_OUT, LEVEL, NEW_RULES, SHORT, TUNED
from .stats import n_clusters, rule_vs


def _count(n: int, word: str) -> str:
    """``1 cluster``, ``6 clusters``."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def ci(low: float, high: float, clusters: int | None = None) -> str:
    """``[+0.011, +0.070]``, or why there is no interval."""
    if math.isnan(low):
        return "no interval" + (f" ({_count(clusters, 'cluster')})" if clusters is not None else "")
    return f"[{low:+.3f}, {high:+.3f}]"


def _effect(r: dict, what: str) -> str:
    """``+0.118 (95% CI [...], p = ..., 6 clusters): helps``."""
    if r["untested"]:
        return f"{r['mean']:+.3f} (not tested: {r['untested']})"
    sig = r["p"] < LEVEL
    verdict = (f"{what} helps" if sig and r["mean"] > 0 else f"{what} hurts" if sig and r["mean"] < 0
               else f"neither clearly helps nor hurts (p >= {LEVEL:g})")
    return (f"{r['mean']:+.3f} (95% CI {ci(r['low'], r['high'])}, p = {r['p']:.2g}, {r['clusters']} clusters): "
            f"{verdict}")


def _tag(group: str) -> str:
    return "held out" if group == HELD_OUT else "secondary: pooled over every environment"


def _regret_sentence(summary: pd.DataFrame, part: pd.DataFrame, group: str) -> str:
    rows = summary[(summary["group"] == group) & (summary["rule"] != TUNED)]
    best = rows.sort_values("regret").iloc[0]
    rvb = rows[rows["rule"] == "rvb"].iloc[0]
    tuned = summary[(summary["group"] == group) & (summary["rule"] == TUNED)].iloc[0]
    envs, clusters = _count(part["environment"].nunique(), "environment"), n_clusters(part)
    where = (f"the held-out generated environments ({envs}, {_count(clusters, 'scenario')} as "
             f"{'a cluster' if clusters == 1 else 'clusters'}; never "
             "used to choose a default)" if group == HELD_OUT else
             f"every environment, pooled (secondary: {envs} in {_count(clusters, 'cluster')} of scenario and "
             "order, including those the defaults were chosen on)")
    tied = rows[rows["regret"] == best.regret]  # (every rule at the smallest regret is named)
    if len(tied) <= 1:  # (none where the regret is NaN: the one rule, as before)
        smallest = (f"{best.rule} has the smallest regret (the tuned rvb's rate minus its own): {best.regret:+.3f} "
                    f"(95% CI {ci(best.regret_low, best.regret_high, int(best.clusters))}; mean rate "
                    f"{best.rate:.3f})")
    else:
        names = list(tied["rule"])
        cis = "; ".join(f"{r.rule} {ci(r.regret_low, r.regret_high, int(r.clusters))}" for r in tied.itertuples())
        smallest = (f"{', '.join(names[:-1])} and {names[-1]} share the smallest regret (the tuned rvb's rate "
                    f"minus its own): {best.regret:+.3f} each (95% CIs {cis}; mean rate {best.rate:.3f})")
    return (f"Over {where}, rvb tuned for each environment completes {tuned.rate:.3f} of its "
            f"trials on average; of the rules that know nothing of their environment, {smallest}; rvb at its "
            f"defaults: {rvb.regret:+.3f} (95% CI {ci(rvb.regret_low, rvb.regret_high, int(rvb.clusters))}).")


def _rule_sentences(part: pd.DataFrame, group: str, named) -> list[str]:
    return [f"{rule} against rvb at its defaults ({_tag(group)}): rate difference "
            + _effect(rule_vs(part, rule, "rvb"), "it") + "."
            for rule in named if rule in set(part["rule"])]


def _control_sentences(part: pd.DataFrame, group: str) -> list[str]:
    """The value-dependent waits against rvb with the same fixed short wait: the scan, or the length?"""
    if SHORT not in set(part["rule"]):
        return []
    out = [f"{rule} against {SHORT} (rvb with the same fixed short wait, no memory; {_tag(group)}): rate "
           "difference " + _effect(rule_vs(part, rule, SHORT), "the value-dependent wait") + "."
           for rule in ("rvb-wait", "exploring-wait", "rvb-adaptive") if rule in set(part["rule"])]
    short = rule_vs(part, SHORT, "rvb")
    out.append(f"{SHORT} itself against rvb with w_time as given ({_tag(group)}): {short['mean']:+.3f} (95% CI "
               f"{ci(short['low'], short['high'], short['clusters'])}).")
    return out


def headline(summary: pd.DataFrame, results: pd.DataFrame, named=NEW_RULES) -> list[str]:
    """The report's findings: the held-out environments first, then, labelled, the pooled ones.

    ``named``: the rules each given a sentence of their own against rvb (the
    adaptive ones by default; the rules a user asked for, when they did).
    """
    out = []
    named = [r for r in named if r not in ("rvb", TUNED, SHORT)]
    held = results[results["group"] == HELD_OUT]
    if len(held):
        out.append(_regret_sentence(summary, held, HELD_OUT))
        out += _rule_sentences(held, HELD_OUT, named) + _control_sentences(held, HELD_OUT)
    if results["group"].nunique() > 1 or not len(held):
        out.append(_regret_sentence(summary, results, "all"))
        out += _control_sentences(results, "all")
    return out
