"""The paper's conjecture, as a study: does the optimal KeBase depend proportionally on the ratio?

The paper closes: "the optimal value of KeBase should proportionally depend on
the ratio between state units of the best and the hardest objects". This
study tunes ``alpha`` and ``ke_base`` for rvb in every environment of a plan
(the paper's s1-s4 and generated scenarios of 3-10 levels and ratios 2:1 to
50:1, :mod:`weaverbots.scenarios.generate`; at each robot count; under the
``leaf`` layout and under random orders: the ``fixed`` layout, each candidate
scored over ``orders`` random orders, ``layout_seed`` 1..orders), confirms
each study's top candidates on fresh trials (:mod:`.confirm`), and tests the
dependence of the optimal KeBase on the ratio.

The test, per layout: ordinary least squares of ``log(optimal ke_base)`` on
``log(ratio)`` over the environments (statsmodels), with standard errors
clustered by scenario (a scenario's optima at its robot counts are repeated
measurements, not independent ones; the 95% interval of the slope ``b`` uses
Student's t with one degree of freedom fewer than the scenarios). Proportional dependence is ``ke = c * ratio``,
i.e. ``b = 1``. The verdict:

* **holds**: the interval of ``b`` contains 1 and excludes 0;
* **partly holds**: the interval lies above 0 but excludes 1 (KeBase rises
  with the ratio, but not in proportion);
* **inconclusive**: the interval contains both 0 and 1 (too few or too
  noisy optima to tell);
* **does not hold**: the interval contains 0 but not 1 (no dependence of
  the size proportionality needs), or lies below 0.

Spearman's rank correlation is reported beside it, and the number of optima
at the ends of the searched range (an optimum at 180 degrees, the model's
largest KeBase, cannot rise further). The optimal KeBase is not sharply
determined where the objective is flat: each environment's figure bar spans
the KeBase values of the candidates not distinguishable from its best.

The tuned optimum of every environment is saved (``optima.csv``,
``optima.json``): the fixed-parameter baseline that adaptive robots are to be
measured against.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

from .._io import write_text
from ..scenarios import Scenario, load_scenario
from ..scenarios.generate import generate_scenarios, ratio_of
from .confirm import confirm
from .run import claim_study, cluster_client, json_text, open_study
from .study import Tuner, make_spec, open_storage, run_tuners

#: The searched box: the paper's alpha range (Fig. 14) and KeBase down to
#: 2 degrees, on a log scale, so that a KeBase proportional to the ratio
#: (180 at 50:1 would be 7.2 at 2:1) is inside it.
SPACE = ("alpha=0.25..3", "ke_base=2..180:log")
OUTPUTS = ("optima.csv", "optima.json", "report.md", "ke_vs_ratio.png", "ke_vs_ratio.svg",
           "alpha_vs_ratio.png", "alpha_vs_ratio.svg")
LEVEL = 0.05


@dataclass(frozen=True)
class ConjecturePlan:
    """What the study runs (defaults: a few minutes on 2 cores)."""

    scenarios: tuple[str, ...] = ("s1", "s2", "s3", "s4")
    generated: int = 8
    generated_seed: int = 0
    robots: tuple[int, ...] = (8, 12)
    layouts: tuple[str, ...] = ("leaf", "random")
    orders: int = 3
    budget: int = 24
    trials: int = 200
    batch: int = 8
    confirm_top: int = 5
    confirm_trials: int = 800
    objective: str = "rate"

    @classmethod
    def quick(cls) -> "ConjecturePlan":
        """A small plan: a first look or a test (seconds to a minute), not a result."""
        return cls(generated=3, robots=(12,), orders=2, budget=8, trials=60, batch=4, confirm_top=3,
                   confirm_trials=120)


def environments(plan: ConjecturePlan) -> list[tuple[Scenario, int, str]]:
    """Every (scenario, robots, layout) of the plan, in a fixed order."""
    scens = [load_scenario(s) for s in plan.scenarios] + generate_scenarios(plan.generated, plan.generated_seed) \
        if plan.generated else [load_scenario(s) for s in plan.scenarios]
    return [(s, r, lay) for s in scens for lay in plan.layouts for r in plan.robots]


def _spec(plan: ConjecturePlan, scen: Scenario, robots: int, layout: str, seed: int):
    if layout == "leaf":
        sets, over = {"layout": "leaf"}, None
    else:
        sets, over = {"layout": "fixed"}, {"layout_seed": list(range(1, plan.orders + 1))}
    return make_spec(scen, "rvb", robots, list(SPACE), sets=sets, objectives=plan.objective, trials=plan.trials,
                     seed=seed, batch=plan.batch, over=over, stream=study_name(scen, robots, layout))


def study_name(scen: Scenario, robots: int, layout: str) -> str:
    """An environment's study name in the shared record (also its sampler stream)."""
    return f"{scen.name}/{layout}/{robots}"


@dataclass
class ConjectureResult:
    """The study's tables and verdicts."""

    optima: Any  #: pandas DataFrame, one row per environment
    tests: list = field(default_factory=list)  #: one dict per layout
    out: Path | None = None
    figures: list = field(default_factory=list)
    computed_now: int = 0


