"""The map: population density, the editable path and the selected route on ipyleaflet.

The grid is warped from its metric CRS to Web Mercator (what Leaflet draws) and shown as a PNG
image overlay with a colour bar; cells with nobody are transparent.

Base layers. OpenStreetMap tiles need the network; without it they fail and leave grey
squares. So there is always a "blank" base layer too: one light-grey tile embedded as a
``data:`` URL, which needs nothing, under the same overlay (and under failed OSM tiles). The LayersControl switches between
them. With ``MapView(state, offline=True)``, or the environment variable ``SKYRISK_OFFLINE=1``
(read when the map is built, e.g. ``SKYRISK_OFFLINE=1 make app``), only the blank base layer is
added, so the browser never asks for a tile.

Path editing. The path is one polyline of a ``GeomanDrawControl`` (draw, edit, remove); every
change the front end reports is written to :attr:`AppState.path`, reprojected from lon/lat to
the grid's CRS with pyproj. Clicking (or tapping) the map puts a vertex into the path's nearest segment
(:func:`skyrisk.dashboard.path_edit.insert_vertex`; beyond the goal it extends the path) while "click adds vertices" is on
(the default), and "clear path" empties it. CSS classes for browser tests: the path
``skyrisk-path``, its vertices ``skyrisk-path-vertex`` (first ``skyrisk-path-start``, last
``skyrisk-path-goal``), the selected route ``skyrisk-selected-route``; the map widget
``skyrisk-map``, the toolbar buttons ``skyrisk-click-mode``, ``skyrisk-undo-vertex``,
``skyrisk-clear-path``, the vertex count ``skyrisk-path-count``.

Segment risk. The "segment risk" ``LayerGroup`` (:attr:`MapView.risk_layer`) draws
:attr:`AppState.risk_table`: one wide band per segment coloured by log10 of its ``total_per_fh``
(:mod:`skyrisk.dashboard._risk_style`: grey up to the threshold, warm above; SVG class
``skyrisk-risk-segment``), and under each segment over the threshold a wider vermillion halo
(``skyrisk-risk-over``). The bands lie in their own pane (:data:`RISK_PANE`) under the path and
the routes, which keep their own colours (:mod:`skyrisk.dashboard.palette`: the path blue, the
selected route black and dashed). ipyleaflet 0.20's ``Polyline`` has no ``className`` option, so
both are ``GeoJSON`` layers with one styled feature per segment (fewer widgets, too). The
replanned route (:attr:`AppState.replan_result`) is a dotted bluish-green line,
``path.skyrisk-replanned-route``; the legend ``.skyrisk-risk-legend``.

Legend and inspection. Under the map, :attr:`MapView.layer_legend` names every layer shown
(:func:`skyrisk.dashboard.legend.layers_legend_html`) and :attr:`MapView.inspector` says what the
pointer is over: a cell's people, a zone's class, density and shelter, an airport zone, a TFR,
a segment's risk row (:class:`skyrisk.dashboard.legend.MapInspector`). Panes keep the order
density < zones, roads, airspace and geozones < risk bands < path and routes (:data:`MAP_PANES`).

Geozones. The "geozones" layer (:attr:`MapView.geozones_layer`) draws the loaded U-space zones
(:attr:`AppState.geozones`) over the map's area, at most :data:`MAX_MAP_GEOZONES` volumes, one
feature each, filled by restriction in the Okabe–Ito colours of
:data:`skyrisk.dashboard._risk_style.GEOZONE_COLOURS` (SVG class ``skyrisk-geozone`` and
``skyrisk-geozone-<restriction>``, lower case with hyphens, e.g. ``skyrisk-geozone-req-authorisation``;
time-limited zones dashed). Hovering a zone shows its
name, identifier, restriction, height band and message in ``.skyrisk-geozone-info`` under the map,
beside the legend ``.skyrisk-geozone-legend``.
"""

from __future__ import annotations

import math
import os

import ipyleaflet
import ipywidgets as widgets
import numpy as np

from skyrisk.population import PopulationGrid

from . import _format as fmt
from ._colormaps import COLORMAPS
from ._guard import Syncing, guarded
from ._risk_style import (
    OVER_COLOUR,
    REPLANNED_COLOUR,
    geozone_colour,
    geozone_legend_html,
    risk_colours,
    risk_legend_html,
)
from .density import DENSITY_COLORMAP, density_range, png_data_url
from .legend import MapInspector, layers_legend_html
from .map_fit import ZOOM_SNAP, fit_view, initial_zoom, same_view
from .palette import (
    AIRPORT_COLOUR,
    PATH_COLOUR,
    ROAD_COLOUR,
    SELECTED_COLOUR,
    TFR_COLOUR,
    ZONE_COLOURS,
    ZONE_OTHER_COLOUR,
)
from .path_edit import insert_vertex, insertion_index

