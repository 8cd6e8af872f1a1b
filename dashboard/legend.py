"""The map's legend for every layer it shows, and the inspection panel under it.

:func:`layers_legend_html` names what each colour and line on the map means: the functional
zones by class (with their names), airport zones, TFRs, roads, the drawn path (start and goal),
the selected route, the replanned route, and segment risk (grey under the threshold, warm with a
halo over it; the colour bar beside it has the numbers). Route families are the Pareto plot's
legend. :class:`MapInspector` answers a pointer: hovering (or tapping) a population cell shows
its people, a functional zone its class, density and shelter factor in the risk model's preset,
an airport zone or a TFR what it is, and a segment of the assessed plan its row of the risk
table.

CSS classes for browser tests: the legend ``skyrisk-map-legend``, each entry
``skyrisk-legend-item`` with ``data-layer`` (``zones``, ``airports``, ``tfrs``, ``roads``,
``path``, ``selected``, ``replanned``, ``risk``) and, for zones, ``data-key`` (the class); the
panel ``skyrisk-inspect`` (``data-kind``: ``cell``, ``zone``, ``airport``, ``tfr``, ``segment``).
"""

from __future__ import annotations

import html
import math

import ipywidgets as widgets
import numpy as np

from . import _format as fmt
from ._guard import guarded
from ._risk_style import OVER_STOPS, UNDER_STOPS
from .card import risk_number
from .palette import (
    AIRPORT_COLOUR,
    OVER_COLOUR,
    PATH_COLOUR,
    REPLANNED_COLOUR,
    ROAD_COLOUR,
    SELECTED_COLOUR,
    TFR_COLOUR,
    ZONE_COLOURS,
    ZONE_OTHER_COLOUR,
)

__all__ = ["layers_legend_html", "legend_entries", "MapInspector", "cell_html", "zone_html", "segment_html"]

_SVG = '<svg width="26" height="12" aria-hidden="true" style="vertical-align:middle;margin-right:4px">{}</svg>'


def _line(colour: str, width: float = 3, dash: str = "", halo: str = "") -> str:
    under = f'<line x1="1" y1="6" x2="25" y2="6" stroke="{halo}" stroke-width="10" opacity="0.45"/>' if halo else ""
    dashed = f' stroke-dasharray="{dash}"' if dash else ""
    return _SVG.format(f'{under}<line x1="1" y1="6" x2="25" y2="6" stroke="{colour}" stroke-width="{width}"{dashed}/>')


def _area(fill: str, stroke: str, opacity: float = 0.5, dash: str = "") -> str:
    dashed = f' stroke-dasharray="{dash}"' if dash else ""
    return _SVG.format(f'<rect x="2" y="1" width="22" height="10" fill="{fill}" fill-opacity="{opacity}" '
                       f'stroke="{stroke}" stroke-width="1.5"{dashed}/>')


def legend_entries(scenario, preset_labels: dict | None = None) -> list[tuple[str, str, str, str]]:
    """(layer, key, swatch SVG, words) of every legend entry for ``scenario``'s map.

    ``preset_labels`` names the zone classes (default: the class names with spaces).
    """
    entries = []
    zones = getattr(scenario, "zones", None)
    if zones is not None and len(zones):
        for zone_class in sorted(set(map(str, zones["zone_class"]))):
            label = (preset_labels or {}).get(zone_class, zone_class.replace("_", " "))
            colour = ZONE_COLOURS.get(zone_class, ZONE_OTHER_COLOUR)
            entries.append(("zones", zone_class, _area(colour, "#555555", 0.45), label))
    if getattr(scenario, "airports", None):
        entries.append(("airports", "", _area(AIRPORT_COLOUR, AIRPORT_COLOUR, 0.08, "4 3"), "airport zones"))
    if getattr(scenario, "tfrs", None):
        entries.append(("tfrs", "", _area(TFR_COLOUR, TFR_COLOUR, 0.1), "temporary flight restriction (TFR)"))
    roads = getattr(scenario, "roads", None)
    if roads is not None and len(roads):
        entries.append(("roads", "", _line(ROAD_COLOUR, 2), "roads (vehicles' occupants count)"))
    entries += [
        ("path", "", _line(PATH_COLOUR, 3), "drawn path (○ start, ● goal)"),
        ("selected", "", _line(SELECTED_COLOUR, 3, "6 3"), "selected route"),
        ("replanned", "", _line(REPLANNED_COLOUR, 3, "1.5 4"), "replanned route"),
        ("risk", "under", _line(UNDER_STOPS[-1], 8), "segment under the acceptable risk"),
        ("risk", "over", _line(OVER_STOPS[1], 8, halo=OVER_COLOUR), "segment over it"),
    ]
    return entries


