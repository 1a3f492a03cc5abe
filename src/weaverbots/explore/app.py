"""The explorer's page (Panel): the inputs on the left, the views on the right.

Every change of an input is read by :func:`.settings.read_form` (the command
line's checks and error text); a wrong value shows that text and leaves the
last good view as it was. A good one starts the computation on the server's
worker thread, piece by piece (:func:`.work.pieces`); each finished piece
comes back to the page through ``Document.add_next_tick_callback`` (the
thread-safe way into a Bokeh document), which moves the progress bar, and the
last one redraws the curves. A newer change makes older work stale: its
remaining pieces are never started, and what it finished is dropped. So the
page stays responsive while long work runs, and it always ends on the
numbers of the latest inputs.
"""

from __future__ import annotations

import html
import io
import sys
import time
import traceback
from functools import partial
from typing import Any

import pandas as pd
import panel as pn

from ..errors import WeaverbotsError
from ..rules import registry
from ..rules.plugins import plugins_for
from ..scenarios import builtin_names, load_scenario
from . import work
from .plots import Curves
from .settings import Form, Settings, descriptions, inputs, read_form, scenario_values, trial_index, value_text

#: Parameters shown first, in this order; the rest follow in the order of the dataclass.
FIRST = ("state_units", "layout", "layout_seed")

#: How the input that an error names is marked (its frame).
_BAD = {"outline": "2px solid #b00020", "border-radius": "4px"}
_GOOD = {"outline": "none"}  # a style is only ever set: an empty one would leave the mark


def _one_line(exc: BaseException) -> str:
    """The line the command line prints for a user's mistake (``error: ...``)."""
    text = " ".join(str(exc).split())
    return text if text.startswith("error:") else f"error: {text}"


