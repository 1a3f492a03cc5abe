"""The verdicts across contexts: the claims x readings matrix, the ensemble of
fixed orders, the sensitivity heatmap, the stability across root seeds and
the multiplicity across claims, each with its sentences.

Every sentence here is built from the verdicts and numbers it describes; the
grades are those of :mod:`.grades`, the same everywhere.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import stats as S
from .claims import CLAIMS
from .grades import HOLDS, SUPPORTED, UNTESTED, VERDICTS, Verdict, counted, ensemble_grade
from .stats import fmt
from .study import READINGS


@dataclass
class ClaimAcross:
    """One claim under every reading, perturbation and seed."""

    claim: str
    readings: dict = field(default_factory=dict)  #: leaf / shuffled -> grade
    ensemble: dict = field(default_factory=dict)  #: grade -> number of orders
    ensemble_verdict: str = UNTESTED
    fraction_holds: float = float("nan")
    baseline: str = UNTESTED  #: leaf on the coarse grid
    sensitivity: dict = field(default_factory=dict)  #: "name=value" -> grade
    seeds: dict = field(default_factory=dict)  #: reading -> {root seed -> grade}
    seed_parts: dict = field(default_factory=dict)  #: reading -> {root seed -> {part -> outcome}}

    @property
    def stable(self) -> bool:
        """The same grade, and every part the same outcome, at every root seed, in every reading."""
        return all(len(set(v.values())) <= 1 for v in self.seeds.values()) and not self.moved()

    def fractions(self) -> dict:
        """The fraction of the ensemble's orders under each grade."""
        n = sum(self.ensemble.values())
        return {v: c / n for v, c in self.ensemble.items()} if n else {}

    def changes(self) -> dict:
        return {k: v for k, v in self.sensitivity.items() if v != self.baseline}

    def moved(self) -> dict:
        """reading -> {part -> {seed -> outcome}}: the parts whose outcome changes with the root seed."""
        out = {}
        for reading, by_seed in self.seed_parts.items():
            names = dict.fromkeys(k for parts in by_seed.values() for k in parts)
            moving = {k: {s: parts.get(k, "absent") for s, parts in by_seed.items()} for k in names}
            moving = {k: v for k, v in moving.items() if len(set(v.values())) > 1}
            if moving:
                out[reading] = moving
        return out

    def sensitivity_sentence(self) -> str:
        ch = self.changes()
        if not self.sensitivity:
            return "No perturbation was run."
        if not ch:
            return f"{self.baseline.capitalize()} under all {len(self.sensitivity)} perturbations."
        return (f"{self.baseline.capitalize()} at the defaults; changes under {len(ch)} of "
                f"{len(self.sensitivity)} perturbations: " + ", ".join(f"{k} ({v})" for k, v in ch.items()) + ".")

    def stability_sentence(self) -> str:
        n = max((len(v) for v in self.seeds.values()), default=0)
        if n < 2:
            return "Only one root seed was run."
        if self.stable:
            return ("Stable at all " + str(n) + " root seeds, every part unchanged: "
                    + ", ".join(f"{next(iter(v.values()))} under {r}" for r, v in self.seeds.items()) + ".")
        moved = self.moved()
        out = []
        for reading, by_seed in self.seeds.items():
            grades = _by_value(by_seed)
            if len(grades) == 1 and reading not in moved:
                out.append(f"under {reading} {next(iter(grades))} at every seed, every part unchanged")
                continue
            text = f"under {reading} " + "; ".join(f"{g} at seed {_seeds(ss)}" for g, ss in grades.items())
            if reading in moved:
                text += " (parts that move: " + "; ".join(
                    f"{part}: " + ", ".join(f"{o} at {_seeds(ss)}" for o, ss in _by_value(v).items())
                    for part, v in moved[reading].items()) + ")"
            out.append(text)
        return "Unstable: " + "; ".join(out) + "."


def _by_value(d: dict) -> dict:
    out: dict = {}
    for k, v in d.items():
        out.setdefault(v, []).append(k)
    return out


def _seeds(ss) -> str:
    return ", ".join(str(s) for s in ss)


def across(verdicts: dict[str, list[Verdict]], contexts, root_seed: int) -> list[ClaimAcross]:
    """Gather each claim's verdicts over the contexts."""
    kinds = {c.key: c for c in contexts}
    out = []
    for i, claim in enumerate(CLAIMS):
        a = ClaimAcross(claim.id)
        orders = []
        for key, vs in verdicts.items():
            c, v = kinds[key], vs[i]
            if c.kind in ("reading", "seed"):
                if c.kind == "reading":
                    a.readings[key] = v.verdict
                seed = root_seed + c.seed_offset
                a.seeds.setdefault(c.layout, {})[seed] = v.verdict
                a.seed_parts.setdefault(c.layout, {})[seed] = dict(v.parts)
            elif c.kind == "ensemble":
                orders.append(v)
            elif c.kind == "baseline":
                a.baseline = v.verdict
            elif c.kind == "sensitivity":
                a.sensitivity[key.removeprefix("set:")] = v.verdict
        ens = Counter(v.verdict for v in orders)
        a.ensemble = {v: ens[v] for v in VERDICTS if ens[v]}
        a.ensemble_verdict = ensemble_grade(orders)
        a.fraction_holds = ens[HOLDS] / len(orders) if orders else float("nan")
        a.seeds = {r: dict(sorted(v.items())) for r, v in a.seeds.items()}
        a.seed_parts = {r: dict(sorted(v.items())) for r, v in a.seed_parts.items()}
        out.append(a)
    return out


