"""Export of result rows to CSV and Parquet files."""

from __future__ import annotations

import io
import json
from pathlib import Path

from .._io import write_bytes, write_text


def export_table(df, csv: str | Path | None = None, parquet: str | Path | None = None) -> list[Path]:
    """Write a results DataFrame to CSV and/or Parquet, each file atomically.

    Dict- and list-valued columns (``params``, ``state_units``, the finish
    counts) are written as JSON text in CSV; in Parquet ``state_units`` stays a
    list of floats and the dicts are JSON text. NaN is an empty CSV cell and a
    Parquet null.

    Parameters
    ----------
    df : pandas.DataFrame
        Result rows (:func:`weaverbots.results.rows_to_dataframe`).
    csv, parquet : str or Path, optional
        The files to write (Parquet needs pyarrow); either, both or neither.
    """
    written = []
    flat = _flat(df)
    if csv is not None:
        written.append(write_text(csv, _csv(flat), "csv"))
    if parquet is not None:
        buf = io.BytesIO()
        out = flat.copy()
        if "state_units" in out.columns:
            out["state_units"] = [list(map(float, v)) for v in out["state_units"]]
        out.to_parquet(buf, index=False)
        written.append(write_bytes(parquet, buf.getvalue(), "parquet"))
    return written


def csv_text(df) -> str:
    """A results DataFrame as the CSV text :func:`export_table` writes (``sweep --csv``).

    Parameters
    ----------
    df : pandas.DataFrame
        Result rows (:func:`weaverbots.results.rows_to_dataframe`).
    """
    return _csv(_flat(df))


def _flat(df):
    flat = df.copy()
    for c in ("params", "finish_counts", "finish_unit_counts"):
        if c in flat.columns:
            flat[c] = [json.dumps(v, sort_keys=True) for v in flat[c]]
    return flat


def _csv(flat) -> str:
    out = flat.copy()
    if "state_units" in out.columns:
        out["state_units"] = [json.dumps(list(v)) for v in out["state_units"]]
    return out.to_csv(index=False)
