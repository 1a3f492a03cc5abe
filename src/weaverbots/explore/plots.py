"""The explorer's two curves, as Bokeh figures: completion rate (95% band) and time, against robots.

One :class:`~bokeh.models.ColumnDataSource` per rule, named ``curve:RULE``,
feeds both figures; an update replaces its data in place, so the browser
redraws without rebuilding the figures (and a test reads the plotted numbers
from the page's document: ``Bokeh.documents[0].get_model_by_name("curve:rvb").data``).
Each update then counts itself in the rate figure's ``tags`` (``[n]``, the
figure named ``rate-figure``): changes reach the browser in the order they
are made, so when the count has changed, every curve of that update is there.
"""

from __future__ import annotations

from typing import Mapping

from bokeh.models import ColumnDataSource, HoverTool, Legend, Range1d, TapTool
from bokeh.plotting import figure

from ..plotting.style import TAB10
from .work import CURVE_COLUMNS

SOURCE_PREFIX = "curve:"
_TOOLTIPS = [("rule", "@rule"), ("robots", "@robots"), ("completion rate", "@completion_rate{0.000}"),
             ("95% CI", "[@ci_low{0.000}, @ci_high{0.000}]"), ("successes", "@successes / @trials"),
             ("time mean", "@time_mean{0.0}"), ("time std", "@time_std{0.0}"),
             ("time median", "@time_median{0.0}")]


def rule_color(index: int) -> str:
    """The colour of the ``index``-th rule of the view (the tab10 colours, as the views use)."""
    return TAB10[index % len(TAB10)]


class Curves:
    """The two figures of a set of rules and their per-rule sources.

    Parameters
    ----------
    data : mapping
        Rule -> its columns (:func:`.work.curves`); each rule is a line in
        both figures, in this order. The figures are made with their data, so
        that the browser never draws them empty.
    """

    def __init__(self, data: Mapping[str, Mapping[str, list]]):
        self.rules = tuple(data)
        self.updates = 0
        self.sources = {r: ColumnDataSource(_columns(r, data[r]), name=SOURCE_PREFIX + r) for r in self.rules}
        common = dict(height=330, sizing_mode="stretch_width", toolbar_location="right",
                      tools="pan,wheel_zoom,box_zoom,reset,save")
        self.rate = figure(title="Completion rate (95% Wilson band) against robots", x_axis_label="robots",
                           y_axis_label="completion rate", y_range=Range1d(-0.02, 1.02), name="rate-figure",
                           **common)
        self.time = figure(title="Time consumption (mean over successful trials) against robots",
                           x_axis_label="robots", y_axis_label="time (steps)", name="time-figure", **common)
        rate_items, time_items = [], []
        for i, rule in enumerate(self.rules):
            src, color = self.sources[rule], rule_color(i)
            band = self.rate.varea("robots", "ci_low", "ci_high", source=src, fill_color=color, fill_alpha=0.18)
            line = self.rate.line("robots", "completion_rate", source=src, line_color=color, line_width=2)
            dots = self.rate.scatter("robots", "completion_rate", source=src, color=color, size=7)
            rate_items.append((rule, [band, line, dots]))
            tline = self.time.line("robots", "time_mean", source=src, line_color=color, line_width=2)
            tdots = self.time.scatter("robots", "time_mean", source=src, color=color, size=7)
            time_items.append((rule, [tline, tdots]))
        for fig, items in ((self.rate, rate_items), (self.time, time_items)):
            fig.add_layout(Legend(items=items, location="top_left", click_policy="hide"), "right")
            fig.add_tools(HoverTool(tooltips=_TOOLTIPS, renderers=[r for _, rs in items for r in rs[-1:]]),
                          TapTool(renderers=[r for _, rs in items for r in rs[-1:]]))
        self.rate.tags = [self.updates]

    def update(self, data: Mapping[str, Mapping[str, list]]) -> None:
        """Put new numbers into the sources (``data``: rule -> columns, from :func:`.work.curves`)."""
        for rule, src in self.sources.items():
            src.data = _columns(rule, data[rule])
        self.updates += 1
        self.rate.tags = [self.updates]  # last: the browser has every curve when it sees this


def _columns(rule: str, columns: Mapping[str, list]) -> dict[str, list]:
    cols = {c: list(columns[c]) for c in CURVE_COLUMNS}
    cols["rule"] = [rule] * len(cols["robots"])
    return cols
