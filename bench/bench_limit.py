"""The engine at the practical limit (issue 15): the fast engine against an event-driven C anchor.

A script, not a test. It compiles ``bench/anchor/limit.c`` (``gcc -O3
-march=native``, into a temporary directory), checks that the anchor's
outcomes are the engine's (successes, summed time and object, and a
fingerprint of every trial's outcome, on the same seeds), then runs the two
side by side on one core: interleaved rounds, anchor then engine on the same
seed in each round, and prints the medians of the rates and of each round's
own ratio (load from other work that comes and goes cancels within a round).

Workloads: ``s3``/``rvb``/12 robots at the defaults (the issue's), the other
three rules on the same point, then what the anchor cannot run: the event
loop against the general loop on the issue's workload, 100 robots (of which
``s3`` puts at most 60 on the field, so the event loop runs them) and 100 on
the field (a robot every 5 steps: the event loop with sets of robots in two
words, and the general loop on the same trials), 1,000 objects (the event
loop with wide sets), both cores, and the rules with memory (the event loop
against the general loop).

Usage::

    python bench/bench_limit.py [--trials 200000] [--rounds 7] [--only memory]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import pathlib
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import weaverbots as wb
from weaverbots.model import base_units
from weaverbots.rng import point_seed

ANCHOR = pathlib.Path(__file__).with_name("anchor") / "limit.c"
RULE_CODES = {"random": 0, "local": 1, "exploring": 2, "rvb": 3}


def build_anchor(workdir: str) -> str:
    """Compile the anchor into ``workdir``; return the program's path."""
    gcc = shutil.which("gcc")
    if gcc is None:
        print("error: gcc not found: the anchor is a C program, compiled with gcc", file=sys.stderr)
        sys.exit(2)
    exe = os.path.join(workdir, "limit")
    # -ffp-contract=off: no fused multiply-adds, so the floating point is the
    # reference's operation for operation (gcc contracts by default with -march)
    subprocess.run([gcc, "-O3", "-march=native", "-ffp-contract=off", "-o", exe, str(ANCHOR), "-lm"],
                   check=True)
    return exe


def events_per_trial(p: wb.Params, seed: int, trials: int = 60) -> tuple[float, float]:
    """``(robot events, steps at which N changes)`` per trial, on the reference's traces of ``trials`` trials.

    A robot event is a decision, an arrival or a give-up: what the event loop
    handles one robot at a time. Both engines run the same trials, so these are
    the counts of the engine's trials too.
    """
    from weaverbots.engines.reference import trace_trial

    events = changes = 0
    for k in range(trials):
        tr = trace_trial(p, seed=seed, trial=k)
        before, after = tr.state[:-1], tr.state[1:]
        events += len(tr.decisions) + int(((before == 2) & (after != 2)).sum() + ((before == 3) & (after == 4)).sum())
        changes += int((np.diff(tr.occupancy, axis=0) != 0).any(axis=1).sum())
    return events / trials, changes / trials


def anchor_args(p: wb.Params, seed: int, first: int, count: int) -> list[str]:
    """The anchor's command line for trials ``first .. first + count - 1`` of a point.

    Durations, release interval and capacity shortened as the fast engine
    does (values past what can matter within the time limit).
    """
    limit = p.time_limit
    lasts = [min(getattr(p, name), limit + 1) for name in ("s_time", "f_time", "w_time", "b_time")]
    units = ",".join(repr(float(u)) for u in base_units(p))
    values = [RULE_CODES[p.rule], units, int(p.layout == "shuffled"),
              int(point_seed(p.canonical_json(), seed)), first, count,  # its decimal, not its repr
              p.robots, min(p.n0, p.robots + 1), min(p.capacity, p.robots), *lasts,
              min(p.release_interval, limit), limit, repr(float(p.alpha)), repr(float(p.ke_base)),
              int(p.reset_wait), int(p.rvb_on_equal)]
    return [str(v) for v in values]


def run_anchor(exe: str, p: wb.Params, seed: int, count: int):
    """``(summary, trials/s, trials per CPU-s)``: the anchor's own timing of its trial loop."""
    out = subprocess.run([exe, *anchor_args(p, seed, 0, count)], capture_output=True, text=True,
                         check=True).stdout.split()
    return tuple(int(v) for v in out[:5]), count / float(out[5]), count / float(out[6])


def summary(batch: wb.TrialBatch) -> tuple[int, ...]:
    """What the anchor prints: trials, successes, summed time and object, fingerprint."""
    ok = batch.success
    k = np.arange(1, len(batch) + 1, dtype=np.uint64)
    t = (batch.time + 2).astype(np.uint64)
    a = (batch.finished_at + 2).astype(np.uint64)
    with np.errstate(over="ignore"):
        fingerprint = int((k * t * a).sum(dtype=np.uint64))
    return (len(batch), int(ok.sum()), int(batch.time[ok].sum()), int(batch.finished_at[ok].sum()),
            fingerprint)


