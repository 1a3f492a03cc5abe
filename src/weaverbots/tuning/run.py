"""``tune()``: one study from start (or from where it stopped) to its confirmed answer.

Folder ``out`` of a study:

* ``study.sqlite3``: the Optuna record (:mod:`.study`);
* ``store/``: the results store of the evaluations (root seed ``seed``,
  ``trials`` per point); a rerun reuses every point in it;
* ``confirm-<T>/``: the results store of the confirmation, root seed
  ``confirm_seed(seed)``, ``T`` trials per point;
* ``trials.csv``, ``confirmed.csv``, ``result.json`` and the figures
  (``history``, ``slices``, ``slice2d``, ``pareto``, ``importances``; PNG and SVG).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from .._io import write_text
from ..study_folder import StudyFolder, claim
from .confirm import confirm, select
from .study import STUDY_FILE, Tuner, check_record, confirm_seed, make_spec, open_storage, quiet_optuna, run_tuners

#: Files a study writes into its folder (rewritten at each run of the same study).
OUTPUT_FILES = ("trials.csv", "confirmed.csv", "result.json",
                *(f"{s}.{e}" for s in ("history", "slices", "slice2d", "pareto", "importances")
                  for e in ("png", "svg")))


def claim_study(out: str | Path, kind: str, key: Any, outputs: Sequence[str],
                folders: Sequence[str] = ()) -> StudyFolder:
    """Claim ``out`` for a study with an Optuna record (:func:`weaverbots.study_folder.claim`),
    its record checked to be one (read only); nothing is written."""
    study = claim(out, kind, key, outputs=(STUDY_FILE, *outputs), folders=folders)
    check_record(study.path / STUDY_FILE)
    return study


def open_study(study: StudyFolder, tuners: Callable[[Any], Sequence[Tuner]]) -> Any:
    """The record of a claimed folder, after checking (before any write) that a record already
    there holds these very studies; then the folder is made and marked."""
    if (study.path / STUDY_FILE).is_file():
        tuners(open_storage(study.path))  # a study of other settings is refused before any write
    study.create()
    return open_storage(study.path)


@dataclass
class TuneResult:
    """What a tuning run found.

    Attributes
    ----------
    trials : pandas.DataFrame
        Every evaluation: ``number``, ``state``, the tuned parameters, each
        objective's value and standard error.
    confirmed : pandas.DataFrame
        The top candidates re-evaluated on fresh trials (see
        :mod:`weaverbots.tuning.confirm`), best first.
    best : dict
        The confirmed best: tuned parameters and each objective with interval.
    importances : dict
        Parameter importances (PED-ANOVA) per objective.
    spec : dict
        The study's settings (:meth:`~weaverbots.tuning.study.TuneSpec.record`).
    budget : int
        The evaluations the study was run to.
    confirm_trials, confirm_seed : int
        Trials of each confirmation, and their root seed (derived from the
        study's, :func:`~weaverbots.tuning.study.confirm_seed`).
    figures : list of Path
        The figure files written.
    computed_now : int
        Evaluations recorded by this run (0 for a finished study rerun).
    """

    trials: Any
    confirmed: Any
    best: dict
    importances: dict
    spec: dict
    budget: int
    confirm_trials: int
    confirm_seed: int
    figures: list = field(default_factory=list)
    computed_now: int = 0

    def to_json(self) -> dict[str, Any]:
        """JSON-ready summary (what ``result.json`` holds)."""
        return {"spec": self.spec, "budget": self.budget, "evaluations": int(len(self.trials)),
                "failed": int((self.trials["state"] != "complete").sum()),
                "confirm": {"trials": self.confirm_trials, "seed": self.confirm_seed},
                "best": _plain(self.best), "importances": self.importances,
                "indistinguishable": [_plain(r) for r in self.confirmed[self.confirmed.indistinguishable]
                                      .to_dict(orient="records")] if len(self.confirmed) else [],
                "not_tested": [_plain(r) for r in self.confirmed[self.confirmed.verdict == "not tested"]
                               .to_dict(orient="records")] if len(self.confirmed) else [],
                "confirmed": [_plain(r) for r in self.confirmed.to_dict(orient="records")],
                "figures": [str(p) for p in self.figures]}


@contextlib.contextmanager
def cluster_client(scheduler: Any):
    """One Dask client for a whole study (an address is connected once, not per batch)."""
    if not isinstance(scheduler, str):
        yield scheduler
        return
    from ..experiments import connect

    client = connect(scheduler)
    try:
        yield client
    finally:
        client.close()


def json_text(obj: Any) -> str:
    """JSON with NaN and infinities written as null (JSON has none)."""
    import json

    def clean(o):
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        return o

    return json.dumps(clean(obj), indent=2)


def _plain(d: Mapping[str, Any]) -> dict[str, Any]:
    import numpy as np

    out = {}
    for k, v in d.items():
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


def importances(tuner: Tuner) -> dict[str, dict[str, float]]:
    """PED-ANOVA importance of each tuned parameter, per objective (empty when too few trials)."""
    import optuna

    out: dict[str, dict[str, float]] = {}
    done = [t for t in tuner.recorded() if t.values is not None]
    if len(tuner.spec.space) < 1 or len(done) < 4:
        return out
    with quiet_optuna():
        for i, o in enumerate(tuner.spec.objectives):
            try:
                # Read-only over the record; a fixed evaluator, so the same trials give the same numbers.
                # PED-ANOVA looks at the trials of low target values: a maximised
                # objective is negated so that its best trials are the ones studied.
                sign = -o.sign()
                imp = optuna.importance.get_param_importances(
                    tuner.study, evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
                    target=lambda t, i=i, sign=sign: sign * t.values[i])
            except (ValueError, RuntimeError):  # e.g. every evaluation gave the same value
                continue
            out[o.name] = {k: float(v) for k, v in imp.items()}
    return out


def tune(scenario, rule: str, robots, space: Sequence[str], *, sets: Mapping[str, Any] | None = None,
         objectives: Sequence[str] | str = "rate", budget: int = 40, trials: int = 500, seed: int = 0,
         out: str | Path | None = None, workers: int | None = None, scheduler: Any = None,
         engine: str | None = None, batch: int | None = None, confirm_top: int = 5,
         confirm_trials: int | None = None, over: Mapping[str, Sequence[Any]] | None = None,
         figures: bool = True, command: Any = None,
         progress: Callable[[int, int], None] | None = None) -> TuneResult:
    """Tune parameters by Bayesian optimisation (Optuna TPE) on the sweep engine.

    Parameters
    ----------
    scenario : str or Scenario
        Built-in name, scenario file, or a :class:`~weaverbots.scenarios.Scenario`.
    rule : str
        The decision rule tuned.
    robots : int, str or list of int
        With several counts, a candidate's objective is its mean over them.
    space : list of str
        ``name=lo..hi[:log|:int]`` or ``name=a,b,c`` (:mod:`.space`).
    sets : mapping, optional
        Fixed parameters for every evaluation.
    objectives : str or list of str
        ``rate``, ``time``, ``restricted-time``; several give a Pareto front.
    budget : int
        Evaluations (trials of the study); a rerun with a larger budget continues.
    trials, seed : int
        Trials per evaluation and root seed.
    out : path, optional
        The study's folder (see the module docstring); without it nothing is
        kept and nothing resumes.
    workers, scheduler, engine
        As for :func:`weaverbots.experiments.run_sweep`; they never change the answer.
    batch : int, optional
        Evaluations per batch (default 8); part of the study's definition.
    confirm_top, confirm_trials : int
        Candidates re-evaluated, and trials each (default ``4 * trials``).
    over : mapping, optional
        Parameters each candidate is averaged over (e.g. ``{"layout_seed": [1, 2, 3]}``).
    figures : bool
        Draw the figures into ``out``.
    command : JSON-ready, optional
        The command line to record in the results store's manifest.
    progress : callable, optional
        ``progress(recorded, total)``, called after every batch of evaluations.

    Returns
    -------
    TuneResult
    """
    from ..errors import ParameterError
    from .study import BATCH

    spec = make_spec(scenario, rule, robots, space, sets=sets, objectives=objectives, trials=trials, seed=seed,
                     batch=BATCH if batch is None else batch, over=over)
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ParameterError("budget", budget, "allowed: a positive integer (evaluations)")
    if isinstance(confirm_top, bool) or not isinstance(confirm_top, int) or confirm_top < 1:
        raise ParameterError("confirm_top", confirm_top, "allowed: a positive integer")
    ctrials = 4 * trials if confirm_trials is None else confirm_trials
    if isinstance(ctrials, bool) or not isinstance(ctrials, int) or ctrials < 1:
        raise ParameterError("confirm_trials", ctrials, "allowed: a positive integer")
    from ..engines import check_engine
    from ..checks import check_workers
    from ..limits import check_trials

    check_trials(ctrials, "confirm_trials")  # before anything runs: it is the confirmation's trial count
    if engine is not None:
        check_engine(engine)
    if workers is not None:
        check_workers(workers)
    study = None if out is None else claim_study(out, "tune", spec.record(), OUTPUT_FILES,
                                                     ("store", f"confirm-{ctrials}"))
    # Connected before anything is written: an unreachable scheduler leaves no folder behind.
    with cluster_client(scheduler) as client:
        folder = None if study is None else study.path
        storage = open_storage(None) if study is None else open_study(study, lambda st: [Tuner(spec, st)])
        tuner = Tuner(spec, storage)
        store = None if folder is None else folder / "store"
        now = run_tuners([tuner], budget, store=store, workers=workers, scheduler=client, engine=engine,
                         command=command, progress=progress)
        conf = confirm([tuner], confirm_top, ctrials,
                       store=None if folder is None else folder / f"confirm-{ctrials}", workers=workers,
                       scheduler=client, engine=engine, command=command, budget=budget)[0]
    frame = tuner.frame()
    frame = frame[frame["number"] < budget] if len(frame) > budget else frame
    best = conf.best if len(conf.table) else {}
    res = TuneResult(frame, conf.table, best, importances(tuner), spec.record(), budget, ctrials,
                     confirm_seed(spec.seed), computed_now=now)
    if folder is not None:
        _write(res, tuner, folder, figures)
    return res


def _write(res: TuneResult, tuner: Tuner, folder: Path, figures: bool) -> None:
    write_text(folder / "trials.csv", res.trials.to_csv(index=False))
    write_text(folder / "confirmed.csv", res.confirmed.to_csv(index=False))
    if figures:
        res.figures = draw(res, tuner, folder)
    write_text(folder / "result.json", json_text(res.to_json()) + "\n")


def draw(res: TuneResult, tuner: Tuner, folder: Path) -> list[Path]:
    """The study's figures into ``folder``; returns the paths written."""
    from ..plotting import tuning as fig

    spec = tuner.spec
    objs = [(o.name, o.label, o.direction) for o in spec.objectives]
    title = f"{spec.scenario.name}, {spec.rule}, robots {','.join(map(str, spec.robots))}"
    dims = [d.to_dict() for d in spec.space]
    paths = fig.save(fig.history(res.trials, objs, title), folder, "history")
    paths += fig.save(fig.slices(res.trials, dims, *objs[0][:2], title=title), folder, "slices")
    numeric = [d for d in dims if d["kind"] != "categorical"]
    if len(numeric) >= 2:
        paths += fig.save(fig.slice2d(res.trials, numeric[0], numeric[1], objs[0][0], objs[0][1], objs[0][2],
                                      title=title), folder, "slice2d")
    if len(objs) >= 2:
        front = [c["number"] for c in select(tuner, len(res.trials), res.budget)]
        paths += fig.save(fig.pareto(res.trials, objs[0], objs[1], front, title=title), folder, "pareto")
    if res.importances:
        first = next(iter(res.importances.values()))
        paths += fig.save(fig.importances(first, f"Importance for {objs[0][1]} (PED-ANOVA)"), folder,
                          "importances")
    return paths
