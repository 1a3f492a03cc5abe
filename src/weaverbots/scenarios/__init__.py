"""Scenarios: named sets of state units and parameter overrides, in TOML.

A scenario file holds optional metadata (``name``, ``title``, ``paper``,
``description``), the required ``state_units``, and any other parameter of
MODEL.md section 9 it wants to override::

    name = "mine"
    title = "Four objects, one easy"
    state_units = [1, 1, 4, 8]
    layout = "given"
    w_time = 100

The five built-in scenarios of MODEL.md section 7 ship in ``data/``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import ParameterError, ScenarioError, WeaverbotsError
from ..params import Params, defaults, names

_META = ("name", "title", "paper", "description")


@dataclass(frozen=True)
class Scenario:
    """A scenario: its name, its description and the parameters it sets.

    Attributes
    ----------
    name : str
        What to call it (``--scenario NAME``; a file's stem by default).
    title : str
        One line saying what it is.
    paper : str
        The paper's figure it reproduces ("" for a user's scenario).
    overrides : dict
        The parameters the file sets (always ``state_units``), as written.
    source : str
        ``builtin`` or the file's path.
    description : str
        Longer text, where the file gives one.
    """

    name: str
    title: str
    paper: str
    overrides: dict = field(default_factory=dict)
    source: str = "builtin"
    description: str = ""

    def params(self, **changes: Any) -> Params:
        """The scenario's parameters with ``changes`` applied on top, validated.

        Parameters
        ----------
        **changes
            Parameters by name (``rule`` and ``robots`` at least, which no
            scenario sets), applied over the scenario's own.

        Returns
        -------
        Params
            Frozen and validated (a bad value is a :class:`~weaverbots.errors.ParameterError`).
        """
        values = dict(self.overrides)
        values.update(changes)
        return Params.from_mapping(values)

    def resolved(self) -> dict[str, Any]:
        """Every parameter with a value: defaults, then the scenario's overrides."""
        out = defaults()
        out.update(self.overrides)
        out["state_units"] = list(out["state_units"])
        return out


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, in the paper's order."""
    files = resources.files(__package__).joinpath("data")
    found = sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))
    order = ["leaf2", "s1", "s2", "s3", "s4"]
    return [n for n in order if n in found] + [n for n in found if n not in order]


def builtin_scenarios() -> list[Scenario]:
    """The built-in scenarios, in the paper's order (:func:`builtin_names`)."""
    return [load_scenario(n) for n in builtin_names()]


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a scenario file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A name of :func:`builtin_names`, or the path of a TOML file: its
        ``state_units``, any parameter it overrides, and optionally ``name``,
        ``title``, ``paper`` and ``description``.

    Raises
    ------
    ScenarioError
        For an unknown name, an unreadable or malformed file, or a bad value.
    """
    text_name = str(name_or_path)
    if text_name in builtin_names():
        data = resources.files(__package__).joinpath("data", f"{text_name}.toml").read_text()
        return _parse(data, source="builtin", default_name=text_name)
    path = Path(text_name)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(
                f"scenario: {text_name!r} is not a readable file; built-in scenarios: {', '.join(builtin_names())}"
            )
        try:
            data = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario: cannot read {text_name!r}: {exc}") from None
        return _parse(data, source=str(path), default_name=path.stem)
    raise ScenarioError(
        f"scenario: {text_name!r} is not a built-in scenario or a .toml file; "
        f"built-in: {', '.join(builtin_names())}"
    )


def _parse(text: str, source: str, default_name: str) -> Scenario:
    where = "" if source == "builtin" else f" in {source}"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario{where}: malformed TOML: {exc}") from None
    meta = {k: data.pop(k) for k in _META if k in data}
    for k, v in meta.items():
        if not isinstance(v, str):
            raise ScenarioError(f"scenario{where}: {k}: {v!r} is not allowed; allowed: a string")
        if k == "name" and not v.strip():  # (tables, exports and stores label its points by it)
            raise ScenarioError(f"scenario{where}: name: {v!r} is not allowed; allowed: a name that is not blank")
    known = set(names())
    for key in data:
        if key not in known:
            raise ScenarioError(
                f"scenario{where}: {key}: unknown field; allowed: {', '.join(_META + names())}"
            )
    if "state_units" not in data:
        raise ScenarioError(f"scenario{where}: state_units: missing; required: a list of positive numbers")
    scen = Scenario(
        name=meta.get("name", default_name),
        title=meta.get("title", meta.get("name", default_name)),
        paper=meta.get("paper", ""),
        overrides=data,
        source=source,
        description=meta.get("description", ""),
    )
    # Check the overrides now, with placeholder rule/robots if the file sets none,
    # so a bad file fails when loaded, not halfway through a sweep.
    try:
        scen.params(**{k: v for k, v in (("rule", "random"), ("robots", 1)) if k not in data})
    except ParameterError as exc:
        raise ParameterError(exc.field, exc.value, exc.allowed + where) from None
    if source != "builtin" and scen.name in builtin_names():
        # (tables, stores and figures label points by the name: two scenarios under one would read as one)
        differ = differing(scen, load_scenario(scen.name))
        if differ:
            raise ScenarioError(
                f"scenario{where}: name: {scen.name!r} is not allowed; allowed: a name that is not a built-in "
                f"scenario's ({', '.join(builtin_names())}) unless the file is that scenario, and it differs in "
                f"{', '.join(differ)} (give it a name of its own: name = \"...\")")
    return scen


def differing(one: Scenario, other: Scenario) -> list[str]:
    """The parameters whose values two scenarios do not share (defaults included), in MODEL.md's order.

    Parameters
    ----------
    one, other : Scenario
        The two scenarios.

    Returns
    -------
    list of str
        The parameters' names; empty when the two run the same points.
    """
    mine, theirs = one.resolved(), other.resolved()
    return [k for k in names() if mine.get(k) != theirs.get(k)]
