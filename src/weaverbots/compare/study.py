"""The study: every rule over every environment, against rvb tuned for each environment.

For each environment (:mod:`.environments`) the study runs the paper's four
rules, rvb at its defaults, the adaptive rules at their fixed defaults
(chosen once, on the tuning environments only: :mod:`.defaults`), and
``rvb-tuned``: rvb with the ``alpha`` and ``ke_base`` that
:func:`weaverbots.tuning.tune` finds best for that environment (Optuna TPE,
its best candidate confirmed on fresh trials, kept unless rvb's defaults do
better on the same fresh trials), re-run here on the study's own trials
(another root seed than the tuning's), so the yardstick is not biased upward
by the search.

Measures per rule and environment: completion rate with its 95% Wilson
interval, mean time of the successes, the restricted mean time (failures
counted at the time limit), and the regret: the tuned rvb's rate minus the
rule's, with a 95% Newcombe interval (statsmodels). Per rule and group of
environments: the mean regret with a 95% t interval over the environments,
and against rvb at its defaults the environments where the rule is
significantly better or worse (the Newcombe interval of the difference
excludes 0) and a Wilcoxon signed-rank test (SciPy) of the paired rates.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from .._io import write_text, check_study_folder, ensure_folder
from ..experiments import run_sweep
from ..rules.adaptive import ADAPTIVE, wait_for
from ..statistics import newcombe_diff, restricted_moments
from .environments import GROUPS, Environment, study_environments

PAPER_RULES = ("random", "local", "exploring", "rvb")
NEW_RULES = tuple(ADAPTIVE)
TUNED = "rvb-tuned"
#: A control without memory: rvb with the fixed wait the value-dependent wait
#: gives an object that does not stand out (``round(w_time wait_base)``), so
#: the study can tell the wait's dependence on the scan from its shorter length.
SHORT = "rvb-shortwait"
#: The tuned rvb's search box (as the conjecture study's, issue 13).
SPACE = ("alpha=0.25..3", "ke_base=2..180:log")
OUTPUTS = ("results.csv", "summary.csv", "tuned.json", "report.md", "regret.png", "regret.svg",
           "rates.png", "rates.svg")
LEVEL = 0.05


@dataclass(frozen=True)
class ComparePlan:
    """What the study runs (the default: under 1.5 minutes of CPU, as the README says)."""

    robots: tuple[int, ...] = (8, 12, 16)
    orders: int = 2
    generated: int = 6
    trials: int = 500
    tune_budget: int = 16
    tune_trials: int = 200
    confirm_top: int = 3
    confirm_trials: int = 400
    scenarios: tuple[str, ...] = ("s1", "s2", "s3", "s4")

    @classmethod
    def quick(cls) -> "ComparePlan":
        """A small plan for a first look or a test (seconds), not a result."""
        return cls(robots=(12,), orders=1, generated=1, trials=60, tune_budget=4, tune_trials=40,
                   confirm_top=2, confirm_trials=60)


@dataclass
class CompareResult:
    """The study's tables and its headline."""

    results: Any  #: pandas DataFrame, one row per (environment, rule)
    summary: Any  #: pandas DataFrame, one row per (group, rule)
    tuned: dict
    headline: list = field(default_factory=list)
    out: Path | None = None
    figures: list = field(default_factory=list)


def check_out(out: str | Path) -> Path:
    """Refuse, before anything is written, a folder that is not a new, empty or compare folder.

    :func:`weaverbots._io.check_study_folder`'s rule, with ``tuned.json`` as the marker.
    """
    return check_study_folder(out, markers=("tuned.json",), writer="weaverbots compare", outputs=OUTPUTS)


def tune_environment(env: Environment, plan: ComparePlan, seed: int, workers: int | None = None,
                     engine: str | None = None) -> dict:
    """rvb's best ``alpha`` and ``ke_base`` for one environment (TPE, then confirmed on fresh trials)."""
    from ..tuning import tune

    sets = {"layout": env.layout}
    if env.layout == "fixed":
        sets["layout_seed"] = env.layout_seed
    from ..engines import run_point
    from ..tuning import confirm_seed

    res = tune(env.scenario, "rvb", env.robots, list(SPACE), sets=sets, budget=plan.tune_budget,
               trials=plan.tune_trials, seed=seed, confirm_top=plan.confirm_top,
               confirm_trials=plan.confirm_trials, figures=False, workers=workers, engine=engine)
    # the defaults are a candidate too: a short search may miss them, and a
    # yardstick worse than the defaults would flatter every rule
    default = run_point(env.params("rvb"), plan.confirm_trials, confirm_seed(seed), workers=workers,
                        **({} if engine is None else {"engine": engine}))
    if default.completion_rate > float(res.best["rate"]):
        return {"alpha": 1.0, "ke_base": 180.0, "rate_confirmed": float(default.completion_rate),
                "from": "defaults"}
    return {"alpha": float(res.best["alpha"]), "ke_base": float(res.best["ke_base"]),
            "rate_confirmed": float(res.best["rate"]), "from": "search"}


