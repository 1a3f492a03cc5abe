"""What the robustness study runs: the imperfections and their levels, the rules, the environments.

Each :class:`Degradation` is one imperfection of ``docs/imperfections.md``
swept over levels listed **from the ideal to the worst** (for ``sense_range``
and ``reshuffle_at`` the numbers fall as the imperfection grows); its first
level is the ideal point itself, so level 0 of every degradation is the same
point, with the same seed and the same rows. The last level is chosen to be
bad enough to break every rule (whether it does is a result, reported).

``realistic`` is the level the report asks rvb's advantage to survive: what a
W-AntBot-like robot could plausibly have (each choice's reason beside it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: The rules: the paper's exploring, rvb and local, and the best adaptive rule of the
#: compare study (rvb-wait: above the tuned rvb there, README "Robots that adapt").
RULES = ("exploring", "rvb", "local", "rvb-wait")
#: The completion-rate drop from level 0 that counts as broken, and the level of its test.
MARGIN = 0.1
LEVEL = 0.05


@dataclass(frozen=True)
class Degradation:
    """One imperfection over its levels.

    Attributes
    ----------
    name : str
        Its name in the study's outputs.
    parameter : str
        The parameter it sweeps.
    levels : tuple
        From the ideal (the parameter's default) to the worst.
    realistic : float
        The level a buildable robot could plausibly have.
    fixed : dict
        Other parameters set at every level but the ideal one (``fail_mode``).
    """

    name: str
    parameter: str
    levels: tuple
    realistic: float
    fixed: dict = field(default_factory=dict)

    def changes(self, level) -> dict[str, Any]:
        """The parameters of one level; the ideal level changes nothing (the ideal point itself).

        Parameters
        ----------
        level
            One of :attr:`levels`.
        """
        if level == self.levels[0]:
            return {}
        return {self.parameter: level, **self.fixed}


DEGRADATIONS = (
    # an IR height reading within about +-25% (one sigma) of the truth
    Degradation("sensor noise", "sense_noise", (0.0, 0.1, 0.25, 0.5, 1.0, 2.0), 0.25),
    # a reading resolved to one state unit
    Degradation("sensor resolution", "sense_step", (0.0, 1.0, 2.0, 4.0, 8.0, 16.0), 1.0),
    # a lift of less than two units unseen
    Degradation("sensor threshold", "sense_threshold", (0.0, 2.0, 4.0, 8.0, 16.0, 32.0), 2.0),
    # a forward-looking sensor that sees a half circle
    Degradation("sensor range", "sense_range", (180.0, 120.0, 90.0, 60.0, 30.0, 15.0), 90.0),
    # a differential drive turning within about 10 degrees
    Degradation("turning error", "heading_noise", (0.0, 5.0, 10.0, 20.0, 40.0, 80.0), 10.0),
    # an 8-bit timer
    Degradation("timer bits", "rng_bits", (0, 16, 8, 4, 2, 1), 8),
    # events a little more frequent early in the timer's period
    Degradation("timer skew", "rng_bias", (0.0, 0.25, 0.5, 1.0, 2.0, 4.0), 0.25),
    # about one breakdown per trial among 12 robots
    Degradation("breakdowns (stop)", "fail_rate", (0.0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2), 3e-4,
                {"fail_mode": "stop"}),
    Degradation("breakdowns (leave)", "fail_rate", (0.0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2), 3e-4,
                {"fail_mode": "leave"}),
    # the leaf turned half-way through a trial
    Degradation("leaf turned", "reshuffle_at", (0, 400, 300, 200, 100, 50), 300),
)


@dataclass(frozen=True)
class RobustnessPlan:
    """What the study runs (the default: the issue's study; :meth:`quick`: a first look).

    Attributes
    ----------
    scenarios : tuple of str
        The scenarios, each under the ``leaf`` layout and ``orders`` fixed random orders.
    robots : tuple of int
        The robot counts.
    orders : int
        Fixed random orders (``layout_seed`` 1..orders) besides the leaf layout.
    trials : int
        Trials per point.
    rules : tuple of str
        The rules compared.
    """

    scenarios: tuple[str, ...] = ("s1", "s3")
    robots: tuple[int, ...] = (12, 16)
    orders: int = 8
    trials: int = 200
    rules: tuple[str, ...] = RULES

    @classmethod
    def quick(cls) -> "RobustnessPlan":
        """A small plan for a first look or a test (seconds), not a result."""
        return cls(scenarios=("s1",), robots=(12,), orders=2, trials=40)

    def key(self) -> dict[str, Any]:
        """What makes two runs one study (the folder's identity, with the seed)."""
        return {"scenarios": list(self.scenarios), "robots": list(self.robots), "orders": self.orders,
                "trials": self.trials, "rules": list(self.rules),
                "degradations": [[d.name, d.parameter, list(d.levels), d.fixed] for d in DEGRADATIONS]}
