"""A store's folder, looked at without changing it: is there a store, whose, is it whole.

Everything here reads only (the store file is opened read-only and
immutable), except :func:`make_folder` and the clean-up of what a failed or
killed writer left: a folder that holds another run's store, a damaged store
or something else is left exactly as it was.
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path
from typing import Mapping

from .. import dynamics as _dynamics
from .._io import remove_if_orphaned
from .schema import FORMAT, MANIFEST_FILE, READABLE_VERSIONS, STORE_FILE, STORE_VERSION, TABLES, StoreError


def store_path(folder: str | Path) -> Path:
    """The SQLite file of the store in ``folder``.

    Parameters
    ----------
    folder : str or Path
        The store's folder.
    """
    return Path(folder) / STORE_FILE


def damaged(path: Path, what: str) -> StoreError:
    """The error of a store file that cannot be used as it is; nothing was changed."""
    what = " ".join(str(what).split())
    return StoreError(f"out: {str(path)!r} is damaged or not a results store ({what}); nothing was changed; "
                      "allowed: a sound results store or a new folder (move the file aside: a rerun "
                      "recomputes its points)")


def inspect_store(folder: str | Path) -> dict[str, str] | None:
    """The ``meta`` of the store in ``folder`` without changing anything; None if there is none.

    Opens the file read-only, so a folder that turns out to hold another run's
    store, or something that is not a store, is left exactly as it was. The
    returned dict also holds ``store_version``, the store's format.

    Parameters
    ----------
    folder : str or Path
        The folder to look at.

    Raises
    ------
    StoreError
        ``folder`` is a file, or its ``results.sqlite`` is not a weaverbots store
        of a readable format (damaged, a table missing, not a database).
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise StoreError(f"out: {str(folder)!r} is a file; allowed: a folder (new, or holding a results store)")
    path = store_path(folder)
    if path.is_symlink() and not path.exists():  # a link to nothing: a store made there would be elsewhere
        raise StoreError(f"out: {str(path)!r} is a link to a file that does not exist; nothing was written; "
                         "allowed: a folder holding a weaverbots results store, or none")
    if not path.exists():
        return None
    if not path.is_file():
        raise StoreError(f"out: {str(path)!r} is not a file; allowed: a folder holding a weaverbots results store")
    try:
        # immutable=1: no -wal/-shm files are made, not a byte changes. Safe for
        # these reads: meta and user_version are written once, at creation,
        # straight into the main file (see create.py), never through the WAL,
        # and the tables are never dropped or made.
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro&immutable=1", uri=True)
        try:
            version = con.execute("PRAGMA user_version").fetchone()[0]
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            meta = dict(con.execute("SELECT key, value FROM meta").fetchall()) if "meta" in tables else {}
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise damaged(path, exc) from None
    missing = [t for t in TABLES if t not in tables]
    if missing and (version in READABLE_VERSIONS or meta.get("format") == FORMAT):  # ours, once
        raise damaged(path, f"the {', '.join(missing)} table{'s are' if len(missing) > 1 else ' is'} missing")
    if meta.get("format") != FORMAT or version not in READABLE_VERSIONS:
        raise StoreError(f"out: {str(path)!r} holds an incompatible store (format {meta.get('format')!r}, "
                         f"version {version}); nothing was changed; allowed: a {FORMAT} store of version "
                         f"{' or '.join(map(str, READABLE_VERSIONS))}, or a new folder")
    for key in ("seed", "trials"):
        if not str(meta.get(key, "")).isdigit():
            raise damaged(path, f"its meta table has no valid {key}")
    return {**meta, "store_version": str(version)}


def check_compatible(folder: str | Path, seed: int, trials: int) -> dict[str, str] | None:
    """Check, read-only, that ``folder`` is new or holds a store this run may use.

    That is a store of this ``seed`` and ``trials``, in a format that can
    hold rows of the current dynamics version. Returns the store's meta
    (None when there is no store yet).

    The folder may hold other files (a sweep writes beside them), but not
    another study's (:func:`weaverbots.study_folder.claim`: a tune's, a
    reproduction's...): the store is a sweep's mark.

    Parameters
    ----------
    folder : str or Path
        The folder to look at.
    seed, trials : int
        The run's root seed and trials per point.

    Raises
    ------
    StoreError
        When the folder holds a different run's store or something else.
    OutputError
        When it is another study's folder.
    """
    from ..study_folder import claim

    if Path(folder).is_dir():
        claim(folder, "sweep", None, strict=False)
    meta = inspect_store(folder)
    if meta is None:
        return None
    check_same_run(folder, meta, seed, trials)
    return meta


def check_same_run(folder: str | Path, meta: Mapping[str, str], seed: int, trials: int) -> None:
    """A :class:`StoreError` unless the store's ``meta`` says this run (its ``seed``,
    ``trials`` and dynamics version) may add points to it.

    Parameters
    ----------
    folder : str or Path
        The store's folder, as the error names it.
    meta : mapping of str to str
        The store's meta (:func:`inspect_store`).
    seed, trials : int
        The run's root seed and trials per point.
    """
    have = (int(meta["seed"]), int(meta["trials"]))
    if have != (seed, trials):
        raise StoreError(
            f"out: {str(folder)!r} holds the store of another run (seed={have[0]}, trials={have[1]}), "
            f"not seed={seed}, trials={trials}; allowed: the same --seed and --trials, or a new folder"
        )
    version, dyn = int(meta.get("store_version", STORE_VERSION)), _dynamics.DYNAMICS_VERSION
    if version < 2 and dyn != 1:
        raise StoreError(
            f"out: {str(folder)!r} holds a store of format {version}, whose rows are all of dynamics "
            f"version 1 and which cannot hold rows of this package's dynamics version {dyn}; nothing was "
            "changed; allowed: a new folder (move this one aside: a rerun recomputes its points)")


def make_folder(folder: str | Path) -> list[Path]:
    """Make the folder of a new store (and its parents), or a :class:`StoreError` that says why not.

    Returns the folders made, deepest first (none if it was there), for
    :func:`remove_made` to take away should the store not be made.

    Parameters
    ----------
    folder : str or Path
        The folder to make.
    """
    folder = Path(folder)
    made = []
    for p in (folder, *folder.parents):
        if p.exists():
            break
        made.append(p)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        remove_made(made)
        raise cannot_create(folder, exc) from None
    return made


def remove_made(made: list[Path]) -> None:
    """Remove folders :func:`make_folder` made, deepest first, if they are still empty.

    Parameters
    ----------
    made : list of Path
        What :func:`make_folder` returned.
    """
    for p in made:
        try:
            p.rmdir()
        except OSError:  # not empty (someone else's now) or gone: leave it
            return


def cannot_create(folder: Path, exc: OSError) -> StoreError:
    """The error of a store that could not be made (a full disk, no permission)."""
    return StoreError(f"out: cannot create a results store in {str(folder)!r}: "
                      f"{exc.strerror or exc}; nothing was left behind; allowed: a folder that can be written")


def remove_stale_temporaries(folder: Path) -> None:
    """Delete temporary files left by processes that were killed while writing them.

    Their names carry the writer's process id (``.NAME.PID.tmp``); a file whose
    writer is still alive is left alone.
    """
    for tmp in [*folder.glob(f".{STORE_FILE}.*.tmp*"), *folder.glob(f".{MANIFEST_FILE}.*.tmp")]:
        # .results.sqlite.PID.tmp[-wal], .manifest.json.PID.tmp
        remove_if_orphaned(tmp, tmp.name.split(".")[-2])
