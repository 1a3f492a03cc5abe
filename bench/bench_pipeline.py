"""Benchmark: the whole pipeline against the engine (issue 20), in one run, as ratios.

Every figure is the median of ``--rounds`` interleaved rounds (each round runs
every variant once, so load from other processes falls on all alike), with
the median of each round's own ratio (``paired``): on a shared machine the
ratios mean more than the rates. Sections (``--only`` picks some):

``sweep``
    One big point (``s3``, ``rvb``, 12 robots, ``--big-trials`` trials) on one
    worker: ``run_sweep`` in this process, and ``weaverbots sweep --workers 1``
    as a user runs it (a fresh process), against ``run_point(workers=1)`` on
    the same trials in the same round. Each is timed minus a 2,000-trial run
    of itself, which cancels start-up (imports, loading the kernel).
``many``
    The reproduction's workload: the study's points of its root seed (the
    first ``--points``), 500 trials each, on every core: ``run_sweep`` with a
    fresh results store, and without one, against the engine alone
    (``run_point`` per point on as many threads).
``reproduce``
    ``weaverbots reproduce --out DIR`` into an empty folder (fresh processes,
    the kernels cached): its wall time, and where it went (simulation,
    claims, figures, report: ``claims.json``'s own timings); then a rerun.
``cold``
    A newcomer's first run: the same command with ``NUMBA_CACHE_DIR`` an empty
    temporary folder (every kernel compiled), then again on that cache (warm).
``memory``
    The rules with memory against ``rvb``, trials per second on one core
    (``s3``, 12 robots).
``large``
    100 robots against 12 (per robot-step: the steps each released robot was
    out) and 1,000 objects against 15 (per trial-step), on one core. In
    ``s3`` a robot leaves every 10 steps and a trial lasts at most 600, so of
    100 robots at most 60 are ever on the field (``fast.on_field``); the row
    "100 robots on the field" releases one every 5 steps, so all 100 can be,
    and runs in the event loop with sets of robots in two words (up to 128
    robots; the general loop beyond).

Run::

    python bench/bench_pipeline.py [--rounds 3] [--only sweep,many,reproduce,cold,memory,large]

Not a test: it prints figures and asserts nothing.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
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

import numpy as np

import weaverbots as wb
from weaverbots.checks import default_workers
from weaverbots.experiments import Point, run_sweep

SECTIONS = ("sweep", "many", "reproduce", "cold", "memory", "large")
SMALL = 2_000  # the start-up run subtracted from a big point's


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("weaverbots")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "weaverbots.cli"]


class Time(tuple):
    """``(wall, cpu)`` seconds: CPU time (every thread of the process, or of the
    child) is what the work cost, whatever else the machine ran meanwhile."""

    wall = property(lambda self: self[0])
    cpu = property(lambda self: self[1])

    def __sub__(self, other: "Time") -> "Time":
        return Time((self[0] - other[0], self[1] - other[1]))


def _timed(fn, *args, **kwargs) -> Time:
    t0, c0 = time.perf_counter(), time.process_time()
    fn(*args, **kwargs)
    return Time((time.perf_counter() - t0, time.process_time() - c0))


def _run_cli(*args: str, env: dict | None = None) -> Time:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([*_cli(), *args], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return Time((wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime))


def _med(xs) -> float:
    return statistics.median(xs)


def _paired(num, den) -> float:
    """The median of each round's own ratio ``num / den``."""
    return statistics.median(a / b for a, b in zip(num, den))


def _load() -> str:
    return f"{os.getloadavg()[0]:.2f}"


class Rounds:
    """Collects each variant's figure per round; ``rounds`` runs them interleaved."""

    def __init__(self) -> None:
        self.figures: dict[str, list[float]] = {}

    def add(self, name: str, value: float) -> None:
        self.figures.setdefault(name, []).append(value)

    def __getitem__(self, name: str) -> list[float]:
        return self.figures[name]


# -- the sections: each ``round_*`` runs its variants once and adds their figures


def big_point() -> wb.Params:
    return wb.load_scenario("s3").params(rule="rvb", robots=12)