def fit(optima, layout: str) -> dict[str, Any]:
    """The test of proportional dependence for one layout (see the module docstring)."""
    import numpy as np
    import pandas as pd
    import statsmodels.api as sm
    from scipy.stats import spearmanr

    sub = optima[optima.layout == layout]
    x, y = np.log(sub.ratio.to_numpy(float)), np.log(sub.ke_base.to_numpy(float))
    # One scenario's optima at several robot counts are repeated measurements of
    # one environment family, not independent rows: the slope's errors are
    # clustered by scenario (and its interval uses t with clusters - 1 degrees of freedom).
    groups = pd.factorize(sub.scenario)[0]
    clusters = int(len(set(groups)))
    out: dict[str, Any] = {"layout": layout, "n": int(len(sub)), "clusters": clusters}
    if clusters < 3 or np.ptp(x) == 0:
        out.update(slope=math.nan, slope_low=math.nan, slope_high=math.nan, intercept=math.nan,
                   rho=math.nan, rho_p=math.nan, verdict="not testable")
        return out
    model = sm.OLS(y, sm.add_constant(x)).fit(cov_type="cluster", cov_kwds={"groups": groups}, use_t=True)
    lo, hi = model.conf_int(alpha=LEVEL)[1]
    rho = spearmanr(x, y)
    out.update(intercept=float(model.params[0]), slope=float(model.params[1]), slope_low=float(lo),
               slope_high=float(hi), slope_p=float(model.pvalues[1]), rho=float(rho.statistic),
               rho_p=float(rho.pvalue), at_top=int((sub.ke_base >= 180 * 0.95).sum()),
               at_bottom=int((sub.ke_base <= 2 / 0.95).sum()))
    if lo <= 1 <= hi and lo > 0:
        verdict = "holds"
    elif lo > 0:
        verdict = "partly holds"
    elif lo <= 1 <= hi:
        verdict = "inconclusive"
    else:
        verdict = "does not hold"
    out["verdict"] = verdict
    return out


def run_conjecture(out: str | Path | None, plan: ConjecturePlan | None = None, *, seed: int = 0,
                   workers: int | None = None, scheduler: Any = None, engine: str | None = None,
                   figures: bool = True, progress: Callable[[int, int], None] | None = None) -> ConjectureResult:
    """Run (or continue) the conjecture study and write its tables, figures and report into ``out``."""
    import pandas as pd

    plan = plan or ConjecturePlan()
    envs = environments(plan)
    specs = [_spec(plan, s, r, lay, seed) for s, r, lay in envs]
    study = None if out is None else claim_study(out, "conjecture", {"plan": asdict(plan), "seed": seed},
                                                  OUTPUTS, ("store", f"confirm-{plan.confirm_trials}"))

    def make(storage):  # every environment's study, each checked against what the record holds
        return [Tuner(spec, storage, study_name(s, r, lay)) for spec, (s, r, lay) in zip(specs, envs)]

    # Connected before anything is written: an unreachable scheduler leaves no folder behind.
    with cluster_client(scheduler) as client:
        folder = None if study is None else study.path
        tuners = make(open_storage(None) if study is None else open_study(study, make))
        now = run_tuners(tuners, plan.budget, store=None if folder is None else folder / "store",
                         workers=workers, scheduler=client, engine=engine, command=["conjecture"],
                         progress=progress)
        confs = confirm(tuners, plan.confirm_top, plan.confirm_trials,
                        store=None if folder is None else folder / f"confirm-{plan.confirm_trials}",
                        workers=workers, scheduler=client, engine=engine, command=["conjecture"],
                        budget=plan.budget)
    rows = []
    o = plan.objective
    for (scen, robots, layout), conf in zip(envs, confs):
        t = conf.table
        best = t[t.best].iloc[0]
        same = t[t.indistinguishable]
        units = scen.overrides["state_units"]
        rows.append({
            "scenario": scen.name, "ratio": ratio_of(units), "levels": len(set(units)), "objects": len(units),
            "robots": robots, "layout": layout, "alpha": float(best.alpha), "ke_base": float(best.ke_base),
            o: float(best[o]), f"{o}_low": float(best[f"{o}_low"]), f"{o}_high": float(best[f"{o}_high"]),
            "ke_low": float(same.ke_base.min()), "ke_high": float(same.ke_base.max()),
            "alpha_low": float(same.alpha.min()), "alpha_high": float(same.alpha.max()),
            "indistinguishable": int(len(same)), "candidates": int(len(t)),
            "state_units": list(units),
        })
    optima = pd.DataFrame(rows)
    tests = [fit(optima, lay) for lay in plan.layouts]
    res = ConjectureResult(optima, tests, folder, computed_now=now)
    if folder is not None:
        _write(res, plan, seed, folder, figures)
    return res


