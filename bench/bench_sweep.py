"""Benchmark: what a sweep costs on top of the engine alone.

A sweep of 100 points x 500 trials (5 scenarios x 2 rules x robots 3..12) is
timed against the engine running the very same trials:

* ``engine alone, 1 thread``: ``run_trials`` point after point, nothing else;
* ``sweep, 1 worker``: ``run_sweep(..., workers=1)``: the same work plus
  seeds, summaries, rows and the DataFrame (the fair comparison);
* ``sweep, 1 worker, store``: the same, writing every point to a fresh
  results store (created beside the computation; each point committed as
  it finishes, or in group commits while every core computes);
* ``engine alone, N threads`` vs ``sweep, N workers (+ store)``: on all cores.

Each figure is the median (and the best) of ``--repeats`` rounds (every
variant once per round, so that load from other processes falls on all
alike; the best is the least disturbed by it) after a warm-up (which also
compiles or loads the fast kernel). Ratios are given three ways: of the
medians, the median of each round's own ratio (``paired``: a sweep against
the engine alone measured a moment before it), and of the bests. Run::

    python bench/bench_sweep.py [--engine fast] [--repeats 7] [--trials 500]

Not a test: it prints figures and asserts nothing.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from weaverbots.engines import DEFAULT_ENGINE, run_trials
from weaverbots.experiments import expand_grid, run_sweep
from weaverbots.checks import default_workers


def _timed(fn) -> float:
    """Seconds ``fn`` took, or what it reports when it times itself."""
    t0 = time.perf_counter()
    inner = fn()
    return inner if isinstance(inner, float) else time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engine", default=DEFAULT_ENGINE)
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    points = expand_grid(["leaf2", "s1", "s2", "s3", "s4"], ["exploring", "rvb"], "3..12")
    params = [p.params for p in points]
    n, trials, seed, engine = len(points), args.trials, args.seed, args.engine
    cores = default_workers()

    def engine_serial():
        for p in params:
            run_trials(p, trials, seed, engine=engine)

    def engine_threads():
        with cf.ThreadPoolExecutor(cores) as pool:
            list(pool.map(lambda p: run_trials(p, trials, seed, engine=engine), params))

    def sweep(workers, store):
        def run():
            # Only the sweep is timed; making and removing the temporary folder is not,
            # and neither is the file system's journal of it: synced before the
            # sweep starts, so that the sweep's own syncs wait for its own work only.
            folder = Path(tempfile.mkdtemp(prefix="wb-bench-")) if store else None
            if store:
                os.sync()
            try:
                t0 = time.perf_counter()
                run_sweep(points, trials, seed, workers=workers, engine=engine,
                          store=folder / "store" if folder else None)
                return time.perf_counter() - t0
            finally:
                if folder:
                    shutil.rmtree(folder)
        return run

    engine_serial()  # warm-up: compile or load the kernel, touch every code path
    sweep(cores, True)()

    print(f"{n} points x {trials} trials = {n * trials:,} trials, engine {engine}, {cores} cores, "
          f"median of {args.repeats} runs")
    figures = [
        ("engine alone, 1 thread", engine_serial, None),
        ("sweep, 1 worker", sweep(1, False), "engine alone, 1 thread"),
        ("sweep, 1 worker, store", sweep(1, True), "engine alone, 1 thread"),
        (f"engine alone, {cores} threads", engine_threads, None),
        (f"sweep, {cores} workers", sweep(cores, False), f"engine alone, {cores} threads"),
        (f"sweep, {cores} workers, store", sweep(cores, True), f"engine alone, {cores} threads"),
    ]
    # Round-robin: every variant once per round, so that load from other
    # processes falls on all of them alike; then the median of each.
    times: dict[str, list[float]] = {name: [] for name, _, _ in figures}
    for _ in range(args.repeats):
        for name, fn, _ in figures:
            times[name].append(_timed(fn))
    print(f"load average during the run: {os.getloadavg()[0]:.2f} (other work skews the figures)")
    med = {name: statistics.median(ts) for name, ts in times.items()}
    best = {name: min(ts) for name, ts in times.items()}
    print(f"{'':32s} {'median':>8s}    {'trials/s':>10s}  {'ratio':>6s}  {'paired':>6s}   {'best':>8s}  {'ratio':>6s}")
    for name, _, base in figures:
        r_med = f"{med[name] / med[base]:6.3f}" if base else " " * 6
        # The median of each round's own ratio: load that comes and goes over
        # seconds falls on both figures of a round alike and cancels.
        r_pair = (f"{statistics.median(a / b for a, b in zip(times[name], times[base])):6.3f}"
                  if base else " " * 6)
        r_best = f"{best[name] / best[base]:6.3f}" if base else " " * 6
        print(f"{name:32s} {med[name]:8.4f} s  {n * trials / med[name]:10,.0f}  {r_med}  {r_pair}   "
              f"{best[name]:8.4f}  {r_best}" + (f"   (ratios to {base})" if base else ""))

if __name__ == "__main__":
    main()
