"""Colours, sizes and labels shared by every view and figure.

Pure Python, no matplotlib: the HTML view uses the same colours as the
charts and animations, so a robot is the same colour everywhere. Reproduction
figures (``plotting/figures.py``) take their sizes and fonts from here too.
"""

from __future__ import annotations

import colorsys

#: Ten well-separated colours (matplotlib's "tab10"), for small swarms.
TAB10 = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)
#: Twenty colours ("tab20": each tab10 colour and a lighter twin), up to 20 robots.
TAB20 = (
    "#1f77b4", "#aec7e8", "#ff7f0e", "#ffbb78", "#2ca02c", "#98df8a",
    "#d62728", "#ff9896", "#9467bd", "#c5b0d5", "#8c564b", "#c49c94",
    "#e377c2", "#f7b6d2", "#7f7f7f", "#c7c7c7", "#bcbd22", "#dbdb8d",
    "#17becf", "#9edae5",
)

#: Colour that marks the best object(s) and the moment of completion.
BEST_COLOR = "#d4a000"
COMPLETE_COLOR = "#c00000"
GRID_COLOR = "#dddddd"
TEXT_COLOR = "#222222"

#: Font sizes in points, chosen to stay readable when a figure is printed at
#: column width.
FONT = {"title": 11, "label": 9, "tick": 8, "legend": 8, "annotation": 8}

#: Figure sizes in inches (width, height).
CHART_SIZE = (11.0, 7.5)
ANIMATION_SIZE = (6.0, 6.4)


def robot_colors(n: int) -> list[str]:
    """One colour per robot, as ``#rrggbb``, distinct and stable for a given ``n``.

    Up to 10 robots get tab10, up to 20 tab20; larger swarms get hues spaced
    by the golden angle (so neighbours by index differ strongly) at two
    lightness levels.
    """
    if n <= 10:
        return list(TAB10[:n])
    if n <= 20:
        # tab20 ordered so that the first ten are the strong colours.
        order = list(TAB20[0::2]) + list(TAB20[1::2])
        return order[:n]
    out = []
    for i in range(n):
        hue = (i * 0.6180339887498949) % 1.0
        light = 0.42 if i % 2 == 0 else 0.58
        r, g, b = colorsys.hls_to_rgb(hue, light, 0.75)
        out.append(f"#{round(r * 255):02x}{round(g * 255):02x}{round(b * 255):02x}")
    return out


def unit_colors(units) -> list[str]:
    """A colour per object by its state unit: grey for stiff (small U), dark for pliable.

    An ordered ramp from grey to deep purple, so the easiest object is the
    most saturated. Objects with equal units share a colour.
    """
    units = [float(u) for u in units]
    lo, hi = min(units), max(units)
    # grey (stiff) through teal and blue to deep purple (pliable): every stop
    # stays dark enough to read as a thin line on white paper.
    stops = [(0.60, 0.60, 0.60), (0.30, 0.66, 0.62), (0.13, 0.50, 0.70),
             (0.23, 0.27, 0.60), (0.30, 0.05, 0.40)]
    out = []
    for u in units:
        x = 0.0 if hi == lo else (u - lo) / (hi - lo)
        pos = x * (len(stops) - 1)
        k = min(int(pos), len(stops) - 2)
        f = pos - k
        rgb = [a + (b - a) * f for a, b in zip(stops[k], stops[k + 1])]
        out.append("#" + "".join(f"{round(c * 255):02x}" for c in rgb))
    return out


def fmt_unit(u: float) -> str:
    """A state unit as written in labels: ``8``, ``2.5``."""
    return f"{float(u):g}"


def text_on(color: str) -> str:
    """Black or white, whichever reads better on the ``#rrggbb`` background ``color``."""
    r, g, b = (int(color[i:i + 2], 16) / 255 for i in (1, 3, 5))
    # relative luminance (sRGB weights); light backgrounds get black text
    return "#000000" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.55 else "#ffffff"
