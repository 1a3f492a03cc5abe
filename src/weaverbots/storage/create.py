"""Making a new store file: whole and in WAL mode from its first byte, or not at all."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

from .. import dynamics as _dynamics
from ..results import param_names
from .schema import FORMAT, SCHEMA, STORE_VERSION, now


def create_store_file(path: Path, seed: int, trials: int, version: str | None) -> None:
    """Create the store file ``path`` for a run of ``seed`` and ``trials``.

    The store is built in memory, written to a temporary file and linked into
    place, so a crash (or a full disk) during creation never leaves a file
    that looks like a store but is not one. In memory, SQLite makes no
    journal files of its own on the way: the file system sees one file,
    written once. If another process created the store meanwhile, theirs is
    kept.

    Raises
    ------
    OSError
        The file could not be written (nothing is left behind).
    """
    mem = sqlite3.connect(":memory:", isolation_level=None)
    try:
        mem.execute("BEGIN")
        for statement in SCHEMA.split(";"):
            if statement.strip():
                mem.execute(statement)
        mem.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", [
            ("format", FORMAT), ("seed", str(seed)), ("trials", str(trials)),
            ("created_at", now()), ("created_by", version or ""),
            ("parameters", ",".join(param_names())), ("dynamics", str(_dynamics.DYNAMICS_VERSION)),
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
    try:
        with open(tmp, "xb") as fh:  # buffered: a short write is retried or raised, never kept
            fh.write(image)
            fh.flush()
            os.fsync(fh.fileno())  # the one sync: durable before it has its name
        try:
            os.link(tmp, path)  # fails if another process created the store meanwhile: keep theirs
        except FileExistsError:
            pass
        except OSError:  # a file system without hard links
            if not path.exists():
                os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
