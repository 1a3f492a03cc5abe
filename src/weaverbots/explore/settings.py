"""What the explorer's inputs say, checked as the command line checks them.

No app framework here: a :class:`Form` holds the inputs as the user typed
them (text, as on a command line); :func:`read_form` checks them with the
very functions ``weaverbots sweep`` uses (:func:`weaverbots.params.parse_value`
for each parameter, :func:`weaverbots.experiments.parse_robots`, the rule
registry, :func:`weaverbots.checks.int_from_text`, the grid's and
:class:`~weaverbots.params.Params`' own checks), so a bad value gets the same
error text on the page as on the command line; the :class:`Settings` it gives
back know their points and the ``weaverbots sweep`` line that computes the
same numbers (:meth:`Settings.sweep_command`).

The inputs are generic over :mod:`weaverbots.params`: every parameter of the
dataclass but the two axes (``rule``, ``robots``) is an input, so a parameter
added to the model appears in the explorer without a change here.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
import shlex
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from ..checks import int_from_text
from ..errors import ParameterError
from ..experiments import Grid, Point
from ..limits import MAX_TRIAL
from ..params import LAYOUTS, Params, parse_value
from ..scenarios import Scenario, load_scenario

#: Parameters that are axes of the view, not inputs: the rules compared, the robot counts.
AXES = ("rule", "robots")
#: What the explorer shows when nothing else is asked: 2 rules x 18 robot counts x 200 trials.
DEFAULT_SCENARIO = "s3"
DEFAULT_RULES = ("exploring", "rvb")
DEFAULT_ROBOTS = "3..20"
DEFAULT_TRIALS = "200"
DEFAULT_SEED = "0"


@dataclass(frozen=True)
class Input:
    """One parameter's input on the page.

    Attributes
    ----------
    name : str
        The parameter's name (MODEL.md section 9), as ``--set`` spells it.
    kind : str
        ``"bool"`` (a check box), ``"choice"`` (one of ``choices``) or
        ``"text"`` (typed, read by :func:`weaverbots.params.parse_value`).
    choices : tuple of str
        The choices of a ``"choice"`` input; empty otherwise.
    """

    name: str
    kind: str
    choices: tuple[str, ...] = ()


def inputs() -> list[Input]:
    """Every parameter's input, in the order of :class:`~weaverbots.params.Params`."""
    out = []
    for f in dataclasses.fields(Params):
        if f.name in AXES:
            continue
        if f.type == "bool":
            out.append(Input(f.name, "bool"))
        elif f.name == "layout":
            out.append(Input(f.name, "choice", LAYOUTS))
        else:
            out.append(Input(f.name, "text"))
    return out


@functools.cache
def descriptions() -> dict[str, str]:
    """Each parameter's description, from the ``Attributes`` section of :class:`~weaverbots.params.Params`' docstring.

    A parameter added to the dataclass and documented there gets its help
    text on the page with no change here.
    """
    doc = inspect.getdoc(Params) or ""
    section = doc.split("Attributes\n----------\n", 1)[-1]
    out: dict[str, str] = {}
    current: list[str] = []
    for line in section.splitlines():
        head = re.match(r"^([a-z_][\w, ]*) : ", line)
        if head:
            current = [n.strip() for n in head.group(1).split(",")]
            for name in current:
                out[name] = ""
        elif line.startswith("    ") and current:
            for name in current:
                out[name] = f"{out[name]} {line.strip()}".strip()
    return {name: _plain(text) for name, text in out.items()}


def _plain(text: str) -> str:
    """reST markup as plain text: ``x`` -> x, :func:`a.b.c` -> c."""
    text = re.sub(r":\w+:`~?([^`]+)`", lambda m: m.group(1).rsplit(".", 1)[-1], text)
    return text.replace("``", "")


def value_text(name: str, value: Any) -> str:
    """A parameter's value as ``--set`` reads it back exactly (``[1,2,4]``, ``0.5``, ``true``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if name == "state_units":
        return "[" + ",".join(value_text("", u) for u in value) + "]"
    if isinstance(value, float):
        text = repr(value)  # the shortest text that reads back as the same float
        return text[:-2] if text.endswith(".0") else text
    return str(value)


def scenario_values(scenario: Scenario) -> dict[str, Any]:
    """The scenario's value of every input: a text for text inputs, a bool or a choice otherwise."""
    resolved = scenario.resolved()
    return {i.name: resolved[i.name] if i.kind != "text" else value_text(i.name, resolved[i.name])
            for i in inputs()}


