"""An open results store: points in and out, runs recorded, whole points only."""

from __future__ import annotations

import contextlib
import json
import math
import os
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from .. import dynamics as _dynamics
from ..results import DICT_MEASURES, NAN_MEASURES, row_from_stored, rows_to_dataframe
from .create import create_store_file
from .folder import (cannot_create, check_compatible, check_same_run, damaged, inspect_store, make_folder,
                     remove_made, remove_stale_temporaries, store_path)
from .manifest import write_manifest
from .schema import FORMAT, STORE_FILE, STORE_VERSION, StoreError, insert_sql, now, point_columns, select_sql


class PreparedRows(list):
    """Point rows as ``points`` column values, from :meth:`ResultStore.prepare`."""


@dataclass(frozen=True)
class RawJSON:
    """JSON text that is already encoded (stored as it is, not encoded again).

    Parameters
    ----------
    text : str
        The JSON text.
    """

    text: str


class ResultStore:
    """An open results store. Use :func:`open_store` to get one.

    Attributes
    ----------
    folder : Path
    seed : int
        The root seed every point in the store was computed with.
    trials : int
        Trials per point.
    store_version : int
        The store's format (see :mod:`weaverbots.storage.schema`).

    Parameters
    ----------
    folder : Path
        The store's folder.
    con : sqlite3.Connection
        The open database.
    meta : mapping of str to str
        The store's ``meta`` table (``seed``, ``trials``, ...).
    readonly : bool
        Opened for reading only.
    store_version : int
        The store's format.
    """

    def __init__(self, folder: Path, con: sqlite3.Connection, meta: Mapping[str, str], readonly: bool,
                 store_version: int):
        self.folder = folder
        self._con = con
        self.meta = dict(meta)
        self.seed = int(meta["seed"])
        self.trials = int(meta["trials"])
        self.readonly = readonly
        self.store_version = store_version
        self._columns = point_columns(store_version)
        self._insert = insert_sql(store_version)

    # -- context manager --------------------------------------------------------

    def close(self) -> None:
        """Close the connection (committed points are already safe)."""
        if self._con is not None:
            self._con.close()
            self._con = None

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- points -----------------------------------------------------------------

    def keys(self) -> set[str]:
        """Canonical params JSON of every stored point (of any dynamics version)."""
        with self._reading():
            return {r[0] for r in self._con.execute(
                "SELECT params_json FROM points WHERE seed = ? AND trials = ?", (self.seed, self.trials))}

    def __len__(self) -> int:
        with self._reading():
            return self._con.execute("SELECT count(*) FROM points").fetchone()[0]

    def lookup(self, identities: Iterable[str], dynamics: int | None = None
               ) -> tuple[dict[str, dict[str, Any]], dict[str, list[int]]]:
        """The stored rows of these points computed under ``dynamics`` (default: the
        current version), and the points stored under other versions only, with
        those versions: rows that must not be reused.

        Parameters
        ----------
        identities : iterable of str
            The points' canonical parameter JSON (their keys).
        dynamics : int, optional
            The dynamics version whose rows may be reused (default: the current one).
        """
        dyn = _dynamics.DYNAMICS_VERSION if dynamics is None else dynamics
        wanted = set(identities)
        found, others = {}, {}
        for row in self._select():
            ident = row["params_json"]
            if ident in wanted:
                if row["dynamics"] == dyn:
                    found[ident] = row
                else:
                    others.setdefault(ident, []).append(row["dynamics"])
        return found, {k: sorted(v) for k, v in others.items() if k not in found}

    def put_many(self, rows: Sequence[Mapping[str, Any]]) -> int:
        """Store finished points in one transaction; returns how many were new.

        Each point is whole or absent, never half there: the transaction
        holds complete rows only, and commits all of them or none.

        Parameters
        ----------
        rows : sequence of mapping, or PreparedRows
            Result rows of this store's seed and trials (:func:`weaverbots.results.result_row`),
            or rows already :meth:`prepare`-d.
        """
        self._check_writable()
        return self._commit(self.prepare(rows))

    def finish_run(self, run_id: int, rows: Sequence[Mapping[str, Any]] = (), *, points_before: int = 0,
                   status: str = "complete") -> int:
        """Store a run's last points and record its end, in one transaction; how many points were new.

        The same as :meth:`put_many` then :meth:`end_run`, one commit cheaper.
        ``points_before`` is how many points the run stored before these.

        Parameters
        ----------
        run_id : int
            The run, as :meth:`begin_run` returned it.
        rows : sequence of mapping, or PreparedRows
            Its last points, as :meth:`put_many` takes them.
        points_before : int
            How many points the run stored before these.
        status : str
            The run's end: ``complete``, ``interrupted`` or ``failed``.
        """
        self._check_writable()
        new = self._commit(self.prepare(rows), (run_id, status, points_before))
        self.write_manifest()
        return new

    def prepare(self, rows: Sequence[Mapping[str, Any]]) -> "PreparedRows":
        """Rows checked to belong in this store and encoded as ``points`` columns.

        :meth:`put_many` and :meth:`finish_run` take these as they are, so a
        sweep can encode points as they finish and keep its commits short.

        Parameters
        ----------
        rows : sequence of mapping, or PreparedRows
            Result rows (rows already prepared are returned as they are).
        """
        if isinstance(rows, PreparedRows):
            return rows
        batch = PreparedRows()
        cols = self._columns
        for row in rows:
            if (row["seed"], row["trials"]) != (self.seed, self.trials):
                raise StoreError(f"store: a point of seed={row['seed']}, trials={row['trials']} does not belong "
                                 f"in a store of seed={self.seed}, trials={self.trials}")
            if self.store_version < 2 and row["dynamics"] != 1:
                raise StoreError(f"store: a point of dynamics version {row['dynamics']} does not belong in a "
                                 f"store of format {self.store_version} (dynamics version 1 only)")
            values = [row.get(c) for c in cols]
            for i, c in enumerate(cols):
                if c in DICT_MEASURES:
                    values[i] = json.dumps(values[i], sort_keys=True)
                elif isinstance(values[i], float) and math.isnan(values[i]):
                    values[i] = None
            batch.append(values)
        return batch

    def _commit(self, batch: list[list[Any]], end: tuple[int, str, int] | None = None) -> int:
        """Insert ``batch`` (and record a run's end) in one transaction; how many points were new.

        ``end`` is ``(run_id, status, points_before)``: the run's
        ``points_computed`` is ``points_before`` plus the new points.
        """
        before = self._con.total_changes
        with self._writing(), self._con:  # one transaction: committed whole or not at all
            if batch:
                self._con.executemany(self._insert, batch)
            new = self._con.total_changes - before
            if end is not None:
                run_id, status, points_before = end
                self._con.execute("UPDATE runs SET ended_at = ?, status = ?, points_computed = ? WHERE run_id = ?",
                                  (now(), status, points_before + new, run_id))
        return new

    def _select(self) -> list[dict[str, Any]]:
        cols = point_columns(STORE_VERSION)  # select_sql gives an old format's rows these columns too
        rows = []
        with self._reading():
            for values in self._con.execute(select_sql(self.store_version)):
                row = dict(zip(cols, values))
                for c in DICT_MEASURES:
                    row[c] = json.loads(row[c]) if row[c] else {}
                for c in NAN_MEASURES:
                    if row[c] is None:
                        row[c] = math.nan
                rows.append(row)
        return rows

    def rows(self) -> list[dict[str, Any]]:
        """Every stored point as a result row (see :func:`weaverbots.results.result_row`).

        A parameter added since a row was stored takes its default.
        """
        out = []
        for stored in self._select():
            row = row_from_stored(stored)
            del row["reused"]  # a sweep's notion: every row here is stored
            row["run_id"] = stored["run_id"]
            row["computed_at"] = stored["computed_at"]
            out.append(row)
        return out

    def to_dataframe(self):
        """Every stored point as a pandas DataFrame, one row per point and dynamics version.

        Columns: ``scenario``, every parameter by its MODEL.md name,
        ``trials``, ``seed``, the measures, ``params`` (a dict), ``point_seed``
        (16 hex digits), ``dynamics``, ``engine``, ``version``, ``run_id``
        (see :meth:`runs`) and ``computed_at``; in the order the points were
        computed.
        """
        return rows_to_dataframe(self.rows())

    # -- manifest ---------------------------------------------------------------

    def begin_run(self, *, command: Any, grid: Any, engine: str, version: str, points_total: int,
                  points_reused: int) -> int:
        """Record the start of a run in the manifest; returns its ``run_id``.

        ``grid`` is any JSON-ready description, or a :class:`RawJSON` text.

        Parameters
        ----------
        command : JSON-ready
            The command line or call that started the run.
        grid : JSON-ready or RawJSON
            The grid it sweeps.
        engine, version : str
            The engine and the package's version.
        points_total, points_reused : int
            The run's points, and how many of them the store already had.
        """
        self._check_writable()
        grid_text = grid.text if isinstance(grid, RawJSON) else json.dumps(grid)
        values = dict(started_at=now(), command=json.dumps(command), grid=grid_text, seed=self.seed,
                      trials=self.trials, engine=engine, version=version, points_total=points_total,
                      points_computed=0, points_reused=points_reused)
        if self.store_version >= 2:
            values["dynamics"] = _dynamics.DYNAMICS_VERSION
        with self._writing(), self._con:
            cur = self._con.execute(
                f"INSERT INTO runs (status, {', '.join(values)}) VALUES ('running', {', '.join('?' * len(values))})",
                tuple(values.values()))
        return int(cur.lastrowid)

    def end_run(self, run_id: int, *, points_computed: int, status: str = "complete") -> None:
        """Record the end of a run in the manifest.

        Parameters
        ----------
        run_id : int
            The run, as :meth:`begin_run` returned it.
        points_computed : int
            How many points the run computed and stored.
        status : str
            The run's end: ``complete``, ``interrupted`` or ``failed``.
        """
        self._check_writable()
        self._commit([], (run_id, status, points_computed))
        self.write_manifest()

    def runs(self, decode: bool = True) -> list[dict[str, Any]]:
        """The manifest: every run recorded in the store, oldest first.

        With ``decode=False`` the ``command`` and ``grid`` stay JSON text.

        Parameters
        ----------
        decode : bool
            Decode ``command`` and ``grid`` from their JSON text.
        """
        with self._reading():
            cur = self._con.execute("SELECT * FROM runs ORDER BY run_id")
            cols = [d[0] for d in cur.description]
            out = []
            for values in cur:
                r = dict(zip(cols, values))
                if decode:
                    r["command"] = json.loads(r["command"]) if r["command"] else None
                    r["grid"] = json.loads(r["grid"]) if r["grid"] else None
                out.append(r)
        return out

    def manifest(self, decode: bool = True) -> dict[str, Any]:
        """The store's description and its runs, as written to ``manifest.json``.

        Parameters
        ----------
        decode : bool
            Decode each run's ``command`` and ``grid`` from their JSON text.
        """
        return {"format": FORMAT, "store_version": self.store_version,
                **{k: self.meta[k] for k in sorted(self.meta) if k != "store_version"},
                "seed": self.seed, "trials": self.trials, "points": len(self), "runs": self.runs(decode)}

    def write_manifest(self) -> None:
        """Rewrite ``manifest.json`` atomically (see :func:`weaverbots.storage.manifest.write_manifest`)."""
        write_manifest(self.folder, self.manifest(decode=False))

    @contextlib.contextmanager
    def _writing(self):
        """SQLite's errors while writing (a full disk, a lock held too long) as a :class:`StoreError`.

        The transaction is rolled back: what was committed before stays.
        """
        try:
            yield
        except sqlite3.OperationalError as exc:
            raise StoreError(f"out: cannot write to the results store in {str(self.folder)!r} ({exc}); "
                             "the points committed before are kept: free the disk or the lock, "
                             "then rerun to compute the rest") from None
        except sqlite3.DatabaseError as exc:
            if type(exc) is not sqlite3.DatabaseError:  # a constraint broken: a caller's mistake, not the file's
                raise
            raise damaged(store_path(self.folder), exc) from None  # a page found damaged on the way

    @contextlib.contextmanager
    def _reading(self):
        """A damaged page met while reading as a :class:`StoreError`, not a traceback."""
        try:
            yield
        except sqlite3.DatabaseError as exc:
            raise damaged(store_path(self.folder), exc) from None

    def _check_writable(self) -> None:
        if self.readonly:
            raise StoreError(f"store: {str(self.folder)!r} was opened read-only")


