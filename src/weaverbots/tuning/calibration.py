"""Calibration of the reconstruction: the settings under which the most of the paper's claims hold.

MODEL.md reconstructs many settings the paper leaves unstated; the
reproduction's provenance table (:func:`weaverbots.reproduce.provenance.sources`)
marks which. This search tunes those of them that are model parameters, each
within a plausible range (:data:`PLAUSIBLE`), plus the model's named variants,
for the most claims holding under the paper's own reading of the layout:
objects in random order (the ``fixed`` layout: one random order per point,
``layout_seed`` 1..``orders``).

* Score of a candidate: the reproduction's score of its statistical
  verdicts (:func:`weaverbots.reproduce.claim_score`: claims that hold, plus
  half of each that partly holds; an inconclusive claim scores nothing, as
  one that does not hold, from :func:`weaverbots.reproduce.evaluate_claims` on
  its coarse plan), averaged over the ``orders`` random orders. The
  reproduction and tuning are sibling layers that do not import each other,
  so the scoring comes in as a hook,
  ``evaluate(overrides, seed, trials, layout_seed) -> (score, {claim: verdict})``,
  which :mod:`weaverbots.calibrate` builds from the reproduction, as it passes
  the provenance table's reconstructed parameters.
* Search: Optuna TPE, asked and recorded as in :mod:`.study` (batches, a
  sampler seeded per trial, a SQLite record), so a killed run resumes with
  the same answer. Evaluations are not points of a results store (the
  verdicts need the whole study's points per candidate); a rerun recomputes
  only the evaluations that were not recorded.
* Choosing, on selection data only: the best of many noisy evaluations is
  biased upward, so the top ``confirm_top`` candidates of the search (and
  MODEL.md's defaults, for comparison) are scored again on the *selection*
  seed (:func:`select_seed`) and orders (``layout_seed`` ``orders + 1`` ..
  ``2 * orders``), with ``confirm_trials`` trials per point; the best is the
  candidate with the highest selection score.
* Confirming, on data that played no part in choosing: the best and the
  defaults are scored once more on a fresh root seed
  (:func:`~weaverbots.tuning.study.confirm_seed`) and fresh orders
  (``2 * orders + 1`` .. ``3 * orders``). The report shows the search, the
  selection and the confirmation scores; only the last is an unbiased
  estimate of what the best makes hold.

The report says which claims the best makes hold that the defaults do not
(on the confirmation), which claims no evaluated setting made hold in any
order, and how far the best lies from MODEL.md's defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from ..errors import ParameterError
from ..params import defaults
from .objectives import Estimate, Objective
from .run import claim_study, json_text, open_study
from .space import Dimension, parse_space
from .study import Tuner, confirm_seed, derived_seed, open_storage

#: Plausible ranges of the reconstructed settings: around MODEL.md's default,
#: wide enough to change the dynamics, never past what the paper's words
#: exclude (KeBase in (0, 180]; 3 robots finish a task, so capacity >= 3).
PLAUSIBLE = {
    "capacity": "capacity=3..6",
    "s_time": "s_time=1..4",
    "f_time": "f_time=1..6",
    "w_time": "w_time=60..300",
    "b_time": "b_time=1..6",
    "release_interval": "release_interval=0..20",
    "time_limit": "time_limit=400..1000",
    "alpha": "alpha=0.5..2",
    "ke_base": "ke_base=20..180",
    "reset_wait": "reset_wait=false,true",
    "rvb_on_equal": "rvb_on_equal=false,true",
}
OUTPUTS = ("calibration.json", "calibration.md", "candidates.csv")


def reconstructed_parameters(sources: Sequence[Any]) -> list[str]:
    """The model parameters a provenance table marks as reconstructed, in its order.

    ``sources`` are rows with ``name`` (one or more names, ``"s_time, f_time"``,
    maybe with a remark in parentheses) and ``stated`` (False: reconstructed),
    as :func:`weaverbots.reproduce.provenance.sources` gives them.
    """
    from ..params import names

    out: list[str] = []
    for s in sources:
        if s.stated:
            continue
        for part in s.name.split(","):
            name = part.split("(")[0].strip()
            if name in names() and name not in out:
                out.append(name)
    return out


def space(parameters: Sequence[str]) -> tuple[Dimension, ...]:
    """The calibration's search space: each of ``parameters`` that has a plausible range."""
    return parse_space([PLAUSIBLE[n] for n in parameters if n in PLAUSIBLE])


