"""The paper's Monte Carlo study as a list of points (MODEL.md sections 7-8).

Every figure is a slice of one table of points, so a point that serves two
figures (the ``leaf``-layout curves of Figs. 10-13 are also half of the layout
study, and their 12-robot ``exploring`` points are Fig. 14's baseline) is run
once. All points run through the results store, so a rerun is instant and an
interrupted run resumes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..params import Params
from ..scenarios import load_scenario

PAPER_SCENARIOS = ("s1", "s2", "s3", "s4")
ROBOTS = tuple(range(3, 21))
#: Robots of the alpha and KeBase studies (Figs. 14-15); the paper does not say
#: which it used. At 12 rvb has reached its plateau in s1-s3 (it needs about 10-12
#: there, per section 4.2) but not in s4 (about 16), which the figures show.
SENSITIVITY_ROBOTS = 12
#: The same two studies again at this many robots, to show whether their
#: verdicts depend on the count the paper left unstated (a finding, not a claim).
ALT_SENSITIVITY_ROBOTS = 16
ALPHAS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0)
KE_BASES = (10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 90.0, 120.0, 150.0, 180.0)
#: Layouts of the layout study. ``fixed-random`` is one random order per
#: scenario, drawn once from :data:`FIXED_ORDER_SEED` and used with
#: ``layout="given"``: the paper says "the orders that objects are distributed
#: around the circular border ... were randomly chosen", which reads as one
#: random order per scenario rather than a fresh one per trial.
LAYOUTS = ("leaf", "shuffled", "fixed-random")
FIXED_ORDER_SEED = 2011


@dataclass(frozen=True)
class StudyPlan:
    """What to run: robot counts, alpha and KeBase grids, trials."""

    robots: tuple[int, ...] = ROBOTS
    alphas: tuple[float, ...] = ALPHAS
    ke_bases: tuple[float, ...] = KE_BASES
    sensitivity_robots: int = SENSITIVITY_ROBOTS
    layout_robots: tuple[int, ...] = ROBOTS
    alt_sensitivity_robots: int | None = ALT_SENSITIVITY_ROBOTS

    @classmethod
    def quick(cls) -> "StudyPlan":
        """A small plan for tests and a first look (seconds, not a result)."""
        return cls(robots=(3, 6, 9, 12, 15, 18), alphas=(0.25, 1.0, 1.5, 3.0),
                   ke_bases=(20.0, 90.0, 180.0), layout_robots=(6, 12, 18), alt_sensitivity_robots=None)


def fixed_random_order(name: str) -> list[float]:
    """The one random order of a scenario's units used by the ``fixed-random`` layout."""
    units = list(load_scenario(name).overrides["state_units"])
    # A numpy Generator with a fixed, documented seed: this order is data, not
    # part of any trial's random stream.
    salt = sum(ord(c) for c in name)
    perm = np.random.default_rng([FIXED_ORDER_SEED, salt]).permutation(len(units))
    return [float(units[i]) for i in perm]


def _params(scenario: str, rule: str, robots: int, layout: str = "leaf", **kw) -> Params:
    scen = load_scenario(scenario)
    if layout == "fixed-random":
        kw.update(layout="given", state_units=fixed_random_order(scenario))
    else:
        kw["layout"] = layout
    return scen.params(rule=rule, robots=robots, **kw)


#: The variant study: each MODEL.md variant switched on alone, for both rules
#: (``rvb_on_equal`` only changes rvb). Not a claim of the paper: a finding.
VARIANTS = ("reset_wait", "rvb_on_equal")


@dataclass(frozen=True)
class StudyPoint:
    """A point with the study's labels: its layout (``fixed-random`` is ``given``
    to the model) and which variant is switched on (``default`` for none)."""

    scenario: str
    params: Params
    layout_label: str = "leaf"
    variant_label: str = "default"


def study_points(plan: StudyPlan) -> list[StudyPoint]:
    """Every point of the study, each once."""
    pts: dict[tuple, StudyPoint] = {}

    def add(scenario, rule, robots, layout="leaf", variant="default", **kw):
        if variant != "default":
            kw[variant] = True
        p = _params(scenario, rule, robots, layout, **kw)
        pts.setdefault((p.canonical_json(), layout), StudyPoint(scenario, p, layout, variant))

    for rule in ("random", "local", "exploring"):  # Fig. 4
        for r in plan.robots:
            add("leaf2", rule, r)
    for s in PAPER_SCENARIOS:  # Figs. 10-13
        for rule in ("exploring", "rvb"):
            for r in plan.robots:
                add(s, rule, r)
    counts = [plan.sensitivity_robots] + ([plan.alt_sensitivity_robots] if plan.alt_sensitivity_robots else [])
    for s in PAPER_SCENARIOS:  # Fig. 14 (exploring at 12 robots is above)
        for robots in counts:
            add(s, "exploring", robots)
            for a in plan.alphas:
                add(s, "rvb", robots, alpha=a)
            for k in plan.ke_bases:  # Fig. 15
                add(s, "rvb", robots, ke_base=k)
    for s in PAPER_SCENARIOS:  # the layout study
        for layout in LAYOUTS:
            for rule in ("exploring", "rvb"):
                for r in plan.layout_robots:
                    add(s, rule, r, layout)
    for s in PAPER_SCENARIOS:  # the variant study
        for variant in VARIANTS:
            for rule in ("exploring", "rvb") if variant == "reset_wait" else ("rvb",):
                for r in plan.layout_robots:
                    add(s, rule, r, variant=variant)
    return list(pts.values())
