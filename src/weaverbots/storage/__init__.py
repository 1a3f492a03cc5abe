"""The results store: one SQLite file per study, crash-safe point by point.

Layout of a store folder ``DIR``:

* ``DIR/results.sqlite``: the store (stdlib :mod:`sqlite3`, WAL journal);
* ``DIR/manifest.json``: a copy of the manifest, rewritten atomically at the
  end of every run (:mod:`.manifest`).

A store is bound, when created, to one root ``seed`` and one trial count
``trials``: every point in it was computed with them, so its rows can be
compared with each other. A point's key is ``(canonical params JSON, seed,
trials, dynamics version)``: a row of another dynamics version
(:mod:`weaverbots.dynamics`) is never reused, the point is computed again and
stored beside it. The engine is not part of the key (both engines give
identical outcomes) but each row records which engine computed it. The
tables and formats are described in :mod:`.schema`.

Crash safety: WAL with ``synchronous=NORMAL`` keeps every committed point
through a crash of the process (``kill -9``); a power cut may lose the last
few commits but never leaves a torn row. It avoids one ``fsync`` per point,
which would cost more than the fast engine spends on a point. A sweep
commits its finished points in groups a quarter of a second apart
(:data:`weaverbots.experiments.keeper.COMMIT_INTERVAL`): a crash costs at
most that much computing, and the rerun does it again. A store that fails
SQLite's quick integrity check is never written to.

Modules, by job: :mod:`.schema` (tables, formats), :mod:`.folder` (looking
at a folder without changing it), :mod:`.create` (making a new store file),
:mod:`.store` (:class:`ResultStore`, :func:`open_store`), :mod:`.manifest`
(``manifest.json``) and :mod:`.export` (CSV and Parquet).
"""

from __future__ import annotations

from .export import csv_text, export_table
from .folder import check_compatible, check_same_run, inspect_store, make_folder, remove_made, store_path
from .schema import FORMAT, MANIFEST_FILE, MEASURE_COLUMNS, STORE_FILE, STORE_VERSION, StoreError, now
from .store import PreparedRows, RawJSON, ResultStore, open_store

__all__ = ["ResultStore", "StoreError", "open_store", "inspect_store", "check_compatible", "check_same_run",
           "make_folder", "remove_made", "store_path", "PreparedRows", "RawJSON", "csv_text", "export_table", "now",
           "FORMAT", "MEASURE_COLUMNS", "STORE_FILE", "MANIFEST_FILE", "STORE_VERSION"]
