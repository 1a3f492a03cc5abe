"""``weaverbots tune`` and ``weaverbots conjecture``: Bayesian optimisation on the sweep engine.

A thin layer over :func:`weaverbots.tuning.tune` and
:func:`weaverbots.tuning.conjecture.run_conjecture`. Examples::

    weaverbots tune --scenario s3 --rule rvb --robots 12 --space alpha=0.25..3 \
        --space ke_base=10..180 --budget 40 --out tune-s3
    weaverbots tune ... --objective rate --objective restricted-time    # a Pareto front
    weaverbots conjecture --out conjecture --quick
"""

from __future__ import annotations

import math
import shlex
import sys
from typing import Optional

import typer

from ._common import (STUDY_KEPT, STUDY_RESUME, Engine, Json, OneRule, OutFolder, Quiet, Scheduler, Seed,
                      StudyFolder, Workers, app, console, emit_json, int_option, kept_on_interrupt, parse_sets)
from ._progress import count_progress


def _fmt(v, spec=".3f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _value(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _table(res):
    from rich.table import Table

    objs = res.spec["objectives"]
    names = [d["name"] for d in res.spec["space"]]
    table = Table(title=f"Top candidates on {res.confirm_trials} fresh trials each (root seed {res.confirm_seed})")
    for c in ["trial", *names, *(f"{o} (tuning)" for o in objs), *(f"{o} confirmed [95% CI]" for o in objs),
              "p (Holm)", "verdict"]:
        table.add_column(c, justify="right")
    for r in res.confirmed.to_dict(orient="records"):
        verdict = r["verdict"]
        if len(objs) > 1 and r["pareto"]:
            verdict += ", on the front"
        table.add_row(str(r["number"]), *(_value(r[n]) for n in names),
                      *(_fmt(r[f"{o}_tuned"], ".3f" if o == "rate" else ".1f") for o in objs),
                      *(f"{_fmt(r[o], '.3f' if o == 'rate' else '.1f')} "
                        f"[{_fmt(r[o + '_low'], '.3f' if o == 'rate' else '.1f')}, "
                        f"{_fmt(r[o + '_high'], '.3f' if o == 'rate' else '.1f')}]" for o in objs),
                      _fmt(r["p_holm"], ".3g"), verdict)
    return table


def _summary(res) -> list[str]:
    objs = res.spec["objectives"]
    names = [d["name"] for d in res.spec["space"]]
    lines = []
    if res.best:
        b = res.best
        o = objs[0]
        f = ".3f" if o == "rate" else ".1f"
        from ..tuning.confirm import NOT_TESTED_WHY

        counts = res.confirmed.verdict.value_counts()
        others, untested = int(counts.get("not distinguishable", 0)), int(counts.get("not tested", 0))
        test = "Fisher's exact test" if o == "rate" else "a z-test on the means"
        compared = (f"{others} of the other {len(res.confirmed) - 1} candidates not distinguishable from it "
                    f"({test}, Holm-adjusted p >= 0.05)" if len(res.confirmed) > 1
                    else "the only candidate confirmed")
        if untested:
            compared += f", {untested} not tested ({NOT_TESTED_WHY})"
        lines.append(f"best: {', '.join(f'{n}={_value(b[n])}' for n in names)}: {o} {_fmt(b[o], f)} "
                     f"[{_fmt(b[o + '_low'], f)}, {_fmt(b[o + '_high'], f)}] on fresh trials; {compared}")
    else:
        lines.append(f"no evaluation gave a value for {objs[0]} (mean time needs a success at every point): "
                     "nothing to confirm")
    for o, imp in res.importances.items():
        lines.append(f"importance for {o} (PED-ANOVA): " + ", ".join(f"{k} {v:.2f}" for k, v in imp.items()))
    failed = int((res.trials["state"] != "complete").sum())
    lines.append(f"{len(res.trials)} evaluations of {res.spec['trials']} trials ({res.computed_now} recorded now"
                 + (f", {failed} without a value" if failed else "") + ")")
    return lines


@app.command("tune")
def tune_cmd(
    scenario: str = typer.Option(..., "--scenario", metavar="NAME_OR_FILE", help="Built-in scenario or a .toml file."),
    rule: OneRule = ...,
    robots: list[str] = typer.Option(..., "--robots", metavar="SPEC",
                                     help="Robot count(s); with several, a candidate scores its mean over them."),
    space: list[str] = typer.Option(..., "--space", metavar="NAME=LO..HI[:log|:int] | NAME=A,B",
                                    help="A tuned parameter: a range, or a choice for a parameter that is not a number. Repeatable."),
    set_: list[str] = typer.Option([], "--set", metavar="NAME=VALUE", help="A fixed parameter. Repeatable."),
    objective: list[str] = typer.Option(["rate"], "--objective", metavar="rate|time|restricted-time",
                                        help="What to optimise; two or more give a Pareto front. Repeatable."),
    budget: str = typer.Option("40", "--budget", metavar="N", help="Evaluations (a rerun with more continues)."),
    trials: str = typer.Option("500", "--trials", metavar="N", help="Trials per evaluation."),
    seed: Seed = "0",
    out: StudyFolder = None,
    workers: Workers = None,
    scheduler: Scheduler = None,
    engine: Engine = None,
    batch: str = typer.Option("8", "--batch", metavar="N", help="Evaluations asked and run together (part of the study)."),
    confirm_top: str = typer.Option("5", "--confirm-top", metavar="N", help="Candidates re-evaluated on fresh trials."),
    confirm_trials: Optional[str] = typer.Option(None, "--confirm-trials", metavar="N",
                                                 help="Trials per re-evaluation (default 4 x --trials)."),
    no_figures: bool = typer.Option(False, "--no-figures", help="Skip the figures (tables and result.json only)."),
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """Find the best parameters for a goal by Bayesian optimisation (Optuna TPE) on the sweep engine.

    --out holds the study: its record, the results stores, the tables and
    the figures; a rerun continues it. --json prints result.json.
    """
    from ..tuning import tune

    budget_n = int_option("budget", budget, 1)
    trials_n = int_option("trials", trials, 1)
    batch_n = int_option("batch", batch, 1)
    top_n = int_option("confirm-top", confirm_top, 1)
    ctrials = None if confirm_trials is None else int_option("confirm-trials", confirm_trials, 1)
    if ctrials is not None:
        from ..limits import check_trials

        check_trials(ctrials, "confirm-trials")  # the confirmation's trials per point: within memory too
    fixed = parse_sets(set_)
    command = shlex.join(["weaverbots", "tune", *sys.argv[2:]]) if sys.argv[1:2] == ["tune"] else None
    with kept_on_interrupt(out, STUDY_KEPT, STUDY_RESUME), count_progress("tune", json_out) as bar:
        res = tune(scenario, rule[0], ",".join(robots), space, sets=fixed, objectives=objective, budget=budget_n,
                   trials=trials_n, seed=seed, out=out, workers=workers, scheduler=scheduler, engine=engine,
                   batch=batch_n, confirm_top=top_n, confirm_trials=ctrials, figures=not no_figures,
                   command=command, progress=bar)
    if json_out:
        emit_json(res.to_json())
        return
    from ._common import Console

    wide = console if console.is_terminal else Console(width=160, markup=False, highlight=False)
    wide.print(_table(res))
    for line in _summary(res):
        wide.print(line, soft_wrap=True)  # (a line of its own: never broken where the output is not a terminal)
    if out is not None:
        figures = f"{len(res.figures)} figure files (PNG and SVG)" if not no_figures else "no figures (--no-figures)"
        wide.print(f"written to {out}: trials.csv, confirmed.csv, result.json, {figures}", soft_wrap=True)


@app.command("conjecture")
def conjecture_cmd(
    out: OutFolder = ...,
    quick: bool = typer.Option(False, "--quick", help="A small plan: a first look or a test, not a result."),
    seed: Seed = "0",
    workers: Workers = None,
    scheduler: Scheduler = None,
    engine: Engine = None,
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """The paper's conjecture: rvb's best alpha and KeBase per environment, and KeBase against the ratio.

    --out holds the record, the stores, optima.csv/json, the figures and
    report.md. --json prints the optima and the tests.
    """
    from ..tuning.conjecture import ConjecturePlan, run_conjecture

    plan = ConjecturePlan.quick() if quick else ConjecturePlan()
    with kept_on_interrupt(out, STUDY_KEPT, STUDY_RESUME), count_progress("conjecture", json_out) as bar:
        res = run_conjecture(out, plan, seed=seed, workers=workers, scheduler=scheduler, engine=engine,
                             progress=bar)
    if json_out:
        emit_json({"optima": res.optima.to_dict(orient="records"), "tests": res.tests})
        return
    from ..tuning.conjecture import claim_is, describe

    from ._common import Console

    wide = console if console.is_terminal else Console(width=160, markup=False, highlight=False)
    for t in res.tests:
        wide.print(f"layout {t['layout']}: {claim_is(t['verdict'])}. {describe(t)}", soft_wrap=True)
    wide.print(f"{len(res.optima)} environments ({res.computed_now} evaluations computed now); "
               f"report: {out / 'report.md'}; optima: {out / 'optima.csv'} and {out / 'optima.json'}", soft_wrap=True)