__all__ = [
    "population_overlay",
    "scenario_layers",
    "colour_bar_html",
    "blank_basemap",
    "osm_basemap",
    "is_offline",
    "Projection",
    "MapView",
    "PATH_COLOUR",
    "SELECTED_COLOUR",
    "MAX_MAP_GEOZONES",
    "geozone_features",
    "geozone_info_html",
]

RISK_PANE = "skyriskRisk"
"""The Leaflet pane of the segment-risk bands (z-index 395, under the overlay pane's path and
routes at 400), so that the path and the selected route keep their own colours over them."""

CONTEXT_PANE = "skyriskContext"
"""The pane of what the scenario shows around the flight (functional zones, roads, airport
zones, TFRs, geozones; z-index 380): over the density, under the risk bands."""

DENSITY_PANE = "skyriskDensity"
"""The pane of the population overlay (z-index 350): over the base map, under everything else."""

MAP_PANES = {DENSITY_PANE: {"zIndex": "350"}, CONTEXT_PANE: {"zIndex": "380"}, RISK_PANE: {"zIndex": "395"}}
"""The map's own panes, bottom to top (Leaflet's overlay pane, with the path and routes, is at 400)."""

BLANK_COLOUR = (244, 243, 240)
"""RGB of the blank base layer: a light neutral under the density overlay."""

MAX_MAP_GEOZONES = 2000
"""Most geozone volumes drawn (each is a GeoJSON feature sent to the browser; a circle has 256
vertices); the legend says when a file has more over the map."""

OFFLINE_ENV = "SKYRISK_OFFLINE"
"""Environment variable: 1 / true / yes / on → blank base layer only, no tile requests."""


def population_overlay(grid: PopulationGrid, opacity: float = 0.75, compute=None) -> ipyleaflet.ImageOverlay:
    """The grid's density as an ImageOverlay in lon/lat bounds (:func:`skyrisk.dashboard.density.density_image`,
    by ``compute``: default this process)."""
    if compute is None:
        from .compute import LocalCompute

        compute = LocalCompute()
    url, bounds = compute.run("density_image", {"grid": grid})
    return ipyleaflet.ImageOverlay(url=url, bounds=bounds, opacity=opacity, name="population density")


def colour_bar_html(grid: PopulationGrid) -> widgets.HTML:
    """The overlay's density scale [persons/km²] as an HTML colour bar (no figure to render).

    A CSS gradient through the colour map at the log-spaced stops of :func:`population_overlay`,
    with ticks at the powers of ten; CSS class ``skyrisk-colour-bar``.
    """
    vmin, vmax = density_range(grid)
    lo, hi = math.log10(vmin), math.log10(vmax)
    cmap = COLORMAPS[DENSITY_COLORMAP]
    stops = ", ".join(
        f"rgb({int(255 * r)},{int(255 * g)},{int(255 * b)}) {100 * k / 15:.1f}%"
        for k, (r, g, b, _) in enumerate(cmap(np.linspace(0.0, 1.0, 16))))
    ticks = []
    span = hi - lo if hi > lo else 1.0
    for e in range(math.ceil(lo - 1e-9), math.floor(hi + 1e-9) + 1):
        left = 100 * (e - lo) / span
        label = f"{10 ** e:,.0f}" if e >= 0 else f"{10.0 ** e:g}"
        # The side padding holds half of an end tick's label, which is centred on the bar's end.
        ticks.append(f'<span style="position:absolute;left:{left:.1f}%;transform:translateX(-50%)">{label}</span>')
    bar = (
        '<div class="skyrisk-colour-bar" style="background:rgba(255,255,255,0.85);padding:4px 24px 2px;'
        'border-radius:4px;font-size:11px;width:230px;line-height:1.2;white-space:nowrap">'
        '<div style="text-align:center">residents per km²</div>'
        f'<div style="height:10px;background:linear-gradient(to right, {stops});border:1px solid #999"></div>'
        f'<div style="position:relative;height:14px">{"".join(ticks)}</div></div>'
    )
    return widgets.HTML(bar)


# --- base layers ----------------------------------------------------------------------------