def _claims_estimate(rows) -> Estimate:
    scores = [float(r["score"]) for r in rows]
    n = len(scores)
    mean = sum(scores) / n
    sd = math.sqrt(sum((s - mean) ** 2 for s in scores) / (n - 1)) if n > 1 else math.nan
    se = sd / math.sqrt(n) if n > 1 else math.nan
    return Estimate(mean, se, mean - 1.96 * se if n > 1 else math.nan, mean + 1.96 * se if n > 1 else math.nan,
                    0, n)


CLAIMS_OBJECTIVE = Objective("claims", "maximize", "claims holding (partly: 1/2)", _claims_estimate)


@dataclass(frozen=True)
class CalibrationSpec:
    """A calibration study (the interface :class:`~weaverbots.tuning.study.Tuner` needs)."""

    space: tuple[Dimension, ...]
    trials: int
    seed: int
    orders: int
    batch: int = 4
    objectives: tuple[Objective, ...] = (CLAIMS_OBJECTIVE,)

    def distributions(self) -> dict:
        return {d.name: d.distribution() for d in self.space}

    def points(self, values):  # a candidate is its overrides; the reproduction builds the points
        return [dict(values)]

    def record(self) -> dict[str, Any]:
        return {"scheme": 1, "kind": "calibration", "space": [d.to_dict() for d in self.space],
                "objectives": ["claims"], "trials": self.trials, "seed": self.seed, "orders": self.orders,
                "batch": self.batch}


def score(evaluate: Callable, overrides: dict[str, Any], seed: int, trials: int,
          layout_seeds: Sequence[int]) -> list[dict[str, Any]]:
    """One candidate scored in each random order: ``[{"score", "layout_seed", "verdicts"}]``."""
    out = []
    for ls in layout_seeds:
        value, verdicts = evaluate(dict(overrides), seed, trials, ls)
        out.append({"score": float(value), "layout_seed": ls, "verdicts": dict(verdicts)})
    return out


def select_seed(seed: int) -> int:
    """The root seed the top candidates are scored again on, to choose the best
    (neither the search's seed nor the confirmation's)."""
    return derived_seed("calibration-select", seed)


def _holds_in_all(rows) -> list[str]:
    return sorted(c for c in rows[0]["verdicts"] if all(r["verdicts"][c] == "holds" for r in rows)) if rows else []


def _held(rows_list) -> tuple[set, set]:
    """The claims evaluated, and those that held, in any order of any of ``rows_list``."""
    every = {c for rows in rows_list for vs in rows for c in vs}
    held = {c for rows in rows_list for vs in rows for c, v in vs.items() if v == "holds"}
    return every, held


@dataclass
class CalibrationResult:
    """What the calibration found (see :func:`calibrate`)."""

    candidates: Any  #: DataFrame: the defaults and the top candidates with their search, selection and confirmation scores
    best: dict
    gained: list  #: claims holding (in every fresh order) under the best but not the defaults
    never: list  #: claims that held under no evaluated setting in any order
    distance: dict
    budget: int
    spec: dict
    json: dict = field(default_factory=dict)


def _check_counts(**counts) -> None:
    for name, v in counts.items():
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ParameterError(name, v, "allowed: a positive integer")


def _search(tuner: Tuner, evaluate: Callable, budget: int, seed: int, trials: int, orders: list[int]) -> list:
    """Ask and tell the search's candidates; returns the recorded trials with values."""
    while True:
        batch = tuner.next_batch(budget)
        if not batch:
            break
        for cand in batch:
            rows = score(evaluate, cand.values, seed, trials, orders)
            tuner.tell(cand, rows, extra={"verdicts": [r["verdicts"] for r in rows]})
    return [t for t in tuner.recorded() if t.values is not None]


def _distance(space_: Sequence[Dimension], best: dict, base: dict) -> dict:
    out = {}
    for dim in space_:
        v, b = best.get(dim.name), base[dim.name]
        out[dim.name] = {"default": b, "best": v, "changed": v != b}
        if dim.kind != "categorical":
            out[dim.name]["share_of_range"] = abs(float(v) - float(b)) / (dim.high - dim.low)
    return out


