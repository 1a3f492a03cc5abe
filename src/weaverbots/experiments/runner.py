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
from ..rules.plugins import plugins_for, specs as plugin_specs
from ..storage import PreparedRows
from .execution import (CHUNK_TRIALS, Chunk, check_cluster, choose_backend, connect, default_workers, pack,
                        run_dask, run_local, send_rules, split_trials)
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
    A parameter of :data:`weaverbots.params.ADDED` is absent from the text at
    its default (MODEL.md section 10) and gets its default back here.
    """
    loaded = json.loads(identity)
    if len(loaded) < len(param_names()):
        from ..params import defaults

        loaded = {**defaults(), **loaded}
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


def _store_record(row: Mapping[str, Any], identity: str) -> dict[str, Any]:
    """A row of the store's ``points`` table (its ``run_id`` is added once the run has one)."""
    from ..storage import now

    rec = {k: row[k] for k in ("seed", "trials", "scenario", "point_seed", *MEASURES, "engine", "version")}
    rec.update(params_json=identity, computed_at=now())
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

    from ..storage import ResultStore, check_compatible, make_folder, open_store

    own_store = store is not None and not isinstance(store, ResultStore)
    meta = None
    if own_store:
        meta = check_compatible(store, seed, trials)  # read-only: a wrong folder stays untouched
    elif isinstance(store, ResultStore):
        from ..storage import StoreError, check_same_run

        if store.readonly:
            raise StoreError(f"store: {str(store.folder)!r} was opened read-only; "
                             "allowed: a store opened to write, or its folder")
        check_same_run(store.folder, store.meta, seed, trials)

    client, own_client = None, False
    if scheduler is not None:
        if isinstance(scheduler, str):
            client, own_client = connect(scheduler), True
        else:
            client = scheduler
    st = None
    try:
        if client is not None:
            check_cluster(client)
            send_rules(client, sorted({p.params.rule for p in pts}))
        if not own_store:
            st = source = store
        elif meta is not None:
            # An existing store: opened here, for the points it can give back.
            st = source = open_store(store, seed, trials, version=__version__)
        else:
            # A new store: nothing in it to reuse, so the computation need not
            # wait for it. The folder is made (or refused) now; the store file
            # is created in a thread of its own, beside the computation.
            make_folder(store)
            source = functools.partial(open_store, store, seed, trials, create=True, version=__version__)
        return _run(pts, trials, seed, st, source, workers, client, engine, progress, chunk_trials,
                    command, grid, __version__, close_store=own_store)
    finally:
        if own_store and st is not None:
            st.close()  # closed already, unless the run failed before its store was kept
        if own_client:
            client.close()


#: Seconds between commits to the store, at least: points finished meanwhile
#: share a transaction (group commit). A crash loses at most this much work;
#: a commit per point would cost more than the fast engine spends on one.
COMMIT_INTERVAL = 0.25


class _StoreKeeper:
    """The results store's side of a sweep, kept by the thread that collects results.

    Opening (or creating) the store and recording the run's start happen in a
    thread of their own, beside the computation, which does not wait for
    them. Finished points are encoded as they come and committed, whole
    points only: at once when a core is spare, otherwise in group commits
    :data:`COMMIT_INTERVAL` seconds apart; :meth:`end` commits the rest in the
    transaction that records how the run ended.

    Everything after the opening happens in the caller's thread, on purpose:
    a second Python thread would wait for the GIL at each step of each
    statement while the caller summarises points or builds the DataFrame.

    Parameters
    ----------
    source : ResultStore, or a callable that opens one
        The store (a callable is called in the opening thread).
    begin : dict
        Keywords of :meth:`~weaverbots.storage.ResultStore.begin_run`.
    close : bool
        Close the store at :meth:`end` (a store the sweep opened).
    """

    def __init__(self, source, begin: dict, close: bool) -> None:
        self.store = None
        self.run_id: int | None = None
        self.committed = 0
        self.ended = False
        self._raw: list[dict] = []  # finished points, not yet encoded (the store is still opening)
        self._pending = PreparedRows()  # encoded, not yet committed
        self._last_commit = time.perf_counter()
        self._close = close
        self._pool = cf.ThreadPoolExecutor(1, thread_name_prefix="weaverbots-store")
        self._opening = self._pool.submit(self._open, source, begin)

    @staticmethod
    def _open(source, begin: dict):
        store = source() if callable(source) else source
        try:
            return store, store.begin_run(**begin)
        except BaseException:
            if callable(source):
                store.close()
            raise

    def _ready(self, wait: bool) -> bool:
        """Whether the store is open (waiting for it with ``wait``); re-raises a failed opening."""
        if self.store is None:
            if not wait and not self._opening.done():
                return False
            try:
                self.store, self.run_id = self._opening.result()
            finally:
                self._pool.shutdown(wait=False)
            self._encode()
        return True

    def _settle(self) -> None:
        """Wait for the opening to be over, through Ctrl-C (re-raised after), and
        take its store if it opened: nothing may close the store under it."""
        interrupted = None
        while True:
            try:
                cf.wait([self._opening])
                break
            except KeyboardInterrupt as exc:  # the opening takes milliseconds: see it through
                interrupted = exc
        try:
            self._ready(wait=True)
        except Exception:  # a failed opening: there is no store to take
            pass
        if interrupted is not None:
            raise interrupted

    def _encode(self) -> None:
        for r in self._raw:
            r["run_id"] = self.run_id
        self._pending.extend(self.store.prepare(self._raw))
        self._raw = []

    def add(self, records: list[dict], *, eager: bool = False) -> None:
        """Finished points (whole, maybe none): encoded now, committed with the next
        group commit once it is due (``eager``: at once, when a core is free for it)."""
        self._raw.extend(records)
        if self._ready(wait=False):
            self._encode()
            if self._pending and (eager or time.perf_counter() - self._last_commit >= COMMIT_INTERVAL):
                new = self.store.put_many(self._pending)
                self._pending = PreparedRows()
                self.committed += new
                self._last_commit = time.perf_counter()

    def end(self, status: str) -> None:
        """Commit what is left with the run's end (``complete``, ``interrupted`` or ``failed``), once.

        Waits for the opening. If that commit fails (or is interrupted), the
        run is still marked ``failed`` (``interrupted``) as well as can be,
        and the error is re-raised. Closes the store when asked to.
        """
        if self.ended:
            return
        self.ended = True
        try:
            self._ready(wait=True)
            new = self.store.finish_run(self.run_id, self._pending, points_before=self.committed,
                                        status=status)
            self._pending = PreparedRows()
            self.committed += new
        except BaseException as exc:
            final = "interrupted" if isinstance(exc, KeyboardInterrupt) else (
                "failed" if status == "complete" else status)
            self._end_anyway(final)
            raise
        finally:
            try:
                self._settle()
            finally:
                if self._close and self.store is not None:
                    self.store.close()

    def _end_anyway(self, status: str) -> None:
        """Record the run's end after a failure: with the held points if that
        works, else the end alone; silently, as the first error says more."""
        try:
            self._settle()
            if self.store is None or self.run_id is None:
                return
            try:
                self.committed += self.store.finish_run(self.run_id, self._pending,
                                                        points_before=self.committed, status=status)
                self._pending = PreparedRows()
            except Exception:
                self.store.end_run(self.run_id, points_computed=self.committed, status=status)
        except BaseException:
            pass


