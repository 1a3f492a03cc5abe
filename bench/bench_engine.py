"""Benchmark of the engines on the reference workload (a script, not a test).

Workload: scenario ``s3``, rule ``rvb``, 12 robots, every other parameter at
its default (completion rate about 0.9, about 250 steps per trial).

Prints trials/s and robot-steps/s (robots x steps simulated, a failed trial
counting ``time_limit`` steps), the median of ``--repeats`` runs after a
warm-up, for the fast engine on one and two cores (threads) and the
reference engine on one core (it has no parallel mode), on fewer trials.

Usage::

    python bench/bench_engine.py [--trials 200000] [--ref-trials 300] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import weaverbots as wb
from weaverbots.engines import fast, reference


def robot_steps(params: wb.Params, batch: wb.TrialBatch) -> int:
    steps = np.where(batch.success, batch.time, params.time_limit)
    return int(steps.sum()) * params.robots


def measure(run, params, trials: int, repeats: int):
    """Medians over ``repeats`` runs (seeds 1..repeats) of trials/s and
    robot-steps/s (wall clock) and of trials per CPU-second of this process
    (less sensitive to other load on the machine)."""
    rates, step_rates, cpu_rates, batch = [], [], [], None
    for seed in range(1, repeats + 1):
        t0, c0 = time.perf_counter(), time.process_time()
        batch = run(params, trials, seed)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        rates.append(trials / dt)
        step_rates.append(robot_steps(params, batch) / dt)
        cpu_rates.append(trials / dc)
    return (statistics.median(rates), statistics.median(step_rates),
            statistics.median(cpu_rates), batch)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=200_000, help="trials per run, fast engine")
    ap.add_argument("--ref-trials", type=int, default=300, help="trials per run, reference engine")
    ap.add_argument("--repeats", type=int, default=5, help="runs per figure (the median is printed)")
    args = ap.parse_args()

    params = wb.load_scenario("s3").params(rule="rvb", robots=12)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"workload: s3, rvb, 12 robots, defaults; {platform.processor() or platform.machine()}, "
          f"{cores} cores available; median of {args.repeats} runs")

    fast.run_trials(params, 2000, 0)  # warm-up: compile or load from cache
    rows = []
    for workers in (1, 2):
        run = lambda p, n, s, w=workers: wb.run_trials(p, n, s, engine="fast", workers=w)  # noqa: E731
        run(params, min(args.trials, 20_000), 0)  # warm-up of this configuration
        rate, step_rate, cpu_rate, batch = measure(run, params, args.trials, args.repeats)
        rows.append((f"fast, {workers} core{'s' if workers > 1 else ''}", args.trials,
                     rate, step_rate, cpu_rate, batch))
    reference.run_trials(params, 5, 0)
    rate, step_rate, cpu_rate, batch = measure(reference.run_trials, params, args.ref_trials, args.repeats)
    rows.append(("reference, 1 core", args.ref_trials, rate, step_rate, cpu_rate, batch))

    print(f"{'engine':<20}{'trials/run':>12}{'trials/s':>14}{'robot-steps/s':>16}"
          f"{'trials/CPU-s':>14}{'rate':>8}{'mean time':>11}")
    for name, n, rate, step_rate, cpu_rate, batch in rows:
        ok = batch.success
        print(f"{name:<20}{n:>12,}{rate:>14,.0f}{step_rate:>16,.0f}{cpu_rate:>14,.0f}"
              f"{ok.mean():>8.3f}{batch.time[ok].mean():>11.1f}")
    print(f"load average during the run: {os.getloadavg()[0]:.2f} (other work skews the figures)")
    print(f"speed-up fast (1 core) / reference: {rows[0][2] / rows[2][2]:,.0f}x; "
          f"2 cores / 1 core: {rows[1][2] / rows[0][2]:.2f}x")


if __name__ == "__main__":
    main()
