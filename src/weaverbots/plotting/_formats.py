"""The views' formats, by the output's extension or as named (``--format``): what
:mod:`.render`, the chart, the animations and the embodied view each check."""

from __future__ import annotations

from pathlib import Path

from ._mpl import PlottingError

CHART_FORMATS = (".png", ".svg", ".pdf")
ANIMATION_FORMATS = (".gif", ".mp4")
VIEW_FORMATS = CHART_FORMATS + (".html",) + ANIMATION_FORMATS
#: What each format's file is called in the line that says it was written.
VIEW_KINDS = {".png": "behaviour chart", ".svg": "behaviour chart", ".pdf": "behaviour chart",
              ".html": "animated view", ".gif": "animation", ".mp4": "animation"}


def view_format(path: str | Path, fmt: str | None = None, allowed: tuple[str, ...] = VIEW_FORMATS,
                where: str = "") -> str:
    """The format ``path`` is to be written in, as its extension (``".png"``...).

    Parameters
    ----------
    path : str or Path
        The output.
    fmt : str, optional
        The format named (``"png"`` or ``".png"``), for an output whose name has
        no extension of a view (``-``, a pipe, a device); by default the extension.
    allowed : tuple of str
        The formats this view is drawn in.
    where : str
        Where they are the formats, for the message (`` with --embodied``).

    Raises
    ------
    PlottingError
        A format not allowed, a name whose extension says another, or neither.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    names = ", ".join(f.lstrip(".") for f in allowed)
    if fmt is not None:
        f = "." + str(fmt).strip().lower().lstrip(".")
        if f not in allowed:
            raise PlottingError(f"format: {fmt!r} is not allowed{where}; allowed: {names}")
        if suffix in VIEW_FORMATS and suffix != f:
            raise PlottingError(f"format: {fmt!r} disagrees with out {str(p)!r}, whose extension is {suffix!r}; "
                                f"allowed: {suffix.lstrip('.')}, or an out without the extension of a view")
        return f
    if suffix not in allowed:
        raise PlottingError(
            f"out: {str(p)!r} has the extension {suffix or '(none)'!r}, which is not allowed{where}; "
            f"allowed: {', '.join(allowed)} (or --format {names.replace(', ', '|')} for -, a pipe or a device)")
    return suffix
