"""The results store: one SQLite file per study, crash-safe point by point.

Layout of a store folder ``DIR``:

* ``DIR/results.sqlite``: the store (stdlib :mod:`sqlite3`, WAL journal);
* ``DIR/manifest.json``: a copy of the manifest, rewritten atomically at the
  end of every run (the store itself is the authority: a run killed midway
  is in its ``runs`` table at once, and in ``manifest.json`` from the next
  run's end).

A store is bound, when created, to one root ``seed`` and one trial count
``trials``: every point in it was computed with them, so its rows can be
compared with each other. A point's identity key is ``(canonical params JSON,
seed, trials)``; the engine is not part of it (both engines give identical
outcomes) but each row records which engine computed it.

Tables (``PRAGMA user_version`` = :data:`STORE_VERSION`):

``meta(key, value)``
    ``format``, ``seed``, ``trials``, ``created_at``, ``created_by``.
``runs(run_id, started_at, ended_at, status, command, grid, seed, trials,
engine, version, points_total, points_computed, points_reused)``
    The manifest: one row per run, ``status`` ``running`` until it ends
    ``complete``, ``interrupted`` (Ctrl-C) or ``failed`` (an error, e.g. a
    lost cluster); a run killed outright stays ``running``, which is the truth.
``points(params_json, seed, trials, ...measures..., engine, version, run_id)``
    One row per point, written by a transaction that holds whole points only,
    so a point is either there complete or not at all. ``ON CONFLICT DO NOTHING``
    on the key: a point is never stored twice, even by two runs racing on
    one store.

Crash safety: WAL with ``synchronous=NORMAL`` keeps every committed point
through a crash of the process (``kill -9``); a power cut may lose the last
few commits but never leaves a torn row. It avoids one ``fsync`` per point,
which would cost more than the fast engine spends on a point. A sweep
commits each finished point at once when it has a core to spare, and
otherwise in groups at most a quarter of a second apart
(:data:`weaverbots.experiments.runner.COMMIT_INTERVAL`): a crash costs at
most that much computing, and the rerun does it again.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from .._io import atomic_write_bytes, atomic_write_text
from ..errors import WeaverbotsError
from ..params import names as param_names

STORE_FILE = "results.sqlite"
MANIFEST_FILE = "manifest.json"
FORMAT = "weaverbots-results"
STORE_VERSION = 1

#: Measure columns of a point row, in order, with their SQLite types.
MEASURE_COLUMNS = (
    ("successes", "INTEGER"),
    ("completion_rate", "REAL"),
    ("ci_low", "REAL"),
    ("ci_high", "REAL"),
    ("time_mean", "REAL"),
    ("time_std", "REAL"),
    ("time_median", "REAL"),
    ("finish_counts", "TEXT"),
    ("finish_unit_counts", "TEXT"),
)

_SCHEMA = f"""
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs (
    run_id INTEGER PRIMARY KEY AUTOINCREMENT,
    started_at TEXT NOT NULL,
    ended_at TEXT,
    status TEXT NOT NULL,
    command TEXT,
    grid TEXT,
    seed INTEGER NOT NULL,
    trials INTEGER NOT NULL,
    engine TEXT,
    version TEXT,
    points_total INTEGER,
    points_computed INTEGER,
    points_reused INTEGER
);
CREATE TABLE points (
    params_json TEXT NOT NULL,
    seed INTEGER NOT NULL,
    trials INTEGER NOT NULL,
    scenario TEXT NOT NULL,
    point_seed TEXT NOT NULL,
    {", ".join(f"{n} {t}" for n, t in MEASURE_COLUMNS)},
    engine TEXT NOT NULL,
    version TEXT NOT NULL,
    run_id INTEGER,
    computed_at TEXT NOT NULL,
    PRIMARY KEY (params_json, seed, trials)
) WITHOUT ROWID;
"""

_POINT_COLUMNS = ("params_json", "seed", "trials", "scenario", "point_seed",
                  *(n for n, _ in MEASURE_COLUMNS), "engine", "version", "run_id", "computed_at")


#: A point already stored is kept as it is (ON CONFLICT DO NOTHING); unlike
#: INSERT OR IGNORE, a row missing a column is an error, not silently dropped.
_INSERT_SQL = (f"INSERT INTO points ({', '.join(_POINT_COLUMNS)}) "
               f"VALUES ({', '.join('?' * len(_POINT_COLUMNS))}) ON CONFLICT DO NOTHING")


class PreparedRows(list):
    """Point rows as ``points`` column values, from :meth:`ResultStore.prepare`."""


@dataclass(frozen=True)
class RawJSON:
    """JSON text that is already encoded (stored as it is, not encoded again)."""

    text: str


class StoreError(WeaverbotsError):
    """A store folder that cannot be used: not a store, or another run's store."""


