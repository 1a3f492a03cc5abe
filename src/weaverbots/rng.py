"""Randomness: one root seed, one independent counter-based stream per trial.

Why not a ``numpy.random.Generator`` per trial? Building one costs microseconds,
more than a whole trial takes in the compiled engine, and a stream must be
addressable by ``(point, trial)`` alone so that results never depend on how
trials are split into chunks or workers. So each trial owns a SplitMix64
stream (Steele, Lea & Flood 2014; the generator NumPy and Java use to seed
others), keyed by a 64-bit hash of the point's seed and the trial's index:

* ``point_seed(identity, seed)``: 64 bits from BLAKE2b of the canonical text
  of the parameters and the root seed (``point_seed_of(params, seed)`` for a
  :class:`~weaverbots.params.Params`; both take the point first, then the
  root seed, as the engines' ``run_trials(params, ..., seed)`` do). A point's numbers depend only on its
  own parameters and the root seed, never on what else is in a sweep. This is
  the only place the hash is computed: a sweep computes it once per point, for
  its rows, its store and its Dask keys, and hands the same value to the
  engines (``run_trials(..., point_seed=...)``), which check that it belongs
  to the point they run (:func:`resolve_point_seed`) instead of hashing again.
* ``trial_key(point_seed, trial)``: the stream's starting state.
* each draw: ``state += 0x9E3779B97F4A7C15`` (mod 2**64), output ``mix64(state)``.

Derived draws, identical in every engine:

* ``random()``: ``(next_u64() >> 11) * 2**-53``, uniform on [0, 1).
* ``below(k)``: ``floor(random() * k)``, uniform on {0, ..., k-1}; no draw is
  made when ``k == 1`` (a choice among one is no choice).
* ``normal()``: one draw ``x``; ``u1 = ((x >> 32) + 1) 2**-32`` in (0, 1],
  ``u2 = (x & (2**32 - 1)) 2**-32`` in [0, 1); ``z = sqrt(-2 ln u1) cos(2 pi u2)``
  (Box-Muller, one normal per draw), the imperfections' noise.

A robot's own random numbers, for its rule, come from :class:`RobotRandom`:
the same stream seen through a timer of ``rng_bits`` bits skewed by
``rng_bias`` (``docs/imperfections.md``).

The order in which a trial consumes its stream is written down in
:mod:`weaverbots.engines.reference`; the compiled engine follows it exactly.
"""

from __future__ import annotations

import hashlib
import math

from .checks import check_seed
from .errors import ParameterError

MASK64 = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15
MIX1 = 0xBF58476D1CE4E5B9
MIX2 = 0x94D049BB133111EB
#: Separates trial indices from point seeds in :func:`trial_key`.
TRIAL_SALT = 0xD1B54A32D192ED03
TWO_M53 = 1.0 / 9007199254740992.0  # 2**-53
TWO_M32 = 1.0 / 4294967296.0  # 2**-32
MASK32 = (1 << 32) - 1
TWO_PI = 2.0 * math.pi
#: Every draw adds the odd GOLDEN to the state, so GOLDEN has an inverse modulo
#: 2**64 and the number of draws between two states of a stream is exact.
GOLDEN_INV = pow(GOLDEN, -1, 1 << 64)


def mix64(z: int) -> int:
    """The SplitMix64 finaliser: a bijection of 64-bit integers that mixes well.

    Parameters
    ----------
    z : int
        The integer to mix; only its low 64 bits are used.
    """
    z &= MASK64
    z = ((z ^ (z >> 30)) * MIX1) & MASK64
    z = ((z ^ (z >> 27)) * MIX2) & MASK64
    return z ^ (z >> 31)


class PointSeed(int):
    """A point's seed: the 64-bit integer, and the root seed and identity it was made from.

    Only :func:`point_seed` makes one. It is an ``int`` wherever a number is
    wanted (rows, keys, the kernels); the engines also read where it came
    from, so a point seed handed to them for another point or another root
    seed is an error rather than other trials under this point's name.
    """

    def __new__(cls, value: int, root: int, identity: str):
        self = super().__new__(cls, value)
        self.root = root
        self.identity = identity
        #: the Params object last found to be this point's (see resolve_point_seed)
        self.checked = None
        return self

    def __reduce__(self):  # pickled for process pools and Dask workers with what it came from
        return (PointSeed, (int(self), self.root, self.identity))

    def __repr__(self) -> str:
        return f"PointSeed(0x{int(self):016x}, root={self.root})"

    def __str__(self) -> str:  # as text (str, f-strings, JSON by hand) it is just the number
        return int.__repr__(self)