def _geojson(geoms, properties) -> dict:
    import shapely

    return {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": props, "geometry": shapely.geometry.mapping(g)}
        for g, props in zip(geoms, properties) if g is not None and not g.is_empty]}


def scenario_layers(scenario) -> list:
    """Map layers for what a scenario carries: functional zones, roads, airport zones, TFRs.

    Each is an ipyleaflet GeoJSON layer in lon/lat, named for the layers control, where each can
    be switched off; zones are drawn translucent over the density.
    """
    layers = []
    zones = getattr(scenario, "zones", None)
    if zones is not None and len(zones):
        z = zones.to_crs(4326)
        props = [{"zone_class": str(c), "index": k} for k, c in enumerate(z["zone_class"])]
        layers.append(ipyleaflet.GeoJSON(
            data=_geojson(z.geometry, props), name="functional zones", pm_ignore=True, pane=CONTEXT_PANE,
            style={"weight": 0.5, "color": "#555555", "fillOpacity": 0.2},
            style_callback=lambda f: {"fillColor": ZONE_COLOURS.get(f["properties"]["zone_class"], ZONE_OTHER_COLOUR)}))
    roads = getattr(scenario, "roads", None)
    if roads is not None and len(roads):
        r = roads.to_crs(4326)
        props = [{"road_class": str(c), "speed_kmh": round(float(v) * 3.6)} for c, v in zip(r["road_class"], r["speed_m_s"])]
        layers.append(ipyleaflet.GeoJSON(data=_geojson(r.geometry, props), name="roads", pm_ignore=True, pane=CONTEXT_PANE,
                                         style={"weight": 1, "color": ROAD_COLOUR, "fillColor": ROAD_COLOUR, "fillOpacity": 0.6}))
    for airport in getattr(scenario, "airports", None) or ():
        geoms = [airport.lonlat(name) for name in airport.names]
        layers.append(ipyleaflet.GeoJSON(
            data=_geojson(geoms, [{"zone": n, "airport": str(getattr(airport, "airport", "") or "")}
                              for n in airport.names]), pm_ignore=True, pane=CONTEXT_PANE,
            name=f"airport zones {getattr(airport, 'airport', '') or ''}".strip(),
            style={"weight": 1.5, "color": AIRPORT_COLOUR, "fillOpacity": 0.05, "dashArray": "4 3"}))
    tfrs = getattr(scenario, "tfrs", None) or ()
    if tfrs:
        import shapely

        geoms = []
        for tfr in tfrs:
            proj = Projection(tfr.epsg)
            geoms.append(shapely.transform(tfr.polygon(), lambda xy, proj=proj: proj.to_lonlat(xy)))
        layers.append(ipyleaflet.GeoJSON(
            data=_geojson(geoms, [{"name": t.name, "floor_m": t.floor_m, "ceiling_m": t.ceiling_m} for t in tfrs]),
            name="flight restrictions", pm_ignore=True, pane=CONTEXT_PANE,
            style={"weight": 2, "color": TFR_COLOUR, "fillOpacity": 0.08}))
    return layers


def _limit_text(value: float, reference: str) -> str:
    return "unlimited" if math.isinf(value) else f"{value:g} m {reference}"


def geozone_features(zones, lonlat_bounds=None, max_features: int = MAX_MAP_GEOZONES) -> tuple[list, int]:
    """GeoJSON features (lon/lat) of the geozone volumes over ``lonlat_bounds``, and how many there are.

    Parameters
    ----------
    zones : skyrisk.models.airspace.geozones.GeoZones
    lonlat_bounds : ((lat0, lon0), (lat1, lon1)), optional
        The map's area (an ImageOverlay's bounds); default every zone.
    max_features : int
        Most features returned, in file order.

    Returns
    -------
    (list of dict, int)
        The features (properties ``identifier``, ``name``, ``restriction``, ``message``, ``floor``,
        ``ceiling``, ``when`` and a ``style``) and the number of volumes over the area.
    """
    import shapely

    if lonlat_bounds is not None:
        (lat0, lon0), (lat1, lon1) = lonlat_bounds
        zones = zones.intersecting(shapely.box(min(lon0, lon1), min(lat0, lat1), max(lon0, lon1), max(lat0, lat1)))
    features = []
    for z in list(zones)[:max_features]:
        colour = geozone_colour(z.restriction)
        prohibited = z.restriction == "PROHIBITED"
        features.append({"type": "Feature", "geometry": shapely.geometry.mapping(z.polygon), "properties": {
            "identifier": z.identifier, "name": z.name or "", "restriction": z.restriction,
            "message": z.message or "", "volume": z.volume,
            "floor": _limit_text(z.floor_m, z.floor_reference), "ceiling": _limit_text(z.ceiling_m, z.ceiling_reference),
            "when": "permanent" if z.permanent else "at times only",
            "style": {"color": colour, "fillColor": colour, "weight": 2 if prohibited else 1.5, "opacity": 0.9,
                      "fillOpacity": 0.3 if prohibited else 0.18,
                      "className": f"skyrisk-geozone skyrisk-geozone-{z.restriction.lower().replace('_', '-')}",
                      **({} if z.permanent else {"dashArray": "6 4"})}}})  # dashed: active at times only
    return features, len(zones)


