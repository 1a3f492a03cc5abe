"""How a claim's tests become its verdict: the part outcomes, the grades, :class:`Verdict`.

Every claim made of several parts (one per scenario, say) is graded the same
way: each part comes out *supported* (its test significant in the claimed
direction, after Holm's correction across all the claim's tests),
*contradicted* (significant the other way) or *inconclusive*; all parts
supported is "holds", some is "partly holds", none is "does not hold".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import stats as S

HOLDS, PARTLY, FAILS, UNTESTED = "holds", "partly holds", "does not hold", "not tested"
VERDICTS = (HOLDS, PARTLY, FAILS, UNTESTED)
SUPPORTED, CONTRADICTED, INCONCLUSIVE = "supported", "contradicted", "inconclusive"


@dataclass
class Verdict:
    """One claim in one context: the verdict, its numbers and its sentence."""

    claim: str
    verdict: str
    summary: str  #: one sentence, built from ``numbers``
    parts: dict = field(default_factory=dict)  #: part (e.g. scenario) -> supported / contradicted / inconclusive
    numbers: dict = field(default_factory=dict)  #: JSON-ready numbers with their intervals

    def parts_text(self) -> str:
        """``supported: s1, s2; inconclusive: s3``: how each part came out."""
        groups: dict = {}
        for k, v in self.parts.items():
            groups.setdefault(v, []).append(k)
        return "; ".join(f"{v}: {', '.join(ks)}" for v, ks in groups.items())



def grade(parts: dict) -> str:
    """The verdict of a claim from its parts' outcomes."""
    if not parts:
        return UNTESTED
    n_ok = sum(v == SUPPORTED for v in parts.values())
    return HOLDS if n_ok == len(parts) else PARTLY if n_ok else FAILS


def untested(claim: str, why: str) -> Verdict:
    """A claim whose rows are missing."""
    return Verdict(claim, UNTESTED, f"not tested: {why}")


def direction(p_yes: float, p_no: float) -> str:
    return SUPPORTED if p_yes < S.ALPHA else CONTRADICTED if p_no < S.ALPHA else INCONCLUSIVE


def majority(yes: np.ndarray, no: np.ndarray) -> str:
    """A part made of one test per robot count: supported when significant in
    the claimed direction at more counts than against it (and at one at
    least), contradicted when the reverse, else inconclusive."""
    n_yes, n_no = int(np.sum(yes)), int(np.sum(no))
    return SUPPORTED if n_yes > n_no else CONTRADICTED if n_no > n_yes else INCONCLUSIVE

