"""Benchmark of the embodied world (a script, not a test).

Workload: the 12-sector leaf of ``weaverbots embodied`` (the s1-like
stiffness set, ``[1]*6 + [4]*5 + [8]`` under the ``leaf`` layout), 12 robots,
every physical parameter at its default (physics step 0.25 s, 8 a model step),
rules ``rvb`` and ``exploring``; and the ideal configuration of the same point.

Prints, as medians of ``--repeats`` runs of ``--trials`` trials (seeds 1, 2,
...): trials per second of wall clock and per CPU-second of this process,
physics steps per trial, simulated seconds per trial; the same measured in
turns with the reference engine on the README's workload, whose quiet speed is
known, so that the ratio gives the embodied world's speed on a quiet machine
whatever else the machine is doing; and where the time goes (a profile of one
run, by part).

Usage::

    python bench/bench_embodied.py [--trials 40] [--repeats 3] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import platform
import pstats
import statistics
import time

import weaverbots as wb
from weaverbots.embodied import EmbodiedParams, ideal
from weaverbots.embodied.engine import simulate_trial, trial_stream

UNITS = [1] * 6 + [4] * 5 + [8]


def workload(rule: str) -> EmbodiedParams:
    return EmbodiedParams.from_model(wb.Params(state_units=UNITS, rule=rule, robots=12))


def measure(params, trials: int, repeats: int) -> dict:
    wall, cpu, steps, seconds, success = [], [], [], [], []
    for seed in range(1, repeats + 1):
        t0, c0 = time.perf_counter(), time.process_time()
        runs = [simulate_trial(params, trial_stream(params, seed, i)) for i in range(trials)]
        dw, dc = time.perf_counter() - t0, time.process_time() - c0
        wall.append(trials / dw)
        cpu.append(trials / dc)
        steps += [r.physics_steps for r in runs]
        seconds += [r.last * params.dt for r in runs]
        success.append(sum(r.result.success for r in runs) / trials)
    return {"wall": statistics.median(wall), "cpu": statistics.median(cpu), "steps": statistics.median(steps),
            "seconds": statistics.median(seconds), "success": statistics.median(success)}


#: Parts of the code a profile is summed by (a function's own time goes to the first part naming its file).
PARTS = (("controller", "embodied/controller.py"), ("physics: Chipmunk", "_chipmunk"),
         ("trial loop, drive and events", "embodied/engine.py"), ("rules", "weaverbots/rules/"),
         ("sensor, geometry, world", "embodied/"), ("numpy", "numpy"))


def profile(params, trials: int) -> list[tuple[str, float]]:
    prof = cProfile.Profile()
    prof.enable()
    for i in range(trials):
        simulate_trial(params, trial_stream(params, 99, i))
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values())
    shares: dict[str, float] = {}
    for (filename, _, name), v in stats.items():
        where = f"{filename}:{name}"
        part = next((label for label, key in PARTS if key in where), "other (Python, pymunk wrappers)")
        shares[part] = shares.get(part, 0.0) + v[2]
    return sorted(((k, v / total) for k, v in shares.items()), key=lambda kv: -kv[1])


def interleaved(params, trials: int, repeats: int, ref_trials: int) -> tuple[float, float]:
    """Medians of embodied and reference-engine trials per CPU-second, measured in turns.

    The reference engine (plain Python, s3, rvb, 12 robots: the README's
    yardstick, 387 trials/s on this project's 2-core machine when quiet) runs
    beside the embodied world, in turns, so a busy machine slows both alike
    and their ratio stands.
    """
    from weaverbots.engines import reference

    ref = wb.load_scenario("s3").params(rule="rvb", robots=12)
    emb, yard = [], []
    for seed in range(1, repeats + 1):
        c0 = time.process_time()
        for i in range(trials):
            simulate_trial(params, trial_stream(params, seed, i))
        emb.append(trials / (time.process_time() - c0))
        c0 = time.process_time()
        reference.run_trials(ref, ref_trials, seed)
        yard.append(ref_trials / (time.process_time() - c0))
    return statistics.median(emb), statistics.median(yard)


#: The reference engine's trials/s on the README's workload, measured there on a quiet machine.
REFERENCE_QUIET = 387.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=40, help="trials per run")
    ap.add_argument("--repeats", type=int, default=3, help="runs per figure (the median is printed)")
    ap.add_argument("--profile", action="store_true", help="also print where the time goes")
    args = ap.parse_args()

    p = workload("rvb")
    print(f"workload: 12-sector leaf {UNITS} (leaf layout), 12 robots; physics step {p.dt:g} s "
          f"({p.ticks_per_step} per model step of {p.step_seconds:g} s); "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    for label, params in (("rvb", p), ("exploring", workload("exploring")), ("rvb, ideal", ideal(p))):
        m = measure(params, args.trials, args.repeats)
        print(f"{label:11s}: {m['cpu']:5.1f} trials per CPU-second ({m['wall']:5.1f} per wall second); "
              f"median {m['steps']:.0f} physics steps and {m['seconds']:.0f} simulated s per trial; "
              f"completion rate {m['success']:.2f}")
    for label, params in (("rvb", p), ("exploring", workload("exploring"))):
        e, r = interleaved(params, args.trials, args.repeats, 4 * args.trials)
        print(f"{label:11s}: in turns with the reference engine (s3, rvb, 12 robots): {e:.1f} against "
              f"{r:.0f} trials per CPU-second, ratio {e / r:.4f}; at the reference engine's quiet "
              f"{REFERENCE_QUIET:g} trials/s (README) that is {e / r * REFERENCE_QUIET:.1f} embodied trials/s")
    if args.profile:
        print("where the time goes (rvb, a profile of one run; profiling inflates the share of small calls):")
        for part, share in profile(p, args.trials):
            print(f"  {part:32s} {share:6.1%}")


if __name__ == "__main__":
    main()
