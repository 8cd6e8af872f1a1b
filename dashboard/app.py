"""The dashboard: the views composed around one :class:`~skyrisk.dashboard.state.AppState`.

``Dashboard(scenario)`` is itself a widget (a VBox), so a notebook cell ending in it shows the
whole panel in JupyterLab and in Voila alike::

    from skyrisk.dashboard.app import Dashboard
    Dashboard.demo()

Nothing heavy runs at start: the population overlay, the drawn path's exposure (≈ 1 ms) and
its risk assessment (≈ 15 ms); the Pareto search waits for "compute frontier", the replanning
for "replan".
"""

from __future__ import annotations

import html

import ipywidgets as widgets

from skyrisk.scenarios.base import Scenario

from .aria import ACCESSIBILITY_CSS, AccessibleNames
from .controls import ControlsView
from .layout import LAYOUT_CSS, DashboardLayout, default_view_mode
from .map_view import MapView
from .pareto_view import ParetoView
from .risk_view import RiskView
from .route_list import RouteListView
from .state import AppState
from .summary import SummaryView

__all__ = ["Dashboard", "MessageView"]

_CSS = """
<style>
.skyrisk-message { padding: 0.3em 0.6em; border-radius: 3px; min-height: 1.6em; }
.skyrisk-message-info { background: #eef6fb; color: #0b3d5c; }
.skyrisk-message-error { background: #fdecea; color: #8a1c12; }
.skyrisk-exposure .widget-label { margin: 0 0.3em 0 0; }
.skyrisk-exposure-union { font-weight: 600; }
.skyrisk-map .leaflet-container, .skyrisk-map.leaflet-container { background: rgb(244, 243, 240); }
.skyrisk-risk-table th, .skyrisk-risk-table td { padding: 1px 6px; border-bottom: 1px solid #eee; }
.skyrisk-risk-table tr.skyrisk-risk-over { background: #fdecea; }
.skyrisk-risk-totals th, .skyrisk-risk-totals td { padding: 1px 6px; }
body:has(.skyrisk-map .leaflet-container) .skyrisk-starting { display: none; }
.skyrisk-title { font-size: 1.5em !important; margin: 0.2em 0 0.1em !important; }
.skyrisk-intro { margin: 0 0 0.3em !important; }
@media (max-width: 600px) { .skyrisk-intro { display: none; } }
.skyrisk-pareto .toolbar_div { top: 2px !important; }
""" + LAYOUT_CSS + ACCESSIBILITY_CSS + """
</style>
"""


class MessageView:
    """``state.message`` as one line, styled by ``state.message_level``; a button dismisses it.

    CSS classes: ``skyrisk-message`` plus ``skyrisk-message-info`` or ``skyrisk-message-error``;
    the text sits in a ``<span class="skyrisk-message-text">``.
    """

    def __init__(self, state):
        self.state = state
        # The text wraps and the button keeps its width: on a phone a long line pushed it off the page.
        self.html = widgets.HTML(layout=widgets.Layout(flex="1 1 0%", min_width="0"))
        self.html.add_class("skyrisk-message")
        self.dismiss = widgets.Button(description="", icon="times", tooltip="dismiss",
                                      layout=widgets.Layout(width="2.5em", min_width="2.5em", flex="0 0 auto"))
        self.dismiss.add_class("skyrisk-message-dismiss")
        self.dismiss.on_click(lambda _: setattr(state, "message", ""))
        self.widget = widgets.HBox([self.html, self.dismiss], layout=widgets.Layout(width="100%"))
        self.widget.add_class("skyrisk-message-view")
        state.observe(self._on_message, ["message", "message_level"])
        self._on_message()

    def _on_message(self, change=None):
        text, level = self.state.message, self.state.message_level
        for old in ("skyrisk-message-info", "skyrisk-message-error"):
            self.html.remove_class(old)
        if text:
            self.html.add_class(f"skyrisk-message-{level}")
        self.html.value = f'<span class="skyrisk-message-text">{html.escape(text)}</span>' if text else ""
        self.dismiss.layout.visibility = "visible" if text else "hidden"


class Dashboard(widgets.VBox):
    """The skyrisk panel for one scenario: controls, map and Pareto plot around one AppState.

    Parameters
    ----------
    scenario : skyrisk.scenarios.base.Scenario, optional
        Default :func:`skyrisk.scenarios.registry.default_scenario`.
    offline : bool, optional
        Blank base map only, no tile requests (default: the ``SKYRISK_OFFLINE`` variable).
    state : AppState, optional
        Drive an existing state instead of making one (then ``scenario`` must be None).
    mode : str, optional
        The view it opens in: "presenter" (the map, the plot and a summary card with a few
        controls, the rest folded) or "expert" (every control); default ``$SKYRISK_VIEW``, else
        "presenter" (:mod:`skyrisk.dashboard.layout`). The page's switch changes it.

    Attributes
    ----------
    state : AppState
    controls_view : ControlsView
    map_view : MapView
    pareto_view : ParetoView
    message_view : MessageView
    risk_view : RiskView
    route_list_view : skyrisk.dashboard.route_list.RouteListView
        The frontier's routes as a list box under the plot (Tab and the arrow keys select a route).
    summary_view : skyrisk.dashboard.summary.SummaryView
        The summary card (the path's and the selected route's expected fatalities, in words).
    layout_view : skyrisk.dashboard.layout.DashboardLayout
        The arrangement and its presenter / expert switch.
    """

    def __init__(self, scenario: Scenario | None = None, *, offline: bool | None = None,
                 state: AppState | None = None, mode: str | None = None, **kwargs):
        if state is not None and scenario is not None:
            raise ValueError("give a scenario or a state, not both")
        mode = default_view_mode(mode)
        state = AppState(scenario) if state is None else state
        message_view = MessageView(state)
        controls_view = ControlsView(state)
        map_view = MapView(state, offline=offline)
        pareto_view = ParetoView(state)
        route_list_view = RouteListView(state)  # the plot's routes, reachable by keyboard
        # AccessibleNames draws nothing: it names the slider handles and map tools the libraries leave nameless
        pareto_view.widget.children = (*pareto_view.widget.children, route_list_view.widget, AccessibleNames())
        risk_view = RiskView(state)
        summary_view = SummaryView(state)
        header = widgets.HTML(_CSS, layout=widgets.Layout(height="0px", overflow="hidden"))
        super().__init__([], **kwargs)
        self.add_class("skyrisk-dashboard")
        self.summary_view = summary_view
        self.state = state
        self.controls_view = controls_view
        self.map_view = map_view
        self.pareto_view = pareto_view
        self.message_view = message_view
        self.risk_view = risk_view
        self.route_list_view = route_list_view
        self.layout_view = DashboardLayout(self, header, mode)

    @property
    def mode(self) -> str:
        """The view shown: "presenter" or "expert"."""
        return self.layout_view.mode

    @mode.setter
    def mode(self, value: str) -> None:
        self.layout_view.arrange(value)

    @classmethod
    def demo(cls, offline: bool | None = None, mode: str | None = None) -> "Dashboard":
        """The default scenario (the synthetic city), its default start → goal as the path.

        Computes in the worker of ``make app`` when there is one (:func:`skyrisk.dashboard.compute.default_compute`),
        which also holds the scenario: the kernel then builds nothing itself.
        """
        return cls(offline=offline, mode=mode)
