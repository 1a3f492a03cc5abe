"""The reference engine: the model in plain Python, one step at a time (Fig. 8).

This is the executable specification. It is slow on purpose: every rule is
called as written in :mod:`weaverbots.rules.builtin`, every robot is an object,
and nothing is skipped. The compiled engine must give the same outcome for
every trial, seed for seed.

Step schema (MODEL.md section 4), for ``t = 0, 1, ..., time_limit - 1``:

1. ``V = U * N``: the snapshot every robot that decides in this step sees.
2. Robots in index order. A robot whose release step is ``t`` enters S. Each
   active robot advances its timer by one and, when the timer reaches its
   state's duration, makes the transition:

   * S -> F: **choose** a target with the rule, on the snapshot;
   * F -> W, or F -> B when the object already holds ``capacity`` robots;
     ``N_i`` grows at once, so later robots in this step see it;
   * W -> B: **give up**; ``N_i`` falls at once;
   * B -> S.
3. ``reset_wait``: every robot still waiting at an object that was joined in
   this step restarts its wait count.
4. Completion: if a best object (``U_i == max U``) holds ``N_i >= n0``, the trial
   succeeds with time consumption ``t + 1``.

A rule with memory (:mod:`weaverbots.rules.memory`) also hears its robot's
events where they happen in step 2 (``choose`` at S -> F, ``join`` or
``full`` at the end of F, ``give_up`` at W -> B) and, after step 3, in robot
order, ``others_join`` for each waiting robot whose object others joined in
this step; its wait is the one ``join`` set (``docs/design.md``, "Memory").

The imperfections of real robots (``docs/imperfections.md``; all off at their
defaults, where none of this draws or changes anything) enter the schema here:

* before step 0, with ``fail_rate > 0``: each robot's lifetime
  ``L_r = floor(ln(1 - u) / ln(1 - fail_rate))`` steps (one draw per robot,
  in index order), so it breaks down in step ``release_r + L_r``;
* at the start of step ``reshuffle_at``: the state units are permuted among
  the objects (Fisher-Yates, as the ``shuffled`` layout), before the snapshot;
* in step 2, a robot whose breakdown step has come breaks down before its
  own update: ``stop`` freezes it where it is (in W it holds its object for
  ever, counted in ``N_i``), ``leave`` removes it (``N_i`` falls at once);
  a broken robot does nothing more and hears no event;
* at S -> F, the robot perceives the snapshot through its sensor
  (:func:`weaverbots.engines.sensing.perceive`; with ``sense_range < 180``
  around the object it last returned from, or around a heading drawn
  uniformly at its first scan), the rule chooses on what it perceived with
  the robot's timer as its random source (:class:`weaverbots.rng.RobotRandom`),
  and the body turns with its error: to ``phi_g + e``, then the nearest
  object, unless the rule turned to a heading of its own (rvb's
  ``phi_b + theta_e``, :func:`weaverbots.rules.builtin.turn_to`), which
  already carries it.

Draw order of a trial's random stream (the compiled engine follows it exactly):
first the ``shuffled`` layout's permutation (:func:`weaverbots.model.lay_out`),
then the robots' lifetimes, then, in step order, the reshuffle at its step
(before that step's decisions) and the decisions, in robot index order within
a step: each decision draws its first-scan heading, then its sensor's noise,
then what its rule draws (:mod:`weaverbots.rules.builtin`), then its turning
error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import RuleError
from ..model import Robot, State, TrialBatch, TrialResult, _fisher_yates, lay_out
from ..params import Params
from ..rng import PointSeed, RobotRandom, TrialRandom, point_seed_of, resolve_point_seed, trial_key
from ..rules import registry
from ..rules.builtin import nearest_object
from ..rules.memory import TrialMemory, memory_of
from .sensing import exact as exact_sensor, offsets_from, perceive, sees_all


@dataclass
class Trace:
    """Everything that happened in one trial, step by step.

    Row ``t`` of each array is the situation at the *end* of step ``t``
    (after the step's transitions and before step ``t + 1``).

    Attributes
    ----------
    params : Params
    state_units : ndarray, shape (N,)
        As laid out.
    state : ndarray of uint8, shape (T, R)
        :class:`~weaverbots.model.State` codes (0 = not yet released).
    timer : ndarray of int32, shape (T, R)
        Steps spent in the current state after step ``t`` (0 just after a transition).
    target : ndarray of int32, shape (T, R)
        The robot's chosen object (-1 when none: off or scanning).
    occupancy : ndarray of int32, shape (T, N)
        ``N_i``, robots in W at each object.
    value : ndarray of float64, shape (T, N)
        ``V_i = U_i * N_i``.
    decisions : list of (t, robot, target)
        Every choice made.
    result : TrialResult
    memory : list of list of dict, or None
        For a rule with memory: per step, each robot's memory as the rule
        shows it (:meth:`~weaverbots.rules.memory.MemoryRule.display`).
    seed : int
        The root seed the trial ran under.
    trial : int
        The trial's index within its point.
    """

    params: Params
    state_units: np.ndarray
    state: np.ndarray
    timer: np.ndarray
    target: np.ndarray
    occupancy: np.ndarray
    value: np.ndarray
    decisions: list = field(default_factory=list)
    result: TrialResult | None = None
    seed: int | None = None
    trial: int = 0
    memory: list | None = None

    @property
    def steps(self) -> int:
        return self.state.shape[0]


class _Recorder:
    """Collects the rows of a :class:`Trace` while a trial runs."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []
        self.decisions: list[tuple[int, int, int]] = []
        self.memory: list | None = None

    def record(self, robots: list[Robot], occupancy: np.ndarray, units: np.ndarray) -> None:
        self.rows.append((
            [int(r.state) for r in robots],
            [r.timer for r in robots],
            [r.target for r in robots],
            occupancy.copy(),
            units * occupancy,
        ))

    def finish(self, params: Params, units: np.ndarray, result: TrialResult) -> Trace:
        R, N = params.robots, units.size
        cols = list(zip(*self.rows)) if self.rows else [[]] * 5
        shape = lambda w: (len(self.rows), w)  # noqa: E731
        return Trace(
            params=params,
            state_units=units,
            state=np.asarray(cols[0], dtype=np.uint8).reshape(shape(R)),
            timer=np.asarray(cols[1], dtype=np.int32).reshape(shape(R)),
            target=np.asarray(cols[2], dtype=np.int32).reshape(shape(R)),
            occupancy=np.asarray(cols[3], dtype=np.int32).reshape(shape(N)),
            value=np.asarray(cols[4], dtype=np.float64).reshape(shape(N)),
            decisions=self.decisions,
            result=result,
            memory=self.memory,
        )


def _check_kernel_result(rule) -> None:
    """A user's kernel must return an integer, as the fast engine requires of it.

    Its Python twin would truncate a float (``int(1.5)``), where the fast engine
    refuses the kernel (:func:`weaverbots.engines.fast._compiled`): the same
    :class:`RuleError` here keeps the two engines alike.
    """
    kernel = rule.kernel
    if not callable(getattr(kernel, "compile", None)):
        return  # kernels run as Python (NUMBA_DISABLE_JIT): nothing compiled to ask
    from ._compile import KERNEL_SIGNATURE

    try:
        kernel.compile(KERNEL_SIGNATURE.args)
        result = kernel.overloads[KERNEL_SIGNATURE.args].signature.return_type
    except Exception:  # does not compile: calling it says why
        return
    from numba.core import types

    if not isinstance(result, types.Integer):
        raise RuleError(f"rule {rule.name!r}: its kernel returns {result}, not an integer; "
                        "allowed: a kernel that returns an object index (int64)")


def lifetimes(params: Params, rng: TrialRandom) -> list[int]:
    """Each robot's breakdown step, drawn before step 0 (one draw per robot, in index order).

    A robot breaks down in each of its active steps with probability
    ``fail_rate``, independently: its lifetime is geometric,
    ``L = floor(ln(1 - u) / ln(1 - fail_rate))`` full steps after its release
    (``P(L = k) = (1 - p)**k p``), so it breaks down at the start of its
    update in step ``release + L``. A lifetime past the time limit is cut to
    ``time_limit + 1`` (it never breaks down within the trial). Without
    failures nothing is drawn and no robot breaks down.

    Parameters
    ----------
    params : Params
        The point (``fail_rate``, ``robots``, ``time_limit``).
    rng : TrialRandom
        The trial's stream.
    """
    never = params.time_limit + 1
    if params.fail_rate == 0.0:
        return [never + r * params.release_interval for r in range(params.robots)]
    rate = math.log1p(-params.fail_rate)
    steps = []
    for r in range(params.robots):
        life = math.log1p(-rng.random()) / rate
        steps.append(r * params.release_interval + (int(life) if life < never else never))
    return steps


def simulate_trial(params: Params, rng: TrialRandom, recorder: _Recorder | None = None) -> TrialResult:
    """Run one trial on a given random stream (MODEL.md sections 3-4, and the imperfections).

    Parameters
    ----------
    params : Params
        The point.
    rng : TrialRandom
        The trial's stream (see :func:`trial_stream`).
    recorder : optional
        Receives every step's situation (how :func:`trace_trial` records a trace).
    """
    choose = registry.get(params.rule).choose
    rule = registry.get(params.rule)
    if rule.kernel is not None and not rule.builtin:
        _check_kernel_result(rule)
    units = lay_out(params, rng)
    n = units.size
    best = units == units.max()
    occupancy = np.zeros(n, dtype=np.int64)  # N_i
    robots = [Robot(r, r * params.release_interval) for r in range(params.robots)]
    durations = {State.S: params.s_time, State.F: params.f_time,
                 State.W: params.w_time, State.B: params.b_time}
    memory_rule = memory_of(registry.get(params.rule))
    mem = None if memory_rule is None else TrialMemory(memory_rule, params, n)
    # the imperfections (docs/imperfections.md); at their defaults none draws or acts
    breakdown = lifetimes(params, rng)
    broken = [False] * params.robots
    came_from: list[float | None] = [None] * params.robots  # the heading each robot last returned from
    sensor_exact, see_all = exact_sensor(params), sees_all(params)
    own_source = params.rng_bits or params.rng_bias or params.heading_noise

    for t in range(params.time_limit):
        if t == params.reshuffle_at and t > 0:  # the leaf is turned: units move, robots stay
            units = np.asarray(_fisher_yates(units.tolist(), rng), dtype=np.float64)
            best = units == units.max()
        values = units * occupancy  # eq. 2, the snapshot of this step
        values.setflags(write=False)
        joined = np.zeros(n, dtype=bool)

        for robot in robots:
            if broken[robot.index]:
                continue
            if robot.state is State.OFF:
                if t < robot.release_step:
                    continue
                robot.enter(State.S)  # released: in S from this step on
            if t >= breakdown[robot.index]:  # breaks down before its own update
                broken[robot.index] = True
                if params.fail_mode == "leave":
                    if robot.state is State.W:
                        occupancy[robot.target] -= 1  # the object it held loses it
                    robot.state, robot.target = State.OFF, -1  # off the field
                continue  # stop: frozen where it is (in W it holds its object up for ever)
            robot.timer += 1
            lasts = durations[robot.state]
            if mem is not None and robot.state is State.W:
                lasts = mem.wait[robot.index]  # the wait its rule set
            if robot.timer < lasts:
                continue

            if robot.state is State.S:  # Choose
                seen = values
                if not sensor_exact:
                    if came_from[robot.index] is None and not see_all:
                        came_from[robot.index] = n * rng.random()  # first scan: facing anywhere
                    seen = perceive(values, rng, params,
                                    None if see_all else offsets_from(came_from[robot.index], n))
                source = RobotRandom(rng, params.rng_bits, params.rng_bias, params.heading_noise) \
                    if own_source else rng
                target = choose(seen, source, params) if mem is None else mem.choose(robot.index, seen, source, t)
                if not (isinstance(target, (int, np.integer)) and 0 <= target < n):
                    raise RuleError(
                        f"rule {params.rule!r} returned {target!r}; a rule must return an object index in 0..{n - 1}"
                    )
                if own_source and not source.aimed and params.heading_noise:
                    target = nearest_object(int(target), source.heading_error(), n)  # the body's turning error
                robot.target = int(target)
                robot.enter(State.F)
                if recorder is not None:
                    recorder.decisions.append((t, robot.index, robot.target))
            elif robot.state is State.F:  # arrive
                if params.capacity and occupancy[robot.target] >= params.capacity:
                    robot.enter(State.B)  # full: turn back
                    if mem is not None:
                        mem.full(robot.index, t)
                else:
                    occupancy[robot.target] += 1
                    joined[robot.target] = True
                    robot.enter(State.W)
                    if mem is not None:
                        mem.join(robot.index, robot.target, occupancy[robot.target], t)
            elif robot.state is State.W:  # Give up
                if mem is not None:  # it senses its object with itself still there
                    mem.give_up(robot.index, occupancy[robot.target], t)
                occupancy[robot.target] -= 1
                robot.enter(State.B)
            else:  # B: back at the centre, facing away from the object it came from
                came_from[robot.index] = robot.target
                robot.target = -1
                robot.enter(State.S)

        if params.reset_wait and joined.any():
            for robot in robots:
                if robot.state is State.W and joined[robot.target] and not broken[robot.index]:
                    robot.timer = 0

        if mem is not None and joined.any():
            mem.step_end([r for r in robots if not broken[r.index]], occupancy, t)

        if recorder is not None:
            recorder.record(robots, occupancy, units)
            if mem is not None:
                recorder.memory = recorder.memory or []
                recorder.memory.append(mem.shown())

        # a robot in W counts, a stopped one too; one that left is gone from N_i
        done = np.flatnonzero(best & (occupancy >= params.n0))
        if done.size:
            return TrialResult(True, t + 1, int(done[0]), tuple(units.tolist()), rng.draws)

    return TrialResult(False, None, -1, tuple(units.tolist()), rng.draws)


def trial_stream(params: Params, seed: int, trial: int = 0) -> TrialRandom:
    """The random stream of trial ``trial`` of the point ``(params, seed)``.

    Parameters
    ----------
    params : Params
        The point.
    seed : int
        The root seed.
    trial : int
        The trial's index within the point, from 0.
    """
    return TrialRandom(trial_key(point_seed_of(params, seed), trial))


def run_trial(params: Params, seed: int = 0, trial: int = 0) -> TrialResult:
    """Run trial number ``trial`` of the point ``params`` under root seed ``seed``.

    ``run_trial(p, s, i)`` is exactly trial ``i`` of ``run_point(p, trials, s)``,
    in every engine.

    Parameters
    ----------
    params : Params
        The point.
    seed : int
        The root seed.
    trial : int
        The trial's index within the point, from 0.
    """
    return simulate_trial(params, trial_stream(params, seed, trial))


def trace_trial(params: Params, seed: int = 0, trial: int = 0) -> Trace:
    """Run one trial and record its full trace (see :class:`Trace`).

    Parameters
    ----------
    params : Params
        The point.
    seed : int
        The root seed.
    trial : int
        The trial's index within the point, from 0.
    """
    rec = _Recorder()
    rng = trial_stream(params, seed, trial)
    result = simulate_trial(params, rng, rec)
    units = np.asarray(result.state_units)
    tr = rec.finish(params, units, result)
    tr.seed, tr.trial = seed, trial
    return tr


def run_trials(params: Params, trials: int, seed: int = 0, first: int = 0,
               out_draws: np.ndarray | None = None, *, point_seed: PointSeed | None = None) -> TrialBatch:
    """Trials ``first .. first + trials - 1`` of a point, as a :class:`TrialBatch`.

    ``out_draws``, when given (length ``trials``), receives each trial's number
    of draws from its stream. ``point_seed``, when given, is the point's seed
    from :func:`weaverbots.rng.point_seed_of` (checked to be this point's).

    Parameters
    ----------
    params : Params
        The point.
    trials : int
        How many trials.
    seed : int
        The root seed.
    first : int
        The index of the first trial (a chunk of a point starts past 0).
    out_draws : ndarray of uint64, optional
        Receives each trial's number of draws from its stream.
    point_seed : PointSeed, optional
        The point's seed, when the caller has it (checked to be this point's).
    """
    pseed = resolve_point_seed(params, seed, point_seed)
    batch = TrialBatch.empty(trials, first)
    for k in range(trials):
        res = simulate_trial(params, TrialRandom(trial_key(pseed, first + k)))
        if out_draws is not None:
            out_draws[k] = res.draws
        batch.record(k, res)
    return batch