def rvb_advantage(long: pd.DataFrame, robots=None) -> pd.DataFrame:
    """rvb's completion rate minus exploring's, averaged over robot counts, for
    every context and scenario (Figs. 10-13's curves).

    ``robots``: the counts to average over (the coarse grid, so that every
    context is averaged over the same counts)."""
    c = long[(long.part == "curve") & long.rule.isin(("rvb", "exploring")) & (long.scenario != "leaf2")]
    if robots is not None:
        c = c[c.robots.isin(list(robots))]
    rate = c.assign(rate=c.successes / c.trials).pivot_table(
        index=["context", "scenario", "robots"], columns="rule", values="rate", aggfunc="first")
    rate = rate.dropna()
    adv = (rate["rvb"] - rate["exploring"]).groupby(level=["context", "scenario"]).mean()
    return adv.rename("advantage").reset_index()


def _counts(c: Counter) -> str:
    return ", ".join(counted(c[v], v) for v in VERDICTS if c[v])


def fractions_text(a: ClaimAcross) -> str:
    """``holds 0%, partly holds 56%, does not hold 44%``: the ensemble's orders by grade."""
    return ", ".join(f"{v} {f:.0%}" for v, f in a.fractions().items())


def matrix_sentences(acr: list[ClaimAcross], orders: int) -> list[str]:
    """What the claims x readings matrix shows, in numbers."""
    out = []
    for reading in READINGS:
        c = Counter(a.readings.get(reading, UNTESTED) for a in acr)
        out.append(f"Under {reading}: " + _counts(c) + f" (of {len(acr)} claims).")
    c = Counter(a.ensemble_verdict for a in acr)
    fr = np.array([a.fraction_holds for a in acr], float)
    fr = fr[~np.isnan(fr)]
    if fr.size:
        out.append(f"Under {orders} fixed random orders per scenario: " + _counts(c)
                   + f"; a claim holds under a median {np.median(fr):.0%} "
                   f"of the orders (from {fr.min():.0%} to {fr.max():.0%}).")
    flips = [a for a in acr if a.readings.get("leaf") == HOLDS and a.ensemble and a.ensemble_verdict != HOLDS]
    if flips:
        # grouped by the ensemble's verdict: "partly holds" is not "does not hold"
        groups = []
        for v in VERDICTS:
            these = [a for a in flips if a.ensemble_verdict == v]
            if these:
                groups.append(f"{counted(len(these), v)}: " + ", ".join(
                    f"{a.claim} (holds under {fmt(a.fraction_holds, '.0%')} of the orders)" for a in these))
        held = sum(a.readings.get("leaf") == HOLDS for a in acr)
        those = "claim that holds" if held == 1 else "claims that hold"
        out.append(f"Of the {held} {those} under leaf, under the fixed orders taken together "
                   + "; ".join(groups) + ".")
    return out


def multiplicity(verdicts: list[Verdict], level: float = S.ALPHA) -> dict:
    """How the supported parts of one context fare under Benjamini-Hochberg
    across all claims: counts, and the supported parts that do not survive."""
    tested = [(v, k, t) for v in verdicts for k, t in v.tests.items() if t.get("q") is not None]
    supported = [(v, k, t) for v, k, t in tested if v.parts[k] == SUPPORTED]
    lost = [(v, k, t) for v, k, t in supported if t["q"] >= level]
    return {"tests": len(tested), "supported": len(supported), "survive": len(supported) - len(lost),
            "lost": [f"{v.claim} ({k}, q = {t['q']:.2g}{', by absence of evidence' if t.get('absence') else ''})"
                     for v, k, t in lost]}


def multiplicity_sentence(reading: str, m: dict, level: float = S.ALPHA) -> str:
    """The sentence on how many supported parts survive the false-discovery correction."""
    text = (f"Under {reading}, {m['survive']} of the {m['supported']} supported parts survive "
            f"Benjamini-Hochberg at q < {level:g} across all {m['tests']} part tests of the {len(CLAIMS)} claims")
    return text + (": every one." if not m["lost"] else "; those that do not: " + ", ".join(m["lost"]) + ".")


def absence_sentence(reading: str, verdicts: list[Verdict]) -> str:
    """The claims whose grade is decided by absence of evidence (or at a boundary) in one reading."""
    these = [v for v in verdicts if v.absence]
    if not these:
        return f"Under {reading}, no claim's grade rests on absence of evidence."
    return (f"Under {reading}, {len(these)} of {len(verdicts)} grades rest on absence of evidence (a test that "
            "did not reject, or a boundary of a parameter's range): " + ", ".join(
                f"{v.claim} ({v.verdict}; " + ", ".join(
                    k for k, t in v.tests.items() if t.get("absence") or "boundary" in t.get("note", "")) + ")"
                for v in these) + ".")


def advantage_sentence(adv: pd.DataFrame) -> str:
    """rvb's advantage under leaf, shuffled and across the fixed orders, per scenario."""
    parts = []
    for s, g in adv.groupby("scenario"):
        by = dict(zip(g.context, g.advantage))
        fixed = g[g.context.str.startswith("fixed:")].advantage.to_numpy()
        leaf = by.get("leaf/coarse", by.get("leaf", float("nan")))
        text = f"{s}: leaf {fmt(leaf, '+.3f')}, shuffled {fmt(by.get('shuffled', float('nan')), '+.3f')}"
        if fixed.size:
            text += (f", fixed orders median {np.median(fixed):+.3f} (from {fixed.min():+.3f} to {fixed.max():+.3f}; "
                     f"positive in {int((fixed > 0).sum())} of {fixed.size})")
        parts.append(text)
    return ("rvb's completion rate minus exploring's, averaged over robot counts: " + "; ".join(parts) + "."
            if parts else "")