def run_engine(p: wb.Params, seed: int, count: int, workers: int = 1):
    """``(batch, trials/s, trials per CPU-s)`` of the fast engine."""
    t0, c0 = time.perf_counter(), time.process_time()
    batch = wb.run_trials(p, count, seed, engine="fast", workers=workers)
    return batch, count / (time.perf_counter() - t0), count / (time.process_time() - c0)


def side_by_side(exe: str, p: wb.Params, trials: int, rounds: int):
    """Interleaved rounds of anchor and engine on seeds 1..rounds; checks outcomes agree.

    Returns the medians of the anchor's and the engine's trials/s, of each
    round's engine/anchor ratio of wall-clock rates and of CPU-time rates
    (less sensitive to other work on the machine), the range of the former,
    and the last batch.
    """
    anchor, engine, ratio, cpu_ratio = [], [], [], []
    for seed in range(1, rounds + 1):
        expected, a_rate, a_cpu = run_anchor(exe, p, seed, trials)
        batch, e_rate, e_cpu = run_engine(p, seed, trials)
        if summary(batch) != expected:
            sys.exit(f"error: the anchor's outcomes differ from the engine's on {p.rule}, seed {seed}: "
                     f"{expected} against {summary(batch)}")
        anchor.append(a_rate)
        engine.append(e_rate)
        ratio.append(e_rate / a_rate)
        cpu_ratio.append(e_cpu / a_cpu)
    m = statistics.median
    return m(anchor), m(engine), m(ratio), m(cpu_ratio), min(ratio), max(ratio), batch


