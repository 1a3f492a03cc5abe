"""The compiled imperfections (engines/_imperfect.py) against their Python twins, draw for draw."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

import weaverbots as wb
from weaverbots.engines import _compile
from weaverbots.engines import _imperfect as imp
from weaverbots.engines.reference import lifetimes
from weaverbots.engines.sensing import offsets_from, perceive
from weaverbots.model import _fisher_yates
from weaverbots.rng import MASK64, RobotRandom, TrialRandom
from weaverbots.rules import registry
from weaverbots.rules.adaptive import ADAPTIVE, LAST_KE, STANDOUT
from weaverbots.rules.builtin import nearest_object

S1 = wb.load_scenario("s1")
CODES = {"random": 0, "local": 1, "exploring": 2, "rvb": 3}


def _snapshots(rng, count, n=15):
    """Snapshots U N with ties, a single lift, nothing lifted and values a step apart."""
    out = []
    for _ in range(count):
        units = rng.choice([1.0, 2.0, 4.0, 8.0, 0.5], size=n)
        occ = rng.integers(0, 4, size=n) * (rng.random(n) < rng.choice([0.0, 0.1, 0.4, 1.0]))
        out.append((units, occ.astype(np.int64)))
    return out


def _lifted(values):
    """The one-word set (engines/_sets.py) of the objects with a value > 0."""
    return np.uint64(sum(1 << i for i in np.flatnonzero(np.asarray(values) > 0)))


def _one_word():
    """The sensor's pieces over one-word sets, as the loops inline them (``wide`` a constant).

    They inline the engine's pieces, so they are cached under the engine's source digest,
    a constant of each closure (as tests/test_kernels.py's ``_decision``): a change of any
    piece recompiles them.
    """
    WIDE = False
    digest = _compile.digest()

    @njit(cache=True)
    def perceive(values, units, occ, lifted, s, arr, heading):
        assert digest >= 0
        return imp.perceive(values, units, occ, lifted, WIDE, s, arr, heading)

    @njit(cache=True)
    def look(values, lifted, alpha, ke_base):
        assert digest >= 0
        return imp.look(values, lifted, WIDE, alpha, ke_base)

    @njit(cache=True)
    def paper_rule(code, values, seen, lifted, rvb_on_equal, s, bits, bias, sigma):
        assert digest >= 0
        return imp.paper_rule(code, values, seen, lifted, WIDE, rvb_on_equal, s, bits, bias, sigma)

    @njit(cache=True)
    def adaptive_rule(values, seen, lifted, memory, r, rvb, scale, rvb_on_equal, s, bits, bias, sigma):
        assert digest >= 0
        return imp.adaptive_rule(values, seen, lifted, WIDE, memory, r, rvb, scale, rvb_on_equal, s, bits, bias,
                                 sigma)

    return perceive, look, paper_rule, adaptive_rule


_perceive, _look, _paper_rule, _adaptive_rule = _one_word()


def _perceived(rng, units, occ):
    """``U N`` as a sensor with a threshold may perceive it: now and then a lifted object reads 0 (the rules
    then count it among the zeros, though it is in the set of lifted objects they are given)."""
    v = units * occ
    if rng.random() < 0.5:
        v = np.where(rng.random(v.size) < 0.3, 0.0, v)
    return v


def test_the_draws_are_the_streams():
    for key in (0, 1, 2**63 + 5, MASK64):
        py, s = TrialRandom(key), np.uint64(key)
        for bits, bias in ((0, 0.0), (16, 0.0), (1, 0.0), (8, 2.5), (0, 0.7)):
            t = RobotRandom(py, bits, bias)
            s, u = imp.timer(s, bits, bias)
            assert u == t.random()
            s, j = imp.timer_pick(np.uint64(s), 7, bits, bias)
            assert j == t.below(7)
            s = np.uint64(s)
        s, z = imp.normal(s)
        assert z == py.normal()
        s, u = imp.uniform(np.uint64(s))
        assert u == py.random() and int(s) == py.state


def test_in_range_is_the_sensors_for_offsets_either_side():
    """The compare-based ``offset % n`` (on ``(-n, n)``) and its modulo beyond: the Python sensor's
    answer for offsets of whole and fractional spacings, edges included (``offset + n`` mutated into
    ``offset - n`` fails it: offset -7 of 15 objects is then seen at a range of 15 degrees)."""
    from weaverbots.engines.sensing import in_range

    rng = np.random.default_rng(5)
    for n in (1, 7, 15, 100):
        offsets = np.concatenate([np.arange(-3 * n, 3 * n + 1, 0.5), rng.uniform(-2 * n, 2 * n, 400),
                                  [n - 1e-12, -n + 1e-12, -1e-300, 0.0, -0.0]])
        for srange in (15.0, 60.0, 90.0, 179.0):
            for off in offsets:
                assert imp.in_range(float(off), n, srange) == in_range(float(off), n, srange), (n, off, srange)


def test_the_nearest_object_is_pythons_for_turns_of_any_size():
    """The compare-based wrap (within a turn either way) and its modulo beyond it: Python's result
    for headings from -4 to +4 turns around every object of 1, 7 and 15 (a mutation of either
    branch, e.g. ``g - n`` into ``g + n``, fails it)."""
    for n in (1, 7, 15):
        for b in range(n):
            for theta in np.concatenate([np.linspace(-1440.0, 1440.0, 2881), [-180.0, 180.0, 179.99, -359.9]]):
                assert imp.nearest_object(b, float(theta), n) == nearest_object(b, float(theta), n), (n, b, theta)


@pytest.mark.parametrize("sets", [dict(sense_noise=0.4), dict(sense_step=2.0), dict(sense_threshold=3.5),
                                  dict(sense_range=60.0), dict(sense_noise=1.0, sense_step=1.0,
                                                               sense_threshold=2.0, sense_range=100.0)])
def test_the_compiled_sensor_is_perceive(sets):
    p = S1.params(rule="rvb", robots=12, **sets)
    arr = imp.imperfections_of(p)
    rng = np.random.default_rng(0)
    out = np.empty(15)
    for k, (units, occ) in enumerate(_snapshots(rng, 300)):
        heading = float(rng.integers(0, 15)) if k % 2 else rng.random() * 15
        py = TrialRandom(k)
        want = perceive(units * occ, py, p, offsets_from(heading, 15))
        s = _perceive(out, units, occ, _lifted(occ), np.uint64(k), arr, heading)
        assert np.array_equal(out, want) and int(s) == py.state


@pytest.mark.parametrize("rule", list(CODES))
@pytest.mark.parametrize("bits,bias,sigma", [(0, 0.0, 0.0), (0, 0.0, 25.0), (3, 0.0, 0.0), (16, 1.5, 7.0)])
def test_the_paper_rules_on_perceived_values_draw_as_their_twins(rule, bits, bias, sigma):
    p = S1.params(rule=rule, robots=12, rng_bits=bits, rng_bias=bias, heading_noise=sigma, rvb_on_equal=True,
                  alpha=1.3, ke_base=150.0)
    choose = registry.get(rule).choose
    rng = np.random.default_rng(1)
    for k, (units, occ) in enumerate(_snapshots(rng, 400)):
        v = _perceived(rng, units, occ)
        src = RobotRandom(TrialRandom(k), bits, bias, sigma)
        g = choose(v, src, p)
        if not src.aimed and sigma:
            g = nearest_object(int(g), src.heading_error(), 15)
        lifted = _lifted(occ)
        s, h, aimed = _paper_rule(CODES[rule], v, _look(v, lifted, p.alpha, p.ke_base), lifted, True, np.uint64(k),
                                  bits, bias, sigma)
        s, h = imp.body_turn(h, aimed, 15, np.uint64(s), sigma)
        assert (h, int(s)) == (g, src.stream.state), (rule, k)


@pytest.mark.parametrize("name", list(ADAPTIVE))
def test_the_adaptive_rules_on_perceived_values_draw_as_their_twins(name):
    rule = ADAPTIVE[name][0]
    p = S1.params(rule=name, robots=12, rng_bits=5, heading_noise=12.0)
    rng = np.random.default_rng(2)
    mem_py, mem_c = np.zeros((1, rule.size)), np.zeros((2, rule.size))
    for k, (units, occ) in enumerate(_snapshots(rng, 300)):
        v = _perceived(rng, units, occ)
        mem_py[0] = mem_c[1] = rng.random(rule.size) * 3
        src = RobotRandom(TrialRandom(k), 5, 0.0, 12.0)
        scale = rule.scale(mem_py[0], p)
        g = rule.choose(v, src, p, mem_py[0], 0)
        if not src.aimed:
            g = nearest_object(int(g), src.heading_error(), 15)
        lifted = _lifted(occ)
        s, h, aimed = _adaptive_rule(v, _look(v, lifted, p.alpha, p.ke_base), lifted, mem_c, 1, rule.rvb, scale, False,
                                     np.uint64(k), 5, 0.0, 12.0)
        s, h = imp.body_turn(h, aimed, 15, np.uint64(s), 12.0)
        assert (h, int(s)) == (g, src.stream.state)
        assert mem_c[1, STANDOUT] == mem_py[0, STANDOUT] and mem_c[1, LAST_KE] == mem_py[0, LAST_KE]


def test_lifetimes_and_the_reshuffle_are_the_references():
    p = S1.params(rule="rvb", robots=40, fail_rate=0.02, release_interval=3, time_limit=300)
    py = TrialRandom(9)
    want = lifetimes(p, py)
    s = np.uint64(9)
    for r in range(40):
        s, step = imp.lifetime(np.uint64(s), r * 3, math.log1p(-0.02), 301)
        assert step == want[r]
    assert int(s) == py.state
    units = np.array(S1.params(rule="rvb", robots=3).state_units)
    for key in range(20):
        got = units.copy()
        s = imp.reshuffle(got, np.uint64(key))
        py = TrialRandom(key)
        assert got.tolist() == _fisher_yates(units.tolist(), py) and int(s) == py.state
