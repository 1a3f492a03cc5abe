"""What the explorer computes: the points of a view, in pieces, and one trial's views.

No app framework here, so every number the page shows can be checked
without a browser. The points are computed by
:func:`weaverbots.experiments.run_sweep`, the function behind ``weaverbots
sweep``, so the page's numbers are the sweep's by construction; they are
computed in pieces of about :data:`TRIALS_PER_PIECE` trials, which lets the
page show progress and drop work that newer inputs have made stale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from ..experiments import Point, run_sweep

#: About this many trials per piece of work: a few tens of milliseconds on the fast engine.
TRIALS_PER_PIECE = 20_000
#: The columns of the page's curves and table, per point.
CURVE_COLUMNS = ("robots", "completion_rate", "ci_low", "ci_high", "successes", "trials", "time_mean",
                 "time_std", "time_median")


def pieces(points: Sequence[Point], trials: int, budget: int = TRIALS_PER_PIECE) -> list[list[Point]]:
    """The points split, in order, into pieces of about ``budget`` trials (at least one point each).

    Parameters
    ----------
    points : sequence of Point
    trials : int
        Trials per point.
    budget : int
        Trials per piece.
    """
    per = max(1, budget // max(trials, 1))
    return [list(points[i:i + per]) for i in range(0, len(points), per)]


def compute(points: Sequence[Point], trials: int, seed: int, engine: str, workers: int | None):
    """The result rows of ``points`` (a DataFrame), exactly as ``weaverbots sweep`` computes them.

    Parameters
    ----------
    points : sequence of Point
    trials : int
    seed : int
    engine : str
    workers : int or None
        Threads (None: all cores).
    """
    return run_sweep(list(points), trials, seed, engine=engine, workers=workers)


def curves(df, rules: Sequence[str]) -> dict[str, dict[str, list]]:
    """Per rule, the columns of :data:`CURVE_COLUMNS` over its robot counts (NaN where undefined).

    Parameters
    ----------
    df : pandas.DataFrame
        Result rows.
    rules : sequence of str
        The rules, in the order to show them.
    """
    out = {}
    for rule in rules:
        part = df[df["rule"] == rule]
        out[rule] = {c: [float(v) if c not in ("robots", "successes", "trials") else int(v)
                         for v in part[c]] for c in CURVE_COLUMNS}
    return out


def table(df):
    """The rows the page's table shows: scenario, rule, robots and the measures."""
    cols = ["scenario", "rule", "robots", "successes", "trials", "completion_rate", "ci_low", "ci_high",
            "time_mean", "time_std", "time_median"]
    return df[cols].reset_index(drop=True)


@dataclass(frozen=True)
class TrialView:
    """One trial as the page shows it.

    Attributes
    ----------
    title : str
        Scenario, rule, robots, seed and trial.
    outcome : str
        Its outcome, as ``weaverbots view`` says it.
    chart : bytes
        The behaviour chart (PNG).
    player : str
        The animated view: the standalone page of ``weaverbots view --out FILE.html``.
    """

    title: str
    outcome: str
    chart: bytes
    player: str


def trial_view(point: Point, seed: int, trial: int) -> TrialView:
    """Trace trial ``trial`` of ``point`` (the reference engine records every step) and draw it.

    Parameters
    ----------
    point : Point
    seed : int
        The view's root seed.
    trial : int
        Which trial of the point (trial ``i`` of the sweep point with the same seed).
    """
    from ..engines.reference import trace_trial
    from ..limits import check_robots
    from ..plotting.chart import chart_png
    from ..plotting.html import view_html
    from ..plotting.trace_view import outcome_text

    p = point.params
    check_robots(p.robots, "robots", steps=p.time_limit)  # the trace is held whole to draw it
    tr = trace_trial(p, seed, trial)
    title = f"{point.scenario} · rule {p.rule} · {p.robots} robots · seed {seed} · trial {trial}"
    return TrialView(title, outcome_text(tr), chart_png(tr, point.scenario), view_html(tr, point.scenario))


def fmt(x: float, spec: str = ".3f") -> str:
    """A number for the page: ``-`` where it is undefined (NaN)."""
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)