def memory_rules(base: wb.Params, args) -> None:
    """The rules with memory: the event loop against the general loop, and against rvb per trial and per event."""
    from unittest import mock

    from weaverbots.engines import _events
    from weaverbots.rules import registry
    from weaverbots.rules.memory import memory_of

    memory = [name for name in registry.names() if memory_of(registry.get(name)) is not None]
    print("\nrules with memory (their own waits), s3, 12 robots, one core, median of "
          f"{max(3, args.rounds // 2)} interleaved rounds: the event loop (FIFO queues, each waiting "
          "robot's own give-up step) against the general loop's scan of every robot each visited step (outcomes checked "
          "identical), and their rate against rvb's in the same rounds")
    if not memory:
        print("none registered")
    per_trial, per_rvb = {}, {}
    for name in memory:
        p = base.replace(rule=name)
        trials = max(1, args.trials // 4)
        rates = {True: [], False: [], "rvb": []}
        for seed in range(1, max(3, args.rounds // 2) + 1):
            batches = {}
            for events in (True, False):
                with mock.patch.object(_events, "supports", return_value=events):
                    run_engine(p, 0, 200)  # compile or load this loop
                    batches[events], rate, _ = run_engine(p, seed, trials)
                rates[events].append(rate)
            rates["rvb"].append(run_engine(base, seed, trials)[1])
            if not batches[True].equals(batches[False]):
                sys.exit(f"error: the two loops differ on {name}, seed {seed}")
        ev, sc, rvb = (statistics.median(rates[k]) for k in (True, False, "rvb"))
        print(f"{name:<34}{ev:>12,.0f} trials/s event loop{sc:>12,.0f} trials/s general: {ev / sc:.2f}x; "
              f"{ev / rvb:.2f}x rvb's")
        per_trial[name] = events_per_trial(p, 1)
        per_rvb[name] = ev / rvb
    if memory:
        # a rule that changes the dynamics changes the work of a trial: the same ratios per robot event
        base_events, base_changes = events_per_trial(base, 1)
        print(f"\nper robot event (decisions, arrivals, give-ups; counted on the reference's traces of 60 trials): "
              f"rvb {base_events:.1f} events and {base_changes:.1f} steps changing N per trial")
        for name in memory:
            events, changes = per_trial[name]
            print(f"{name:<34}{events:>7.1f} events{changes:>7.1f} steps changing N per trial: "
                  f"{per_rvb[name] * events / base_events:.2f}x rvb's rate per event, "
                  f"{per_rvb[name] * changes / base_changes:.2f}x per step changing N")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=200_000, help="trials per run (issue's workload)")
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds per figure (medians printed)")
    ap.add_argument("--only", choices=("all", "memory"), default="all",
                    help="memory: only the rules with memory (no anchor)")
    args = ap.parse_args()
    for name in ("trials", "rounds"):
        if getattr(args, name) < 1:
            print(f"error: --{name} {getattr(args, name)}: allowed: a positive integer", file=sys.stderr)
            sys.exit(2)

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"machine: {platform.processor() or platform.machine()}, {cores} cores available; "
          f"load average at start {os.getloadavg()[0]:.2f}")
    base = wb.load_scenario("s3").params(rule="rvb", robots=12)
    if args.only == "memory":
        run_engine(base, 0, 2000)  # compile or load the kernels from the cache
        memory_rules(base, args)
        return
    with tempfile.TemporaryDirectory() as tmp:
        exe = build_anchor(tmp)
        run_engine(base, 0, 2000)  # compile or load the kernels from the cache
        print(f"\none core, {args.trials:,} trials per run, median of {args.rounds} interleaved rounds; "
              "outcomes of anchor and engine checked identical in every run;\n"
              "engine/anchor: median of the rounds' ratios of wall-clock rates (their range in "
              "brackets); CPU-time: the same of trials per CPU-second")
        print(f"{'workload':<34}{'anchor/s':>11}{'engine/s':>11}{'engine/anchor':>14}{'(min-max)':>13}"
              f"{'CPU-time':>10}{'rate':>7}{'mean time':>10}")
        rows = [("s3, rvb, 12 robots (the issue's)", base, args.trials, args.rounds)]
        for rule in ("random", "local", "exploring"):
            rows.append((f"s3, {rule}, 12 robots", base.replace(rule=rule), args.trials // 2,
                         max(3, args.rounds // 2)))
        for name, p, trials, rounds in rows:
            run_engine(p, 0, 2000)
            a, e, r, rc, lo, hi, batch = side_by_side(exe, p, trials, rounds)
            ok = batch.success
            mean = f"{batch.time[ok].mean():.1f}" if ok.any() else "-"
            print(f"{name:<34}{a:>11,.0f}{e:>11,.0f}{r:>14.3f}{f'({lo:.2f}-{hi:.2f})':>13}"
                  f"{rc:>10.3f}{ok.mean():>7.3f}{mean:>10}")

    print("\nthe event loop against the general loop (engines/_general.py) on the issue's workload, "
          f"one core, median of {args.rounds} interleaved rounds")
    from unittest import mock

    from weaverbots.engines import _events

    event_rates, general_rates, gains = [], [], []
    with mock.patch.object(_events, "supports", return_value=False):
        run_engine(base, 0, 2000)  # compile or load the general kernel
    for seed in range(1, args.rounds + 1):
        batch, e_rate, _ = run_engine(base, seed, args.trials)
        with mock.patch.object(_events, "supports", return_value=False):
            general, g_rate, _ = run_engine(base, seed, args.trials)
        if not batch.equals(general):
            sys.exit(f"error: the event and general loops differ on seed {seed}")
        event_rates.append(e_rate)
        general_rates.append(g_rate)
        gains.append(e_rate / g_rate)
    print(f"event loop {statistics.median(event_rates):,.0f} trials/s, general loop "
          f"{statistics.median(general_rates):,.0f} trials/s: {statistics.median(gains):.2f}x "
          "(identical outcomes)")

    print("\nbeyond the anchor's limits (no anchor): 100 robots (at most 60 on the field: the event loop) and 100 "
          "on the field (the event loop, sets of robots in two words; and the general loop), more than 64 objects "
          "(the event loop, sets of objects in several words), one core, median of 3 runs")
    units = [float(u) for u in np.resize([1.0, 3.0, 5.0, 8.0, 12.0, 15.0], 999)] + [18.0]
    crowd = base.replace(robots=100, release_interval=5)
    large = [("s3, rvb, 100 robots", base.replace(robots=100), max(1, args.trials // 10), True),
             ("100 on the field (one every 5 steps)", crowd, max(1, args.trials // 10), True),
             ("  the same, the general loop", crowd, max(1, args.trials // 10), False),
             ("1,000 objects, rvb, 12 robots", base.replace(state_units=units), max(1, args.trials // 20), True)]
    for name, p, trials, events in large:
        with contextlib.nullcontext() if events else mock.patch.object(_events, "supports", return_value=False):
            run_engine(p, 0, 200)
            rates = [run_engine(p, seed, trials)[1] for seed in (1, 2, 3)]
        print(f"{name:<38}{statistics.median(rates):>12,.0f} trials/s")

    print("\nboth cores (threads), the issue's workload, median of 3 runs")
    run_engine(base, 0, 20_000, workers=2)
    one = [run_engine(base, s, args.trials)[1] for s in (1, 2, 3)]
    two = [run_engine(base, s, args.trials, workers=2)[1] for s in (1, 2, 3)]
    print(f"1 core {statistics.median(one):,.0f} trials/s, 2 cores {statistics.median(two):,.0f} "
          f"trials/s: {statistics.median(two) / statistics.median(one):.2f}x")

    memory_rules(base, args)
    print(f"load average at the end: {os.getloadavg()[0]:.2f} (2 cores; other work skews the rates, "
          "less so the ratios)")


if __name__ == "__main__":
    main()
