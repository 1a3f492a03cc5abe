"""Benchmark: what ``weaverbots reproduce`` costs, as a user runs it.

Three variants, each a fresh ``weaverbots reproduce`` process (so imports and
compilation-cache loading count, as they do for a user):

* ``full``: the default study into an empty folder (every reading, the 32
  fixed orders, every perturbation, 3 root seeds, 500 trials a point, figures);
* ``rerun``: the same command again on that folder (every point from the stores);
* ``quick``: ``--quick`` into an empty folder;
* ``cold`` (only when asked for): ``full`` with an empty Numba cache
  (``NUMBA_CACHE_DIR`` a new folder), as a newcomer's first run, which
  compiles the kernels.

Each round runs every variant once (interleaved, so load from other
processes falls on all alike); the figures printed are the median and the
best of ``--repeats`` rounds, with the CPU seconds the process used (wall
time on a busy machine says little on its own), the load average, and where
the time went (simulation, claims, figures, report; from ``claims.json``).
Run::

    python bench/bench_reproduce.py [--repeats 3] [--only full,rerun,quick,cold]

Not a test: it prints figures and asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("weaverbots")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "weaverbots"]


def run(out: Path, *extra: str, env: dict | None = None) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([*_cli(), "reproduce", "--out", str(out), *extra], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    info = json.loads((out / "claims.json").read_text())
    return {"wall": wall, "cpu": cpu, "timings": info["timings"], "points": info["points"],
            "computed": info["computed"], "trials": info["trials_in_all"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", default="full,rerun,quick")
    args = ap.parse_args()
    want = args.only.split(",")
    res: dict[str, list[dict]] = {k: [] for k in want}
    root = Path(tempfile.mkdtemp(prefix="bench-reproduce-"))
    try:
        run(root / "warm", "--quick", "--trials", "5")  # compile or load the fast kernel once
        for i in range(args.repeats):
            if "full" in want or "rerun" in want:
                out = root / f"full{i}"
                r = run(out)
                if "full" in want:
                    res["full"].append(r)
                if "rerun" in want:
                    res["rerun"].append(run(out))
            if "quick" in want:
                res["quick"].append(run(root / f"quick{i}", "--quick"))
            if "cold" in want:
                cache = root / f"numba-cache{i}"
                cache.mkdir()
                res["cold"].append(run(root / f"cold{i}", env={**os.environ, "NUMBA_CACHE_DIR": str(cache)}))
            print(f"round {i + 1}: " + ", ".join(f"{k} {v[-1]['wall']:.1f} s" for k, v in res.items() if v),
                  flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"\nweaverbots reproduce, {os.cpu_count()} cores, load average now "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}; medians (best) of {args.repeats} rounds")
    for k, rs in res.items():
        if not rs:
            continue
        med = lambda f: statistics.median(f(r) for r in rs)  # noqa: E731
        stages = ", ".join(f"{s} {med(lambda r: r['timings'][s]):.1f}" for s in rs[0]["timings"])
        print(f"  {k:6s} wall {med(lambda r: r['wall']):6.1f} s (best {min(r['wall'] for r in rs):.1f}), "
              f"CPU {med(lambda r: r['cpu']):6.1f} s; {rs[0]['points']} points, {rs[0]['computed']} computed, "
              f"{rs[0]['trials']:,} trials; in-process stages (s): {stages}")


if __name__ == "__main__":
    main()
