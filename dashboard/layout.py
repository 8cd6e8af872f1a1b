"""How the panel's views are arranged: the presenter's view (the default) and the expert's.

Presenter: a bar with the scenario, the vehicle and the view switch; then the map, the Pareto
plot (with "compute frontier") and the summary card (with "replan") side by side; every other
control, the risk table and the downloads folded into one "advanced" accordion. Expert: every
control, as before issue 24 (the controls, the map and the plot side by side, the risk panel
under them), and the summary card beside the risk panel.

The arrangement is CSS grid on the classes of the widgets (:data:`LAYOUT_CSS`): three columns
from 1280 px, the map and the plot side by side from 1024 px (the third part below), one column
up to 600 px with the map first (the bar with scenario and vehicle then follows the plot and the card). Words for the expert only carry ``skyrisk-expert-only``
(hidden in the presenter's view); the presenter's own buttons ``skyrisk-presenter-only``.

CSS classes for browser tests: the dashboard has ``skyrisk-mode-presenter`` or
``skyrisk-mode-expert``; the switch ``skyrisk-view-mode`` (toggle buttons "presenter" /
"expert"); the bar ``skyrisk-topbar``; the grid ``skyrisk-main``; the accordion
``skyrisk-advanced``.
"""

from __future__ import annotations

import os

import ipywidgets as widgets

from ._guard import guarded

__all__ = ["VIEW_MODES", "VIEW_VARIABLE", "LAYOUT_CSS", "DashboardLayout", "default_view_mode"]

VIEW_MODES = ("presenter", "expert")
"""The panel's views: the presenter's (few controls, the summary card) and the expert's (all of them)."""

VIEW_VARIABLE = "SKYRISK_VIEW"
"""Environment variable choosing the view a page opens in: "presenter" (default) or "expert"."""

LAYOUT_CSS = """
.skyrisk-main { display: grid !important; gap: 12px; align-items: start; width: 100%; }
.skyrisk-main > * { min-width: 0 !important; width: auto !important; margin: 0 !important; }
.skyrisk-mode-presenter .skyrisk-main { grid-template-columns: minmax(0, 5fr) minmax(0, 4fr) minmax(260px, 3fr); }
.skyrisk-mode-expert .skyrisk-main { grid-template-columns: 340px minmax(0, 5fr) minmax(0, 4fr); }
.skyrisk-mode-expert .skyrisk-main > .skyrisk-controls { order: -1; }
@media (max-width: 1279px) {
  .skyrisk-mode-presenter .skyrisk-main, .skyrisk-mode-expert .skyrisk-main {
    grid-template-columns: minmax(0, 3fr) minmax(0, 2fr); }
  .skyrisk-main > .skyrisk-summary, .skyrisk-main > .skyrisk-controls { grid-column: 1 / -1; order: 5; }
}
@media (max-width: 600px) {
  .skyrisk-mode-presenter .skyrisk-main, .skyrisk-mode-expert .skyrisk-main { grid-template-columns: minmax(0, 1fr); }
  .skyrisk-main > * { grid-column: 1 / -1 !important; }
  .skyrisk-main > .skyrisk-map-view { order: -1; }
  .skyrisk-dashboard > .skyrisk-main { order: 1; }
  .skyrisk-dashboard > .skyrisk-topbar { order: 2; }
  .skyrisk-dashboard > .skyrisk-main ~ * { order: 3; }
  .skyrisk-main .skyrisk-map { height: 62vh !important; }
}
.skyrisk-topbar { flex-wrap: wrap; align-items: center; gap: 8px 16px; }
.skyrisk-topbar .widget-dropdown { width: auto !important; min-width: 16em; }
.skyrisk-mode-presenter .skyrisk-expert-only, .skyrisk-mode-presenter .skyrisk-certificate,
.skyrisk-mode-presenter .skyrisk-selected-gap { display: none !important; }
.skyrisk-mode-expert .skyrisk-presenter-only { display: none !important; }
.skyrisk-summary { background: #f7f7f5; border: 1px solid #ddd; border-radius: 6px; padding: 0.2em 0.9em 0.6em; }
.skyrisk-summary p { margin: 0.5em 0; line-height: 1.4; }
.skyrisk-summary small, .skyrisk-map-legend small, .skyrisk-inspect small { font-size: 12px; }
.skyrisk-summary-path-risk, .skyrisk-summary-route-risk { font-size: 1.15em; }
"""
"""The layouts' style sheet (the dashboard puts it in its header)."""


