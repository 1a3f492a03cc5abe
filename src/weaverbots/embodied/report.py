"""The embodied study's findings and report: every sentence computed from the study's numbers.

* :func:`ranking`: where the two worlds rank the rules differently: the best
  rule per (set, robots), and pairs of rules whose order is significantly
  reversed (both 95% Newcombe intervals of their difference exclude 0, with
  opposite signs) or whose difference embodiment changes significantly (a
  z-test of the difference of differences, the standard errors read off the
  Newcombe intervals);
* :func:`findings`: the report's sentences: how much embodiment changes each
  rule's completion rate, where the ranking changes, what the robots did
  that the model does not let them do (turning back at full sectors, trips
  longer than ``f_time`` steps), the fitted mapping, and the variations;
* :func:`report`: ``report.md``.
"""

from __future__ import annotations

import itertools
import math
from typing import Sequence

import numpy as np

from ..statistics import Z95, newcombe_diff
from .config import PROVENANCE, EmbodiedParams
from .plan import LEVEL


def _main(table):
    return table[table["varied"] == ""]


def _se(low: float, high: float) -> float:
    return (high - low) / (2 * Z95)


def ranking(table) -> dict:
    """The rules' order in each world, per (set, robots) of the main grid (see the module docstring)."""
    main = _main(table)
    cases, same, differs, reversals, changed = 0, 0, [], [], []
    for (s, n), part in main.groupby(["set", "robots"], sort=False):
        part = part.set_index("rule")
        rules = list(part.index)
        cases += 1
        # the best rules of each world (ties kept): the same best if the two share one
        top_e = set(part.index[part["embodied_rate"] == part["embodied_rate"].max()])
        top_d = set(part.index[part["discrete_rate"] == part["discrete_rate"].max()])
        be, bd = "/".join(sorted(top_e)), "/".join(sorted(top_d))
        if top_e & top_d:
            same += 1
        else:
            differs.append({"set": s, "robots": int(n), "embodied_best": be, "discrete_best": bd,
                            "embodied_rates": {r: float(part.loc[r, "embodied_rate"]) for r in rules},
                            "discrete_rates": {r: float(part.loc[r, "discrete_rate"]) for r in rules}})
        for a, b in itertools.combinations(rules, 2):
            ra, rb = part.loc[a], part.loc[b]
            de = ra.embodied_rate - rb.embodied_rate
            dd = ra.discrete_rate - rb.discrete_rate
            elo, ehi = newcombe_diff(ra.embodied_successes, ra.embodied_trials, rb.embodied_successes,
                                     rb.embodied_trials, alpha=LEVEL)
            dlo, dhi = newcombe_diff(ra.discrete_successes, ra.discrete_trials, rb.discrete_successes,
                                     rb.discrete_trials, alpha=LEVEL)
            entry = {"set": s, "robots": int(n), "rules": [a, b], "embodied": float(de), "discrete": float(dd),
                     "embodied_ci": [float(elo), float(ehi)], "discrete_ci": [float(dlo), float(dhi)]}
            if (elo > 0 and dhi < 0) or (ehi < 0 and dlo > 0):
                reversals.append(entry)
            se = math.hypot(_se(elo, ehi), _se(dlo, dhi))
            if se > 0 and abs(de - dd) / se > Z95:
                changed.append({**entry, "z": float((de - dd) / se)})
    return {"cases": cases, "same_best": same, "best_differs": differs, "reversals": reversals,
            "changed": changed}


def _pct(x: float) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.0f}%"


def _num(x: float, fmt: str = ".3f") -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def _by_rule(summaries: dict, rules: Sequence[str]) -> dict:
    """Per rule, over the sets: turn-back share, stuck trips and median trip times (seconds)."""
    out = {}
    for r in rules:
        parts = [v for k, v in summaries.items() if k.split("/", 1)[1] == r]
        choices = [p["per_trial"]["choices"] * p["trials"] for p in parts]
        backs = [p["per_trial"]["turn_backs"] * p["trials"] for p in parts]
        stuck = [p["per_trial"]["stuck"] * p["trials"] for p in parts]
        trials = sum(p["trials"] for p in parts)

        def med(name):
            xs = [p[name]["median_s"] for p in parts if p[name]["median_s"] is not None]
            return float(np.median(xs)) if xs else math.nan

        out[r] = {"turn_back_share": sum(backs) / sum(choices) if sum(choices) else math.nan,
                  "stuck_per_trial": sum(stuck) / trials if trials else math.nan,
                  "choices_per_trial": sum(choices) / trials if trials else math.nan,
                  "out_grip_s": med("out_grip"), "out_back_s": med("out_back"), "back_s": med("back")}
    return out


