"""The C controller (weaverbots.firmware) decides what the model decides, in and out of the loop.

Figures (scans tested, decisions in the rounding band per million, trials
that differ) are printed; ``pytest -s tests/test_firmware.py`` shows them.
"""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest

from weaverbots.study_folder import MARK_FILE

import weaverbots as wb
from weaverbots.cli import main
from weaverbots.engines import hil, run_trials
from weaverbots.firmware import generate as fw
from weaverbots.rng import TrialRandom
from weaverbots.rules.adaptive import FAILS, K
from weaverbots.rules.memory import EV_CHOOSE, EV_JOIN, EV_START
from weaverbots.statistics import wilson_interval

STATES = {1: "S", 2: "F", 3: "W", 4: "B"}


def params(rule="rvb", n=15, **kw):
    return wb.Params(state_units=(1.0,) * n, rule=rule, robots=1, **kw)


def point(scenario, rule, robots, **kw):
    return wb.load_scenario(scenario).params(rule=rule, robots=robots, **kw)


# -- the library ------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("rule,sets", [("rvb", {}), ("rvb-adaptive", {"tune_step": 0.5, "reset_wait": True})])
def test_every_configuration_compiles_warning_free_with_the_strict_flags(tmp_path, rule, sets):
    config = fw.configure(params(rule, **sets))
    fw._lay_out(tmp_path, config, (fw.HIL_SOURCE, fw.HIL_HEADER))
    done = subprocess.run([fw.host_compiler(), *fw.STRICT, "-O2", "-c", "weaverbots.c", fw.HIL_SOURCE],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr


def test_fixed_point_log2_and_exp2_within_their_stated_error():
    _, lib = hil.library()
    h = np.arange(1, 65536)
    log2 = np.array([lib.wb_log2_q16(int(x)) for x in h], dtype=np.float64) / 2**16
    assert np.abs(log2 - np.log2(h)).max() <= fw.LOG2_ERROR
    assert (np.diff(log2) > 0).all()  # so log2 Vmax - log2 Vmin never wraps below 0
    f = np.arange(65536)
    exp2 = np.array([lib.wb_exp2_neg_q16(int(x)) for x in f], dtype=np.float64) / 2**16
    assert np.abs(exp2 - 2.0 ** (-f / 65536)).max() <= fw.EXP2_ERROR
    assert exp2[0] == 1.0  # Rv = 1 gives Ke = KeBase exactly


def test_self_tuning_scales_are_the_floating_point_orbit():
    ks = fw.self_tuning_scales(1.0)
    assert ks == [2.0**j for j in range(-4, 5)]
    with pytest.raises(fw.FirmwareError, match="tune_step"):
        fw.self_tuning_scales(0.1)


# -- (a) scans --------------------------------------------------------------------


def _random_scan(gen, n):
    if gen.random() < 0.2:  # the whole range of heights the C scan takes
        return (gen.integers(1, 65536, n) * (gen.random(n) < 0.5)).astype(np.float64)
    return (gen.integers(0, 4, n) * gen.integers(1, 19, n) * (gen.random(n) < gen.uniform(0.1, 0.9))).astype(
        np.float64)


def _random_config(gen, rule):
    n = int(gen.choice([15, 15, 8, 31]))
    alpha = float(gen.choice([1.0, 1.0, 0.0, gen.uniform(0.0, 4.0)]))
    sets = dict(alpha=alpha, ke_base=float(gen.choice([180.0, gen.uniform(1.0, 180.0)])),
                rvb_on_equal=bool(gen.random() < 0.5))
    if rule in fw.ADAPTIVE:
        sets.update(fail_growth=float(gen.uniform(0.0, 2.0)), wait_gamma=float(gen.uniform(0.0, 1.0)),
                    tune_step=float(gen.choice([0.5, 1.0, 2.0])))
        sets = {k: v for k, v in sets.items() if k in fw.ADAPTIVE[rule][0].reads() or k == "rvb_on_equal"}
    return fw.configure(params(rule, n, **sets))


class Tally:
    def __init__(self):
        self.scans = self.in_band = self.mismatch_in = self.mismatch_out = self.explored = self.waits = 0
        self.worst = 0.0  # largest |C heading - model heading| / its bound

    def add(self, c_target, decision):
        self.scans += 1
        self.explored += decision.heading is not None
        self.waits += decision.wait is not None
        if decision.in_band:
            self.in_band += 1
            self.mismatch_in += c_target != decision.target
        else:
            self.mismatch_out += c_target != decision.target

    def report(self, what):
        print(f"\n{what}: {self.scans} scans; in the rounding band {self.in_band} "
              f"({1e6 * self.in_band / self.scans:.0f} per million), of which {self.mismatch_in} decided "
              f"otherwise; outside it {self.mismatch_out} mismatches; worst heading error "
              f"{self.worst:.2f} of its bound; {self.explored} rvb explorations, {self.waits} "
              "value-dependent waits")


def _plain_scans(gen, tally, rule, configs, per_config):
    for _ in range(configs):
        config = _random_config(gen, rule)
        ctl = hil.controller(config)
        scans = np.array([_random_scan(gen, config.sectors) for _ in range(per_config)])
        keys = gen.integers(0, 2**63, per_config, dtype=np.int64).astype(np.uint64)
        states = keys.copy()
        targets, details = ctl.choose(scans, states)
        for j in range(per_config):
            rng = TrialRandom(int(keys[j]))
            d = fw.decide16(config, scans[j], rng)
            assert rng.state == int(states[j])  # the same draws
            tally.add(int(targets[j]), d)
            if d.heading is not None:
                lifted = scans[j][scans[j] > 0]
                err = abs(int(details[j, 0]) / 2**32 - config.sectors - d.heading)
                tally.worst = max(tally.worst, err / config.heading_error(lifted.max(), lifted.min()))


def _memory_scans(gen, tally, rule, configs, per_config):
    """Adaptive rules: the robot's memory (scale k, run of lonely waits) drawn at random, on both sides."""
    ffi, lib = hil.library()
    for _ in range(configs):
        config = _random_config(gen, rule)
        ctl = hil.controller(config)
        a = config.adaptive
        row = np.zeros(2, dtype=np.float64)
        mem = ffi.from_buffer("double[]", row)
        robot = ffi.cast("wb_robot *", mem)
        for _ in range(per_config):
            scan = _random_scan(gen, config.sectors)
            key = int(gen.integers(0, 2**63))
            memory = np.zeros(a.size)
            a.start(memory, config.params)
            lib.wb_hil_event(ctl.address, EV_START, mem, ffi.NULL, 0, 0, ffi.NULL)
            if a.selftune:
                robot.tune = int(gen.integers(0, len(config.tune_k)))
                memory[K] = config.tune_k[robot.tune]
            if a.failures:
                robot.fails = int(gen.integers(0, 30))
                memory[FAILS] = float(robot.fails)
            state = np.array([key], dtype=np.uint64)
            g = lib.wb_hil_event(ctl.address, EV_CHOOSE, mem, ffi.from_buffer("double[]", scan),
                                 scan.size, 0, ffi.from_buffer("uint64_t[]", state))
            rng = TrialRandom(key)
            d = fw.decide16(config, scan, rng, memory)
            assert rng.state == int(state[0])
            if a.wait and not d.in_band:
                c_wait = lib.wb_hil_event(ctl.address, EV_JOIN, mem, ffi.NULL, 0, 1, ffi.NULL)
                assert c_wait == a.join(memory, 1, 0, config.params)
            tally.add(int(g), d)


def _scan_equality(gen, plain, memory):
    tally = Tally()
    for rule in ("random", "local", "exploring"):
        _plain_scans(gen, tally, rule, 2, plain // 20)
    _plain_scans(gen, tally, "rvb", 14, plain // 20)
    for rule in fw.ADAPTIVE:
        _memory_scans(gen, tally, rule, 4, memory // 20)
    return tally


@pytest.mark.slow
def test_scans_the_c_code_decides_as_the_model_on_the_same_16_bit_numbers():
    tally = _scan_equality(np.random.default_rng(2023), plain=10_000, memory=2_000)
    tally.report("scans")
    assert tally.scans >= 12_000
    assert tally.mismatch_out == 0
    assert tally.worst <= 1.0  # the stated bound holds on every explored decision
    assert tally.in_band <= 0.002 * tally.scans  # rare (about 1e-4 of rvb's explored decisions)


@pytest.mark.slow
def test_scans_100000_the_c_code_decides_as_the_model():
    tally = _scan_equality(np.random.default_rng(23), plain=86_000, memory=14_000)
    tally.report("scans")
    assert tally.scans >= 100_000
    assert tally.mismatch_out == 0 and tally.worst <= 1.0


def test_a_decision_near_a_half_way_point_is_counted_in_the_band():
    # Rv = 2, alpha = 1: theta_e N / 360 = 3.75 (2u - 1); a u with x at a whole number
    config = fw.configure(params("rvb"))
    scan = np.zeros(15)
    scan[[3, 9]] = (2.0, 1.0)
    r = next(r for r in range(65536) if abs((3 + 0.5 + 3.75 * (2 * r / 65536 - 1)) % 1.0) < 2e-4)
    d = fw.decide16(config, scan, fw._Replay([r]))
    assert d.in_band and abs(d.heading - round(d.heading)) < config.heading_error(2.0, 1.0)


# -- the state machine ----------------------------------------------------------------


@pytest.mark.parametrize("reset_wait", [False, True])
def test_the_state_machine_ticks_as_the_reference_engine(reset_wait):
    p = point("s1", "random", 6, reset_wait=reset_wait, w_time=40, time_limit=400)
    tr = wb.trace_trial(p, seed=3)
    ffi, lib = hil.library()
    ctl = hil.controller(fw.configure(p))
    n = p.n_objects
    decisions = {(t, r): g for t, r, g in tr.decisions}
    wanted = []
    rand = ffi.callback("uint16_t(void *)", lambda ctx: wanted[-1])
    checked = 0
    for r in range(p.robots):
        robot = ffi.new("wb_robot *")
        release = r * p.release_interval
        for t in range(tr.steps):
            if t < release:
                continue
            if t == release:
                lib.wb_start(robot, ctl.params)
            event = lib.wb_tick(robot, ctl.params)
            if event == 1:  # WB_DECIDE: draw the number that makes the trace's choice
                wanted.append(math.ceil(decisions[(t, r)] * 65536 / n))
                heights = ffi.new("uint16_t[]", n)
                assert lib.wb_decide(robot, ctl.params, heights, rand, ffi.NULL, ffi.NULL) == decisions[(t, r)]
            elif event == 2:  # WB_ARRIVE
                lib.wb_arrive(robot, ctl.params, 1 if tr.state[t, r] == 3 else 0)
            elif event == 3:  # WB_GIVE_UP
                lib.wb_give_up(robot, ctl.params, int(tr.occupancy[t - 1, robot.target]))
            if tr.state[t, r] == 3 and event != 2:
                joined = [q for q in range(p.robots) if q != r and tr.state[t, q] == 3
                          and tr.target[t, q] == tr.target[t, r] and (t == 0 or tr.state[t - 1, q] != 3)]
                if joined:
                    lib.wb_others_joined(robot, ctl.params, int(tr.occupancy[t, tr.target[t, r]]))
            assert (STATES[robot.state], robot.timer) == (STATES[int(tr.state[t, r])], int(tr.timer[t, r])), (t, r)
            checked += 1
    assert checked > 1000


# -- (b) whole trials in the loop -----------------------------------------------------

POINTS = [(s, rule, robots) for s in ("s1", "s3") for rule in ("exploring", "rvb") for robots in (8, 16)]


@pytest.mark.slow
def test_the_loop_gives_the_same_trials_on_both_engines():
    p = point("s3", "rvb", 8)
    fast = hil.run_trials(p, 30, seed=5, engine="fast")
    ref = hil.run_trials(p, 30, seed=5, engine="reference")
    assert np.array_equal(fast.time, ref.time) and np.array_equal(fast.finished_at, ref.finished_at)


@pytest.mark.slow
def test_the_loop_gives_the_same_trials_on_both_engines_with_memory():
    p = point("s1", "rvb-adaptive", 8)
    fast = hil.run_trials(p, 40, seed=6, engine="fast")
    ref = hil.run_trials(p, 40, seed=6, engine="reference")
    assert np.array_equal(fast.time, ref.time) and np.array_equal(fast.finished_at, ref.finished_at)


def test_the_loop_decides_in_c():
    p = point("s1", "rvb", 8)
    before = hil.run_trials(p, 100, seed=4)
    ctl = hil.controller(fw.configure(p))
    ke = ctl.params.ke_q16
    try:
        ctl.params.ke_q16 = 0  # Ke = 0 in C: straight to the best, as exploring
        changed = hil.run_trials(p, 100, seed=4)
    finally:
        ctl.params.ke_q16 = ke
    assert (changed.time != before.time).sum() > 10
    assert np.array_equal(hil.run_trials(p, 100, seed=4).time, before.time)


def test_completion_rates_in_the_loop_lie_in_the_simulators_intervals():
    trials = 500
    differ = 0
    for s, rule, robots in POINTS:
        p = point(s, rule, robots)
        sim = run_trials(p, trials, seed=11)
        loop = hil.run_trials(p, trials, seed=11)
        low, high = wilson_interval(int(sim.success.sum()), trials)
        rate = loop.success.mean()
        print(f"\n{s} {rule} {robots} robots: simulator {sim.success.mean():.3f} [{low:.3f}, {high:.3f}], "
              f"in the loop {rate:.3f}; {int((sim.time != loop.time).sum())} of {trials} trials differ")
        assert low <= rate <= high
        differ += int((sim.time != loop.time).sum())
    assert differ <= 0.01 * trials * len(POINTS)  # the same streams: 16-bit numbers change few trials


def _identity(points, trials, seed):
    """Trials in the loop against the model's rule on the same 16-bit numbers: equal unless in the band."""
    band_trials = differ_in_band = 0
    for s, rule, robots in points:
        p = point(s, rule, robots)
        loop = hil.run_trials(p, trials, seed=seed, engine="reference" if rule in fw.ADAPTIVE else "fast")
        model, band = hil.run_timer16_trials(p, trials, seed=seed)
        same = (loop.time == model.time) & (loop.finished_at == model.finished_at)
        assert same[~band].all(), (s, rule, robots, np.flatnonzero(~same & ~band))
        band_trials += int(band.sum())
        differ_in_band += int((~same & band).sum())
    total = trials * len(points)
    print(f"\ntrials: {total}; with a decision in the band {band_trials}, of which {differ_in_band} differ; "
          f"all others identical")
    return total, band_trials


@pytest.mark.slow
def test_trials_in_the_loop_are_the_models_on_16_bit_numbers():
    points = POINTS + [("s1", "rvb-adaptive", 8), ("s3", "rvb-failures", 8), ("s1", "exploring-wait", 8)]
    total, band = _identity(points, 6, seed=7)
    assert band < total  # the comparison is not empty


@pytest.mark.slow
def test_trials_in_the_loop_are_the_models_on_16_bit_numbers_many():
    points = POINTS + [(s, rule, 12) for s in ("s1", "s3") for rule in fw.ADAPTIVE]
    total, band = _identity(points, 30, seed=8)
    assert band < 0.2 * total


def test_the_loop_refuses_units_that_are_not_whole_heights():
    p = wb.Params(state_units=(1.0, 1.5, 4.0), rule="rvb", robots=3)
    with pytest.raises(fw.FirmwareError, match="state_units"):
        hil.run_trials(p, 2)


# -- the command ------------------------------------------------------------------------


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("rule,sets", [("rvb", ["alpha=1.3", "ke_base=120"]),
                                       ("rvb", ["alpha=180"]),  # Rv**alpha overflows in some scans: Ke is 0
                                       ("rvb-wait", ["wait_gamma=255"]),  # and the stand-out's power: the longest wait
                                       pytest.param("rvb-adaptive", [], marks=pytest.mark.slow)])
def test_firmware_writes_a_harness_that_passes_on_the_host(tmp_path, capsys, rule, sets):
    out = tmp_path / "fw"
    args = ["firmware", "--rule", rule, "--out", str(out)] + [x for s in sets for x in ("--set", s)]
    code, text, err = run(args, capsys)
    assert code == 0 and err == ""
    names = {p.name for p in out.iterdir()}
    assert names == {*fw.LIBRARY, fw.CONFIG, fw.HARNESS, fw.SKETCH_FOLDER, MARK_FILE}
    assert {p.name for p in (out / fw.SKETCH_FOLDER).iterdir()} == {*fw.LIBRARY, fw.CONFIG, fw.SKETCH}
    config = (out / fw.CONFIG).read_text()
    if "alpha=1.3" in sets:
        assert f"#define WB_ALPHA_Q16 {round(1.3 * 65536)}ul" in config and "heading is within" in text
    build = subprocess.run([fw.host_compiler(), *fw.STRICT, "-O2", "weaverbots.c", fw.HARNESS, "-o", "t"],
                           cwd=out, capture_output=True, text=True)
    assert build.returncode == 0 and build.stderr == ""
    done = subprocess.run(["./t"], cwd=out, capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip().endswith("64 of 64 decisions as the model")
    assert run(args, capsys)[0] == 0  # its own folder: written again


@pytest.mark.parametrize("args,field", [
    (["--rule", "nope"], "rule: 'nope'"),
    (["--rule", "test-always0"], "has no C form"),
    (["--set", "alpha=300"], "alpha: 300.0"),
    (["--rule", "rvb-selftune", "--set", "tune_step=0.1"], "tune_step: 0.1"),
    (["--set", "w_time=70000"], "w_time: 70000"),
    (["--set", "n0=4"], "n0: 4"),
    (["--sectors", "255"], "sectors: 255"),
    # the value typed, and the limit in its terms (it named w_time * wait_base, 150000.0)
    (["--rule", "rvb-wait", "--set", "wait_base=1000"], "wait_base: 1000.0 is not allowed; allowed in the C "
                                                         "controller: w_time * wait_base below 65536"),
])
def test_firmware_bad_input_is_one_error_line_and_writes_nothing(tmp_path, capsys, args, field):
    out = tmp_path / "fw"
    code, text, err = run(["firmware", "--out", str(out), *args], capsys)
    assert code == 2 and text == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and field in err
    assert not out.exists()


@pytest.mark.parametrize("args,field", [
    ([], "firmware: nothing to do; allowed: --out DIR"),
    # a value given is named first, with or without an output (it said "nothing to do")
    (["--sectors", "0"], "sectors: 0 is not allowed"),
    (["--set", "alpha=-1"], "alpha: -1.0 is not allowed"),
])
def test_firmware_without_an_output_says_what_is_wrong_first(capsys, args, field):
    code, text, err = run(["firmware", *args], capsys)
    assert code == 2 and text == "" and err.count("\n") == 1 and err.startswith("error: " + field), err


def test_firmware_refuses_a_foreign_folder(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    code, _, err = run(["firmware", "--out", str(tmp_path)], capsys)
    assert code == 2 and err.startswith("error: out:") and err.count("\n") == 1
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_firmware_sizes(capsys):
    code, out, err = run(["firmware", "--sizes"], capsys)
    assert code == 0
    host = next(line for line in out.splitlines() if line.startswith("host"))
    assert ".text" in host and "RAM per robot 12 B" in " ".join(out.split())
    if shutil.which("arm-none-eabi-gcc"):
        assert "Cortex-M0+" in out
    else:
        assert "not measured: Cortex-M0+" in " ".join(out.split())
