"""Benchmark of rules with memory, and of the paper's workload before and after memory (a script, not a test).

1. The paper's workload (``s3``, ``rvb``, 12 robots, defaults) on the fast
   engine, one thread, in two clean trees side by side: ``--before`` (the
   commit before memory was added, f769262) and ``--after`` (default
   61e0b73, the commit that completed memory in both engines, with nothing
   else on the fast path in between; later commits also change the engine,
   so ``--after HEAD`` measures them too), each
   extracted with ``git archive`` into a temporary folder and run in its own
   process. Rounds alternate which goes first; each round times ``--trials``
   trials after a warm-up. Printed: the median trials per CPU-second of the
   process (little moved by other load on a shared machine) and per
   wall-clock second of each, and the median of the rounds' own ratios (load
   that comes and goes cancels within a round).
2. The adaptive rules' speed on the same workload in this tree (one thread,
   median of ``--repeats``), beside rvb's.

Usage::

    python bench/bench_adaptive.py [--before f769262] [--after 61e0b73] [--rounds 7] [--trials 100000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

TIMER = """
import sys, time
from weaverbots.engines import fast
from weaverbots.scenarios import load_scenario
p = load_scenario("s3").params(rule="rvb", robots=12)
fast.run_trials(p, 2000, 99)  # warm-up: compile or load the cache
n = int(sys.argv[1])
c0, t0 = time.process_time(), time.perf_counter()
fast.run_trials(p, n, 1)
print(n / (time.process_time() - c0), n / (time.perf_counter() - t0))
"""


def extract(rev: str, into: Path) -> Path:
    """The tree of ``rev`` in ``into`` (``git archive``), its ``src`` folder returned."""
    archive = into / f"{rev}.tar"
    with open(archive, "wb") as f:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev], stdout=f, check=True)
    dest = into / rev
    dest.mkdir()
    with tarfile.open(archive) as t:
        t.extractall(dest, filter="data")
    return dest / "src"


def rate_in(src: Path, trials: int) -> tuple[float, float]:
    """Trials per CPU-second of the process (little moved by other load) and per wall-clock second."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(src.parent / ".numba"))
    out = subprocess.run([sys.executable, "-c", TIMER, str(trials)], env=env, capture_output=True, text=True,
                         check=True)
    cpu, wall = out.stdout.strip().splitlines()[-1].split()
    return float(cpu), float(wall)


def before_after(before: str, after: str, rounds: int, trials: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        trees = {name: extract(rev, Path(tmp)) for name, rev in (("before", before), ("after", after))}
        for src in trees.values():  # compile each tree's kernel once, outside the timing
            rate_in(src, 1000)
        rates = {"before": [], "after": []}
        ratios = []
        for k in range(rounds):
            order = ("before", "after") if k % 2 == 0 else ("after", "before")
            got = {name: rate_in(trees[name], trials) for name in order}
            for name in got:
                rates[name].append(got[name])
            ratios.append((got["after"][0] / got["before"][0], got["after"][1] / got["before"][1]))
        print(f"paper workload (s3, rvb, 12 robots), fast engine, 1 thread, {trials} trials, {rounds} rounds")
        for j, what in enumerate(("trials per CPU-second", "trials per wall-clock second")):
            b = statistics.median(r[j] for r in rates["before"])
            a = statistics.median(r[j] for r in rates["after"])
            print(f"  {what}: before ({before}) median {b:,.0f}, after ({after}) median {a:,.0f}; "
                  f"after / before {a / b:.3f}; median of the rounds' ratios "
                  f"{statistics.median(r[j] for r in ratios):.3f}")
            print(f"    before: {', '.join(f'{r[j]:,.0f}' for r in rates['before'])}")
            print(f"    after:  {', '.join(f'{r[j]:,.0f}' for r in rates['after'])}")


def adaptive_rates(trials: int, repeats: int) -> None:
    from weaverbots.engines import fast
    from weaverbots.rules.adaptive import ADAPTIVE
    from weaverbots.scenarios import load_scenario

    s3 = load_scenario("s3")
    print(f"rules on s3, 12 robots, fast engine, 1 thread, {trials} trials, median of {repeats}")
    for rule in ("rvb", *ADAPTIVE):
        p = s3.params(rule=rule, robots=12)
        fast.run_trials(p, 2000, 99)
        rates = []
        for seed in range(1, repeats + 1):
            c0 = time.process_time()
            b = fast.run_trials(p, trials, seed)
            rates.append(trials / (time.process_time() - c0))
        steps = np.where(b.success, b.time, p.time_limit).mean()
        print(f"  {rule:15s} {statistics.median(rates):>10,.0f} trials per CPU-second   "
              f"{statistics.median(rates) * steps:>12,.0f} steps/s   completion rate {b.success.mean():.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", default="f769262", help="commit before memory (default f769262)")
    ap.add_argument("--after", default="61e0b73", help="commit with memory (default 61e0b73; HEAD: today's tree)")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--trials", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-before-after", action="store_true")
    args = ap.parse_args()
    print(f"load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if not args.skip_before_after:
        before_after(args.before, args.after, args.rounds, args.trials)
    adaptive_rates(args.trials // 5, args.repeats)


if __name__ == "__main__":
    main()