def point_seed(identity: str, seed: int) -> PointSeed:
    """64-bit seed material of a point from its identity and the root seed.

    Parameters
    ----------
    identity : str
        The canonical JSON of the point's parameters
        (:meth:`weaverbots.params.Params.canonical_json`).
    seed : int
        The root seed of the run, checked by :func:`weaverbots.checks.check_seed`
        (an integer from 0 to 2**63 - 1).

    Returns
    -------
    PointSeed
        64 bits of BLAKE2b over both, remembering where they came from.
    """
    seed = check_seed(seed)
    h = hashlib.blake2b(digest_size=8, person=b"weaverbots-pt")
    h.update(str(seed).encode())
    h.update(b"\x00")
    h.update(identity.encode())
    return PointSeed(int.from_bytes(h.digest(), "little"), seed, identity)


def point_seed_of(params, seed: int) -> PointSeed:
    """The seed of the point ``(params, seed)``: :func:`point_seed` of its canonical JSON.

    Parameters
    ----------
    params : Params
        The point's parameters.
    seed : int
        The root seed of the run.
    """
    pseed = point_seed(params.canonical_json(), seed)
    pseed.checked = params  # made from these very parameters: no need to check it against them
    return pseed


def resolve_point_seed(params, seed: int, given: PointSeed | None = None) -> PointSeed:
    """The point seed an engine runs ``(params, seed)`` with.

    Parameters
    ----------
    params : Params
        The point's parameters.
    seed : int
        The root seed of the run.
    given : PointSeed, optional
        What a sweep computed for its rows: used as it is when it was made by
        :func:`point_seed` from this root seed and these parameters; anything
        else is a :class:`~weaverbots.errors.ParameterError`, so trials can
        never run under another point's seed. Without it, it is computed.
    """
    if given is None:
        return point_seed_of(params, seed)
    if isinstance(given, PointSeed) and given.root == seed and given.checked is params:
        # this very (frozen) Params was checked before: a sweep's further chunks of
        # the point skip building its canonical JSON, which costs about as much
        # as the hash it replaces
        return given
    if not (isinstance(given, PointSeed) and given.root == seed and given.identity == params.canonical_json()):
        raise ParameterError("point_seed", given, "allowed: weaverbots.rng.point_seed_of(params, seed) "
                                                  "of the same parameters and root seed, or None")
    given.checked = params
    return given


def draws_between(start: int, end: int) -> int:
    """How many draws take a stream from state ``start`` to state ``end``: ``(end - start) / GOLDEN``.

    Parameters
    ----------
    start : int
        A stream's state before (a trial's key, say).
    end : int
        Its state after some draws.

    Returns
    -------
    int
        The number of draws, modulo 2**64.
    """
    return ((int(end) - int(start)) * GOLDEN_INV) & MASK64


def trial_key(pseed: int, trial: int) -> int:
    """Starting state of trial ``trial``'s stream within a point.

    Parameters
    ----------
    pseed : int
        The point's seed (:func:`point_seed`).
    trial : int
        The trial's index within the point, from 0.
    """
    return mix64(pseed ^ mix64((trial * TRIAL_SALT + GOLDEN) & MASK64))


class _Choices:
    """``below`` and ``choice`` made of a stream's ``random()``, as every engine makes them."""

    __slots__ = ()

    def below(self, k: int) -> int:
        """An integer uniform on ``{0, ..., k-1}``, ``min(floor(random() k), k - 1)``; no draw when ``k == 1``.

        Parameters
        ----------
        k : int
            How many integers to choose among.
        """
        if k <= 1:
            return 0
        j = int(self.random() * k)
        return j if j < k else k - 1

    def choice(self, candidates) -> int:
        """One element of a non-empty sequence, uniformly (via :meth:`below`).

        Parameters
        ----------
        candidates : sequence
            What to choose among; not empty.
        """
        return candidates[self.below(len(candidates))]


