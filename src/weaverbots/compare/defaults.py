"""How the new rules' defaults were chosen: a small grid on the tuning environments only.

Each rule parameter is shared by the rules that use it, so each is chosen on
one rule: ``tune_step`` on ``rvb-selftune``, ``fail_growth`` on
``rvb-failures``, ``wait_base`` and ``wait_gamma`` on ``rvb-wait``
(``rvb-adaptive`` and ``exploring-wait`` then use those). The score of a
candidate is its mean completion rate over :func:`.environments.selection`
(s1-s4 under ``leaf`` and under random orders of other layout seeds than the
study's, at 8, 12 and 16 robots). The candidates not distinguishable from
the best (mean rates within two standard errors of their difference) tie;
among them the current default stays if it is one (a parameter at its default
is left out of a point's seed, so its trials change with the default: a
choice that moved on such noise would move back and forth), else the shortest
restricted mean time (failures counted at the time limit) wins. The held-out
generated scenarios are not used. ``wait_gamma = 0`` is scored but not
eligible (:data:`INELIGIBLE`): it would turn the rule's defining feature off.

Run ``python -m weaverbots.compare.defaults`` to print the table the
defaults in :class:`weaverbots.params.Params` come from (``docs/adaptive.md``
shows it): ``tune_step = 1``, ``fail_growth = 0.5``, ``wait_base = 0.05``,
``wait_gamma = 0.25``.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from ..experiments import run_sweep
from ..params import defaults as _defaults
from ..statistics import restricted_moments
from .environments import selection

#: Seed of the selection's trials (the study uses another).
SELECTION_SEED = 1401
TRIALS = 300

GRID = {
    "rvb-selftune": {"tune_step": [0.1, 0.25, 0.5, 1.0]},
    "rvb-failures": {"fail_growth": [0.25, 0.5, 1.0, 2.0]},
    "rvb-wait": {"wait_base": [0.03, 0.05, 0.1, 0.15, 0.25, 0.5, 1.0], "wait_gamma": [0.0, 0.25, 0.5, 1.0]},
}
DEFAULTS = _defaults()

#: Settings scored (for the record) but not eligible: ``wait_gamma = 0`` turns
#: the wait's dependence on the scan off, leaving a shorter fixed wait.
INELIGIBLE = {"wait_gamma": 0.0}


def candidates():
    """(rule, settings) for every grid point; first rvb at its defaults, for reference."""
    yield "rvb", {}
    for rule, grid in GRID.items():
        names = list(grid)
        for combo in itertools.product(*(grid[n] for n in names)):
            yield rule, dict(zip(names, combo))


def choose(trials: int = TRIALS, seed: int = SELECTION_SEED, workers: int | None = None) -> pd.DataFrame:
    """Every candidate's mean rate and restricted time over the selection; the chosen ones marked."""
    envs = selection()
    cands = list(candidates())
    points = [(env.label, env.params(rule, **sets)) for rule, sets in cands for env in envs]
    df = run_sweep(points, trials, seed, workers=workers)
    rows = []
    for c, (rule, sets) in enumerate(cands):
        part = df.iloc[c * len(envs):(c + 1) * len(envs)]
        rtime = [restricted_moments(r.successes, r.trials, r.time_mean if r.successes else 0.0,
                                    r.time_std if r.successes > 1 else 0.0, r.time_limit)[0]
                 for r in part.itertuples()]
        p = part["completion_rate"].to_numpy()
        se = float(np.sqrt((p * (1 - p) / part["trials"].to_numpy()).sum()) / len(p))
        rows.append({"rule": rule, **{k: sets.get(k) for k in ("tune_step", "fail_growth", "wait_base",
                                                               "wait_gamma")},
                     "rate": float(p.mean()), "se": se,
                     "restricted_time": float(sum(rtime) / len(rtime))})
    table = pd.DataFrame(rows)
    table["chosen"] = False
    eligible = pd.Series(True, index=table.index)
    for name, value in INELIGIBLE.items():
        eligible &= table[name] != value
    for rule in GRID:
        sub = table[(table["rule"] == rule) & eligible]
        top = sub.loc[sub["rate"].idxmax()]
        near = sub[sub["rate"] >= top["rate"] - 2 * np.sqrt(top["se"] ** 2 + sub["se"] ** 2)]
        current = near[np.logical_and.reduce([near[k] == DEFAULTS[k] for k in GRID[rule]])]
        table.loc[(current if len(current) else near)["restricted_time"].idxmin(), "chosen"] = True
    return table


if __name__ == "__main__":  # pragma: no cover - the documented command
    print(choose().to_string(index=False))