def _connect(path: Path, readonly: bool, check: bool) -> sqlite3.Connection:
    """A connection to the store file; with ``check``, refused (closed, a :class:`StoreError`)
    unless the file passes SQLite's quick integrity check, before anything is written."""
    if readonly:
        # With no -wal file nobody is writing (a writer keeps it while it works): read the file as it
        # is (immutable), making no -wal/-shm beside it, which a read-only connection could not
        # remove, and which a read-only disk could not hold.
        live = path.with_name(path.name + "-wal").exists()
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro{'' if live else '&immutable=1'}", uri=True,
                              check_same_thread=False)
    else:
        # Transactions are opened by ``with con`` (which commits), never half-way.
        con = sqlite3.connect(path, timeout=30.0, check_same_thread=False)
    try:
        con.execute("PRAGMA busy_timeout=30000")
        if check:
            problems = [r[0] for r in con.execute("PRAGMA quick_check(3)")]
            if problems != ["ok"]:
                raise damaged(path, "; ".join(problems))
        if not readonly:
            con.execute("PRAGMA journal_mode=WAL")
            con.execute("PRAGMA synchronous=NORMAL")
    except sqlite3.DatabaseError as exc:
        con.close()
        if readonly and isinstance(exc, sqlite3.OperationalError) and not os.access(path.parent, os.W_OK):
            raise StoreError(f"out: {str(path)!r} cannot be read here: its -wal file holds points not yet in it, "
                             "and SQLite cannot read them from a read-only folder; nothing was changed; allowed: "
                             "a copy of the folder on a writable disk") from None
        raise damaged(path, exc) from None
    except BaseException:
        con.close()
        raise
    return con


