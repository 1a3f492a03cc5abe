"""Figures of the robustness study (:mod:`weaverbots.robustness`): the curves and the breaking points.

Both take the study's ``robustness.json`` as a mapping and return a
:class:`matplotlib.figure.Figure` built without pyplot; :func:`save` writes
PNG and SVG atomically (:func:`weaverbots.plotting.tuning.save`).
"""

from __future__ import annotations

import math

import numpy as np

from ._mpl import figure
from .style import FONT, GRID_COLOR, TAB10
from .tuning import _rc, save

__all__ = ["curves", "breaking_points", "save"]

NOT_REACHED = "not reached"


def _ticks(levels) -> list[str]:
    return [f"{v:g}" for v in levels]


def curves(data) -> "object":
    """One panel per imperfection: each rule's completion rate over the levels, with its 95% interval.

    The levels are evenly spaced, ideal first (their scales differ); a rule's
    breaking point is marked with a cross.
    """
    degradations = data["degradations"]
    cols = min(5, len(degradations))
    rows = math.ceil(len(degradations) / cols)
    with _rc():
        fig = figure((2.6 * cols + 0.6, 2.4 * rows + 0.8))
        for j, d in enumerate(degradations):
            ax = fig.add_subplot(rows, cols, j + 1)
            x = np.arange(len(d["levels"]))
            for i, (rule, c) in enumerate(d["rules"].items()):
                color = TAB10[i % len(TAB10)]
                ax.fill_between(x, c["low"], c["high"], color=color, alpha=0.18, lw=0)
                ax.plot(x, c["rates"], "o-", ms=3, lw=1.2, color=color, label=rule)
                if c["breaking_point"] != NOT_REACHED:
                    k = d["levels"].index(c["breaking_point"])
                    ax.plot([k], [c["rates"][k]], "x", ms=8, mew=1.8, color=color)
            ax.set_xticks(x)
            ax.set_xticklabels(_ticks(d["levels"]), fontsize=FONT["tick"] - 1)
            ax.tick_params(labelsize=FONT["tick"] - 1)
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(f"{d['name']}\n({d['parameter']})", fontsize=FONT["label"])
            ax.grid(True, color=GRID_COLOR, lw=0.6)
            if j % cols == 0:
                ax.set_ylabel("completion rate", fontsize=FONT["label"])
        handles, labels = fig.axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=FONT["legend"],
                   frameon=False)
        fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def breaking_points(data) -> "object":
    """Each rule's breaking point under each imperfection, as the level's rank (darker: breaks sooner)."""
    degradations = data["degradations"]
    rules = list(degradations[0]["rules"]) if degradations else []
    grid = np.zeros((len(degradations), len(rules)))
    text = []
    for a, d in enumerate(degradations):
        row = []
        for b, rule in enumerate(rules):
            bp = d["rules"][rule]["breaking_point"]
            worst = len(d["levels"]) - 1
            if bp == NOT_REACHED:
                grid[a, b] = worst + 1
                row.append("not reached")
            else:
                grid[a, b] = d["levels"].index(bp)
                row.append(f"{bp:g}")
        text.append(row)
    with _rc():
        fig = figure((1.6 * len(rules) + 3.2, 0.42 * len(degradations) + 1.4))
        ax = fig.add_subplot(1, 1, 1)
        top = max(len(d["levels"]) for d in degradations) if degradations else 1
        ax.imshow(grid, cmap="RdYlGn", vmin=1, vmax=top, aspect="auto")
        for a in range(len(degradations)):
            for b in range(len(rules)):
                ax.text(b, a, text[a][b], ha="center", va="center", fontsize=FONT["annotation"])
        ax.set_xticks(range(len(rules)))
        ax.set_xticklabels(rules, fontsize=FONT["tick"])
        ax.set_yticks(range(len(degradations)))
        ax.set_yticklabels([f"{d['name']} ({d['parameter']})" for d in degradations], fontsize=FONT["tick"])
        ax.set_title("breaking point: first level with a rate significantly 0.1 below the ideal",
                     fontsize=FONT["label"])
        fig.tight_layout()
    return fig
