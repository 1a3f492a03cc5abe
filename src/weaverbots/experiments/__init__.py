"""Experiments: parameter sweeps with honest statistics, stored point by point.

* :mod:`.grid`: the grid of a sweep, ``itertools.product`` of every listed
  value, expanded to validated points (:func:`expand_grid`, :class:`Grid`).
* :mod:`.runner`: :func:`run_sweep` / :func:`sweep`, one tidy row per point
  (:mod:`weaverbots.results`), reusing and filling a results store
  (:mod:`weaverbots.storage`); rows of another dynamics version are computed
  again (:class:`StaleRowsWarning`).
* :mod:`.keeper`: the store's side of a sweep (opened beside the
  computation, points committed whole, in groups).
* :mod:`.execution`: where the trials run (serial, threads, processes, Dask).

A point's numbers depend only on its parameters and the root seed: not on
what else is in the grid, the number of workers, or how its trials are
split into tasks.

Example::

    from weaverbots.experiments import expand_grid, run_sweep
    from weaverbots.storage import open_store

    points = expand_grid(["s1", "s2", "s3"], ["exploring", "rvb"], "3..20",
                         {"alpha": [0.5, 1.0, 1.5]})          # (scenario, Params) pairs
    df = run_sweep(points, trials=500, seed=0, store="results/")   # reuses what is stored
    df = run_sweep(points, 500, 0, scheduler="tcp://127.0.0.1:8786")  # same numbers, on Dask
    open_store("results/").to_dataframe()                        # everything ever stored there
"""

from .execution import CHUNK_TRIALS, SchedulerError, connect, split_trials
from .grid import Grid, Point, as_points, expand_grid, parse_robots
from ..results import result_row, rows_to_dataframe
from .runner import StaleRowsWarning, SweepPlan, SweepProgress, run_sweep, sweep

__all__ = ["Grid", "Point", "expand_grid", "parse_robots", "as_points", "run_sweep", "sweep",
           "SweepProgress", "SweepPlan", "StaleRowsWarning", "result_row", "rows_to_dataframe", "connect",
           "split_trials", "SchedulerError", "CHUNK_TRIALS"]
