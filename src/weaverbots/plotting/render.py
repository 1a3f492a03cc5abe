"""One entry point for every view of a trial, chosen by the output file's extension
(or named, for an output whose name has none: ``-``, a pipe, a device).

==========  ===============================================================
``.png``    the behaviour chart (Fig. 9) and the values panel, 150 dpi
``.svg``    the same, as vector graphics
``.pdf``    the same, as vector graphics
``.html``   the animated view, one standalone file (opens offline)
``.gif``    the animation, for slides (Pillow)
``.mp4``    the animation, for slides (needs ffmpeg; ``pip install imageio-ffmpeg``)
==========  ===============================================================
"""

from __future__ import annotations

from pathlib import Path

from .._io import check_writable
from ._formats import ANIMATION_FORMATS, CHART_FORMATS, VIEW_FORMATS, VIEW_KINDS, view_format

__all__ = ["ANIMATION_FORMATS", "CHART_FORMATS", "VIEW_FORMATS", "VIEW_KINDS", "check_view_path", "render_view",
           "view_format"]


def check_view_path(path: str | Path, fmt: str | None = None) -> Path:
    """Fail before any work when ``path`` has an unknown extension, cannot be written,
    or needs a tool that is missing (ffmpeg for .mp4).

    Parameters
    ----------
    path : str or Path
        The file ``weaverbots view --out`` is to write (its extension picks the view).
    fmt : str, optional
        The format, for an output whose name has no extension (:func:`view_format`).

    Raises
    ------
    PlottingError
        Unknown extension or format, or mp4 without ffmpeg.
    weaverbots._io.OutputError
        A missing or unwritable folder, or a directory given as the file.
    """
    p = Path(path)
    if p.is_dir():
        check_writable(p, "out")  # says: a directory, allowed: a file path
    kind = view_format(p, fmt)
    check_writable(p, "out")
    if kind == ".mp4":
        from .animation import check_ffmpeg

        check_ffmpeg(p)
    return p


def render_view(trace, path: str | Path, scenario: str | None = None, *, max_frames: int | None = None,
                fps: int | None = None, dpi: int = 150, fmt: str | None = None) -> Path:
    """Write the view of ``trace`` that ``path``'s extension (or ``fmt``) asks for (see the module table).

    Parameters
    ----------
    trace : weaverbots.engines.reference.Trace
        From :func:`weaverbots.trace_trial` or :func:`weaverbots.tracefile.read_trace`.
    path : str or Path
        Output file; written atomically (complete or not at all).
    scenario : str, optional
        Scenario name for titles.
    max_frames, fps : int, optional
        Animations only: frame budget (longer trials are subsampled) and rate.
    dpi : int
        PNG resolution.
    fmt : str, optional
        The format (``"png"``...), for an output whose name has no extension:
        ``-``, a pipe, a device (:func:`view_format`).
    """
    p = check_view_path(path, fmt)
    kind = view_format(p, fmt)
    if kind in CHART_FORMATS:
        from .chart import save_chart

        return save_chart(trace, p, scenario, dpi=dpi, fmt=kind)
    if kind == ".html":
        from .html import save_html

        return save_html(trace, p, scenario)
    from .animation import save_animation

    return save_animation(trace, p, scenario, max_frames=max_frames, fps=fps, fmt=kind)
