"""The Pareto plot: every frontier route as a point (length, people); click one to select it.

Points are coloured by route family (:mod:`skyrisk.routing.families`); the vertices of the lower convex
hull carry a black ring; the drawn path's own (length, people) is a cross, for comparison. The
people axis counts what the search counts (:attr:`AppState.weight`): the buffer bound (never below
the people under a route) or the paper's no-cap rectangles; the axis label says which. The compute and cancel buttons, a progress bar and "adopt as path" sit under the
plot. CSS classes for browser tests: the figure ``skyrisk-pareto``, the buttons
``skyrisk-compute``, ``skyrisk-cancel``, ``skyrisk-adopt``, the bar ``skyrisk-progress``, its
text ``skyrisk-progress-message``, the selected route's numbers ``skyrisk-selected-info``, the
family legend ``skyrisk-family-legend`` (an ``skyrisk-family-item`` per group,
:mod:`skyrisk.dashboard.groups`), the selected route's group ``skyrisk-selected-group``, the certificate ``skyrisk-certificate`` (what the
routes left out could save at most, :func:`skyrisk.routing.workflow.frontier_certificate`).
"""

from __future__ import annotations

import html
import math

import bqplot
import ipywidgets as widgets
import numpy as np

from skyrisk.routing.route_table import frontier_certificate

from . import _format as fmt
from ._guard import Syncing, guarded
from .groups import route_groups
from .palette import FAMILY_COLOURS, PATH_COLOUR, SELECTED_COLOUR

__all__ = ["ParetoView", "FAMILY_COLOURS"]

_PATH_COLOUR = PATH_COLOUR

_PEOPLE_NAMES = {"buffer": "people (buffer bound)", "rectangle": "people (paper's rectangles)"}
"""What a route's ``people`` counts, by the graph's weight."""


def _certificate_html(frontier, cert) -> str:
    """One line on what the routes left out could save at most (see skyrisk.routing.cover)."""
    if frontier is None or not frontier.routes:
        return ""
    if cert is None:
        return '<small>exact frontier: no Pareto route is left out</small>'
    tol = f"ε = {cert.relative_tolerance:.1%} people, ε_l = {cert.length_tolerance:.1%} length"
    verdict = ("<b>a proven cover</b> of the exact frontier" if cert.certified else "not a proven cover")
    return (f"<small>{verdict} at {tol}: a route left out saves at most "
            f"{cert.max_gap_relative:.2%} ({fmt.people(cert.max_gap_people)}) over the route that stands for "
            f"it; {cert.hull_certified_edges} of {fmt.count(cert.edges, 'hull edge')} certified by the hull line"
            f"{f', {cert.searched_edges} by a search' if cert.searched_edges else ''}</small>")


def _route_gap_html(cert, k: int) -> str:
    """The selected route's share of the certificate."""
    if cert is None or k >= len(cert.gap_people):
        return ""
    return (f'<br><small class="skyrisk-selected-gap">a Pareto route left out that this one stands for has at '
            f"most {fmt.people(cert.gap_people[k])} fewer ({cert.gap_relative[k]:.2%})</small>")


def _people_label(weight: str) -> str:
    """The people axis' label for the search's weight."""
    return {"buffer": "people under the route (buffer bound, never below)",
            "rectangle": "people exposed (paper's no-cap rectangles)"}[weight]

FIGURE_TOP_MARGIN = 66
"""The plot's top margin [px]: its title sits halfway down it, below bqplot's toolbar (pan,
reset, save), which the panel's style sheet lifts to the figure's top edge (bqplot puts it
beside the title, where it covered a long title in a narrow column)."""

_MIN_HALF_RANGE = {"x": 0.1, "y": 1.0}
"""Least half-width of an axis around values that (nearly) coincide: 0.1 km of length, 1 person."""
_DEFAULT_TICK_FORMAT = {"x": None, "y": ",.0f"}
_TICKS = 10
"""The tick count bqplot's linear axes ask d3 for (``scale.ticks()``)."""


def _tick_step(lo: float, hi: float, count: int = _TICKS) -> float:
    """The spacing of d3's ``scale.ticks(count)`` on [lo, hi] (d3-array ``tickIncrement``): 1, 2 or 5 × 10^k."""
    raw = (hi - lo) / count
    power = 10.0 ** math.floor(math.log10(raw))
    error = raw / power
    factor = 10 if error >= math.sqrt(50) else 5 if error >= math.sqrt(10) else 2 if error >= math.sqrt(2) else 1
    return factor * power