def time_sentence(main) -> str:
    """The completion times of the two worlds, all three numbers over the same points: those with
    successes in both."""
    slower = int((main["time_difference_low"] > 0).sum())
    faster = int((main["time_difference_high"] < 0).sum())
    both = main.dropna(subset=["embodied_time", "discrete_time"])
    if not len(both):
        return "No point has successes in both worlds: their completion times are not compared."
    e_time, d_time = both["embodied_time"].mean(), both["discrete_time"].mean()
    gap = e_time - d_time  # (the mean of the points' differences, over the same rows)
    return (f"Completion takes {abs(gap):.1f} model steps {'longer' if gap >= 0 else 'shorter'} on average "
            f"embodied ({e_time:.0f} against {d_time:.0f} steps, means over the {len(both)} points with "
            f"successes in both worlds); significantly longer (95% Welch interval) at {slower} points, "
            f"shorter at {faster}.")


def findings(table, mapping, summaries: dict, rank: dict, plan) -> list[str]:
    """The report's sentences (see the module docstring)."""
    main = _main(table)
    out = []
    lower = int((main["difference_high"] < 0).sum())
    higher = int((main["difference_low"] > 0).sum())
    out.append(f"On {len(main)} points ({len(plan.sets)} stiffness sets x {len(plan.rules)} rules x "
               f"{len(plan.robots)} robot "
               f"counts), embodiment lowers the completion rate significantly (95% Newcombe interval below 0) on "
               f"{lower}, raises it on {higher}, and the mean change is {main['difference'].mean():+.3f}.")
    per_rule = main.groupby("rule", sort=False)["difference"].mean()
    order = per_rule.sort_values()
    parts = []
    for r, v in order.items():
        sub = main[main["rule"] == r]
        parts.append(f"{r} {v:+.3f} ({int((sub['difference_high'] < 0).sum())} of {len(sub)} points "
                     "significantly lower)")
    out.append("Mean change by rule, " + ("most hurt first" if order.iloc[0] < 0 else "smallest first")
               + ": " + "; ".join(parts) + ".")
    out.append(f"The best rule (highest completion rate; ties count as shared) is the same in both worlds at "
               f"{rank['same_best']} of "
               f"{rank['cases']} (set, robots) points" + (
                   "." if not rank["best_differs"] else
                   "; it differs at " + ", ".join(f"{d['set']}/{d['robots']} (embodied {d['embodied_best']}, "
                                                  f"discrete {d['discrete_best']})" for d in rank["best_differs"])
                   + "."))
    rev = rank["reversals"]
    if rev:
        out.append(f"Embodiment reverses the order of two rules significantly (both 95% intervals exclude 0, "
                   f"opposite signs) at {len(rev)} (set, robots, pair) cases: " + ", ".join(
                       f"{e['rules'][0]} vs {e['rules'][1]} at {e['set']}/{e['robots']} "
                       f"({e['discrete']:+.2f} discrete, {e['embodied']:+.2f} embodied)" for e in rev[:8])
                   + ("" if len(rev) <= 8 else f" and {len(rev) - 8} more") + ".")
    else:
        out.append("Embodiment reverses no pair of rules significantly (no case where both 95% intervals of a "
                   "difference exclude 0 with opposite signs).")
    pairs = len(rank["changed"])
    total = rank["cases"] * math.comb(len(plan.rules), 2)
    out.append(f"It changes the difference between two rules significantly (z-test of the difference of "
               f"differences, 95%) in {pairs} of {total} (set, robots, pair) cases.")

    sig = main[(main["difference_high"] < 0) | (main["difference_low"] > 0)]
    if len(sig):
        out.append("Where the difference is significant: " + ", ".join(
            f"{r.rule} at {r.set}/{r.robots} ({r.discrete_rate:.2f} discrete, {r.embodied_rate:.2f} embodied)"
            for r in sig.itertuples()) + ".")
    out.append(time_sentence(main))

    why = _by_rule(summaries, plan.rules)
    worst = order.index[0]
    most_back = max(why, key=lambda r: (why[r]["turn_back_share"], r))
    tau = plan_step_seconds()
    out.append(
        f"What the robots did (at {plan.timing_robots} robots): their trips out took "
        f"{_num(_median_of(why, 'out_grip_s'), '.1f')} s to a grip and {_num(_median_of(why, 'out_back_s'), '.1f')} s "
        f"when they turned back at the sector, the way back {_num(_median_of(why, 'back_s'), '.1f')} s (medians "
        f"over rules and sets), where the model gives every trip f_time = b_time = 3 steps ({3 * tau:g} s); they "
        "turned back at a full sector on "
        + ", ".join(f"{_pct(why[r]['turn_back_share'])} ({r})" for r in plan.rules) + " of their trips.")
    lost = main[main["rule"] == worst]
    if (lost["difference_high"] < 0).any() and order.iloc[0] < 0:
        link = ("is also the one whose robots turn back most often" if worst == most_back
                else f"is not the one whose robots turn back most often ({most_back})")
        out.append(f"The rule embodiment hurts most, {worst} ({order.iloc[0]:+.3f} on average, significantly at "
                   f"{int((lost['difference_high'] < 0).sum())} points), {link}: "
                   f"{_pct(why[worst]['turn_back_share'])} of its trips, "
                   f"{_num(why[worst]['choices_per_trial'], '.0f')} choices a trial.")
    else:
        same = rank["same_best"] == rank["cases"]
        least = "most negative" if order.iloc[0] < 0 else "smallest"
        out.append(f"No rule loses to embodiment significantly: the {least} mean change is {worst}'s "
                   f"({order.iloc[0]:+.3f}), with {int((lost['difference_high'] < 0).sum())} of {len(lost)} points "
                   f"significantly lower, though its robots turned back on {_pct(why[worst]['turn_back_share'])} "
                   "of their trips" + ("; neither that crowding nor the longer trips change which rule is best at "
                                       "any (set, robots) point." if same else "."))
    best = mapping.best
    base = main["difference_high"].lt(0) | main["difference_low"].gt(0)
    fit_sig = main["fitted_difference_high"].lt(0) | main["fitted_difference_low"].gt(0)
    out.append(
        "Fitted mapping: the discrete model with "
        + ", ".join(f"{k} = {v}" for k, v in best.items())
        + f" reproduces the embodied completion curve best of {len(mapping.scores)} candidates (log-likelihood "
        f"{mapping.scores[0][1]:.1f}, against {mapping.default_score:.1f} at the model's own 2, 3, 3, 3; measured "
        f"medians {_num(mapping.measured['s_time'], '.2f')}, {_num(mapping.measured['f_time'], '.2f')} and "
        f"{_num(mapping.measured['b_time'], '.2f')} steps, room {mapping.measured['capacity']}); with it "
        f"{int(fit_sig.sum())} of {len(main)} points still differ significantly from the embodied world, "
        f"against {int(base.sum())} with the defaults.")
    for name in dict.fromkeys(table.loc[table["varied"] != "", "varied"].str.split("=").str[0]):
        for varied in dict.fromkeys(table.loc[table["varied"].str.startswith(name + "="), "varied"]):
            sub = table[table["varied"] == varied]
            ref = main[(main["robots"] == plan.variation_robots) & main["set"].isin(sub["set"])
                       & main["rule"].isin(sub["rule"])]
            out.append(f"At {varied} ({plan.variation_robots} robots, {len(sub)} points), embodiment changes the "
                       f"completion rate by {sub['difference'].mean():+.3f} on average "
                       f"({int((sub['difference_high'] < 0).sum())} significantly lower, "
                       f"{int((sub['difference_low'] > 0).sum())} higher), against "
                       f"{ref['difference'].mean():+.3f} for the same sets and rules at the defaults.")
    return out