def layers_legend_html(scenario, preset_labels: dict | None = None) -> str:
    """The legend of :func:`legend_entries` as HTML (``div.skyrisk-map-legend``)."""
    zones, others = [], []
    for layer, key, swatch, words in legend_entries(scenario, preset_labels):
        item = (f'<span class="skyrisk-legend-item" data-layer="{layer}" data-key="{html.escape(key, quote=True)}" '
                f'style="white-space:nowrap;margin-right:0.9em;display:inline-block">{swatch}{html.escape(words)}</span>')
        (zones if layer == "zones" else others).append(item)
    zone_row = (f'<div><span style="font-weight:600;margin-right:0.5em">functional zones</span>{"".join(zones)}</div>'
                if zones else "")
    return ('<div class="skyrisk-map-legend" style="background:rgba(255,255,255,0.9);padding:4px 8px;border-radius:4px;'
            f'font-size:12px;line-height:1.6;max-width:100%">{zone_row}<div>{"".join(others)}</div></div>')


# --- inspection --------------------------------------------------------------------------------


def _panel(kind: str, body: str) -> str:
    return (f'<div class="skyrisk-inspect-body" data-kind="{kind}" style="font-size:12px;white-space:normal">'
            f"{body}</div>")


def cell_html(grid, x: float, y: float) -> str:
    """What the population cell under (x, y) [m, the grid's CRS] holds: people and density."""
    row, col = (int(v[0]) for v in grid.cell_of(np.array([x]), np.array([y])))
    if not bool(grid.contains(np.array([x]), np.array([y]))[0]):
        return _panel("cell", "outside the population data (counts nobody)")
    people = float(grid.people[row, col])
    density = people / grid.cell_size ** 2 * 1e6
    return _panel("cell", f"<b>{people:,.2g} people</b> in this {grid.cell_size:g} m cell "
                          f"({density:,.0f} residents per km²)")


def zone_html(zones, index: int, preset, shown_class: str = "") -> str:
    """A functional zone: its class on the map (``shown_class``) and in the risk model's ``preset``
    (:class:`skyrisk.models.zone_presets.ZonePreset`), its density [persons/km²] and the preset's
    density weight and shelter factor."""
    zone = zones.iloc[int(index)]
    cls = str(zone["zone_class"])
    label = preset.labels.get(cls, cls)
    shown = shown_class.replace("_", " ")
    parts = [(f"<b>{html.escape(shown)}</b> zone; " if shown and shown != label else "<b>zone</b>: ")
             + f"the risk model ({html.escape(preset.name)}) reads it as <b>{html.escape(label)}</b>"]
    if "density" in zones.columns and math.isfinite(float(zone["density"])):
        parts.append(f"density {float(zone['density']) * 1e6:,.0f} people per km²")
    shelter = preset.shelter_factors.get(cls)
    if shelter is not None:
        parts.append(f'<span title="the risk model\'s shelter factor (larger: more shelter, fewer fatalities)">'
                     f"shelter {shelter:g}</span>")
    weight = preset.density_weights.get(cls)
    if weight is not None:
        parts.append(f"density weight {weight:g}")
    return _panel("zone", " · ".join(parts))


