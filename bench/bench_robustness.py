"""The robustness study's timings and the fast engine's speed with the imperfections on (issue 21).

A script, not a test. It prints:

* the engine: the paper workload (``s3``/``rvb``/12 robots, defaults) on one
  core, ideal against each imperfection at its realistic level (and all of
  them at once), interleaved rounds, the median of each round's ratio;
* the floor under the sensor noise and the timer skew: the library calls
  the model itself makes (a normal and an ``exp`` per perceived value, a
  ``pow`` per timer number), counted per trial and priced alone;
* ``weaverbots robustness --quick`` into a new folder (medians of
  ``--quick-runs``, each a fresh process, so compilation loaded from Numba's
  cache is included);
* the full study into a new folder (``--full-runs``), and its rerun from the
  store (``--rerun-runs``).

Usage::

    python bench/bench_robustness.py [--trials 20000] [--rounds 5] [--quick-runs 3] [--full-runs 1]
                                     [--rerun-runs 3] [--no-study]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import weaverbots as wb
from weaverbots.robustness.plan import DEGRADATIONS

EXE = os.path.join(os.path.dirname(sys.executable), "weaverbots")


def rates(p: wb.Params, trials: int, seed: int) -> tuple[float, float]:
    """Trials, and simulated steps (a failed trial lasts the time limit), per second of this thread's CPU
    time (``workers=1`` runs them in the calling thread): on a shared machine the wall clock also counts
    the time other work held the core, which moved the ratios of one round from 0.5 to 2. Steps, for an
    imperfection that makes the trials longer or shorter."""
    t = time.thread_time()
    batch = wb.run_trials(p, trials, seed=seed, workers=1)
    dt = time.thread_time() - t
    return trials / dt, float(np.where(batch.success, batch.time + 1, p.time_limit + 1).sum()) / dt


def rate(p: wb.Params, trials: int, seed: int) -> float:
    return rates(p, trials, seed)[0]


def engine(trials: int, rounds: int) -> None:
    ideal = wb.load_scenario("s3").params(rule="rvb", robots=12)
    cases = [(d.name, ideal.replace(**d.changes(d.realistic))) for d in DEGRADATIONS]
    every = {}
    for d in DEGRADATIONS:
        if d.parameter != "fail_rate" or "stop" in d.name:
            every.update(d.changes(d.realistic))
    cases.append(("all at once", ideal.replace(**every)))
    for _, p in [("ideal", ideal)] + cases:  # compile every kernel first
        wb.run_trials(p, 200, seed=0, workers=1)
    print(f"engine, s3/rvb/12, {trials} trials, one thread (its CPU time), {rounds} interleaved rounds (medians):")
    base = []
    ratios = {name: [] for name, _ in cases}
    steps = {name: [] for name, _ in cases}
    for r in range(rounds):
        b, bs = rates(ideal, trials, r)
        base.append(b)
        for name, p in cases:
            a, a_s = rates(p, trials, r)
            ratios[name].append(a / b)
            steps[name].append(a_s / bs)
    print(f"  ideal: {statistics.median(base):,.0f} trials/s")
    for name, _ in cases:
        print(f"  {name}: {statistics.median(ratios[name]):.2f} of the ideal's speed in trials, "
              f"{statistics.median(steps[name]):.2f} in simulated steps")


def _libm_loops():
    """Compiled loops that make only the sensor noise's and the timer skew's library calls: each call
    independent of the last (their throughput), and each waiting for the last one's result (their
    latency, as a decision waits for its number before the trial goes on); and the chained loop's
    own work without the calls, to take off."""
    import math

    import numpy as np
    from numba import njit

    from weaverbots.engines import _imperfect as imp

    @njit
    def noise(count, sigma):  # one normal (log, sqrt, cos) and one exp per perceived value
        s, acc = np.uint64(1), 0.0
        for _ in range(count):
            s, z = imp.normal(s)
            acc += math.exp(sigma * z)
        return acc

    @njit
    def timer(count, bias):  # the robot's timer: u ** (1 + bias) when skewed
        s, acc = np.uint64(1), 0.0
        for _ in range(count):
            s, u = imp.timer(s, 0, bias)
            acc += u
        return acc

    @njit
    def noise_chained(count, sigma):
        s, acc = np.uint64(1), 0.5
        for _ in range(count):
            s, z = imp.normal(s ^ np.uint64(acc > 1e300))  # the next draw waits for the last value
            acc = math.exp(sigma * z)
        return acc

    @njit
    def noise_chained_base(count, sigma):  # the same chain with a uniform number and no exp
        s, acc = np.uint64(1), 0.5
        for _ in range(count):
            s, u = imp.uniform(s ^ np.uint64(acc > 1e300))
            acc = sigma * u
        return acc

    @njit
    def timer_chained(count, bias):
        s, acc = np.uint64(1), 0.5
        for _ in range(count):
            s, u = imp.uniform(s)
            x = 0.5 * acc + 0.5 * u
            acc = x ** (1.0 + bias) if bias != 0.0 else x
        return acc

    return noise, timer, noise_chained, noise_chained_base, timer_chained


def _per_call(f, arg, count=2_000_000, repeats=5) -> float:
    f(1000, arg)
    best = []
    for _ in range(repeats):
        t = time.perf_counter()
        f(count, arg)
        best.append((time.perf_counter() - t) / count)
    return statistics.median(best)


def floors(trials: int) -> None:
    """What the model's own library calls cost: the sensor noise draws a normal number and takes an
    ``exp`` for each lifted object in every scan, the skewed timer takes a ``pow`` per number. Counted
    in the reference engine (the same draws as the fast one), priced in compiled loops of those calls
    alone, against the ideal trial's whole time: the speed each can reach at most, whatever the loop
    (added to the ideal trial's own work, or alone)."""
    from weaverbots.engines import reference
    from weaverbots.rng import RobotRandom, TrialRandom

    ideal = wb.load_scenario("s3").params(rule="rvb", robots=12)
    wb.run_trials(ideal, 200, seed=0, workers=1)
    ideal_s = statistics.median([1.0 / rate(ideal, trials, r) for r in range(3)])
    counts = {"normal": 0, "timer": 0}
    normal, timer_random = TrialRandom.normal, RobotRandom.random

    def counted_normal(self):
        counts["normal"] += 1
        return normal(self)

    def counted_random(self):
        counts["timer"] += 1
        return timer_random(self)

    by = {d.name: d for d in DEGRADATIONS}
    TrialRandom.normal, RobotRandom.random = counted_normal, counted_random
    try:
        n_ref = 400
        noisy, skewed = (ideal.replace(**by[k].changes(by[k].realistic)) for k in ("sensor noise", "timer skew"))
        reference.run_trials(noisy, n_ref, seed=1)
        normals = counts["normal"] / n_ref
        counts["timer"] = 0
        reference.run_trials(skewed, n_ref, seed=1)
        pows = counts["timer"] / n_ref
    finally:
        TrialRandom.normal, RobotRandom.random = normal, timer_random
    noise, timer, noise_chained, noise_chained_base, timer_chained = _libm_loops()
    costs = {
        "sensor noise": (normals, _per_call(noise, by["sensor noise"].realistic),
                         _per_call(noise_chained, by["sensor noise"].realistic)
                         - _per_call(noise_chained_base, by["sensor noise"].realistic)),
        "timer skew": (pows, _per_call(timer, by["timer skew"].realistic) - _per_call(timer, 0.0),
                       _per_call(timer_chained, by["timer skew"].realistic) - _per_call(timer_chained, 0.0)),
    }
    print(f"the model's library calls against the ideal trial ({ideal_s * 1e6:.2f} us, s3/rvb/12), the speed each "
          f"allows at most on top of the ideal trial's work:")
    for name, (calls, each, chained) in costs.items():
        print(f"  {name}: {calls:.0f} calls per trial; independent {each * 1e9:.1f} ns each: "
              f"{ideal_s / (ideal_s + calls * each):.2f}; each waiting for the last {chained * 1e9:.1f} ns: "
              f"{ideal_s / (ideal_s + calls * chained):.2f}")


def timed(args: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run([EXE, *args], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def study(quick_runs: int, full_runs: int, rerun_runs: int) -> None:
    with tempfile.TemporaryDirectory(prefix="bench-robust-") as tmp:
        quick = []
        for i in range(quick_runs):
            out = os.path.join(tmp, f"q{i}")
            quick.append(timed(["robustness", "--out", out, "--quick", "--quiet"]))
            shutil.rmtree(out)
        if quick:
            print(f"robustness --quick, new folder: median {statistics.median(quick):.1f} s of "
                  f"{', '.join(f'{x:.1f}' for x in quick)}")
        full, out = [], None
        for i in range(full_runs):
            if out is not None:
                shutil.rmtree(out)
            out = os.path.join(tmp, f"f{i}")
            full.append(timed(["robustness", "--out", out, "--quiet"]))
        if full:
            print(f"robustness (full), new folder: median {statistics.median(full):.1f} s of "
                  f"{', '.join(f'{x:.1f}' for x in full)}")
            rerun = [timed(["robustness", "--out", out, "--quiet"]) for _ in range(rerun_runs)]
            if rerun:
                print(f"robustness (full), rerun from the store: median {statistics.median(rerun):.1f} s of "
                      f"{', '.join(f'{x:.1f}' for x in rerun)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=20_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--quick-runs", type=int, default=3)
    ap.add_argument("--full-runs", type=int, default=1)
    ap.add_argument("--rerun-runs", type=int, default=3)
    ap.add_argument("--no-study", action="store_true", help="only the engine's figures")
    ap.add_argument("--no-engine", action="store_true", help="only the study's timings")
    a = ap.parse_args()
    print(f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    if not a.no_engine:
        engine(a.trials, a.rounds)
        floors(a.trials)
    if not a.no_study:
        study(a.quick_runs, a.full_runs, a.rerun_runs)


if __name__ == "__main__":
    main()
