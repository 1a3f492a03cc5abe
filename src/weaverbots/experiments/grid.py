"""Grid expansion: the points of a parameter sweep.

A grid is the Cartesian product (``itertools.product``, in the order written)
of every listed value: scenarios x rules x robots x each ``--set`` list. Each
combination becomes a :class:`Point`, a scenario name and the validated
:class:`~weaverbots.params.Params` of that combination.

Robot counts are written as lists and inclusive ranges, as on the command
line: ``3..20``, ``4,8,12``, ``3..20:2`` (every second), ``3..6,10``.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, NamedTuple, Sequence

from ..errors import ParameterError, ScenarioError
from ..limits import check_points, check_robots
from ..params import Params, names
from ..scenarios import Scenario, differing, load_scenario

# [0-9], not \d: other scripts' digits (full-width ３) are not numbers here.
_RANGE = re.compile(r"^\s*(-?[0-9]+)\s*\.\.\s*(-?[0-9]+)\s*(?::\s*(-?[0-9]+)\s*)?$")
_INT = re.compile(r"^\s*-?[0-9]+\s*$")
_ROBOTS_ALLOWED = ("allowed: positive integers and inclusive ranges, "
                   "e.g. 3..20, 4,8,12, 3..20:2 or 3..6,10")

#: Parameters a grid sets through its own axes, not through ``sets``.
_AXES = ("rule", "robots")


class Point(NamedTuple):
    """One point of a sweep: a scenario's name and the point's parameters."""

    scenario: str
    params: Params

    @property
    def identity(self) -> str:
        """The point's identity: the canonical JSON of its parameters."""
        return identity(self.params)


def identity(params: Params) -> str:
    """``params.canonical_json()``: each parameter set builds its text once and keeps it.

    (A cache keyed by the parameters, as here before, cost 3 us a call to
    hash them: 25 times what the parameter set's own remembered text costs.)
    """
    return params.canonical_json()


def parse_robots(spec: str | int | Iterable[int]) -> list[int]:
    """Robot counts from a list/range spec such as ``"3..20"`` or ``"3..6,10"``.

    Parameters
    ----------
    spec : str, int or iterable of int
        ``a..b`` is ``a, a+1, ..., b`` (inclusive), ``a..b:k`` every ``k``-th,
        items separated by commas. An int or a list of ints is taken as is.

    Returns
    -------
    list of int
        The counts in the order written (duplicates kept; the grid drops them).

    Raises
    ------
    ParameterError
        For an empty spec, a malformed range (``3..``, ``5..3``, ``a..b``,
        ``3..20:0``) or a count below 1.
    """
    if isinstance(spec, bool):
        raise ParameterError("robots", spec, _ROBOTS_ALLOWED)
    if isinstance(spec, int):
        return _check_counts([spec], spec)
    if not isinstance(spec, str):
        items = list(spec)
        if any(isinstance(v, bool) or not isinstance(v, int) for v in items):
            raise ParameterError("robots", items, _ROBOTS_ALLOWED)
        if not items:
            raise ParameterError("robots", items, "the grid would be empty; " + _ROBOTS_ALLOWED)
        return _check_counts(items, items)
    if not spec.strip():
        raise ParameterError("robots", spec, "the grid would be empty; " + _ROBOTS_ALLOWED)
    # Ranges are sized before they are expanded: 1..1000000000 must be refused,
    # not built (weaverbots.limits).
    pieces: list[range | int] = []
    total = 0
    for part in spec.split(","):
        m = _RANGE.match(part)
        if m:
            a, b = int(m.group(1)), int(m.group(2))
            step = int(m.group(3)) if m.group(3) is not None else 1
            if step < 1:
                raise ParameterError("robots", part.strip(), "a range's step must be >= 1; " + _ROBOTS_ALLOWED)
            if a > b:
                raise ParameterError("robots", part.strip(), "a range must not run backwards (start <= end); "
                                     + _ROBOTS_ALLOWED)
            total += (b - a) // step + 1  # len() of a range fails beyond 2**63
            check_points(total, "robots", spec.strip())
            r = range(a, b + 1, step)
            pieces.append(r)
        elif _INT.match(part):
            pieces.append(int(part))
            total += 1
        else:
            raise ParameterError("robots", part.strip(), _ROBOTS_ALLOWED)
        check_points(total, "robots", spec.strip())
    out: list[int] = []
    for piece in pieces:
        _check_range(piece if isinstance(piece, range) else range(piece, piece + 1), spec)
        if isinstance(piece, range):
            out.extend(piece)
        else:
            out.append(piece)
    return out