def default_view_mode(mode: str | None = None) -> str:
    """``mode`` if given, else ``$SKYRISK_VIEW``, else "presenter"; refuses another value."""
    chosen = mode if mode is not None else (os.environ.get(VIEW_VARIABLE, "").strip().lower() or "presenter")
    if chosen not in VIEW_MODES:
        raise ValueError(f"view mode must be one of {', '.join(map(repr, VIEW_MODES))}; got {chosen!r}"
                         + (f" (from ${VIEW_VARIABLE})" if mode is None else ""))
    return chosen


class DashboardLayout:
    """Arranges a dashboard's views for the presenter or the expert, and switches between them.

    Parameters
    ----------
    dashboard : skyrisk.dashboard.app.Dashboard
        Its views (``controls_view``, ``map_view``, ``pareto_view``, ``risk_view``, ``summary_view``,
        ``message_view``) are arranged; its children are set.
    header : ipywidgets.Widget
        The style sheet, first child in both views.
    mode : str
        "presenter" or "expert".

    Attributes
    ----------
    switch : ipywidgets.ToggleButtons
        The view switch (in the top bar).
    topbar, main : ipywidgets.Box
    advanced : ipywidgets.Accordion
        The presenter's folded controls.
    """

    def __init__(self, dashboard, header, mode: str):
        self.dashboard = dashboard
        self.header = header
        c = dashboard.controls_view
        self._controls_children = tuple(c.widget.children)
        self._presenter_controls = (c.scenario, c.vehicle)
        self.switch = widgets.ToggleButtons(
            options=[("presenter", "presenter"), ("expert", "expert")], value=mode,
            tooltips=["the map, the routes and a summary in plain words, with a few controls",
                      "every control and number: search settings, the risk model, the segment table"],
            style={"button_width": "7em"})
        self.switch.add_class("skyrisk-view-mode")
        self.topbar = widgets.HBox()
        self.topbar.add_class("skyrisk-topbar")
        self.main = widgets.Box()
        self.main.add_class("skyrisk-main")
        self._advanced_box = widgets.VBox()
        self.advanced = widgets.Accordion(children=(self._advanced_box,), selected_index=None,
                                          titles=("advanced: every setting, the risk of each segment, downloads",))
        self.advanced.add_class("skyrisk-advanced")
        self.switch.observe(guarded(dashboard.state, lambda change: self.arrange(change["new"])), "value")
        dashboard.state.observe(guarded(dashboard.state, self._unfold_for_the_user),
                                ["replan_result", "replan_outside_offer"])
        self.arrange(mode)

    def _unfold_for_the_user(self, change) -> None:
        """A replanning that falls short lists its segments, and a refused one offers "replan
        anyway", beside the replan button: in the presenter's view, under "advanced", opened."""
        s = self.dashboard.state
        short = s.replan_result is not None and not s.replan_result.converged
        if self.mode == "presenter" and (short or s.replan_outside_offer):
            self.advanced.selected_index = 0

    @property
    def mode(self) -> str:
        return self.switch.value

    def arrange(self, mode: str) -> None:
        """Put the views where ``mode`` ("presenter" or "expert") wants them."""
        mode = default_view_mode(mode)
        d = self.dashboard
        c, m, p, r, s = d.controls_view, d.map_view, d.pareto_view, d.risk_view, d.summary_view
        for old in VIEW_MODES:
            d.remove_class(f"skyrisk-mode-{old}")
        d.add_class(f"skyrisk-mode-{mode}")
        if mode == "presenter":
            c.widget.children = tuple(w for w in self._controls_children if w not in self._presenter_controls)
            self.topbar.children = (*self._presenter_controls, self.switch)
            self.main.children = (m.widget, p.widget, s.widget)
            self._advanced_box.children = (c.widget, r.widget)
            rest = (self.advanced,)
        else:
            c.widget.children = self._controls_children
            self.topbar.children = (self.switch,)
            # The map and the plot keep their places (the controls' column comes first by CSS order), so
            # the switch does not draw them again: a redrawn ipyleaflet map loses its layers' panes.
            self.main.children = (m.widget, p.widget, c.widget)
            self._advanced_box.children = ()
            rest = (s.widget, r.widget)
        if self.switch.value != mode:
            self.switch.value = mode
        d.children = (self.header, d.message_view.widget, self.topbar, self.main, *rest)
