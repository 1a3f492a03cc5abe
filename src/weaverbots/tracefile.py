"""The trace file format (JSON), written by ``weaverbots simulate --trace FILE``.

One JSON object::

    {
      "format": "weaverbots-trace", "version": 1,
      "params": {...every parameter...}, "seed": 0, "trial": 0,
      "state_units": [...as laid out...],
      "result": {"success": true, "time": 110, "finished_at": 7, ...},
      "steps": T, "robots": R, "objects": N,
      "state":  ["SSF--", ...],     # one string per step, one letter per robot:
                                    # '-' off, S, F, W, B (end of the step)
      "timer":  [[1, 1, 0, ...], ...],   # per step, per robot
      "target": [[-1, 3, ...], ...],     # per step, per robot; -1 none
      "occupancy": [[0, 1, ...], ...],   # per step, per object: N_i
      "value":  [[0.0, 4.0, ...], ...],  # per step, per object: V_i = U_i N_i
      "decisions": [[t, robot, target], ...]
    }

Row ``t`` is the situation at the end of step ``t``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._io import atomic_write_text
from .engines.reference import Trace
from .errors import WeaverbotsError
from .model import STATE_LETTERS, TrialResult
from .params import Params

FORMAT = "weaverbots-trace"
VERSION = 1


def trace_to_dict(trace: Trace) -> dict:
    res = trace.result
    return {
        "format": FORMAT,
        "version": VERSION,
        "params": trace.params.to_dict(),
        "seed": trace.seed,
        "trial": trace.trial,
        "state_units": trace.state_units.tolist(),
        "result": res.to_dict() if res else None,
        "steps": int(trace.steps),
        "robots": int(trace.state.shape[1]),
        "objects": int(trace.state_units.size),
        "state": ["".join(STATE_LETTERS[c] for c in row) for row in trace.state],
        "timer": trace.timer.tolist(),
        "target": trace.target.tolist(),
        "occupancy": trace.occupancy.tolist(),
        "value": trace.value.tolist(),
        "decisions": [list(d) for d in trace.decisions],
    }


def write_trace(trace: Trace, path: str | Path) -> Path:
    """Write ``trace`` as JSON, atomically."""
    return atomic_write_text(path, json.dumps(trace_to_dict(trace), separators=(",", ":")), field="trace")


def read_trace(path: str | Path) -> Trace:
    """Read a trace file back into a :class:`Trace`."""
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise WeaverbotsError(f"trace: cannot read {str(path)!r}: {exc}") from None
    if d.get("format") != FORMAT:
        raise WeaverbotsError(f"trace: {str(path)!r} is not a weaverbots trace file")
    letters = {c: i for i, c in enumerate(STATE_LETTERS)}
    params = Params.from_mapping(d["params"])
    r = d["result"]
    units = np.asarray(d["state_units"], dtype=np.float64)
    result = TrialResult(r["success"], r["time"], -1 if r["finished_at"] is None else r["finished_at"],
                         tuple(units.tolist()))
    R, N = d["robots"], d["objects"]
    return Trace(
        params=params,
        state_units=units,
        state=np.asarray([[letters[c] for c in row] for row in d["state"]], dtype=np.uint8).reshape(-1, R),
        timer=np.asarray(d["timer"], dtype=np.int32).reshape(-1, R),
        target=np.asarray(d["target"], dtype=np.int32).reshape(-1, R),
        occupancy=np.asarray(d["occupancy"], dtype=np.int32).reshape(-1, N),
        value=np.asarray(d["value"], dtype=np.float64).reshape(-1, N),
        decisions=[tuple(x) for x in d["decisions"]],
        result=result,
        seed=d.get("seed"),
        trial=d.get("trial", 0),
    )
