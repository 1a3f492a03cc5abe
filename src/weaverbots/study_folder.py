"""Study folders: each says what study it holds, and no command writes into another's.

Every study command (``sweep``, ``reproduce``, ``reproduce --calibrate``,
``tune``, ``compare``, ``conjecture``, ``firmware``, and those to come, e.g.
``robustness``, ``embodied``) writes a folder, and resumes from it on a rerun.
The folder's *kind* (which command) and *key* (the settings that make it one
study: seed, trials, plan...) are its identity. Before anything is written,
a command **claims** the folder; just before its first write it **creates**
it, which writes the mark first::

    from weaverbots.study_folder import claim

    study = claim(out, "robustness", {"seed": seed, "trials": trials, "plan": asdict(plan)},
                  outputs=OUTPUTS, folders=("store",))   # checks only; nothing is written
    ...                                                    # the other checks, a cluster's connection
    folder = study.create()                                # the folder, then its mark; then the work

:func:`claim` allows a path that does not exist (in a writable folder), an
empty folder, or a folder of the same kind and key; it refuses, with one
line naming the folder and what is allowed, a file, a folder of another
kind (a conjecture's for ``tune``, a sweep's results store for
``reproduce``), a folder of the same kind with other key settings (another
seed's compare study), a folder holding anything else (a user's own
files), an output name or sub-folder that is a link, a FIFO or a device,
and a folder that is not writable. Nothing is written by a refusal, nor by
a claim that succeeds.

The mark is :data:`MARK_FILE`, JSON: ``{"format": "weaverbots-study",
"kind", "key", "written_by", "version"}``. Two kinds need no mark file: a
sweep's folder is marked by its results store (``results.sqlite``, whose
``meta`` records the seed and trials: :mod:`weaverbots.storage` checks
them), and a folder written before marks existed is known by its own file
(:data:`LEGACY`); such a folder is marked when it is next written. A sweep
(``strict=False``) also writes into a folder holding other files, as it
always has; it never writes into another study's.

A key of None claims a folder of the kind whatever its key (``reproduce
--calibrate`` writes into a reproduction's folder); a mark written with no
key takes the key of the next claim that has one.
"""

from __future__ import annotations

import json
import os
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from ._io import STUDY_MARK, OutputError, ensure_folder, write_text

__all__ = ["MARK_FILE", "StudyFolder", "claim", "kind_of", "LEGACY"]

#: The file that marks a study folder: its kind and key.
MARK_FILE = STUDY_MARK
FORMAT = "weaverbots-study"

#: A folder's kind from before marks, by a file only that kind writes; ``study.sqlite3``
#: (tune, conjecture and the calibration alike) is told apart by the names of its studies.
LEGACY = (("results.sqlite", "sweep"), ("reproduce.json", "reproduce"), ("claims.json", "reproduce"),
          ("tuned.json", "compare"), ("weaverbots_config.h", "firmware"), ("embodied.json", "embodied"),
          ("study.sqlite3", None))

#: The command that writes each kind (the default: ``weaverbots KIND``).
WRITERS = {"calibration": "weaverbots reproduce --calibrate"}


def _version() -> str:
    # not weaverbots.__version__: the package's root imports every layer, this module sits near the bottom
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("weaverbots")
    except PackageNotFoundError:  # pragma: no cover - a source tree that is not installed
        return "0.0.0+unknown"


def writer_of(kind: str) -> str:
    return WRITERS.get(kind, f"weaverbots {kind}")


def _plain(key: Any) -> Any:
    """``key`` as JSON gives it back (tuples as lists), for comparing with a mark."""
    return json.loads(json.dumps(key, sort_keys=True, default=str))


def _short(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, default=str, separators=(",", ":"))
    return text if len(text) <= 60 else text[:57] + "..."


def _record_kind(path: Path) -> str | None:
    """tune, calibration or conjecture, from the study names in an Optuna record; None if unreadable."""
    try:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
        try:
            names = {r[0] for r in con.execute("SELECT study_name FROM studies")}
        finally:
            con.close()
    except (sqlite3.Error, OSError, ValueError):
        return None
    if not names:
        return None
    return "tune" if names == {"tune"} else "calibration" if names == {"calibration"} else "conjecture"


