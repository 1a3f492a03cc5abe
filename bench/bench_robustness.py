"""The robustness study's timings and the fast engine's speed with the imperfections on (issue 21).

A script, not a test. It prints:

* the engine: the paper workload (``s3``/``rvb``/12 robots, defaults) on one
  core, ideal against each imperfection at its realistic level (and all of
  them at once), interleaved rounds, the median of each round's ratio;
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

import weaverbots as wb
from weaverbots.robustness.plan import DEGRADATIONS

EXE = os.path.join(os.path.dirname(sys.executable), "weaverbots")


def rate(p: wb.Params, trials: int, seed: int) -> float:
    t = time.perf_counter()
    wb.run_trials(p, trials, seed=seed, workers=1)
    return trials / (time.perf_counter() - t)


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
    print(f"engine, s3/rvb/12, {trials} trials, one thread, {rounds} interleaved rounds (medians):")
    base = []
    ratios = {name: [] for name, _ in cases}
    for r in range(rounds):
        b = rate(ideal, trials, r)
        base.append(b)
        for name, p in cases:
            ratios[name].append(rate(p, trials, r) / b)
    print(f"  ideal: {statistics.median(base):,.0f} trials/s")
    for name, _ in cases:
        print(f"  {name}: {statistics.median(ratios[name]):.2f} of the ideal's speed")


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
    if not a.no_study:
        study(a.quick_runs, a.full_runs, a.rerun_runs)


if __name__ == "__main__":
    main()