def round_sweep(r: Rounds, trials: int) -> None:
    p = big_point()
    pt = [Point("s3", p)]
    engine = _timed(wb.run_point, p, trials, 0, workers=1) - _timed(wb.run_point, p, SMALL, 0, workers=1)
    sweep = _timed(run_sweep, pt, trials, 0, workers=1) - _timed(run_sweep, pt, SMALL, 0, workers=1)
    args = ["sweep", "--scenario", "s3", "--rule", "rvb", "--robots", "12", "--workers", "1", "--json"]
    cli = _run_cli(*args, "--trials", str(trials)) - _run_cli(*args, "--trials", str(SMALL))
    for name, t in (("engine", engine), ("sweep", sweep), ("cli", cli)):
        r.add(name, (trials - SMALL) / t.wall)
        r.add(name + " cpu", (trials - SMALL) / t.cpu)


def study_points(count: int | None) -> list[Point]:
    from weaverbots.reproduce.study import StudyPlan, study_points as points_of

    seen: dict[str, Point] = {}
    for e in points_of(StudyPlan(), {}).by_seed()[0]:
        seen.setdefault(e.params.canonical_json(), Point(e.scenario, e.params))
    pts = list(seen.values())
    return pts if count is None else pts[:count]


def round_many(r: Rounds, pts: list[Point], cores: int) -> None:
    def engine():
        with cf.ThreadPoolExecutor(cores) as pool:
            list(pool.map(lambda p: wb.run_point(p.params, 500, 7, workers=1), pts))

    def sweep(store: bool):
        folder = Path(tempfile.mkdtemp(prefix="wb-bench-")) if store else None
        try:
            return _timed(run_sweep, pts, 500, 7, workers=cores, store=folder / "store" if folder else None)
        finally:
            if folder:
                shutil.rmtree(folder)

    for name, t in (("engine", _timed(engine)), ("sweep+store", sweep(True)), ("sweep", sweep(False))):
        r.add(name, t.wall)
        r.add(name + " cpu", t.cpu)


def _reproduce(out: Path, env: dict | None = None, *extra: str) -> dict:
    t = _run_cli("reproduce", "--out", str(out), *extra, env=env)
    info = json.loads((out / "claims.json").read_text())
    return {"wall": t.wall, "cpu": t.cpu, **info["timings"]}


def round_reproduce(r: Rounds, root: Path, i: int, extra: list[str]) -> None:
    out = root / f"full{i}"
    full = _reproduce(out, None, *extra)
    rerun = _reproduce(out, None, *extra)
    for stage, seconds in full.items():
        r.add(stage, seconds)
    r.add("rerun", rerun["wall"])
    shutil.rmtree(out)


def round_cold(r: Rounds, root: Path, i: int, extra: list[str]) -> None:
    cache = root / f"numba-cache{i}"
    cache.mkdir()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    for name in ("cold", "warm"):
        t = _reproduce(root / f"{name}{i}", env, *extra)
        r.add(name, t["wall"])
        r.add(name + " cpu", t["cpu"])
    for name in (f"cold{i}", f"warm{i}", f"numba-cache{i}"):
        shutil.rmtree(root / name)


def memory_rules() -> list[str]:
    from weaverbots.rules import registry
    from weaverbots.rules.memory import memory_of

    return [name for name in registry.names() if memory_of(registry.get(name)) is not None]


def _rate(p: wb.Params, trials: int, seed: int) -> tuple[float, wb.TrialBatch]:
    t0 = time.perf_counter()
    batch = wb.run_trials(p, trials, seed)
    return trials / (time.perf_counter() - t0), batch


def round_memory(r: Rounds, trials: int, seed: int) -> None:
    base = big_point()
    r.add("rvb", _rate(base, trials, seed)[0])
    for name in memory_rules():
        r.add(name, _rate(base.replace(rule=name), trials, seed)[0])