def geozone_info_html(properties: dict | None) -> str:
    """What hovering a geozone shows: name, identifier, restriction, band, times and its message."""
    import html

    if not properties:
        return "<small>hover a geozone to read its message</small>"
    p = {k: html.escape(str(properties.get(k, "") or "")) for k in
         ("identifier", "name", "restriction", "message", "floor", "ceiling", "when")}
    colour = geozone_colour(str(properties.get("restriction", "")))
    title = p["name"] or p["identifier"]
    return (f'<div style="font-size:12px;max-width:28em;white-space:normal"><b>{title}</b> '
            f'<span style="color:{colour};font-weight:600">{p["restriction"]}</span>'
            f'<br><small>{p["identifier"]} · {p["floor"]} to {p["ceiling"]} · {p["when"]}</small>'
            + (f"<br>{p['message']}" if p["message"] else "") + "</div>")


def _blank_tile_url() -> str:
    return png_data_url(np.full((256, 256, 3), BLANK_COLOUR, dtype=np.uint8))


def blank_basemap() -> ipyleaflet.TileLayer:
    """A base layer needing no network: every tile is one embedded light-grey PNG."""
    return ipyleaflet.TileLayer(url=_blank_tile_url(), name="blank", base=True, attribution="",
                                max_zoom=22, max_native_zoom=22)


def osm_basemap() -> ipyleaflet.TileLayer:
    """OpenStreetMap's standard tiles as a base layer (needs the network)."""
    layer = ipyleaflet.basemap_to_tiles(ipyleaflet.basemaps.OpenStreetMap.Mapnik)
    layer.base = True
    layer.name = "OpenStreetMap"
    return layer


def is_offline(offline: bool | None = None) -> bool:
    """``offline`` if given, else whether ``SKYRISK_OFFLINE`` is 1 / true / yes / on."""
    if offline is not None:
        return bool(offline)
    return os.environ.get(OFFLINE_ENV, "").strip().lower() in ("1", "true", "yes", "on")


# --- coordinates ------------------------------------------------------------------------------


def _transform(transformer, points) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) == 1:  # pyproj's single-point path wants Python floats
        return np.array([transformer.transform(float(p[0, 0]), float(p[0, 1]))], dtype=float)
    a, b = transformer.transform(p[:, 0], p[:, 1])
    return np.column_stack([a, b])


class Projection:
    """lon/lat (EPSG:4326) ↔ the grid's projected CRS [m], with cached pyproj transformers."""

    def __init__(self, epsg: int):
        import pyproj

        self.epsg = int(epsg)
        self._to_lonlat = pyproj.Transformer.from_crs(self.epsg, 4326, always_xy=True)
        self._to_xy = pyproj.Transformer.from_crs(4326, self.epsg, always_xy=True)

    def to_lonlat(self, xy) -> np.ndarray:
        """(n, 2) x, y [m] → (n, 2) lon, lat [deg]."""
        return _transform(self._to_lonlat, xy)

    def to_xy(self, lonlat) -> np.ndarray:
        """(n, 2) lon, lat [deg] → (n, 2) x, y [m]; raises ValueError outside the CRS's domain."""
        xy = _transform(self._to_xy, lonlat)
        if not np.isfinite(xy).all():
            raise ValueError(f"a point of the path lies outside the domain of EPSG:{self.epsg}")
        return xy


# --- the view ---------------------------------------------------------------------------------

MIN_FIT_PX = 120
"""A map reported smaller than this [px] is not laid out yet (hidden): it is fitted when shown."""

REFIT_PX = 8
"""A fitted map is fitted again when its size changes by more than this [px]."""