class TrialRandom(_Choices):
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

    def normal(self) -> float:
        """A standard normal number from one draw (Box-Muller on its two 32-bit halves)."""
        return normal_of(self.next_u64())


def normal_of(x: int) -> float:
    """The standard normal number :meth:`TrialRandom.normal` makes of the 64-bit draw ``x``.

    Parameters
    ----------
    x : int
        One 64-bit output of a stream.
    """
    u1 = ((x >> 32) + 1) * TWO_M32  # (0, 1]: the logarithm is finite
    u2 = (x & MASK32) * TWO_M32
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(TWO_PI * u2)


def timer_uniform(x: int, bits: int, bias: float) -> float:
    """The uniform number a robot's timer makes of the 64-bit draw ``x``.

    ``bits = 0``: ``(x >> 11) 2**-53`` (:meth:`TrialRandom.random`);
    ``1 <= bits <= 16``: the top ``bits`` bits, ``u = (x >> (64 - bits)) 2**-bits``,
    as the firmware's ``timer16`` at 16 bits (``docs/firmware.md``).
    ``bias > 0`` skews it toward low values: ``u ** (1 + bias)``.

    Parameters
    ----------
    x : int
        One 64-bit output of a stream.
    bits : int
        ``rng_bits``: 0, or 1 to 16.
    bias : float
        ``rng_bias``, >= 0.
    """
    u = (x >> 11) * TWO_M53 if bits == 0 else (x >> (64 - bits)) * (2.0 ** -bits)
    return u ** (1.0 + bias) if bias else u


class RobotRandom(_Choices):
    """A robot's random source, as its rule sees it: the trial's stream through the robot's timer.

    Rules draw through it exactly as through a :class:`TrialRandom`
    (``random()``, ``below(k)``, ``choice(seq)``); each number is
    :func:`timer_uniform` of one 64-bit draw, so ``rng_bits`` and
    ``rng_bias`` act on ties and on eq. 5's ``u`` alike
    (``below(k) = min(floor(u k), k - 1)``). With ``rng_bits=16`` and no bias
    it is the firmware's ``Timer16``, number for number.

    The body's turning error (``heading_noise``) comes from the full stream:
    :meth:`heading_error` draws it and marks the decision as aimed, so the
    engine does not add a second error to the heading of the object chosen.

    Parameters
    ----------
    stream : TrialRandom
    bits, bias : int, float
        ``rng_bits`` and ``rng_bias``.
    heading_sigma : float
        ``heading_noise`` in degrees.
    """

    __slots__ = ("stream", "bits", "bias", "heading_sigma", "aimed")

    def __init__(self, stream: TrialRandom, bits: int = 0, bias: float = 0.0, heading_sigma: float = 0.0):
        self.stream = stream
        self.bits = bits
        self.bias = bias
        self.heading_sigma = heading_sigma
        #: a rule turned to a heading of its own (rvb's phi_b + theta_e) and drew its error
        self.aimed = False

    # a compiled rule draws from the stream's state itself (only allowed with bits = 0, no bias)
    state = property(lambda self: self.stream.state, lambda self, v: setattr(self.stream, "state", v),
                     doc="The trial stream's state.")
    draws = property(lambda self: self.stream.draws, lambda self, v: setattr(self.stream, "draws", v),
                     doc="The trial stream's count of draws.")

    def next_u64(self) -> int:
        """The trial stream's next 64-bit output (as a compiled rule would draw it)."""
        return self.stream.next_u64()

    def random(self) -> float:
        """A uniform number on [0, 1) from the robot's timer."""
        if self.bits == 0 and not self.bias:
            return self.stream.random()
        return timer_uniform(self.stream.next_u64(), self.bits, self.bias)

    def normal(self) -> float:
        """A standard normal number from the full stream (noise is the world's, not the timer's)."""
        return self.stream.normal()

    def heading_error(self) -> float:
        """The turning error in degrees, ``heading_noise * z`` (no draw when it is 0); marks the decision aimed."""
        self.aimed = True
        return self.heading_sigma * self.stream.normal() if self.heading_sigma else 0.0
