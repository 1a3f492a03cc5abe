"""The loops' inlining (engines/_inlining.py): a branch that the loop's constants rule out is never compiled."""

from __future__ import annotations

import pytest
from numba import njit
from numba.core.errors import TypingError

from weaverbots.engines._inlining import PrunedInlining
from weaverbots.engines._jit import inline


@inline
def _constants():
    return False, 7, True


@inline
def _not_compilable():
    return this_name_is_defined_nowhere  # noqa: F821  (compiling this piece fails)


@inline
def _pair(x):
    return x > 0, x


def _compile(f):
    return njit(pipeline_class=PrunedInlining)(f)


def test_a_piece_in_a_branch_on_a_literal_is_never_compiled():
    def f(x):
        off = False
        if off:
            return _not_compilable()
        return x

    assert _compile(f)(3) == 3


def test_a_name_unpacked_from_a_pieces_constants_prunes_as_a_literal():
    # The ideal loops take their imperfections so (_imperfect.perfect). Without the fold
    # of _inlining._fold_unpacked_constants, the pruned branch is inlined and fails to compile.
    def f(x):
        off, seven, on = _constants()
        if off:
            return _not_compilable()
        if not on:
            return _not_compilable()
        return x + seven

    assert _compile(f)(3) == 10


def test_the_items_of_a_slice_of_the_constants_fold_too():
    def f(x):
        seven, on = _constants()[1:]
        if on:
            return x + seven
        return _not_compilable()

    assert _compile(f)(1) == 8


def test_an_item_that_is_not_a_constant_keeps_its_branch():
    def f(x):
        positive, value = _pair(x)
        if positive:
            return value
        return -value

    g = _compile(f)
    assert (g(4), g(-4)) == (4, 4)


def test_the_fold_is_what_prunes_the_unpacked_branch(monkeypatch):
    from weaverbots.engines import _inlining

    monkeypatch.setattr(_inlining, "_fold_unpacked_constants", lambda func_ir: None)

    def f(x):
        off, seven, on = _constants()
        if off:
            return _not_compilable()
        return x + seven

    with pytest.raises((TypingError, NameError)):
        _compile(f)(3)
