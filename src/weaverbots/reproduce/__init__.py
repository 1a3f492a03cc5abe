"""Reproduce the paper: run its study, draw its figures, judge its claims.

``weaverbots reproduce --out DIR`` (or :func:`reproduce`) runs every context of
:mod:`~weaverbots.reproduce.study` (the readings ``leaf``, ``shuffled`` and an
ensemble of fixed random orders; a perturbation of each reconstructed
parameter; other root seeds) through the results stores in ``DIR``, judges
every claim of :data:`~weaverbots.reproduce.claims.CLAIMS` in every context
with the tests of :mod:`~weaverbots.reproduce.stats`, and writes
``report.md``, ``report.html``, ``claims.json``, ``points.csv`` and the figures.
``DIR`` must be new, empty, or a folder reproduce wrote before with the same
settings (its mark, :mod:`weaverbots.study_folder`): anything else is refused
before anything is written.

:func:`evaluate_claims` judges the claims at one parameter set (what a tuner
needs to score a candidate reconstruction).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from .claims import CLAIMS
from .grades import HOLDS, Verdict
from .study import Context, StudyPlan, study_points

__all__ = ["reproduce", "evaluate_claims", "claim_score", "StudyResult", "StudyPlan", "CLAIMS"]


@dataclass
class StudyResult:
    """What a reproduction run produced.

    Attributes
    ----------
    out : Path
        The study's folder.
    points : pandas.DataFrame
        One row per point run (all seeds).
    long : pandas.DataFrame
        One row per (context, part of a claim, point).
    contexts : list of Context
        Every reading, perturbation and seed the claims were judged in.
    verdicts : dict
        Context key -> list of Verdict, in the order of
        :data:`~weaverbots.reproduce.claims.CLAIMS`.
    across : list of ClaimAcross
        Each claim across the readings, the fixed orders and the seeds.
    overrides : dict
        The what-if parameters applied to every point (``--set``).
    figures : dict
        Figure name -> the files written.
    timings : dict
        Stage -> seconds.
    wall_time : float
        Seconds the run took.
    computed, reused : int
        Points computed by this run, and read back from the stores.
    digest : str
        A digest of the numbers and code the verdicts come from (see :func:`digest`).
    """

    out: Path
    points: object
    long: object
    contexts: list
    verdicts: dict
    across: list
    overrides: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    wall_time: float = 0.0
    computed: int = 0
    reused: int = 0
    digest: str = ""


#: Columns the claims read, kept in the long table.
_LONG_COLS = ("scenario", "rule", "robots", "alpha", "ke_base", "capacity", "w_time", "time_limit", "layout",
              "layout_seed", "successes", "trials", "completion_rate", "ci_low", "ci_high", "time_mean",
              "time_std", "seed", "params")


#: Root seeds a reproduction runs besides ``--seed``: ``seed + 1 .. seed + SEED_OFFSETS``.
SEED_OFFSETS = 2


def study_key(trials: int, seed: int, overrides: dict, plan: StudyPlan) -> dict:
    """The settings that make a reproduction one study (its folder's key, :mod:`weaverbots.study_folder`)."""
    from dataclasses import asdict

    return {"trials": trials, "seed": seed, "set": dict(overrides), "plan": asdict(plan)}


def _store_for(out: Path, offset: int) -> Path:
    return out / "store" if offset == 0 else out / f"store-seed+{offset}"


def run_entries(entries_by_seed: dict, trials: int, seed: int, out: Path | None, workers=None, scheduler=None,
                engine=None, progress=None):
    """Run every entry's point once per root seed; return (points, long table)."""
    import pandas as pd

    from ..experiments import Point, run_sweep

    frames, longs = [], []
    for offset, entries in sorted(entries_by_seed.items()):
        index: dict[str, int] = {}
        by_obj: dict[int, int] = {}  # the same Params object (shared by contexts): one canonical text
        pts = []
        idx = []
        for e in entries:
            i = by_obj.get(id(e.params))
            if i is None:
                ident = e.params.canonical_json()
                if ident not in index:
                    index[ident] = len(pts)
                    pts.append(Point(e.scenario, e.params))
                i = by_obj[id(e.params)] = index[ident]
            idx.append(i)
        df = run_sweep(pts, trials, seed + offset, store=None if out is None else _store_for(out, offset),
                       workers=workers, scheduler=scheduler, engine=engine, progress=progress,
                       command=["reproduce"])
        frames.append(df)
        long = df.iloc[idx][list(_LONG_COLS)].reset_index(drop=True)
        long.insert(0, "part", [e.part for e in entries])
        long.insert(0, "context", [e.context for e in entries])
        longs.append(long)
    return pd.concat(frames, ignore_index=True), pd.concat(longs, ignore_index=True)


def evaluate_contexts(long) -> dict[str, list[Verdict]]:
    """Every claim's verdict in every context of a long table."""
    from .claims import evaluate
    from .tables import by_context

    return {key: evaluate(t) for key, t in by_context(long).items()}


def digest(long) -> str:
    """A digest of everything the verdicts depend on: the long table's numbers
    and the code that judges them. Equal digests give equal verdicts."""
    import hashlib

    import pandas as pd

    from .tables import COLUMNS

    h = hashlib.sha256()
    here = Path(__file__).parent
    for path in (*(here / f"{m}.py" for m in ("claims", "checks", "grades", "tables", "stats", "bootstrap")),
                 here.parent / "statistics.py"):
        h.update(path.read_bytes())
    cols = ["context", "part", "scenario", "rule", *COLUMNS]
    h.update(pd.util.hash_pandas_object(long[cols], index=False).to_numpy().tobytes())
    return h.hexdigest()


def _cached_verdicts(out: Path, key: str, contexts) -> dict[str, list[Verdict]] | None:
    """The verdicts a previous run wrote to ``claims.json``, if it judged the same numbers.

    A file that is not as a run wrote it (edited by hand, a context lost, not
    JSON) is not used: the claims are judged again and the file is written
    anew, and a warning says so. A file of other numbers (or of a version
    before the digest of its verdicts) is judged again without a word.
    """
    import warnings

    from .report import contexts_digest

    path = out / "claims.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
        if data.get("digest") != key or "contexts_digest" not in data:
            return None
        saved = data["contexts"]
        if data["contexts_digest"] != contexts_digest(saved):
            raise ValueError("its verdicts were changed since they were written")
        want = [c.key for c in contexts]
        if sorted(saved) != sorted(want):
            raise ValueError(f"it holds the contexts {', '.join(sorted(saved))[:80]}, not this plan's")
        verdicts = {ctx: [Verdict(**v) for v in saved[ctx]] for ctx in want}
        if any(len(vs) != len(CLAIMS) for vs in verdicts.values()):
            raise ValueError(f"a context does not hold all {len(CLAIMS)} claims")
        return verdicts
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        warnings.warn(f"{str(path)!r} is not as weaverbots reproduce wrote it ({' '.join(str(exc).split())[:120]}): "
                      "the claims were judged again and the file written anew", stacklevel=3)
        return None


def reproduce(out: str | Path, trials: int = 500, seed: int = 0, *, quick: bool = False,
              overrides: dict[str, Any] | None = None, workers: int | None = None, scheduler: str | None = None,
              engine: str | None = None, progress: Callable | None = None, plan: StudyPlan | None = None,
              draw: bool = True) -> StudyResult:
    """Run the whole study and write figures, report, ``claims.json`` and ``points.csv`` into ``out``.

    Parameters
    ----------
    out : path
        Folder for the outputs and the results stores (``store`` for the root
        seed, ``store-seed+K`` for the stability seeds).
    trials : int
        Trials per point (the paper: 500).
    seed : int
        Root seed.
    quick : bool
        A small plan (fewer robot counts, orders and perturbations) for tests.
    overrides : dict, optional
        What-if: parameters applied to every point (``--set name=value``).
    workers, scheduler, engine, progress
        As for :func:`weaverbots.experiments.run_sweep`.
    plan : StudyPlan, optional
        Overrides the plan ``quick`` picks.
    draw : bool
        Draw the figures (the report needs them; False for a numbers-only run).
    """
    from ..checks import check_seed, check_trials
    from ..errors import ParameterError
    from ..limits import MAX_INT
    from ..study_folder import claim
    from . import figures, readings, report
    from .study import check_overrides

    t0 = time.perf_counter()
    trials, seed = check_trials(trials), check_seed(seed)
    if seed > MAX_INT - SEED_OFFSETS:  # the stability seeds seed + 1, seed + 2 must be seeds too
        raise ParameterError("seed", seed, f"allowed: at most {MAX_INT - SEED_OFFSETS} (reproduce also runs "
                                           f"the root seeds --seed + 1 .. + {SEED_OFFSETS})")
    overrides = check_overrides(overrides or {})
    out = Path(out)
    plan = plan or (StudyPlan.quick() if quick else StudyPlan())
    # a new or empty folder, or one reproduce wrote with these settings: never a user's
    # own folder, another study's or a sweep's store folder, whose files it would mix with or replace
    stores = ["store", *(f"store-seed+{k}" for k in range(1, SEED_OFFSETS + 1))]
    study = claim(out, "reproduce", study_key(trials, seed, overrides, plan), outputs=report.output_names(plan),
                  folders=stores)
    if study.legacy and (out / "claims.json").is_file():
        _check_legacy(study, out / "claims.json", trials, seed, overrides)
    study.create()  # the mark first, so that a run interrupted before its report is recognised on resume
    sp = study_points(plan, overrides)
    timings = {}
    points, long = run_entries(sp.by_seed(), trials, seed, out, workers, scheduler, engine, progress)
    timings["simulation"] = time.perf_counter() - t0
    # The figures drawn from the numbers alone start now, in worker processes,
    # beside the claims; "figures" is the time they add after the claims.
    t = time.perf_counter()
    drawer = figures.start_figures(out, long, plan) if draw else None
    early = time.perf_counter() - t
    try:
        t = time.perf_counter()
        key = digest(long)
        # a rerun on the same numbers reads its verdicts back instead of judging again
        verdicts = _cached_verdicts(out, key, sp.contexts) or evaluate_contexts(long)
        acr = readings.across(verdicts, sp.contexts, seed)
        timings["claims"] = time.perf_counter() - t
        result = StudyResult(out, points, long, sp.contexts, verdicts, acr, overrides, timings=timings,
                             computed=int((~points.reused).sum()), reused=int(points.reused.sum()), digest=key)
        t = time.perf_counter()
        if drawer is not None:
            result.figures = figures.finish_figures(drawer, result, plan)
        timings["figures"] = early + time.perf_counter() - t
    finally:
        if drawer is not None:
            drawer.close()
    t = time.perf_counter()
    result.wall_time = time.perf_counter() - t0
    report.write_outputs(result, plan, trials=trials, seed=seed, quick=quick)
    timings["report"] = time.perf_counter() - t
    result.wall_time = time.perf_counter() - t0
    return result


def _check_legacy(study, path: Path, trials: int, seed: int, overrides: dict) -> None:
    """A folder from before marks: its claims.json's settings must be these (else refused, unread)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        theirs = {"trials": data["trials"], "seed": data["seed"], "set": data.get("overrides", {})}
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return  # not readable as it was written: judged again (see _cached_verdicts)
    ours = {"trials": trials, "seed": seed, "set": dict(overrides)}
    if json.loads(json.dumps(theirs)) != json.loads(json.dumps(ours)):
        raise study.other_settings(theirs, ours)


def evaluate_claims(overrides: dict[str, Any] | None = None, seed: int = 0, trials: int = 500, *,
                    layout: str = "leaf", layout_seed: int = 0, quick: bool = True, workers: int | None = None,
                    engine: str | None = None) -> list[Verdict]:
    """The verdict of every claim at one parameter set, computed now (no store).

    Parameters
    ----------
    overrides : dict, optional
        Parameters applied to every point (as ``reproduce --set``), e.g. a
        candidate reconstruction ``{"w_time": 120, "capacity": 4}``.
    seed, trials : int
        Root seed and trials per point.
    layout, layout_seed : str, int
        The reading: ``leaf``, ``shuffled`` or ``fixed`` (with its order's seed).
    quick : bool
        The coarse grid of :meth:`StudyPlan.quick` (True) or the full grid.
    workers : int, optional
        Local workers (default: all cores); never changes the numbers.
    engine : str, optional
        ``fast`` or ``reference``; outcomes are the same.

    Returns
    -------
    list of Verdict
        In the order of :data:`~weaverbots.reproduce.claims.CLAIMS`; each has
        ``verdict`` (holds / partly holds / does not hold / inconclusive / not tested),
        ``summary`` and ``numbers`` (the estimates with their intervals).
        :func:`claim_score` turns it into a number.
    """
    from .study import check_overrides, context_entries

    overrides = check_overrides(overrides or {})
    plan = StudyPlan.quick() if quick else StudyPlan()
    ctx = Context("candidate", "reading", layout, layout_seed=layout_seed, grid="full")
    _, long = run_entries({0: context_entries(ctx, plan, overrides)}, trials, seed, None, workers, None, engine)
    return evaluate_contexts(long)["candidate"]


def claim_score(verdicts: list[Verdict], partly: float = 0.5) -> float:
    """Claims that hold, plus ``partly`` for each that partly holds (an
    inconclusive claim, like one that does not hold, scores nothing: the
    data did not show it).

    Parameters
    ----------
    verdicts : list of Verdict
        As :func:`evaluate_claims` returns them.
    partly : float
        The score of a claim that partly holds.
    """
    from .grades import PARTLY

    return sum(1.0 if v.verdict == HOLDS else partly if v.verdict == PARTLY else 0.0 for v in verdicts)