def _steps(p: wb.Params, batch: wb.TrialBatch) -> tuple[int, int]:
    """Steps the trials lasted (a failed one: the whole time limit), and the
    robot-steps in them: robot ``r`` is out from step ``r * release_interval``
    on, so robots a trial never released do not count."""
    t = np.where(batch.success, batch.time, p.time_limit).astype(np.int64) + 1  # steps 0..T
    ri = max(1, p.release_interval)
    out = np.minimum(p.robots, -(-t // ri))  # robots released before the trial ended
    return int(t.sum()), int((out * t - ri * out * (out - 1) // 2).sum())


BASE = "12 robots, 15 objects"


def large_points() -> dict[str, wb.Params]:
    base = big_point()
    units = [float(u) for u in np.resize([1.0, 3.0, 5.0, 8.0, 12.0, 15.0], 999)] + [18.0]
    return {BASE: base, "100 robots": base.replace(robots=100), ON_FIELD: base.replace(robots=100, release_interval=5),
            "1,000 objects": base.replace(state_units=units)}


ON_FIELD = "100 robots on the field"


def round_large(r: Rounds, trials: int, seed: int) -> None:
    for (name, p), n in zip(large_points().items(), (trials, trials // 10, trials // 10, trials // 20)):
        t0 = time.perf_counter()
        batch = wb.run_trials(p, max(1, n), seed)
        dt = time.perf_counter() - t0
        steps, robot_steps = _steps(p, batch)
        r.add(f"{name} robot-steps/s", robot_steps / dt)
        r.add(f"{name} trial-steps/s", steps / dt)


# -- printing


def print_sweep(r: Rounds, trials: int) -> None:
    print(f"\none big point (s3, rvb, 12 robots, {trials:,} trials) on one worker, minus a {SMALL:,}-trial run")
    print(f"  {'':34s}{'trials/s':>12s}{'/ engine':>10s}{'CPU-time':>10s}   (trials per CPU-second)")
    for name, label in (("engine", "run_point(workers=1)"), ("sweep", "run_sweep(workers=1)"),
                        ("cli", "weaverbots sweep --workers 1")):
        ratios = "" if name == "engine" else (f"{_paired(r[name], r['engine']):>10.3f}"
                                              f"{_paired(r[name + ' cpu'], r['engine cpu']):>10.3f}")
        print(f"  {label:34s}{_med(r[name]):>12,.0f}{ratios}")


def print_many(r: Rounds, n: int, cores: int) -> None:
    print(f"\nthe reproduction's workload: {n:,} of its points x 500 trials, {cores} workers")
    print(f"  {'':34s}{'seconds':>12s}{'/ engine':>10s}{'CPU-time':>10s}   (engine time / sweep time)")
    print(f"  {'engine alone (threads)':34s}{_med(r['engine']):>12.3f}")
    for name in ("sweep", "sweep+store"):
        label = "run_sweep" + (", fresh store" if name.endswith("store") else ", no store")
        print(f"  {label:34s}{_med(r[name]):>12.3f}{_paired(r['engine'], r[name]):>10.3f}"
              f"{_paired(r['engine cpu'], r[name + ' cpu']):>10.3f}")


def print_reproduce(r: Rounds, what: str) -> None:
    wall = _med(r["wall"])
    print(f"\nweaverbots reproduce {what}(fresh process, warm kernel cache): {wall:.2f} s wall "
          f"(min {min(r['wall']):.2f}), {_med(r['cpu']):.2f} CPU-s; rerun on its stores {_med(r['rerun']):.2f} s")
    for stage in ("simulation", "claims", "figures", "report"):
        if stage in r.figures:
            share = _paired(r[stage], r["wall"])
            print(f"  {stage:34s}{_med(r[stage]):>8.2f} s  {share:>6.1%} of the wall time")


def print_cold(r: Rounds, what: str) -> None:
    print(f"\nfirst run (empty NUMBA_CACHE_DIR) against a warm one, weaverbots reproduce {what}")
    print(f"  cold {_med(r['cold']):.2f} s, warm {_med(r['warm']):.2f} s: cold / warm "
          f"{_paired(r['cold'], r['warm']):.2f}x; CPU-s {_med(r['cold cpu']):.2f} against "
          f"{_med(r['warm cpu']):.2f}: {_paired(r['cold cpu'], r['warm cpu']):.2f}x")


def print_memory(r: Rounds, trials: int) -> None:
    print(f"\nrules with memory against rvb (s3, 12 robots, one core, {trials:,} trials a run)")
    print(f"  {'rvb':34s}{_med(r['rvb']):>12,.0f} trials/s")
    for name in memory_rules():
        print(f"  {name:34s}{_med(r[name]):>12,.0f} trials/s{_paired(r[name], r['rvb']):>8.3f}x rvb")


def print_large(r: Rounds) -> None:
    print("\nlarge swarms against the event kernel's own rate (s3, rvb, one core)")
    for name, per in ((BASE, None), ("100 robots", "robot"), (ON_FIELD, "robot"), ("1,000 objects", "trial")):
        for unit in ("robot", "trial"):
            if per in (None, unit):
                rates, base = r[f"{name} {unit}-steps/s"], r[f"{BASE} {unit}-steps/s"]
                ratio = f"{_paired(rates, base):>8.3f}x" if per else ""
                print(f"  {name:34s}{_med(rates):>14,.0f} {unit}-steps/s{ratio}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"some of {','.join(SECTIONS)}")
    ap.add_argument("--big-trials", type=int, default=600_000)
    ap.add_argument("--points", type=int, default=2_000, help="points of the reproduction's workload (0: all)")
    ap.add_argument("--engine-trials", type=int, default=100_000, help="trials a run, memory and large")
    ap.add_argument("--quick", action="store_true", help="reproduce --quick in the reproduce and cold sections")
    args = ap.parse_args()
    want = args.only.split(",")
    unknown = sorted(set(want) - set(SECTIONS))
    if unknown or args.rounds < 1 or args.big_trials <= SMALL or args.points < 0 or args.engine_trials < 20:
        print(f"error: --only {','.join(unknown)!r} / --rounds / --big-trials / --points / --engine-trials: "
              f"allowed: sections among {','.join(SECTIONS)}, rounds >= 1, big trials > {SMALL}, "
              "points >= 0, engine trials >= 20", file=sys.stderr)
        sys.exit(2)
    cores = default_workers()
    extra = ["--quick"] if args.quick else []
    what = "--quick " if args.quick else ""
    print(f"weaverbots {wb.__version__}, {cores} cores, {args.rounds} interleaved rounds; "
          f"load average at the start {_load()}")
    results = {name: Rounds() for name in want}
    pts = study_points(args.points or None) if "many" in want else []
    # warm-up: load (or compile) every kernel the rounds use, outside the timings
    wb.run_point(big_point(), SMALL, 1, workers=1)
    if "many" in want:
        run_sweep(pts[:200], 500, 1, workers=cores)
    if {"memory", "large"} & set(want):
        for p in [big_point().replace(rule=n) for n in memory_rules()] + list(large_points().values()):
            wb.run_trials(p, 20, 1)
    root = Path(tempfile.mkdtemp(prefix="wb-bench-pipeline-"))
    try:
        if {"reproduce", "cold"} & set(want):
            _reproduce(root / "warm-up", None, "--quick", "--trials", "5")
            shutil.rmtree(root / "warm-up")
        for i in range(args.rounds):
            for name in want:
                r = results[name]
                if name == "sweep":
                    round_sweep(r, args.big_trials)
                elif name == "many":
                    round_many(r, pts, cores)
                elif name == "reproduce":
                    round_reproduce(r, root, i, extra)
                elif name == "cold":
                    round_cold(r, root, i, extra)
                elif name == "memory":
                    round_memory(r, args.engine_trials, i + 1)
                elif name == "large":
                    round_large(r, args.engine_trials, i + 1)
            print(f"round {i + 1} of {args.rounds} done, load average {_load()}", flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    for name in want:
        r = results[name]
        if name == "sweep":
            print_sweep(r, args.big_trials)
        elif name == "many":
            print_many(r, len(pts), cores)
        elif name == "reproduce":
            print_reproduce(r, what)
        elif name == "cold":
            print_cold(r, what)
        elif name == "memory":
            print_memory(r, args.engine_trials)
        elif name == "large":
            print_large(r)
    print(f"\nload average at the end {_load()} ({cores} cores; other work skews the rates, less the ratios)")


if __name__ == "__main__":
    main()
