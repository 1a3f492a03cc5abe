"""The embodied world held against the discrete model, in its ideal configuration.

The ideal configuration (:func:`weaverbots.embodied.ideal`) takes away what
embodiment adds: robots are points that never collide, a sector holds
``capacity`` of them, the scan reads the whole leaf at once at the start of
its last step, and the trips are timed to ``f_time`` and ``b_time``. What is
left runs through the embodied world's own code (its clock and events, its
slots, its pymunk bodies, the sensor hook, the rule called as the discrete
engines call it), so it must give the discrete model's completion rates.

Two checks, both in the test suite:

* **trial for trial** (:func:`same_trials`): on the same random stream, the
  ideal world and the reference engine give the same outcome, time, sector
  and number of draws;
* **statistically** (:func:`validate`): on the points of :data:`POINTS`
  (s1 and s3, exploring and rvb, 8 and 16 robots), each world on its own
  seeds, the Newcombe interval of the difference of the completion rates
  contains 0. The intervals are simultaneous at 95% (Bonferroni: each at
  ``1 - 0.05 / 8``): two worlds that are the same would otherwise disagree
  somewhere among 8 points one time in three (``1 - 0.95**8``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..engines import reference
from ..experiments import run_sweep
from ..rng import TrialRandom
from ..scenarios import load_scenario
from ..statistics import ALPHA, newcombe_diff
from .config import ideal
from .engine import simulate_trial

#: The validation's points: (scenario, rule, robots).
POINTS = tuple((s, r, n) for s in ("s1", "s3") for r in ("exploring", "rvb") for n in (8, 16))


@dataclass(frozen=True)
class Agreement:
    """One point of the validation: both worlds' completion rates and their difference."""

    scenario: str
    rule: str
    robots: int
    ideal_rate: float
    ideal_low: float
    ideal_high: float
    discrete_rate: float
    discrete_low: float
    discrete_high: float
    difference: float
    diff_low: float
    diff_high: float
    ideal_trials: int
    discrete_trials: int

    @property
    def agrees(self) -> bool:
        """The 95% interval of the difference contains 0."""
        return self.diff_low <= 0.0 <= self.diff_high

    def to_dict(self) -> dict:
        return {**asdict(self), "agrees": self.agrees}


def validate(trials: int = 200, discrete_trials: int = 2000, seed: int = 0, points=POINTS,
             workers: int | None = 1, level: float = ALPHA) -> list[Agreement]:
    """Completion rates of the ideal embodied world and the discrete model on ``points``.

    Both run through the sweep API (``engine="embodied"`` and the fast
    engine), each point on its own seeds (an embodied point's seed differs
    from its discrete twin's). The intervals of the differences are
    simultaneous at ``1 - level`` over the points (Bonferroni).
    """
    model = [(s, load_scenario(s).params(rule=r, robots=n)) for s, r, n in points]
    emb = run_sweep([(s, ideal(p)) for s, p in model], trials, seed, engine="embodied", workers=workers)
    dis = run_sweep(model, discrete_trials, seed, workers=workers)
    out = []
    for (s, r, n), e, d in zip(points, emb.itertuples(), dis.itertuples()):
        low, high = newcombe_diff(e.successes, trials, d.successes, discrete_trials, alpha=level / len(points))
        out.append(Agreement(s, r, n, e.completion_rate, e.ci_low, e.ci_high, d.completion_rate, d.ci_low,
                             d.ci_high, e.completion_rate - d.completion_rate, low, high, trials,
                             discrete_trials))
    return out


def same_trials(params, keys) -> list[int]:
    """The stream keys on which the ideal world and the reference engine disagree (empty: none).

    Compared: success, time, the sector finished at, and draws from the stream.
    """
    emb = ideal(params)
    bad = []
    for key in keys:
        a = reference.simulate_trial(params, TrialRandom(key))
        b = simulate_trial(emb, TrialRandom(key)).result
        if (a.success, a.time, a.finished_at, a.draws) != (b.success, b.time, b.finished_at, b.draws):
            bad.append(key)
    return bad
