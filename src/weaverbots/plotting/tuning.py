"""Figures of a tuning study: history, 1-D and 2-D slices, Pareto front, importances.

Each function takes plain tables (the study's trials as a DataFrame, see
:meth:`weaverbots.tuning.study.Tuner.frame`) and returns a
:class:`matplotlib.figure.Figure` built without pyplot; :func:`save` writes
PNG and SVG, each atomically.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ._mpl import figure
from .style import FONT, GRID_COLOR, TAB10

#: SVG output is the same bytes for the same figure (no random ids).
_RC = {"svg.hashsalt": "weaverbots", "svg.fonttype": "none", "font.size": FONT["label"]}


def _rc():
    import matplotlib

    return matplotlib.rc_context(_RC)


def _style(ax, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel, fontsize=FONT["label"])
    ax.set_ylabel(ylabel, fontsize=FONT["label"])
    ax.tick_params(labelsize=FONT["tick"])
    ax.grid(True, color=GRID_COLOR, lw=0.6)


def _done(frame):
    return frame[frame["state"] == "complete"]


def history(frame, objectives: Sequence[tuple[str, str, str]], title: str = ""):
    """Each objective against the trial number, with the best so far.

    ``objectives`` are ``(name, label, direction)`` triples.
    """
    with _rc():
        fig = figure((6.4, 2.6 * len(objectives)))
        done = _done(frame)
        for i, (name, label, direction) in enumerate(objectives):
            ax = fig.add_subplot(len(objectives), 1, i + 1)
            x, y = done["number"].to_numpy(), done[name].to_numpy(float)
            ax.plot(x, y, "o", ms=3.5, color=TAB10[0], label="evaluation")
            if len(y):
                best = np.maximum.accumulate(y) if direction == "maximize" else np.minimum.accumulate(y)
                ax.step(x, best, where="post", color=TAB10[3], lw=1.4, label="best so far")
            _style(ax, "trial", label)
            ax.legend(fontsize=FONT["legend"], loc="best")
        if title:
            fig.suptitle(title, fontsize=FONT["title"])
        fig.tight_layout()
    return fig


def slices(frame, dims: Sequence[Mapping[str, Any]], name: str, label: str, title: str = ""):
    """1-D slices: the objective against each tuned parameter (colour: trial number)."""
    with _rc():
        # Constrained layout: room for the labels and the shared colour bar.
        fig = figure((3.4 * len(dims) + 0.8, 3.4), layout="constrained")
        done = _done(frame)
        sc = None
        for i, d in enumerate(dims):
            ax = fig.add_subplot(1, len(dims), i + 1)
            x = done[d["name"]]
            if d["kind"] == "categorical":
                cats = [str(c) for c in d["choices"]]
                x = np.array([cats.index(str(v)) for v in x], float)
                ax.set_xticks(range(len(cats)), cats)
            sc = ax.scatter(x, done[name].to_numpy(float), c=done["number"], cmap="viridis", s=14)
            if d.get("log"):
                ax.set_xscale("log")
            _style(ax, d["name"], label if i == 0 else "")
        if sc is not None:
            fig.colorbar(sc, ax=fig.axes, label="trial", shrink=0.9)
        if title:
            fig.suptitle(title, fontsize=FONT["title"])
    return fig


def slice2d(frame, dx: Mapping[str, Any], dy: Mapping[str, Any], name: str, label: str, direction: str,
            title: str = ""):
    """A 2-D slice: every evaluation at its two parameters, coloured by the objective; the best starred."""
    with _rc():
        fig = figure((5.6, 4.4))
        ax = fig.add_subplot(1, 1, 1)
        done = _done(frame)
        z = done[name].to_numpy(float)
        sc = ax.scatter(done[dx["name"]], done[dy["name"]], c=z, cmap="viridis" if direction == "maximize"
                        else "viridis_r", s=28, edgecolors="none")
        fig.colorbar(sc, ax=ax, label=label)
        if len(z):
            i = int(np.nanargmax(z) if direction == "maximize" else np.nanargmin(z))
            ax.plot(done[dx["name"]].iloc[i], done[dy["name"]].iloc[i], "*", ms=14, mfc="none",
                    mec=TAB10[3], mew=1.6, label="best evaluation")
            ax.legend(fontsize=FONT["legend"], loc="best")
        for d, setter in ((dx, ax.set_xscale), (dy, ax.set_yscale)):
            if d.get("log"):
                setter("log")
        _style(ax, dx["name"], dy["name"])
        if title:
            ax.set_title(title, fontsize=FONT["title"])
        fig.tight_layout()
    return fig


def pareto(frame, a: tuple[str, str, str], b: tuple[str, str, str], front: Sequence[int], title: str = ""):
    """Two objectives against each other, the non-dominated evaluations joined."""
    with _rc():
        fig = figure((5.6, 4.4))
        ax = fig.add_subplot(1, 1, 1)
        done = _done(frame)
        ax.scatter(done[a[0]], done[b[0]], s=16, color=TAB10[7], label="evaluation")
        f = done[done["number"].isin(list(front))].sort_values(a[0])
        ax.plot(f[a[0]], f[b[0]], "o-", color=TAB10[3], ms=5, lw=1.2, label="Pareto front")
        _style(ax, a[1], b[1])
        ax.legend(fontsize=FONT["legend"], loc="best")
        if title:
            ax.set_title(title, fontsize=FONT["title"])
        fig.tight_layout()
    return fig


def importances(values: Mapping[str, float], title: str = "Parameter importance (PED-ANOVA)"):
    """A horizontal bar per parameter, most important on top."""
    with _rc():
        items = sorted(values.items(), key=lambda kv: kv[1])
        fig = figure((5.0, 0.5 * len(items) + 1.4))
        ax = fig.add_subplot(1, 1, 1)
        ax.barh([k for k, _ in items], [v for _, v in items], color=TAB10[0])
        _style(ax, "importance (share)", "")
        ax.set_xlim(0, max([1.0] + [v for _, v in items]))
        ax.set_title(title, fontsize=FONT["title"])
        fig.tight_layout()
    return fig


def optimum_vs_ratio(table, *, x: str = "ratio", y: str = "ke_base", low: str = "ke_low", high: str = "ke_high",
                     group: str = "layout", fits: Mapping[str, tuple[float, float]] | None = None,
                     title: str = ""):
    """The optimal parameter against the best-to-hardest ratio, with the range of candidates
    not distinguishable from the best as bars; a log-log fit per group if given
    (``fits[group] = (intercept, slope)`` of ``log y = a + b log x``)."""
    with _rc():
        fig = figure((6.4, 4.4))
        ax = fig.add_subplot(1, 1, 1)
        for k, (g, sub) in enumerate(table.groupby(group, sort=True)):
            color = TAB10[k % len(TAB10)]
            yerr = np.vstack([sub[y] - sub[low], sub[high] - sub[y]]).clip(min=0)
            jitter = 1.0 + 0.03 * (k - 0.5)  # two groups side by side on the log axis
            ax.errorbar(sub[x] * jitter, sub[y], yerr=yerr, fmt="o", ms=4, color=color, capsize=2,
                        lw=0.8, label=str(g))
            if fits and g in fits and all(math.isfinite(v) for v in fits[g]):
                a, b = fits[g]
                xs = np.geomspace(table[x].min(), table[x].max(), 50)
                ax.plot(xs, np.exp(a) * xs ** b, "-", color=color, lw=1, label=f"{g}: fit, slope {b:.2f}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        _style(ax, "best-to-hardest state unit ratio", f"optimal {y}")
        ax.legend(fontsize=FONT["legend"], loc="best")
        if title:
            ax.set_title(title, fontsize=FONT["title"])
        fig.tight_layout()
    return fig


def save(fig, out_dir: str | Path, stem: str) -> list[Path]:
    """Write ``stem.png`` (150 dpi) and ``stem.svg`` atomically; returns the paths."""
    from .._io import write_bytes

    paths = []
    with _rc():
        for ext, kw in (("png", {"dpi": 150}), ("svg", {})):
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, **kw)
            paths.append(write_bytes(Path(out_dir) / f"{stem}.{ext}", buf.getvalue()))
    return paths
