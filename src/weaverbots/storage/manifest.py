"""``manifest.json``: a readable copy of a store's description and its runs.

The store itself is the authority: a run killed midway is in its ``runs``
table at once, and in ``manifest.json`` from the next run's end.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

from .schema import MANIFEST_FILE, StoreError


def write_manifest(folder: Path, manifest: Mapping[str, Any]) -> None:
    """Rewrite ``folder/manifest.json`` atomically (a reader never sees half a file).

    Written to a temporary file and renamed into place, without ``fsync``:
    the copy survives a crash of the process, and after a power cut the
    store, which is the authority, still has the manifest.
    """
    path = folder / MANIFEST_FILE
    tmp = path.with_name(f".{MANIFEST_FILE}.{os.getpid()}.tmp")
    try:
        tmp.write_text(manifest_text(manifest))
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise StoreError(f"out: cannot write {str(path)!r}: {exc.strerror or exc}; the store's points are "
                         "kept (it holds the manifest too); allowed: a disk with room") from None


def manifest_text(manifest: Mapping[str, Any]) -> str:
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