@dataclass(frozen=True)
class Form:
    """The explorer's inputs as the user gave them.

    Attributes
    ----------
    scenario : str
        A built-in scenario's name or a scenario file's path (``--scenario``).
    rules : tuple of str
        The rules to compare (``--rule``).
    robots : str
        Robot counts as ``--robots`` takes them: ``3..20``, ``4,8,12``, ``3..20:2``.
    trials : str
        Trials per point (``--trials``).
    seed : str
        Root seed (``--seed``).
    values : mapping
        Parameter name -> its input: text for a text input (as after
        ``--set name=``), a bool for a check box, the chosen name for a choice.
        A parameter missing here takes the scenario's value.
    """

    scenario: str = DEFAULT_SCENARIO
    rules: tuple[str, ...] = DEFAULT_RULES
    robots: str = DEFAULT_ROBOTS
    trials: str = DEFAULT_TRIALS
    seed: str = DEFAULT_SEED
    values: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Settings:
    """A checked :class:`Form`: the points it shows and how to compute them again.

    Attributes
    ----------
    scenario : Scenario
        The loaded scenario.
    scenario_arg : str
        The scenario as given (a name or a path), for ``--scenario``.
    rules : tuple of str
    robots : tuple of int
    robots_spec : str
        The robot counts as typed, for ``--robots``.
    trials : int
    seed : int
    changes : dict
        The parameters whose value differs from the scenario's, typed
        (each becomes one ``--set``).
    points : list of Point
        The points, in ``weaverbots sweep``'s order (rules, then robots).
    """

    scenario: Scenario
    scenario_arg: str
    rules: tuple[str, ...]
    robots: tuple[int, ...]
    robots_spec: str
    trials: int
    seed: int
    changes: dict[str, Any]
    points: list[Point]

    def point(self, rule: str, robots: int) -> Point:
        """The point of ``rule`` with ``robots`` robots.

        Parameters
        ----------
        rule : str
            One of the view's rules.
        robots : int
            One of the view's robot counts.
        """
        for p in self.points:
            if p.params.rule == rule and p.params.robots == robots:
                return p
        raise ParameterError("trial", f"{rule}, {robots} robots",
                             f"allowed: a rule of {', '.join(self.rules)} and a robot count of the view")

    def sweep_command(self, engine: str, plugins: Sequence[str] = ()) -> str:
        """The ``weaverbots sweep`` line that computes these points, with the same numbers.

        Parameters
        ----------
        engine : str
            The engine the explorer runs (``--engine``).
        plugins : sequence of str
            The plugin files that registered the user's rules among
            :attr:`rules` (each a ``--plugin`` before ``sweep``).
        """
        args = ["weaverbots"]
        for path in plugins:
            args += ["--plugin", path]
        args += ["sweep", "--scenario", self.scenario_arg]
        for r in self.rules:
            args += ["--rule", r]
        args += ["--robots", self.robots_spec.strip(), "--trials", str(self.trials), "--seed", str(self.seed)]
        for name, value in self.changes.items():
            args += ["--set", f"{name}={value_text(name, value)}"]
        args += ["--engine", engine]
        return shlex.join(args)


def _same(name: str, a: Any, b: Any) -> bool:
    if name == "state_units":
        return tuple(map(float, a)) == tuple(map(float, b))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    return a == b


def read_form(form: Form) -> Settings:
    """Check the inputs as ``weaverbots sweep`` checks its options; the settings they give.

    Parameters
    ----------
    form : Form
        The inputs.

    Returns
    -------
    Settings

    Raises
    ------
    weaverbots.errors.WeaverbotsError
        The first input that is wrong, with the command line's error text
        (a :class:`~weaverbots.errors.ParameterError` naming the field, the
        value and what is allowed; a :class:`~weaverbots.errors.ScenarioError`
        for a scenario that cannot be read).
    """
    from ..experiments import parse_robots
    from ..rules import registry

    scenario = load_scenario(form.scenario)
    if not form.rules:
        raise ParameterError("rule", [], "the view would be empty; allowed: at least one rule")
    for name in form.rules:
        registry.get(name)  # an unknown rule: the command line's line, naming the known ones
    robots = tuple(dict.fromkeys(parse_robots(form.robots)))  # the grid computes a repeated count once
    trials = int_from_text("trials", form.trials, 1)
    seed = int_from_text("seed", form.seed, 0)
    resolved = scenario.resolved()
    changes: dict[str, Any] = {}
    for item in inputs():
        if item.name not in form.values:
            continue
        given = form.values[item.name]
        # text as typed (an input, or --set name=text) is read as --set reads it
        value = parse_value(item.name, given) if isinstance(given, str) else given
        if not _same(item.name, value, resolved[item.name]):
            changes[item.name] = value
    rules = tuple(dict.fromkeys(form.rules))
    grid = Grid.make(form.scenario, list(rules), list(robots), {name: [value] for name, value in changes.items()})
    return Settings(scenario, form.scenario, rules, robots, form.robots, trials, seed, changes, grid.points())


def trial_index(text: str) -> int:
    """The index of the trial to show, as ``weaverbots view --trial`` reads it."""
    return int_from_text("trial", text, 0, MAX_TRIAL)
