"""``weaverbots simulate``: run one trial and print its outcome."""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Optional

import typer

from .. import __version__
from ._common import Engine, Json, OneRule, Seed, app, console, emit_json, fmt_units, int_option
from ._trial import resolve_params, traced_trial


@app.command("simulate")
def simulate_cmd(
    scenario: str = typer.Option(..., "--scenario", metavar="NAME_OR_FILE", help="Built-in scenario or a .toml file."),
    rule: OneRule = ...,
    robots: str = typer.Option(..., "--robots", metavar="N", help="Number of robots."),
    seed: Seed = "0",
    trial: str = typer.Option("0", "--trial", metavar="I", help="Which trial of the point (trial i of a sweep point with the same seed)."),
    set_: list[str] = typer.Option([], "--set", metavar="NAME=VALUE", help="Override a parameter; lists in brackets: state_units=[1,1,4,8]. Repeatable."),
    trace: Optional[Path] = typer.Option(None, "--trace", metavar="FILE",
                                         help="Write the step-by-step trace as JSON (- for standard output)."),
    json_out: Json = False,
    engine: Engine = None,
) -> None:
    """Run one trial and print its outcome: success, time consumption, where it finished.

    With --json, one object: the outcome, the layout, the parameters. A trace
    is recorded by the reference engine; the outcome is also that of
    --engine (checked to be the same).
    """
    from .._io import check_output, is_stdout
    from ..engines import DEFAULT_ENGINE, run_trials
    from ..limits import MAX_TRIAL, check_robots
    from ..tracefile import write_trace

    trial = int_option("trial", trial, 0, MAX_TRIAL)
    robots = int_option("robots", robots, 1)
    scen, params = resolve_params(scenario, rule[0], robots, set_)
    if trace is not None:
        check_output(trace, "trace")  # before the run, so a bad path costs nothing
        if json_out and is_stdout(trace):
            from .._io import OutputError

            raise OutputError("trace: '-' cannot share standard output with --json; "
                              "allowed: --trace FILE with --json, or --trace - alone")
        check_robots(params.robots, "robots", steps=params.time_limit)
        tr, used_engine = traced_trial(params, seed, trial, engine)
        result = tr.result
        write_trace(tr, trace)
        if is_stdout(trace):
            return  # the trace is this command's output
    else:
        from ..engines import holds_gil
        from ..experiments.execution import off_this_thread
        from ..rules.usercode import running

        used_engine = DEFAULT_ENGINE if engine is None else engine
        # a compiled trial off the thread that Ctrl-C reaches (a long one would not see it)
        run = run_trials if holds_gil(used_engine) else partial(off_this_thread, run_trials)
        with running(params.rule):  # a user's compiled kernel failing inside the fast engine
            batch = run(params, 1, seed, first=trial, engine=used_engine)
        from ..engines.reference import trial_stream
        from ..model import TrialResult, lay_out

        # The laid-out units come from the model's layout step: the first draws
        # of the trial's stream, so this is exactly the layout the engine used.
        units = tuple(lay_out(params, trial_stream(params, seed, trial)).tolist())
        ok = bool(batch.success[0])
        result = TrialResult(ok, int(batch.time[0]) if ok else None,
                             int(batch.finished_at[0]), units)

    out = result.to_dict()
    out.update({
        "scenario": scen.name,
        "rule": params.rule,
        "robots": params.robots,
        "seed": seed,
        "trial": trial,
        "layout": params.layout,
        "engine": used_engine,
        "version": __version__,
        "params": params.to_dict(),
    })
    if trace is not None:
        out["trace"] = str(trace)
    if json_out:
        emit_json(out)
        return
    console.print(f"scenario {scen.name}, rule {params.rule}, {params.robots} robots, "
                  f"seed {seed}, trial {trial}, engine {used_engine}")
    console.print(f"layout {params.layout}: {fmt_units(result.state_units)}")
    if result.success:
        best = max(result.state_units)
        console.print(f"success: yes, time consumption {result.time} steps")
        console.print(f"finished at object {result.finished_at} (state unit {result.finished_unit:g}, "
                      f"best {best:g}), {params.n0} robots working there")
    else:
        console.print(f"success: no, not finished within time_limit={params.time_limit} steps")
    if trace is not None:
        console.print(f"trace written to {trace}")
