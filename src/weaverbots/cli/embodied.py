"""``weaverbots embodied``: the paper's section-5 experiment, in the embodied world and the discrete model.

A thin layer over :func:`weaverbots.embodied.study.run_embodied`. Examples::

    weaverbots embodied --out embodied              # the study (about a quarter of an hour on 2 cores)
    weaverbots embodied --out embodied-q --quick    # a first look in well under a minute, not a result
    weaverbots embodied --out e --units [1,1,2,8] --set robot_radius=0.04 --rule rvb
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._common import (STUDY_KEPT, STUDY_RESUME, Json, OutFolder, Quiet, Rules, Scheduler, Seed, Workers, app,
                      console, emit_json, int_option, kept_on_interrupt, note, parse_value, said_beside)


def _sets(items: list[str], units_option: bool = True) -> dict:
    """``--set name=value`` for a model or a physical parameter (checked when the points are built).

    ``units_option``: the command has ``--units`` for the state units (the study), which ``--set`` leaves to it.
    """
    from ..embodied.config import TIMED_IN_MODEL, all_names
    from ..errors import ParameterError
    from ..params import names as model_names

    out = {}
    for item in items:
        if "=" not in item:
            raise ParameterError("--set", item, "allowed: name=value, e.g. --set robot_radius=0.04")
        name, text = (part.strip() for part in item.split("=", 1))
        if name not in all_names():
            raise ParameterError(name, text, f"unknown parameter; known: {', '.join(all_names())}")
        if name in ("rule", "robots") or (name == "state_units" and units_option):
            raise ParameterError(name, text, f"allowed: --{'units' if name == 'state_units' else name} instead "
                                 "of --set")
        # a physical value stays text: EmbodiedParams converts and checks it, naming the field
        out[name] = parse_value(name, text) if name in model_names() else text
    timed = [n for n in TIMED_IN_MODEL if n in out]
    if timed and str(out.get("ideal", "false")).strip().lower() not in ("true", "1"):
        n = timed[0]
        raise ParameterError(n, out[n], "allowed: only with --set ideal=true; in the embodied world it emerges "
                             "(the scan, the trips, the room on the edge)")
    return out


@app.command("embodied")
def embodied_cmd(
    out: OutFolder = ...,
    quick: bool = typer.Option(False, "--quick", help="A small plan: a first look or a test, not a result."),
    trials: Optional[str] = typer.Option(None, "--trials", metavar="N",
                                         help="Embodied trials per point (default 60; 4 with --quick)."),
    seed: Seed = "5",
    robots: Optional[str] = typer.Option(None, "--robots", metavar="SPEC",
                                         help="Robot counts, e.g. 4..16 or 4..16:2 (default 4..16:2)."),
    rule: Rules = [],
    units: Optional[str] = typer.Option(None, "--units", metavar="[U,...]",
                                        help="One stiffness set of your own instead of the three built in, "
                                             "e.g. [1,1,4,8] (its length is the number of sectors)."),
    set_: list[str] = typer.Option([], "--set", metavar="NAME=VALUE",
                                   help="A parameter at every point: a model one (both worlds) or a physical one "
                                        "(robot_radius=0.04, wheel_speed=0.2, leaf_a=1.2 ...). Repeatable."),
    workers: Workers = None,
    scheduler: Scheduler = None,
    no_figures: bool = typer.Option(False, "--no-figures", help="Skip the figures."),
    json_out: Json = False,
    quiet: Quiet = False,
) -> None:
    """Run the paper's section-5 experiment embodied (12-sector leaf, robots 4..16) beside the discrete model.

    Writes the two stores, embodied.json/.csv, timings.json, the figures and
    report.md into --out. --rule defaults to exploring, rvb, local and
    rvb-wait; --json prints the findings and the fitted mapping.
    """
    import dataclasses

    from ..embodied.plan import EmbodiedPlan
    from ..embodied.study import run_embodied
    from ..experiments import parse_robots

    plan = EmbodiedPlan.quick() if quick else EmbodiedPlan()
    changes: dict = {}
    if trials is not None:
        changes["trials"] = int_option("trials", trials, 1)
    if robots is not None:
        changes["robots"] = tuple(dict.fromkeys(parse_robots(robots)))
    if rule:
        changes["rules"] = tuple(dict.fromkeys(rule))
    if units is not None:
        parsed = parse_value("state_units", units)
        changes["sets"] = (("custom", tuple(parsed)),)
        changes["variation_sets"] = ("custom",)
    if set_:
        changes["changes"] = tuple(_sets(set_).items())
    plan = dataclasses.replace(plan, **changes)
    progress = None if json_out else note
    with kept_on_interrupt(out, STUDY_KEPT, STUDY_RESUME):  # (the one line says what is kept, as the others')
        res = run_embodied(out, plan, seed=seed, workers=workers, scheduler=scheduler, progress=progress,
                           figures=not no_figures)
    if json_out:
        emit_json({"findings": res.findings, "mapping": res.mapping.to_dict()["best"],
                   "points": len(res.points), "out": str(out)})
        return
    for line in res.findings:
        console.print(line, soft_wrap=True)
    console.print(f"report: {out / 'report.md'}; tables: {out / 'embodied.csv'}, {out / 'embodied.json'}",
                  soft_wrap=True)


def view_embodied(out: Path, scenario, rule, robots, seed, trial, set_, trace, max_frames, fps,
                  frames_limit: int, fmt: str | None = None) -> None:
    """``weaverbots view --embodied``: one embodied trial, top down, as .html, .gif or .mp4."""
    from ..embodied import EmbodiedParams, trace_trial
    from ..embodied.config import names as physical
    from ..errors import WeaverbotsError
    from ..limits import MAX_TRIAL
    from ..plotting.embodied_view import EMBODIED_FORMATS, check_embodied_path, render_embodied
    from ..plotting.render import VIEW_KINDS, view_format
    from .simulate import resolve_params

    rule = rule[0] if isinstance(rule, list) else rule  # view's --rule: a list of at most one name
    check_embodied_path(out, fmt)
    if trace is not None:
        raise WeaverbotsError(f"trace: {str(trace)!r} cannot be shown with --embodied; allowed: --scenario, "
                              "--rule and --robots (an embodied trial is run, not read)")
    for field, v in (("scenario", scenario), ("rule", rule), ("robots", robots)):
        if v is None:
            raise WeaverbotsError(f"{field}: missing; allowed: --{field} VALUE")
    if max_frames is not None:
        max_frames = int_option("max-frames", max_frames, 1, frames_limit)
    if fps is not None:
        fps = int_option("fps", fps, 1, 1000)
    seed_n, trial_n = int_option("seed", seed, 0), int_option("trial", trial, 0, MAX_TRIAL)
    robots_n = int_option("robots", robots, 1, 200)
    sets = _sets(set_, units_option=False)
    model = [x for x in set_ if x.split("=", 1)[0].strip() not in physical()]
    scen, params = resolve_params(scenario, rule, robots_n, model)
    given = {k: getattr(params, k) for k in sets if k not in physical()}  # the model's durations, if ideal
    p = EmbodiedParams.from_model(params, **given, **{k: v for k, v in sets.items() if k in physical()})
    tr = trace_trial(p, seed_n, trial_n)
    render_embodied(tr, out, scen.name, max_frames=max_frames, fps=fps, fmt=fmt)
    res = tr.result
    outcome = (f"success at time {res.time} steps ({tr.times[-1]:.1f} s), sector {res.finished_at}"
               if res.success else "not finished")
    said = said_beside(out)
    said.print(f"{VIEW_KINDS[view_format(out, fmt, EMBODIED_FORMATS)]} written to {out}", soft_wrap=True)
    said.print(f"{scen.name}, embodied, rule {p.rule}, {p.robots} robots, seed {seed_n}, trial {trial_n}: "
                  f"{tr.steps} frames, {tr.physics_steps} physics steps of {p.dt:g} s, {outcome}", soft_wrap=True)