def now() -> str:
    """The current UTC time in ISO 8601, to the microsecond."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="microseconds")


def store_path(folder: str | Path) -> Path:
    """The SQLite file of the store in ``folder``."""
    return Path(folder) / STORE_FILE


def inspect_store(folder: str | Path) -> dict[str, str] | None:
    """The ``meta`` of the store in ``folder`` without changing anything; None if there is none.

    Opens the file read-only, so a folder that turns out to hold another run's
    store, or something that is not a store, is left exactly as it was.

    Raises
    ------
    StoreError
        ``folder`` is a file, or its ``results.sqlite`` is not a weaverbots store
        of this format.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise StoreError(f"out: {str(folder)!r} is a file; allowed: a folder (new, or holding a results store)")
    path = store_path(folder)
    if not path.exists():
        return None
    if not path.is_file():
        raise StoreError(f"out: {str(path)!r} is not a file; allowed: a folder holding a weaverbots results store")
    try:
        # immutable=1: no -wal/-shm files are made, not a byte changes. Safe for
        # these reads: meta and user_version are written once, at creation,
        # straight into the main file (see _create), never through the WAL.
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro&immutable=1", uri=True)
        try:
            version = con.execute("PRAGMA user_version").fetchone()[0]
            meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"out: {str(path)!r} is not a weaverbots results store ({exc}); "
                         "allowed: a new folder or one holding a results store") from None
    if meta.get("format") != FORMAT or version != STORE_VERSION:
        raise StoreError(f"out: {str(path)!r} holds an incompatible store (format {meta.get('format')!r}, "
                         f"version {version}); allowed: a {FORMAT} store of version {STORE_VERSION}, or a new folder")
    return meta


def check_compatible(folder: str | Path, seed: int, trials: int) -> dict[str, str] | None:
    """Check, read-only, that ``folder`` is new or holds a store of this ``seed`` and ``trials``.

    Returns the store's meta (None when there is no store yet).

    Raises
    ------
    StoreError
        When the folder holds a different run's store or something else.
    """
    meta = inspect_store(folder)
    if meta is None:
        return None
    check_same_run(folder, meta, seed, trials)
    return meta


def check_same_run(folder: str | Path, meta: Mapping[str, str], seed: int, trials: int) -> None:
    """A :class:`StoreError` unless the store's ``meta`` says it was made with this ``seed`` and ``trials``."""
    have = (int(meta["seed"]), int(meta["trials"]))
    if have != (seed, trials):
        raise StoreError(
            f"out: {str(folder)!r} holds the store of another run (seed={have[0]}, trials={have[1]}), "
            f"not seed={seed}, trials={trials}; allowed: the same --seed and --trials, or a new folder"
        )


