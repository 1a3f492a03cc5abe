"""How long the embodied robots take for what the model gives a fixed number of steps.

From a trial's events (:mod:`.trace`), robot by robot:

* **scan**: from arriving at the centre (or being released) to choosing (S);
* **turn**: from choosing to starting to drive (F's turn on the spot);
* **out to a grip**: from choosing to gripping (all of F, turn included);
* **out and turned back**: from choosing to turning back (no room, or stuck);
* **back**: from letting go (or turning back) to scanning again (B);

and per trial the turn-backs at a full sector, the trips given up stuck, the
grips and the choices. These are the embodied counterparts of ``s_time``,
``f_time``, ``b_time`` and ``capacity``: the fitted mapping (:mod:`.mapping`)
starts from their medians.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

from . import trace as tr
from .engine import simulate_trial, trial_stream
from .geometry import leaf_of


@dataclass
class Timings:
    """Trip times (seconds) and counts over some trials of some points."""

    scan: list = field(default_factory=list)
    turn: list = field(default_factory=list)
    out_grip: list = field(default_factory=list)
    out_back: list = field(default_factory=list)
    back: list = field(default_factory=list)
    trials: int = 0
    choices: int = 0
    grips: int = 0
    turn_backs: int = 0
    stuck: int = 0
    slots: tuple = ()

    def add(self, events, dt: float) -> None:
        """Add one trial's events (ticks of ``dt`` seconds)."""
        self.trials += 1
        since: dict[int, int] = {}  # robot -> tick its current part began
        chose: dict[int, int] = {}
        state: dict[int, str] = {}
        for e in events:
            r, k, t = e.robot, e.kind, e.tick
            if k in (tr.RELEASE, tr.HOME) or (k == tr.STUCK and state.get(r) == "B"):
                if state.get(r) == "B":
                    self.back.append((t - since[r]) * dt)
                state[r], since[r] = "S", t
            elif k == tr.CHOOSE:
                self.scan.append((t - since[r]) * dt)
                self.choices += 1
                state[r], chose[r] = "F", t
            elif k == tr.DRIVE and state.get(r) == "F" and r in chose and since.get(r, -1) < chose[r]:
                self.turn.append((t - chose[r]) * dt)
                since[r] = t
            elif k == tr.JOIN:
                self.out_grip.append((t - chose[r]) * dt)
                self.grips += 1
                state[r] = "W"
            elif k in (tr.FULL, tr.STUCK) and state.get(r) == "F":
                self.out_back.append((t - chose[r]) * dt)
                self.turn_backs += k == tr.FULL
                self.stuck += k == tr.STUCK
                state[r], since[r] = "B", t
            elif k == tr.GIVE_UP:
                state[r], since[r] = "B", t

    def summary(self, step_seconds: float) -> dict:
        """Medians and quartiles of each part, in seconds and in model steps, and the counts per trial."""
        out = {}
        for name in ("scan", "turn", "out_grip", "out_back", "back"):
            xs = getattr(self, name)
            if xs:
                q = statistics.quantiles(xs, n=4) if len(xs) > 1 else [xs[0]] * 3
                out[name] = {"n": len(xs), "median_s": statistics.median(xs), "q1_s": q[0], "q3_s": q[2],
                             "median_steps": statistics.median(xs) / step_seconds}
            else:
                out[name] = {"n": 0, "median_s": None, "q1_s": None, "q3_s": None, "median_steps": None}
        out["out_all"] = _median(self.out_grip + self.out_back, step_seconds)
        per = max(self.trials, 1)
        out["per_trial"] = {"choices": self.choices / per, "grips": self.grips / per,
                            "turn_backs": self.turn_backs / per, "stuck": self.stuck / per}
        out["turn_back_share"] = self.turn_backs / self.choices if self.choices else None
        out["slots"] = list(self.slots)
        out["trials"] = self.trials
        return out

    def merge(self, other: "Timings") -> "Timings":
        merged = Timings(self.scan + other.scan, self.turn + other.turn, self.out_grip + other.out_grip,
                         self.out_back + other.out_back, self.back + other.back, self.trials + other.trials,
                         self.choices + other.choices, self.grips + other.grips,
                         self.turn_backs + other.turn_backs, self.stuck + other.stuck, self.slots or other.slots)
        return merged


def _median(xs, step_seconds):
    if not xs:
        return {"n": 0, "median_s": None, "median_steps": None}
    m = statistics.median(xs)
    return {"n": len(xs), "median_s": m, "median_steps": m / step_seconds}


def measure(params, trials: int, seed: int) -> Timings:
    """The timings of trials ``0 .. trials - 1`` of an embodied point (the very trials a sweep of it runs)."""
    t = Timings(slots=leaf_of(params).slots)
    for i in range(trials):
        rec = tr.Recorder(None)
        simulate_trial(params, trial_stream(params, seed, i), rec)
        t.add(rec.events, params.dt)
    return t
