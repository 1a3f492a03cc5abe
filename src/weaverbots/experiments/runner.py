"""The sweep runner: points in, one tidy row per point out, stored as each finishes.

For every point the runner computes (or takes from the store) the measures of
MODEL.md section 6 and builds a row that carries everything needed to
reproduce it: every parameter by its MODEL.md name, ``params`` as a dict,
the scenario's name, the root ``seed``, the point's own ``point_seed``, the
engine and the package version.
"""

from __future__ import annotations

import concurrent.futures as cf

import functools
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ..errors import ParameterError
from ..measures import summarise
from ..model import TrialBatch
from ..params import names as _names
from ..rng import point_seed
from .execution import (CHUNK_TRIALS, Chunk, check_cluster, choose_backend, connect, default_workers, pack,
                        run_dask, run_local, split_trials, task_trials)
from .grid import Grid, Point, as_points

@functools.lru_cache(maxsize=1)
def param_names() -> tuple[str, ...]:
    """:func:`weaverbots.params.names`, remembered (it walks the dataclass's fields
    each time, and rows need it per point)."""
    return _names()


#: Columns of a result row, in order; the parameters come after ``robots``.
MEASURES = ("successes", "completion_rate", "ci_low", "ci_high", "time_mean", "time_std",
            "time_median", "finish_counts", "finish_unit_counts")


def _columns() -> list[str]:
    others = [n for n in param_names() if n not in ("rule", "robots")]
    return ["scenario", "rule", "robots", *others, "trials", "seed", *MEASURES,
            "params", "point_seed", "engine", "version", "reused"]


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


def check_trials(trials: Any) -> int:
    """``trials`` as a positive int, or a :class:`ParameterError`."""
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ParameterError("trials", trials, "allowed: a positive integer")
    return trials


