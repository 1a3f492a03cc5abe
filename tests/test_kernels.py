"""The pieces the fast engine's trial loops run, each against the Python it ports, on hand-built cases.

Both loops (``engines/_events.py`` and ``engines/_general.py``) decide through
``_steps.snapshot`` and ``_steps.decide``, so those are what is checked here:
every rule must pick the object :mod:`weaverbots.rules.builtin` picks *and*
leave the stream where it leaves it (the same draws), on snapshots built to
hit each branch of MODEL.md section 5: nothing lifted, one object lifted,
equal lifted values, distinct values, ties at the maximum, every object
lifted, the inexact ``0.1 * 3 != 0.3``, and more than 64 objects. Each runs
with the sets of objects in both forms (one word, and words, ``_sets.py``).
The bookkeeping pieces are checked against a direct computation.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import cfunc, njit
from numba import config as numba_config

import weaverbots as wb
from weaverbots.engines import _compile, _rules, _sets, _steps
from weaverbots.engines.fast import below
from weaverbots.model import lay_out
from weaverbots.rng import TrialRandom
from weaverbots.rules import builtin

#: (units, occupancy) pairs: V = U * N is the snapshot a robot scans.
SNAPSHOTS = {
    "nothing lifted": ([1, 1, 2, 1, 1], [0, 0, 0, 0, 0]),
    "one lifted": ([1, 1, 2, 1, 1], [0, 0, 1, 0, 0]),
    "equal lifted": ([1, 2, 1, 1, 2, 1, 1, 1], [0, 1, 0, 0, 1, 0, 0, 0]),
    "distinct": ([1, 2, 4, 1, 8, 1, 1, 1], [0, 1, 0, 0, 1, 0, 0, 0]),
    "ties at the max": ([4, 1, 8, 2, 8, 1, 4], [2, 0, 1, 3, 1, 0, 2]),
    "all lifted, equal": ([3, 3, 3, 3], [1, 1, 1, 1]),
    "all lifted, distinct": ([1, 2, 3, 4, 5, 6], [1, 1, 1, 1, 1, 1]),
    "inexact product": ([0.1, 0.3, 1, 1, 1], [3, 1, 0, 0, 0]),
    "one object": ([5], [2]),
    # ties and lifted objects on both sides of word boundaries
    "130 objects": ([float(1 + i % 5) for i in range(130)],
                    [int(i in (3, 63, 64, 65, 127, 128, 129)) for i in range(130)]),
}

RULES = {
    "random": (_rules.RULE_RANDOM, builtin.choose_random),
    "local": (_rules.RULE_LOCAL, builtin.choose_local),
    "exploring": (_rules.RULE_EXPLORING, builtin.choose_exploring),
    "rvb": (_rules.RULE_RVB, builtin.choose_rvb),
}

VARIANTS = [
    {}, {"rvb_on_equal": True}, {"alpha": 0.5}, {"alpha": 2.0, "ke_base": 20.0},
    {"alpha": 0.0, "ke_base": 1e-3},
]


def _decision(WIDE):
    """One decision as both loops make it: the snapshot's summary, then ``decide``.

    It inlines the engine's pieces, so it is cached under the engine's source
    digest, a constant of the closure (engines/_compile.py): a change of any
    piece recompiles it.
    """
    digest = _compile.digest()

    @njit(cache=True)
    def run(code, units, occ, key, alpha, ke_base, rvb_on_equal, kernel, mkernel, out, fixed):
        if digest < 0:
            return -1
        objects = _steps.object_arrays(units)
        own_occ, words, snap, values, wrap, rng = objects[1], objects[2], objects[3], objects[4], objects[5], objects[6]
        lifted = _sets.empty(words[1], WIDE)
        n_lifted = 0
        for i in range(units.size):
            own_occ[i] = occ[i]
            if occ[i] > 0:
                lifted = _sets.add(lifted, i, WIDE)
                n_lifted += 1
        summary, ties = _steps.snapshot(code, units, own_occ, lifted, n_lifted, _sets.empty(words[3], WIDE),
                                        snap, np.zeros(0), alpha, ke_base, rvb_on_equal, WIDE)
        geo = (wrap, _rules.heading_margin(units.size))
        s, g = _steps.decide(code, 0, 0, key, summary, lifted, ties, geo, units, own_occ, snap, values,
                             np.zeros((1, 1)), rng, kernel, mkernel, np.zeros(0), alpha, ke_base,
                             rvb_on_equal, WIDE)
        out[0] = s
        fixed[0] = _rules.fixed_choice(code, summary, ties, WIDE)
        return g

    return run


_DECISIONS = {wide: _decision(wide) for wide in (False, True)}


def _decide(code, units, occ, state, params, wide, kernel=None):
    units = np.asarray(units, dtype=np.float64)
    occ = np.asarray(occ, dtype=np.int64)
    k, mk = _compile.placeholders()
    out = np.zeros(1, dtype=np.uint64)
    fixed = np.zeros(1, dtype=np.int64)
    g = _DECISIONS[wide](code, units, occ, np.uint64(state), float(params.alpha), float(params.ke_base),
                         bool(params.rvb_on_equal), kernel or k, mk, out, fixed)
    return int(g), int(out[0]), int(fixed[0])


@pytest.mark.parametrize("wide", [False, True], ids=["one word", "words"])
@pytest.mark.parametrize("rule", list(RULES))
def test_rule_kernels_pick_and_draw_as_builtin(rule, wide):
    code, choose = RULES[rule]
    fixed_seen = set()
    for snapshot, (units, occ) in SNAPSHOTS.items():
        if len(units) > 64 and not wide:
            continue
        values = np.asarray(units, dtype=float) * np.asarray(occ)
        values.setflags(write=False)
        seen = set()
        for changes in VARIANTS:
            params = wb.Params(state_units=units, rule=rule, robots=3, **changes)
            for key in range(40):
                rng = TrialRandom(key * 0x9E3779B97F4A7C15 + 12345)
                start = rng.state
                want = choose(values, rng, params)
                got, state, fixed = _decide(code, units, occ, start, params, wide)
                assert got == want, (rule, snapshot, changes, key)
                assert state == rng.state, ("the same draws", rule, snapshot, changes, key)
                seen.add(got)
                if fixed >= 0:  # the loops set this object without deciding: it must be the choice, drawless
                    assert (fixed, rng.state) == (want, start), ("fixed choice", rule, snapshot, changes, key)
                    fixed_seen.add(snapshot)
        # the case is not degenerate: a random choice shows several answers
        if rule == "random" and len(units) > 1:
            assert len(seen) > 1
    # local and exploring have a drawless choice on some snapshots; random and rvb on none
    assert bool(fixed_seen) == (rule in ("local", "exploring")), (rule, fixed_seen)


@njit
def _largest_else_random(values, state, alpha, ke_base, rvb_on_equal):
    """A user kernel: the first largest value if positive, else a random object."""
    best = 0
    for i in range(values.size):
        if values[i] > values[best]:
            best = i
    if values[best] > 0.0:
        return best
    return below(state, values.size)


def test_a_user_kernel_decides_on_the_snapshot():
    # a C callback, as the fast engine's placeholder is: the harness is compiled once for both
    kernel = (_largest_else_random if numba_config.DISABLE_JIT
              else cfunc(_compile.KERNEL_SIGNATURE)(_largest_else_random.py_func))
    params = wb.Params(state_units=[1, 2], rule="random", robots=3)
    for name, (units, occ) in SNAPSHOTS.items():
        values = np.asarray(units, dtype=float) * np.asarray(occ)
        for key in range(10):
            twin = np.array([key], dtype=np.uint64)
            want = _largest_else_random(values, twin, 1.0, 180.0, False)
            assert _decide(_rules.RULE_USER, units, occ, key, params, True, kernel)[:2] == (want, int(twin[0])), name


def _summary():
    digest = _compile.digest()  # cached under the engine's digest, as _decision

    @njit(cache=True)
    def summary(units, occ, words):
        lifted = _sets.empty(words, True)
        n = 0
        for i in range(units.size):
            if occ[i] > 0 and digest >= 0:
                lifted = _sets.add(lifted, i, True)
                n += 1
        s, ties = _rules.summarise(units, occ, lifted, n, np.zeros(1, np.uint64), True, True, 0.5, 180.0, False)
        return s, ties[0]

    return summary


def test_summary_of_a_snapshot():
    units, occ = SNAPSHOTS["ties at the max"]  # V = 8, 0, 8, 6, 8, 0, 8
    params = wb.Params(state_units=units, rule="rvb", robots=3, alpha=0.5)
    s, ties = _summary()(np.asarray(units, float), np.asarray(occ, np.int64), np.zeros(1, np.uint64))
    n_lifted, n_ties, vmax, vmin, ke = s[:5]
    assert (n_lifted, n_ties, vmax, vmin) == (5, 4, 8.0, 6.0)
    assert [i for i in range(7) if ties >> i & 1] == [0, 2, 4, 6]
    assert ke == builtin.exploration_coefficient(8.0 / 6.0, params.alpha, params.ke_base)


def _set_ops(WIDE):
    digest = _compile.digest()  # cached under the engine's digest, as _decision

    @njit(cache=True)
    def run(ops, words):
        if digest < 0:
            ops = ops[:0]
        s = _sets.empty(words, WIDE)
        for k in range(ops.size):
            i = ops[k]
            s = _sets.remove(s, i, WIDE) if _sets.has(s, i, WIDE) else _sets.add(s, i, WIDE)
        members = np.empty(words.size * 64, np.int64)
        count = 0
        for w in range(_sets.n_words(s, WIDE)):
            x = _sets.word(s, w, WIDE)
            while x != _sets.ZERO:
                members[count] = (w << 6) + _sets.lowest(x)
                count += 1
                x &= x - _sets.ONE
        nths = np.empty(count, np.int64)
        for j in range(count):
            nths[j] = _sets.nth(s, j, WIDE)
        return members[:count], nths

    return run


@pytest.mark.parametrize("wide, n", [(False, 64), (True, 200)])
def test_sets_of_objects_hold_what_was_put_in(wide, n):
    ops = np.random.default_rng(4).integers(0, n, 600).astype(np.int64)
    truth = set()
    for i in ops.tolist():
        truth ^= {i}
    members, nths = _set_ops(wide)(ops, np.zeros((n + 63) // 64, np.uint64))
    assert members.tolist() == nths.tolist() == sorted(truth) and 10 < len(truth) < n


def test_lay_out_is_the_models_layout():
    p = wb.Params(state_units=list(range(1, 12)), rule="random", robots=2, layout="shuffled")
    base = np.asarray(p.state_units, dtype=np.float64)
    units = np.empty_like(base)
    for key in range(100):
        state = _steps.lay_out(units, base, np.uint64(key))
        rng = TrialRandom(key)
        assert units.tolist() == lay_out(p, rng).tolist() and int(state) == rng.state


def _completion():
    digest = _compile.digest()  # cached under the engine's digest, as _decision

    @njit(cache=True)
    def completed(joined, best, occ, n0):
        j = _sets.empty(np.zeros(1, np.uint64), False)
        b = _sets.empty(np.zeros(1, np.uint64), False)
        for i in joined:
            j = _sets.add(j, i, False)
        for i in best:
            b = _sets.add(b, i, False)
        return _steps.completed_at(j, b, occ, n0, False) if digest >= 0 else -2

    return completed


def test_completion_is_at_the_lowest_best_object_joined_now():
    completed = _completion()
    occ = np.array([3, 2, 3, 3], dtype=np.int64)  # objects 1 and 2 are best
    best = np.array([1, 2])
    assert completed(np.array([3, 0, 2]), best, occ, 3) == 2  # 0 and 3 are not best
    assert completed(np.array([3, 0, 2]), best, occ, 2) == 2  # 1 was not joined now
    assert completed(np.array([2, 1]), best, occ, 2) == 1  # the lowest
    assert completed(np.array([3, 0, 2]), best, occ, 4) == -1
