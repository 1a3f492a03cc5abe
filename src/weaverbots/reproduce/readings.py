"""The verdicts across contexts: the claims x readings matrix, the sensitivity
heatmap and the stability across root seeds, each with its sentences.

Every sentence here is built from the verdicts and numbers it describes.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .claims import CLAIMS
from .grades import FAILS, HOLDS, PARTLY, UNTESTED, VERDICTS, Verdict
from .stats import fmt

#: The ensemble of fixed orders gives one verdict when more than this fraction
#: of its orders agree on holds / does not hold / not tested; otherwise "partly
#: holds" (the claim holds under some of the paper's possible orders only).
ENSEMBLE_MAJORITY = 0.5


@dataclass
class ClaimAcross:
    """One claim under every reading, perturbation and seed."""

    claim: str
    readings: dict = field(default_factory=dict)  #: leaf / shuffled -> verdict
    ensemble: dict = field(default_factory=dict)  #: verdict -> number of orders
    ensemble_verdict: str = UNTESTED
    fraction_holds: float = float("nan")
    baseline: str = UNTESTED  #: leaf on the coarse grid
    sensitivity: dict = field(default_factory=dict)  #: "name=value" -> verdict
    seeds: dict = field(default_factory=dict)  #: root seed -> verdict
    stable: bool = True

    def changes(self) -> dict:
        return {k: v for k, v in self.sensitivity.items() if v != self.baseline}

    def sensitivity_sentence(self) -> str:
        ch = self.changes()
        if not self.sensitivity:
            return "No perturbation was run."
        if not ch:
            return f"{self.baseline.capitalize()} under all {len(self.sensitivity)} perturbations."
        return (f"{self.baseline.capitalize()} at the defaults; changes under {len(ch)} of "
                f"{len(self.sensitivity)} perturbations: " + ", ".join(f"{k} ({v})" for k, v in ch.items()) + ".")

    def stability_sentence(self) -> str:
        if len(self.seeds) < 2:
            return "Only one root seed was run."
        if self.stable:
            return f"{self.baseline.capitalize()} at all {len(self.seeds)} root seeds."
        return "Unstable: " + ", ".join(f"{v} at seed {s}" for s, v in self.seeds.items()) + "."


def ensemble_verdict(counts: Counter) -> str:
    """One verdict for an ensemble of orders (see :data:`ENSEMBLE_MAJORITY`)."""
    n = sum(counts.values())
    if not n:
        return UNTESTED
    for v in (HOLDS, FAILS, UNTESTED):
        if counts[v] / n > ENSEMBLE_MAJORITY:
            return v
    return PARTLY


def across(verdicts: dict[str, list[Verdict]], contexts, root_seed: int) -> list[ClaimAcross]:
    """Gather each claim's verdicts over the contexts."""
    kinds = {c.key: c for c in contexts}
    out = []
    for i, claim in enumerate(CLAIMS):
        a = ClaimAcross(claim.id)
        ens = Counter()
        for key, vs in verdicts.items():
            c, v = kinds[key], vs[i].verdict
            if c.kind == "reading":
                a.readings[key] = v
            elif c.kind == "ensemble":
                ens[v] += 1
            elif c.kind == "baseline":
                a.baseline = v
                a.seeds[root_seed] = v
            elif c.kind == "sensitivity":
                a.sensitivity[key.removeprefix("set:")] = v
            elif c.kind == "seed":
                a.seeds[root_seed + c.seed_offset] = v
        a.ensemble = {v: ens[v] for v in VERDICTS if ens[v]}
        a.ensemble_verdict = ensemble_verdict(ens)
        n = sum(ens.values())
        a.fraction_holds = ens[HOLDS] / n if n else float("nan")
        a.seeds = dict(sorted(a.seeds.items()))
        a.stable = len(set(a.seeds.values())) <= 1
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


#: A verdict as the verb of a plural subject ("5 do not hold").
_PLURAL = {HOLDS: "hold", PARTLY: "partly hold", FAILS: "do not hold", UNTESTED: "not tested"}


def counted(n: int, verdict: str) -> str:
    """``n`` claims and their verdict as a grammatical phrase: "1 holds",
    "5 do not hold"."""
    return f"{n} {verdict if n == 1 else _PLURAL[verdict]}"


def _counts(c: Counter) -> str:
    return ", ".join(counted(c[v], v) for v in VERDICTS if c[v])


def matrix_sentences(acr: list[ClaimAcross], orders: int) -> list[str]:
    """What the claims x readings matrix shows, in numbers."""
    out = []
    for reading in ("leaf", "shuffled"):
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
