"""The paper's four decision rules, written to be read beside it (MODEL.md section 5).

``P`` is the set of scanned objects with ``V_i > 0``. Ties are broken uniformly
at random with one ``rng.below(k)`` draw (none when there is no tie).
"random unlifted" means uniformly among objects with ``V_i == 0``, or among all
objects when every one is lifted.
"""

from __future__ import annotations

import math

import numpy as np

from . import registry


def best_object(values: np.ndarray, rng) -> int:
    """The object with the largest value, ties broken uniformly at random.

    Parameters
    ----------
    values : ndarray of float64
        The scan.
    rng : TrialRandom
        The trial's stream.
    """
    ties = np.flatnonzero(values == values.max())
    return int(rng.choice(ties))


def random_unlifted(values: np.ndarray, rng) -> int:
    """Uniformly among objects with value 0; any object if none is unlifted.

    Parameters
    ----------
    values : ndarray of float64
        The scan.
    rng : TrialRandom
        The trial's stream.
    """
    unlifted = np.flatnonzero(values == 0.0)
    if unlifted.size == 0:
        return rng.below(values.size)
    return int(rng.choice(unlifted))


def choose_random(values: np.ndarray, rng, params) -> int:
    """Absolutely random: any object, uniformly.

    Parameters
    ----------
    values : ndarray of float64
        The scan: ``V_i = U_i * N_i`` of every object, object ``i`` at ``360 i / N`` degrees.
    rng : TrialRandom
        The trial's stream, the only randomness a rule uses.
    params : Params
        The point's parameters (not read).

    Returns
    -------
    int
        The chosen object's index.
    """
    return rng.below(values.size)


def choose_local(values: np.ndarray, rng, params) -> int:
    """Local rule: the largest value if anything is lifted, else random.

    Parameters
    ----------
    values : ndarray of float64
        The scan: ``V_i = U_i * N_i`` of every object, object ``i`` at ``360 i / N`` degrees.
    rng : TrialRandom
        The trial's stream, the only randomness a rule uses.
    params : Params
        The point's parameters (not read).

    Returns
    -------
    int
        The chosen object's index.
    """
    if (values > 0.0).any():
        return best_object(values, rng)
    return rng.below(values.size)


def sees_a_better_object(values: np.ndarray) -> bool:
    """Fig. 3's test: ``P`` holds at least two *different* positive values.

    An object is judged better only if a lower (non-zero) value is also visible.

    Parameters
    ----------
    values : ndarray of float64
        The scan.
    """
    lifted = values[values > 0.0]
    return lifted.size >= 2 and lifted.max() > lifted.min()


def choose_exploring(values: np.ndarray, rng, params) -> int:
    """Exploring rule (Fig. 3): the largest value only if a lower one is seen.

    Parameters
    ----------
    values : ndarray of float64
        The scan: ``V_i = U_i * N_i`` of every object, object ``i`` at ``360 i / N`` degrees.
    rng : TrialRandom
        The trial's stream, the only randomness a rule uses.
    params : Params
        The point's parameters (not read).

    Returns
    -------
    int
        The chosen object's index.
    """
    if sees_a_better_object(values):
        return best_object(values, rng)
    return random_unlifted(values, rng)


def relative_value(values: np.ndarray) -> float:
    """Eq. 3: ``Rv = Vmax / Vmin`` over the lifted objects ``P``.

    Parameters
    ----------
    values : ndarray of float64
        The scan; at least one value is positive.
    """
    lifted = values[values > 0.0]
    return float(lifted.max()) / float(lifted.min())  # (Python's floats: inf where it overflows, no warning)


def power(x: float, y: float) -> float:
    """``x ** y`` as C's ``pow``, which the compiled engine calls: ``inf`` where it overflows.

    Python's floats raise ``OverflowError`` there instead (``3.0 ** 700``);
    everywhere else the two give the same bits.

    Parameters
    ----------
    x : float
        The base, positive here.
    y : float
        The exponent.
    """
    try:
        return float(x) ** y  # (a NumPy scalar would warn and give inf)
    except OverflowError:
        return math.inf


