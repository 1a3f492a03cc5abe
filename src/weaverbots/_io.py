"""Every output file the package writes goes through here.

Outputs never destroy inputs. Before any work, :func:`check_output` decides how
a target is written, or refuses it with an :class:`OutputError`:

* ``-`` is standard output;
* a target that is not a regular file (a FIFO, a character device such as
  ``/dev/null``, ``/dev/stdout`` or ``/dev/full``, a process substitution's
  ``/dev/fd/N``), or the very file this process's standard output or error
  already writes to, is written *in place*: replacing it would turn a pipe or
  a device entry into a regular file;
* a regular file is replaced atomically: the data go to a temporary file
  beside it (``.NAME.PID-XXXX.tmp``), which is synced and renamed over it, so
  the target is either the complete new file or what was there before. A
  symbolic link keeps pointing where it pointed: the file it names is replaced.

Refused, with the field, the path and what is allowed: a results store and
every file of a store folder (``results.sqlite`` and its ``-wal``, ``-shm``,
``-journal`` files, ``manifest.json``), any other SQLite database, a study
folder's mark (:data:`STUDY_MARK`; study folders themselves are
:mod:`weaverbots.study_folder`'s), a file that
is an input of this command (a plugin, scenario or trace file it read, see
:func:`protect`), a read-only file, a directory, a block device or socket, a
missing or unwritable folder.

A full disk (or any other failure of the write) is an :class:`OutputError`,
one line, with the temporary file removed and the target untouched. A
temporary file left by a process killed outright (``kill -9``) is removed by
the next write to the same target.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from .errors import WeaverbotsError

#: The standard-output target.
STDOUT = "-"

#: Files of a results store folder (kept in step with :mod:`weaverbots.storage`).
_STORE_FILE = "results.sqlite"
_STORE_NAMES = (_STORE_FILE, f"{_STORE_FILE}-wal", f"{_STORE_FILE}-shm", f"{_STORE_FILE}-journal",
                "manifest.json")
_SQLITE_MAGIC = b"SQLite format 3\x00"
#: The file that marks a study folder (:mod:`weaverbots.study_folder`): no output replaces it.
STUDY_MARK = "weaverbots-study.json"
_FULL = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))

#: Files this process read as inputs (resolved paths): never an output.
_inputs: set[str] = set()


class OutputError(WeaverbotsError):
    """An output path that cannot, or may not, be written."""


@dataclass(frozen=True)
class Target:
    """How an output is written: ``kind`` is ``stdout``, ``inplace`` or ``file``.

    ``path`` is the file to open (for ``file``, the real path, so a symbolic
    link is kept); ``shown`` is the path as the user wrote it.
    """

    kind: str
    path: str
    shown: str
    field: str


def protect(path: str | os.PathLike) -> None:
    """Mark ``path`` as an input of this command: no output may replace it."""
    with contextlib.suppress(OSError, ValueError):
        _inputs.add(os.path.realpath(path))


def is_stdout(path: str | os.PathLike | None) -> bool:
    """True for ``-`` and for a path that is this process's standard output (``/dev/stdout``...)."""
    if path is None:
        return False
    if str(path) == STDOUT:
        return True
    return _std_fd(str(path)) == 1


def _refuse(field: str, shown: str, why: str, allowed: str = "a new file name, or a file it may replace") -> OutputError:
    return OutputError(f"{field}: {shown!r} {why}; nothing was written; allowed: {allowed}")


def _same_as_std_stream(st: os.stat_result) -> bool:
    for fd in (1, 2):
        try:
            other = os.fstat(fd)
        except OSError:
            continue
        if (other.st_dev, other.st_ino) == (st.st_dev, st.st_ino):
            return True
    return False


def _is_store_file(p: Path, real: str) -> str | None:
    """Why ``p`` is a results store's file (or another database), or None."""
    for candidate in {str(p), real}:
        c = Path(candidate)
        if c.name in _STORE_NAMES and (c.parent / _STORE_FILE).exists():
            return f"is part of the results store in {str(c.parent)!r}"
    try:
        with open(real, "rb") as fh:
            head = fh.read(len(_SQLITE_MAGIC))
    except OSError:
        return None
    if head == _SQLITE_MAGIC:
        return "is an SQLite database (a results store?)"
    if STUDY_MARK in (p.name, Path(real).name):
        return "is the mark of a study folder"
    return None