def calibrate(out: str | Path | None, evaluate: Callable, parameters: Sequence[str], budget: int = 40, *,
              trials: int = 100, seed: int = 0, orders: int = 2, confirm_top: int = 3,
              confirm_trials: int = 300) -> CalibrationResult:
    """Search the reconstructed settings for the most claims holding under random orders.

    Parameters
    ----------
    out : path, optional
        Folder of the record (``calibration.sqlite3`` there is the study's
        record), ``calibration.json``, ``calibration.md`` and ``candidates.csv``.
    budget : int
        Candidates evaluated.
    trials, seed, orders : int
        Trials per point of each evaluation, root seed, random orders per candidate.
    confirm_top, confirm_trials : int
        Candidates scored again on the selection seed and orders (the best of
        them is chosen there, then confirmed on a fresh seed and fresh orders),
        and the trials per point of both.
    evaluate : callable
        The scoring hook, ``(overrides, seed, trials, layout_seed) -> (score, {claim: verdict})``.
    parameters : list of str
        The reconstructed parameters to search (those with a range in :data:`PLAUSIBLE`).
    """
    import pandas as pd

    from ..checks import check_seed, check_trials

    _check_counts(budget=budget, orders=orders, confirm_top=confirm_top, confirm_trials=confirm_trials)
    spec = CalibrationSpec(space(parameters), check_trials(trials), check_seed(seed), orders)
    folder = storage = None
    if out is not None:
        study = claim_study(out, "calibration", spec.record(), OUTPUTS)
        folder = study.path
        storage = open_study(study, lambda st: [Tuner(spec, st, "calibration")])
    tuner = Tuner(spec, open_storage(None) if storage is None else storage, "calibration")
    done = _search(tuner, evaluate, budget, seed, trials, list(range(1, orders + 1)))
    from .confirm import select

    dflt = defaults()
    base = {d.name: dflt[d.name] for d in spec.space}
    recs = [{"candidate": "defaults", "number": None, **base, "score_tuned": math.nan}]
    recs += [{"candidate": f"trial {c['number']}", "number": c["number"], **c["values"],
              "score_tuned": next(t.values[0] for t in done if t.number == c["number"])}
             for c in select(tuner, confirm_top)]
    names = [d.name for d in spec.space]
    selection = (select_seed(seed), list(range(orders + 1, 2 * orders + 1)))
    confirmation = (confirm_seed(seed), list(range(2 * orders + 1, 3 * orders + 1)))
    # choose on the selection data: the top candidates and the defaults scored again there
    for r in recs:
        r.update({f"{k}_select": v for k, v in _scored(evaluate, r, names, *selection, confirm_trials).items()})
    cands = [r for r in recs if r["number"] is not None]
    best = max(cands, key=lambda r: (r["score_select"], r["score_tuned"], -r["number"])) if cands else None
    # confirm the choice, and the defaults, on data that played no part in it
    for r in recs:
        r["chosen"] = r is best
        r.update(_scored(evaluate, r, names, *confirmation, confirm_trials) if r is best or r is recs[0]
                 else {"score": math.nan, "scores": [], "holds": [], "verdicts": []})
    every, held = _held([t.user_attrs.get("verdicts", []) for t in done]
                        + [r["verdicts_select"] + r["verdicts"] for r in recs])
    d, best = recs[0], dict(best) if best else {}
    gained = sorted(set(best.get("holds", [])) - set(d["holds"])) if best else []
    lost = sorted(set(d["holds"]) - set(best.get("holds", []))) if best else []
    distance = _distance(spec.space, best, base) if best else {}
    table = pd.DataFrame(recs)
    res = CalibrationResult(table, best, gained, sorted(every - held), distance, budget, spec.record())
    res.json = {"spec": spec.record(), "budget": budget, "claims": len(d["verdicts"][0]) if d["verdicts"] else 0,
                "selection": {"seed": selection[0], "orders": selection[1], "trials": confirm_trials},
                "confirm": {"seed": confirmation[0], "orders": confirmation[1], "trials": confirm_trials},
                "best": best, "defaults": d, "gained": gained, "lost": lost, "never": res.never,
                "distance": distance, "candidates": table.to_dict(orient="records")}
    if folder is not None:
        _write(folder, res)
    return res


