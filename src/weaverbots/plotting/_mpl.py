"""Lazy access to matplotlib, and writing its output without half-written files.

Only :mod:`weaverbots.plotting` imports matplotlib, and only inside functions,
so ``import weaverbots`` never pays for it. Figures are built with
:class:`matplotlib.figure.Figure` directly (no pyplot): no global figure
registry, no GUI backend, nothing changed for the caller's own plots.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import WeaverbotsError


class PlottingError(WeaverbotsError):
    """A view or figure that cannot be made (missing optional tool, bad format)."""


def figure(figsize, **kwargs):
    """A new matplotlib Figure with an Agg canvas attached."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        raise PlottingError("plotting: matplotlib is not installed; install it with: pip install matplotlib") from None
    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def output_file(path: str | Path):
    """Yield a temporary path beside ``path`` (same suffix); on success move it into place.

    Writers that insist on a file name (animation writers, ffmpeg) write to the
    temporary file; a failure or an interrupt removes it, so ``path`` is either
    the complete new file or untouched. It is :func:`weaverbots._io.output_file`,
    where every output is written (pipes, devices and ``-`` in place).
    """
    from .._io import output_file as _output_file

    return _output_file(path, "out")
