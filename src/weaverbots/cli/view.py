"""``weaverbots view``: see one trial, as the behaviour chart or an animation."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._common import Engine, OneRule, Seed, app, int_option, said_beside

#: Most frames an animation may have (each is an image held while it is encoded).
MAX_FRAMES = 5_000


@app.command("view")
def view_cmd(
    ctx: typer.Context,
    out: Path = typer.Option(..., "--out", metavar="FILE",
                             help="Output file; its extension picks the view: .png/.svg/.pdf behaviour chart "
                                  "(Fig. 9), .html animated view (standalone, offline), .gif/.mp4 animation; "
                                  "- is standard output."),
    fmt: Optional[str] = typer.Option(None, "--format", metavar="FORMAT",
                                      help="png, svg, pdf, html, gif or mp4: the view, for an --out whose name "
                                           "has no extension (-, a pipe, a device). Default: --out's extension."),
    scenario: Optional[str] = typer.Option(None, "--scenario", metavar="NAME_OR_FILE",
                                           help="Built-in scenario or a .toml file."),
    rule: OneRule = [],
    robots: Optional[str] = typer.Option(None, "--robots", metavar="N", help="Number of robots."),
    seed: Seed = "0",
    trial: str = typer.Option("0", "--trial", metavar="I",
                              help="Which trial of the point (trial i of a sweep point with the same seed)."),
    set_: list[str] = typer.Option([], "--set", metavar="NAME=VALUE",
                                   help="Override a parameter; lists in brackets: state_units=[1,1,4,8]. Repeatable."),
    trace: Optional[Path] = typer.Option(None, "--trace", metavar="FILE.json",
                                         help="Render a trace written by `simulate --trace` instead of running a trial."),
    max_frames: Optional[str] = typer.Option(None, "--max-frames", metavar="N",
                                             help="Animations: at most this many frames (default 240 gif, 900 mp4); "
                                                  "longer trials are subsampled evenly."),
    fps: Optional[str] = typer.Option(None, "--fps", metavar="N", help="Animations: frames per second (default 12 gif, 30 mp4)."),
    engine: Engine = None,
    embodied: bool = typer.Option(False, "--embodied",
                                  help="The trial in the embodied world (2-D physics): .html, .gif or .mp4, top "
                                       "down; --set takes the physical parameters too (robot_radius=0.04 ...)."),
) -> None:
    """Render one trial as a behaviour chart (png/svg/pdf, as the paper's Fig. 9) or an animation (html/gif/mp4).

    The steps are recorded by the reference engine; the outcome is also that
    of --engine (checked to be the same).
    """
    from ..errors import WeaverbotsError
    from ..limits import MAX_TRIAL, check_robots
    from ..plotting import check_view_path, render_view
    from ..plotting.render import CHART_FORMATS, VIEW_FORMATS, VIEW_KINDS, view_format

    if embodied:
        from .embodied import view_embodied

        return view_embodied(out, scenario, rule, robots, seed, trial, set_, trace, max_frames, fps, MAX_FRAMES,
                             fmt)
    # Everything that can be wrong is checked before the (possibly long) run.
    check_view_path(out, fmt)
    kind = view_format(out, fmt)
    if max_frames is not None:
        max_frames = int_option("max-frames", max_frames, 1, MAX_FRAMES)
    if fps is not None:
        fps = int_option("fps", fps, 1, 1000)
    for flag, v in (("fps", fps), ("max-frames", max_frames)):
        if v is not None and kind in CHART_FORMATS:  # (a chart has no frames)
            raise WeaverbotsError(f"{flag}: {v} is not allowed for the chart {str(out)!r}; allowed: with an "
                                  f"animation ({', '.join(f for f in VIEW_FORMATS if f not in CHART_FORMATS)})")
    if trace is not None:
        given = [name for name, v in (("--scenario", scenario), ("--rule", rule or None), ("--robots", robots),
                                      ("--set", set_ or None), ("--engine", engine)) if v is not None]
        # (each has a default: given only if typed)
        given += [f"--{n}" for n in ("seed", "trial") if getattr(ctx.get_parameter_source(n), "name", "") == "COMMANDLINE"]
        if given:
            raise WeaverbotsError(f"trace: {str(trace)!r} cannot be combined with {', '.join(given)}; "
                                  "allowed: --trace alone (a trace file holds its own parameters)")
        from ..tracefile import read_trace

        tr = read_trace(trace)
        name = trace.stem
    else:
        for field, v in (("scenario", scenario), ("rule", rule or None), ("robots", robots)):
            if v is None:
                raise WeaverbotsError(f"{field}: missing; allowed: --{field} VALUE, "
                                      "or --trace FILE.json instead of --scenario/--rule/--robots")
        trial = int_option("trial", trial, 0, MAX_TRIAL)
        robots = int_option("robots", robots, 1)
        from ._trial import resolve_params, traced_trial

        scen, params = resolve_params(scenario, rule[0], robots, set_)
        check_robots(params.robots, "robots", steps=params.time_limit)  # the trace is held whole to draw it
        tr, _ = traced_trial(params, seed, trial, engine)
        name = scen.name
    render_view(tr, out, name, max_frames=max_frames, fps=fps, fmt=fmt)
    res = tr.result
    outcome = (f"success at time {res.time}, object {res.finished_at}" if res is not None and res.success
               else "not finished")
    said = said_beside(out)
    said.print(f"{VIEW_KINDS[kind]} written to {out}", soft_wrap=True)
    said.print(f"{name}, rule {tr.params.rule}, {tr.params.robots} robots, seed {tr.seed}, trial {tr.trial}: "
                  f"{tr.steps} steps, {outcome}", soft_wrap=True)

