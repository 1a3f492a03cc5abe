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
      "decisions": [[t, robot, target], ...],
      "memory": {"names": ["Ke", "k"],    # only for a rule with memory:
                 "values": [[[48.0, 1.0], ...], ...]}  # per step, per robot, per name
    }

Row ``t`` is the situation at the end of step ``t``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ._io import write_text
from .engines.reference import Trace
from .errors import WeaverbotsError
from .limits import MAX_INT
from .model import STATE_LETTERS, TrialResult
from .params import Params

FORMAT = "weaverbots-trace"
VERSION = 1


def trace_to_dict(trace: Trace) -> dict:
    """A trace as the JSON object of the file format (states as letters, one string per step).

    Parameters
    ----------
    trace : Trace
        A trace recorded by :func:`weaverbots.engines.reference.trace_trial`.
    """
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
        **({} if trace.memory is None else {"memory": memory_table(trace.memory)}),
    }


def memory_table(memory: list) -> dict:
    """A trace's memory (per step, per robot, a dict) as names and a nested list of numbers.

    A number JSON cannot hold (NaN, infinity) is written as null.

    Parameters
    ----------
    memory : list of list of dict
        Per step, per robot, the values its rule's ``display`` names.
    """
    names = list(memory[0][0]) if memory and memory[0] else []
    fin = lambda v: float(v) if np.isfinite(v) else None  # noqa: E731
    return {"names": names, "values": [[[fin(r[n]) for n in names] for r in step] for step in memory]}


def _memory(path, m, T: int, R: int) -> list:
    """The optional ``memory`` entry back as per-step, per-robot dicts, or the first problem."""
    if not isinstance(m, dict) or not isinstance(m.get("names"), list) or "values" not in m:
        raise _bad(path, "'memory'", f"is {_show(m)}, not an object with 'names' and 'values'")
    names = m["names"]
    if not all(isinstance(n, str) for n in names) or len(set(names)) != len(names):
        raise _bad(path, "'memory' 'names'", f"is {_show(names)}, not a list of distinct names")
    values = m["values"]
    if not isinstance(values, list) or len(values) != T:
        got = f"has {len(values)} rows" if isinstance(values, list) else f"is {_show(values)}"
        raise _bad(path, "'memory' 'values'", f"{got}, but 'steps' is {T}")
    out = []
    for t, step in enumerate(values):
        if not isinstance(step, list) or len(step) != R:
            raise _bad(path, f"'memory' 'values' row {t}", f"is {_show(step)}, not {R} robots' entries")
        row = []
        for r, vals in enumerate(step):
            if not isinstance(vals, list) or len(vals) != len(names) or not all(
                    v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in vals):
                raise _bad(path, f"'memory' 'values' row {t} robot {r}", f"is {_show(vals)}, not {len(names)} numbers")
            row.append({n: (float("nan") if v is None else float(v)) for n, v in zip(names, vals)})
        out.append(row)
    return out


def write_trace(trace: Trace, path: str | Path) -> Path:
    """Write ``trace`` as JSON (atomically for a file; ``-``, a pipe or a device in place).

    Parameters
    ----------
    trace : Trace
        The trace to write.
    path : str or Path
        The file, or ``-`` for standard output; a results store's files are refused.
    """
    return write_text(path, json.dumps(trace_to_dict(trace), separators=(",", ":")), field="trace")


_ALLOWED = "allowed: a file written by `weaverbots simulate --trace`"


class TraceFileError(WeaverbotsError):
    """A file that is not a valid trace; the message names the first problem."""


def _bad(path, where: str, problem: str) -> TraceFileError:
    return TraceFileError(f"trace: {str(path)!r} is not a valid trace file: {where} {problem}; {_ALLOWED}")


def _no_constants(name: str):
    raise ValueError(f"{name} is not a number JSON allows")


def _finite(text: str) -> float:
    """A JSON number with a fraction or exponent, refused past the floats (``1e400`` reads as inf)."""
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(f"{text[:40]} is past the largest float")
    return v


def _int64(text: str) -> int:
    """A JSON integer, refused past 64 bits (no count, step or seed of a trace is larger)."""
    v = int(text)
    if not -MAX_INT - 1 <= v <= MAX_INT:
        raise ValueError(f"{text[:40]}{'...' if len(text) > 40 else ''} is past a 64-bit integer")
    return v


def _int(path, where: str, v, low: int | None = None, high: int | None = None, none_ok: bool = False):
    if v is None and none_ok:
        return v
    if isinstance(v, bool) or not isinstance(v, int):
        raise _bad(path, where, f"is {_show(v)}, not an integer")
    if (low is not None and v < low) or (high is not None and v > high):
        span = f"{low}..{high}" if high is not None else f">= {low}"
        raise _bad(path, where, f"is {v}, outside {span}")
    return v