def _nice_ceil(value: float) -> float:
    """The least 1, 2 or 5 × 10^k not below ``value`` (> 0)."""
    power = 10.0 ** math.floor(math.log10(value))
    return next(f * power for f in (1.0, 2.0, 5.0, 10.0) if f * power >= value * (1 - 1e-12))


def _axis_fit(values, min_half: float, default_format: str | None = None):
    """Scale bounds and tick format of a linear axis over non-negative values (lengths, people).

    Values that span at least ``max(5 % of their centre, min_half)`` keep bqplot's own fit
    (``min = max = None``). Closer values (one route, or the drawn path's cross alone) would give
    a degenerate range whose ticks all read the same, so the axis spans the centre ± that width
    rounded up to 1, 2 or 5 × 10^k, and not below 0. The tick format has as many decimals as the
    spacing of d3's ticks on the range needs, so neighbouring ticks read differently.

    Parameters
    ----------
    values : array_like
        The values on the axis [the axis' unit]; non-finite ones are ignored.
    min_half : float
        Least half-width of a padded range [the axis' unit].
    default_format : str or None
        The tick format when there are no values.

    Returns
    -------
    scale_min, scale_max : float or None
        Bounds for ``bqplot.LinearScale`` (None: fit to the data).
    tick_format : str or None
        A d3 format such as ``",.2f"``.
    """
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None, None, default_format
    lo, hi = float(v.min()), float(v.max())
    centre = 0.5 * (lo + hi)
    half = max(0.05 * abs(centre), min_half)
    scale_min = scale_max = None
    if hi - lo < half:
        half = _nice_ceil(half)
        scale_min, scale_max = max(0.0, centre - half), centre + half
        lo, hi = scale_min, scale_max
    decimals = max(0, -math.floor(math.log10(_tick_step(lo, hi)) + 1e-6))
    return scale_min, scale_max, f",.{decimals}f"


