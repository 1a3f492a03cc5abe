"""``report.md`` of the robustness study: every sentence computed from the study's numbers."""

from __future__ import annotations

from ..reproduce.stats import fmt_ci
from .analysis import NOT_REACHED, advantage, rank_graceful
from .plan import DEGRADATIONS, LEVEL, MARGIN


def _level(d, value) -> str:
    return f"{d.parameter} = {value:g}" if isinstance(value, (int, float)) else str(value)


def graceful_sentence(d, found) -> str:
    """Which rule degrades most gracefully under ``d``, and which least, with their numbers."""
    order = rank_graceful(found)
    low = [r for r in found if r not in order]
    aside = (f" ({', '.join(low)} not ranked: ideal rate below {MARGIN:g})" if low else "")
    if not order:
        return f"Under {d.name} no rule is ranked: every ideal rate is below {MARGIN:g}."
    best, worst = order[0], order[-1]
    def says(rule):
        c = found[rule]
        bp = c.breaking_point(d.levels)
        where = "never breaks" if bp == NOT_REACHED else f"breaks at {_level(d, bp)}"
        return f"{rule} {where} (mean drop {c.mean_drop:+.3f} from {c.rates[0]:.3f})"
    if best == worst:
        return f"Under {d.name}: {says(best)}{aside}."
    return (f"Under {d.name}, {best} degrades most gracefully: {says(best)}; {worst} least: "
            f"{says(worst)}{aside}.")


def advantage_sentence(d, found) -> str:
    """Whether rvb's advantage over exploring holds at level 0 and at the realistic level of ``d``."""
    i = d.levels.index(d.realistic)
    ideal = advantage(found["rvb"], found["exploring"], 0, d.levels[0])
    real = advantage(found["rvb"], found["exploring"], i, d.realistic)
    words = {"holds": "holds", "reversed": "is reversed", "not shown": "is not distinguishable from zero"}
    return (f"{d.name}: rvb minus exploring is {fmt_ci(ideal.diff, ideal.low, ideal.high, 3)} at the ideal "
            f"level and {fmt_ci(real.diff, real.low, real.high, 3)} at the realistic {_level(d, d.realistic)} "
            f"(one-sided p = {real.p:.2g}): the advantage {words[real.verdict]} there.")


def report(result) -> str:
    """The study's report as Markdown."""
    plan, found = result.plan, result.curves
    envs = len(plan.scenarios) * (plan.orders + 1) * len(plan.robots)
    lines = [
        "# Robustness: the rules on imperfect robots",
        "",
        f"Rules {', '.join(plan.rules)}; scenarios {', '.join(plan.scenarios)} under the leaf layout and "
        f"{plan.orders} fixed random orders; {', '.join(map(str, plan.robots))} robots: {envs} environments, "
        f"{plan.trials} trials each per level (root seed {result.seed}). Each rate pools a rule's trials over "
        f"the environments (95% Wilson intervals). A rule's breaking point is the first level at which its "
        f"rate is significantly (one-sided score test, Holm over the levels, {LEVEL:g}) at least {MARGIN:g} "
        f"below its ideal rate. Definitions: docs/imperfections.md.",
        "",
        "## Which rule degrades most gracefully",
        "",
    ]
    lines += [f"- {graceful_sentence(d, found[d.name])}" for d in DEGRADATIONS]
    if "rvb" in plan.rules and "exploring" in plan.rules:
        lines += ["", "## Does rvb's advantage over exploring survive realistic levels?", ""]
        verdicts = []
        for d in DEGRADATIONS:
            lines.append(f"- {advantage_sentence(d, found[d.name])}")
            i = d.levels.index(d.realistic)
            verdicts.append(advantage(found[d.name]["rvb"], found[d.name]["exploring"], i, d.realistic).verdict)
        lines += ["", f"At the realistic levels the advantage holds under {verdicts.count('holds')} of "
                      f"{len(verdicts)} imperfections, is reversed under {verdicts.count('reversed')} and not "
                      f"distinguishable from zero under {verdicts.count('not shown')}."]
    lines += ["", "## Breaking points", "", "| imperfection | " + " | ".join(plan.rules) + " |",
              "|---|" + "---|" * len(plan.rules)]
    for d in DEGRADATIONS:
        cells = []
        for rule in plan.rules:
            bp = found[d.name][rule].breaking_point(d.levels)
            cells.append(bp if bp == NOT_REACHED else f"{bp:g}")
        lines.append(f"| {d.name} ({d.parameter}) | " + " | ".join(cells) + " |")
    lines += ["", "## Completion rates", ""]
    for d in DEGRADATIONS:
        lines += [f"### {d.name} ({d.parameter})", "", "| rule | " + " | ".join(f"{v:g}" for v in d.levels) + " |",
                  "|---|" + "---|" * len(d.levels)]
        for rule in plan.rules:
            c = found[d.name][rule]
            lines.append(f"| {rule} | " + " | ".join(f"{r:.3f}" for r in c.rates) + " |")
        lines.append("")
    return "\n".join(lines)
