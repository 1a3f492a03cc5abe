"""Result rows: one tidy row per point, the same whether computed now or read from a store.

A row carries everything needed to reproduce its point: every parameter by
its MODEL.md name, ``params`` as a dict, the scenario's name, the root
``seed``, the point's own ``point_seed``, the ``dynamics`` version of the
model that computed it, the engine and the package version. This module is
a leaf of the package (it imports only :mod:`weaverbots.params` and
:mod:`weaverbots.dynamics`), so the sweep runner and the results store can both
build rows without importing each other (and :data:`weaverbots.rules.CODE_MEMBER`, the
member a store's key adds for a user's rule).
"""

from __future__ import annotations

import functools
import json
import math
import operator
from typing import Any, Mapping, Sequence

from .dynamics import DYNAMICS_VERSION
from .params import defaults, names
from .rules import CODE_MEMBER

#: The measures of a point (MODEL.md section 6) with their SQLite types, in row order.
MEASURE_TYPES = (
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

#: The measures' names, in row order.
MEASURES = tuple(name for name, _ in MEASURE_TYPES)

#: Measures that are dicts in a row and JSON text in a store.
DICT_MEASURES = ("finish_counts", "finish_unit_counts")

#: Measures that are NaN in a row when undefined (no success, or one) and NULL in a store.
NAN_MEASURES = ("time_mean", "time_std", "time_median")


@functools.lru_cache(maxsize=1)
def param_names() -> tuple[str, ...]:
    """:func:`weaverbots.params.names`, remembered (rows need it per point)."""
    return names()


@functools.lru_cache(maxsize=1)
def _defaults() -> dict[str, Any]:
    return defaults()


def columns() -> list[str]:
    """A result row's columns, in order; the parameters come after ``robots``."""
    others = [n for n in param_names() if n not in ("rule", "robots")]
    return ["scenario", "rule", "robots", *others, "trials", "seed", *MEASURES,
            "params", "point_seed", "dynamics", "engine", "version", "reused"]


def params_dict(identity: str) -> dict[str, Any]:
    """Every parameter by MODEL.md name, in dataclass order, from a point's canonical JSON.

    The same as ``Params.to_dict()``, without ``dataclasses.asdict``'s deep
    copy. A parameter missing from the text takes its default: one of
    :data:`weaverbots.params.ADDED` at its default (left out of the text,
    MODEL.md section 10), or one added after the point was stored.

    Parameters
    ----------
    identity : str
        The point's canonical JSON (:meth:`weaverbots.params.Params.canonical_json`).
    """
    loaded = json.loads(identity)
    if len(loaded) < len(param_names()) or CODE_MEMBER in loaded:  # (a store key: a user's rule's code too)
        loaded = {**_defaults(), **loaded}
    return {name: loaded[name] for name in param_names()}


def result_row(scenario: str, identity: str | None, measures: Any, *, trials: int, seed: int, pseed: int,
               engine: str, version: str, dynamics: int = DYNAMICS_VERSION, reused: bool = False,
               params: dict | None = None) -> dict[str, Any]:
    """The tidy row of one point (see the module docstring).

    Parameters
    ----------
    scenario : str
        The point's label.
    identity : str or None
        The point's canonical JSON (unused when ``params`` is given).
    measures : PointMeasures or mapping
        The point's measures (anything with ``to_dict()``, or a mapping).
    trials, seed : int
        Trials of the point and the root seed of its run.
    pseed : int
        The point's seed (:func:`weaverbots.rng.point_seed`), written as 16 hex digits.
    engine, version : str
        The engine that computed it and the package's version.
    dynamics : int
        The dynamics version of the model that computed it.
    reused : bool
        Whether the row comes from a store rather than from this run.
    params : dict, optional
        The point's parameters by name, when the caller already has them
        (the row keeps this very dict).
    """
    d = params if params is not None else params_dict(identity)
    m = measures.to_dict() if hasattr(measures, "to_dict") else measures
    row: dict[str, Any] = {"scenario": scenario, "rule": d["rule"], "robots": d["robots"]}
    for name in param_names():
        row.setdefault(name, d[name])
    row["trials"] = trials
    row["seed"] = seed
    for name in MEASURES:
        v = m[name]
        row[name] = math.nan if v is None else v
    row["params"] = d
    row["point_seed"] = f"{pseed:016x}"
    row["dynamics"] = dynamics
    row["engine"] = engine
    row["version"] = version
    row["reused"] = reused
    return row


def row_from_stored(stored: Mapping[str, Any], scenario: str | None = None, reused: bool = True,
                    params: dict | None = None) -> dict[str, Any]:
    """A result row from a row of the store's ``points`` table (measures decoded).

    The parameters are taken as stored, not validated again, so that a store
    stays readable where a user's rule it names is not registered; a caller
    that holds the very parameter set the row was stored under (a sweep
    reusing it: its canonical JSON is the row's key) may pass its
    ``to_dict()`` as ``params`` instead of having the JSON decoded again.

    Parameters
    ----------
    stored : mapping
        A row of the ``points`` table, by column name.
    scenario : str, optional
        The label to give the point (default: the stored one).
    reused : bool
        The row's ``reused`` column.
    params : dict, optional
        The ``to_dict()`` of the parameter set the row was stored under.
    """
    return result_row(scenario or stored["scenario"], stored["params_json"], stored, trials=stored["trials"],
                      seed=stored["seed"], pseed=int(stored["point_seed"], 16), engine=stored["engine"],
                      version=stored["version"], dynamics=stored["dynamics"], reused=reused, params=params)


def store_record(row: Mapping[str, Any], identity: str, computed_at: str) -> dict[str, Any]:
    """A row of the store's ``points`` table from a result row (its ``run_id`` is
    added once the run has one).

    Parameters
    ----------
    row : mapping
        A result row (:func:`result_row`).
    identity : str
        The point's canonical JSON.
    computed_at : str
        When it was computed (ISO 8601, UTC).
    """
    rec = {k: row[k] for k in ("seed", "trials", "scenario", "point_seed", *MEASURES, "dynamics", "engine",
                               "version")}
    rec.update(params_json=identity, computed_at=computed_at)
    return rec


def rows_to_dataframe(rows: Sequence[Mapping[str, Any]]):
    """Result rows as a pandas DataFrame with the columns in their usual order.

    Parameters
    ----------
    rows : sequence of mapping
        Result rows (:func:`result_row`).
    """
    import pandas as pd

    usual = columns()
    first = rows[0] if rows else dict.fromkeys(usual)
    cols = [c for c in usual if c in first] + [c for c in first if c not in usual]
    # Column by column: twenty times faster than from a list of dicts, which
    # matters when the fast engine computes a point in a millisecond or two;
    # rows of one kind have the same keys, so they are read by itemgetter.
    try:
        values = list(zip(*map(operator.itemgetter(*cols), rows))) if len(cols) > 1 and rows else None
    except KeyError:  # rows of several kinds: a missing value is None
        values = None
    if values is not None:
        data = dict(zip(cols, map(list, values)))
    else:
        data = {c: [r.get(c) for r in rows] for c in cols}
    data["state_units"] = [list(v) for v in data["state_units"]]
    return pd.DataFrame(data, columns=cols)


__all__ = ["MEASURES", "MEASURE_TYPES", "columns", "params_dict", "result_row", "row_from_stored",
           "store_record", "rows_to_dataframe"]