def _show(v) -> str:
    text = json.dumps(v) if not isinstance(v, float) else repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _table(path, d: dict, key: str, rows: int, width: int, kind: str, low=None, high=None) -> np.ndarray:
    """``d[key]`` as a (rows, width) array of ints or finite floats, or the first problem."""
    table = d[key]
    if not isinstance(table, list):
        raise _bad(path, f"{key!r}", f"is {_show(table)}, not a list of rows")
    if len(table) != rows:
        raise _bad(path, f"{key!r}", f"has {len(table)} rows, but 'steps' is {rows}")
    for t, row in enumerate(table):
        if not isinstance(row, list) or len(row) != width:
            got = f"{len(row)} entries" if isinstance(row, list) else _show(row)
            raise _bad(path, f"{key!r} row {t}", f"has {got}, not {width}")
        for i, v in enumerate(row):
            ok = (isinstance(v, int) if kind == "int" else isinstance(v, (int, float))) and not isinstance(v, bool)
            if not ok:
                raise _bad(path, f"{key!r} row {t} entry {i}", f"is {_show(v)}, not {'an integer' if kind == 'int' else 'a number'}")
            if (low is not None and v < low) or (high is not None and v > high):
                raise _bad(path, f"{key!r} row {t} entry {i}", f"is {v}, outside {low}..{high if high is not None else ''}")
    # Every entry is within its bounds (checked above), which fit the array's type.
    return np.asarray(table, dtype=np.int32 if kind == "int" else np.float64).reshape(rows, width)


#: The keys every trace has.
REQUIRED = ("format", "version", "params", "seed", "trial", "state_units", "result", "steps", "robots",
            "objects", "state", "timer", "target", "occupancy", "value", "decisions")


def read_trace(path: str | Path) -> Trace:
    """Read a trace file back into a :class:`Trace`, checking it against the format.

    Parameters
    ----------
    path : str or Path
        A file written by ``weaverbots simulate --trace``.

    Raises
    ------
    TraceFileError
        For a file that cannot be read, is not JSON, or is not a trace: the
        message names the first problem (a missing key, a size that does not
        match, an unknown state letter, a NaN...).
    """
    d = _load(path)
    params = _header(path, d)
    R, N, T = _sizes(path, d, params)
    # In the order of the format, so that the first problem is the one named.
    seed = _int(path, "'seed'", d["seed"], 0, none_ok=True)
    trial = _int(path, "'trial'", d["trial"], 0)
    units = _laid_out_units(path, d, params, N)
    state = _states(path, d["state"], T, R)
    most = 2**31 - 1  # the arrays are int32, as the engine records them
    timer = _table(path, d, "timer", T, R, "int", 0, min(params.time_limit, most))
    target = _table(path, d, "target", T, R, "int", -1, N - 1)
    occupancy = _table(path, d, "occupancy", T, N, "int", 0, min(R, most))
    value = _table(path, d, "value", T, N, "float", 0)
    result = _result(path, d["result"], params, units)
    decisions = _decisions(path, d["decisions"], T, R, N)
    memory = None if "memory" not in d else _memory(path, d["memory"], T, R)
    return Trace(params=params, state_units=units, state=state, timer=timer, target=target, occupancy=occupancy,
                 value=value, decisions=decisions, result=result, seed=seed, trial=trial, memory=memory)


def _load(path) -> dict:
    """The file's JSON object, or why it cannot be one: not a regular file, too big, unreadable, not JSON."""
    from ._io import protect
    from .limits import check_memory

    p = Path(path)
    if p.exists() and not p.is_file():  # a directory, or a device that never ends (/dev/zero)
        raise TraceFileError(f"trace: {str(path)!r} is not a regular file; {_ALLOWED}")
    try:
        size = p.stat().st_size if p.is_file() else 0
        # json holds each number as a Python object: ~20 times the text.
        check_memory("trace", str(path), size * 20, 20, "bytes of trace file")
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise TraceFileError(f"trace: cannot read {str(path)!r}: {getattr(exc, 'strerror', None) or exc}; "
                             f"{_ALLOWED}") from None
    protect(p)
    try:
        d = json.loads(text, parse_constant=_no_constants, parse_float=_finite, parse_int=_int64)
    except (ValueError, RecursionError) as exc:
        raise TraceFileError(f"trace: {str(path)!r} is not JSON ({' '.join(str(exc).split())[:120]}); "
                             f"{_ALLOWED}") from None
    if not isinstance(d, dict):
        raise _bad(path, "the file", f"holds {type(d).__name__ if d is not None else 'null'}, not a JSON object")
    return d


