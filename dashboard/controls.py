"""The controls: scenario, r (manual or from the vehicle), vehicle, altitude, wind, σ, method,
flight-plan upload and downloads, the geozones upload, and the drawn path's exposure.

Every input writes to the state; a value the state refuses shows its message and the widget
returns to the state's value. CSS classes for browser tests: inputs ``skyrisk-scenario``,
``skyrisk-r``, ``skyrisk-r-mode``, ``skyrisk-vehicle``, ``skyrisk-impact-rule``,
``skyrisk-altitude``, ``skyrisk-wind-speed``, ``skyrisk-wind-direction``, ``skyrisk-sigma``,
``skyrisk-weight``, ``skyrisk-method``, ``skyrisk-tolerance``, ``skyrisk-upload``, ``skyrisk-zones-preset``,
``skyrisk-critical-area-model`` (with the help text ``skyrisk-risk-model-help``); the button ``skyrisk-refine``
(the exact frontier around the selected route); downloads
``skyrisk-download-geojson``, ``skyrisk-download-csv`` (route table), ``skyrisk-download-risk-csv``
(the segment risk table) and ``skyrisk-download-replanned`` (the replanned route's GeoJSON
flight plan) (each holding an ``<a download>``
with class ``skyrisk-download-link`` when there is something to download); the exposure
values ``skyrisk-exposure-length``, ``skyrisk-exposure-additive``, ``skyrisk-exposure-buffer``,
``skyrisk-exposure-union``, ``skyrisk-exposure-efr`` and the warning ``skyrisk-exposure-outside``;
the geozones upload ``skyrisk-geozones-upload`` (EUROCAE ED-269 JSON or ED-318 GeoJSON), the button
``skyrisk-clear-geozones`` and the status ``skyrisk-geozones-status``.
"""

from __future__ import annotations

import html

import ipywidgets as widgets

from . import _format as fmt
from ._guard import Syncing, guarded
from .exports import data_url, geojson_text, route_downloads
from .state import GEOZONE_AVOID, MAX_GEOZONES_BYTES, MAX_SIGMA_CELLS, MAX_UPLOAD_BYTES

__all__ = ["ControlsView"]


def _section(title: str) -> widgets.HTML:
    return widgets.HTML(f'<div style="font-weight:600;margin-top:0.6em;border-bottom:1px solid #ccc">'
                        f"{html.escape(title)}</div>")


def _classed(widget, name: str):
    widget.add_class(name)
    return widget


_WIDE = {"description_width": "7.5em"}


