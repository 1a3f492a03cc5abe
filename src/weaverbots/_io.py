"""Writing files so that nothing half-written is ever left behind."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import WeaverbotsError


class OutputError(WeaverbotsError):
    """An output path that cannot be written."""


def check_writable(path: str | Path, field: str = "out") -> Path:
    """Fail early, before any work, when ``path``'s folder cannot take the file."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(f"{field}: {str(p)!r} is a directory; allowed: a file path")
    if not parent.is_dir():
        raise OutputError(f"{field}: {str(p)!r}: folder {str(parent)!r} does not exist; allowed: a path in an existing folder")
    if not os.access(parent, os.W_OK):
        raise OutputError(f"{field}: {str(p)!r}: folder {str(parent)!r} is not writable")
    return p


def atomic_write_bytes(path: str | Path, data: bytes, field: str = "out") -> Path:
    """Write ``data`` to a temporary file beside ``path``, then rename it into place."""
    p = check_writable(path, field)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent if str(p.parent) else ".")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; give the usual mode
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return p


def atomic_write_text(path: str | Path, text: str, field: str = "out") -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"), field)