_EMPTY = {"type": "FeatureCollection", "features": []}

_PATH_STYLE = {"color": PATH_COLOUR, "weight": 4, "opacity": 0.95, "className": "skyrisk-path"}
_VERTEX_STYLE = {"radius": 5, "weight": 2, "color": PATH_COLOUR, "fillColor": "#ffffff", "fillOpacity": 1.0}
_SELECTED_STYLE = {"color": SELECTED_COLOUR, "weight": 4, "opacity": 0.9, "dashArray": "10 6",
                   "className": "skyrisk-selected-route"}


_REPLANNED_STYLE = {"color": REPLANNED_COLOUR, "weight": 4, "opacity": 0.95, "dashArray": "2 7",
                    "className": "skyrisk-replanned-route"}


class MapView:
    """The map of the state's scenario, its editable path and its selected route.

    Parameters
    ----------
    state : AppState
    offline : bool, optional
        Only the blank base layer (no tile requests); default from ``SKYRISK_OFFLINE``.

    Attributes
    ----------
    widget : ipywidgets.VBox
        What to display: a toolbar and the map, or a notice when the grid has no CRS.
    map : ipyleaflet.Map or None
    draw : ipyleaflet.GeomanDrawControl or None
        Its ``data`` holds the path as one LineString feature.
    vertices_layer, selected_layer : ipyleaflet.GeoJSON or None
    """

    def __init__(self, state, offline: bool | None = None):
        self.state = state
        self.offline = is_offline(offline)
        self._sync = Syncing()
        self._from_draw = False
        self.map = self.draw = self.overlay = None
        self.vertices_layer = self.selected_layer = None
        self.risk_layer = self.risk_segments_layer = self.risk_over_layer = self.replanned_layer = None
        self.risk_legend = None
        self.geozones_layer = None
        self.geozone_legend = widgets.HTML()
        self.geozone_info = widgets.HTML()
        self.geozone_info.add_class("skyrisk-geozone-info")
        self.inspector = MapInspector(state)
        self.layer_legend = widgets.HTML()
        self.projection: Projection | None = None

        self.click_mode = widgets.ToggleButton(value=True, description="click adds vertices", icon="map-marker",
                                               tooltip="While on, a click on the map adds a vertex where it is nearest the path",
                                               layout=widgets.Layout(width="auto"))
        self.click_mode.add_class("skyrisk-click-mode")
        self.undo_button = widgets.Button(description="undo vertex", icon="undo", tooltip="Remove the path's last vertex",
                                          layout=widgets.Layout(width="auto"))
        self.undo_button.add_class("skyrisk-undo-vertex")
        self.clear_button = widgets.Button(description="clear path", icon="trash", tooltip="Remove every vertex",
                                           layout=widgets.Layout(width="auto"))
        self.clear_button.add_class("skyrisk-clear-path")
        self.count_label = widgets.Label()
        self.count_label.add_class("skyrisk-path-count")
        self.undo_button.on_click(guarded(state, self._undo))
        self.clear_button.on_click(guarded(state, self._clear))
        self.toolbar = widgets.HBox([self.click_mode, self.undo_button, self.clear_button, self.count_label],
                                    layout=widgets.Layout(flex_flow="row wrap", align_items="center"))
        self.notice = widgets.HTML()
        self.notice.add_class("skyrisk-map-unavailable")
        self.widget = widgets.VBox(layout=widgets.Layout(flex="1 1 520px", min_width="360px"))
        self.widget.add_class("skyrisk-map-view")

        state.observe(guarded(state, self._on_scenario), "scenario")
        state.observe(guarded(state, self._on_path), "path")
        state.observe(guarded(state, self._on_selection), ["selected_route", "frontier"])
        state.observe(guarded(state, self._on_risk), ["risk_table", "threshold"])
        state.observe(guarded(state, self._on_replan), "replan_result")
        state.observe(guarded(state, self._on_geozones), "geozones")
        self._on_scenario()

    # --- building -----------------------------------------------------------------------
    def _on_scenario(self, change=None):
        old = self.map
        grid = self.state.grid
        if grid.crs is None:
            self.map = self.draw = self.overlay = self.vertices_layer = self.selected_layer = None
            self.risk_layer = self.risk_segments_layer = self.risk_over_layer = self.replanned_layer = None
            self.risk_legend = None
            self.geozones_layer = None
            self.projection = None
            self.scenario_layers = []
            self.notice.value = (
                f"<b>No map for scenario {self.state.scenario.name!r}:</b> its grid is in a local frame "
                "without a CRS, so it cannot be placed on a map. The path (set it in code: "
                "<code>state.path = [[x, y], ...]</code> in metres), the exposure numbers and the Pareto "
                "frontier all still work."
            )
            self.widget.children = [self.notice]
        else:
            self._build(grid)
            self.widget.children = [self.toolbar, self.map, self.legends]
        if old is not None:
            old.close()
        self._on_path()
        self._on_selection()
        self._on_risk()
        self._on_replan()
        self._on_geozones()

    def _build(self, grid: PopulationGrid):
        self.projection = Projection(grid.crs)
        self.overlay = population_overlay(grid, compute=self.state.compute)
        self.overlay.pane = DENSITY_PANE
        bounds = self.overlay.bounds
        (lat0, lon0), (lat1, lon1) = bounds
        bases = (blank_basemap(),) if self.offline else (blank_basemap(), osm_basemap())
        m = ipyleaflet.Map(layers=bases, center=((lat0 + lat1) / 2, (lon0 + lon1) / 2), zoom=initial_zoom(bounds),
                           zoom_snap=ZOOM_SNAP, scroll_wheel_zoom=True, double_click_zoom=False, panes=MAP_PANES,
                           layout=widgets.Layout(height="520px", width="100%"))
        m.add_class("skyrisk-map")
        m.add(self.overlay)
        self.scenario_layers = scenario_layers(self.state.scenario)
        for layer in self.scenario_layers:
            m.add(layer)
        self.selected_layer = ipyleaflet.GeoJSON(data=_EMPTY, style=_SELECTED_STYLE, name="selected route",
                                                 pm_ignore=True)
        self.vertices_layer = ipyleaflet.GeoJSON(data=_EMPTY, point_style=_VERTEX_STYLE, name="path vertices",
                                                 pm_ignore=True)
        self.risk_over_layer = ipyleaflet.GeoJSON(data=_EMPTY, name="segments over the threshold", pm_ignore=True,
                                                  pane=RISK_PANE)
        self.risk_segments_layer = ipyleaflet.GeoJSON(data=_EMPTY, name="segment risk", pm_ignore=True, pane=RISK_PANE)
        self.risk_layer = ipyleaflet.LayerGroup(layers=(self.risk_over_layer, self.risk_segments_layer),
                                                name="segment risk", pm_ignore=True)
        self.replanned_layer = ipyleaflet.GeoJSON(data=_EMPTY, style=_REPLANNED_STYLE, name="replanned route",
                                                  pm_ignore=True)
        self.geozones_layer = ipyleaflet.GeoJSON(data=_EMPTY, name="geozones", pm_ignore=True, pane=CONTEXT_PANE,
                                                 hover_style={"fillOpacity": 0.45, "weight": 3})
        self.geozones_layer.on_hover(guarded(self.state, self._on_geozone_hover))
        m.add(self.geozones_layer)
        m.add(self.risk_layer)
        m.add(self.replanned_layer)
        m.add(self.selected_layer)
        m.add(self.vertices_layer)
        self.draw = ipyleaflet.GeomanDrawControl(
            position="topleft", polyline={"pathOptions": dict(_PATH_STYLE)}, polygon={}, circlemarker={},
            marker={}, circle={}, rectangle={}, text={}, edit=True, remove=True, drag=False, cut=False,
            rotate=False,
        )
        self.draw.observe(guarded(self.state, self._on_draw_data), "data")
        m.add(self.draw)
        # The legends sit under the map, not on it: on it they hid the scenario's south-east corner
        # and the control's box clipped the colour bars' end labels.
        self.risk_legend = widgets.HTML(risk_legend_html(self.state.threshold))
        self.layer_legend.value = layers_legend_html(self.state.scenario)
        scales = widgets.HBox([self.layer_legend, self.geozone_info, self.geozone_legend, colour_bar_html(grid),
                               self.risk_legend],
                              layout=widgets.Layout(flex_flow="row wrap", justify_content="flex-start",
                                                    grid_gap="8px", overflow="visible"))
        self.legends = widgets.VBox([self.inspector.widget, scales],
                                    layout=widgets.Layout(overflow="visible"))
        self.legends.add_class("skyrisk-map-legends")
        m.add(ipyleaflet.LayersControl(position="topright"))
        m.add(ipyleaflet.ScaleControl(position="bottomleft", imperial=False))
        m.on_interaction(guarded(self.state, self._on_interaction))
        m.observe(guarded(self.state, self._fit_to_page), ["right", "bottom"])
        self.map = m
        self.inspector.attach(self)

    def _fit_to_page(self, change):
        """When the browser reports the map's size in pixels, fit the grid to it, clear of the
        buttons: the first time, and after a change of size while the view is still the fitted one
        and the map has not been clicked or dragged."""
        m = change["owner"]
        size = (m.right - m.left, m.bottom - m.top)
        if m is not self.map or min(size) < MIN_FIT_PX:
            return  # an old map, or not laid out yet (hidden, or the traits' defaults)
        if getattr(m, "_skyrisk_touched", False):
            return  # clicked or dragged: the view must not move under the user's pointer
        fitted = getattr(m, "_skyrisk_fit", None)  # (size, view) of the last fit
        if fitted is not None:
            resized = max(abs(a - b) for a, b in zip(size, fitted[0])) > REFIT_PX
            if not resized or not same_view((tuple(m.center), m.zoom), fitted[1]):
                return  # the same size, or the user has moved the map since
        center, zoom = fit_view(self.overlay.bounds, size)
        m._skyrisk_fit = (size, (center, zoom))
        with m.hold_sync():
            m.center, m.zoom = center, zoom

    # --- user actions → state -------------------------------------------------------------
    def _on_interaction(self, **event):
        if event.get("type") in ("mousedown", "click") and self.map is not None:
            self.map._skyrisk_touched = True  # no more fitting to the page (see _fit_to_page)
        if event.get("type") != "click" or not self.click_mode.value or self.projection is None:
            return
        lat, lon = event["coordinates"]
        (x, y), = self.projection.to_xy([[lon, lat]])
        path = self.state.path
        k = insertion_index(path, [float(x), float(y)])
        self.state.path = insert_vertex(path, [float(x), float(y)])  # a tap bends the path where it is
        self._inserted = (k, self.state.path)  # what "undo vertex" takes back

    def add_vertex_lonlat(self, lon: float, lat: float) -> None:
        """What a click at (lon, lat) [deg] does in click mode (for scripts and tests)."""
        self._on_interaction(type="click", coordinates=[lat, lon])

    def _undo(self, _=None):
        k, after = getattr(self, "_inserted", (None, None))
        path = self.state.path
        self._inserted = (None, None)
        self.state.path = path[:k] + path[k + 1:] if after == path else path[:-1]

    def _clear(self, _=None):
        self.state.path = []

    def _on_draw_data(self, change):
        if self._sync.active:
            return  # our own write
        lines = [f for f in (change["new"] or [])
                 if isinstance(f, dict) and (f.get("geometry") or {}).get("type") == "LineString"]
        if not lines:
            self.state.path = []
            return
        # A new drawing carries no skyrisk marker; an edit of the path keeps the one we wrote.
        fresh = [f for f in lines if (f.get("properties") or {}).get("skyrisk") != "path"]
        feature = (fresh or lines)[-1]
        coords = [c[:2] for c in feature["geometry"]["coordinates"]]
        tidy = len(change["new"]) == 1 and not fresh
        try:
            xy = self.projection.to_xy(coords)
            self._from_draw = True
            self.state.path = xy.tolist()
        except Exception:
            self._from_draw = False
            self._push_path()  # show the state's path again, not the rejected drawing
            raise
        finally:
            self._from_draw = False
        if not tidy:
            self._push_path()  # one feature, marked, with edit handlers attached by the front end

    # --- state → widgets -----------------------------------------------------------------
    def _on_path(self, change=None):
        path = self.state.path
        n = len(path)
        self.count_label.value = fmt.count(n, "vertex", "vertices")
        self.undo_button.disabled = self.clear_button.disabled = n == 0
        # A change that came from the draw control is already drawn there: update the vertices.
        self._push_path(draw=not self._from_draw)

    def _push_path(self, draw: bool = True):
        if self.map is None:
            return
        path = self.state.path
        lonlat = self.projection.to_lonlat(path).tolist() if path else []
        data = []
        if len(lonlat) >= 2:
            data = [{"type": "Feature",
                     "properties": {"skyrisk": "path", "type": "polyline", "style": dict(_PATH_STYLE)},
                     "geometry": {"type": "LineString", "coordinates": lonlat}}]
        points = []
        for k, (lon, lat) in enumerate(lonlat):
            cls = "skyrisk-path-vertex"
            style = {}
            if k == 0:
                cls += " skyrisk-path-start"
                style.update(fillColor="#ffffff", radius=7, weight=3)
            elif k == len(lonlat) - 1:
                cls += " skyrisk-path-goal"
                style.update(fillColor=PATH_COLOUR, radius=7)
            style["className"] = cls
            points.append({"type": "Feature", "properties": {"index": k, "style": style},
                           "geometry": {"type": "Point", "coordinates": [lon, lat]}})
        with self._sync.hold():
            if draw:
                self.draw.data = data
            self.vertices_layer.data = {"type": "FeatureCollection", "features": points}

    def _on_selection(self, change=None):
        if self.map is None:
            return
        state = self.state
        k = state.selected_route
        if k is None or state.frontier is None:
            self.selected_layer.data = _EMPTY
            return
        route = state.frontier.routes[k]
        lonlat = self.projection.to_lonlat(route.vertices).tolist()
        self.selected_layer.data = {"type": "FeatureCollection", "features": [{
            "type": "Feature",
            "properties": {"index": k, "family": route.family, "style": dict(_SELECTED_STYLE)},
            "geometry": {"type": "LineString", "coordinates": lonlat}}]}

    def risk_features(self) -> tuple[list, list]:
        """(segment features, over-threshold outline features) of ``state.risk_table`` (GeoJSON)."""
        state = self.state
        table, lonlat = state.risk_table, state.risk_lonlat
        if table is None or len(lonlat) != len(table) + 1:
            return [], []
        risk = table["total_per_fh"].to_numpy(dtype=float)
        over = table["over_threshold"].to_numpy(dtype=bool)
        colours = risk_colours(risk, state.threshold)
        segments, outlines = [], []
        for k in range(len(table)):
            geometry = {"type": "LineString", "coordinates": [lonlat[k], lonlat[k + 1]]}
            props = {"segment": k, "total_per_fh": float(risk[k]), "over_threshold": bool(over[k])}
            cls = "skyrisk-risk-segment" + (" skyrisk-risk-segment-over" if over[k] else "")
            segments.append({"type": "Feature", "geometry": geometry, "properties": dict(
                props, style={"color": colours[k], "weight": 11, "opacity": 0.9, "className": cls})})
            if over[k]:
                outlines.append({"type": "Feature", "geometry": geometry, "properties": dict(
                    props, style={"color": OVER_COLOUR, "weight": 19, "opacity": 0.45, "className": "skyrisk-risk-over"})})
        return segments, outlines

    def _on_risk(self, change=None):
        if self.map is None:
            return
        segments, outlines = self.risk_features()
        self.risk_over_layer.data = {"type": "FeatureCollection", "features": outlines}
        self.risk_segments_layer.data = {"type": "FeatureCollection", "features": segments}
        self.risk_legend.value = risk_legend_html(self.state.threshold)

    def _on_replan(self, change=None):
        if self.map is None:
            return
        result = self.state.replan_result
        if result is None:
            self.replanned_layer.data = _EMPTY
            return
        coords = [[float(p.lon), float(p.lat)] for p in result.plan.points]
        self.replanned_layer.data = {"type": "FeatureCollection", "features": [{
            "type": "Feature",
            "properties": {"method": result.method, "converged": bool(result.converged), "style": dict(_REPLANNED_STYLE)},
            "geometry": {"type": "LineString", "coordinates": coords}}]}

    def _on_geozones(self, change=None):
        zones = self.state.geozones
        if self.map is None or zones is None:
            if self.geozones_layer is not None:
                self.geozones_layer.data = _EMPTY
            self.geozone_legend.value = self.geozone_info.value = ""
            return
        features, total = geozone_features(zones, self.overlay.bounds)
        self.geozones_layer.data = {"type": "FeatureCollection", "features": features}
        counts: dict = {}
        for f in features:
            r = f["properties"]["restriction"]
            counts[r] = counts.get(r, 0) + 1
        if features:
            self.geozone_legend.value = geozone_legend_html(counts, len(features), total)
            self.geozone_info.value = geozone_info_html(None)
        else:
            self.geozone_legend.value = ('<div class="skyrisk-geozone-legend"><small>no geozone lies over the map '
                                         f"({fmt.count(len(zones), 'volume')} loaded)</small></div>")
            self.geozone_info.value = ""

    def _on_geozone_hover(self, **event):
        """A zone hovered in the browser (ipyleaflet's ``on_hover``): show its message."""
        self.geozone_info.value = geozone_info_html(event.get("properties"))