def _tuned(envs: Sequence[Environment], plan: ComparePlan, seed: int, folder: Path | None,
           workers: int | None, progress: Callable[[str], None] | None, engine: str | None = None) -> dict:
    """Every environment's tuned rvb, reusing ``tuned.json`` entries of the same plan and seed."""
    path = None if folder is None else folder / "tuned.json"
    key = {"plan": asdict(plan), "seed": seed, "space": list(SPACE), "candidates": "search and defaults"}
    tuned: dict = {}
    if path is not None and path.is_file():
        saved = json.loads(path.read_text())
        if saved.get("key") == json.loads(json.dumps(key)):
            tuned = saved["tuned"]
    for i, env in enumerate(envs):
        if env.label in tuned:
            continue
        if progress:
            progress(f"tuning rvb for {env.label} ({i + 1}/{len(envs)})")
        tuned[env.label] = tune_environment(env, plan, seed + 1 + i, workers, engine)
        if path is not None:  # kept as it goes: an interrupted study resumes here
            write_text(path, json.dumps({"key": key, "tuned": tuned}, indent=1))
    return tuned


def _results(df: pd.DataFrame, labels: list[tuple[Environment, str]]) -> pd.DataFrame:
    rows = []
    for (env, rule), r in zip(labels, df.itertuples()):
        if r.scenario != env.label or (r.rule != rule and rule not in (TUNED, SHORT)):
            raise RuntimeError(f"row {r.Index} is {r.scenario}/{r.rule}, expected {env.label}/{rule}")
        rtime = restricted_moments(r.successes, r.trials, r.time_mean if r.successes else 0.0,
                                   r.time_std if r.successes > 1 else 0.0, r.time_limit)[0]
        rows.append({"group": env.group, "environment": env.label, "scenario": env.scenario.name,
                     "robots": env.robots, "ratio": env.ratio, "rule": rule, "successes": int(r.successes),
                     "trials": int(r.trials), "rate": float(r.completion_rate), "ci_low": float(r.ci_low),
                     "ci_high": float(r.ci_high), "time_mean": float(r.time_mean),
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


def _t_interval(x) -> tuple[float, float, float]:
    from scipy import stats

    x = [float(v) for v in x]
    m = sum(x) / len(x)
    if len(x) < 2:
        return m, math.nan, math.nan
    lo, hi = stats.t.interval(1 - LEVEL, len(x) - 1, loc=m, scale=stats.sem(x)) if stats.sem(x) > 0 else (m, m)
    return m, float(lo), float(hi)


def wilcoxon(diff) -> tuple[float, str]:
    """Two-sided Wilcoxon signed-rank p of paired differences, or NaN and why it was not computed."""
    from scipy import stats

    diff = [float(d) for d in diff]
    if len(diff) < 2:
        return math.nan, f"{len(diff)} environment{'' if len(diff) == 1 else 's'}, at least 2 needed"
    if not any(diff):
        return math.nan, "every difference is zero"
    return float(stats.wilcoxon(diff, zero_method="zsplit").pvalue), ""


def _summary(res: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for group in [g for g in GROUPS if g in set(res["group"])] + ["all"]:
        part = res if group == "all" else res[res["group"] == group]
        base = part[part["rule"] == "rvb"].set_index("environment")["rate"]
        for rule in dict.fromkeys(part["rule"]):
            sub = part[part["rule"] == rule]
            m, lo, hi = _t_interval(sub["regret"])
            diff = sub.set_index("environment")["rate"] - base
            p, why = (math.nan, "rvb itself") if rule == "rvb" else wilcoxon(diff)
            rows.append({"group": group, "rule": rule, "environments": len(sub),
                         "rate": float(sub["rate"].mean()), "time": float(sub["time_mean"].mean()),
                         "restricted_time": float(sub["restricted_time"].mean()),
                         "regret": m, "regret_low": lo, "regret_high": hi,
                         "vs_rvb": float(diff.mean()), "better": int((sub["vs_rvb_low"] > 0).sum()),
                         "worse": int((sub["vs_rvb_high"] < 0).sum()), "wilcoxon_p": p,
                         "wilcoxon_untested": why})
    return pd.DataFrame(rows)


def _ci(r) -> str:
    if math.isnan(r.regret_low):
        return "not defined with one environment"
    return f"[{r.regret_low:+.3f}, {r.regret_high:+.3f}]"


def headline(summary: pd.DataFrame, results: pd.DataFrame | None = None) -> list[str]:
    """The report's findings, each sentence computed from the summary table."""
    out = []
    for group in [g for g in ("generated", "all") if g in set(summary["group"])]:
        part = summary[(summary["group"] == group) & (summary["rule"] != TUNED)]
        untuned = part.sort_values("regret")
        best = untuned.iloc[0]
        where = "the held-out generated environments" if group == "generated" else "all environments"
        rvb = part[part["rule"] == "rvb"].iloc[0]
        tuned = summary[(summary["group"] == group) & (summary["rule"] == TUNED)].iloc[0]
        out.append(
            f"Over {where} ({int(best.environments)}), rvb tuned for each environment completes "
            f"{tuned.rate:.3f} of its trials on average; of the rules that know nothing of their environment, "
            f"{best.rule} has the smallest regret (the tuned rvb's rate minus its own): {best.regret:+.3f} "
            f"(95% CI {_ci(best)}; mean rate {best.rate:.3f}); rvb at its defaults: {rvb.regret:+.3f} "
            f"(95% CI {_ci(rvb)})."
        )
    for rule in NEW_RULES:
        for group in [g for g in GROUPS if g in set(summary["group"])]:
            row = summary[(summary["group"] == group) & (summary["rule"] == rule)]
            if not len(row):
                continue
            r = row.iloc[0]
            sig = not math.isnan(r.wilcoxon_p) and r.wilcoxon_p < LEVEL
            if math.isnan(r.wilcoxon_p):
                verdict = f"was not tested (Wilcoxon: {r.wilcoxon_untested})"
            else:
                verdict = ("helps" if sig and r.vs_rvb > 0 else "hurts" if sig and r.vs_rvb < 0
                           else "neither clearly helps nor hurts (Wilcoxon p >= 0.05)")
            p = "" if math.isnan(r.wilcoxon_p) else f", Wilcoxon p = {r.wilcoxon_p:.3g}"
            out.append(f"{rule} {verdict} against rvb at its defaults in {group}: mean rate difference "
                       f"{r.vs_rvb:+.3f}, significantly better in {r.better} and worse in {r.worse} of "
                       f"{int(r.environments)} environments{p}.")
    out += _control(results) if results is not None else []
    return out


def _control(res: pd.DataFrame) -> list[str]:
    """rvb-wait against rvb with the same fixed short wait: is it the dependence on the scan, or the length?"""
    if SHORT not in set(res["rule"]):
        return []
    out = []
    for group in [g for g in GROUPS if g in set(res["group"])] + ["all"]:
        part = res if group == "all" else res[res["group"] == group]
        short = part[part["rule"] == SHORT].set_index("environment")["rate"]
        base = part[part["rule"] == "rvb"].set_index("environment")["rate"]
        for rule in ("rvb-wait", "exploring-wait", "rvb-adaptive"):
            if rule not in set(part["rule"]):
                continue
            diff = part[part["rule"] == rule].set_index("environment")["rate"] - short
            p, why = wilcoxon(diff)
            ptext = f", Wilcoxon not tested ({why})" if math.isnan(p) else f", Wilcoxon p = {p:.3g}"
            out.append(f"In {group}, {rule}'s rate minus that of rvb with the same fixed short wait "
                       f"({SHORT}, no memory) is {diff.mean():+.3f} on average{ptext}; {SHORT} itself is "
                       f"{(short - base).mean():+.3f} against rvb with w_time as given.")
    return out


def run_compare(out: str | Path | None, plan: ComparePlan | None = None, *, seed: int = 14,
                rules: Sequence[str] | None = None, workers: int | None = None,
                progress: Callable[[str], None] | None = None, figures: bool = True,
                engine: str | None = None) -> CompareResult:
    """Run the study (see the module docstring); with ``out``, write its folder and resume from it.

    Parameters
    ----------
    out : path or None
        The study's folder: ``store`` (every point), ``tuned.json``,
        ``results.csv``, ``summary.csv``, ``report.md`` and the figures.
    plan : ComparePlan, optional
    seed : int
        Root seed of the study's trials; tuning uses ``seed + 1 + i`` for
        environment ``i``, so the tuned rvb is re-run on fresh trials.
    rules : sequence of str, optional
        The rules besides ``rvb-tuned`` (default: the paper's four and the adaptive ones).
    engine : str, optional
        ``fast`` or ``reference`` (default: the package's default); outcomes are the same.
    """
    plan = plan or ComparePlan()
    rules = list(rules) if rules is not None else list(PAPER_RULES + NEW_RULES)
    if "rvb" not in rules:
        rules.insert(0, "rvb")  # the reference of "better or worse"
    folder = None
    if out is not None:
        folder = check_out(out)
        ensure_folder(folder)
    envs = study_environments(plan.robots, plan.orders, plan.generated, plan.scenarios)
    tuned = _tuned(envs, plan, seed, folder, workers, progress, engine)
    labels, points = [], []
    for env in envs:
        for rule in rules:
            labels.append((env, rule))
            points.append((env.label, env.params(rule)))
        labels.append((env, TUNED))
        t = tuned[env.label]
        points.append((env.label, env.params("rvb", alpha=t["alpha"], ke_base=t["ke_base"])))
        if "rvb-wait" in rules:
            labels.append((env, SHORT))
            points.append((env.label, env.params("rvb", w_time=wait_for(1.0, env.params("rvb-wait")))))
    if progress:
        progress(f"running {len(points)} points of {plan.trials} trials")
    # a tuned rvb that kept the defaults is the rvb point itself: run each point once
    index: dict[str, int] = {}
    unique = []
    for point in points:
        if index.setdefault(point[1].canonical_json(), len(unique)) == len(unique):
            unique.append(point)
    df = run_sweep(unique, plan.trials, seed, store=None if folder is None else folder / "store", workers=workers,
                   engine=engine)
    if len(df) != len(unique):
        raise RuntimeError(f"the sweep returned {len(df)} rows for {len(unique)} points")
    df = df.iloc[[index[p.canonical_json()] for _, p in points]].reset_index(drop=True)
    res = _results(df, labels)
    summary = _summary(res)
    result = CompareResult(res, summary, tuned, headline(summary, res), folder)
    if folder is not None:
        write_text(folder / "results.csv", res.to_csv(index=False))
        write_text(folder / "summary.csv", summary.to_csv(index=False))
        if figures:
            from ..plotting import compare as figs

            result.figures = figs.save(figs.regret(summary), folder, "regret") + \
                figs.save(figs.rates(res), folder, "rates")
        write_text(folder / "report.md", report(result, plan, seed))
    return result


def report(res: CompareResult, plan: ComparePlan, seed: int) -> str:
    """The study's report (markdown), every sentence from its tables."""
    s = res.summary
    lines = ["# Adaptive robots against rvb tuned for each environment", ""]
    lines += [f"- {h}" for h in res.headline] + [""]
    lines += ["## How the defaults were chosen", "",
              "The adaptive rules run at fixed defaults chosen once for all environments, on the tuning "
              "environments only (s1-s4 under `leaf` and under random orders of layout seeds "
              "101-102, at 8, 12 and 16 robots; `weaverbots.compare.defaults`). The generated "
              f"scenarios of this study (seed {_heldout()}) were never used to choose any default; s1-s4 "
              "appear in both, so only the generated group is a held-out test.", ""]
    lines += ["## Plan", "",
              f"{len(set(res.results['environment']))} environments ({', '.join(sorted(set(res.results['group'])))}), "
              f"robots {', '.join(map(str, plan.robots))}, {plan.trials} trials per point, root seed {seed}; "
              f"rvb tuned per environment over {', '.join(SPACE)} with {plan.tune_budget} TPE evaluations of "
              f"{plan.tune_trials} trials and its top {plan.confirm_top} confirmed on {plan.confirm_trials} "
              "fresh trials (rvb's defaults kept instead where they did better on the same fresh trials: "
              f"{sum(t.get('from') == 'defaults' for t in res.tuned.values())} of {len(res.tuned)} environments), "
              "then re-run on the study's trials.", ""]
    lines += ["## Summary by group", "",
              "| group | rule | envs | rate | time (successes) | restricted time | regret [95% CI] | vs rvb | better | worse | Wilcoxon p |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in s.itertuples():
        p = f"{r.wilcoxon_p:.3g}" if not math.isnan(r.wilcoxon_p) else "" if r.rule == "rvb" else "not tested"
        ci = "" if math.isnan(r.regret_low) else f" [{r.regret_low:+.3f}, {r.regret_high:+.3f}]"
        lines.append(f"| {r.group} | {r.rule} | {r.environments} | {r.rate:.3f} | {r.time:.1f} | {r.restricted_time:.1f} | "
                     f"{r.regret:+.3f}{ci} | {r.vs_rvb:+.3f} | {r.better} | {r.worse} | {p} |")
    lines += ["", "Regret: the tuned rvb's completion rate minus the rule's (positive: the rule is below). "
              "Better/worse: environments where the 95% Newcombe interval of the rule's rate minus rvb's "
              "(at its defaults) excludes 0. Restricted time: mean time with failures counted at the time limit.",
              "", "![regret](regret.png)", "", "![rates](rates.png)", ""]
    return "\n".join(lines)


def _heldout() -> int:
    from .environments import HELDOUT_SEED

    return HELDOUT_SEED
