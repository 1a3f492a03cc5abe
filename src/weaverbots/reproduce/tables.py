"""The rows of one context, as the checks read them.

A *context* is one reading of the layout, one root seed and one set of
parameters (:mod:`.study`). :class:`Tables` holds its points by the part of
the study they serve; :class:`Curve` holds a few points' columns as NumPy
arrays, because the checks run thousands of times per study and pandas'
per-call overhead would dominate.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: The columns a check reads.
COLUMNS = ("robots", "alpha", "ke_base", "successes", "trials", "time_mean", "time_std", "time_limit")


class Curve:
    """A few points' columns as NumPy arrays: ``c.robots``, ``c.successes``, ...

    Checks run thousands of times per study, so they work on arrays, not on
    pandas objects (whose per-call overhead would dominate). ``c[mask]``
    selects points, ``c.iloc[i]`` is one point with its values as attributes."""

    def __init__(self, cols: dict):
        self.__dict__["_c"] = cols

    def __getattr__(self, name):
        try:
            return self._c[name]
        except KeyError:
            raise AttributeError(name) from None

    def __len__(self) -> int:
        return len(next(iter(self._c.values()))) if self._c else 0

    def __getitem__(self, mask) -> "Curve":
        return Curve({k: v[mask] for k, v in self._c.items()})

    @property
    def iloc(self):
        c = self._c

        class _Row:
            def __getitem__(self, i):
                from types import SimpleNamespace

                return SimpleNamespace(**{k: v[i] for k, v in c.items()})

        return _Row()

    def by(self, col: str) -> "Curve":
        """Sorted by ``col``, the first point of each value kept."""
        if not len(self):
            return self
        x = self._c[col]
        order = np.argsort(x, kind="stable")
        _, first = np.unique(x[order], return_index=True)
        return self[order[first]]


EMPTY = Curve({k: np.zeros(0) for k in COLUMNS})


class Tables:
    """The rows of one context, by the part of the study they serve.

    Built from a table with one row per point and a ``part`` column: ``curve``
    (Figs. 4 and 10-13: rate against robots), ``alpha`` (Fig. 14: rvb against
    alpha and the exploring baseline, at one robot count) or ``ke`` (Fig. 15:
    rvb against KeBase), and the sweep's columns ``scenario, rule`` and
    :data:`COLUMNS`.
    """

    def __init__(self, groups: dict):
        self._groups = groups  # (part, scenario, rule) -> Curve
        self._cache: dict = {}

    @classmethod
    def from_frame(cls, df: pd.DataFrame) -> "Tables":
        return by_context(df.assign(context="-")).get("-", cls({}))

    def rows(self, part: str, scenario: str, rule: str) -> Curve:
        return self._groups.get((part, scenario, rule), EMPTY)

    def _sorted(self, part, scenario, rule, col) -> Curve:
        key = (part, scenario, rule, col)
        if key not in self._cache:
            self._cache[key] = self.rows(part, scenario, rule).by(col)
        return self._cache[key]

    def curve(self, scenario: str, rule: str) -> Curve:
        return self._sorted("curve", scenario, rule, "robots")
        return self._sorted("curve", scenario, rule, "robots")

    def cached(self, key, compute):
        """``compute()``, once per ``key`` for this context (a check's costly numbers, e.g. a bootstrap)."""
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

        return self._cache[key]

    def alpha(self, scenario: str) -> tuple[Curve, Curve]:
        return self._sorted("alpha", scenario, "rvb", "alpha"), self.rows("alpha", scenario, "exploring")

    def ke(self, scenario: str) -> Curve:
        return self._sorted("ke", scenario, "rvb", "ke_base")


def by_context(long: pd.DataFrame) -> dict[str, Tables]:
    """One :class:`Tables` per ``context`` of a long table (one grouping pass)."""
    cols = {k: long[k].to_numpy(dtype=float) for k in COLUMNS}
    groups: dict = {}
    for (ctx, part, scen, rule), idx in long.groupby(["context", "part", "scenario", "rule"], sort=False).indices.items():
        groups.setdefault(ctx, {})[(part, scen, rule)] = Curve({k: v[idx] for k, v in cols.items()})
    return {ctx: Tables(g) for ctx, g in groups.items()}


def pair(a: Curve, b: Curve) -> Curve:
    """The robot counts both curves have, each column twice (``_a``, ``_b``)."""
    common, ia, ib = np.intersect1d(a.robots, b.robots, return_indices=True)
    cols = {"robots": common}
    cols.update({f"{k}_a": v[ia] for k, v in a._c.items()})
    cols.update({f"{k}_b": v[ib] for k, v in b._c.items()})
    return Curve(cols)

