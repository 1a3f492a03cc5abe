"""Randomness: one root seed, one independent counter-based stream per trial.

Why not a ``numpy.random.Generator`` per trial? Building one costs microseconds,
more than a whole trial takes in the compiled engine, and a stream must be
addressable by ``(point, trial)`` alone so that results never depend on how
trials are split into chunks or workers. So each trial owns a SplitMix64
stream (Steele, Lea & Flood 2014; the generator NumPy and Java use to seed
others), keyed by a 64-bit hash of the point's seed and the trial's index:

* ``point_seed(seed, params)``: 64 bits from BLAKE2b of the root seed and the
  canonical text of the parameters. A point's numbers depend only on its own
  parameters and the root seed, never on what else is in a sweep.
* ``trial_key(point_seed, trial)``: the stream's starting state.
* each draw: ``state += 0x9E3779B97F4A7C15`` (mod 2**64), output ``mix64(state)``.

Derived draws, identical in every engine:

* ``random()``: ``(next_u64() >> 11) * 2**-53``, uniform on [0, 1).
* ``below(k)``: ``floor(random() * k)``, uniform on {0, ..., k-1}; no draw is
  made when ``k == 1`` (a choice among one is no choice).

The order in which a trial consumes its stream is written down in
:mod:`weaverbots.engines.reference`; the compiled engine follows it exactly.
"""

from __future__ import annotations

import hashlib

MASK64 = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15
MIX1 = 0xBF58476D1CE4E5B9
MIX2 = 0x94D049BB133111EB
#: Separates trial indices from point seeds in :func:`trial_key`.
TRIAL_SALT = 0xD1B54A32D192ED03
TWO_M53 = 1.0 / 9007199254740992.0  # 2**-53


def mix64(z: int) -> int:
    """The SplitMix64 finaliser: a bijection of 64-bit integers that mixes well."""
    z &= MASK64
    z = ((z ^ (z >> 30)) * MIX1) & MASK64
    z = ((z ^ (z >> 27)) * MIX2) & MASK64
    return z ^ (z >> 31)


def point_seed(seed: int, identity: str) -> int:
    """64-bit seed material of a point from the root seed and the point's identity.

    ``identity`` is the canonical JSON of the point's parameters
    (:meth:`weaverbots.params.Params.canonical_json`).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        from .errors import ParameterError

        raise ParameterError("seed", seed, "allowed: an integer >= 0")
    h = hashlib.blake2b(digest_size=8, person=b"weaverbots-pt")
    h.update(str(seed).encode())
    h.update(b"\x00")
    h.update(identity.encode())
    return int.from_bytes(h.digest(), "little")


def trial_key(pseed: int, trial: int) -> int:
    """Starting state of trial ``trial``'s stream within a point."""
    return mix64(pseed ^ mix64((trial * TRIAL_SALT + GOLDEN) & MASK64))


class TrialRandom:
    """The random stream of one trial (pure Python; the reference engine's).

    Parameters
    ----------
    key : int
        The starting state, from :func:`trial_key`.
    """

    __slots__ = ("state", "draws")

    def __init__(self, key: int):
        self.state = key & MASK64
        #: how many 64-bit draws have been made; handy when comparing engines
        self.draws = 0

    def next_u64(self) -> int:
        """The next 64-bit output of the stream."""
        self.state = (self.state + GOLDEN) & MASK64
        self.draws += 1
        return mix64(self.state)

    def random(self) -> float:
        """A float uniform on [0, 1), from the top 53 bits of one draw."""
        return (self.next_u64() >> 11) * TWO_M53

    def below(self, k: int) -> int:
        """An integer uniform on ``{0, ..., k-1}``; draws nothing when ``k == 1``."""
        if k <= 1:
            return 0
        j = int(self.random() * k)
        return j if j < k else k - 1

    def choice(self, candidates) -> int:
        """One element of a non-empty sequence, uniformly (via :meth:`below`)."""
        return candidates[self.below(len(candidates))]