class ResultStore:
    """An open results store. Use :func:`open_store` to get one.

    Attributes
    ----------
    folder : Path
    seed : int
        The root seed every point in the store was computed with.
    trials : int
        Trials per point.
    """

    def __init__(self, folder: Path, con: sqlite3.Connection, meta: Mapping[str, str], readonly: bool):
        self.folder = folder
        self._con = con
        self.meta = dict(meta)
        self.seed = int(meta["seed"])
        self.trials = int(meta["trials"])
        self.readonly = readonly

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
        """Canonical params JSON of every stored point."""
        return {r[0] for r in self._con.execute(
            "SELECT params_json FROM points WHERE seed = ? AND trials = ?", (self.seed, self.trials))}

    def __len__(self) -> int:
        return self._con.execute("SELECT count(*) FROM points").fetchone()[0]

    def get_many(self, identities: Iterable[str]) -> dict[str, dict[str, Any]]:
        """Stored rows (as dicts, measures decoded) of the points with these identities."""
        wanted = set(identities)
        out = {}
        for row in self._select():
            if row["params_json"] in wanted:
                out[row["params_json"]] = row
        return out

    def put(self, row: Mapping[str, Any]) -> bool:
        """Store one finished point in its own transaction; False if it was already there.

        ``row`` holds the columns of the ``points`` table (``finish_counts`` and
        ``finish_unit_counts`` as dicts). Its ``seed`` and ``trials`` must be the
        store's.
        """
        return self.put_many([row]) == 1

    def put_many(self, rows: Sequence[Mapping[str, Any]]) -> int:
        """Store finished points in one transaction; returns how many were new.

        Each point is whole or absent, never half there: the transaction
        holds complete rows only, and commits all of them or none.
        """
        self._check_writable()
        return self._commit(self.prepare(rows))

    def finish_run(self, run_id: int, rows: Sequence[Mapping[str, Any]] = (), *, points_before: int = 0,
                   status: str = "complete") -> int:
        """Store a run's last points and record its end, in one transaction; how many points were new.

        The same as :meth:`put_many` then :meth:`end_run`, one commit cheaper.
        ``points_before`` is how many points the run stored before these.
        """
        self._check_writable()
        new = self._commit(self.prepare(rows), (run_id, status, points_before))
        self.write_manifest()
        return new

    def prepare(self, rows: Sequence[Mapping[str, Any]]) -> "PreparedRows":
        """Rows checked to belong in this store and encoded as ``points`` columns.

        :meth:`put_many` and :meth:`finish_run` take these as they are, so a
        sweep can encode points as they finish and keep its commits short.
        """
        if isinstance(rows, PreparedRows):
            return rows
        batch = PreparedRows()
        for row in rows:
            if (row["seed"], row["trials"]) != (self.seed, self.trials):
                raise StoreError(f"store: a point of seed={row['seed']}, trials={row['trials']} does not belong "
                                 f"in a store of seed={self.seed}, trials={self.trials}")
            values = [row.get(c) for c in _POINT_COLUMNS]
            for i, c in enumerate(_POINT_COLUMNS):
                if c in ("finish_counts", "finish_unit_counts"):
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
                self._con.executemany(_INSERT_SQL, batch)
            new = self._con.total_changes - before
            if end is not None:
                run_id, status, points_before = end
                self._con.execute("UPDATE runs SET ended_at = ?, status = ?, points_computed = ? WHERE run_id = ?",
                                  (now(), status, points_before + new, run_id))
        return new

    def _select(self) -> list[dict[str, Any]]:
        cur = self._con.execute(f"SELECT {', '.join(_POINT_COLUMNS)} FROM points ORDER BY run_id, computed_at, params_json")
        rows = []
        for values in cur:
            row = dict(zip(_POINT_COLUMNS, values))
            for c in ("finish_counts", "finish_unit_counts"):
                row[c] = json.loads(row[c]) if row[c] else {}
            for c in ("time_mean", "time_std", "time_median"):
                if row[c] is None:
                    row[c] = math.nan
            rows.append(row)
        return rows

    def rows(self) -> list[dict[str, Any]]:
        """Every stored point as a result row (see :func:`weaverbots.experiments.result_row`)."""
        from ..experiments.runner import row_from_stored

        out = []
        for stored in self._select():
            row = row_from_stored(stored)
            del row["reused"]  # a sweep's notion: every row here is stored
            row["run_id"] = stored["run_id"]
            row["computed_at"] = stored["computed_at"]
            out.append(row)
        return out

    def to_dataframe(self):
        """Every stored point as a pandas DataFrame, one row per point.

        Columns: ``scenario``, every parameter by its MODEL.md name,
        ``trials``, ``seed``, the measures, ``params`` (a dict), ``point_seed``
        (16 hex digits), ``engine``, ``version``, ``run_id`` (see :meth:`runs`)
        and ``computed_at``; in the order the points were computed.
        """
        from ..experiments.runner import rows_to_dataframe

        return rows_to_dataframe(self.rows())

    # -- manifest ---------------------------------------------------------------

    def begin_run(self, *, command: Any, grid: Any, engine: str, version: str, points_total: int,
                  points_reused: int) -> int:
        """Record the start of a run in the manifest; returns its ``run_id``.

        ``grid`` is any JSON-ready description, or a :class:`RawJSON` text.
        """
        self._check_writable()
        grid_text = grid.text if isinstance(grid, RawJSON) else json.dumps(grid)
        with self._writing(), self._con:
            cur = self._con.execute(
                "INSERT INTO runs (started_at, status, command, grid, seed, trials, engine, version, "
                "points_total, points_computed, points_reused) VALUES (?, 'running', ?, ?, ?, ?, ?, ?, ?, 0, ?)",
                (now(), json.dumps(command), grid_text, self.seed, self.trials, engine, version,
                 points_total, points_reused))
        return int(cur.lastrowid)

    def end_run(self, run_id: int, *, points_computed: int, status: str = "complete") -> None:
        """Record the end of a run in the manifest."""
        self._check_writable()
        self._commit([], (run_id, status, points_computed))
        self.write_manifest()

    def runs(self, decode: bool = True) -> list[dict[str, Any]]:
        """The manifest: every run recorded in the store, oldest first.

        With ``decode=False`` the ``command`` and ``grid`` stay JSON text.
        """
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
        """The store's description and its runs, as written to ``manifest.json``."""
        return {"format": FORMAT, "store_version": STORE_VERSION, **{k: self.meta[k] for k in sorted(self.meta)},
                "seed": self.seed, "trials": self.trials, "points": len(self), "runs": self.runs(decode)}

    def write_manifest(self) -> None:
        """Rewrite ``manifest.json`` atomically (a reader never sees half a file).

        Written to a temporary file and renamed into place, without ``fsync``:
        the copy survives a crash of the process, and after a power cut the
        store, which is the authority, still has the manifest.
        """
        path = self.folder / MANIFEST_FILE
        tmp = path.with_name(f".{MANIFEST_FILE}.{os.getpid()}.tmp")
        try:
            tmp.write_text(_manifest_text(self.manifest(decode=False)))
            os.replace(tmp, path)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise StoreError(f"out: cannot write {str(path)!r}: {exc}") from None

    @contextlib.contextmanager
    def _writing(self):
        """SQLite's operational errors (a full disk, a lock held too long) as a :class:`StoreError`.

        The transaction is rolled back: what was committed before stays.
        """
        try:
            yield
        except sqlite3.OperationalError as exc:
            raise StoreError(f"out: cannot write to the results store in {str(self.folder)!r} ({exc}); "
                             "the points committed before are kept: free the disk or the lock, "
                             "then rerun to compute the rest") from None

    def _check_writable(self) -> None:
        if self.readonly:
            raise StoreError(f"store: {str(self.folder)!r} was opened read-only")