def _read_mark(mark: Path, field: str) -> tuple[str, Any]:
    """``(kind, key)`` of a mark file, or an :class:`OutputError` saying what is wrong with it."""
    if mark.is_symlink() or not mark.is_file():
        raise OutputError(f"{field}: {str(mark)!r} exists and is not a regular file; nothing was written; "
                          "allowed: a study folder whose mark is the file its command wrote")
    try:
        data = json.loads(mark.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("kind"), str):
            raise ValueError("not a weaverbots study mark")
        return data["kind"], data.get("key")
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        why = " ".join(str(exc).split())[:120]
        raise OutputError(f"{field}: {str(mark)!r} is not a study mark ({why}); nothing was written; "
                          "allowed: the mark as its command wrote it (or move the folder aside and start anew)"
                          ) from None


def kind_of(path: str | os.PathLike, field: str = "out") -> tuple[str | None, Any, bool]:
    """``(kind, key, marked)`` of an existing folder: from its mark, else from a file of
    :data:`LEGACY` (key None); ``(None, None, False)`` for a folder of no study.

    Parameters
    ----------
    path : path-like
        The folder.
    field : str
        The option an error about it names.
    """
    p = Path(path)
    mark = p / MARK_FILE
    if mark.exists() or mark.is_symlink():
        kind, key = _read_mark(mark, field)
        return kind, key, True
    for name, kind in LEGACY:
        q = p / name
        if q.is_file() and not q.is_symlink():
            kind = kind or _record_kind(q)  # a record that is no Optuna study's marks nothing
            if kind is not None:
                return kind, None, False
    return None, None, False


@dataclass(frozen=True)
class StudyFolder:
    """A folder claimed for a study (:func:`claim`); :meth:`create` makes it and writes its mark.

    Attributes
    ----------
    path : Path
    kind : str
    key : object
        The key settings (JSON-ready), or None: any.
    marked : bool
        The folder holds this kind's mark already, with this key.
    legacy : bool
        A folder of this kind from before marks (its key was not recorded: the
        command checks it from its own files).
    field : str
        The option its errors name (``out``).
    writer : str
        The command that writes this kind, as its errors name it.
    """

    path: Path
    kind: str
    key: Any
    marked: bool = False
    legacy: bool = False
    field: str = "out"
    writer: str = ""

    def create(self) -> Path:
        """Make the folder (and its parents) and write its mark, unless it holds it already.

        Call it just before the command's first write, after every other
        check: the mark is that first write, so an interrupted run is
        recognised on its rerun.
        """
        ensure_folder(self.path, self.field)
        if not self.marked and not (self.kind == "sweep"):
            write_text(self.path / MARK_FILE, json.dumps({
                "format": FORMAT, "kind": self.kind, "key": self.key, "written_by": self.writer,
                "version": _version()}, indent=1, sort_keys=True, default=str) + "\n", self.field,
                protect_store=False)  # the one writer of a mark, which outputs otherwise never replace
        return self.path

    def other_settings(self, theirs: Mapping[str, Any] | Any, ours: Any = None) -> OutputError:
        """The error of a folder of this kind whose settings are ``theirs``, not ``ours`` (default: this
        claim's key): for a folder from before marks, whose settings the command reads from its own files.

        Parameters
        ----------
        theirs : mapping or JSON-ready object
            The settings the folder's own files record.
        ours : JSON-ready object, optional
            This run's settings (default: the claim's key).
        """
        return _other_key(self.path, self.kind, _plain(theirs), _plain(self.key if ours is None else ours),
                          self.field)


def _differences(theirs: Any, ours: Any, at: str = "") -> list[str]:
    """``trials 20 there, 40 here`` for each setting that differs, nested ones by their path
    (``plan.trials``), so that the one that differs is named, not a shortened whole."""
    if isinstance(theirs, dict) and isinstance(ours, dict):
        out = []
        for k in sorted(set(theirs) | set(ours), key=str):
            if theirs.get(k) != ours.get(k):
                out += _differences(theirs.get(k), ours.get(k), f"{at}.{k}" if at else str(k))
        return out
    return [f"{at + ' ' if at else ''}{_short(theirs)} there, {_short(ours)} here"]