def _header(path, d: dict) -> Params:
    """The format, the keys every trace has, the version, and the parameters."""
    from .errors import ParameterError

    if d.get("format") != FORMAT:
        raise _bad(path, "'format'", f"is {_show(d.get('format'))}, not {FORMAT!r}")
    missing = [k for k in REQUIRED if k not in d]
    if missing:
        raise _bad(path, f"the key {missing[0]!r}", "is missing")
    if d["version"] != VERSION or isinstance(d["version"], bool):
        raise _bad(path, "'version'", f"is {_show(d['version'])}; this weaverbots reads version {VERSION}")
    if not isinstance(d["params"], dict):
        raise _bad(path, "'params'", f"is {_show(d['params'])}, not an object")
    try:
        return Params.from_mapping(d["params"])
    except ParameterError as exc:
        raise _bad(path, "'params'", f"are not valid ({exc})") from None


def _sizes(path, d: dict, params: Params) -> tuple[int, int, int]:
    """Robots, objects and steps, each checked against the parameters."""
    R = _int(path, "'robots'", d["robots"], 1)
    N = _int(path, "'objects'", d["objects"], 1)
    T = _int(path, "'steps'", d["steps"], 0, params.time_limit)
    if R != params.robots:
        raise _bad(path, "'robots'", f"is {R}, but its params have robots={params.robots}")
    if N != params.n_objects:
        raise _bad(path, "'objects'", f"is {N}, but its params have {params.n_objects} state units")
    return R, N, T


def _laid_out_units(path, d: dict, params: Params, N: int) -> np.ndarray:
    """The state units as laid out: the parameters' units in some order."""
    units_list = d["state_units"]
    if not isinstance(units_list, list) or len(units_list) != N:
        raise _bad(path, "'state_units'", f"is {_show(units_list)}, not a list of {N} numbers")
    if sorted(map(_sortable, units_list)) != sorted(map(_sortable, params.state_units)):
        raise _bad(path, "'state_units'", "are not its params' state units in some order")
    return np.asarray(units_list, dtype=np.float64)


def _states(path, states, T: int, R: int) -> np.ndarray:
    """The ``state`` rows (one letter per robot) as state codes."""
    if not isinstance(states, list) or len(states) != T:
        got = f"has {len(states)} rows" if isinstance(states, list) else f"is {_show(states)}"
        raise _bad(path, "'state'", f"{got}, but 'steps' is {T}")
    letters = {c: i for i, c in enumerate(STATE_LETTERS)}
    codes = []
    for t, row in enumerate(states):
        if not isinstance(row, str) or len(row) != R:
            raise _bad(path, f"'state' row {t}", f"is {_show(row)}, not a string of {R} letters")
        try:
            codes.append([letters[c] for c in row])
        except KeyError as exc:
            raise _bad(path, f"'state' row {t}", f"has the letter {exc.args[0]!r}, not one of {' '.join(STATE_LETTERS)}") from None
    return np.asarray(codes, dtype=np.uint8).reshape(T, R)


def _result(path, r, params: Params, units: np.ndarray) -> TrialResult | None:
    """The recorded outcome (null for none)."""
    if r is None:
        return None
    if not isinstance(r, dict):
        raise _bad(path, "'result'", f"is {_show(r)}, not an object or null")
    for key in ("success", "time", "finished_at"):
        if key not in r:
            raise _bad(path, f"'result' key {key!r}", "is missing")
    if not isinstance(r["success"], bool):
        raise _bad(path, "'result' 'success'", f"is {_show(r['success'])}, not true or false")
    time = _int(path, "'result' 'time'", r["time"], 0, params.time_limit, none_ok=True)
    at = _int(path, "'result' 'finished_at'", r["finished_at"], 0, units.size - 1, none_ok=True)
    return TrialResult(r["success"], time, -1 if at is None else at, tuple(units.tolist()))


def _decisions(path, decisions, T: int, R: int, N: int) -> list[tuple]:
    """The ``[step, robot, object]`` entries, each within the trace."""
    if not isinstance(decisions, list):
        raise _bad(path, "'decisions'", f"is {_show(decisions)}, not a list")
    for k, dec in enumerate(decisions):
        if not (isinstance(dec, list) and len(dec) == 3):
            raise _bad(path, f"'decisions' entry {k}", f"is {_show(dec)}, not [step, robot, object]")
        _int(path, f"'decisions' entry {k} step", dec[0], 0, max(T - 1, 0))
        _int(path, f"'decisions' entry {k} robot", dec[1], 0, R - 1)
        _int(path, f"'decisions' entry {k} object", dec[2], 0, N - 1)
    return [tuple(x) for x in decisions]


def _sortable(u) -> float:
    try:
        return float(u)
    except (TypeError, ValueError):
        return float("nan")