def _manifest_text(manifest: Mapping[str, Any]) -> str:
    """The manifest as JSON, one line per key and per run.

    ``json.dumps(indent=...)`` runs in pure Python and costs milliseconds on a
    long grid; compact lines go through the C encoder and stay readable.
    """
    lines = [f"  {json.dumps(k)}: {json.dumps(v, separators=(',', ':'))}"
             for k, v in manifest.items() if k != "runs"]
    runs = ",\n".join(f"    {_run_text(r)}" for r in manifest.get("runs", []))
    lines.append(f'  "runs": [\n{runs}\n  ]' if runs else '  "runs": []')
    return "{\n" + ",\n".join(lines) + "\n}\n"


def _run_text(run: Mapping[str, Any]) -> str:
    # command and grid are already JSON text in the store: splice them in as
    # they are rather than decode and encode a long grid again.
    parts = []
    for k, v in run.items():
        text = (v or "null") if k in ("command", "grid") and (v is None or isinstance(v, str)) else \
            json.dumps(v, separators=(",", ":"))
        parts.append(f"{json.dumps(k)}:{text}")
    return "{" + ",".join(parts) + "}"


def _connect(path: Path, readonly: bool) -> sqlite3.Connection:
    if readonly:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, check_same_thread=False)
    else:
        # isolation_level=None: transactions are opened explicitly below and by
        # ``with con`` (which commits), never implicitly half-way.
        con = sqlite3.connect(path, timeout=30.0, check_same_thread=False)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
    con.execute("PRAGMA busy_timeout=30000")
    return con


def open_store(folder: str | Path, seed: int | None = None, trials: int | None = None, *,
               create: bool = False, readonly: bool = False, version: str | None = None) -> ResultStore:
    """Open the results store in ``folder``.

    Parameters
    ----------
    folder : str or Path
        The store's folder (``--out DIR``).
    seed, trials : int, optional
        When given, the store must have been made with them (else
        :class:`StoreError`, and nothing is changed); required with ``create``.
    create : bool
        Make the folder and an empty store when there is none yet.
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
    if meta is None:
        if not create:
            raise StoreError(f"store: {str(folder)!r} holds no results store ({STORE_FILE}); "
                             "allowed: a folder written by `weaverbots sweep --out`")
        if seed is None or trials is None:
            raise StoreError("store: seed and trials are required to create a store")
        make_folder(folder)
        try:
            _create(path, seed, trials, version)
        except OSError as exc:
            raise _cannot_create(folder, exc) from None
    if not readonly:
        _remove_stale_temporaries(folder)
    try:
        con = _connect(path, readonly)
        meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"out: {str(path)!r} is not a readable results store ({exc}); "
                         "allowed: a new folder or one holding a results store") from None
    if seed is not None and trials is not None:
        try:  # another process may have created the store a moment ago, for another run
            check_same_run(folder, meta, seed, trials)
        except StoreError:
            con.close()
            raise
    return ResultStore(folder, con, meta, readonly)


def make_folder(folder: str | Path) -> Path:
    """Make the folder of a new store (and its parents), or a :class:`StoreError` that says why not."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        raise _cannot_create(folder, exc) from None
    return folder