def check_seed(seed: Any) -> int:
    """``seed`` as an int >= 0, or a :class:`ParameterError`."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError("seed", seed, "allowed: an integer >= 0")
    return seed


def check_workers(workers: Any) -> int:
    """``workers`` (None: all cores) as a positive int, or a :class:`ParameterError`."""
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "allowed: a positive integer (threads or processes)")
    return workers


def params_dict(identity: str) -> dict[str, Any]:
    """Every parameter by MODEL.md name, in dataclass order, from a point's canonical JSON.

    The same as ``Params.to_dict()``, without ``dataclasses.asdict``'s deep copy.
    """
    loaded = json.loads(identity)
    return {name: loaded[name] for name in param_names()}


def result_row(point: Point, measures, *, trials: int, seed: int, pseed: int, engine: str,
               version: str, reused: bool = False, params: dict | None = None) -> dict[str, Any]:
    """The tidy row of one point (see the module docstring).

    ``params`` is the point's ``Params.to_dict()`` when the caller already has it.
    """
    d = params if params is not None else params_dict(point.identity)
    m = measures.to_dict() if hasattr(measures, "to_dict") else dict(measures)
    row: dict[str, Any] = {"scenario": point.scenario, "rule": d["rule"], "robots": d["robots"]}
    for name in param_names():
        row.setdefault(name, d[name])
    row["trials"] = trials
    row["seed"] = seed
    for name in MEASURES:
        v = m[name]
        row[name] = math.nan if v is None else v
    row["params"] = d
    row["point_seed"] = f"{pseed:016x}"
    row["engine"] = engine
    row["version"] = version
    row["reused"] = reused
    return row


def row_from_stored(stored: Mapping[str, Any], scenario: str | None = None, reused: bool = True) -> dict[str, Any]:
    """A result row from a row of the store's ``points`` table.

    The parameters are taken as stored, not validated again, so that a store
    stays readable where a user's rule it names is not registered.
    """
    return result_row(Point(scenario or stored["scenario"], None), stored, trials=stored["trials"],
                      seed=stored["seed"], pseed=int(stored["point_seed"], 16), engine=stored["engine"],
                      version=stored["version"], reused=reused, params=params_dict(stored["params_json"]))


def _store_record(row: Mapping[str, Any], identity: str, run_id: int | None) -> dict[str, Any]:
    from ..storage import now

    rec = {k: row[k] for k in ("seed", "trials", "scenario", "point_seed", *MEASURES, "engine", "version")}
    rec.update(params_json=identity, run_id=run_id, computed_at=now())
    return rec


def rows_to_dataframe(rows: Sequence[Mapping[str, Any]]):
    """Result rows as a pandas DataFrame with the columns in their usual order."""
    import pandas as pd

    usual = _columns()
    first = rows[0] if rows else dict.fromkeys(usual)
    cols = [c for c in usual if c in first] + [c for c in first if c not in usual]
    # Column by column: twenty times faster than from a list of dicts, which
    # matters when the fast engine computes a point in a millisecond or two.
    data = {c: [r.get(c) for r in rows] for c in cols}
    data["state_units"] = [list(v) for v in data["state_units"]]
    return pd.DataFrame(data, columns=cols)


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
        Root seed of the run; each point's stream is keyed by
        ``point_seed(seed, params)``, so a point's numbers depend only on
        its parameters and this seed.
    store : str, Path or ResultStore, optional
        The results store (``--out DIR``): points already in it are reused,
        each new point is written in its own transaction as soon as it is done.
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
        For bad input, an unreachable scheduler or a store of another run;
        all are raised before the store is touched.
    """
    from .. import __version__
    from ..engines import DEFAULT_ENGINE, check_engine

    trials = check_trials(trials)
    seed = check_seed(seed)
    engine = check_engine(DEFAULT_ENGINE if engine is None else engine)
    workers = check_workers(workers)
    if isinstance(chunk_trials, bool) or not isinstance(chunk_trials, int) or chunk_trials < 1:
        raise ParameterError("chunk_trials", chunk_trials, "allowed: a positive integer")
    if grid is None and isinstance(points, Grid):
        grid = points.to_dict()
    pts = as_points(points)

    from ..storage import ResultStore, check_compatible, open_store

    own_store = store is not None and not isinstance(store, ResultStore)
    if own_store:
        check_compatible(store, seed, trials)  # read-only: a wrong folder stays untouched
    elif isinstance(store, ResultStore) and (store.seed, store.trials) != (seed, trials):
        from ..storage import StoreError

        raise StoreError(f"out: {str(store.folder)!r} holds the store of another run (seed={store.seed}, "
                         f"trials={store.trials}), not seed={seed}, trials={trials}; "
                         "allowed: the same seed and trials, or a new folder")

    client, own_client = None, False
    if scheduler is not None:
        if isinstance(scheduler, str):
            client, own_client = connect(scheduler), True
        else:
            client = scheduler
    try:
        if client is not None:
            check_cluster(client)
        st = open_store(store, seed, trials, create=True, version=__version__) if own_store else store
        try:
            return _run(pts, trials, seed, st, workers, client, engine, progress, chunk_trials,
                        command, grid, __version__, close_store=own_store)
        finally:
            if own_store:
                st.close()
    finally:
        if own_client:
            client.close()


class _StoreWriter:
    """Commits finished points to the store from a thread of its own.

    SQLite releases the GIL while it writes, so the store's commits overlap
    the computation instead of adding to it. Each queued group is whole
    points; groups that queue up while a commit is under way are committed
    together (still whole points only). :meth:`close` commits everything
    queued before it returns, and re-raises a failed commit.
    """

    def __init__(self, store) -> None:
        import queue
        import threading

        self.store = store
        self.committed = 0
        self.error: BaseException | None = None
        self._queue: "queue.SimpleQueue" = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._loop, name="weaverbots-store", daemon=True)
        self._thread.start()

    def put(self, records: list[dict]) -> None:
        if self.error is not None:
            raise self.error
        self._queue.put(records)

    def _loop(self) -> None:
        import queue

        stop = False
        while not stop:
            batch = self._queue.get()
            if batch is None:
                return
            batch = list(batch)
            while True:  # take whatever else is waiting: one transaction for all
                try:
                    more = self._queue.get_nowait()
                except queue.Empty:
                    break
                if more is None:
                    stop = True
                    break
                batch.extend(more)
            if self.error is None:
                try:
                    self.committed += self.store.put_many(batch)
                    if self._queue.empty():
                        # Idle: copy the log into the store now, beside the
                        # computation, so that closing it at the end is quick.
                        self.store.checkpoint()
                except BaseException as exc:  # re-raised by put() or close()
                    self.error = exc

    def close(self) -> int:
        """Commit what is queued, stop the thread; the number of points committed."""
        self._queue.put(None)
        self._thread.join()
        if self.error is not None:
            raise self.error
        return self.committed


