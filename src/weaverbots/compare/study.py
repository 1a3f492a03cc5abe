"""The study: every rule over every environment, against rvb tuned for each environment.

For each environment (:mod:`.environments`) the study runs the paper's four
rules, rvb at its defaults, the adaptive rules at their fixed defaults
(chosen once, on the tuning environments only: :mod:`.defaults`), and
``rvb-tuned``: rvb with the ``alpha`` and ``ke_base`` that
:func:`weaverbots.tuning.tune` finds best for that environment
(:mod:`.tuned`), re-run here on the study's own trials (another root seed
than the tuning's), so the yardstick is not biased upward by the search.

The measures (:mod:`.measures`), the clustered test (:mod:`.stats`), the
findings (:mod:`.findings`) and the report (:mod:`.report`) each have their
module; this one runs the study and writes its folder.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from .._io import write_text
from ..study_folder import StudyFolder, claim
from ..experiments import run_sweep
from ..rules.adaptive import wait_for
from .environments import study_environments
from .findings import headline
from .measures import environment_rows, group_summary
from .plan import NEW_RULES, PAPER_RULES, SHORT, TUNED, ComparePlan
from .report import report
from .tuned import saved_tuned, tuned_for, tuned_key

OUTPUTS = ("results.csv", "summary.csv", "tuned.json", "report.md", "regret.png", "regret.svg",
           "rates.png", "rates.svg")


@dataclass
class CompareResult:
    """The study's tables and its headline.

    Attributes
    ----------
    results : pandas.DataFrame
        One row per (environment, rule).
    summary : pandas.DataFrame
        One row per (group of environments, rule).
    tuned : dict
        The tuned rvb of each environment: its ``alpha``, ``ke_base`` and
        confirmation (what ``tuned.json`` holds).
    headline : list of str
        The findings' sentences, computed from the numbers.
    out : Path or None
        The study's folder.
    figures : list of Path
        The figure files written.
    """

    results: Any
    summary: Any
    tuned: dict
    headline: list = field(default_factory=list)
    out: Path | None = None
    figures: list = field(default_factory=list)


def claim_folder(out: str | Path, plan: ComparePlan, seed: int) -> StudyFolder:
    """Claim ``out`` for the study of ``plan`` and ``seed`` (:func:`weaverbots.study_folder.claim`);
    nothing is written. A folder from before marks is this study's if its ``tuned.json`` says so."""
    study = claim(out, "compare", tuned_key(plan, seed), outputs=OUTPUTS, folders=("store",))
    if study.legacy:
        saved = saved_tuned(study.path / "tuned.json")
        if saved is not None and saved[0] != study.key:
            raise study.other_settings(saved[0])
    return study


def _points(envs, rules, tuned) -> tuple[list, list]:
    """(environment, rule) labels and the points they run, ``rvb-tuned`` and the short-wait control included."""
    labels, points = [], []
    for env in envs:
        for rule in rules:
            labels.append((env, rule))
            points.append((env.label, env.params(rule)))
        labels.append((env, TUNED))
        t = tuned[env.label]
        points.append((env.label, env.params("rvb", alpha=t["alpha"], ke_base=t["ke_base"])))
        if "rvb-wait" in rules:
            labels.append((env, SHORT))
            points.append((env.label, env.params("rvb", w_time=wait_for(1.0, env.params("rvb-wait")))))
    return labels, points


def run_compare(out: str | Path | None, plan: ComparePlan | None = None, *, seed: int = 14,
                rules: Sequence[str] | None = None, workers: int | None = None,
                progress: Callable[[str], None] | None = None, figures: bool = True,
                engine: str | None = None) -> CompareResult:
    """Run the study (see the module docstring); with ``out``, write its folder and resume from it.

    Parameters
    ----------
    out : path or None
        The study's folder: ``store`` (every point), ``tuned.json``,
        ``results.csv``, ``summary.csv``, ``report.md`` and the figures.
    plan : ComparePlan, optional
        What to run (default: the full study; :meth:`ComparePlan.quick` a first look).
    seed : int
        Root seed of the study's trials; tuning uses ``seed + 1 + i`` for
        environment ``i``, so the tuned rvb is re-run on fresh trials.
    rules : sequence of str, optional
        The rules besides ``rvb-tuned`` (default: the paper's four and the adaptive ones).
    workers : int, optional
        Local workers (default: all cores); never changes the numbers.
    progress : callable, optional
        ``progress(message)``, called as each stage begins.
    figures : bool
        Draw the figures into ``out``.
    engine : str, optional
        ``fast`` or ``reference`` (default: the package's default); outcomes are the same.
    """
    plan = plan or ComparePlan()
    asked = None if rules is None else list(dict.fromkeys(rules))
    rules = list(asked) if asked is not None else list(PAPER_RULES + NEW_RULES)  # each once
    if "rvb" not in rules:
        rules.insert(0, "rvb")  # the reference of "better or worse"
    folder = None
    if out is not None:
        folder = claim_folder(out, plan, seed).create()
    envs = study_environments(plan.robots, plan.orders, plan.generated, plan.scenarios)
    tuned = tuned_for(envs, plan, seed, folder, workers, progress, engine)
    labels, points = _points(envs, rules, tuned)
    if progress:
        progress(f"running {len(points)} points of {plan.trials} trials")
    # a tuned rvb that kept the defaults is the rvb point itself: run each point once
    index: dict[str, int] = {}
    unique = []
    for point in points:
        if index.setdefault(point[1].canonical_json(), len(unique)) == len(unique):
            unique.append(point)
    df = run_sweep(unique, plan.trials, seed, store=None if folder is None else folder / "store", workers=workers,
                   engine=engine)
    if len(df) != len(unique):
        raise RuntimeError(f"the sweep returned {len(df)} rows for {len(unique)} points")
    df = df.iloc[[index[p.canonical_json()] for _, p in points]].reset_index(drop=True)
    res = environment_rows(df, labels)
    summary = group_summary(res)
    named = NEW_RULES if asked is None else asked  # the rules a user asked for each get their own sentence
    result = CompareResult(res, summary, tuned, headline(summary, res, named), folder)
    if folder is not None:
        write_text(folder / "results.csv", res.to_csv(index=False))
        write_text(folder / "summary.csv", summary.to_csv(index=False))
        if figures:
            from ..plotting import compare as figs

            result.figures = figs.save(figs.regret(summary), folder, "regret") + \
                figs.save(figs.rates(res), folder, "rates")
        write_text(folder / "report.md", report(result, plan, seed))
    return result