def _cannot_create(folder: Path, exc: OSError) -> StoreError:
    return StoreError(f"out: cannot create a results store in {str(folder)!r}: "
                      f"{exc.strerror or exc}; allowed: a folder that can be written")


def _remove_stale_temporaries(folder: Path) -> None:
    """Delete temporary files left by processes that were killed while writing them.

    Their names carry the writer's process id (``.NAME.PID.tmp``); a file whose
    writer is still alive is left alone.
    """
    for tmp in [*folder.glob(f".{STORE_FILE}.*.tmp*"), *folder.glob(f".{MANIFEST_FILE}.*.tmp")]:
        pid = tmp.name.split(".")[-2]  # .results.sqlite.PID.tmp[-wal], .manifest.json.PID.tmp
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)
        except PermissionError:  # alive, someone else's
            pass


def _create(path: Path, seed: int, trials: int, version: str | None) -> None:
    # Build the store in memory, write it to a temporary file and link that
    # into place, so a crash during creation never leaves a file that looks
    # like a store but is not one. In memory, SQLite makes no journal files
    # of its own on the way: the file system sees one file, written once.
    mem = sqlite3.connect(":memory:", isolation_level=None)
    try:
        mem.execute("BEGIN")
        for statement in _SCHEMA.split(";"):
            if statement.strip():
                mem.execute(statement)
        mem.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", [
            ("format", FORMAT), ("seed", str(seed)), ("trials", str(trials)),
            ("created_at", now()), ("created_by", version or ""),
            ("parameters", ",".join(param_names())),
        ])
        mem.execute(f"PRAGMA user_version = {STORE_VERSION}")
        mem.execute("COMMIT")
        image = bytearray(mem.serialize())
    finally:
        mem.close()
    # Bytes 18 and 19 of the header, the file format's write and read
    # versions: 2 is WAL mode (https://www.sqlite.org/fileformat2.html), so the
    # store opens in WAL mode without a journal-mode switch of its own.
    image[18:20] = b"\x02\x02"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    for extra in ("", "-wal", "-shm", "-journal"):
        Path(f"{tmp}{extra}").unlink(missing_ok=True)
    with open(tmp, "xb") as fh:  # buffered: a short write is retried or raised, never kept
        fh.write(image)
        fh.flush()
        os.fsync(fh.fileno())  # the one sync: durable before it has its name
    if os.path.getsize(tmp) != len(image):  # pragma: no cover - the file system lied
        tmp.unlink(missing_ok=True)
        raise OSError(5, "the new store file was not written whole")
    try:
        os.link(tmp, path)  # fails if another process created the store meanwhile: keep theirs
    except FileExistsError:
        pass
    except OSError:  # a file system without hard links
        if not path.exists():
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def export_table(df, csv: str | Path | None = None, parquet: str | Path | None = None) -> list[Path]:
    """Write a results DataFrame to CSV and/or Parquet, each file atomically.

    Dict- and list-valued columns (``params``, ``state_units``, the finish
    counts) are written as JSON text in CSV; in Parquet ``state_units`` stays a
    list of floats and the dicts are JSON text. NaN is an empty CSV cell and a
    Parquet null.
    """
    import io

    written = []
    flat = df.copy()
    for c in ("params", "finish_counts", "finish_unit_counts"):
        if c in flat.columns:
            flat[c] = [json.dumps(v, sort_keys=True) for v in flat[c]]
    if csv is not None:
        out = flat.copy()
        if "state_units" in out.columns:
            out["state_units"] = [json.dumps(list(v)) for v in out["state_units"]]
        written.append(atomic_write_text(csv, out.to_csv(index=False), "csv"))
    if parquet is not None:
        buf = io.BytesIO()
        out = flat.copy()
        if "state_units" in out.columns:
            out["state_units"] = [list(map(float, v)) for v in out["state_units"]]
        out.to_parquet(buf, index=False)
        written.append(atomic_write_bytes(parquet, buf.getvalue(), "parquet"))
    return written


__all__ = ["ResultStore", "StoreError", "open_store", "inspect_store", "check_compatible", "check_same_run",
           "make_folder", "PreparedRows", "export_table", "STORE_FILE", "MANIFEST_FILE", "STORE_VERSION"]