def _scored(evaluate: Callable, r: dict, names: list[str], seed: int, orders: list[int], trials: int) -> dict:
    """A candidate's score, per-order scores, claims holding in every order, and verdicts, on one seed and orders."""
    rows = score(evaluate, {n: r[n] for n in names}, seed, trials, orders)
    return {"score": _claims_estimate(rows).value, "scores": [x["score"] for x in rows],
            "holds": _holds_in_all(rows), "verdicts": [x["verdicts"] for x in rows]}


def _write(folder: Path, res: CalibrationResult) -> None:
    from .._io import write_text

    write_text(folder / "candidates.csv", res.candidates.drop(columns=["verdicts", "verdicts_select"])
                      .to_csv(index=False))
    write_text(folder / "calibration.json", json_text(res.json) + "\n")
    write_text(folder / "calibration.md", report(res))


def summary(res: CalibrationResult) -> str:
    """The finding in a sentence or two, computed from the numbers."""
    if not res.best:
        return "No candidate was evaluated."
    d = res.json["defaults"]
    changed = [n for n, v in res.distance.items() if v["changed"]]
    conf, sel = res.json["confirm"], res.json["selection"]
    s = (f"Under random orders, the best reconstruction found ({res.budget} candidates searched, the best of "
         f"the top {len(res.candidates) - 1} chosen on a selection seed and {len(sel['orders'])} selection orders, "
         f"where it scores {res.best['score_select']:.2f} against {d['score_select']:.2f} for the defaults) "
         f"scores {res.best['score']:.2f} of {res.json['claims']} claims (a claim that partly holds counts 1/2; "
         f"inconclusive, nothing) on a fresh seed and {len(conf['orders'])} fresh orders that played no part in "
         f"choosing it ({conf['trials']} trials per point; per order {', '.join(f'{x:g}' for x in res.best['scores'])}), "
         f"against {d['score']:.2f} for MODEL.md's defaults (per order {', '.join(f'{x:g}' for x in d['scores'])}); "
         f"it changes {len(changed)} of {len(res.distance)} settings "
         f"({', '.join(f'{n}={_v(res.best[n])}' for n in changed) or 'none'}). ")
    s += (f"Claims it makes hold in every fresh order that the defaults do not: {', '.join(res.gained)}. "
          if res.gained else "It makes no claim hold in every fresh order that the defaults do not. ")
    s += (f"Claims that held under no evaluated setting in any order, search, selection or confirmation: "
          f"{', '.join(res.never)}." if res.never else "Every claim held under some evaluated setting in some order.")
    return s


def _v(x):
    return str(x).lower() if isinstance(x, bool) else f"{x:.3g}" if isinstance(x, float) else str(x)


def _score(x, xs=None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.2f}" + (f" ({', '.join(f'{s:g}' for s in xs)})" if xs else "")


def report(res: CalibrationResult) -> str:
    """``calibration.md``."""
    names = [d["name"] for d in res.spec["space"]]
    lines = ["# Calibration of the reconstruction under random orders", "", summary(res), "",
             "| candidate | " + " | ".join(names) + " | score (search) | score (selection) | score (confirmation) |",
             "|---|" + "---|" * (len(names) + 3)]
    for r in res.candidates.to_dict(orient="records"):
        label = r["candidate"] + (" (chosen)" if r["chosen"] else "")
        lines.append(f"| {label} | " + " | ".join(_v(r[n]) for n in names)
                     + f" | {_score(r['score_tuned'])} | {_score(r['score_select'], r['scores_select'])}"
                     f" | {_score(r['score'], r['scores'])} |")
    lines += ["", "Search: the study's own seed and orders. Selection: the top candidates scored again, and the "
              "best chosen, on another seed and other orders. Confirmation: the chosen candidate and the defaults "
              "on a third seed and third orders, which played no part in choosing.", "",
              "Distance from MODEL.md's defaults (numeric: share of the searched range):", ""]
    for n, v in res.distance.items():
        extra = f", {v['share_of_range']:.2f} of the range" if "share_of_range" in v else ""
        lines.append(f"- `{n}`: default {_v(v['default'])}, best {_v(v['best'])}{extra}")
    return "\n".join(lines) + "\n"
