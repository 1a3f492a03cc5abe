"""The yardstick: rvb tuned for each environment (TPE, confirmed on fresh trials)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Sequence

from .._io import write_text
from .environments import Environment
from .plan import SPACE, ComparePlan


def tune_environment(env: Environment, plan: ComparePlan, seed: int, workers: int | None = None,
                     engine: str | None = None) -> dict:
    """rvb's best ``alpha`` and ``ke_base`` for one environment (TPE, then confirmed on fresh trials)."""
    from ..engines import run_point
    from ..tuning import confirm_seed, tune

    sets = {"layout": env.layout}
    if env.layout == "fixed":
        sets["layout_seed"] = env.layout_seed
    res = tune(env.scenario, "rvb", env.robots, list(SPACE), sets=sets, budget=plan.tune_budget,
               trials=plan.tune_trials, seed=seed, confirm_top=plan.confirm_top,
               confirm_trials=plan.confirm_trials, figures=False, workers=workers, engine=engine)
    # the defaults are a candidate too: a short search may miss them, and a
    # yardstick worse than the defaults would flatter every rule
    default = run_point(env.params("rvb"), plan.confirm_trials, confirm_seed(seed), workers=workers,
                        **({} if engine is None else {"engine": engine}))
    if default.completion_rate > float(res.best["rate"]):
        return {"alpha": 1.0, "ke_base": 180.0, "rate_confirmed": float(default.completion_rate),
                "from": "defaults"}
    return {"alpha": float(res.best["alpha"]), "ke_base": float(res.best["ke_base"]),
            "rate_confirmed": float(res.best["rate"]), "from": "search"}


def tuned_key(plan: ComparePlan, seed: int) -> dict:
    """What the tuned values depend on: the study's key (its folder's, :mod:`weaverbots.study_folder`)."""
    return json.loads(json.dumps({"plan": asdict(plan), "seed": seed, "space": list(SPACE),
                                  "candidates": "search and defaults"}))


#: What an environment's entry of ``tuned.json`` holds.
_ENTRY = {"alpha": float, "ke_base": float, "rate_confirmed": float, "from": str}


def saved_tuned(path: Path) -> tuple[dict, dict] | None:
    """``(key, tuned)`` as ``tuned.json`` holds them, or None when there is none.

    A file that is not as compare wrote it (not JSON, truncated, another
    shape) is a warning, and None: the tuning is done again and the file
    written anew (the search is deterministic: the same values come back).
    """
    import math
    import numbers
    import warnings

    if not path.is_file():
        return None
    try:
        saved = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(saved, dict) or not isinstance(saved.get("key"), dict) \
                or not isinstance(saved.get("tuned"), dict):
            raise ValueError("not an object with a key and the tuned values")
        for label, entry in saved["tuned"].items():
            ok = isinstance(entry, dict) and all(
                isinstance(entry.get(k), str) if t is str else
                isinstance(entry.get(k), numbers.Real) and not isinstance(entry.get(k), bool)
                and math.isfinite(entry.get(k)) for k, t in _ENTRY.items())
            if not ok:
                raise ValueError(f"the entry of {label!r} is not alpha, ke_base, rate_confirmed and from")
        return saved["key"], saved["tuned"]
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        warnings.warn(f"{str(path)!r} is not as weaverbots compare wrote it ({' '.join(str(exc).split())[:120]}): "
                      "rvb is tuned again and the file written anew", stacklevel=3)
        return None


def tuned_for(envs: Sequence[Environment], plan: ComparePlan, seed: int, folder: Path | None,
              workers: int | None, progress: Callable[[str], None] | None, engine: str | None = None) -> dict:
    """Every environment's tuned rvb, reusing ``tuned.json`` entries of the same plan and seed."""
    path = None if folder is None else folder / "tuned.json"
    key = tuned_key(plan, seed)
    tuned: dict = {}
    saved = None if path is None else saved_tuned(path)
    if saved is not None and saved[0] == key:
        tuned = saved[1]
    for i, env in enumerate(envs):
        if env.label in tuned:
            continue
        if progress:
            progress(f"tuning rvb for {env.label} ({i + 1}/{len(envs)})")
        tuned[env.label] = tune_environment(env, plan, seed + 1 + i, workers, engine)
        if path is not None:  # kept as it goes: an interrupted study resumes here
            write_text(path, json.dumps({"key": key, "tuned": tuned}, indent=1))
    return tuned
