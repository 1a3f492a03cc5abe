"""Decisions per second of the C controller on the host (issue 23).

A script, not a test. On the same scans (s3-like heights, a quarter of the
sectors lifted) and the same streams, interleaved in each round:

* ``C, batch``: the host build (the strict flags, ``-O2``) deciding a batch
  in one call (``wb_hil_choose_many``: the double-to-height conversion and
  the SplitMix64 timer stand-in included);
* ``C, one call each``: the same, one cffi call per decision from Python (the
  hardware-in-the-loop overhead of the reference engine);
* ``model, Python``: the simulator's own rule on the same 16-bit numbers
  (``weaverbots.firmware.generate.decide16``), for scale.

Prints the medians of the rates over the rounds and each round's own ratio.

Usage::

    python bench/bench_firmware.py [--scans 200000] [--rounds 7] [--rule rvb]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import weaverbots as wb
from weaverbots.engines import hil
from weaverbots.firmware import generate as fw
from weaverbots.rng import TrialRandom


def scans_for(n_scans: int, sectors: int, seed: int = 23) -> np.ndarray:
    gen = np.random.default_rng(seed)
    units = np.array(wb.load_scenario("s3").params(rule="rvb", robots=1).state_units)[:sectors]
    occupancy = gen.integers(0, 4, (n_scans, sectors)) * (gen.random((n_scans, sectors)) < 0.25)
    return (units * occupancy).astype(np.float64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scans", type=int, default=200_000)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--rule", default="rvb")
    args = ap.parse_args()
    config = fw.configure(wb.Params(state_units=(1.0,) * 15, rule=args.rule, robots=1))
    ctl = hil.controller(config)
    ffi, lib = hil.library()
    scans = scans_for(args.scans, config.sectors)
    keys = np.arange(1, args.scans + 1, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    few = max(1, args.scans // 20)  # the slow paths run on a slice
    rates = {"C, batch": [], "C, one call each": [], "model, Python": []}
    for _ in range(args.rounds):
        states = keys.copy()
        t = time.perf_counter()
        ctl.choose(scans, states)
        rates["C, batch"].append(args.scans / (time.perf_counter() - t))

        states = keys[:few].copy()
        detail = np.zeros(2, dtype=np.uint64)
        pd = ffi.from_buffer("uint64_t[]", detail)
        t = time.perf_counter()
        for j in range(few):
            lib.wb_hil_choose(ctl.address, ffi.from_buffer("double[]", scans[j]), config.sectors,
                              ffi.from_buffer("uint64_t[]", states[j:j + 1]), pd)
        rates["C, one call each"].append(few / (time.perf_counter() - t))

        t = time.perf_counter()
        for j in range(few):
            fw.decide16(config, scans[j], TrialRandom(int(keys[j])))
        rates["model, Python"].append(few / (time.perf_counter() - t))

    print(f"rule {args.rule}, {config.sectors} sectors, {args.scans} scans, {args.rounds} rounds (medians)")
    base = statistics.median(rates["C, batch"])
    for name, values in rates.items():
        ratio = statistics.median(b / v for b, v in zip(rates["C, batch"], values))
        print(f"  {name:18s} {statistics.median(values):14,.0f} decisions/s"
              + ("" if values is rates["C, batch"] else f"   (C batch is {ratio:,.1f}x)"))
    print(f"  one decision of the C controller on the host: {1e9 / base:.0f} ns (conversion and timer included)")


if __name__ == "__main__":
    main()