class ControlsView:
    """Inputs of the state, file upload and downloads, and the path's exposure readout.

    Attributes
    ----------
    widget : ipywidgets.VBox
    r, r_mode, vehicle, impact_rule, altitude, wind_speed, wind_from, sigma, weight, method,
    tolerance, scenario, upload : ipywidgets input widgets
    refine : ipywidgets.Button
        Replaces the frontier between the selected route's hull neighbours by the exact one.
    download_geojson, download_csv, download_risk_csv, download_replanned : ipywidgets.HTML
    geozones_upload : ipywidgets.FileUpload
    clear_geozones : ipywidgets.Button
    geozones_status : ipywidgets.HTML
    exposure_length, exposure_additive, exposure_buffer, exposure_union, exposure_efr, exposure_outside : ipywidgets.Label
    """

    def __init__(self, state):
        self.state = state
        self._sync = Syncing()
        self._scenarios: dict = {}
        lay = widgets.Layout(width="100%")

        self.scenario = _classed(widgets.Dropdown(description="scenario", style=_WIDE, layout=lay), "skyrisk-scenario")
        self.r_mode = _classed(widgets.ToggleButtons(options=[("manual", "manual"), ("from vehicle", "vehicle")],
                                                     tooltips=["set r with the slider",
                                                               "r = the vehicle's impact radius (descent model)"],
                                                     style={"button_width": "9.5em"}),
                               "skyrisk-r-mode")
        self.r = _classed(widgets.FloatSlider(min=1.0, max=500.0, step=0.5, description="impact width [m]",
                                              readout_format=".1f", continuous_update=True,
                                              style={"description_width": "9em"}, layout=lay,
                                              tooltip="r, the impact half-width: a fall lands within r of the track"),
                          "skyrisk-r")
        self.vehicle = _classed(widgets.Dropdown(description="vehicle", style=_WIDE, layout=lay), "skyrisk-vehicle")
        self.impact_rule = _classed(widgets.Dropdown(description="width rule", style=_WIDE, layout=lay,
                                                     tooltip="how the impact half-width r follows from the vehicle"),
                                    "skyrisk-impact-rule")
        self.vehicle_info = widgets.HTML()
        self.vehicle_info.add_class("skyrisk-vehicle-info")
        self.altitude = _classed(widgets.FloatText(description="altitude [m]", step=5.0, style=_WIDE, layout=lay),
                                 "skyrisk-altitude")
        self.wind_speed = _classed(widgets.FloatText(description="wind [m/s]", step=0.5, style=_WIDE, layout=lay),
                                   "skyrisk-wind-speed")
        self.wind_from = _classed(widgets.FloatSlider(min=0.0, max=360.0, step=5.0, description="wind from [°]",
                                                           readout_format=".0f", style=_WIDE, layout=lay),
                                       "skyrisk-wind-direction")
        self.sigma = _classed(widgets.FloatSlider(description="step reach [m]", readout_format=".0f",
                                                  continuous_update=False, style=_WIDE, layout=lay,
                                                  tooltip="σ, the neighbourhood radius of the routing graph G_σ: how "
                                                          "far one step of a route may go"), "skyrisk-sigma")
        self.weight = _classed(widgets.ToggleButtons(options=[("under the buffer", "buffer"),
                                                              ("paper's rectangles", "rectangle")],
                                                     description="count people", style={"button_width": "9.5em"},
                                                     tooltips=["the buffer bound: never below the people under a "
                                                               "route, equal on straight runs (default)",
                                                               "the paper's no-cap rectangles: undercounts at turns, "
                                                               "and the search exploits it (to reproduce the paper)"]),
                               "skyrisk-weight")
        self.method = _classed(widgets.ToggleButtons(options=[("hull", "hull"), ("exact", "exact"),
                                                              ("tolerance", "tolerance"), ("cover", "cover")],
                                                     style={"button_width": "5.4em"},
                                                     tooltips=["lower convex hull (fast)",
                                                               "exact frontier, where it fits: a search estimated far "
                                                               "beyond the memory guard stops within seconds and "
                                                               "shows the hull",
                                                               "exact within a tolerance [people]",
                                                               "a certified ε-cover of the exact frontier: every "
                                                               "Pareto route within 0.5 % people and 0.1 % length"]),
                               "skyrisk-method")
        self.tolerance = _classed(widgets.FloatText(description="tolerance [people]", step=10.0,
                                                    style={"description_width": "10em"}, layout=lay),
                                  "skyrisk-tolerance")
        self.refine = _classed(widgets.Button(description="exact around the selected route", icon="search-plus",
                                              tooltip="the exact frontier between the selected route's neighbours "
                                              "on the lower hull (seconds, where the whole exact frontier is "
                                              "out of reach)", disabled=True, layout=lay), "skyrisk-refine")
        self.refine_status = _classed(widgets.HTML(), "skyrisk-refine-status")
        self.upload = _classed(widgets.FileUpload(accept=".geojson,.json,.plan,.waypoints,.txt,.kml,.kmz,.gpx,.csv",
                                                  multiple=False,
                                                  description="upload plan", tooltip="A GeoJSON flight plan or LineString "
                                                  f"(at most {MAX_UPLOAD_BYTES // 1000:,} kB)"),
                               "skyrisk-upload")
        self.geozones_upload = _classed(widgets.FileUpload(
            accept=".json,.geojson", multiple=False, description="upload zones",
            tooltip="U-space geozones: EUROCAE ED-269 JSON or ED-318 GeoJSON, as aviation authorities publish "
                    f"them (at most {MAX_GEOZONES_BYTES // 1_000_000:,} MB)"), "skyrisk-geozones-upload")
        self.clear_geozones = _classed(widgets.Button(description="clear zones", icon="times",
                                                      tooltip="remove the loaded geozones", disabled=True),
                                       "skyrisk-clear-geozones")
        self.geozones_status = _classed(widgets.HTML(), "skyrisk-geozones-status")
        self.download_geojson = _classed(widgets.HTML(), "skyrisk-download-geojson")
        self.download_csv = _classed(widgets.HTML(), "skyrisk-download-csv")
        self.download_risk_csv = _classed(widgets.HTML(), "skyrisk-download-risk-csv")
        self.download_replanned = _classed(widgets.HTML(), "skyrisk-download-replanned")

        self.exposure_length = _classed(widgets.Label(), "skyrisk-exposure-length")
        self.exposure_additive = _classed(widgets.Label(), "skyrisk-exposure-additive")
        self.exposure_buffer = _classed(widgets.Label(), "skyrisk-exposure-buffer")
        self.exposure_union = _classed(widgets.Label(), "skyrisk-exposure-union")
        self.exposure_efr = _classed(widgets.Label(), "skyrisk-exposure-efr")
        self.exposure_outside = _classed(widgets.HTML(), "skyrisk-exposure-outside")

        def row(text, value, tooltip=""):
            name = widgets.HTML(f'<span title="{html.escape(tooltip, quote=True)}">{html.escape(text)}</span>',
                                layout=widgets.Layout(width="13em"))
            return widgets.HBox([name, value])

        readout = widgets.VBox([
            row("length", self.exposure_length),
            row("people under the flight", self.exposure_union,
                "people within the impact width r of the track (the union of its buffer)"),
            row("buffer bound (search)", self.exposure_buffer, "what the route search counts: never below the above"),
            row("paper's rectangles", self.exposure_additive, "Sedov et al.'s no-cap rectangles, as the paper counts"),
            row("paper's EFR bound", self.exposure_efr,
                "Sedov et al. Eq. 1-2: a crash every MTBF = 1000 h kills everyone (P = 1) in its exposed area "
                "A_exp = 4r²; an order-of-magnitude bound for ranking routes, not a fatality rate (the summary "
                "gives that)"),
            self.exposure_outside,
        ])
        readout.add_class("skyrisk-exposure")

        self.widget = widgets.VBox([
            self.scenario,
            _section("impact width (r, the impact half-width)"), self.r_mode, self.r, self.vehicle, self.impact_rule, self.altitude,
            self.wind_speed, self.wind_from, self.vehicle_info,
            _section("route search (the Pareto frontier)"), self.sigma, self.weight, self.method, self.tolerance, self.refine,
            self.refine_status,
            _section("exposure of the drawn path"), readout,
            *self._risk_model_widgets(state),
            _section("flight plans"), self.upload, self.download_geojson, self.download_csv,
            self.download_risk_csv, self.download_replanned,
            _section("U-space geozones"), widgets.HBox([self.geozones_upload, self.clear_geozones]),
            self.geozones_status,
        ], layout=widgets.Layout(width="340px", flex="0 0 340px"))
        self.widget.add_class("skyrisk-controls")

        self._fill_options()
        # widget → state
        for name in ("r", "r_mode", "vehicle", "impact_rule", "altitude", "wind_speed", "wind_from", "sigma",
                     "weight", "method", "tolerance"):
            getattr(self, name).observe(guarded(state, self._writer(name), on_error=self._refresh), "value")
        self.scenario.observe(guarded(state, self._on_scenario_choice, on_error=self._refresh), "value")
        self.upload.observe(guarded(state, self._on_upload), "value")
        self.geozones_upload.observe(guarded(state, self._on_geozones_upload), "value")
        self.clear_geozones.on_click(guarded(state, lambda _: state.clear_geozones()))
        self.refine.on_click(guarded(state, self._refine))
        # state → widgets
        state.observe(guarded(state, self._refresh), ["scenario", "r", "r_mode", "vehicle", "impact_rule", "altitude",
                                                      "wind_speed", "wind_from", "sigma", "weight", "method",
                                                      "tolerance"])
        state.observe(guarded(state, self._on_exposure), "exposure")
        state.observe(guarded(state, self._on_downloads),
                      ["selected_route", "frontier", "route_table", "altitude", "vehicle"])
        state.observe(guarded(state, self._on_risk_downloads), ["risk_table", "replan_result"])
        state.observe(guarded(state, self._on_refinable), ["frontier", "selected_route", "busy", "progress",
                                                           "progress_message"])
        state.observe(guarded(state, self._on_geozones), ["geozones", "geozones_no_fly"])
        self._refresh()
        self._on_geozones()
        self._on_refinable()
        self._on_exposure()
        self._on_downloads()
        self._on_risk_downloads()

    # --- the risk model: zone preset and critical area ------------------------------------
    def _risk_model_widgets(self, state) -> list:
        """The zone-preset and critical-area controls, wired both ways, and their help text."""
        self.zones_preset = _classed(widgets.ToggleButtons(
            options=[("paper (Su 2022)", "su2022"), ("skyrisk's own", "skyrisk")], description="zone classes",
            tooltips=["Su, Xu and Inalhan (DASC 2022), Tables I-II as published (MODUM classes)",
                      "this project's land-use classes and assumed factors"],
            style={"button_width": "9.5em"}), "skyrisk-zones-preset")
        self.critical_area_model = _classed(widgets.Dropdown(
            options=[("Dalamagkidis (skyrisk)", "dalamagkidis"), ("JARUS, SORA Annex F (casex)", "jarus"),
                     ("JARUS, no obstacles (casex)", "jarus_no_obstacles")],
            description="critical area", style=_WIDE, layout=widgets.Layout(width="100%")),
            "skyrisk-critical-area-model")
        self.risk_model_help = _classed(widgets.HTML(
            "<small>Zone classes: the paper's shelter factors (Table II) are used as published. A larger "
            "factor means more shelter, so the table shelters a Central Business District (0.25) less than "
            "a High Street (0.8) and &lsquo;None&rsquo; most (1). Critical area: a person's exposed area of one "
            "impact, by the project's formula (Dalamagkidis et al. 2008) or the JARUS model of SORA "
            "Annex F as casex implements it.</small>"), "skyrisk-risk-model-help")
        for name in ("zones_preset", "critical_area_model"):
            getattr(self, name).observe(guarded(state, self._writer(name), on_error=self._refresh_risk_model), "value")
        state.observe(guarded(state, self._refresh_risk_model), ["zones_preset", "critical_area_model"])
        self._refresh_risk_model()
        return [_section("risk model"), self.zones_preset, self.critical_area_model, self.risk_model_help]

    def _refresh_risk_model(self, change=None):
        with self._sync.hold():
            self.zones_preset.value = self.state.zones_preset
            self.critical_area_model.value = self.state.critical_area_model

    # --- options ------------------------------------------------------------------------
    def _fill_options(self):
        from skyrisk.scenarios import SCENARIOS

        if self.state.scenario.name not in SCENARIOS:  # a scenario given by the caller: keep it on offer
            self._scenarios[self.state.scenario.name] = self.state.scenario
        with self._sync.hold():
            self.scenario.options = list(SCENARIOS) + [n for n in self._scenarios if n not in SCENARIOS]
            try:
                from skyrisk.models import VEHICLES
            except ImportError:
                VEHICLES = None
            if VEHICLES is None:
                self.vehicle.options = [self.state.vehicle]
                self.vehicle.disabled = True
            else:
                self.vehicle.options = sorted(VEHICLES)
            try:
                from skyrisk.models import IMPACT_RADIUS_RULES
            except ImportError:
                IMPACT_RADIUS_RULES = (self.state.impact_rule,)
            labels = {"descent": "descent + wind drift", "easa_1to1": "EASA 1:1 (r = altitude)"}
            self.impact_rule.options = [(labels.get(k, k), k) for k in IMPACT_RADIUS_RULES]

    # --- widget → state ------------------------------------------------------------------
    def _writer(self, name):
        def write(change):
            if self._sync.active:
                return
            setattr(self.state, name, change["new"])
        write.__qualname__ = f"ControlsView.write_{name}"
        return write

    def _on_scenario_choice(self, change):
        if self._sync.active or change["new"] == self.state.scenario.name:
            return
        name = change["new"]  # built where the numerics run (make app's worker holds them all)
        scenario = self._scenarios[name] if name in self._scenarios else self.state.compute.scenario(name)
        self.state.load_scenario(scenario)
        self.state.show_info(f"scenario {self.state.scenario.name!r}: {self.state.scenario.description}")

    def _on_upload(self, change):
        if self._sync.active or not change["new"]:
            return
        item = change["new"][0]
        name = item.get("name") or "upload"
        try:
            if int(item.get("size") or 0) > MAX_UPLOAD_BYTES:
                self.state.show_error(f"flight plan {name!r} is {int(item['size']):,} bytes, more than the "
                                      f"{MAX_UPLOAD_BYTES:,} bytes accepted")
                return
            self.state.load_flight_plan(bytes(item["content"]), name=name)
        finally:
            with self._sync.hold():
                self.upload.value = ()  # the same file can be uploaded again

    def _on_geozones_upload(self, change):
        if self._sync.active or not change["new"]:
            return
        item = change["new"][0]
        name = item.get("name") or "upload"
        try:
            if int(item.get("size") or 0) > MAX_GEOZONES_BYTES:
                self.state.show_error(f"geozones {name!r} are {int(item['size']):,} bytes, more than the "
                                      f"{MAX_GEOZONES_BYTES:,} bytes accepted; cut the file to the zones around the grid")
                return
            self.state.load_geozones(bytes(item["content"]), name=name)
        finally:
            with self._sync.hold():
                self.geozones_upload.value = ()  # the same file can be uploaded again

    # --- state → widgets -----------------------------------------------------------------
    def _on_geozones(self, change=None):
        s = self.state
        zones = s.geozones
        self.clear_geozones.disabled = zones is None
        if zones is None:
            self.geozones_status.value = ("<small>no geozones: load an ED-269 or ED-318 file to route around its "
                                          "prohibited zones and list the zones each segment crosses</small>")
            return
        counts = ", ".join(f"{n:,} {html.escape(r.replace('_', ' ').lower())}" for r, n in zones.counts().items())
        name = html.escape(s.geozones_name or "uploaded file")
        self.geozones_status.value = (
            f"<small><b>{name}</b>: {fmt.count(len(zones), 'zone volume')}{' (' + counts + ')' if counts else ''}; "
            f"routes avoid {fmt.count(len(s.geozones_no_fly), 'polygon')} ({'/'.join(GEOZONE_AVOID).lower()}) "
            "on this grid</small>")

    def _refresh(self, change=None):
        s = self.state
        d = s.grid.cell_size
        with self._sync.hold():
            if s.scenario.name in self.scenario.options:
                self.scenario.value = s.scenario.name
            top = max(500.0, 2.0 * s.scenario.r, s.r)
            self.r.max = min(max(top, s.r), s.max_r()) if s.r <= s.max_r() else s.r
            self.r.min = min(1.0, s.r)
            self.r.value = s.r
            self.r.disabled = s.r_mode == "vehicle"
            self.r_mode.value = s.r_mode
            if s.vehicle in self.vehicle.options:
                self.vehicle.value = s.vehicle
            if s.impact_rule in [v for _, v in self.impact_rule.options]:
                self.impact_rule.value = s.impact_rule
            self.altitude.value = s.altitude
            self.wind_speed.value = s.wind_speed
            self.wind_from.value = s.wind_from
            self.sigma.min, self.sigma.max, self.sigma.step = d, MAX_SIGMA_CELLS * d, d
            self.sigma.value = s.sigma
            self.weight.value = s.weight
            self.method.value = s.method
            self.tolerance.value = s.tolerance
            self.tolerance.disabled = s.method != "tolerance"
        self._vehicle_info()

    def _refine(self, _=None):
        self._refining = self.state.refine_frontier() is not None
        self._on_refinable()

    def _on_refinable(self, change=None):
        s = self.state
        f = s.frontier
        self.refine.disabled = s.busy or f is None or s.selected_route is None or f.method == "exact"
        # Its progress beside the button that started it (the bar under the plot may be out of sight).
        self._refining = getattr(self, "_refining", False) and s.busy
        self.refine_status.value = (f"<small>⏳ {html.escape(s.progress_message or 'starting')} "
                                    f"({s.progress:.0%})</small>" if self._refining else "")

    def _vehicle_info(self):
        s = self.state
        try:
            from skyrisk.models import VEHICLES, impact_radius
        except ImportError:
            self.vehicle_info.value = ("<small>vehicle models (skyrisk.models.vehicles, skyrisk.models.impact) are not available: "
                                       "r is set by hand</small>")
            return
        v = VEHICLES.get(s.vehicle)
        if v is None:
            self.vehicle_info.value = ""
            return
        try:
            r = float(impact_radius(v, s.altitude, wind_speed=s.wind_speed, rule=s.impact_rule))
            r_text = f"{r:,.1f} m"
        except ValueError as exc:
            r_text = html.escape(str(exc))
        used = "used as r" if s.r_mode == "vehicle" else "not used: r is manual"
        self.vehicle_info.value = (
            f"<small>{html.escape(v.kind.replace('_', ' '))}, {v.mass:g} kg, cruise {v.cruise_speed:g} m/s, "
            f"crash-rate class {html.escape(v.crash_rate_class)}; at {s.altitude:g} m in {s.wind_speed:g} m/s wind "
            f"its impact radius is <b>{r_text}</b> ({used}; r is a half-width on both sides, so the wind's "
            "direction does not change it).</small>"
        )

    def _on_exposure(self, change=None):
        e = self.state.exposure
        if e is None:
            for label in (self.exposure_length, self.exposure_additive, self.exposure_buffer, self.exposure_union,
                          self.exposure_efr):
                label.value = "–"
            self.exposure_outside.value = ("<small>draw a path of at least two distinct vertices</small>")
            return
        self.exposure_length.value = fmt.length(e["length_m"])
        self.exposure_additive.value = fmt.people(e["people_additive"])
        self.exposure_buffer.value = fmt.people(e["people_buffer"])
        self.exposure_union.value = fmt.people(e["people_union"])
        self.exposure_efr.value = fmt.efr(e["efr_per_flight_hour"])
        out = e["outside_fraction"]
        self.exposure_outside.value = (
            f'<span style="color:#b35900">⚠ {fmt.percent(out)} of the buffer lies outside the grid, where nobody is '
            "counted</span>" if out > 0 else "")

    def _on_downloads(self, change=None):
        s = self.state
        if s.selected_route is None:
            self.download_geojson.value = "<small>select a route in the plot to download it as GeoJSON</small>"
        else:
            try:
                text = geojson_text(s.selected_route_geojson())
            except ValueError as exc:
                self.download_geojson.value = f"<small>{html.escape(str(exc))}</small>"
            else:
                name = f"skyrisk-route-{s.selected_route}"
                others = " · ".join(
                    f'<a class="skyrisk-download-other" download="{name}{ext}" href="{data_url(raw, mime)}">{label}</a>'
                    for label, ext, mime, raw in route_downloads(s.selected_route_plan()))
                self.download_geojson.value = (
                    f'<a class="skyrisk-download-link" download="{name}.geojson" '
                    f'href="{data_url(text, "application/geo+json")}">⬇ route {s.selected_route} as GeoJSON '
                    f"flight plan</a>" + (f"<br><small>to fly it: {others}</small>" if others else ""))
        csv_text = s.route_table_csv()
        if not csv_text:
            self.download_csv.value = "<small>compute the frontier to download its route table (CSV)</small>"
        else:
            note = "" if s.route_table[0]["people_union"] is not None else " (union and EFR still being computed)"
            self.download_csv.value = (
                f'<a class="skyrisk-download-link" download="skyrisk-routes.csv" '
                f'href="{data_url(csv_text, "text/csv")}">⬇ route table '
                f'({fmt.count(len(s.route_table), "route")}) as CSV</a>'
                f"<small>{note}</small>")

    def _on_risk_downloads(self, change=None):
        s = self.state
        csv_text = s.risk_table_csv()
        if not csv_text:
            self.download_risk_csv.value = "<small>draw a path to download its segment risk table (CSV)</small>"
        else:
            self.download_risk_csv.value = (
                f'<a class="skyrisk-download-link" download="skyrisk-segment-risk.csv" '
                f'href="{data_url(csv_text, "text/csv")}">⬇ segment risk of the {html.escape(s.risk_source)} '
                f"({fmt.count(len(s.risk_table), 'segment')}) as CSV</a>")
        result = s.replan_result
        if result is None:
            self.download_replanned.value = ""
        else:
            text = geojson_text(result.plan.to_geojson())
            self.download_replanned.value = (
                f'<a class="skyrisk-download-link" download="skyrisk-replanned.geojson" '
                f'href="{data_url(text, "application/geo+json")}">⬇ replanned route ({result.method}) as GeoJSON '
                "flight plan</a>")
