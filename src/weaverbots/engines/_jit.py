"""How the trial loops' pieces are compiled, and the interfaces they call (:mod:`._compile` says why).

* :data:`inline`: a piece inlined into each loop at Numba's IR level, before
  typing, so that a branch on the loop's rule code, or on whether the rule
  has memory, is dropped where the loop's constants rule it out, before
  the pieces it alone calls are copied in (:mod:`._inlining`). Most pieces
  are these.
* :data:`leaf`: a small function of scalars at the bottom of the call tree
  (the random stream, eqs. 3-5, the heading), compiled once per process and
  left to LLVM to inline: inlining it at the IR level into every caller
  costs compile time and gains nothing.

The loops themselves are compiled without reference counting (``_nrt=False``,
an option of the pinned Numba; :mod:`._compile`): they allocate nothing, and
with it every inlined piece would count references to its array arguments
with atomic operations, which made the loop twice as slow.
"""

from __future__ import annotations

from numba import config as _numba_config
from numba import njit, types
from numba.cpython.unsafe.numbers import trailing_zeros  # cttz; Numba is pinned

from ._inlining import PrunedInlining

inline = njit(inline="always", error_model="numpy", pipeline_class=PrunedInlining)
leaf = njit(nogil=True, error_model="numpy")

#: Signature of a user's rule kernel (:mod:`weaverbots.rules.compiled`).
KERNEL_SIGNATURE = types.int64(
    types.float64[::1], types.uint64[::1], types.float64, types.float64, types.boolean
)
#: Signature of a user's memory kernel (:mod:`weaverbots.rules.memory`).
MEMORY_KERNEL_SIGNATURE = types.int64(
    types.int64, types.int64, types.float64[::1], types.float64[::1], types.int64,
    types.uint64[::1], types.float64[::1],
)

if _numba_config.DISABLE_JIT:  # kernels run as Python (coverage): a Python twin of cttz
    def trailing_zeros(m):  # noqa: F811
        m = int(m)
        return (m & -m).bit_length() - 1