def segment_html(table, k: int, threshold: float, source: str) -> str:
    """Segment ``k`` of the risk table: length and each risk [expected fatalities per flight hour]."""
    row = table.iloc[int(k)]
    over = bool(row["over_threshold"])
    verdict = (f'<b style="color:{OVER_COLOUR}">over</b>' if over else "under") + f" the acceptable {risk_number(threshold)}"

    num = risk_number

    return _panel("segment", (
        f"<b>segment {int(row['segment'])} of the {html.escape(source)}</b>: {fmt.length(float(row['length_m']))}, "
        f"<b>{num(row['total_per_fh'])}</b> expected fatalities per flight hour ({verdict}): people on the ground "
        f"{num(row['ground_people_per_fh'])}, in road vehicles {num(row['ground_vehicles_per_fh'])}, aircraft near "
        f"airports {num(row['air_aircraft_per_fh'])}, in TFRs {num(row['air_tfr_per_fh'])}"))


class MapInspector:
    """The panel under the map that says what the pointer is over.

    Attributes
    ----------
    widget : ipywidgets.HTML
        ``.skyrisk-inspect``.
    """

    HINT = _panel("none", "point at the map: a cell, a zone, an airport zone or a segment tells what it is")

    def __init__(self, state):
        self.state = state
        self.widget = widgets.HTML(self.HINT, layout=widgets.Layout(min_height="2.4em", width="100%"))
        self.widget.add_class("skyrisk-inspect")
        self._cell = None
        self._projection = None

    def attach(self, map_view) -> None:
        """Listen to ``map_view``'s map and layers (call after each build of its map)."""
        s = self.state
        self._projection = map_view.projection
        self._cell = None
        self.widget.value = self.HINT
        map_view.map.on_interaction(guarded(s, self._on_interaction))
        for layer in map_view.scenario_layers:
            name = layer.name
            handler = (self._on_zone if name == "functional zones" else self._on_airport if name.startswith("airport")
                       else self._on_tfr if name == "flight restrictions" else None)
            if handler is not None:
                layer.on_hover(guarded(s, handler))
                layer.on_click(guarded(s, handler))
        map_view.risk_segments_layer.on_hover(guarded(s, self._on_segment))
        map_view.risk_segments_layer.on_click(guarded(s, self._on_segment))

    # --- events --------------------------------------------------------------------------------
    def _on_interaction(self, **event):
        if event.get("type") != "mousemove" or self._projection is None:
            return
        lat, lon = event["coordinates"]
        (x, y), = self._projection.to_xy([[lon, lat]])
        grid = self.state.grid
        cell = tuple(int(v[0]) for v in grid.cell_of(np.array([x]), np.array([y])))
        if cell != self._cell:
            self._cell = cell
            self.widget.value = cell_html(grid, x, y)

    def _on_zone(self, feature=None, properties=None, **_):
        props = properties or (feature or {}).get("properties") or {}
        if "index" not in props:
            return
        from skyrisk.models import ZONE_PRESETS

        s = self.state
        zones = s.scenario.zones_for(s.zones_preset)
        self._cell = None
        self.widget.value = zone_html(zones, int(props["index"]), ZONE_PRESETS[s.zones_preset],
                                      str(props.get("zone_class", "")))

    def _on_airport(self, feature=None, properties=None, **_):
        props = properties or (feature or {}).get("properties") or {}
        zone = str(props.get("zone", "")).replace("_", " ")
        airport = str(props.get("airport", "") or "the airport")
        self._cell = None
        self.widget.value = _panel("airport", f"<b>airport zone: {html.escape(zone)}</b> of {html.escape(airport)} "
                                              "(aircraft near the airport count in the air risk)")

    def _on_tfr(self, feature=None, properties=None, **_):
        props = properties or (feature or {}).get("properties") or {}
        band = ""
        if "floor_m" in props:
            band = f", {float(props['floor_m']):g}–{float(props['ceiling_m']):g} m"
        self._cell = None
        self.widget.value = _panel("tfr", f"<b>temporary flight restriction {html.escape(str(props.get('name', '')))}</b>"
                                          f"{band} (aircraft in it count in the air risk)")

    def _on_segment(self, feature=None, properties=None, **_):
        props = properties or (feature or {}).get("properties") or {}
        s = self.state
        table = s.risk_table
        if table is None or "segment" not in props or not 0 <= int(props["segment"]) < len(table):
            return
        self._cell = None
        self.widget.value = segment_html(table, int(props["segment"]), s.threshold, s.risk_source or "plan")
