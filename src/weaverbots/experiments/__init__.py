"""Experiments: parameter sweeps with honest statistics, stored point by point.

* :mod:`.grid`: the grid of a sweep, ``itertools.product`` of every listed
  value, expanded to validated points (:func:`expand_grid`, :class:`Grid`).
* :mod:`.runner`: :func:`run_sweep` / :func:`sweep`, one tidy row per point,
  reusing and filling a results store (:mod:`weaverbots.storage`).
* :mod:`.execution`: where the trials run (serial, threads, processes, Dask).

A point's numbers depend only on its parameters and the root seed: not on
what else is in the grid, the number of workers, or how its trials are
split into tasks.
"""

from .execution import CHUNK_TRIALS, SchedulerError, connect, split_trials
from .grid import Grid, Point, as_points, expand_grid, parse_robots
from .runner import SweepProgress, result_row, rows_to_dataframe, run_sweep, sweep

__all__ = ["Grid", "Point", "expand_grid", "parse_robots", "as_points", "run_sweep", "sweep",
           "SweepProgress", "result_row", "rows_to_dataframe", "connect", "split_trials",
           "SchedulerError", "CHUNK_TRIALS"]
