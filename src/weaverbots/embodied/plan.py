"""What the embodied study runs: the stiffness sets, the rules, the points (see :mod:`.study`)."""

from __future__ import annotations

from dataclasses import dataclass

from ..params import Params
from ..rules import registry
from .config import EmbodiedParams

#: The 12-sector stiffness sets (state units as the scenario lists them; laid out as a leaf).
SETS: dict[str, tuple[float, ...]] = {
    # s1's proportions on 12 sectors: 3 levels, 8:1, one best
    "s1-like": (1.0,) * 6 + (4.0,) * 5 + (8.0,),
    # s3's 7 levels and 18:1 with its "middle" 8s, on 12 sectors
    "s3-like": (1.0, 1.0, 3.0, 3.0, 5.0, 8.0, 8.0, 12.0, 12.0, 15.0, 15.0, 18.0),
    # s4's many best: 6 levels, 5 best of 12
    "many-best": (1.0, 1.0, 2.0, 2.0, 4.0, 5.0, 6.0, 8.0, 8.0, 8.0, 8.0, 8.0),
}
#: The adaptive rule with the smallest regret of the compare study (README, "compare": it beats
#: even the tuned rvb on the held-out scenarios).
BEST_ADAPTIVE = "rvb-wait"
RULES = ("exploring", "rvb", "local", BEST_ADAPTIVE)
#: Section 5's "different time-limit, different values of KeBase and alpha", one at a time.
VARIATIONS = {"time_limit": (300, 1200), "ke_base": (45.0, 90.0), "alpha": (0.5, 2.0)}
OUTPUTS = ("embodied.json", "embodied.csv", "report.md", "timings.json", "curves.png", "curves.svg",
           "differences.png", "differences.svg", "timings.png", "timings.svg")
STORES = ("store-embodied", "store-discrete")
LEVEL = 0.05


@dataclass(frozen=True)
class EmbodiedPlan:
    """What the study runs (the default takes about a quarter of an hour on two cores).

    ``sets`` are ``(name, state units)`` pairs; ``variation_sets`` names some
    of them. ``sets_changes`` are parameters set at every point (model
    parameters in both worlds, physical ones in the embodied world), as
    ``(name, value)`` pairs.
    """

    sets: tuple = tuple(SETS.items())
    robots: tuple[int, ...] = (4, 6, 8, 10, 12, 14, 16)
    rules: tuple[str, ...] = RULES
    trials: int = 60
    discrete_trials: int = 1000
    variation_robots: int = 12
    variations: tuple = tuple(VARIATIONS.items())
    variation_sets: tuple[str, ...] = tuple(SETS)
    timing_robots: int = 12
    timing_trials: int = 10
    changes: tuple = ()

    @classmethod
    def quick(cls) -> "EmbodiedPlan":
        """A small plan for a first look or a test (well under a minute), not a result."""
        return cls(robots=(6, 10), trials=4, discrete_trials=300, variation_robots=10, variations=tuple(
            (k, v[:1]) for k, v in VARIATIONS.items()), variation_sets=("s1-like",), timing_robots=10,
            timing_trials=1)

    @property
    def set_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.sets)

    def units(self, name: str) -> tuple[float, ...]:
        return dict(self.sets)[name]


@dataclass(frozen=True)
class StudyPoint:
    """One point: a stiffness set, a rule, a robot count and the parameters moved from their defaults.

    ``changes`` are the point's own (a variation); ``common`` the plan's, at every point.
    """

    set: str
    units: tuple
    rule: str
    robots: int
    changes: tuple = ()
    common: tuple = ()

    @property
    def varied(self) -> str:
        return ",".join(f"{k}={v:g}" for k, v in self.changes)

    def model(self) -> Params:
        """The discrete model's point (its own defaults for durations and room)."""
        model = {k: v for k, v in self.common if k not in _physical()}
        return Params(state_units=self.units, rule=self.rule, robots=self.robots, **{**model, **dict(self.changes)})

    def embodied(self) -> EmbodiedParams:
        physical = {k: v for k, v in self.common if k in _physical()}
        return EmbodiedParams.from_model(self.model(), **physical)


def _physical() -> tuple[str, ...]:
    from .config import names

    return names()


def reads(rule: str, name: str) -> bool:
    """Whether a rule's outcome can depend on ``name`` (KeBase and alpha only for rules that use them)."""
    if name not in ("ke_base", "alpha"):
        return True
    found = registry.get(rule)
    if found.builtin:
        return rule == "rvb"
    from ..rules.memory import parameters_read

    read = parameters_read(found)
    return read is None or name in read


def study_points(plan: EmbodiedPlan) -> list[StudyPoint]:
    """The main grid (sets x rules x robots), then the variations at ``variation_robots``."""
    pts = [StudyPoint(s, u, r, n, (), plan.changes) for s, u in plan.sets for r in plan.rules for n in plan.robots]
    for name, values in plan.variations:
        for s in plan.variation_sets:
            for r in plan.rules:
                if reads(r, name):
                    pts += [StudyPoint(s, plan.units(s), r, plan.variation_robots, ((name, v),), plan.changes)
                            for v in values]
    return pts


def check_plan(plan: EmbodiedPlan) -> None:
    """Every point valid and every rule known, before anything is run or written."""
    from ..errors import ParameterError

    for s in plan.variation_sets:
        if s not in plan.set_names:
            raise ParameterError("set", s, f"allowed: {', '.join(plan.set_names)}")
    for r in plan.rules:
        registry.get(r)
    for n in (*plan.robots, plan.variation_robots, plan.timing_robots):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError("robots", n, "allowed: positive integers")
    for p in study_points(plan):
        p.embodied()  # validated: the robots must fit the leaf, a leaf must have sectors
