"""The environments of the study, and which of them may be used to choose a default.

An environment is a scenario's state units under one layout (``leaf``, or a
fixed random order drawn from ``layout_seed``) at one robot count. Three
groups:

* ``paper``: s1-s4 under ``leaf``;
* ``random orders``: s1-s4, each under fixed random orders (``layout_seed``
  1, 2, ...: the paper's "randomly chosen" orders);
* ``generated``: scenarios of 3-10 levels, ratios 2:1 to 50:1 and 10-30
  objects (:mod:`weaverbots.scenarios.generate`) from :data:`HELDOUT_SEED`,
  **held out**: never used to choose any default.

The new rules' defaults are chosen (:mod:`.defaults`) on :func:`selection`
only: s1-s4 under ``leaf`` and under random orders drawn from other layout
seeds (:data:`SELECTION_ORDERS`) than the study's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from ..params import Params
from ..scenarios import Scenario, load_scenario
from ..scenarios.generate import generate_scenarios

PAPER_SCENARIOS = ("s1", "s2", "s3", "s4")
#: Seed of the held-out generated scenarios (the conjecture study of issue 13 uses 0).
HELDOUT_SEED = 1414
#: Layout seeds of the random orders used to choose defaults (the study uses 1, 2, ...).
SELECTION_ORDERS = (101, 102)
GROUPS = ("paper", "random orders", "generated")


@dataclass(frozen=True)
class Environment:
    """One environment: a scenario, a layout and a robot count.

    Attributes
    ----------
    group : str
        ``paper``, ``random orders`` or ``generated`` (held out).
    scenario : Scenario
        Its objects.
    robots : int
        Its robot count.
    layout : str
        ``leaf``, or ``fixed`` for one random order.
    layout_seed : int
        The ``fixed`` order's seed.
    """

    group: str
    scenario: Scenario
    robots: int
    layout: str = "leaf"
    layout_seed: int = 0

    @property
    def label(self) -> str:
        order = f"/order{self.layout_seed}" if self.layout == "fixed" else ""
        return f"{self.scenario.name}{order}/{self.robots}"

    def params(self, rule: str, **changes) -> Params:
        """The environment's parameters under ``rule`` (``changes`` on top).

        Parameters
        ----------
        rule : str
            The decision rule.
        **changes
            Parameters to set on top.
        """
        sets = {"layout": self.layout, "rule": rule, "robots": self.robots}
        if self.layout == "fixed":
            sets["layout_seed"] = self.layout_seed
        sets.update(changes)
        return self.scenario.params(**sets)

    @property
    def ratio(self) -> float:
        units = self.scenario.overrides["state_units"]
        return max(units) / min(units)


def study_environments(robots: Sequence[int] = (8, 12, 16), orders: int = 2,
                       generated: int = 6, scenarios: Sequence[str] = PAPER_SCENARIOS) -> list[Environment]:
    """The study's environments, in a fixed order.

    Parameters
    ----------
    robots : sequence of int
        The robot counts of every environment.
    orders : int
        Fixed random orders of each paper scenario.
    generated : int
        Generated scenarios (held out).
    scenarios : sequence of str
        The paper's scenarios used.
    """
    paper = [load_scenario(s) for s in scenarios]
    envs = [Environment("paper", s, r) for s in paper for r in robots]
    envs += [Environment("random orders", s, r, "fixed", o) for s in paper for o in range(1, orders + 1)
             for r in robots]
    envs += [Environment("generated", s, r) for s in generate_scenarios(generated, HELDOUT_SEED)
             for r in robots] if generated else []
    return envs


def selection(robots: Sequence[int] = (8, 12, 16)) -> list[Environment]:
    """The environments the new rules' defaults are chosen on (no generated scenario).

    Parameters
    ----------
    robots : sequence of int
        The robot counts of every environment.
    """
    paper = [load_scenario(s) for s in PAPER_SCENARIOS]
    envs = [Environment("paper", s, r) for s in paper for r in robots]
    envs += [Environment("random orders", s, r, "fixed", o) for s in paper for o in SELECTION_ORDERS
             for r in robots]
    return envs
