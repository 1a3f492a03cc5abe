"""Figures of the compare study (:mod:`weaverbots.compare`): regret by rule and group, rates by environment.

Each function takes the study's plain tables and returns a
:class:`matplotlib.figure.Figure` built without pyplot; :func:`save` writes
PNG and SVG atomically (as :func:`weaverbots.plotting.tuning.save`).
"""

from __future__ import annotations

import numpy as np

from ._mpl import figure
from .style import FONT, GRID_COLOR, TAB10
from .tuning import _rc, save

__all__ = ["regret", "rates", "save"]


def regret(summary):
    """Mean regret against the tuned rvb, with its 95% interval, per rule and group of environments."""
    groups = [g for g in dict.fromkeys(summary["group"]) if g != "all"]
    rules = [r for r in dict.fromkeys(summary["rule"]) if r != "rvb-tuned"]
    with _rc():
        fig = figure((7.2, 0.35 * len(rules) * len(groups) + 1.6))
        ax = fig.add_subplot(1, 1, 1)
        h = 0.8 / max(len(groups), 1)
        for j, g in enumerate(groups):
            part = summary[summary["group"] == g].set_index("rule")
            y = np.arange(len(rules)) + j * h
            m = np.array([part.loc[r, "regret"] if r in part.index else np.nan for r in rules])
            lo = np.array([part.loc[r, "regret_low"] if r in part.index else np.nan for r in rules])
            hi = np.array([part.loc[r, "regret_high"] if r in part.index else np.nan for r in rules])
            err = np.vstack([np.nan_to_num(m - lo), np.nan_to_num(hi - m)])
            ax.barh(y, m, height=h, color=TAB10[j % len(TAB10)], xerr=err, capsize=2, label=g)
        ax.set_yticks(np.arange(len(rules)) + 0.4 - h / 2)
        ax.set_yticklabels(rules, fontsize=FONT["tick"])
        ax.invert_yaxis()
        ax.axvline(0, color="black", lw=0.8)
        ax.set_xlabel("regret: tuned rvb's completion rate minus the rule's (95% CI)", fontsize=FONT["label"])
        ax.grid(True, axis="x", color=GRID_COLOR, lw=0.6)
        ax.legend(fontsize=FONT["legend"], loc="best")
        fig.tight_layout()
    return fig


def rates(results):
    """Each rule's completion rate against the tuned rvb's, one point per environment."""
    tuned = results[results["rule"] == "rvb-tuned"].set_index("environment")["rate"]
    rules = [r for r in dict.fromkeys(results["rule"]) if r != "rvb-tuned"]
    with _rc():
        fig = figure((6.4, 5.2))
        ax = fig.add_subplot(1, 1, 1)
        markers = "osD^v<>ph*"
        for i, rule in enumerate(rules):
            part = results[results["rule"] == rule]
            ax.plot(tuned.loc[part["environment"]].to_numpy(), part["rate"].to_numpy(), markers[i % len(markers)],
                    ms=4, color=TAB10[i % len(TAB10)], label=rule, alpha=0.8)
        ax.plot([0, 1], [0, 1], color="black", lw=0.8)
        ax.set_xlim(0, 1.02)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("rvb tuned for the environment: completion rate", fontsize=FONT["label"])
        ax.set_ylabel("rule at fixed defaults: completion rate", fontsize=FONT["label"])
        ax.grid(True, color=GRID_COLOR, lw=0.6)
        ax.legend(fontsize=FONT["legend"], loc="upper left", ncol=2)
        fig.tight_layout()
    return fig
