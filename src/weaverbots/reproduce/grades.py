"""How tests become verdicts: the part outcomes, the five grades, :class:`Verdict`.

A claim is made of *parts* (one per scenario, say, or one per condition of
its sentence). Each part comes out as one of :data:`OUTCOMES`:

* *supported*: its test is significant in the claimed direction (after
  Holm's correction across all the claim's tests), or the claim's words are
  met within sampling error (a part decided by absence of evidence; see
  :attr:`Verdict.tests`);
* *contradicted*: significant the other way;
* *inconclusive*: the data do not decide (also: at the end of a parameter's
  allowed range, where the claim cannot be shown; the part's note says so);
* *not testable*: the part cannot be put to a test with these data (its
  note says why).

The grade of a claim (:func:`grade`, the one rule) is one of :data:`VERDICTS`:

* **holds**: every part supported;
* **partly holds**: some parts supported, not all;
* **does not hold**: none supported and at least one contradicted;
* **inconclusive**: none supported and none contradicted;
* **not tested**: no part could be tested (the rows it needs are missing, or
  every part is not testable).

So "does not hold" always rests on a contradicted part. A part that only
qualifies another ("especially with small groups" qualifies "longer on
average") counts as supported only when the part it qualifies is.

An ensemble of fixed random orders is graded from the fractions of its
orders under each grade (:func:`ensemble_grade`).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from . import stats as S

HOLDS, PARTLY, FAILS, INCONCLUSIVE, UNTESTED = "holds", "partly holds", "does not hold", "inconclusive", "not tested"
VERDICTS = (HOLDS, PARTLY, FAILS, INCONCLUSIVE, UNTESTED)
SUPPORTED, CONTRADICTED, NOT_TESTABLE = "supported", "contradicted", "not testable"
OUTCOMES = (SUPPORTED, CONTRADICTED, INCONCLUSIVE, NOT_TESTABLE)

#: The ensemble of fixed orders holds when the claim holds under at least this
#: fraction of its orders (a claim the paper's own, unknown, order could have
#: shown by chance is not "holds" on one order in two).
ENSEMBLE_HOLDS = 0.8
#: ... and does not hold when more than this fraction of its orders give
#: "does not hold" (contradicted in most); "most" in the other rules too.
ENSEMBLE_MOST = 0.5

#: A verdict as the verb of a singular and a plural subject ("1 holds", "5 do not hold").
_SINGULAR = {HOLDS: "holds", PARTLY: "partly holds", FAILS: "does not hold", INCONCLUSIVE: "is inconclusive",
             UNTESTED: "is not tested"}
_PLURAL = {HOLDS: "hold", PARTLY: "partly hold", FAILS: "do not hold", INCONCLUSIVE: "are inconclusive",
           UNTESTED: "are not tested"}


@dataclass
class Verdict:
    """One claim in one context: the grade, its parts, its numbers and its sentence.

    ``tests`` has, for each part, the test behind its outcome: ``p``, the
    one-sided p-value of the claimed direction (what Benjamini-Hochberg's
    ``q`` across all claims is computed from, :func:`with_q`); ``test``, its
    name; ``absence``: True when the outcome rests on a test that did not
    reject (the words met within sampling error), not on a significant one;
    ``note``: why a part is not testable or inconclusive at a boundary;
    ``mc_error``: the Monte Carlo error of a bootstrap probability (0: the
    bootstrap's distribution is computed exactly, :mod:`.bootstrap`).
    """

    claim: str
    verdict: str
    summary: str  #: one sentence, built from ``numbers``
    parts: dict = field(default_factory=dict)  #: part (e.g. scenario) -> one of OUTCOMES
    numbers: dict = field(default_factory=dict)  #: JSON-ready numbers with their intervals
    tests: dict = field(default_factory=dict)  #: part -> {"p", "q", "test", "absence", "note", "mc_error"}
    absence: bool = False  #: the grade rests on absence of evidence (see :func:`rests_on_absence`)

    def parts_text(self) -> str:
        """``supported: s1, s2; inconclusive: s3``: how each part came out."""
        groups: dict = {}
        for k, v in self.parts.items():
            groups.setdefault(v, []).append(k)
        return "; ".join(f"{v}: {', '.join(ks)}" for v, ks in groups.items())


class Parts:
    """The parts of one claim as a check decides them, and how."""

    def __init__(self):
        self.outcomes: dict = {}
        self.tests: dict = {}

    def add(self, name: str, outcome: str, p: float | None, test: str, *, absence: bool = False,
            note: str | None = None, mc_error: float | None = None) -> None:
        self.outcomes[name] = outcome
        if p is not None and math.isnan(p):
            p = 1.0  # no p-value is no evidence
        t = {"p": None if p is None else float(min(1.0, max(0.0, p))), "test": test}
        if absence and outcome in (SUPPORTED, CONTRADICTED):
            t["absence"] = True
        if note:
            t["note"] = note
        if mc_error is not None:
            t["mc_error"] = float(mc_error)
        self.tests[name] = t

    def __bool__(self) -> bool:
        return bool(self.outcomes)


def grade(parts: dict, qualifiers: tuple = ()) -> str:
    """The grade of a claim from its parts' outcomes (see the module docstring).

    ``qualifiers``: ``(part, qualified part)`` pairs; a qualifying part's
    support counts only where the part it qualifies is supported."""
    out = dict(parts)
    for q, main in qualifiers:
        if out.get(q) == SUPPORTED and out.get(main) != SUPPORTED:
            out[q] = INCONCLUSIVE
    if not out or all(v == NOT_TESTABLE for v in out.values()):
        return UNTESTED
    n_ok = sum(v == SUPPORTED for v in out.values())
    if n_ok == len(out):
        return HOLDS
    if n_ok:
        return PARTLY
    return FAILS if CONTRADICTED in out.values() else INCONCLUSIVE


def rests_on_absence(parts: dict, tests: dict, qualifiers: tuple = ()) -> bool:
    """Whether the grade is decided by absence of evidence: it would change if
    every part decided by a test that did not reject (``absence``), or
    inconclusive at a boundary, were left undecided."""
    undecided = {k: INCONCLUSIVE if tests.get(k, {}).get("absence") else v for k, v in parts.items()}
    at_boundary = any("boundary" in tests.get(k, {}).get("note", "") for k in parts)
    return at_boundary or grade(undecided, qualifiers) != grade(parts, qualifiers)


def verdict(claim: str, parts: Parts, summary: str, numbers: dict, qualifiers: tuple = ()) -> Verdict:
    """A check's :class:`Verdict`: the grade from its parts (:func:`grade`), and
    each boundary or not-testable part's note in its sentence."""
    notes = [f"{k}: {t['note']}" for k, t in parts.tests.items() if t.get("note")]
    if notes:
        summary += "; " + "; ".join(notes)
    return Verdict(claim, grade(parts.outcomes, qualifiers), summary, parts.outcomes, numbers, parts.tests,
                   rests_on_absence(parts.outcomes, parts.tests, qualifiers))


def untested(claim: str, why: str) -> Verdict:
    """A claim whose rows are missing."""
    return Verdict(claim, UNTESTED, f"not tested: {why}")


def direction(p_yes: float, p_no: float) -> str:
    """Supported when the claimed direction is significant, contradicted when the other is."""
    return SUPPORTED if p_yes < S.ALPHA else CONTRADICTED if p_no < S.ALPHA else INCONCLUSIVE


def majority(yes: np.ndarray, no: np.ndarray) -> str:
    """A part made of one test per robot count: supported when significant in
    the claimed direction at more counts than against it (and at one at
    least), contradicted when the reverse, else inconclusive."""
    n_yes, n_no = int(np.sum(yes)), int(np.sum(no))
    return SUPPORTED if n_yes > n_no else CONTRADICTED if n_no > n_yes else INCONCLUSIVE


def with_q(verdicts: list[Verdict]) -> list[Verdict]:
    """Benjamini-Hochberg ``q`` of every part's test across all the claims of one
    context (one family: every part with a p-value), written into ``tests``."""
    keys = [(i, k) for i, v in enumerate(verdicts) for k, t in v.tests.items() if t.get("p") is not None]
    q = S.bh([verdicts[i].tests[k]["p"] for i, k in keys])
    for (i, k), x in zip(keys, q):
        verdicts[i].tests[k]["q"] = float(x)
    return verdicts


def ensemble_grade(verdicts: list[Verdict]) -> str:
    """One grade for a claim under an ensemble of fixed random orders, from the
    fractions of its orders (those where it was tested) under each grade, the
    first rule that applies:

    1. **holds** where it holds in at least :data:`ENSEMBLE_HOLDS` of them;
    2. **does not hold** where it does not hold in most (more than :data:`ENSEMBLE_MOST`);
    3. **partly holds** where it holds in some, or partly holds in most;
    4. **does not hold** where most orders contradict a part (it holding in none);
    5. **inconclusive** otherwise (it holds in none, and most orders contradict nothing).

    Not tested where no order tested it."""
    tested = [v for v in verdicts if v.verdict != UNTESTED]
    if not tested:
        return UNTESTED
    f = {g: c / len(tested) for g, c in Counter(v.verdict for v in tested).items()}
    contradicted = sum(CONTRADICTED in v.parts.values() for v in tested) / len(tested)
    if f.get(HOLDS, 0) >= ENSEMBLE_HOLDS:
        return HOLDS
    if f.get(FAILS, 0) > ENSEMBLE_MOST:
        return FAILS
    if f.get(HOLDS, 0) > 0 or f.get(PARTLY, 0) > ENSEMBLE_MOST:
        return PARTLY
    return FAILS if contradicted > ENSEMBLE_MOST else INCONCLUSIVE


def counted(n: int, verdict: str) -> str:
    """``n`` claims and their verdict as a grammatical phrase: "1 holds",
    "5 do not hold", "2 are inconclusive"."""
    return f"{n} {_SINGULAR[verdict] if n == 1 else _PLURAL[verdict]}"
