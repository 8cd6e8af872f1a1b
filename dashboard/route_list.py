"""The frontier's routes as a list a keyboard reaches: the same selection as a click on the plot.

A scatter point cannot take the keyboard's focus, so :class:`RouteListView` lists every route of
:attr:`AppState.frontier` in an ipywidgets ``Select`` (a native list box: Tab reaches it, the
arrow keys move the selection, a screen reader reads each option), one line per route with its
length, people and group (:mod:`skyrisk.dashboard.groups`). Choosing a line sets :attr:`AppState.selected_route`, as a click on
its point does; a selection made elsewhere (the plot, a refine) is shown here. CSS class
``skyrisk-route-list`` (its ``select`` element); each option's text starts ``route k:``.
"""

from __future__ import annotations

import ipywidgets as widgets

from . import _format as fmt
from ._guard import Syncing, guarded
from .groups import route_groups

__all__ = ["RouteListView", "route_label"]


def route_label(k: int, route, group=None) -> str:
    """``route 3: 4,512 m, 1,234.5 people, group 2`` (hull routes marked).

    ``group``: the route's :class:`skyrisk.dashboard.groups.RouteGroup` (the plot's legend says
    what it is); without it, its family's name.
    """
    hull = ", on the lower hull" if route.on_hull else ""
    family = (f", {group.label}" if group is not None else
              f", family {route.family}" if route.family is not None else "")
    return f"route {k}: {fmt.length(route.length_m)}, {fmt.people(route.people)}{family}{hull}"


class RouteListView:
    """The routes of the frontier in a keyboard-reachable list box.

    Attributes
    ----------
    widget : ipywidgets.Select
        Options ``(route_label(k, route), k)``; its value is the selected route or None.
    """

    def __init__(self, state, rows: int = 6):
        self.state = state
        self._sync = Syncing()
        self.widget = widgets.Select(options=[], value=None, rows=rows, description="routes",
                                     description_allow_html=False, layout=widgets.Layout(width="100%"),
                                     tooltip="the frontier's routes: the arrow keys select one, as a click on "
                                             "its point does")
        self.widget.add_class("skyrisk-route-list")
        self.widget.observe(guarded(state, self._on_choice, on_error=self._on_selection), "value")
        state.observe(guarded(state, self._on_frontier), "frontier")
        state.observe(guarded(state, self._on_selection), "selected_route")
        self._on_frontier()

    def _on_choice(self, change):
        if not self._sync.active:
            self.state.selected_route = change["new"]

    def _on_frontier(self, change=None):
        f = self.state.frontier
        with self._sync.hold():
            groups = route_groups(f)
            self.widget.options = [] if f is None else [(route_label(k, r, groups.get(r.family)), k)
                                                        for k, r in enumerate(f.routes)]
            self.widget.disabled = f is None
        self._on_selection()

    def _on_selection(self, change=None):
        k = self.state.selected_route
        with self._sync.hold():
            self.widget.value = k if k is not None and k < len(self.widget.options) else None
