"""The study's report (markdown), every sentence from its tables."""

from __future__ import annotations

import math

from .environments import HELDOUT_SEED
from .findings import ci
from .plan import SPACE, ComparePlan


def report(res, plan: ComparePlan, seed: int) -> str:
    """``report.md`` of a :class:`~.study.CompareResult`."""
    s = res.summary
    lines = ["# Adaptive robots against rvb tuned for each environment", ""]
    lines += [f"- {h}" for h in res.headline] + [""]
    lines += ["## How the defaults were chosen", "",
              "The adaptive rules run at fixed defaults chosen once for all environments, on the tuning "
              "environments only (s1-s4 under `leaf` and under random orders of layout seeds "
              "101-102, at 8, 12 and 16 robots; `weaverbots.compare.defaults`). The generated "
              f"scenarios of this study (seed {HELDOUT_SEED}) were never used to choose any default; s1-s4 "
              "appear in both, so only the generated group is a held-out test, and the findings above "
              "lead with it.", ""]
    lines += ["## Plan", "",
              f"{len(set(res.results['environment']))} environments ({', '.join(sorted(set(res.results['group'])))}), "
              f"robots {', '.join(map(str, plan.robots))}, {plan.trials} trials per point, root seed {seed}; "
              f"rvb tuned per environment over {', '.join(SPACE)} with {plan.tune_budget} TPE evaluations of "
              f"{plan.tune_trials} trials and its top {plan.confirm_top} confirmed on {plan.confirm_trials} "
              "fresh trials (rvb's defaults kept instead where they did better on the same fresh trials: "
              f"{sum(t.get('from') == 'defaults' for t in res.tuned.values())} of {len(res.tuned)} environments), "
              "then re-run on the study's trials.", ""]
    lines += ["## Summary by group", "",
              "| group | rule | envs | clusters | rate | time (successes) | restricted time | regret [95% CI] | "
              "vs rvb [95% CI] | p | better | worse |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in s.itertuples():
        p = f"{r.p:.3g}" if not math.isnan(r.p) else "" if r.rule == "rvb" else f"not tested ({r.untested})"
        reg = f"{r.regret:+.3f}" + ("" if math.isnan(r.regret_low) else f" {ci(r.regret_low, r.regret_high)}")
        vs = f"{r.vs_rvb:+.3f}" + ("" if math.isnan(r.vs_rvb_low) else f" {ci(r.vs_rvb_low, r.vs_rvb_high)}")
        lines.append(f"| {r.group} | {r.rule} | {r.environments} | {r.clusters} | {r.rate:.3f} | {r.time:.1f} | "
                     f"{r.restricted_time:.1f} | {reg} | {vs} | {p} | {r.better} | {r.worse} |")
    lines += ["", "Regret: the tuned rvb's completion rate minus the rule's (positive: the rule is below). "
              "Intervals and p (two-sided, against rvb at its defaults) are clustered: each environment's "
              "difference averaged within its scenario (under one order), and a t test on those cluster means "
              "(clusters - 1 degrees of freedom), because the robot counts of one scenario are not independent "
              "environments. Better/worse: environments where the 95% Newcombe interval of the rule's rate "
              "minus rvb's (at its defaults) excludes 0. Restricted time: mean time with failures counted at "
              "the time limit.", "", "![regret](regret.png)", "", "![rates](rates.png)", ""]
    return "\n".join(lines)