def _run(pts, trials, seed, st, workers, client, engine, progress, chunk_trials, command, grid, version,
         close_store=False):
    identities = [p.identity for p in pts]
    stored = st.get_many(identities) if st is not None else {}
    rows: list[dict | None] = [None] * len(pts)
    # One computation per distinct parameter set: two labels of one point share it.
    todo: dict[str, list[int]] = {}
    for i, (p, ident) in enumerate(zip(pts, identities)):
        if ident in stored:
            rows[i] = row_from_stored(stored[ident], scenario=p.scenario, reused=True)
        else:
            todo.setdefault(ident, []).append(i)
    n_reused = sum(r is not None for r in rows)

    chunks: list[Chunk] = []
    pseeds: dict[str, int] = {}
    for ident, idxs in todo.items():
        p = pts[idxs[0]]
        pseeds[ident] = ps = point_seed(seed, ident)
        for first, n in split_trials(trials, chunk_trials):
            chunks.append(Chunk(idxs[0], p.params, seed, first, n, ps))
    pieces = {ident: -(-trials // chunk_trials) for ident in todo}

    run_id = None
    if st is not None:
        from ..storage import RawJSON

        if grid is None:
            # The points themselves; their identities are canonical JSON already.
            grid = RawJSON("[" + ",".join(f'{{"scenario":{json.dumps(p.scenario)},"params":{i}}}'
                                          for p, i in zip(pts, identities)) + "]")
        run_id = st.begin_run(command=command if command is not None else sys.argv, grid=grid,
                              engine=engine, version=version, points_total=len(pts), points_reused=n_reused)

    t0 = time.perf_counter()
    trials_total = trials * len(todo)
    state = {"points": n_reused, "trials": 0}

    def report() -> None:
        if progress is not None:
            progress(SweepProgress(state["points"], len(pts), n_reused, state["trials"], trials_total,
                                   time.perf_counter() - t0))

    report()
    backend = choose_backend(engine, workers, client, {c.params.rule for c in chunks})
    parallelism = sum(client.nthreads().values()) if backend == "dask" else workers
    tasks = pack(chunks, task_trials(trials_total, parallelism, chunk_trials))
    results = (run_dask(tasks, engine, client) if backend == "dask"
               else run_local(tasks, engine, workers, backend))
    partial: dict[str, list[TrialBatch]] = {}
    committed = 0  # points written to the store by this run
    status = "failed"  # until it completes, or is interrupted
    writer = _StoreWriter(st) if st is not None else None
    try:
        for finished_together in results:
            finished: list[dict] = []  # points completed by this group, for the store
            for chunk, batch in finished_together:
                ident = identities[chunk.index]
                got = partial.setdefault(ident, [])
                got.append(batch)
                state["trials"] += len(batch)
                if len(got) < pieces[ident]:
                    continue
                del partial[ident]
                measures = summarise(got[0] if len(got) == 1 else TrialBatch.concat(got)).to_dict()
                pdict = params_dict(ident)
                first_row = None
                for i in todo[ident]:
                    rows[i] = result_row(pts[i], measures, trials=trials, seed=seed, pseed=pseeds[ident],
                                         engine=engine, version=version, reused=False, params=dict(pdict))
                    first_row = first_row or rows[i]
                    state["points"] += 1
                if st is not None:
                    finished.append(_store_record(first_row, ident, run_id))
            if finished:
                # Whole points only: points that finished together (one task's)
                # share a transaction. The writer commits them at once, beside
                # the computation; a crash loses nothing it has committed.
                writer.put(finished)
            report()
        status = "complete"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        if st is not None and status != "complete":
            _finish_store(writer, st, run_id, status)
    if st is None:
        return rows_to_dataframe(rows)
    # Done: the last commit, the run's record and (for a store this sweep
    # opened) the close go on beside building the DataFrame.
    with cf.ThreadPoolExecutor(1, thread_name_prefix="weaverbots-store") as pool:
        books = pool.submit(_finish_store, writer, st, run_id, status, close_store)
        df = rows_to_dataframe(rows)
        books.result()  # re-raises a failed commit
    return df


def _finish_store(writer: "_StoreWriter", st, run_id, status: str, close: bool = False) -> None:
    """Commit every finished point, then record how the run ended (and close)."""
    try:
        committed = writer.close()
    except BaseException:
        status = "failed"
        committed = writer.committed
        raise
    finally:
        st.end_run(run_id, points_computed=committed, status=status)
    if close:
        st.close()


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
