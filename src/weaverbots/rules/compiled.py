"""Compiled rules: a rule written once as a Numba kernel, run by both engines.

This module is the authoring API and imports no Numba: registering a rule and
running its Python twin on the reference engine need only the kernel object
the user hands in. How to write a kernel is in ``docs/rules.md``; in short, a
kernel is an ``@njit`` function::

    kernel(values, state, alpha, ke_base, rvb_on_equal) -> int

* ``values``: ``float64[::1]``, the snapshot ``V_i = U_i * N_i`` (eq. 2), one
  per object, object ``i`` at ``360 * i / N`` degrees. Read it, do not write it.
* ``state``: ``uint64[::1]`` of length 1, the trial's random stream. Draw only
  through ``next_double`` (uniform on [0, 1)), ``below`` (uniform on
  ``{0..k-1}``, no draw when ``k == 1``) and ``next_u64``, the compiled twins of
  :class:`~weaverbots.rng.TrialRandom`, importable from
  :mod:`weaverbots.engines.fast`.
* ``alpha``, ``ke_base``, ``rvb_on_equal``: the point's parameters.
* return the index of the chosen object, in ``0 .. N-1``.

:func:`kernel_rule` is the one way to register it: the fast engine calls the
kernel, the reference engine calls :class:`kernel_choose` (the same kernel on
the same stream), so both make the same draws.
"""

from __future__ import annotations

import numpy as np

from ..rng import draws_between
from . import Rule, registry

__all__ = ["kernel_rule", "kernel_choose"]


class kernel_choose:
    """The Python twin of a rule kernel: ``choose(values, rng, params)``.

    Runs ``kernel`` on the reference engine's :class:`~weaverbots.rng.TrialRandom`
    by handing it the stream's state as a ``uint64[1]`` array and taking back
    the advanced state (and the number of draws it made), so both engines make
    the same draws.

    Parameters
    ----------
    kernel : numba dispatcher
        ``kernel(values, state, alpha, ke_base, rvb_on_equal) -> int``.
    """

    def __init__(self, kernel):
        self.kernel = kernel
        self.__doc__ = getattr(kernel, "__doc__", None)

    def __call__(self, values, rng, params) -> int:
        state = np.array([rng.state], dtype=np.uint64)
        target = self.kernel(np.array(values, dtype=np.float64), state,
                             float(params.alpha), float(params.ke_base),
                             bool(params.rvb_on_equal))
        new = int(state[0])
        rng.draws += draws_between(rng.state, new)
        rng.state = new
        # as the fast engine, which compiles the kernel to return int64
        return int(target)


def kernel_rule(name: str, kernel, *, description: str = "", replace: bool = False) -> Rule:
    """Register a compiled rule under ``name`` for both engines.

    Parameters
    ----------
    name : str
        The rule's name.
    kernel : numba dispatcher
        ``kernel(values, state, alpha, ke_base, rvb_on_equal) -> int``, see the
        module docstring.
    description : str
        One line for listings (default: the kernel's docstring's first line).
    replace : bool
        Allow replacing a user rule of the same name.

    Returns
    -------
    Rule
    """
    if not description:
        description = (getattr(kernel, "__doc__", None) or "").strip().split("\n")[0]
    return registry.register(name, kernel_choose(kernel), kernel=kernel,
                             description=description, replace=replace)
