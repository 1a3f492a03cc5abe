"""Noise-aware answers: the top candidates re-evaluated on fresh trials.

The best of many noisy evaluations is biased upward (the winner's curse): the
candidate that looks best after 40 evaluations of 500 trials is partly the
one whose trials were luckiest. So the top ``top`` distinct candidates (by
the first objective; with several objectives, the tuning Pareto front, best
first by the first objective) are evaluated again with ``trials`` trials each
on the root seed :func:`~weaverbots.tuning.study.confirm_seed` ``(seed)``,
trials the study never saw. A results store holds one seed and one trial
count, so these points live in a store of their own (``OUT/confirm``).

The best is the candidate with the best confirmed value of the first
objective, reported with its 95% interval (Wilson for a rate, normal for a
time). Each other candidate is tested against it: two-sided Fisher's exact
test on the pooled successes for ``rate``, a two-sided z-test on the
difference of the means (each with its standard error from its own trials)
for the time objectives; the p-values are adjusted for the ``top - 1``
comparisons by Holm's method (statsmodels). A candidate whose adjusted
p-value is at least ``level`` (0.05) is *not distinguishable* from the best.
A candidate the test cannot be computed for (a time objective whose standard
error is undefined: fewer than two successes, at the candidate or at the
best) is *not tested*: neither worse nor indistinguishable, and left out of
Holm's family. Each row's ``verdict`` is one of :data:`VERDICTS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from .objectives import Estimate, Objective
from .study import Tuner, confirm_seed, evaluate

#: Family-wise error rate of the comparisons with the best.
LEVEL = 0.05
#: A confirmed candidate's verdict against the best.
VERDICTS = ("best", "not distinguishable", "worse", "not tested")
#: Why a candidate can be "not tested" (a time with fewer than two successes has no standard error).
NOT_TESTED_WHY = "no standard error of the time: fewer than two successes"


def select(tuner: Tuner, top: int, budget: int | None = None) -> list[dict[str, Any]]:
    """The candidates to confirm: up to ``top`` distinct parameter sets, best first.

    With one objective, by its tuning value; with several, the non-dominated
    trials (the tuning Pareto front), ordered by the first objective. Only
    the first ``budget`` trials count (a rerun with a smaller budget than
    recorded answers for that budget).
    """
    objs = tuner.spec.objectives
    done = [t for t in tuner.recorded() if t.values is not None and (budget is None or t.number < budget)]
    seen: set[str] = set()
    distinct = []
    # Best first by the first objective; ties by trial number (stable, deterministic).
    for t in sorted(done, key=lambda t: (-objs[0].sign() * t.values[0], t.number)):
        key = repr(sorted(t.params.items()))
        if key not in seen:
            seen.add(key)
            distinct.append(t)
    if len(objs) > 1:
        distinct = [t for t in distinct if not any(_dominates(u.values, t.values, objs) for u in distinct)]
    return [{"number": t.number, "values": dict(t.params), "tuned": list(t.values)} for t in distinct[:top]]


def _dominates(a: Sequence[float], b: Sequence[float], objs: Sequence[Objective]) -> bool:
    """``a`` at least as good as ``b`` everywhere and better somewhere."""
    no_worse = all(not o.better(y, x) for o, x, y in zip(objs, a, b))
    return no_worse and any(o.better(x, y) for o, x, y in zip(objs, a, b))


def compare(objective: Objective, best: Estimate, other: Estimate) -> float:
    """Two-sided p-value of "``other`` equals ``best``" (see the module docstring)."""
    if objective.name == "rate":
        from scipy.stats import fisher_exact

        table = [[best.successes, best.trials - best.successes],
                 [other.successes, other.trials - other.successes]]
        return float(fisher_exact(table).pvalue)
    if not (math.isfinite(best.se) and math.isfinite(other.se)):
        return math.nan
    se = math.hypot(best.se, other.se)
    if se == 0.0:
        return 1.0 if best.value == other.value else 0.0
    from scipy.stats import norm

    return float(2 * norm.sf(abs(best.value - other.value) / se))


@dataclass
class Confirmation:
    """The confirmed candidates of one study (see :func:`confirm`).

    Attributes
    ----------
    table : pandas.DataFrame
        One row per candidate: trial ``number``, the tuned values, each
        objective's tuning value and confirmed value with interval, the raw and
        Holm-adjusted p-value against the best, ``indistinguishable``,
        ``best``, ``verdict`` (one of :data:`VERDICTS`) and ``pareto``
        (non-dominated on the confirmed values).
    trials, seed : int
        Trials per confirmation point and their root seed.
    """

    table: Any
    trials: int
    seed: int

    @property
    def best(self) -> dict[str, Any]:
        return self.table[self.table.best].iloc[0].to_dict()


def confirm(tuners: Sequence[Tuner], top: int = 5, trials: int = 2000, *, store=None,
            workers: int | None = None, scheduler: Any = None, engine: str | None = None,
            command: Any = None, level: float = LEVEL, budget: int | None = None) -> list[Confirmation]:
    """Re-evaluate each study's top candidates on fresh trials, all in one sweep.

    The tuners must share their root seed (the confirmation seed derives from it).
    """
    import pandas as pd
    from statsmodels.stats.multitest import multipletests

    if not tuners:
        return []
    seed = confirm_seed(tuners[0].spec.seed)
    picks = [select(t, top, budget) for t in tuners]
    lists = [[t.spec.points(c["values"]) for c in cands] for t, cands in zip(tuners, picks)]
    flat = [pts for one in lists for pts in one]
    rows = evaluate(flat, trials, seed, store=store, workers=workers, scheduler=scheduler, engine=engine,
                    command=command)
    out = []
    k = 0
    for t, cands in zip(tuners, picks):
        objs = t.spec.objectives
        ests = []
        for _ in cands:
            ests.append([o.estimate(rows[k]) for o in objs])
            k += 1
        if not cands:
            out.append(Confirmation(pd.DataFrame(), trials, seed))
            continue
        first = objs[0]
        finite = [i for i, e in enumerate(ests) if math.isfinite(e[0].value)]
        order = sorted(finite, key=lambda i: (-first.sign() * ests[i][0].value, cands[i]["number"]))
        b = order[0] if order else 0
        others = [i for i in range(len(cands)) if i != b]
        raw = {i: compare(first, ests[b][0], ests[i][0]) for i in others}
        testable = [i for i in others if math.isfinite(raw[i])]
        adj = {}
        if testable:
            adj = dict(zip(testable, multipletests([raw[i] for i in testable], alpha=level, method="holm")[1]))
        recs = []
        for i, (c, e) in enumerate(zip(cands, ests)):
            r: dict[str, Any] = {"number": c["number"], **c["values"]}
            for j, o in enumerate(objs):
                r[f"{o.name}_tuned"] = c["tuned"][j]
                r[o.name] = e[j].value
                r[f"{o.name}_low"] = e[j].low
                r[f"{o.name}_high"] = e[j].high
            r["p"] = math.nan if i == b else raw[i]
            r["p_holm"] = math.nan if i == b else adj.get(i, math.nan)
            r["best"] = i == b
            r["indistinguishable"] = i == b or (i in adj and adj[i] >= level)
            r["verdict"] = ("best" if i == b else "not tested" if i not in adj
                            else "not distinguishable" if adj[i] >= level else "worse")
            r["pareto"] = not any(_dominates([x.value for x in ests[u]], [x.value for x in e], objs)
                                  for u in range(len(cands)) if u != i)
            recs.append(r)
        table = pd.DataFrame(recs)
        table = table.iloc[[b] + [i for i in order if i != b] + [i for i in range(len(cands)) if i not in order]]
        out.append(Confirmation(table.reset_index(drop=True), trials, seed))
    return out