def _write(res: ConjectureResult, plan: ConjecturePlan, seed: int, folder: Path, figures: bool) -> None:
    write_text(folder / "optima.csv", res.optima.drop(columns=["state_units"]).to_csv(index=False))
    write_text(folder / "optima.json", json_text({
        "plan": asdict(plan), "seed": seed, "space": list(SPACE),
        "optima": res.optima.to_dict(orient="records"), "tests": res.tests}) + "\n")
    if figures:
        from ..plotting import tuning as fig

        fits = {t["layout"]: (t.get("intercept", math.nan), t["slope"]) for t in res.tests}
        res.figures = fig.save(fig.optimum_vs_ratio(
            res.optima, fits=fits, title="Optimal KeBase of rvb against the best-to-hardest ratio"),
            folder, "ke_vs_ratio")
        res.figures += fig.save(fig.optimum_vs_ratio(
            res.optima, y="alpha", low="alpha_low", high="alpha_high",
            title="Optimal alpha of rvb against the best-to-hardest ratio"), folder, "alpha_vs_ratio")
    write_text(folder / "report.md", report(res, plan, seed))


def describe(t: dict[str, Any]) -> str:
    if t["verdict"] == "not testable":
        return (f"With {t['n']} environments of {t.get('clusters', t['n'])} scenarios (at least 3 scenarios "
                "of more than one ratio are needed) the dependence was not tested.")
    trend = ("rose" if t["slope_low"] > 0 else "fell" if t["slope_high"] < 0
             else "did not change detectably")
    rho = (f"Spearman's rho {t['rho']:.2f} (p = {t['rho_p']:.2g}; rows counted as independent)"
           if math.isfinite(t["rho_p"]) else "Spearman's rho not tested (the optima do not vary)")
    s = (f"Over {t['n']} environments of {t['clusters']} scenarios the optimal KeBase {trend} with the ratio: "
         f"log-log slope {t['slope']:.2f} [{t['slope_low']:.2f}, {t['slope_high']:.2f}] (OLS, standard errors "
         f"clustered by scenario, 95%), {rho}. ")
    s += ("A slope of 1 (proportional dependence) is within the interval. " if t["slope_low"] <= 1 <= t["slope_high"]
          else "A slope of 1 (proportional dependence) is outside the interval. ")
    s += (f"{t['at_top']} of the {t['n']} optima {'lies' if t['at_top'] == 1 else 'lie'} at the top of the range "
          f"(180 degrees), {t['at_bottom']} at its bottom.")
    return s


def claim_is(verdict: str) -> str:
    """``the claim holds``, ``the claim is inconclusive``: a verdict as the end of a sentence."""
    return f"the claim {'is ' if verdict in ('inconclusive', 'not testable') else ''}{verdict}"


def report(res: ConjectureResult, plan: ConjecturePlan, seed: int) -> str:
    """The study's report as Markdown; every sentence computed from its numbers."""
    o = plan.objective
    lines = ["# The paper's conjecture: optimal KeBase against the best-to-hardest ratio", "",
             "> \"the optimal value of KeBase should proportionally depend on the ratio between state units "
             "of the best and the hardest objects\"", "",
             f"rvb, `alpha` and `ke_base` tuned in {', '.join(f'`{s}`' for s in SPACE)} by TPE "
             f"({plan.budget} evaluations of {plan.trials} trials per environment, objective `{o}`, root seed {seed}); "
             f"the top {plan.confirm_top} candidates of each re-evaluated on {plan.confirm_trials} fresh trials. "
             f"Environments: {', '.join(plan.scenarios)} and {plan.generated} generated scenarios, robots "
             f"{', '.join(map(str, plan.robots))}, layouts {', '.join(plan.layouts)}"
             + (f" (random: {plan.orders} fixed random orders per candidate)" if "random" in plan.layouts else "") + ".",
             "", "Verdict rule: the claim holds if the 95% interval of the log-log slope contains 1 and excludes 0; "
             "partly holds if it lies above 0 and excludes 1; inconclusive if it contains both 0 and 1; "
             "does not hold otherwise.", ""]
    for t in res.tests:
        lines += [f"## Layout {t['layout']}: {claim_is(t['verdict'])}", "", describe(t), ""]
    lines += ["## Optima per environment", "",
              f"| scenario | ratio | robots | layout | alpha | ke_base | ke_base not distinguishable | {o} [95% CI] |",
              "|---|---|---|---|---|---|---|---|"]
    for r in res.optima.to_dict(orient="records"):
        lines.append(f"| {r['scenario']} | {r['ratio']:.2f} | {r['robots']} | {r['layout']} | {r['alpha']:.2f} | "
                     f"{r['ke_base']:.1f} | {r['ke_low']:.1f}-{r['ke_high']:.1f} ({r['indistinguishable']} of "
                     f"{r['candidates']}) | {r[o]:.3f} [{r[o + '_low']:.3f}, {r[o + '_high']:.3f}] |")
    if res.figures:
        lines += ["", "![optimal KeBase against the ratio](ke_vs_ratio.png)", "",
                  "![optimal alpha against the ratio](alpha_vs_ratio.png)"]
    return "\n".join(lines) + "\n"