def check_output(path: str | os.PathLike, field: str = "out", *, protect_store: bool = True) -> Target:
    """Decide how ``path`` is written, or refuse it, before any work is done.

    Parameters
    ----------
    path : str or path-like
        The target as the user gave it; ``-`` is standard output.
    field : str
        The option it came from, for the error message (``csv``, ``trace``...).
    protect_store : bool
        Refuse store files and databases (True everywhere but the store itself).

    Returns
    -------
    Target

    Raises
    ------
    OutputError
        For every target it may not write; see the module docstring.
    """
    shown = str(path)
    if shown == STDOUT:
        return Target("stdout", STDOUT, shown, field)
    if not shown.strip():
        raise OutputError(f"{field}: an empty path is not allowed; allowed: a file path, or - for standard output")
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as exc:  # e.g. a component that is a file, a path too long
        raise _refuse(field, shown, f"cannot be used ({exc.strerror or exc})", "a path in an existing folder") from None
    real = os.path.realpath(p)
    if st is not None:
        mode = st.st_mode
        if stat.S_ISDIR(mode):
            raise _refuse(field, shown, "is a directory", "a file path")
        if not stat.S_ISREG(mode):
            if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
                if not os.access(p, os.W_OK):
                    raise _refuse(field, shown, "is not writable", "a pipe or device this user may write")
                return Target("inplace", str(p), shown, field)
            raise _refuse(field, shown, "is a block device or a socket, never an output",
                          "a regular file, a pipe, a character device or -")
        if protect_store:  # first: `--csv /dev/stdout >> D/results.sqlite` must not append to a store
            why = _is_store_file(p, real)
            if why:
                raise _refuse(field, shown, why + ", which an output never replaces")
        if real in _inputs:
            raise _refuse(field, shown, "is an input of this command, which an output never replaces")
        if _same_as_std_stream(st):
            # e.g. --csv /dev/stdout with stdout sent to a file: write to that stream
            return Target("inplace", str(p), shown, field)
        if not os.access(real, os.W_OK) or not st.st_mode & 0o222:
            # the mode too: for root, access() says yes to every file
            raise _refuse(field, shown, "is read-only")
    else:
        if protect_store:
            why = _is_store_file(p, real)
            if why:
                raise _refuse(field, shown, why + ", which an output never replaces")
    parent = Path(real).parent
    if not parent.is_dir():
        raise _refuse(field, shown, f"is in the folder {str(p.parent)!r}, which does not exist",
                      "a path in an existing folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _refuse(field, shown, f"is in the folder {str(p.parent)!r}, which is not writable",
                      "a path in a writable folder")
    return Target("file", real, shown, field)


def check_writable(path: str | os.PathLike, field: str = "out") -> Path:
    """:func:`check_output` for callers that only need the verdict (returns ``path``)."""
    check_output(path, field)
    return Path(path)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _failure(target: Target, exc: OSError) -> OutputError:
    if target.kind == "file":
        kept = "the file there before is unchanged" if os.path.lexists(target.path) else "nothing was written"
    else:
        kept = "what it received may be incomplete"
    if exc.errno in _FULL:
        return OutputError(f"{target.field}: cannot write {target.shown!r}: the disk is full "
                           f"({os.strerror(exc.errno)}); {kept}; allowed: free some space, or write elsewhere")
    if exc.errno == errno.EPIPE:
        return OutputError(f"{target.field}: cannot write {target.shown!r}: its reader closed the pipe; {kept}")
    return OutputError(f"{target.field}: cannot write {target.shown!r}: {exc.strerror or exc}; {kept}; "
                       "allowed: a path this user can write")


def _temporary(target: Path) -> tuple[int, str]:
    """A new temporary file beside ``target``, named after it and this process."""
    _remove_stale(target)
    while True:
        tmp = target.with_name(f".{target.name}.{os.getpid()}-{secrets.token_hex(3)}.tmp")
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600), str(tmp)
        except FileExistsError:  # pragma: no cover - 16M names
            continue


def remove_if_orphaned(tmp: Path, pid: str) -> None:
    """Delete the temporary file ``tmp`` if its writer, process ``pid``, is gone.

    Temporaries carry their writer's process id in their names; a file whose
    writer is alive (ours, or someone else's) is left alone.
    """
    if not pid.isdigit() or int(pid) == os.getpid():
        return
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        tmp.unlink(missing_ok=True)
    except PermissionError:  # alive, someone else's
        pass


def _remove_stale(target: Path) -> None:
    """Delete temporaries of ``target`` whose writer process is gone (killed outright)."""
    with contextlib.suppress(OSError):
        for tmp in target.parent.glob(f".{target.name}.*.tmp"):
            remove_if_orphaned(tmp, tmp.name[len(target.name) + 2:].split("-")[0])


