"""The animated trial view: one standalone HTML file (canvas + inlined JavaScript).

Everything the page needs is inside the file: the style sheet, the script
(``view.js`` beside this module) and the trace as compact little-endian typed
arrays in base64, so it opens offline from disk with no server and no network.
A 100-robot, 1,000-step trial is about 1 MB.

The page exposes ``window.weaverbotsView`` (``setStep``, ``getStep``,
``robotStates``, ``robotPositions``, ``steps``, ...) and a status table whose
rows carry ``data-robot``, ``data-state`` and ``data-target``, so tests (and
users at the console) can drive and read it.
"""

from __future__ import annotations

import base64
import html as _html
import json
import re
from importlib import resources
from pathlib import Path

import numpy as np

from .. import __version__
from .._io import write_text
from . import style
from .trace_view import (LANE_OFFSET, SCAN_RADIUS, WAIT_RADIUS, behaviour_segments, best_objects,
                         completion, memory_columns, outcome_text, slot_spacing, wait_slots)


def _b64(array: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()).decode("ascii")


def _packed(array) -> dict:
    """An integer array as ``{"dtype", "b64"}`` in the smallest of int8/int16/int32 that holds it."""
    a = np.asarray(array)
    lo, hi = (int(a.min()), int(a.max())) if a.size else (0, 0)
    for dtype, (mn, mx) in (("i1", (-128, 127)), ("i2", (-32768, 32767))):
        if mn <= lo and hi <= mx:
            return {"dtype": dtype, "b64": _b64(a, dtype)}
    return {"dtype": "i4", "b64": _b64(a, "i4")}


def player_data(p, steps: int, robots: int, units: list) -> dict:
    """What every trial's page holds alike: its size, the parameters the player reads, the colours."""
    return {
        "format": "weaverbots-view", "version": 1, "weaverbots": __version__,
        "steps": int(steps), "robots": int(robots), "objects": len(units),
        "s_time": p.s_time, "f_time": p.f_time, "w_time": p.w_time, "b_time": p.b_time,
        "n0": p.n0, "capacity": p.capacity, "time_limit": p.time_limit,
        "units": units, "unit_labels": [style.fmt_unit(u) for u in units],
        "unit_colors": style.unit_colors(units) if units else [],
        "robot_colors": style.robot_colors(robots),
        "robot_text": [style.text_on(c) for c in style.robot_colors(robots)],
        "best_color": style.BEST_COLOR, "complete_color": style.COMPLETE_COLOR,
    }


def view_data(trace, scenario: str | None = None) -> dict:
    """The page's data: parameters, colours, completion and the trace's arrays."""
    p = trace.params
    state = np.asarray(trace.state, dtype=np.uint8)
    T, R = state.shape
    units = [float(u) for u in trace.state_units]
    segments = behaviour_segments(trace)
    slots = wait_slots(trace, segments)
    max_slots = int(slots.max()) + 1 if slots.size and slots.max() >= 0 else 1
    done = completion(trace)
    head = f"{scenario} · " if scenario else ""
    return {
        **player_data(p, T, R, units),
        "meta": {
            "title": f"{head}rule {p.rule}, {p.robots} robots, seed {trace.seed}, trial {trace.trial}",
            "params": (f"layout {p.layout} · n0 {p.n0} · capacity {p.capacity} · "
                       f"S/F/W/B {p.s_time}/{p.f_time}/{p.w_time}/{p.b_time} steps · "
                       f"time_limit {p.time_limit}"),
            "outcome": outcome_text(trace),
        },
        "best": best_objects(trace),
        "completion": None if done is None else {
            "step": done.step, "time": done.time, "target": done.target, "robots": list(done.robots)},
        "geometry": {"wait_radius": WAIT_RADIUS, "spacing": slot_spacing(max_slots),
                     "scan_radius": SCAN_RADIUS, "lane_offset": LANE_OFFSET},
        "state": _b64(state, "u1"),
        "target": _packed(trace.target),
        "timer": _packed(trace.timer),
        "slot": _packed(slots),
        "value": _b64(trace.value, "f4"),
        "occupancy": _packed(trace.occupancy),
        "memory": _memory(trace),
    }


def _memory(trace):
    """A memory rule's numbers per step and robot, for the robot table's extra columns (None: no memory)."""
    cols = memory_columns(trace)
    if cols is None:
        return None
    names, values = cols
    return {"names": names, "values": _b64(values, "f4")}


def view_html(trace, scenario: str | None = None, data: dict | None = None) -> str:
    """The standalone HTML page of ``trace`` as a string (``data``: the page's data, if made elsewhere)."""
    pkg = resources.files(__package__)
    template = pkg.joinpath("view.html").read_text(encoding="utf-8")
    script = pkg.joinpath("view.js").read_text(encoding="utf-8")
    data = view_data(trace, scenario) if data is None else data
    # In a <script> element only "</" (and "<!--") can end it early; \u003c is
    # the same character to the JSON parser.
    payload = json.dumps(data, separators=(",", ":")).replace("<", "\\u003c")
    parts = {"TITLE": _html.escape(data["meta"]["title"]), "DATA": payload, "SCRIPT": script}
    # One pass, so text inside a substituted part is never substituted again.
    return re.sub(r"__(TITLE|DATA|SCRIPT)__", lambda m: parts[m.group(1)], template)


def save_html(trace, path: str | Path, scenario: str | None = None, data: dict | None = None) -> Path:
    """Write the animated view of ``trace`` to ``path``, atomically."""
    return write_text(path, view_html(trace, scenario, data), field="out")
