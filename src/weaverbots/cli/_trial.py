"""One trial from the command line (``simulate`` and ``view``): its parameters, and its trace."""

from __future__ import annotations

from ..engines import DEFAULT_ENGINE
from ._common import parse_sets, protect_inputs


def resolve_params(scenario: str, rule: str, robots: int, sets: list[str]):
    """The scenario's parameters with --rule, --robots and --set applied.

    ``--set rule=...`` or ``--set robots=...`` is an error: the option of the
    same name says it, and silently preferring one of two values would hide
    a mistake.
    """
    from ..errors import ParameterError
    from ..scenarios import load_scenario

    protect_inputs(scenario)
    scen = load_scenario(scenario)
    changes = parse_sets(sets)
    for name in ("rule", "robots"):
        if name in changes:
            raise ParameterError(name, changes[name], f"set with --{name}, not with --set {name}=...; "
                                 f"allowed: --{name} alone")
    changes["rule"] = rule
    changes["robots"] = robots
    return scen, scen.params(**changes)


def traced_trial(params, seed: int, trial: int, engine: str | None):
    """The step-by-step trace of a trial, and the engine whose outcome it shows.

    Only the reference engine records every step. With another engine (the
    default, fast) the trial is run there too and its outcome must be the
    trace's: what is drawn is then what that engine computed, checked for
    this very trial (a difference is a bug, reported as an internal error).
    """
    from ..engines import run_trials
    from ..engines.reference import trace_trial
    from ..rules.usercode import running

    engine = DEFAULT_ENGINE if engine is None else engine
    tr = trace_trial(params, seed, trial)
    if engine != "reference":
        with running(params.rule):  # a user's compiled kernel failing inside the fast engine
            batch = run_trials(params, 1, seed, first=trial, engine=engine)
        res = tr.result
        got = (bool(batch.success[0]), int(batch.time[0]), int(batch.finished_at[0]))
        want = (res.success, res.time if res.success else -1, res.finished_at)
        if got != want:
            raise RuntimeError(f"the {engine} engine's outcome {got} differs from the reference engine's trace "
                               f"{want} (success, time, object) for trial {trial}")
    return tr, engine
