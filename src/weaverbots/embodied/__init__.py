"""The embodied world: W-AntBots on their leaf, in 2-D physics, driven by the model's own rules.

The paper's section 5: robots with two driven wheels that turn on the spot,
grip and lift a sector of a rubber leaf's edge, and see the heights of lifted
sectors with an infra-red sensor. The world is an engine family of its own:

* :mod:`.config`: :class:`EmbodiedParams`, the model's parameters and the
  physical ones (with :data:`~.config.PROVENANCE`); :func:`ideal`, the
  configuration held against the discrete model;
* :mod:`.geometry`: the leaf, its sectors and the room on their edges;
* :mod:`.sensors`: the height sensor's scan and the one sensor-model hook;
* :mod:`.controller`: wheel speeds for every driving robot (NumPy);
* :mod:`.world`: the pymunk space (**the only module of weaverbots that imports pymunk**);
* :mod:`.engine`: the state machine made physical, event by event;
* :mod:`.trace`: a trial's events and frames, for the views;
* :mod:`.validation`: the ideal configuration held against the discrete model;
* :mod:`.timings`, :mod:`.mapping`: trip times measured in the world, and
  the discrete parameters that reproduce its completion curve;
* :mod:`.plan`, :mod:`.study`, :mod:`.report`: ``weaverbots embodied``, the
  section-5 experiment (``docs/embodied.md``).

An embodied point runs wherever a discrete one does: ``engine="embodied"``
in :func:`weaverbots.run_trials` and in sweeps (stored, resumable, on Dask),
registered here with :func:`weaverbots.engines.register_engine`.

Example::

    import weaverbots as wb
    from weaverbots.embodied import EmbodiedParams, run_trial

    p = EmbodiedParams.from_model(wb.load_scenario("s1").params(rule="rvb", robots=12),
                                  state_units=[1] * 6 + [4] * 5 + [8])
    run_trial(p, seed=1)
"""

from __future__ import annotations

from ..engines import register_engine
from .config import PROVENANCE, EmbodiedParams, ideal
from .engine import run_trial, run_trials, trace_trial
from .sensors import Scan, register_sensor

#: The engine name embodied points run under.
ENGINE = "embodied"

register_engine(ENGINE, EmbodiedParams, run_trials)

__all__ = ["ENGINE", "EmbodiedParams", "PROVENANCE", "Scan", "ideal", "register_sensor", "run_trial",
           "run_trials", "trace_trial"]
