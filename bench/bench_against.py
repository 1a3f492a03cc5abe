"""The fast engine of this tree against the same engine at another revision: interleaved, outcomes checked.

A script, not a test. It checks the revision out into a temporary git
worktree (with its own compilation cache, so the first request there
compiles its loop), starts one long-lived process on each tree, and sends
both the same requests in turn (``run_trials`` of one point, one worker,
seeds 1, 2, ...), the order alternating round by round. Each process
times its own call by thread CPU time, which a busy shared machine inflates
less than the wall clock; the two must return the same outcomes (a
fingerprint of every trial's time and object, as ``bench_limit.py``'s), or
the script stops. It prints the
median of the rounds' ratios (this tree's speed over the revision's) with
the interquartile range.

Usage::

    python bench/bench_against.py REV [--rule rvb] [--robots 12] [--scenario s3]
                                      [--rounds 15] [--trials 40000]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent

CHILD = r"""
import sys, time
import weaverbots as wb
sys.path.insert(0, sys.argv[4])
from bench_limit import summary  # (this tree's bench; the engine is the tree's on PYTHONPATH)
p = wb.load_scenario(sys.argv[1]).params(rule=sys.argv[2], robots=int(sys.argv[3]))
wb.run_trials(p, 2000, 0, engine="fast", workers=1)  # compile or load the loop
print("ready", flush=True)
for line in sys.stdin:
    seed, n = map(int, line.split())
    c0 = time.thread_time()
    b = wb.run_trials(p, n, seed, engine="fast", workers=1)
    c = time.thread_time() - c0
    print(c, summary(b)[4], flush=True)  # the fingerprint of every trial's time and object
"""


def spawn(src: pathlib.Path, args) -> subprocess.Popen:
    """A process running the engine of the tree whose package is under ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src))
    p = subprocess.Popen([sys.executable, "-c", CHILD, args.scenario, args.rule, str(args.robots),
                          str(pathlib.Path(__file__).resolve().parent)],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    if p.stdout.readline().strip() != "ready":
        sys.exit(f"error: the engine under {src} did not start")
    return p


def ask(p: subprocess.Popen, seed: int, trials: int) -> tuple[float, int]:
    """``(thread CPU seconds, fingerprint of the trials' outcomes)`` of one request."""
    p.stdin.write(f"{seed} {trials}\n")
    p.stdin.flush()
    cpu, total = p.stdout.readline().split()
    return float(cpu), int(total)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("rev", help="the git revision to compare against (e.g. HEAD~1)")
    ap.add_argument("--scenario", default="s3")
    ap.add_argument("--rule", default="rvb")
    ap.add_argument("--robots", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--trials", type=int, default=40_000, help="trials per request")
    args = ap.parse_args()
    for name in ("robots", "rounds", "trials"):
        if getattr(args, name) < 1:
            print(f"error: --{name} {getattr(args, name)}: allowed: a positive integer", file=sys.stderr)
            sys.exit(2)
    try:
        subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", "--quiet", f"{args.rev}^{{commit}}"],
                       check=True, capture_output=True)
    except subprocess.CalledProcessError:
        print(f"error: rev: {args.rev!r} is not a commit of this repository; allowed: a git revision",
              file=sys.stderr)
        sys.exit(2)
    with tempfile.TemporaryDirectory() as tmp:
        tree = pathlib.Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(tree), args.rev],
                       check=True)
        try:
            old, new = spawn(tree / "src", args), spawn(ROOT / "src", args)
            ratios = []
            for r in range(args.rounds):
                order = (old, new) if r % 2 == 0 else (new, old)
                got = {id(p): ask(p, r + 1, args.trials) for p in order}
                (c_old, t_old), (c_new, t_new) = got[id(old)], got[id(new)]
                if t_old != t_new:
                    sys.exit(f"error: the two trees' outcomes differ on seed {r + 1}: {t_old} against {t_new}")
                ratios.append(c_old / c_new)
            for p in (old, new):
                p.stdin.close()
                p.wait()
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
    q1, _, q3 = statistics.quantiles(ratios, n=4)
    print(f"{args.scenario}, {args.rule}, {args.robots} robots: this tree's speed over {args.rev}'s "
          f"{statistics.median(ratios):.3f} (interquartile {q1:.3f}-{q3:.3f}), median of {args.rounds} "
          f"interleaved rounds of {args.trials:,} trials, thread CPU time, outcomes identical")


if __name__ == "__main__":
    main()
