"""weaverbots: swarms of very simple robots that find and gather at the best of
many objects, communicating only through the traces of their work
(sematectonic stigmergy).

Implements the weaver-ant leaf-curling task generalised to objects of many
difficulty levels (Phan & Russell), the robots' S/F/W/B state machine, the
local, exploring and relative-value-based randomness (rvb) decision rules, and
the Monte Carlo study behind the paper's figures.

Quick start::

    import weaverbots as wb

    p = wb.load_scenario("s3").params(rule="rvb", robots=12)
    wb.run_trial(p, seed=1)            # one trial
    wb.run_point(p, trials=500)        # completion rate, Wilson CI, times
"""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("weaverbots")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"

from .engines import run_point, run_trials
from .engines.reference import Trace, run_trial, trace_trial
from .errors import ParameterError, RuleError, ScenarioError, WeaverbotsError
from .measures import PointMeasures, summarise
from .statistics import wilson_interval
from .model import State, TrialBatch, TrialResult
from .params import Params
from .rules import register_rule, registry as rules
from .rules.plugins import load_plugin
from .scenarios import Scenario, builtin_names, load_scenario

__all__ = [
    "__version__", "Params", "Scenario", "load_scenario", "builtin_names",
    "register_rule", "load_plugin", "rules", "run_trial", "trace_trial", "run_trials", "run_point",
    "Trace", "TrialResult", "TrialBatch", "PointMeasures", "State", "summarise",
    "wilson_interval", "WeaverbotsError", "ParameterError", "RuleError", "ScenarioError",
]
