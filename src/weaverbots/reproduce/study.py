"""The paper's Monte Carlo study as contexts of points (MODEL.md sections 7-8).

A *context* is one full set of the points the claims need (Fig. 4's three
curves, Figs. 10-13's exploring and rvb curves, Fig. 14's alpha sweep and
Fig. 15's KeBase sweep) under one reading of the layout, one root seed and
one set of parameters. The study is many contexts:

* ``leaf`` and ``shuffled``: the headline readings, on the full grid
  (robots 3..20, every alpha and KeBase);
* ``fixed:K``: the paper's own reading, one fixed random order per scenario
  (``layout="fixed"``, ``layout_seed=K``), an ensemble of ``orders`` of them;
* ``leaf/coarse``: leaf on the coarse grid, the baseline the sensitivity
  contexts are compared with (a subset of ``leaf``'s points);
* ``set:NAME=VALUE``: one reconstructed parameter moved (leaf, coarse grid);
* ``leaf/seed+K`` and ``shuffled/seed+K``: the headline readings on their own
  full grid at another root seed, so that stability is measured where the
  headline verdicts are;
* ``leaf@16``: Figs. 14-15 at 16 robots (the paper does not say how many).

The ensemble and sensitivity contexts use the coarse grid so that the
whole study fits its time budget (see ``bench/bench_reproduce.py``). A point
shared by several contexts is run once; every point goes through the
results store, so a rerun is instant and an interrupted run resumes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError
from ..params import Params
from ..scenarios import load_scenario

PAPER_SCENARIOS = ("s1", "s2", "s3", "s4")
ROBOTS = tuple(range(3, 21))
COARSE_ROBOTS = tuple(range(4, 21, 2))
COARSE_LEAF2_ROBOTS = tuple(range(4, 21, 4))
#: Robots of the alpha and KeBase studies (Figs. 14-15); the paper does not say
#: which it used. At 12 rvb has reached its plateau in s1-s3 (the paper: 10-12).
SENSITIVITY_ROBOTS = 12
ALT_SENSITIVITY_ROBOTS = 16
ALPHAS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0)
KE_BASES = (10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 90.0, 120.0, 150.0, 180.0)
COARSE_ALPHAS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
COARSE_KE_BASES = (10.0, 30.0, 60.0, 90.0, 120.0, 180.0)
#: Fixed random orders per scenario in the ensemble (the issue asks for >= 32).
ORDERS = 32
#: Root seeds of the stability study: the run's seed and the next ones (the issue asks for >= 3).
SEEDS = 3
#: The headline readings, each run at every root seed of the stability study.
READINGS = ("leaf", "shuffled")
#: Each reconstructed parameter (MODEL.md) at a few plausible values around its
#: default. ``alpha`` and ``ke_base`` here are those of Figs. 10-13's curves
#: (Figs. 14-15 sweep them anyway).
PERTURBATIONS: tuple[tuple[str, Any], ...] = (
    ("capacity", 0), ("capacity", 5),
    ("w_time", 100), ("w_time", 200),
    ("time_limit", 400), ("time_limit", 800),
    ("release_interval", 5), ("release_interval", 20),
    ("s_time", 1), ("s_time", 4),
    ("f_time", 2), ("f_time", 5),
    ("b_time", 2), ("b_time", 5),
    ("alpha", 0.75), ("alpha", 1.5),
    ("ke_base", 90.0), ("ke_base", 135.0),
    ("reset_wait", True), ("rvb_on_equal", True),
)
#: Parameters the study itself sets point by point: not for ``--set``.
STUDY_SETS = ("rule", "robots", "state_units", "layout", "layout_seed")
CURVE_ONLY = ("alpha", "ke_base")


@dataclass(frozen=True)
class Grid:
    """The robots, alphas and KeBase values of one context."""

    robots: tuple[int, ...]
    alphas: tuple[float, ...]
    ke_bases: tuple[float, ...]
    sensitivity_robots: int = SENSITIVITY_ROBOTS
    #: Fig. 4's robots, when fewer than ``robots`` (leaf2's curves level off by
    #: about 8 robots; its random rule's failing trials are the dearest to run)
    leaf2_robots: tuple[int, ...] | None = None


@dataclass(frozen=True)
class StudyPlan:
    """What to run: the grids, the ensemble size, the seeds and perturbations.

    Attributes
    ----------
    full : Grid
        The grid of the readings ``leaf`` and ``shuffled``.
    coarse : Grid
        The grid of each fixed random order and of the perturbations.
    orders : int
        Fixed random orders (the ``fixed`` layout's seeds 1 .. orders).
    seeds : int
        Root seeds each reading is judged at (the run's seed and the next ones).
    perturbations : tuple of (str, value)
        Reconstructed parameters moved one at a time (the sensitivity study).
    alt_sensitivity_robots : int or None
        A second robot count for the sensitivity study, or None.
    vector : bool
        SVG beside each PNG (the quick plan draws PNG only: its figures are a first look).
    """

    full: Grid = Grid(ROBOTS, ALPHAS, KE_BASES)
    coarse: Grid = Grid(COARSE_ROBOTS, COARSE_ALPHAS, COARSE_KE_BASES, leaf2_robots=COARSE_LEAF2_ROBOTS)
    orders: int = ORDERS
    seeds: int = SEEDS
    perturbations: tuple = PERTURBATIONS
    alt_sensitivity_robots: int | None = ALT_SENSITIVITY_ROBOTS
    vector: bool = True

    @classmethod
    def quick(cls) -> "StudyPlan":
        """A small plan for tests and a first look (seconds, not a result)."""
        g = Grid((4, 8, 12, 16, 20), (0.25, 1.0, 1.5, 3.0), (20.0, 90.0, 180.0))
        return cls(full=g, coarse=g, orders=8, seeds=3,
                   perturbations=(("capacity", 0), ("w_time", 100), ("time_limit", 400), ("alpha", 1.5)),
                   alt_sensitivity_robots=None, vector=False)


@dataclass(frozen=True)
class Context:
    """One full set of the claims' points: a reading, a root seed, parameters."""

    key: str  #: e.g. ``leaf``, ``fixed:7``, ``set:capacity=0``, ``seed:1``
    kind: str  #: ``reading``, ``ensemble``, ``baseline``, ``sensitivity``, ``seed``, ``alt``
    layout: str  #: ``leaf``, ``shuffled`` or ``fixed``; a ``reading`` or ``seed`` context's reading
    layout_seed: int = 0
    seed_offset: int = 0
    change: tuple | None = None  #: (name, value) moved from its default
    grid: str = "coarse"
    sensitivity_robots: int = SENSITIVITY_ROBOTS


@dataclass(frozen=True)
class Entry:
    """One point of one context, with the part of the study it serves."""

    context: str
    part: str  #: ``curve``, ``alpha``, ``ke``
    scenario: str
    params: Params


def contexts(plan: StudyPlan) -> list[Context]:
    """Every context of the study, the headline readings first."""
    out = [Context(r, "reading", r, grid="full") for r in READINGS]
    out += [Context(f"fixed:{k}", "ensemble", "fixed", layout_seed=k) for k in range(plan.orders)]
    out.append(Context("leaf/coarse", "baseline", "leaf"))
    out += [Context(f"set:{n}={_fmt(v)}", "sensitivity", "leaf", change=(n, v)) for n, v in plan.perturbations]
    out += [Context(f"{r}/seed+{k}", "seed", r, seed_offset=k, grid="full") for k in range(1, plan.seeds)
            for r in READINGS]
    if plan.alt_sensitivity_robots:
        out.append(Context(f"leaf@{plan.alt_sensitivity_robots}", "alt", "leaf", grid="full",
                           sensitivity_robots=plan.alt_sensitivity_robots))
    return out


def _fmt(v) -> str:
    return str(v).lower() if isinstance(v, bool) else f"{v:g}"


def check_overrides(overrides: dict[str, Any]) -> dict[str, Any]:
    """The ``--set`` overrides of a what-if run, validated on every paper scenario.

    Raises :class:`ParameterError` for a parameter the study sets itself or a
    value no scenario accepts, before anything is run or written."""
    for name in overrides:
        if name in STUDY_SETS:
            raise ParameterError(name, overrides[name],
                                 f"set point by point by the study; allowed with --set: any parameter but "
                                 f"{', '.join(STUDY_SETS)}")
    for s in ("leaf2", *PAPER_SCENARIOS):
        load_scenario(s).params(rule="rvb", robots=3, **overrides)
    return dict(overrides)


def context_entries(ctx: Context, plan: StudyPlan, overrides: dict[str, Any] | None = None,
                    cache: dict | None = None) -> list[Entry]:
    """The points of one context, each with its part.

    ``cache`` (shared across contexts) maps a point's construction arguments to
    its Params, so a point shared by many contexts is built and validated once."""
    cache = {} if cache is None else cache
    grid = plan.full if ctx.grid == "full" else plan.coarse
    base = dict(overrides or {})
    layout = dict(layout=ctx.layout)
    if ctx.layout == "fixed":
        layout["layout_seed"] = ctx.layout_seed
    curve_kw, other_kw = dict(base), dict(base)
    if ctx.change is not None:
        name, value = ctx.change
        curve_kw[name] = value
        if name not in CURVE_ONLY:
            other_kw[name] = value
    scen = {s: load_scenario(s) for s in ("leaf2", *PAPER_SCENARIOS)}
    out: list[Entry] = []

    def add(part, s, rule, robots, **kw):
        key = (s, rule, robots, tuple(sorted({**layout, **kw}.items())))
        if key not in cache:
            try:
                cache[key] = scen[s].params(rule=rule, robots=robots, **layout, **kw)
            except ParameterError:
                # A perturbation a scenario cannot take (e.g. capacity below n0
                # set by an override): that context lacks the point; its claims
                # say "not tested" where they need it.
                cache[key] = None
        if cache[key] is not None:
            out.append(Entry(ctx.key, part, s, cache[key]))

    for rule in ("random", "local", "exploring"):
        for r in grid.leaf2_robots or grid.robots:
            add("curve", "leaf2", rule, r, **curve_kw)
    for s in PAPER_SCENARIOS:
        for rule in ("exploring", "rvb"):
            for r in grid.robots:
                add("curve", s, rule, r, **curve_kw)
    sr = ctx.sensitivity_robots
    for s in PAPER_SCENARIOS:
        add("alpha", s, "exploring", sr, **other_kw)
        for a in grid.alphas:
            add("alpha", s, "rvb", sr, **{**other_kw, "alpha": a})
        for k in grid.ke_bases:
            add("ke", s, "rvb", sr, **{**other_kw, "ke_base": k})
    return out


@dataclass
class StudyPoints:
    """Every entry of every context, and the unique points to run per root seed offset."""

    contexts: list[Context]
    entries: list[Entry] = field(default_factory=list)

    def by_seed(self) -> dict[int, list[Entry]]:
        seeds = {c.key: c.seed_offset for c in self.contexts}
        out: dict[int, list[Entry]] = {}
        for e in self.entries:
            out.setdefault(seeds[e.context], []).append(e)
        return out


def study_points(plan: StudyPlan, overrides: dict[str, Any] | None = None) -> StudyPoints:
    """Every context's entries (a point may appear in several contexts)."""
    ctxs = contexts(plan)
    sp = StudyPoints(ctxs)
    cache: dict = {}
    for c in ctxs:
        sp.entries += context_entries(c, plan, overrides, cache)
    return sp
