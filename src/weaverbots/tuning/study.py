"""The Optuna study of a tuning run: what to evaluate next, and the record of what was.

How a study proceeds, and why it resumes exactly:

* Evaluations are asked in **batches** of a fixed size (``batch``, never the
  number of workers), each batch run as one sweep, then recorded. So the
  answer never depends on the workers or the backend.
* The suggestion for trial ``n`` is a function of the root seed, ``n`` and
  the trials before it only: it is asked from an in-memory copy of the study
  holding the recorded trials before its batch (plus, as TPE's "constant
  liar", the batch's earlier asks), with a sampler seeded from
  :func:`sampler_seed` ``(seed, n)``.
* The record (Optuna's own storage, beside the results store) holds finished
  trials only, each written in one transaction (``Study.add_trial``). A run
  killed anywhere leaves a prefix of the trials; the rerun recomputes the
  interrupted batch's suggestions (identical, by the two points above), checks
  them against the ones recorded, gets the batch's points back from the
  results store, and records the rest. No trial is ever left half-written or
  "running" in the record.

The record is SQLite (:class:`optuna.storages.RDBStorage`), not Optuna's
journal file: SQLite commits each trial atomically and survives a torn write
(``kill -9`` or a power cut mid-commit rolls back to the last trial), while a
journal line torn by a crash and followed by a later append makes the whole
journal unreadable.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import logging
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ..errors import ParameterError, WeaverbotsError
from ..experiments import Point
from ..params import Params
from ..rules import code_identity
from ..scenarios import Scenario, load_scenario
from .objectives import Objective, parse_objectives
from .space import Dimension, check_space, parse_space

#: File of the study's record inside ``--out``.
STUDY_FILE = "study.sqlite3"
#: Default evaluations per batch: a batch is one sweep, asked and recorded together.
BATCH = 8


class StudyError(WeaverbotsError):
    """A study record that does not belong to this run, or cannot be read."""


def derived_seed(purpose: str, seed: int, *more: int) -> int:
    """A 32-bit seed derived from the root seed (BLAKE2b of ``purpose:seed:more``).

    ``sampler`` seeds trial ``n``'s suggestion; ``confirm`` is the root seed of
    the confirmation trials (fresh trials, never the ones the study saw).
    """
    text = ":".join(["weaverbots.tuning", purpose, str(int(seed)), *(str(int(m)) for m in more)])
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=4).digest(), "little")


def sampler_seed(seed: int, n: int, stream: str = "") -> int:
    """The seed of the sampler that suggests trial ``n`` (of the study ``stream``, if several share a seed)."""
    return derived_seed(f"sampler:{stream}" if stream else "sampler", seed, n)


def confirm_seed(seed: int) -> int:
    """The root seed of the confirmation trials of a study with root ``seed``.

    Parameters
    ----------
    seed : int
        The study's root seed.
    """
    return derived_seed("confirm", seed)


@dataclass(frozen=True)
class TuneSpec:
    """Everything that defines a study (all but its budget, which may grow).

    Attributes
    ----------
    scenario : Scenario
    rule : str
    robots : tuple of int
        A candidate is evaluated at each count; its objective is the mean.
    space : tuple of Dimension
    fixed : dict
        Parameters set for every evaluation (``--set``).
    objectives : tuple of Objective
        One (TPE) or several (TPE multi-objective, a Pareto front).
    trials, seed : int
        Trials per evaluation and root seed (the results store's).
    batch : int
        Evaluations per batch.
    over : tuple of (name, values)
        Parameters a candidate is averaged over, besides the robot counts
        (e.g. ``(("layout_seed", (1, 2, 3)),)`` for several random orders).
    stream : str
        Names the study's own sampler seeds when several studies share a root
        seed (the conjecture's environments), so that they do not all start
        from the same random candidates.
    """

    scenario: Scenario
    rule: str
    robots: tuple[int, ...]
    space: tuple[Dimension, ...]
    fixed: Mapping[str, Any]
    objectives: tuple[Objective, ...]
    trials: int
    seed: int
    batch: int = BATCH
    over: tuple[tuple[str, tuple], ...] = ()
    stream: str = ""

    def params(self, values: Mapping[str, Any], robots: int | None = None, **extra: Any) -> Params:
        """The parameters of a candidate at one robot count.

        Parameters
        ----------
        values : mapping of str to value
            The candidate's tuned parameters.
        robots : int, optional
            The robot count (default: the study's first).
        **extra
            More parameters (an ``over`` value).
        """
        return self.scenario.params(rule=self.rule, robots=self.robots[0] if robots is None else robots,
                                    **self.fixed, **extra, **values)

    def points(self, values: Mapping[str, Any]) -> list[Point]:
        """A candidate's points: robot counts x each ``over`` list.

        Parameters
        ----------
        values : mapping of str to value
            The candidate's tuned parameters.
        """
        names = [n for n, _ in self.over]
        out = []
        for robots, *vals in itertools.product(self.robots, *(v for _, v in self.over)):
            out.append(Point(self.scenario.name, self.params(values, robots, **dict(zip(names, vals)))))
        return out

    def distributions(self) -> dict:
        """Optuna's distribution of every tuned parameter, by name."""
        return {d.name: d.distribution() for d in self.space}

    def record(self) -> dict[str, Any]:
        """JSON-ready: what a rerun must match to continue this study."""
        # The scenario's own settings, not the resolved defaults: a parameter
        # added to the model later must not make every recorded study foreign.
        units = {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in self.scenario.overrides.items()}
        return {
            "scheme": 1,  # how suggestions are derived (module docstring); bump if it changes
            "scenario": self.scenario.name,
            "scenario_params": units,
            "rule": self.rule,
            "robots": list(self.robots),
            "space": [d.to_dict() for d in self.space],
            "fixed": {k: list(v) if isinstance(v, tuple) else v for k, v in self.fixed.items()},
            "objectives": [o.name for o in self.objectives],
            "trials": self.trials,
            "seed": self.seed,
            "batch": self.batch,
            "over": [[n, list(v)] for n, v in self.over],
            **({"stream": self.stream} if self.stream else {}),
            # a user's rule's code (weaverbots' own rules: none, as ever): an edited plugin is another study
            **({"rule_code": code} if (code := code_identity(self.rule)) else {}),
        }


def make_spec(scenario: str | Scenario, rule: str, robots: Any, space: Sequence[str] | Sequence[Dimension],
              *, sets: Mapping[str, Any] | None = None, objectives: Sequence[str] | str = "rate",
              trials: int = 500, seed: int = 0, batch: int = BATCH,
              over: Mapping[str, Sequence[Any]] | None = None, stream: str = "") -> TuneSpec:
    """A checked :class:`TuneSpec` from loose inputs; every mistake is a :class:`ParameterError`.

    Parameters
    ----------
    scenario : str or Scenario
        Built-in name, scenario file, or a scenario.
    rule : str
        The decision rule tuned.
    robots : int, str or list of int
        Robot counts (a spec such as ``"8,12"`` too).
    space : sequence of str or Dimension
        What is tuned (:func:`~weaverbots.tuning.space.parse_space`).
    sets : mapping, optional
        Fixed parameters.
    objectives : str or sequence of str
        ``rate``, ``time``, ``restricted-time``.
    trials, seed : int
        Trials per evaluation and root seed.
    batch : int
        Evaluations asked and run together.
    over : mapping, optional
        Parameters each candidate is averaged over.
    stream : str
        Names this study's suggestions apart when several studies share a seed.
    """
    from ..experiments import parse_robots
    from ..checks import check_seed, check_trials

    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    counts = tuple(dict.fromkeys(parse_robots(robots)))
    dims = parse_space(space)
    fixed = dict(sets or {})
    for name in ("rule", "robots"):
        if name in fixed:
            raise ParameterError(name, fixed[name], f"set it with --{name}, not --set")
    if "state_units" in fixed:
        fixed["state_units"] = list(fixed["state_units"])
    objs = parse_objectives(objectives)
    trials = check_trials(trials)
    seed = check_seed(seed)
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ParameterError("batch", batch, "allowed: a positive integer (evaluations asked together)")
    over_items = tuple((n, tuple(v)) for n, v in (over or {}).items())
    for n, v in over_items:
        if not v:
            raise ParameterError(n, list(v), "an empty list to average over")
    base = scen.params(rule=rule, robots=counts[0], **fixed,
                       **{n: v[0] for n, v in over_items})
    check_space(dims, base, {**fixed, **dict(over_items)})
    spec = TuneSpec(scen, rule, counts, dims, fixed, objs, trials, seed, batch, over_items, str(stream))
    for values in _corners(dims):  # every count and average-over value, at the space's corners
        spec.points(values)
    return spec


def _corners(dims: Sequence[Dimension]):
    for d in dims:
        for v in (d.choices if d.kind == "categorical" else (d.low, d.high)):
            yield {e.name: (v if e is d else (e.choices[0] if e.kind == "categorical" else e.low)) for e in dims}


@dataclass
class Candidate:
    """One asked evaluation: its trial number and parameter values."""

    number: int
    values: dict[str, Any]
    points: list[Point] = field(default_factory=list)


@contextlib.contextmanager
def quiet_optuna():
    """Optuna's per-trial log lines and experimental-feature warnings off, for the duration."""
    import optuna

    logger = logging.getLogger("optuna")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            # Said whenever a target is given; ours is signed on purpose (run.importances).
            warnings.filterwarnings("ignore", message="PedAnovaImportanceEvaluator computes")
            yield
    finally:
        logger.setLevel(level)


#: The tables of Optuna's record, with columns this package reads (a file without them is another program's).
RECORD_TABLES = {"studies": {"study_id", "study_name"}, "trials": {"trial_id", "number", "study_id", "state"},
                 "version_info": {"schema_version"}}


def check_record(path: Path) -> None:
    """Refuse, reading it only, a ``study.sqlite3`` that is not an Optuna record (or an empty database).

    Another program's database, or one whose ``studies`` table has another
    shape, would be written into (or crash Optuna) otherwise.
    """
    import sqlite3

    if not path.exists():
        return
    allowed = ("allowed: the record the study wrote there, or a new --out (move the file aside: "
               "a rerun records the study again from its results store)")
    try:
        with open(path, "rb") as fh:
            head = fh.read(16)
    except OSError as exc:
        raise StudyError(f"out: {str(path)!r} cannot be read ({exc.strerror or exc}); {allowed}") from None
    if not head:
        return  # an empty file: a record begun and never written
    if head != b"SQLite format 3\x00":
        raise StudyError(f"out: {str(path)!r} is not a study record (not an SQLite database); nothing was "
                         f"written; {allowed}")
    try:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
        try:
            names = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
            columns = {t: {r[1] for r in con.execute(f'PRAGMA table_info("{t}")')} for t in names}
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise StudyError(f"out: {str(path)!r} is not a readable study record ({' '.join(str(exc).split())}); "
                         f"nothing was written; {allowed}") from None
    if not names:
        return  # an empty database: Optuna makes its tables
    for table, needed in RECORD_TABLES.items():
        if not needed <= columns.get(table, set()):
            what = (f"its {table} table has the columns {', '.join(sorted(columns[table]))}" if table in columns
                    else f"it has no {table} table (tables: {', '.join(sorted(names))[:80]})")
            raise StudyError(f"out: {str(path)!r} is not a study record ({what}: another program's "
                             f"database?); nothing was written; {allowed}")


def open_storage(out: Path | None):
    """The study's record: SQLite in ``out`` (see the module docstring), or in memory.

    The path goes into the storage URL quoted: a folder named ``mine?v=1``
    or ``t%41`` is that folder, never a query or an escape.
    """
    import urllib.parse

    import optuna

    if out is None:
        return optuna.storages.InMemoryStorage()
    path = (Path(out) / STUDY_FILE).resolve()
    check_record(path)
    try:
        return optuna.storages.RDBStorage("sqlite:///" + urllib.parse.quote(str(path), safe="/"))
    except Exception as exc:  # sqlalchemy's errors: a damaged or foreign file
        raise StudyError(f"out: {str(path)!r} is not a readable study record ({type(exc).__name__}); "
                         "allowed: a folder written by weaverbots tune, or a new one") from None


class Tuner:
    """One study: asks batches of candidates and records their evaluations.

    Parameters
    ----------
    spec : TuneSpec
    storage : optuna storage
        Where the record lives (:func:`open_storage`); several tuners may share one.
    name : str
        The study's name in ``storage``.

    Raises
    ------
    StudyError
        When ``storage`` holds a study of that name with another spec.
    """

    def __init__(self, spec: TuneSpec, storage, name: str = "tune") -> None:
        import optuna

        self.spec = spec
        self.name = name
        directions = [o.direction for o in spec.objectives]
        record = spec.record()
        with quiet_optuna():
            existing = {s.study_name: s for s in optuna.get_all_study_summaries(storage, include_best_trial=False)}
            if name in existing:
                got = existing[name].user_attrs.get("spec")
                if got is not None and got != json.loads(json.dumps(record)):
                    diff = sorted(k for k in record if got.get(k) != json.loads(json.dumps(record[k])))
                    raise StudyError(f"out: the study there was run with other settings ({', '.join(diff)}); "
                                     "allowed: the same settings (only --budget may change), or a new --out")
            self.study = optuna.create_study(storage=storage, study_name=name, directions=directions,
                                             load_if_exists=True)
            if self.study.user_attrs.get("spec") is None:
                self.study.set_user_attr("spec", record)

    def recorded(self):
        """The recorded trials, in number order."""
        return self.study.get_trials(deepcopy=False)

    def _sampler(self, n: int):
        import optuna

        stream = getattr(self.spec, "stream", "")
        return optuna.samplers.TPESampler(seed=sampler_seed(self.spec.seed, n, stream), n_startup_trials=self.spec.batch,
                                          multivariate=True, constant_liar=True)

    def next_batch(self, budget: int) -> list[Candidate]:
        """The candidates of the next batch not yet recorded (empty once ``budget`` trials are).

        Parameters
        ----------
        budget : int
            The study's evaluations in all.
        """
        import optuna

        trials = self.recorded()
        m = len(trials)
        if m >= budget:
            return []
        start = (m // self.spec.batch) * self.spec.batch
        end = min(start + self.spec.batch, budget)
        dists = self.spec.distributions()
        out = []
        with quiet_optuna():
            mem = optuna.create_study(directions=[o.direction for o in self.spec.objectives])
            mem.add_trials(trials[:start])
            for n in range(start, end):
                mem.sampler = self._sampler(n)
                values = dict(mem.ask(dists).params)
                if n < m:
                    if dict(trials[n].params) != values:
                        raise StudyError(f"out: trial {n} in the study record has parameters {trials[n].params}, "
                                         f"but this version suggests {values}; allowed: a new --out")
                    continue
                out.append(Candidate(n, values, self.spec.points(values)))
        return out

    def tell(self, cand: Candidate, rows: Sequence[Mapping[str, Any]], extra: Mapping[str, Any] | None = None) -> None:
        """Record a candidate's evaluation (its points' result rows), in one transaction.

        ``extra`` is kept with the trial (JSON-ready user attributes).

        Parameters
        ----------
        cand : Candidate
            The evaluated candidate (from :meth:`next_batch`).
        rows : sequence of mapping
            Result rows of its points.
        extra : mapping, optional
            JSON-ready attributes kept with the trial.
        """
        import optuna
        from optuna.trial import TrialState, create_trial

        if len(self.recorded()) != cand.number:
            raise StudyError(f"out: the study record changed under this run (expected trial {cand.number} next); "
                             "allowed: one tune run per --out at a time")
        ests = [o.estimate(rows) for o in self.spec.objectives]
        attrs = {"points": len(rows)}
        for o, e in zip(self.spec.objectives, ests):
            attrs[f"{o.name}_se"] = None if math.isnan(e.se) else e.se
        attrs["successes"] = sum(int(r.get("successes", 0)) for r in rows)
        attrs["trials"] = sum(int(r.get("trials", 0)) for r in rows)
        attrs.update(extra or {})
        values = [e.value for e in ests]
        ok = all(math.isfinite(v) for v in values)
        with quiet_optuna():
            self.study.add_trial(create_trial(
                state=TrialState.COMPLETE if ok else TrialState.FAIL,
                values=values if ok else None, params=cand.values,
                distributions=self.spec.distributions(), user_attrs=attrs))

    def frame(self):
        """Every recorded trial as a DataFrame: number, state, parameters, objective values."""
        import pandas as pd

        rows = []
        for t in self.recorded():
            r = {"number": t.number, "state": t.state.name.lower()}
            r.update(t.params)
            for i, o in enumerate(self.spec.objectives):
                r[o.name] = t.values[i] if t.values is not None else math.nan
                r[f"{o.name}_se"] = t.user_attrs.get(f"{o.name}_se")
            r["successes"] = t.user_attrs.get("successes")
            r["trials"] = t.user_attrs.get("trials")
            rows.append(r)
        cols = ["number", "state", *(d.name for d in self.spec.space),
                *(c for o in self.spec.objectives for c in (o.name, f"{o.name}_se")), "successes", "trials"]
        return pd.DataFrame(rows, columns=cols)


def evaluate(point_lists: Sequence[Sequence[Point]], trials: int, seed: int, *, store=None,
             workers: int | None = None, scheduler: Any = None, engine: str | None = None,
             command: Any = None) -> list[list[dict]]:
    """Run several candidates' points as one sweep; each candidate's result rows, in order.

    Points shared by candidates (the same parameters asked twice) run once.
    """
    from ..experiments import run_sweep

    unique: dict[tuple[str, str], int] = {}
    points: list[Point] = []
    for pts in point_lists:
        for p in pts:
            key = (p.scenario, p.identity)
            if key not in unique:
                unique[key] = len(points)
                points.append(p)
    if not points:
        return [[] for _ in point_lists]
    df = run_sweep(points, trials, seed, store=store, workers=workers, scheduler=scheduler, engine=engine,
                   command=command)
    rows = df.to_dict(orient="records")
    return [[rows[unique[(p.scenario, p.identity)]] for p in pts] for pts in point_lists]


def run_tuners(tuners: Sequence[Tuner], budget: int, *, store=None, workers: int | None = None,
               scheduler: Any = None, engine: str | None = None, command: Any = None,
               progress: Callable[[int, int], None] | None = None) -> int:
    """Run studies to ``budget`` trials each, a batch of every unfinished study per sweep.

    All tuners must share trials and seed (one results store). Returns the
    number of trials recorded by this call. ``progress(recorded, total)`` is
    called after every batch.

    Parameters
    ----------
    tuners : sequence of Tuner
        The studies, of one trial count and seed.
    budget : int
        Evaluations per study.
    store : ResultStore, optional
        Where the evaluations' points are kept.
    workers, scheduler, engine
        As for :func:`weaverbots.experiments.run_sweep`.
    command : JSON-ready, optional
        The command line for the store's manifest.
    progress : callable, optional
        ``progress(recorded, total)``, called after every batch.
    """
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ParameterError("budget", budget, "allowed: a positive integer (evaluations)")
    keys = {(t.spec.trials, t.spec.seed) for t in tuners}
    if len(keys) > 1:
        raise ParameterError("tuners", sorted(keys), "allowed: studies of one trial count and seed")
    if not tuners:
        return 0
    trials, seed = next(iter(keys))
    told = 0
    total = budget * len(tuners)
    while True:
        work = [(t, t.next_batch(budget)) for t in tuners]
        work = [(t, c) for t, c in work if c]
        if not work:
            return told
        flat = [(t, c) for t, cands in work for c in cands]
        results = evaluate([c.points for _, c in flat], trials, seed, store=store, workers=workers,
                           scheduler=scheduler, engine=engine, command=command)
        for (t, c), rows in zip(flat, results):
            t.tell(c, rows)
            told += 1
        if progress is not None:
            progress(sum(min(len(t.recorded()), budget) for t in tuners), total)