def _final_mode(target: Path) -> int:
    try:
        return stat.S_IMODE(os.stat(target).st_mode)  # a replaced file keeps its mode
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask  # mkstemp makes 0600; give the usual mode


def _replace(target: Target, fill) -> None:
    """Write a regular file atomically: ``fill(fd)`` writes the temporary file."""
    dest = Path(target.path)
    fd, tmp = _temporary(dest)
    try:
        try:
            os.fchmod(fd, _final_mode(dest))
            fill(fd)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, dest)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _failure(target, exc) from None
        raise


def _std_fd(path: str) -> int | None:
    """1 or 2 when ``path`` is this process's standard output or error (``/dev/stdout``...)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    for fd in (1, 2):
        with contextlib.suppress(OSError):
            if os.path.samestat(st, os.fstat(fd)):
                return fd
    return None


def _in_place(target: Target, fill) -> None:
    if target.kind == "stdout":
        fd, close = 1, False
    else:
        fd = _std_fd(target.path)
        close = fd is None
        if close:
            # No O_TRUNC, no O_CREAT: a pipe or a device is written as it is.
            fd = os.open(target.path, os.O_WRONLY)
    if fd in (1, 2):
        (sys.stdout if fd == 1 else sys.stderr).flush()  # what was printed before comes first
    try:
        fill(fd)
    except OSError as exc:
        if exc.errno == errno.EPIPE and fd == 1:
            raise  # `| head`: the command line stops quietly, as shell tools do
        raise _failure(target, exc) from None
    finally:
        if close:
            os.close(fd)


def write_bytes(path: str | os.PathLike, data: bytes, field: str = "out", *, protect_store: bool = True) -> Path:
    """Write ``data`` to ``path`` as the module docstring says (atomically for a file).

    Returns
    -------
    Path
        ``path`` as given.
    """
    target = check_output(path, field, protect_store=protect_store)
    fill = lambda fd: _write_all(fd, data)  # noqa: E731
    if target.kind == "file":
        _replace(target, fill)
    else:
        _in_place(target, fill)
    return Path(path)


def write_text(path: str | os.PathLike, text: str, field: str = "out", *, protect_store: bool = True) -> Path:
    """:func:`write_bytes` of ``text`` in UTF-8."""
    return write_bytes(path, text.encode("utf-8"), field, protect_store=protect_store)


@contextlib.contextmanager
def output_file(path: str | os.PathLike, field: str = "out") -> Iterator[Path]:
    """Yield a temporary file name for a writer that insists on a name (matplotlib, ffmpeg).

    On success its content goes to ``path`` (renamed into place for a regular
    file, copied for ``-``, a pipe or a device); on a failure or an interrupt
    it is removed and ``path`` is untouched. The temporary file has ``path``'s
    suffix, for writers that pick the format by it.
    """
    target = check_output(path, field)
    suffix = Path(target.shown).suffix
    if target.kind == "file":
        dest = Path(target.path)
        _remove_stale(dest)
        folder = dest.parent
        prefix = f".{dest.name}.{os.getpid()}-"
    else:
        folder, prefix = None, f".weaverbots-{os.getpid()}-"
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=f"{suffix}.tmp" if target.kind == "file" else suffix,
                               dir=folder)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        try:
            yield tmp_path
        except OSError as exc:
            raise _failure(target, exc) from None
        if target.kind == "file":
            try:
                os.chmod(tmp, _final_mode(Path(target.path)))
                with open(tmp, "rb+") as fh:
                    os.fsync(fh.fileno())
                os.replace(tmp, target.path)
            except OSError as exc:
                raise _failure(target, exc) from None
        else:
            def fill(out_fd: int) -> None:
                with open(tmp, "rb") as src:
                    while block := src.read(1 << 20):
                        _write_all(out_fd, block)

            _in_place(target, fill)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def ensure_folder(path: str | os.PathLike, field: str = "out") -> Path:
    """Make an output folder (and its parents), or an :class:`OutputError` saying why not."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise _refuse(field, str(p), "is a file, not a folder", "a folder path") from None
    except OSError as exc:
        if exc.errno in _FULL:
            raise OutputError(f"{field}: cannot create the folder {str(p)!r}: the disk is full; "
                              "allowed: free some space, or write elsewhere") from None
        raise OutputError(f"{field}: cannot create the folder {str(p)!r}: {exc.strerror or exc}; "
                          "allowed: a folder this user can write") from None
    return p


__all__ = ["OutputError", "Target", "check_output", "check_writable", "write_bytes", "write_text",
           "output_file", "protect", "is_stdout", "ensure_folder", "STDOUT", "STUDY_MARK"]
