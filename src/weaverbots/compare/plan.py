"""What the compare study runs: its plan and the rules it compares."""

from __future__ import annotations

from dataclasses import dataclass

from ..rules.adaptive import ADAPTIVE

PAPER_RULES = ("random", "local", "exploring", "rvb")
NEW_RULES = tuple(ADAPTIVE)
TUNED = "rvb-tuned"
#: A control without memory: rvb with the fixed wait the value-dependent wait
#: gives an object that does not stand out (``round(w_time wait_base)``), so
#: the study can tell the wait's dependence on the scan from its shorter length.
SHORT = "rvb-shortwait"
#: The tuned rvb's search box (as the conjecture study's, issue 13).
SPACE = ("alpha=0.25..3", "ke_base=2..180:log")
#: Level of every test and interval (two-sided, 95% intervals).
LEVEL = 0.05
#: The group of environments never used to choose any default: the headline's.
HELD_OUT = "generated"


@dataclass(frozen=True)
class ComparePlan:
    """What the study runs (the default: about ten minutes on 2 cores).

    Attributes
    ----------
    robots : tuple of int
        The robot counts of every environment.
    orders : int
        Fixed random orders of each paper scenario (the ``fixed`` layout).
    generated : int
        Generated scenarios, held out from every choice of default.
    trials : int
        Trials per point.
    tune_budget, tune_trials : int
        Evaluations of the tuned rvb in each environment, and trials each.
    confirm_top, confirm_trials : int
        Tuning candidates confirmed on fresh trials, and trials each.
    scenarios : tuple of str
        The paper's scenarios used.
    """

    robots: tuple[int, ...] = (8, 12, 16)
    orders: int = 2
    generated: int = 6
    trials: int = 500
    tune_budget: int = 16
    tune_trials: int = 200
    confirm_top: int = 3
    confirm_trials: int = 400
    scenarios: tuple[str, ...] = ("s1", "s2", "s3", "s4")

    @classmethod
    def quick(cls) -> "ComparePlan":
        """A small plan for a first look or a test (seconds), not a result."""
        return cls(robots=(12,), orders=1, generated=1, trials=60, tune_budget=4, tune_trials=40,
                   confirm_top=2, confirm_trials=60)
