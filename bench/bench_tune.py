"""Benchmark: does a 40-evaluation tune find what a dense grid finds, and at what cost?

The issue's must-show: on ``s3``, ``rvb``, 12 robots, tuning ``alpha`` in
0.25..3 and ``ke_base`` in 10..180 with a budget of 40 evaluations (500
trials each) against a dense grid of the same box (alpha every 0.25, ke_base
every 10 degrees: 12 x 18 = 216 points of 500 trials). Printed: the grid's
best point with its Wilson interval, the tune's confirmed best (on fresh
trials, :mod:`weaverbots.tuning.confirm`) and whether it lies within the
grid best's interval; then the wall time of each (medians of ``--repeats``
rounds, tune and grid interleaved, each in a fresh folder, so nothing is
reused). Run::

    python bench/bench_tune.py [--repeats 3] [--seed 0]

Not a test: it prints figures and asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from weaverbots.experiments import expand_grid, run_sweep
from weaverbots.tuning import tune

ALPHAS = [round(a, 2) for a in np.arange(0.25, 3.0001, 0.25)]
KE_BASES = list(range(10, 181, 10))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--budget", type=int, default=40)
    args = ap.parse_args()

    points = expand_grid("s3", "rvb", 12, {"alpha": ALPHAS, "ke_base": KE_BASES})
    run_sweep(points[:2], 10, 0)  # warm-up: loads or compiles the fast kernel
    times: dict[str, list[float]] = {"tune": [], "grid": []}
    res = grid = None
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = tune("s3", "rvb", 12, ["alpha=0.25..3", "ke_base=10..180"], budget=args.budget,
                       trials=args.trials, seed=args.seed, out=Path(tmp) / "tune")
            times["tune"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            grid = run_sweep(points, args.trials, args.seed, store=Path(tmp) / "grid")
            times["grid"].append(time.perf_counter() - t0)

    g = grid.loc[grid.completion_rate.idxmax()]
    ties = int((grid.completion_rate == g.completion_rate).sum())
    print(f"s3, rvb, 12 robots; alpha 0.25..3, ke_base 10..180; {args.trials} trials per point, seed {args.seed}")
    print(f"dense grid, {len(points)} points: best rate {g.completion_rate:.3f} "
          f"[{g.ci_low:.3f}, {g.ci_high:.3f}] at alpha={g.alpha:g}, ke_base={g.ke_base:g} "
          f"({ties} grid point{'s' if ties > 1 else ''} with that rate)")
    b = res.best
    within = g.ci_low <= b["rate"] <= g.ci_high or b["rate"] > g.ci_high
    print(f"tune, budget {args.budget}: best alpha={b['alpha']:.3f}, ke_base={b['ke_base']:.1f}: "
          f"tuning rate {b['rate_tuned']:.3f}, confirmed {b['rate']:.3f} [{b['rate_low']:.3f}, {b['rate_high']:.3f}] "
          f"on {res.confirm_trials} fresh trials; "
          f"{'within' if within else 'NOT within'} the grid best's interval (or above it)")
    print(f"candidates not distinguishable from the tune's best: {int(res.confirmed.indistinguishable.sum())} "
          f"of {len(res.confirmed)}")
    for name, ts in times.items():
        print(f"wall time {name}: median {statistics.median(ts):.2f} s, best {min(ts):.2f} s "
              f"({args.repeats} rounds)")
    print(f"load average during the run: {os.getloadavg()[0]:.2f} (other work skews the times)")


if __name__ == "__main__":
    main()