def exploration_coefficient(rv: float, alpha: float, ke_base: float) -> float:
    """Eq. 4: ``Ke = KeBase / Rv ** alpha``, in degrees; ``Ke = KeBase`` at ``Rv = 1``.

    Parameters
    ----------
    rv : float
        The relative value of eq. 3, at least 1.
    alpha : float
        The exponent (``params.alpha``).
    ke_base : float
        KeBase in degrees (``params.ke_base``).
    """
    return ke_base / power(rv, alpha)  # (0 where rv**alpha overflows, as in the compiled engine)


def exploration_angle(ke: float, u: float) -> float:
    """Eq. 5: ``theta_e = Ke * (2u - 1)``, uniform on ``[-Ke, Ke)`` for ``u`` on [0, 1).

    Parameters
    ----------
    ke : float
        The exploration coefficient of eq. 4, degrees.
    u : float
        A uniform number on [0, 1) (``rng.random()``).
    """
    return ke * (2.0 * u - 1.0)


def nearest_object(b: int, theta_e: float, n: int) -> int:
    """The object nearest (circular distance) to heading ``phi_b + theta_e``.

    Objects sit every ``360 / n`` degrees, object ``b`` at ``phi_b = 360 b / n``,
    so in units of the spacing the heading is ``b + theta_e * n / 360`` and the
    nearest object is that rounded, modulo ``n``. The rare exact half-way case
    rounds toward the larger angle (deterministic, no draw).

    Parameters
    ----------
    b : int
        The best object's index.
    theta_e : float
        The variation of eq. 5, degrees.
    n : int
        The number of objects.
    """
    k = math.floor(b + theta_e * n / 360.0 + 0.5)
    return k % n


def turn_to(b: int, theta_e: float, n: int, rng) -> int:
    """Step 5 of rvb as the robot's body does it: turn to ``phi_b + theta_e``, then the nearest object.

    The turning error of real robots (``heading_noise``, ``docs/imperfections.md``)
    is added to the heading before the nearest object is taken, when the
    robot's random source has one (:meth:`weaverbots.rng.RobotRandom.heading_error`);
    the ideal robot's stream has none, and this is :func:`nearest_object`.

    Parameters
    ----------
    b : int
        The object turned to (rvb's best object).
    theta_e : float
        The variation of eq. 5, degrees.
    n : int
        The number of objects.
    rng
        The robot's random source.

    Returns
    -------
    int
        The object nearest the heading the robot ends up on.
    """
    error = getattr(rng, "heading_error", None)
    if error is not None:
        theta_e = theta_e + error()
    return nearest_object(b, theta_e, n)


def choose_rvb(values: np.ndarray, rng, params) -> int:
    """Relative-value-based randomness (Fig. 5, eqs. 3-5).

    Step 1 is the exploring rule. Where it would go to the largest value, the
    robot instead turns to the best object ``b``, adds a uniform variation of
    amplitude ``Ke`` to that heading, and goes to the object nearest to it.

    Parameters
    ----------
    values : ndarray of float64
        The scan: ``V_i = U_i * N_i`` of every object, object ``i`` at ``360 i / N`` degrees.
    rng : TrialRandom
        The trial's stream, the only randomness a rule uses.
    params : Params
        The point's parameters: ``alpha``, ``ke_base`` and ``rvb_on_equal``.

    Returns
    -------
    int
        The chosen object's index.
    """
    distinct = sees_a_better_object(values)
    lifted = np.count_nonzero(values > 0.0)
    if not distinct and not (params.rvb_on_equal and lifted >= 2):
        return random_unlifted(values, rng)
    b = best_object(values, rng)  # 1. heading phi_b of the best object
    rv = relative_value(values)  # 2. eq. 3 (1 when all lifted values are equal)
    ke = exploration_coefficient(rv, params.alpha, params.ke_base)  # 3. eq. 4
    theta_e = exploration_angle(ke, rng.random())  # 4. eq. 5
    return turn_to(b, theta_e, values.size, rng)  # 5. nearest object (after the body's turning error)


registry.register("random", choose_random, builtin=True)
registry.register("local", choose_local, builtin=True)
registry.register("exploring", choose_exploring, builtin=True)
registry.register("rvb", choose_rvb, builtin=True)