class ParetoView:
    """The frontier's scatter plot, the selected route's numbers and the compute controls.

    Attributes
    ----------
    widget : ipywidgets.VBox
    figure : bqplot.Figure
    routes : bqplot.Scatter
        One point per frontier route, in the frontier's order; ``selected`` is synced with
        ``state.selected_route``.
    hull : bqplot.Scatter
        Rings around the lower hull's points.
    path_point : bqplot.Scatter
        The drawn path (length [km], additive people).
    x_axis, y_axis : bqplot.Axis
        Their scales are padded around a single point (no degenerate range), and their tick
        formats have the decimals that tell the ticks apart.
    info : ipywidgets.HTML
        The selected route's length, people (additive, union), EFR and family.
    """

    def __init__(self, state):
        self.state = state
        self._sync = Syncing()
        self.x_scale = bqplot.LinearScale()
        self.y_scale = bqplot.LinearScale()
        scales = {"x": self.x_scale, "y": self.y_scale}
        empty = np.empty(0)
        self.hull = bqplot.Scatter(x=empty, y=empty, scales=scales, marker="circle", default_size=150, fill=False,
                                   stroke="#111111", stroke_width=1.5, colors=["#111111"], enable_hover=False,
                                   display_legend=False)
        tooltip = bqplot.Tooltip(fields=["index", "x", "y"], labels=["route", "length [km]", "people"],
                                 formats=["", ".3f", ",.1f"])
        self.routes = bqplot.Scatter(
            x=empty, y=empty, scales=scales, marker="circle", default_size=40, colors=[FAMILY_COLOURS[0]],
            stroke="#ffffff", stroke_width=0.5, interactions={"click": "select", "hover": "tooltip"},
            tooltip=tooltip, selected_style={"stroke": SELECTED_COLOUR, "stroke-width": 3, "opacity": 1.0},
            unselected_style={"opacity": 0.75},
        )
        self.path_point = bqplot.Scatter(x=empty, y=empty, scales=scales, marker="cross", default_size=110,
                                         colors=[_PATH_COLOUR], enable_hover=False)
        self.x_axis = bqplot.Axis(scale=self.x_scale, label="length [km]", grid_lines="dashed",
                                  tick_format=_DEFAULT_TICK_FORMAT["x"])
        self.y_axis = bqplot.Axis(scale=self.y_scale, side="left", label=_people_label(state.weight),
                                  grid_lines="dashed", tick_format=_DEFAULT_TICK_FORMAT["y"], label_offset="58px")
        self.figure = bqplot.Figure(marks=[self.hull, self.routes, self.path_point], axes=[self.x_axis, self.y_axis],
                                    fig_margin={"top": FIGURE_TOP_MARGIN, "bottom": 45, "left": 80, "right": 15},
                                    layout=widgets.Layout(width="100%", height="380px"))
        self.figure.add_class("skyrisk-pareto")

        self.legend = widgets.HTML()
        self.legend.add_class("skyrisk-family-legend")
        self.info = widgets.HTML()
        self.info.add_class("skyrisk-selected-info")
        self.certificate = widgets.HTML()
        self.certificate.add_class("skyrisk-certificate")
        self._cert = None  # frontier_certificate of the shown frontier
        self.compute_button = widgets.Button(description="compute frontier", icon="play", button_style="primary",
                                             tooltip="Pareto routes from the path's first vertex to its last")
        self.compute_button.add_class("skyrisk-compute")
        self.cancel_button = widgets.Button(description="cancel", icon="stop", disabled=True)
        self.cancel_button.add_class("skyrisk-cancel")
        self.adopt_button = widgets.Button(description="adopt as path", icon="pencil", disabled=True,
                                           tooltip="Make the selected route the editable path")
        self.adopt_button.add_class("skyrisk-adopt")
        self.progress = widgets.FloatProgress(value=0.0, min=0.0, max=1.0, layout=widgets.Layout(width="100%"))
        self.progress.add_class("skyrisk-progress")
        self.progress_message = widgets.Label()
        self.progress_message.add_class("skyrisk-progress-message")

        self.compute_button.on_click(guarded(state, lambda _: state.compute_frontier()))
        self.cancel_button.on_click(guarded(state, lambda _: state.cancel()))
        self.adopt_button.on_click(guarded(state, lambda _: state.adopt_selected_route()))
        self.routes.observe(guarded(state, self._on_click, on_error=self._on_selection), "selected")

        buttons = widgets.HBox([self.compute_button, self.cancel_button, self.adopt_button],
                               layout=widgets.Layout(flex_flow="row wrap"))
        self.widget = widgets.VBox([self.figure, self.legend, self.certificate, self.info, buttons, self.progress,
                                    self.progress_message],
                                   layout=widgets.Layout(flex="1 1 420px", min_width="340px"))
        self.widget.add_class("skyrisk-pareto-view")

        state.observe(guarded(state, self._on_frontier), "frontier")
        state.observe(guarded(state, self._on_selection), ["selected_route", "selected_exposure"])
        state.observe(guarded(state, self._on_exposure), ["exposure", "weight"])
        state.observe(guarded(state, self._on_busy), ["busy", "progress", "progress_message"])
        self._on_frontier()
        self._on_exposure()
        self._on_busy()

    # --- user actions → state -------------------------------------------------------------
    def _on_click(self, change):
        if self._sync.active:
            return
        selected = change["new"]
        self.state.selected_route = None if selected is None or len(selected) == 0 else int(selected[-1])

    # --- state → widgets -----------------------------------------------------------------
    def _on_frontier(self, change=None):
        f = self.state.frontier
        with self._sync.hold(), self.routes.hold_sync(), self.hull.hold_sync():
            self._cert = frontier_certificate(f)
            self.certificate.value = _certificate_html(f, self._cert)
            if f is None or not f.routes:
                self.routes.selected = None
                self.routes.x = self.routes.y = np.empty(0)
                self.hull.x = self.hull.y = np.empty(0)
                self.figure.title = "no frontier yet: press “compute frontier”"
                self.legend.value = ""
                self._fit_axes()
                return
            pts = f.points
            groups = route_groups(f)
            on_hull = np.array([r.on_hull for r in f.routes], bool)
            self.routes.selected = None
            self.routes.x, self.routes.y = pts[:, 0] / 1000.0, pts[:, 1]
            self.routes.colors = [groups[r.family].colour for r in f.routes]
            # Rings mark the hull's vertices among other routes; from the hull method alone, all are.
            ring = on_hull if not on_hull.all() else np.zeros_like(on_hull)
            self.hull.x, self.hull.y = pts[ring, 0] / 1000.0, pts[ring, 1]
            self.figure.title = (f"{fmt.count(len(f.routes), 'route')} ({f.method})" if on_hull.all() else
                                 f"{fmt.count(len(f.routes), 'route')} ({f.method}), {int(on_hull.sum())} on the lower hull")
        self._fit_axes()
        items = "".join(
            f'<div class="skyrisk-family-item" data-family="{html.escape(str(fam), quote=True)}" '
            f'title="route family {html.escape(str(fam), quote=True)}: routes that pass the crowded areas on the '
            f'same sides"><span style="color:{g.colour}">●</span> <b>{g.label}</b> '
            f"({fmt.count(g.count, 'route')}): {html.escape(g.words)}</div>"
            for fam, g in groups.items())
        self.legend.value = (f'<div style="font-size:12px">{items}'
                             f'{"" if on_hull.all() else "<span style=white-space:nowrap>◯ lower hull</span> "}'
                             f'<span style="white-space:nowrap;color:{_PATH_COLOUR}">✚ drawn path</span></div>')

    def _on_selection(self, change=None):
        state = self.state
        k = state.selected_route
        with self._sync.hold():
            self.routes.selected = None if k is None else [k]
        self.adopt_button.disabled = k is None
        e = state.selected_exposure
        if k is None or e is None:
            self.info.value = ('<span class="skyrisk-selected-none">no route selected: click a point of the '
                               "plot</span>" if state.frontier is not None else "")
            return
        n = len(state.frontier.routes)
        group = route_groups(state.frontier).get(e["family"])
        self.info.value = (
            f'<div><b>route <span class="skyrisk-selected-index">{k}</span> of {n}</b>'
            + (f' · <span class="skyrisk-selected-group">{group.label}: {html.escape(group.words)}</span>'
               if group is not None else "") +
            f'<span class="skyrisk-expert-only">{" (on the lower hull)" if e["on_hull"] else ""} · family '
            f'<span class="skyrisk-selected-family">{html.escape(str(e["family"]))}</span></span><br>'
            f'length <span class="skyrisk-selected-length">{fmt.length(e["length_m"])}</span> · '
            f'<span class="skyrisk-expert-only">{_PEOPLE_NAMES[state.weight]} '
            f'<span class="skyrisk-selected-people">{fmt.people(e["people"])}</span> · </span>'
            f'<span title="people within the impact width r of the route (the union of its buffer)">people under '
            f'the route</span> <span class="skyrisk-selected-union">{fmt.people(e["people_union"])}</span>'
            f'<span class="skyrisk-expert-only" title="Sedov et al. Eq. 1-2 with P = 1 (everyone hit dies), '
            f'A_exp = 4r² and a crash every 1000 h: '
            f'an order-of-magnitude bound, not a fatality rate"> · paper\'s EFR bound '
            f'<span class="skyrisk-selected-efr">{fmt.efr(e["efr_per_flight_hour"])}</span></span>'
            f'{_route_gap_html(self._cert, k)}</div>'
        )

    def _on_exposure(self, change=None):
        state = self.state
        e = state.exposure
        self.y_axis.label = _people_label(state.weight)
        key = "people_buffer" if state.weight == "buffer" else "people_additive"
        with self.path_point.hold_sync():
            if e is None:
                self.path_point.x = self.path_point.y = np.empty(0)
            else:
                self.path_point.x, self.path_point.y = [e["length_m"] / 1000.0], [e[key]]
        self._fit_axes()

    def _fit_axes(self):
        """Pad a degenerate axis (one point, or points that nearly coincide); see :func:`_axis_fit`."""
        for name, scale, axis in (("x", self.x_scale, self.x_axis), ("y", self.y_scale, self.y_axis)):
            values = np.concatenate([np.asarray(getattr(self.routes, name), dtype=float).ravel(),
                                     np.asarray(getattr(self.path_point, name), dtype=float).ravel()])
            scale_min, scale_max, tick_format = _axis_fit(values, _MIN_HALF_RANGE[name], _DEFAULT_TICK_FORMAT[name])
            with scale.hold_sync():
                scale.min, scale.max = scale_min, scale_max
            axis.tick_format = tick_format

    def _on_busy(self, change=None):
        state = self.state
        self.compute_button.disabled = state.busy
        self.cancel_button.disabled = not state.busy
        self.progress.value = state.progress
        self.progress.bar_style = "info" if state.busy else ("success" if state.progress >= 1.0 else "")
        self.progress_message.value = state.progress_message