class Explorer:
    """One browser session's page.

    Parameters
    ----------
    form : Form
        The inputs to start from (the command line's options).
    engine : str
        The engine that computes the points.
    workers : int or None
        Threads per computation (None: all cores).
    executor : concurrent.futures.Executor
        Where the computations run, one at a time (shared by the sessions).
    """

    def __init__(self, form: Form, engine: str, workers: int | None, executor):
        self.engine, self.workers, self.executor = engine, workers, executor
        self.doc = pn.state.curdoc
        self._generation = 0  # the latest inputs' number: older work is stale
        self._trial_generation = 0
        self._quiet = False  # set while inputs are changed together (a new scenario)
        self.settings: Settings | None = None
        self.df: pd.DataFrame | None = None
        self._trial_key: Any = None
        self._table_shown = None  # the numbers the table shows (drawn when its tab is open)
        self._trial_error = False  # whether the error shown is the trial view's
        start = read_form(form)  # the command line checked it already: this cannot fail
        self._make_inputs(form, start)
        self._make_views(start)

    def _make_inputs(self, form: Form, start: Settings) -> None:
        """An input for the scenario, the rules, robots, trials, seed and each parameter."""
        self.scenario = pn.widgets.AutocompleteInput(
            name="Scenario (a built-in name or a .toml file)", value=form.scenario, options=builtin_names(),
            restrict=False, min_characters=1, case_sensitive=False, css_classes=["wb-scenario"])
        self.rules = pn.widgets.MultiChoice(name="Rules to compare", options=registry.names(),
                                            value=list(start.rules), css_classes=["wb-rules"])
        self.robots = pn.widgets.TextInput(name="Robots (3..20, 4,8,12, 3..20:2)", value=form.robots,
                                           css_classes=["wb-robots"])
        self.trials = pn.widgets.TextInput(name="Trials per point", value=form.trials, css_classes=["wb-trials"])
        self.seed = pn.widgets.TextInput(name="Root seed", value=form.seed, css_classes=["wb-seed"])
        self.params: dict[str, Any] = {}
        initial = scenario_values(start.scenario)
        kinds = {i.name: i.kind for i in inputs()}
        for name, value in start.changes.items():
            typed = form.values.get(name)
            initial[name] = value if kinds[name] != "text" else (
                typed if isinstance(typed, str) else value_text(name, value))
        help_ = descriptions()
        order = {n: i for i, n in enumerate(FIRST)}
        for item in sorted(inputs(), key=lambda i: order.get(i.name, len(FIRST))):
            css = [f"wb-param-{item.name}"]
            desc = help_.get(item.name) or None
            if item.kind == "bool":
                w = pn.widgets.Checkbox(name=item.name, value=bool(initial[item.name]), css_classes=css)
            elif item.kind == "choice":
                w = pn.widgets.Select(name=item.name, options=list(item.choices), value=initial[item.name],
                                      description=desc, css_classes=css)
            else:
                w = pn.widgets.TextInput(name=item.name, value=initial[item.name], description=desc,
                                         css_classes=css)
            self.params[item.name] = w
        for w in (self.rules, self.robots, self.trials, self.seed, *self.params.values()):
            w.param.watch(self._changed, "value")
        self.scenario.param.watch(self._scenario_changed, "value")

    def _make_views(self, start: Settings) -> None:
        """The status line, progress bar, command line, download, and the tabs: curves, numbers, trial."""
        self.status = pn.pane.HTML("", css_classes=["wb-status"], sizing_mode="stretch_width")
        self.error = pn.pane.HTML("", css_classes=["wb-error"], visible=False, sizing_mode="stretch_width")
        self.progress = pn.indicators.Progress(value=0, max=100, visible=False, sizing_mode="stretch_width",
                                               css_classes=["wb-progress"])
        self.curves: Curves | None = None  # made with the first numbers
        self.rate_pane = pn.pane.Bokeh(None, sizing_mode="stretch_width", min_height=340)
        self.time_pane = pn.pane.Bokeh(None, sizing_mode="stretch_width", min_height=340)
        self.table = pn.pane.DataFrame(None, index=False, float_format="{:.4g}".format, na_rep="-",
                                       sizing_mode="stretch_width", css_classes=["wb-table"])
        self.command = pn.widgets.TextAreaInput(name="Copy as command: the weaverbots sweep line of this view",
                                                value="", rows=3, sizing_mode="stretch_width",
                                                css_classes=["wb-command"])
        self.copy = pn.widgets.Button(name="Copy", button_type="primary", css_classes=["wb-copy"], width=80)
        self.copy.js_on_click(args={"cmd": self.command}, code="""
            const text = cmd.value;
            if (navigator.clipboard) { navigator.clipboard.writeText(text).catch(() => {}); }
        """)
        self.download = pn.widgets.FileDownload(callback=self._csv, filename="points.csv",
                                                label="Download the points (CSV)", button_type="default",
                                                css_classes=["wb-download"], width=240)
        self.trial_rule = pn.widgets.Select(name="Rule", options=list(start.rules), value=start.rules[0],
                                            css_classes=["wb-trial-rule"], width=160)
        self.trial_robots = pn.widgets.Select(name="Robots", options=[str(n) for n in start.robots],
                                              value=str(start.robots[0]), css_classes=["wb-trial-robots"], width=100)
        self.trial_index = pn.widgets.TextInput(name="Trial", value="0", css_classes=["wb-trial-index"], width=100)
        for w in (self.trial_rule, self.trial_robots, self.trial_index):
            w.param.watch(self._trial_changed, "value")
        self.trial_title = pn.pane.HTML("", css_classes=["wb-trial-title"], sizing_mode="stretch_width")
        self.chart = pn.pane.PNG(None, sizing_mode="stretch_width", css_classes=["wb-chart"])
        self.player = pn.pane.HTML("", sizing_mode="stretch_width", height=900, css_classes=["wb-player"])
        self.tabs = pn.Tabs(
            ("Curves", pn.Column(self.rate_pane, self.time_pane, sizing_mode="stretch_width")),
            ("Numbers", pn.Column(self.table, sizing_mode="stretch_width")),
            ("Trial", pn.Column(
                pn.pane.HTML("One trial of a point of the view: its behaviour chart (as the paper's Fig. 9) "
                             "and its animation (<code>weaverbots view</code>'s player). Click a point of "
                             "the curves to choose it."),
                pn.Row(self.trial_rule, self.trial_robots, self.trial_index),
                self.trial_title, self.chart, self.player, sizing_mode="stretch_width")),
            dynamic=False, sizing_mode="stretch_width", css_classes=["wb-tabs"])
        self.tabs.param.watch(self._tab_changed, "active")

    # ---- layout --------------------------------------------------------------------

    def view(self):
        """The page: the inputs in a column on the left, the views on the right."""
        inputs_col = pn.Column(
            pn.pane.HTML("<h2 style='margin:0'>weaverbots explore</h2>"),
            self.scenario, self.rules, self.robots, self.trials, self.seed,
            pn.pane.HTML("<b>Model parameters</b> (as <code>--set name=value</code> reads them)"),
            *self.params.values(), width=330, scroll=True, height=960, css_classes=["wb-inputs"])
        main = pn.Column(self.error, self.status, self.progress,
                         pn.Row(self.command, pn.Column(self.copy, self.download), sizing_mode="stretch_width"),
                         self.tabs, sizing_mode="stretch_width")
        pn.state.onload(self._changed)
        return pn.Row(inputs_col, main, sizing_mode="stretch_width")

    # ---- reading the inputs ----------------------------------------------------------

    def form(self) -> Form:
        """What the inputs say now."""
        return Form(self.scenario.value, tuple(self.rules.value), self.robots.value, self.trials.value,
                    self.seed.value, {name: w.value for name, w in self.params.items()})

    def _scenario_changed(self, *_):
        """A new scenario: every parameter input takes that scenario's value, then one update."""
        try:
            scen = load_scenario(self.scenario.value)
        except WeaverbotsError as exc:
            self._fail(exc)
            return
        self._quiet = True
        try:
            for name, value in scenario_values(scen).items():
                self.params[name].value = value
        finally:
            self._quiet = False
        self._changed()

    def _changed(self, *_):
        """Any input changed: check them all; on success, start computing the points."""
        if self._quiet:
            return
        self._generation += 1
        generation = self._generation
        try:
            settings = read_form(self.form())
        except WeaverbotsError as exc:
            self._fail(exc)
            return
        self._ok()
        parts = work.pieces(settings.points, settings.trials)
        self.progress.value = 0
        self.progress.visible = len(parts) > 1
        self._say(f"computing {len(settings.points)} points of {settings.trials} trials...")
        self._next_piece(generation, settings, parts, [], time.perf_counter())

    # ---- the computation, piece by piece ------------------------------------------------

    def _next_piece(self, generation, settings, parts, done, started):
        index = len(done)
        future = self.executor.submit(work.compute, parts[index], settings.trials, settings.seed, self.engine,
                                      self.workers)
        future.add_done_callback(partial(self._back, self._piece_done, generation, settings, parts, done, started))

    def _back(self, fn, *args) -> None:
        """From the worker thread back to the page: ``fn(*args)`` on the server's loop, as this page's code.

        ``add_next_tick_callback`` is Bokeh's thread-safe way in; run as the
        page's own document, Panel sends each change at once (not queued for later).
        """
        from panel.io.state import set_curdoc

        def run():
            with set_curdoc(self.doc):
                fn(*args)

        self.doc.add_next_tick_callback(run)

    def _piece_done(self, generation, settings, parts, done, started, future):
        if generation != self._generation:
            return  # newer inputs are being computed: these numbers are stale
        try:
            df = future.result()
        except WeaverbotsError as exc:
            self._fail(exc)
            return
        except Exception as exc:  # a bug: say so on the page, with the traceback on the terminal
            traceback.print_exception(exc, file=sys.stderr)
            self._fail(f"internal error ({type(exc).__name__}: {exc}); this is a bug in weaverbots: "
                       "please report it")
            return
        done.append(df)
        self.progress.value = int(100 * len(done) / len(parts))
        if len(done) < len(parts):
            self._next_piece(generation, settings, parts, done, started)
            return
        self._show(settings, pd.concat(done, ignore_index=True), time.perf_counter() - started)

    def _show(self, settings: Settings, df, seconds: float) -> None:
        """New numbers: the curves first (what a user waits for), the rest on the next tick."""
        self.settings, self.df = settings, df
        self.progress.visible = False
        data = work.curves(df, settings.rules)
        if self.curves is not None and self.curves.rules == settings.rules:
            self.curves.update(data)  # in place: the browser redraws the same figures
        else:
            self.curves = Curves(data)
            self.rate_pane.object, self.time_pane.object = self.curves.rate, self.curves.time
            self._watch_taps()
        self._say(f"{settings.scenario.name} ({settings.scenario.title}) · {len(settings.points)} points, "
                  f"{settings.trials} trials each, seed {settings.seed}, engine {self.engine} · "
                  f"computed in {seconds:.2f} s")
        self._table_shown = None
        self._back(self._show_rest)

    def _show_rest(self) -> None:
        """The command line, the trial's choices, and the table or the trial if their tab is open."""
        settings = self.settings
        plugins = [p.path for p in plugins_for(settings.rules)[0]]
        self.command.value = settings.sweep_command(self.engine, plugins)
        self.download.filename = f"weaverbots-{settings.scenario.name}.csv"
        self._quiet = True
        try:
            self.trial_rule.options = list(settings.rules)
            if self.trial_rule.value not in settings.rules:
                self.trial_rule.value = settings.rules[0]
            self.trial_robots.options = [str(n) for n in settings.robots]
            if self.trial_robots.value not in self.trial_robots.options:
                self.trial_robots.value = str(settings.robots[0])
        finally:
            self._quiet = False
        self._tab_changed()

    def _tab_changed(self, *_):
        """Draw what the open tab shows, if it is not drawn for the current numbers yet."""
        if self.tabs.active == 1 and self.df is not None and self._table_shown is not self.df:
            self.table.object = work.table(self.df)
            self._table_shown = self.df
        elif self.tabs.active == 2:
            self._trial_changed()

    def _fail(self, exc, trial: bool = False) -> None:
        """Show the command line's error line; the last good view stays as it was."""
        self._trial_error = trial  # a trial's error goes once that trial can be drawn
        self.progress.visible = False
        line = _one_line(exc) if isinstance(exc, BaseException) else f"error: {exc}"
        self.error.object = (f'<span class="wb-error-line" style="color:#b00020;font-weight:600">'
                             f'{html.escape(line)}</span>')
        self.error.visible = True
        self._mark(self._named_input(exc))

    def _ok(self) -> None:
        """The inputs are good again: no error line, no marked input."""
        self.error.visible, self.error.object = False, ""
        self._mark(None)

    def _named_input(self, exc):
        """The input an error is about (the field a ParameterError names; the scenario's for a ScenarioError)."""
        from ..errors import ParameterError, ScenarioError

        if isinstance(exc, ScenarioError):
            return self.scenario
        field = getattr(exc, "field", None) if isinstance(exc, ParameterError) else None
        named = {"robots": self.robots, "trials": self.trials, "seed": self.seed, "rule": self.rules,
                 "trial": self.trial_index, **self.params}
        return named.get(field)

    def _mark(self, widget) -> None:
        for w in (self.scenario, self.rules, self.robots, self.trials, self.seed, self.trial_index,
                  *self.params.values()):
            if w is widget:
                w.styles = _BAD
            elif w.styles == _BAD:
                w.styles = _GOOD

    def _say(self, text: str) -> None:
        self.status.object = f'<span class="wb-status-line" style="color:#555">{html.escape(text)}</span>'


    def _csv(self):
        """The CSV of the points shown: what ``weaverbots sweep ... --csv FILE`` writes."""
        from ..storage import csv_text

        return io.StringIO(csv_text(self.df) if self.df is not None else "")

    # ---- the trial view --------------------------------------------------------------------

    def _watch_taps(self) -> None:
        for rule, src in self.curves.sources.items():
            src.selected.on_change("indices", partial(self._tapped, rule))

    def _tapped(self, rule, attr, old, new):
        """A point of the curves was clicked: show one of its trials."""
        if not new or self.settings is None:
            return
        robots = self.curves.sources[rule].data["robots"][new[0]]
        self._quiet = True
        try:
            self.trial_rule.value, self.trial_robots.value = rule, str(robots)
        finally:
            self._quiet = False
        self.tabs.active = 2  # shows the trial (the tab's watcher draws it)

    def _trial_changed(self, *_):
        if self._quiet or self.settings is None or self.tabs.active != 2:
            return
        try:
            trial = trial_index(self.trial_index.value)
            point = self.settings.point(self.trial_rule.value, int(self.trial_robots.value))
        except WeaverbotsError as exc:
            self._fail(exc, trial=True)
            return
        if self._trial_error:
            self._ok()
        key = (point, self.settings.seed, trial)
        if key == self._trial_key:
            return
        self._trial_key = key
        self._trial_generation += 1
        generation = self._trial_generation
        self.trial_title.object = (f'<span class="wb-trial-line">drawing trial {trial} of {html.escape(point.params.rule)}, '
                                   f'{point.params.robots} robots...</span>')
        future = self.executor.submit(work.trial_view, point, self.settings.seed, trial)
        future.add_done_callback(partial(self._back, self._trial_done, generation))

    def _trial_done(self, generation, future):
        if generation != self._trial_generation:
            return
        try:
            tv = future.result()
        except WeaverbotsError as exc:
            self._trial_key = None
            self._fail(exc, trial=True)
            return
        self.trial_title.object = (f'<span class="wb-trial-line"><b>{html.escape(tv.title)}</b>: '
                                   f'{html.escape(tv.outcome)}</span>')
        self.chart.object = tv.chart
        # The player is view's standalone page, in a frame of its own (its script and ids stay apart).
        self.player.object = (f'<iframe class="wb-player-frame" title="trial player" srcdoc="{html.escape(tv.player)}" '
                              'style="width:100%;height:880px;border:1px solid #ddd;border-radius:6px"></iframe>')


def page(form: Form, engine: str, workers: int | None, executor):
    """A new session's page (Panel calls this once per browser tab)."""
    return Explorer(form, engine, workers, executor).view()