def _median_of(why: dict, key: str) -> float:
    xs = [v[key] for v in why.values() if not math.isnan(v[key])]
    return float(np.median(xs)) if xs else math.nan


def plan_step_seconds() -> float:
    return EmbodiedParams(state_units=(1.0,), rule="rvb", robots=1).step_seconds


def _ci(lo, hi, fmt="+.3f") -> str:
    if any(isinstance(x, float) and math.isnan(x) for x in (lo, hi)):
        return ""
    return f" [{format(lo, fmt)}, {format(hi, fmt)}]"


def report(res, plan, seed: int) -> str:
    """``report.md``: the findings, the mapping, the trip times, the tables and the provenance."""
    t, m = res.points, res.mapping
    lines = ["# The W-AntBots' experiment (section 5), embodied", "",
             "The paper's planned experiment run in 2-D physics (pymunk): a 12-sector leaf, robots with two "
             "driven wheels that turn on the spot, grip and lift an edge, and read lifted heights with an IR "
             "sensor, driven by the same rule objects as the discrete engines; each point beside the discrete "
             "model's prediction for the same settings, and beside the discrete model under the fitted mapping.",
             "", "## Findings", ""]
    lines += [f"- {f}" for f in res.findings] + [""]
    lines += ["## The fitted mapping", "",
              "The discrete `s_time`, `f_time`, `b_time`, `capacity` that best reproduce the embodied completion "
              "rates over the main grid (binomial log-likelihood; `weaverbots.embodied.mapping`):", "",
              "| rank | s_time | f_time | b_time | capacity | log-likelihood |", "|---|---|---|---|---|---|"]
    for i, (c, s) in enumerate(m.scores[:6], 1):
        lines.append(f"| {i} | {c['s_time']} | {c['f_time']} | {c['b_time']} | {c['capacity']} | {s:.1f} |")
    lines += [f"| model defaults | 2 | 3 | 3 | 3 | {m.default_score:.1f} |", "",
              f"Measured (medians, model steps of {plan_step_seconds():g} s): scan "
              f"{_num(m.measured['s_time'], '.2f')}, trip out {_num(m.measured['f_time'], '.2f')}, back "
              f"{_num(m.measured['b_time'], '.2f')}; a sector's room {m.measured['capacity']} robots.", ""]
    lines += ["## Trip times", "", f"At {plan.timing_robots} robots, {plan.timing_trials} trials per set and rule "
              "(the first trials of those points), in seconds:", "",
              "| set / rule | scan | turn | out to a grip | out, turned back | back | turn-backs / choice | "
              "stuck / trial |", "|---|---|---|---|---|---|---|---|"]
    for k, v in res.timings.items():
        lines.append(f"| {k} | {_num(v['scan']['median_s'], '.1f')} | {_num(v['turn']['median_s'], '.1f')} | "
                     f"{_num(v['out_grip']['median_s'], '.1f')} | {_num(v['out_back']['median_s'], '.1f')} | "
                     f"{_num(v['back']['median_s'], '.1f')} | {_pct(v['turn_back_share'])} | "
                     f"{_num(v['per_trial']['stuck'], '.2f')} |")
    lines += ["", "## Completion rates", "",
              "Embodied and discrete completion rates with their 95% Wilson intervals, the difference with its "
              "95% Newcombe interval, and the discrete model under the fitted mapping. Times are mean completion "
              "times of the successes in model steps (embodied: its time in seconds over `step_seconds`).", ""]
    for name, part in t.groupby("set", sort=False):
        lines += [f"### {name}: state units {list(plan.units(name))}", "",
                  "| rule | robots | varied | embodied | discrete | difference | fitted | time emb. / disc. |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in part.itertuples():
            lines.append(
                f"| {r.rule} | {r.robots} | {r.varied or '-'} | {r.embodied_rate:.2f}{_ci(r.embodied_low, r.embodied_high, '.2f')} | "
                f"{r.discrete_rate:.2f}{_ci(r.discrete_low, r.discrete_high, '.2f')} | "
                f"{r.difference:+.2f}{_ci(r.difference_low, r.difference_high, '+.2f')} | {r.fitted_rate:.2f} | "
                f"{_num(r.embodied_time, '.0f')} / {_num(r.discrete_time, '.0f')} |")
        lines.append("")
    lines += ["## Plan", "",
              f"Sets {', '.join(plan.set_names)} (the `leaf` layout); robots {', '.join(map(str, plan.robots))}; rules "
              f"{', '.join(plan.rules)}; {plan.trials} embodied and {plan.discrete_trials} discrete trials per "
              f"point; variations at {plan.variation_robots} robots: "
              + "; ".join(f"{k} {', '.join(f'{x:g}' for x in v)}" for k, v in plan.variations)
              + f"; root seed {seed}.", "",
              "## Where the physical defaults come from", "", "| setting | value | unit | source |",
              "|---|---|---|---|"]
    for src in PROVENANCE:
        lines.append(f"| {src.name} | {src.value} | {src.unit} | {'stated: ' if src.stated else 'reconstructed: '}"
                     f"{src.why} |")
    lines += ["", "![completion curves](curves.png)", "", "![differences](differences.png)", "",
              "![trip times](timings.png)", ""]
    return "\n".join(lines)