def open_store(folder: str | Path, seed: int | None = None, trials: int | None = None, *,
               create: bool = False, readonly: bool = False, version: str | None = None) -> ResultStore:
    """Open the results store in ``folder``.

    An existing store must pass SQLite's quick integrity check (a few
    milliseconds for a study's store) before it is used: a damaged store is a
    :class:`StoreError` that says what is wrong, and nothing is written into it.

    Parameters
    ----------
    folder : str or Path
        The store's folder (``--out DIR``).
    seed, trials : int, optional
        When given, the store must have been made with them (else
        :class:`StoreError`, and nothing is changed); required with ``create``.
    create : bool
        Make the folder and an empty store when there is none yet. If that
        fails (a full disk), nothing made is left behind.
    readonly : bool
        Open without the right to write (e.g. to export).
    version : str, optional
        Package version to record as the store's creator.

    Returns
    -------
    ResultStore

    Examples
    --------
    >>> df = open_store("results/").to_dataframe()   # doctest: +SKIP
    """
    folder = Path(folder)
    if seed is not None and trials is not None:
        meta = check_compatible(folder, seed, trials)
    else:
        meta = inspect_store(folder)
    path = store_path(folder)
    created = meta is None
    if created:
        if not create:
            raise StoreError(f"store: {str(folder)!r} holds no results store ({STORE_FILE}); "
                             "allowed: a folder written by `weaverbots sweep --out`")
        if seed is None or trials is None:
            raise StoreError("store: seed and trials are required to create a store")
        made = make_folder(folder)
        try:
            create_store_file(path, seed, trials, version)
        except OSError as exc:
            remove_made(made)
            raise cannot_create(folder, exc) from None
    if not readonly:
        remove_stale_temporaries(folder)
    con = _connect(path, readonly, check=not created)
    try:
        store_version = con.execute("PRAGMA user_version").fetchone()[0]
        meta = {**dict(con.execute("SELECT key, value FROM meta").fetchall()), "store_version": str(store_version)}
        if seed is not None and trials is not None:
            # another process may have created the store a moment ago, for another run
            check_same_run(folder, meta, seed, trials)
    except sqlite3.DatabaseError as exc:
        con.close()
        raise damaged(path, exc) from None
    except BaseException:
        con.close()
        raise
    return ResultStore(folder, con, meta, readonly, store_version)
