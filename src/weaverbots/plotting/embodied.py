"""Figures of the embodied study (:mod:`weaverbots.embodied.study`).

* :func:`curves`: completion rate against robots, one panel per stiffness
  set, each rule embodied (solid, 95% band), discrete (dashed) and under the
  fitted mapping (dotted);
* :func:`differences`: embodied minus discrete, with 95% Newcombe intervals,
  point by point;
* :func:`timings`: the measured trip times against the model's
  ``s_time``, ``f_time`` and ``b_time``.

Each takes the study's plain tables and returns a Figure built without
pyplot; :func:`save` writes PNG and SVG atomically.
"""

from __future__ import annotations

import numpy as np

from ._mpl import figure
from .style import FONT, GRID_COLOR, TAB10
from .tuning import _rc, save

__all__ = ["curves", "differences", "timings", "save"]


def curves(table):
    """Completion rate against robots: embodied (band: 95% Wilson), discrete (dashed), fitted (dotted)."""
    main = table[table["varied"] == ""]
    sets = list(dict.fromkeys(main["set"]))
    rules = list(dict.fromkeys(main["rule"]))
    with _rc():
        fig = figure((3.6 * len(sets) + 0.6, 3.6))
        for k, s in enumerate(sets):
            ax = fig.add_subplot(1, len(sets), k + 1)
            for i, r in enumerate(rules):
                part = main[(main["set"] == s) & (main["rule"] == r)].sort_values("robots")
                x, c = part["robots"].to_numpy(), TAB10[i % len(TAB10)]
                ax.fill_between(x, part["embodied_low"], part["embodied_high"], color=c, alpha=0.15, lw=0)
                ax.plot(x, part["embodied_rate"], "-o", ms=3, color=c, lw=1.4, label=f"{r} embodied")
                ax.plot(x, part["discrete_rate"], "--", color=c, lw=1.0, label=f"{r} discrete")
                ax.plot(x, part["fitted_rate"], ":", color=c, lw=1.0, label=f"{r} fitted")
            ax.set_title(s, fontsize=FONT["title"])
            ax.set_xlabel("robots", fontsize=FONT["label"])
            if k == 0:
                ax.set_ylabel("completion rate", fontsize=FONT["label"])
            ax.set_ylim(-0.02, 1.02)
            ax.tick_params(labelsize=FONT["tick"])
            ax.grid(True, color=GRID_COLOR, lw=0.6)
        handles, labels = ax.get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=FONT["legend"] - 1, loc="lower center", ncol=len(rules),
                   frameon=False)
        fig.tight_layout(rect=(0, 0.16, 1, 1))
    return fig


def differences(table):
    """Embodied minus discrete completion rate at every point, with its 95% Newcombe interval."""
    labels = [f"{r.set} {r.rule} {r.robots}" + (f" {r.varied}" if r.varied else "") for r in table.itertuples()]
    rules = list(dict.fromkeys(table["rule"]))
    colour = {r: TAB10[i % len(TAB10)] for i, r in enumerate(rules)}
    with _rc():
        fig = figure((7.2, 0.13 * len(table) + 1.4))
        ax = fig.add_subplot(1, 1, 1)
        y = np.arange(len(table))
        d = table["difference"].to_numpy()
        err = np.vstack([d - table["difference_low"].to_numpy(), table["difference_high"].to_numpy() - d])
        for r in rules:
            m = (table["rule"] == r).to_numpy()
            ax.errorbar(d[m], y[m], xerr=err[:, m], fmt="o", ms=2.5, color=colour[r], lw=0.8, label=r)
        ax.axvline(0, color="black", lw=0.8)
        ax.set_yticks(y)
        ax.set_yticklabels(labels, fontsize=4.5)
        ax.invert_yaxis()
        ax.set_xlabel("embodied minus discrete completion rate (95% Newcombe interval)", fontsize=FONT["label"])
        ax.tick_params(axis="x", labelsize=FONT["tick"])
        ax.grid(True, axis="x", color=GRID_COLOR, lw=0.6)
        ax.legend(fontsize=FONT["legend"], loc="best")
        fig.tight_layout()
    return fig


def timings(by_point: dict, step_seconds: float, model=(2, 3, 3)):
    """Histograms of the measured scan, trip out (to a grip, turned back) and trip back, in seconds,
    with the model's ``s_time``, ``f_time`` and ``b_time`` (in steps of ``step_seconds``) marked."""
    parts = {"scan": [], "out_grip": [], "out_back": [], "back": []}
    for t in by_point.values():
        for k in parts:
            parts[k] += list(getattr(t, k))
    names = {"scan": "scan (S)", "out_grip": "out, to a grip (F)", "out_back": "out, turned back (F)",
             "back": "back (B)"}
    marks = {"scan": model[0], "out_grip": model[1], "out_back": model[1], "back": model[2]}
    with _rc():
        fig = figure((9.6, 2.8))
        for i, (k, xs) in enumerate(parts.items()):
            ax = fig.add_subplot(1, 4, i + 1)
            if xs:
                ax.hist(xs, bins=30, color=TAB10[i], alpha=0.8)
                ax.axvline(float(np.median(xs)), color="black", lw=1, label=f"median {np.median(xs):.1f} s")
            ax.axvline(marks[k] * step_seconds, color="black", lw=1, ls="--",
                       label=f"model {marks[k]} steps = {marks[k] * step_seconds:g} s")
            ax.set_title(names[k], fontsize=FONT["label"])
            ax.set_xlabel("seconds", fontsize=FONT["label"])
            ax.tick_params(labelsize=FONT["tick"])
            ax.legend(fontsize=FONT["legend"] - 2)
            ax.grid(True, color=GRID_COLOR, lw=0.6)
        fig.tight_layout()
    return fig
