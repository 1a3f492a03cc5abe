"""The store's files and tables: names, format versions, the SQL that makes them.

Tables (``PRAGMA user_version`` = :data:`STORE_VERSION`):

``meta(key, value)``
    ``format``, ``seed``, ``trials``, ``created_at``, ``created_by``,
    ``parameters`` (the parameter names when it was made) and ``dynamics``
    (the dynamics version of its creator). Written once, at creation.
``runs(run_id, started_at, ended_at, status, command, grid, seed, trials,
engine, version, dynamics, points_total, points_computed, points_reused)``
    The manifest: one row per run, ``status`` ``running`` until it ends
    ``complete``, ``interrupted`` (Ctrl-C, SIGTERM) or ``failed`` (an error,
    e.g. a lost cluster); a run killed outright stays ``running``, which is
    the truth.
``points(params_json, seed, trials, dynamics, ...measures..., engine, version, run_id)``
    One row per point and dynamics version, keyed by ``(params_json, seed,
    trials, dynamics)``: a point is never stored twice under one version,
    and the rows of another version are kept beside, never reused.

Format 1 (every store written before dynamics versions were recorded) is the
same without the ``dynamics`` columns and key: all its rows are of dynamics
version 1. It stays readable, and writable by runs of dynamics version 1 (a
rerun reuses its rows and adds its new points to it, in its own format); a
run of another version refuses it before any work (move it aside: a rerun
in a new folder recomputes everything).
"""

from __future__ import annotations

import datetime as _dt

from ..errors import WeaverbotsError
from ..results import MEASURE_TYPES, MEASURES

STORE_FILE = "results.sqlite"
MANIFEST_FILE = "manifest.json"
FORMAT = "weaverbots-results"
#: The store format this package writes; :data:`READABLE_VERSIONS` it reads.
STORE_VERSION = 2
READABLE_VERSIONS = (1, 2)

#: Measure columns of a point row, in order, with their SQLite types.
MEASURE_COLUMNS = MEASURE_TYPES

#: The tables every store has.
TABLES = ("meta", "runs", "points")


class StoreError(WeaverbotsError):
    """A store folder that cannot be used: not a store, damaged, or another run's store."""


def now() -> str:
    """The current UTC time in ISO 8601, to the microsecond."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="microseconds")


SCHEMA = f"""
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
    dynamics INTEGER,
    points_total INTEGER,
    points_computed INTEGER,
    points_reused INTEGER
);
CREATE TABLE points (
    params_json TEXT NOT NULL,
    seed INTEGER NOT NULL,
    trials INTEGER NOT NULL,
    dynamics INTEGER NOT NULL,
    scenario TEXT NOT NULL,
    point_seed TEXT NOT NULL,
    {", ".join(f"{n} {t}" for n, t in MEASURE_COLUMNS)},
    engine TEXT NOT NULL,
    version TEXT NOT NULL,
    run_id INTEGER,
    computed_at TEXT NOT NULL,
    PRIMARY KEY (params_json, seed, trials, dynamics)
) WITHOUT ROWID;
"""


def point_columns(store_version: int) -> tuple[str, ...]:
    """The ``points`` table's columns in a store of this format."""
    dyn = ("dynamics",) if store_version >= 2 else ()
    return ("params_json", "seed", "trials", *dyn, "scenario", "point_seed", *MEASURES, "engine", "version",
            "run_id", "computed_at")


def insert_sql(store_version: int) -> str:
    """The statement that stores a point, keeping one already there.

    ON CONFLICT DO NOTHING: unlike INSERT OR IGNORE, a row missing a column
    is an error, not silently dropped.
    """
    cols = point_columns(store_version)
    return (f"INSERT INTO points ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))}) "
            "ON CONFLICT DO NOTHING")


def select_sql(store_version: int) -> str:
    """The statement that reads every point, as :func:`point_columns` of the current format."""
    cols = [c if c != "dynamics" or store_version >= 2 else "1 AS dynamics"
            for c in point_columns(STORE_VERSION)]
    return f"SELECT {', '.join(cols)} FROM points ORDER BY run_id, computed_at, params_json"
