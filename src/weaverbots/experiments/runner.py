"""The sweep runner: points in, one tidy row per point out, stored as each finishes.

For every point the runner computes (or takes from the store) the measures of
MODEL.md section 6 and builds its row (:mod:`weaverbots.results`): every
parameter by its MODEL.md name, ``params`` as a dict, the scenario's name,
the root ``seed``, the point's own ``point_seed``, the dynamics version, the
engine and the package version. A stored row is reused only if it was
computed under the current dynamics version (:mod:`weaverbots.dynamics`);
the store's side of a sweep is :class:`~weaverbots.experiments.keeper.StoreKeeper`.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from .. import dynamics as _dynamics
from ..checks import check_chunk_trials, check_seed, check_trials, check_workers
from ..measures import summarise
from ..model import TrialBatch
from ..results import result_row, row_from_stored, rows_to_dataframe, store_record
from ..rng import point_seed
from ..rules import store_key
from ..rules.plugins import plugins_for, specs as plugin_specs
from .. import storage
from ..storage import now
from . import keeper as _keeper
from .execution import (CHUNK_TRIALS, Chunk, check_cluster, choose_backend, connect, pack, run_dask,
                        run_local, send_rules, split_trials)
from .grid import Grid, as_points

class StaleRowsWarning(UserWarning):
    """Points of a sweep stored under another dynamics version only: computed again."""


@dataclass(frozen=True)
class SweepProgress:
    """How far a sweep has come, passed to a ``progress`` callable.

    Attributes
    ----------
    points_done, points_total : int
        Points finished (computed or reused) and in the grid.
    points_reused : int
        Points taken from the store instead of computed.
    trials_done, trials_total : int
        Trials computed so far and to compute in this run (reused points excluded).
    elapsed : float
        Seconds since the computation started.
    """

    points_done: int
    points_total: int
    points_reused: int
    trials_done: int
    trials_total: int
    elapsed: float


@dataclass(frozen=True)
class SweepPlan:
    """Everything a sweep needs once its inputs are checked: what to run, where, and its store.

    Attributes
    ----------
    points : tuple of Point
        The sweep's points, in the order of its rows.
    trials, seed, engine, workers, chunk_trials
        As for :func:`run_sweep`, checked.
    client : distributed.Client or None
        The Dask cluster to run on (None: here).
    progress : callable or None
        Called with a :class:`SweepProgress`.
    command, grid
        What to record in the store's manifest (the points themselves when ``grid`` is None).
    version : str
        The package version rows record.
    dynamics : int
        The dynamics version rows record and store rows must match to be reused.
    store : ResultStore or None
        The store to take points from (None: none yet, or no store).
    source : ResultStore, callable or None
        Where the keeper gets the store to write to: the store itself, a
        callable that creates it (a new store), or None (no store).
    close_store : bool
        Close the store at the end (one this sweep opened).
    """

    points: tuple
    trials: int
    seed: int
    engine: str
    workers: int
    chunk_trials: int
    client: Any = None
    progress: Callable[[SweepProgress], None] | None = None
    command: Any = None
    grid: Any = None
    version: str = ""
    dynamics: int = _dynamics.DYNAMICS_VERSION
    store: Any = None
    source: Any = None
    close_store: bool = False


def run_sweep(points: Any, trials: int = 500, seed: int = 0, *, store=None, workers: int | None = None,
              scheduler: Any = None, engine: str | None = None,
              progress: Callable[[SweepProgress], None] | None = None,
              chunk_trials: int = CHUNK_TRIALS, command: Any = None, grid: Any = None):
    """Run a sweep: the measures of every point, from the store or computed now.

    Parameters
    ----------
    points : list of Point, (name, Params) pairs or Params; or a Grid or grid mapping
        The sweep's points (see :func:`~weaverbots.experiments.grid.expand_grid`).
    trials : int
        Trials per point (MODEL.md: 500).
    seed : int
        Root seed of the run; each point's streams are keyed by
        ``point_seed_of(params, seed)``, so a point's numbers depend only on
        its parameters and this seed.
    store : str, Path or ResultStore, optional
        The results store (``--out DIR``): points already in it under the
        current dynamics version are reused (a point stored under another
        version only is computed again, with a :class:`StaleRowsWarning`);
        each new point is stored as soon as it is done.
    workers : int, optional
        Local threads (or processes for the reference engine); default all cores.
        Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster (``tcp://HOST:PORT``) instead of locally.
    engine : str, optional
        ``fast`` or ``reference``; default :data:`weaverbots.engines.DEFAULT_ENGINE`.
    progress : callable, optional
        Called with a :class:`SweepProgress` at the start and as work finishes.
    chunk_trials : int
        Largest number of trials in one task (5000).
    command, grid : optional
        What to record in the store's manifest (the command line, the grid).

    Returns
    -------
    pandas.DataFrame
        One row per point, in the order of ``points``; ``reused`` tells which
        came from the store.

    Raises
    ------
    WeaverbotsError
        For bad input, an unreachable scheduler, a damaged store or a store
        of another run; all are raised before the store is written to.
    """
    from .. import __version__
    from ..engines import DEFAULT_ENGINE, check_engine

    trials = check_trials(trials)
    seed = check_seed(seed)
    engine = check_engine(DEFAULT_ENGINE if engine is None else engine)
    workers = check_workers(workers)
    chunk_trials = check_chunk_trials(chunk_trials)
    if grid is None and isinstance(points, Grid):
        grid = points.to_dict()
    pts = tuple(as_points(points))

    own_store = store is not None and not isinstance(store, storage.ResultStore)
    meta = None
    if own_store:
        meta = storage.check_compatible(store, seed, trials)  # read-only: a wrong folder stays untouched
    elif isinstance(store, storage.ResultStore):
        if store.readonly:
            raise storage.StoreError(f"store: {str(store.folder)!r} was opened read-only; "
                                     "allowed: a store opened to write, or its folder")
        storage.check_same_run(store.folder, store.meta, seed, trials)

    client, own_client = None, False
    if scheduler is not None:
        if isinstance(scheduler, str):
            client, own_client = connect(scheduler), True
        else:
            client = scheduler
    st = source = None
    try:
        if client is not None:
            check_cluster(client)
            send_rules(client, sorted({p.params.rule for p in pts}))
        if not own_store:
            st = source = store
        elif meta is not None:
            # An existing store: opened (and checked whole) here, for the points it can give back.
            st = source = storage.open_store(store, seed, trials, version=__version__)
        else:
            # A new store: nothing in it to reuse, so the computation need not
            # wait for it. The folder is made (or refused) now; the store file
            # is created in a thread of its own, beside the computation. If
            # that fails, the folders made for it go again.
            made = storage.make_folder(store)

            def source():
                try:
                    return storage.open_store(store, seed, trials, create=True, version=__version__)
                except BaseException:
                    storage.remove_made(made)
                    raise

        plan = SweepPlan(pts, trials, seed, engine, workers, chunk_trials, client, progress, command, grid,
                         __version__, _dynamics.DYNAMICS_VERSION, st, source, close_store=own_store)
        return _run(plan)
    finally:
        if own_store and st is not None:
            st.close()  # closed already, unless the run failed before its store was kept
        if own_client:
            client.close()


def _reuse(plan: SweepPlan, identities: Sequence[str]) -> tuple[list[dict | None], dict[str, list[int]]]:
    """The rows the store gives back (None where a point is to compute), and the
    points it holds under other dynamics versions only (to compute again)."""
    rows: list[dict | None] = [None] * len(identities)
    if plan.store is None:
        return rows, {}
    stored, stale = plan.store.lookup(identities, plan.dynamics)
    for i, (p, ident) in enumerate(zip(plan.points, identities)):
        if ident in stored:
            rows[i] = row_from_stored(stored[ident], scenario=p.scenario, reused=True, params=p.params.to_dict())
    if stale:
        versions = sorted({v for vs in stale.values() for v in vs})
        warnings.warn(f"{len(stale)} point{'s' if len(stale) > 1 else ''} of this sweep "
                      f"{'are' if len(stale) > 1 else 'is'} stored in {str(plan.store.folder)!r} under dynamics "
                      f"version {', '.join(map(str, versions))} only, not this package's {plan.dynamics}: "
                      "computed again (the old rows stay in the store, marked with their version)",
                      StaleRowsWarning, stacklevel=4)
    return rows, stale


def _run(plan: SweepPlan):
    """The sweep itself: stored rows taken, the rest computed, stored and reported; the DataFrame."""
    identities = [p.identity for p in plan.points]
    # The store's keys: a user's rule's code too (the seeds: its identity alone)
    keys = [store_key(ident, p.params.rule) for p, ident in zip(plan.points, identities)]
    rows, _ = _reuse(plan, keys)
    todo = _to_compute(identities, rows)
    keeper = _keeper_for(plan, identities, points_reused=len(rows) - sum(map(len, todo.values())))
    status = "failed"  # until it completes, or is interrupted
    results = None
    try:
        collector = _Collector(plan, identities, keys, rows, todo, keeper)
        results = _execute(plan, _chunks(plan, todo), tick=None if keeper is None else _keeper.COMMIT_INTERVAL)
        for finished_together in results:
            collector.take(finished_together)
        status = "complete"
        if keeper is not None:
            keeper.end(status)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM turned into one by the command line
        status = "interrupted"
        raise
    finally:
        _wind_up(results, keeper, status)
    return rows_to_dataframe(rows)


def _to_compute(identities: Sequence[str], rows: Sequence[dict | None]) -> dict[str, list[int]]:
    """Each point to compute, with the indices of its rows: two labels of one point share its computation."""
    todo: dict[str, list[int]] = {}
    for i, ident in enumerate(identities):
        if rows[i] is None:
            todo.setdefault(ident, []).append(i)
    return todo


def _keeper_for(plan: SweepPlan, identities: Sequence[str], points_reused: int) -> _keeper.StoreKeeper | None:
    """The store's keeper (opening the store beside the computation), or None without a store."""
    if plan.source is None:
        return None
    from ..storage import RawJSON

    grid = plan.grid
    if grid is None:
        # The points themselves; their identities are canonical JSON already.
        grid = RawJSON("[" + ",".join(f'{{"scenario":{json.dumps(p.scenario)},"params":{i}}}'
                                      for p, i in zip(plan.points, identities)) + "]")
    return _keeper.StoreKeeper(plan.source, dict(
        command=plan.command if plan.command is not None else sys.argv, grid=grid, engine=plan.engine,
        version=plan.version, points_total=len(plan.points), points_reused=points_reused), close=plan.close_store)


def _chunks(plan: SweepPlan, todo: Mapping[str, list[int]]) -> list[Chunk]:
    """Every point to compute, cut into chunks (see :func:`~weaverbots.experiments.execution.split_trials`)."""
    pieces = split_trials(plan.trials, plan.chunk_trials)
    whole = len(pieces) == 1
    chunks: list[Chunk] = []
    for ident, idxs in todo.items():
        params = plan.points[idxs[0]].params
        # The point's seed, computed once here: the rows, the store, the Dask
        # keys and the engine's streams (each chunk hands it to the engine,
        # which checks it is this point's) all take it from this one place.
        ps = point_seed(ident, plan.seed)
        chunks.extend(Chunk(idxs[0], params, plan.seed, first, n, ps, whole) for first, n in pieces)
    return chunks


def _execute(plan: SweepPlan, chunks: Sequence[Chunk], tick: float | None):
    """Start the chunks on the sweep's backend; an iterator of the ``(chunk, result)`` pairs that finish together."""
    client = plan.client
    used_rules = sorted({c.params.rule for c in chunks})
    backend = choose_backend(plan.engine, plan.workers, client, used_rules)
    parallelism = sum(client.nthreads().values()) if backend == "dask" else plan.workers
    tasks = pack(chunks, plan.chunk_trials, parallelism)
    if backend == "threads" and plan.engine == "fast":  # a cold cache: the rules' loops compile side by side
        from ..engines import fast

        fast.prepare([c.params for c in chunks], plan.workers)
    if backend == "dask":
        return run_dask(tasks, plan.engine, client)
    return run_local(tasks, plan.engine, plan.workers, backend, plugin_specs(plugins_for(used_rules)[0]), tick=tick)


class _Collector:
    """The collecting thread's share of a sweep: joins the chunks of each point,
    makes its rows, hands it to the store's keeper and reports progress."""

    def __init__(self, plan: SweepPlan, identities: Sequence[str], keys: Sequence[str], rows: list[dict | None],
                 todo: Mapping[str, list[int]], keeper: _keeper.StoreKeeper | None) -> None:
        self.plan, self.identities, self.rows, self.todo, self.keeper = plan, identities, rows, todo, keeper
        self.keys = keys  # the store's key of each row (see store_key)
        self.pieces = -(-plan.trials // plan.chunk_trials)  # chunks per point
        self.partial: dict[str, list[TrialBatch]] = {}
        self.reused = len(rows) - sum(map(len, todo.values()))
        self.points_done, self.trials_done = self.reused, 0
        self.trials_total = plan.trials * len(todo)
        self.t0 = time.perf_counter()
        self.report()

    def take(self, finished_together: Sequence[tuple[Chunk, TrialBatch | dict]]) -> None:
        """Results that finished together (maybe none: a tick while every task computes)."""
        records: list[dict] = []  # points completed by this group, for the store
        computed_at = now() if self.keeper is not None else None
        for chunk, result in finished_together:
            self.trials_done += chunk.trials
            measures = self._measures(chunk, result)
            if measures is not None:
                row = self._make_rows(chunk, measures)
                if self.keeper is not None:
                    records.append(store_record(row, self.keys[chunk.index], computed_at))
        if self.keeper is not None:
            # Whole points only, committed in groups (see StoreKeeper); an
            # empty group lets a due group commit happen. A crash loses
            # nothing committed.
            self.keeper.add(records)
        if finished_together:
            self.report()

    def _measures(self, chunk: Chunk, result: TrialBatch | dict) -> dict | None:
        """The point's measures once all its chunks are in (None until then)."""
        if chunk.whole:
            return result
        ident = self.identities[chunk.index]
        got = self.partial.setdefault(ident, [])
        got.append(result)
        if len(got) < self.pieces:
            return None
        del self.partial[ident]
        return summarise(got[0] if len(got) == 1 else TrialBatch.concat(got)).to_dict()

    def _make_rows(self, chunk: Chunk, measures: dict) -> dict:
        """The rows of a finished point (one per label of it); returns the first."""
        plan, ident = self.plan, self.identities[chunk.index]
        first = None
        for i in self.todo[ident]:
            self.rows[i] = row = result_row(
                plan.points[i].scenario, ident, measures, trials=plan.trials, seed=plan.seed, pseed=chunk.point_seed,
                engine=plan.engine, version=plan.version, dynamics=plan.dynamics, reused=False,
                params=chunk.params.to_dict())
            first = first or row
            self.points_done += 1
        return first

    def report(self) -> None:
        if self.plan.progress is not None:
            self.plan.progress(SweepProgress(self.points_done, len(self.plan.points), self.reused, self.trials_done,
                                             self.trials_total, time.perf_counter() - self.t0))


def _wind_up(results, keeper: _keeper.StoreKeeper | None, status: str) -> None:
    """Stop the workers, and record the run's end if nothing did yet (a failure or an interrupt)."""
    try:
        # Closed here: a failed or interrupted sweep stops its workers and
        # drops its queued tasks now, in this thread, not whenever (and in
        # whichever thread) the abandoned generator happens to be collected.
        if results is not None:
            results.close()
    finally:
        if keeper is not None and not keeper.ended:
            try:
                keeper.end("failed" if status == "complete" else status)
            except Exception:  # the error already on its way out says more
                pass


def sweep(grid_or_specs: Any, trials: int = 500, seed: int = 0, out: str | Path | None = None,
          workers: int | None = None, scheduler: Any = None, engine: str | None = None,
          progress: Callable[[SweepProgress], None] | None = None, chunk_trials: int = CHUNK_TRIALS):
    """Run a parameter sweep; the one-call form of :func:`run_sweep`.

    Parameters
    ----------
    grid_or_specs : Grid, mapping, or list of points
        A :class:`~weaverbots.experiments.grid.Grid`, a mapping with keys
        ``scenarios``, ``rules``, ``robots`` and optional ``sets`` (as for
        :func:`~weaverbots.experiments.grid.expand_grid`), or points.
    trials, seed, workers, scheduler, engine, progress, chunk_trials
        As for :func:`run_sweep`.
    out : str or Path, optional
        Folder of the results store.

    Returns
    -------
    pandas.DataFrame

    Examples
    --------
    >>> df = sweep({"scenarios": "s1", "rules": ["exploring", "rvb"], "robots": "3..20"},
    ...            trials=500, out="results/s1")          # doctest: +SKIP
    """
    grid = None
    if isinstance(grid_or_specs, Mapping):
        grid_or_specs = Grid.make(grid_or_specs.get("scenarios", ()), grid_or_specs.get("rules", ()),
                                  grid_or_specs.get("robots", ()), grid_or_specs.get("sets"))
    if isinstance(grid_or_specs, Grid):
        grid = grid_or_specs.to_dict()
    return run_sweep(grid_or_specs, trials, seed, store=out, workers=workers, scheduler=scheduler,
                     engine=engine, progress=progress, chunk_trials=chunk_trials, grid=grid)