def _run(pts, trials, seed, st, source, workers, client, engine, progress, chunk_trials, command, grid,
         version, close_store=False):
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

    keeper = None
    if source is not None:
        from ..storage import RawJSON

        if grid is None:
            # The points themselves; their identities are canonical JSON already.
            grid = RawJSON("[" + ",".join(f'{{"scenario":{json.dumps(p.scenario)},"params":{i}}}'
                                          for p, i in zip(pts, identities)) + "]")
        keeper = _StoreKeeper(source, dict(command=command if command is not None else sys.argv, grid=grid,
                                           engine=engine, version=version, points_total=len(pts),
                                           points_reused=n_reused), close=close_store)

    status = "failed"  # until it completes, or is interrupted
    try:
        chunks: list[Chunk] = []
        pseeds: dict[str, int] = {}
        for ident, idxs in todo.items():
            p = pts[idxs[0]]
            pseeds[ident] = ps = point_seed(seed, ident)
            for first, n in split_trials(trials, chunk_trials):
                chunks.append(Chunk(idxs[0], p.params, seed, first, n, ps))
        pieces = {ident: -(-trials // chunk_trials) for ident in todo}

        t0 = time.perf_counter()
        trials_total = trials * len(todo)
        state = {"points": n_reused, "trials": 0}

        def report() -> None:
            if progress is not None:
                progress(SweepProgress(state["points"], len(pts), n_reused, state["trials"], trials_total,
                                       time.perf_counter() - t0))

        report()
        used_rules = sorted({c.params.rule for c in chunks})
        backend = choose_backend(engine, workers, client, used_rules)
        parallelism = sum(client.nthreads().values()) if backend == "dask" else workers
        tasks = pack(chunks, chunk_trials, parallelism)
        if backend == "dask":
            results = run_dask(tasks, engine, client)
        else:
            results = run_local(tasks, engine, workers, backend, plugin_specs(plugins_for(used_rules)[0]),
                                tick=COMMIT_INTERVAL if keeper is not None else None)
        # The store's commits wait for a group commit while every core here
        # computes; with a core to spare (fewer workers than cores, or a
        # cluster elsewhere) each group is committed at once.
        spare_core = backend == "dask" or parallelism < default_workers()
        partial: dict[str, list[TrialBatch]] = {}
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
                if keeper is not None:
                    finished.append(_store_record(first_row, ident))
            if keeper is not None:
                # Whole points only, committed in groups (see _StoreKeeper); an
                # empty group (a tick while every task computes) lets a due
                # group commit happen. A crash loses nothing committed.
                keeper.add(finished, eager=spare_core)
            if finished_together:
                report()
        status = "complete"
        if keeper is not None:
            keeper.end(status)
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        if keeper is not None and not keeper.ended:
            try:
                keeper.end("failed" if status == "complete" else status)
            except Exception:  # the error already on its way out says more
                pass
    return rows_to_dataframe(rows)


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