def _check_range(r: range, spec: Any) -> None:
    """The smallest and largest count of ``r``: at least 1 robot, within the machine's limits."""
    if not r:
        return
    low, high = min(r[0], r[-1]), max(r[0], r[-1])
    if low < 1:
        raise ParameterError("robots", spec, f"{low} robots is not a swarm; " + _ROBOTS_ALLOWED)
    check_robots(high, "robots")


def _check_counts(counts: list[int], spec: Any) -> list[int]:
    check_points(len(counts), "robots", spec)
    for n in counts:
        if n < 1:
            raise ParameterError("robots", spec, f"{n} robots is not a swarm; " + _ROBOTS_ALLOWED)
        check_robots(n, "robots")
    return list(counts)


@dataclass(frozen=True)
class Grid:
    """A sweep's grid: the lists whose product gives the points.

    Attributes
    ----------
    scenarios : tuple of str
        Built-in scenario names or paths of scenario files.
    rules : tuple of str
        Decision rules.
    robots : tuple of int
        Robot counts.
    sets : tuple of (str, tuple)
        Further parameters, each with its list of values, in the order given;
        e.g. ``(("alpha", (0.5, 1.0)), ("state_units", ((1, 2), (1, 4))))``.
    """

    scenarios: tuple[str, ...]
    rules: tuple[str, ...]
    robots: tuple[int, ...]
    sets: tuple[tuple[str, tuple], ...] = field(default=())

    @classmethod
    def make(cls, scenarios: str | Sequence[str], rules: str | Sequence[str],
             robots: str | int | Iterable[int],
             sets: Mapping[str, Sequence[Any]] | None = None) -> "Grid":
        """Build a grid from loose inputs (a single name or a list for each axis).

        ``robots`` may be a spec string (:func:`parse_robots`); ``sets`` maps a
        parameter name to its list of values.

        Parameters
        ----------
        scenarios : str or sequence of str
            Built-in scenario names or TOML files.
        rules : str or sequence of str
            Rule names.
        robots : str, int or iterable of int
            Robot counts, or a spec such as ``"3..20"``.
        sets : mapping of str to sequence, optional
            Each parameter's list of values.
        """
        scen = (scenarios,) if isinstance(scenarios, str) else tuple(str(s) for s in scenarios)
        rls = (rules,) if isinstance(rules, str) else tuple(rules)
        rob = tuple(parse_robots(robots))
        items = []
        for name, values in (sets or {}).items():
            if name not in names():
                raise ParameterError(name, values, f"unknown parameter; known: {', '.join(names())}")
            if name in _AXES:
                raise ParameterError(name, values, f"set {name} with its own axis (--{name}), not --set")
            if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
                raise ParameterError(name, values, "allowed: a list of values to sweep")
            vals = tuple(tuple(v) if isinstance(v, list) else v for v in values)
            if not vals:
                raise ParameterError(name, list(values), "the grid would be empty; allowed: at least one value")
            items.append((name, vals))
        for axis, vals, what in (("scenario", scen, "a scenario name or file"),
                                 ("rule", rls, "a rule name")):
            if not vals:
                raise ParameterError(axis, [], f"the grid would be empty; allowed: at least one {what}")
        return cls(scen, rls, rob, tuple(items))

    def points(self) -> list[Point]:
        """The grid's points in product order, each validated.

        A combination that repeats an earlier one (same scenario, same
        parameters, e.g. ``--robots 3,3``) is dropped: a point is computed and
        reported once.
        """
        size = len(self.scenarios) * len(self.rules) * len(self.robots)
        for _, vals in self.sets:
            size *= len(vals)
        check_points(size, "grid", f"{size} points")  # before any is built
        loaded = [_load(s) for s in self.scenarios]
        _one_scenario_per_name(loaded)
        set_names = [n for n, _ in self.sets]
        seen: set[tuple[str, str]] = set()
        out: list[Point] = []
        for scen, rule, robots, *values in itertools.product(
                loaded, self.rules, self.robots, *(v for _, v in self.sets)):
            changes = dict(zip(set_names, values))
            if "state_units" in changes:
                changes["state_units"] = list(changes["state_units"])
            params = scen.params(rule=rule, robots=robots, **changes)
            key = (scen.name, identity(params))
            if key not in seen:
                seen.add(key)
                out.append(Point(scen.name, params))
        return out

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (recorded in the store's manifest)."""
        return {
            "scenarios": list(self.scenarios),
            "rules": list(self.rules),
            "robots": list(self.robots),
            "sets": {n: [list(v) if isinstance(v, tuple) else v for v in vals] for n, vals in self.sets},
        }


def _one_scenario_per_name(scenarios: Sequence[Scenario]) -> None:
    """Refuse two scenarios of one name that differ: the grid's rows, a store and a figure label points by it."""
    first: dict[str, Scenario] = {}
    for scen in scenarios:
        other = first.setdefault(scen.name, scen)
        differ = differing(scen, other)
        if differ:
            raise ScenarioError(
                f"scenario: {scen.name!r} names both {other.source} and {scen.source}, which differ in "
                f"{', '.join(differ)}; allowed: one scenario per name (give one a name of its own: name = \"...\")")


def _load(scenario: str | Scenario) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def expand_grid(scenarios: str | Sequence[str], rules: str | Sequence[str],
                robots: str | int | Iterable[int],
                sets: Mapping[str, Sequence[Any]] | None = None) -> list[Point]:
    """The points of the grid ``scenarios x rules x robots x each of sets``.

    Parameters
    ----------
    scenarios : str or list of str
        Built-in scenario names or scenario file paths.
    rules : str or list of str
    robots : str, int or list of int
        A spec such as ``"3..20"`` or a list of counts.
    sets : mapping of str to list, optional
        More parameters to sweep, by MODEL.md name, e.g. ``{"alpha": [0.5, 1]}``.
        A list-valued parameter's values are lists: ``{"state_units": [[1, 2], [1, 4]]}``.

    Returns
    -------
    list of Point
        ``(scenario name, Params)`` pairs, in ``itertools.product`` order.

    Examples
    --------
    >>> pts = expand_grid(["s1", "s3"], ["exploring", "rvb"], "3..20")
    >>> len(pts)
    72
    """
    return Grid.make(scenarios, rules, robots, sets).points()


def as_points(spec: Any) -> list[Point]:
    """Points from a :class:`Grid`, a grid mapping, points, ``(name, Params)`` pairs or bare Params.

    A mapping takes the keys of :func:`expand_grid` (``scenarios``, ``rules``,
    ``robots``, ``sets``). A bare :class:`Params` is labelled ``"custom"``.

    Parameters
    ----------
    spec : Grid, mapping, or sequence of points, (name, Params) pairs or Params
        What to run.
    """
    if isinstance(spec, Grid):
        return spec.points()
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"scenarios", "rules", "robots", "sets"}
        if unknown:
            bad = sorted(unknown)[0]
            raise ParameterError(bad, spec[bad], "allowed grid keys: scenarios, rules, robots, sets")
        for key in ("scenarios", "rules", "robots"):
            if key not in spec:
                raise ParameterError(key, None, "required in a grid mapping")
        return expand_grid(spec["scenarios"], spec["rules"], spec["robots"], spec.get("sets"))
    if isinstance(spec, (Params, Point)) or (isinstance(spec, tuple) and len(spec) == 2
                                             and isinstance(spec[1], Params)):
        spec = [spec]
    out: list[Point] = []
    seen: set[tuple[str, str]] = set()
    for item in spec:
        if isinstance(item, Params):
            pt = Point("custom", item)
        elif isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], Params):
            pt = Point(str(item[0]), item[1])
        else:
            raise ParameterError("points", item, "allowed: Params, (scenario name, Params) pairs, a Grid or a grid mapping")
        key = (pt.scenario, pt.identity)
        if key not in seen:
            seen.add(key)
            out.append(pt)
    if not out:
        raise ParameterError("points", [], "the grid is empty; allowed: at least one point")
    return out
