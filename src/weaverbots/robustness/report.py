"""``report.md`` of the robustness study: every sentence computed from the study's numbers."""

from __future__ import annotations

from ..reproduce.stats import fmt_ci
from .analysis import NOT_REACHED, advantage, curves, rank_graceful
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


_VERDICT = {"holds": "rvb ahead", "reversed": "rvb behind", "not shown": "no difference shown"}


def advantage_sentence(d, found) -> str:
    """rvb's rate minus exploring's at the ideal level and at the realistic level of ``d``."""
    i = d.levels.index(d.realistic)
    ideal = advantage(found["rvb"], found["exploring"], 0, d.levels[0])
    real = advantage(found["rvb"], found["exploring"], i, d.realistic)
    return (f"{d.name}: {fmt_ci(ideal.diff, ideal.low, ideal.high, 3)} ideal ({_VERDICT[ideal.verdict]}), "
            f"{fmt_ci(real.diff, real.low, real.high, 3)} at the realistic {_level(d, d.realistic)} "
            f"({_VERDICT[real.verdict]}; one-sided p = {real.p:.2g}).")


def advantage_section(title: str, found_by_name: dict) -> list[str]:
    """The comparison of rvb with exploring under every imperfection, and its count."""
    lines = [f"### {title}", ""]
    verdicts = []
    for d in DEGRADATIONS:
        found = found_by_name[d.name]
        lines.append(f"- {advantage_sentence(d, found)}")
        verdicts.append(advantage(found["rvb"], found["exploring"], d.levels.index(d.realistic), d.realistic).verdict)
    ideal = advantage(found_by_name[DEGRADATIONS[0].name]["rvb"], found_by_name[DEGRADATIONS[0].name]["exploring"],
                      0, 0).verdict
    lines += ["", f"Ideal robots: {_VERDICT[ideal]}. At the realistic levels: rvb ahead under "
                  f"{verdicts.count('holds')} of {len(verdicts)} imperfections, behind under "
                  f"{verdicts.count('reversed')}, no difference shown under {verdicts.count('not shown')}.", ""]
    return lines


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
        lines += ["", "## Does rvb's advantage over exploring survive realistic levels?", "",
                  "rvb's completion rate minus exploring's (95% Newcombe interval).", ""]
        lines += advantage_section("All environments", found)
        if plan.orders:  # the paper's reading apart: the advantage it claims is under the leaf layout
            leaf = {d.name: curves(result.rows, d, plan.rules, layout="leaf") for d in DEGRADATIONS}
            lines += advantage_section("The leaf layout only", leaf)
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