def _other_key(p: Path, kind: str, theirs: Any, ours: Any, field: str) -> OutputError:
    diff = _differences(theirs, ours)
    if len(diff) > 4:
        diff = diff[:4] + [f"{len(diff) - 4} more"]
    return OutputError(f"{field}: {str(p)!r} holds {_a(kind)} study of other settings ({'; '.join(diff)}); "
                       f"nothing was written; allowed: the same settings, or a new --{field}")


def claim(path: str | os.PathLike, kind: str, key: Any, *, outputs: Sequence[str] = (),
          folders: Sequence[str] = (), field: str = "out", strict: bool = True) -> StudyFolder:
    """Claim ``path`` for a study of ``kind`` with ``key`` (see the module docstring); nothing is written.

    Parameters
    ----------
    path : path-like
        The study's folder (``--out``).
    kind : str
        The command: ``sweep``, ``reproduce``, ``calibration``, ``tune``,
        ``compare``, ``conjecture``, ``firmware``, or a new command's name.
    key : JSON-ready object or None
        The settings a rerun must match to continue the study (the budget of
        a search, which may grow, is not one); None: any.
    outputs : sequence of str
        The files the command writes there: each must be free or a regular file.
    folders : sequence of str
        The sub-folders it writes (results stores): each free or a folder, not a link.
    field : str
        The option named in an error.
    strict : bool
        Refuse a folder that holds files of no study (False: a sweep's rule).

    Returns
    -------
    StudyFolder

    Raises
    ------
    OutputError
        One line naming the folder and what is allowed.
    """
    p = Path(path)
    writer = writer_of(kind)
    allowed = f"allowed: a new or empty folder, or a folder written by {writer}"
    ours = None if key is None else _plain(key)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{field}: {str(p)!r} is not a folder; nothing was written; {allowed}")
    marked = legacy = False
    if p.is_dir():
        for name in (*outputs, MARK_FILE):
            q = p / name
            if (q.exists() or q.is_symlink()) and (q.is_symlink() or not q.is_file()):
                # never write through a link or into a FIFO or device left in the folder
                raise OutputError(f"{field}: {str(q)!r} exists and is not a regular file; nothing was written; "
                                  f"allowed: a folder whose {name} is a regular file or absent")
        for name in folders:
            q = p / name
            if (q.exists() or q.is_symlink()) and (q.is_symlink() or not q.is_dir()):
                raise OutputError(f"{field}: {str(q)!r} exists and is not a folder; nothing was written; "
                                  f"allowed: a folder whose {name} is a folder {writer} wrote, or absent")
        other, theirs, has_mark = kind_of(p, field)
        if other is not None and other != kind:
            raise OutputError(f"{field}: {str(p)!r} holds {_a(other)} study, which {writer_of(other)} wrote, "
                              f"not {_a(kind)} study; nothing was written; {allowed}")
        if other is None and strict and any(p.iterdir()):
            raise OutputError(f"{field}: {str(p)!r} holds files but no {MARK_FILE}: it is not a folder "
                              f"{writer} wrote; nothing was written; {allowed}")
        if has_mark and theirs is not None and ours is not None and theirs != ours:
            raise _other_key(p, kind, theirs, ours, field)
        marked = has_mark and (theirs == ours or ours is None)
        legacy = other == kind and not has_mark
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"{field}: {str(p)!r} is not writable; allowed: a folder this user can write")
    else:
        parent = p.parent if str(p.parent) else Path(".")
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise OutputError(f"{field}: {str(p)!r} cannot be made: {str(parent)!r} is not a folder; "
                              f"nothing was written; {allowed}")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"{field}: {str(p)!r} cannot be made: folder {str(parent)!r} is not writable; "
                              "allowed: a folder this user can write")
    return StudyFolder(p, kind, ours, marked, legacy, field, writer)


def _a(kind: str) -> str:
    """``a tune``, ``an embodied``: the article of a study's kind."""
    return f"{'an' if kind[:1] in 'aeiou' else 'a'} {kind}"
