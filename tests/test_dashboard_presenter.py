"""Issue 24: what a city official sees — the presenter's view, the summary card's numbers (checked
against :func:`skyrisk.assessment.assess` called directly), the map's legend and inspection panel,
and colours with one meaning. Widgets only, no browser (tests/test_browser.py drives a page)."""

from __future__ import annotations

import html
import json
import re

import numpy as np
import pytest

from skyrisk.assessment import Layers, RiskModel, assess, assessment_totals
from skyrisk.dashboard import palette
from skyrisk.dashboard.app import Dashboard
from skyrisk.dashboard.card import comparison_text, one_in, restricted_text, risk_number
from skyrisk.dashboard.layout import VIEW_VARIABLE, default_view_mode
from skyrisk.dashboard.palette import hex_rgb, srgb_to_lab
from skyrisk.flightplan import FlightPlan

TIMEOUT = 120


@pytest.fixture(scope="module")
def demo() -> Dashboard:
    d = Dashboard.demo(offline=True, mode="presenter")
    assert d.state.wait_risk(TIMEOUT)
    return d


def _descendants(widget):
    yield widget
    for child in getattr(widget, "children", ()) or ():
        yield from _descendants(child)


def _direct_total(state, vertices) -> dict:
    """assessment_totals of skyrisk.assessment.assess called here on ``vertices`` [m], as skyrisk assess does."""
    s = state
    plan = FlightPlan.from_vertices(np.asarray(vertices, dtype=float), s.grid.crs, s.altitude, s.cruise_speed(),
                                    vehicle=s.vehicle)
    sc = s.scenario
    layers = {k: getattr(sc, k, None) for k in ("roads", "airports", "tfrs")}
    zones = sc.zones_for(s.zones_preset) if getattr(sc, "zones", None) is not None else None
    table = assess(plan, s.vehicle, Layers(s.grid, zones=zones, **layers),
                   model=RiskModel(zones_preset=s.zones_preset, critical_area_model=s.critical_area_model),
                   wind_speed=s.wind_speed, wind_from=s.wind_from, threshold=s.threshold, allow_outside=True)
    return assessment_totals(table)


def _number_after(text: str, cls: str) -> float:
    found = re.search(rf'class="{cls}">([^<]+)<', text)
    assert found, (cls, text)
    return float(found.group(1))


# --- the presenter's view and the expert switch ------------------------------------------------


def test_presenter_is_the_default_and_expert_shows_everything(demo, monkeypatch):
    monkeypatch.delenv(VIEW_VARIABLE, raising=False)
    assert default_view_mode() == "presenter"
    d = demo
    lay, c = d.layout_view, d.controls_view
    assert d.mode == "presenter" and "skyrisk-mode-presenter" in d._dom_classes
    # The map, the plot and the summary side by side; scenario and vehicle in the bar; the rest folded.
    assert lay.main.children == (d.map_view.widget, d.pareto_view.widget, d.summary_view.widget)
    assert lay.topbar.children == (c.scenario, c.vehicle, lay.switch)
    assert lay.advanced in d.children and lay.advanced.selected_index is None
    folded = set(map(id, _descendants(lay.advanced)))
    for name in ("r", "r_mode", "impact_rule", "altitude", "wind_speed", "wind_from", "sigma", "weight", "method",
                 "tolerance", "refine", "upload", "zones_preset", "critical_area_model"):
        assert id(getattr(c, name)) in folded, name
    assert id(d.risk_view.replan_button) in folded and id(d.risk_view.table) in folded
    shown = set(map(id, _descendants(d))) - folded
    assert {id(c.scenario), id(c.vehicle), id(d.pareto_view.compute_button), id(d.summary_view.replan_button)} <= shown
    # Each control is on the page once, in both views.
    for mode in ("expert", "presenter"):
        d.mode = mode
        ids = [id(w) for w in _descendants(d)]
        for name in ("scenario", "vehicle", "r", "sigma", "upload"):
            assert ids.count(id(getattr(c, name))) == 1, (mode, name)
    # The switch: expert is the panel as it was, everything at hand.
    lay.switch.value = "expert"
    assert d.mode == "expert" and "skyrisk-mode-expert" in d._dom_classes and "skyrisk-mode-presenter" not in d._dom_classes
    # The map and the plot keep their places (not drawn again); CSS puts the controls' column first.
    assert lay.main.children == (d.map_view.widget, d.pareto_view.widget, c.widget)
    assert c.scenario in c.widget.children and c.vehicle in c.widget.children
    assert d.risk_view.widget in d.children and lay.advanced not in d.children
    d.mode = "presenter"
    assert lay.switch.value == "presenter" and c.scenario not in c.widget.children


def test_view_mode_from_the_environment(monkeypatch, small_city):
    monkeypatch.setenv(VIEW_VARIABLE, "expert")
    assert Dashboard(small_city, offline=True).mode == "expert"
    monkeypatch.setenv(VIEW_VARIABLE, "kiosk")
    with pytest.raises(ValueError, match=r"view mode must be one of 'presenter', 'expert'; got 'kiosk' \(from \$SKYRISK_VIEW\)"):
        Dashboard(small_city, offline=True)
    with pytest.raises(ValueError, match="got 'boss'"):
        Dashboard(small_city, offline=True, mode="boss")


def test_layout_css_puts_map_and_plot_side_by_side_from_1024_px_and_the_map_first_on_a_phone():
    from skyrisk.dashboard.app import _CSS

    assert "@media (max-width: 1279px)" in _CSS and "grid-template-columns: minmax(0, 3fr) minmax(0, 2fr)" in _CSS
    phone = _CSS[_CSS.index("@media (max-width: 600px)"):]
    assert ".skyrisk-map-view { order: -1; }" in phone and "minmax(0, 1fr)" in phone
    assert ".skyrisk-mode-presenter .skyrisk-expert-only" in _CSS


# --- one risk number a person can read ------------------------------------------------------------


def test_summary_shows_the_comprehensive_risk_of_the_path_as_assess_gives_it(demo):
    d = demo
    s, v = d.state, d.summary_view
    want = _direct_total(s, s.path)
    got = v.route_risk.path
    assert got["total_per_fh"] == pytest.approx(want["total_per_fh"], rel=1e-9)
    assert got["total_per_flight"] == pytest.approx(want["total_per_flight"], rel=1e-9)
    text = v.html.value
    assert _number_after(text, "skyrisk-summary-path-risk") == pytest.approx(want["total_per_fh"], rel=0.051)
    assert _number_after(text, "skyrisk-summary-path-flight") == pytest.approx(want["total_per_flight"], rel=0.051)
    assert "per flight hour" in text and one_in(want["total_per_fh"]) in text
    # The demo's path is in the airport's zones (air risk > 0): said in words.
    assert want["air_aircraft_per_fh"] > 0 and "reaches into an airport zone" in text
    # The paper's EFR (≈ 0.35 per hour on the demo) is not in the card.
    assert "EFR" not in text and f"{s.exposure['efr_per_flight_hour']:.3g}" not in text


def test_summary_compares_the_selected_route_with_the_path(small_city):
    d = Dashboard(small_city, offline=True)
    s, v = d.state, d.summary_view
    assert s.wait_risk(TIMEOUT) and v.route_risk.path is not None
    assert "compute frontier" in v.html.value
    thread = s.compute_frontier()
    thread.join(TIMEOUT)
    assert s.frontier is not None and len(s.frontier.routes) >= 2, s.message
    k = len(s.frontier.routes) - 1
    s.selected_route = k
    assert s.wait_risk(TIMEOUT) and v.route_risk.wait(TIMEOUT)
    route = _direct_total(s, s.frontier.routes[k].vertices)
    path = _direct_total(s, s.path)
    assert v.route_risk.of(f"route {k}")["total_per_fh"] == pytest.approx(route["total_per_fh"], rel=1e-9)
    text = v.html.value
    assert _number_after(text, "skyrisk-summary-route-risk") == pytest.approx(route["total_per_fh"], rel=0.051)
    assert _number_after(text, "skyrisk-summary-route-flight") == pytest.approx(route["total_per_flight"], rel=0.051)
    sentence = re.search(r'class="skyrisk-summary-comparison">([^<]*)<', text).group(1)
    longer = 100 * (s.selected_exposure["length_m"] / s.exposure["length_m"] - 1)
    fewer = 100 * (1 - s.selected_exposure["people_union"] / s.exposure["people_union"])
    assert f"Route {k} is {abs(longer):.0f} % {'longer' if longer > 0 else 'shorter'}" in sentence
    assert f"passes over {abs(fewer):.0f} % {'fewer' if fewer > 0 else 'more'} people" in sentence
    assert (f"expected fatalities per flight hour {risk_number(path['total_per_fh'])} → "
            f"{risk_number(route['total_per_fh'])}") in sentence
    assert sentence.endswith("it reaches into no restricted airspace.")  # the crop has no airspace
    # The path changes while the route stays selected: its number follows (the background job).
    s.path = [s.path[0], [s.path[0][0] + 300.0, s.path[0][1] - 300.0]]
    assert s.wait_risk(TIMEOUT) and v.route_risk.wait(TIMEOUT)
    again = _direct_total(s, s.path)
    assert v.route_risk.path["total_per_fh"] == pytest.approx(again["total_per_fh"], rel=1e-9)
    assert risk_number(again["total_per_fh"]) in v.html.value


def test_plain_words():
    assert risk_number(4.8e-8) == "4.8e-8" and risk_number(1.23e-7) == "1.2e-7" and risk_number(0.0) == "0"
    assert risk_number(None) == "–" and risk_number(2.5e12) == "2.5e12"
    assert one_in(5e-7) == "about one fatality in 2 million flight hours"
    assert one_in(2.2e-10) == "about one fatality in 4.5 billion flight hours"
    assert one_in(0.0) == "no fatality expected"
    assert restricted_text([]) == "reaches into no restricted airspace"
    assert restricted_text(["an airport zone", "a TFR", "a prohibited geozone"]) == \
        "reaches into an airport zone, a TFR and a prohibited geozone"
    path = {"length_m": 1000.0, "people_union": 200.0}
    route = {"length_m": 1070.0, "people_union": 80.0}
    assert comparison_text(2, path, route, {"total_per_fh": 1.2e-7}, {"total_per_fh": 4.8e-8, "restricted": []}) == (
        "Route 2 is 7 % longer and passes over 60 % fewer people; expected fatalities per flight hour "
        "1.2e-7 → 4.8e-8; it reaches into no restricted airspace.")


def test_plain_words_at_the_edges():
    """Rates of one per few hours and rounding across a unit; nobody under the path or the route."""
    assert one_in(0.5) == "about 0.5 fatalities per flight hour"  # not "every flight hour or more"
    assert one_in(0.05) == "about one fatality in 20 flight hours"
    assert one_in(1.0004e-9) == "about one fatality in 1 billion flight hours"  # not "1e+03 million"
    nobody, some = {"length_m": 1000.0, "people_union": 0.0}, {"length_m": 1000.0, "people_union": 50.0}
    assert "passes over 50 people, where the drawn path passes over nobody" in \
        comparison_text(1, nobody, some, None, None)
    assert "passes over nobody, where the drawn path passes over some" in comparison_text(1, some, nobody, None, None)
    assert "passes over nobody;" in comparison_text(1, nobody, nobody, None, None)
    assert comparison_text(1, some, some, None, None).endswith("being assessed.")


def test_the_paper_s_efr_is_an_expert_s_bound_labelled_with_its_p_and_exposed_area(demo):
    from skyrisk.dashboard.app import _CSS

    c = demo.controls_view
    rows = [w for w in _descendants(c.widget) if getattr(w, "children", None) and c.exposure_efr in w.children]
    label = html.unescape(rows[0].children[0].value)
    assert "paper's EFR bound" in label and "(P = 1)" in label and "A_exp = 4r²" in label and "1000 h" in label
    assert ".skyrisk-exposure-efr" not in _CSS  # no longer bold
    assert c.exposure_efr.value == "0.347 per flight hour"  # Sedov et al. Eq. 1-2 on the demo, as before


# --- a legend for every layer, and inspection ---------------------------------------------------------


def test_legend_names_every_layer_in_the_colours_drawn(demo):
    m = demo.map_view
    sc = demo.state.scenario
    legend = m.layer_legend.value
    items = re.findall(r'data-layer="(\w+)" data-key="([\w-]*)"', legend)
    classes = sorted(set(map(str, sc.zones["zone_class"])))
    assert [key for layer, key in items if layer == "zones"] == classes
    assert {layer for layer, _ in items} == {"zones", "airports", "tfrs", "roads", "path", "selected", "replanned", "risk"}
    assert ("risk", "under") in items and ("risk", "over") in items
    for zone_class in classes:  # the swatch is the fill of the layer
        entry = re.search(rf'data-key="{zone_class}"[^>]*><svg[^>]*><rect[^>]*fill="([^"]+)"', legend).group(1)
        feature = next(f for f in m.scenario_layers[0].data["features"] if f["properties"]["zone_class"] == zone_class)
        assert entry == m.scenario_layers[0].style_callback(feature)["fillColor"] == palette.ZONE_COLOURS[zone_class]
    airports = next(layer for layer in m.scenario_layers if layer.name.startswith("airport zones"))
    tfrs = next(layer for layer in m.scenario_layers if layer.name == "flight restrictions")
    assert airports.style["color"] == palette.AIRPORT_COLOUR and tfrs.style["color"] == palette.TFR_COLOUR
    for colour in (palette.AIRPORT_COLOUR, palette.TFR_COLOUR, palette.PATH_COLOUR, palette.SELECTED_COLOUR,
                   palette.REPLANNED_COLOUR):
        assert colour in legend
    assert m.layer_legend in m.legends.children[1].children  # beside the colour bars, under the map


def test_route_groups_are_numbered_and_told_in_plain_words(small_city):
    d = Dashboard(small_city, offline=True)
    s = d.state
    assert d.pareto_view.legend.value == ""
    s.compute_frontier().join(TIMEOUT)
    f = s.frontier
    assert f is not None and len(f.routes) >= 2, s.message
    words = f.stats["family_words"]
    order = list(dict.fromkeys(rt.family for rt in f.routes))  # by each family's shortest route
    assert set(words) == set(order) and order[0] == "direct"
    legend = d.pareto_view.legend.value
    items = re.findall(r'data-family="([^"]+)".*?<b>(group \d+)</b> \((\d+) routes?\): ([^<]+)</div>', legend)
    assert [(html.unescape(fam), label, int(n), html.unescape(text)) for fam, label, n, text in items] == [
        (fam, f"group {k + 1}", sum(rt.family == fam for rt in f.routes), words[fam]) for k, fam in enumerate(order)]
    assert "area 0" not in re.sub(r'(data-family|title)="[^"]*"', "", legend)  # the signature only in tooltips
    k = len(f.routes) - 1
    s.selected_route = k
    group = order.index(f.routes[k].family) + 1
    assert f"group {group}: {words[f.routes[k].family]}" in html.unescape(d.pareto_view.info.value)
    assert d.route_list_view.widget.options[k][0].endswith(f", group {group}" + (", on the lower hull" if f.routes[k].on_hull
                                                                          else ""))


def test_no_zones_no_zone_legend(small_city):
    d = Dashboard(small_city, offline=True)
    items = re.findall(r'data-layer="(\w+)"', d.map_view.layer_legend.value)
    assert "zones" not in items and "airports" not in items and {"path", "selected", "risk"} <= set(items)


def test_inspection_of_a_cell_a_zone_an_airport_zone_and_a_segment(demo):
    from skyrisk.models import ZONE_PRESETS

    s, m = demo.state, demo.map_view
    panel = m.inspector.widget
    # A cell: its people, from the grid.
    g = s.grid
    rows, cols = np.nonzero(g.people > 0.5)
    x, y = (float(np.ravel(v)[0]) for v in g.cell_centre(rows[0], cols[0]))
    lon, lat = m.projection.to_lonlat([[x, y]])[0]
    m.map._interaction_callbacks(type="mousemove", coordinates=[lat, lon])
    assert 'data-kind="cell"' in panel.value and f"{g.people[rows[0], cols[0]]:,.2g} people" in panel.value
    # A zone: class, density and shelter in the risk model's preset.
    layer = m.scenario_layers[0]
    feature = layer.data["features"][0]
    layer._hover_callbacks(event="mouseover", feature=feature, properties=feature["properties"])
    preset = ZONE_PRESETS[s.zones_preset]
    zone = s.scenario.zones_for(s.zones_preset).iloc[feature["properties"]["index"]]
    assert 'data-kind="zone"' in panel.value and preset.labels[zone["zone_class"]] in panel.value
    assert f"shelter {preset.shelter_factors[zone['zone_class']]:g}" in panel.value
    assert f"density {zone['density'] * 1e6:,.0f} people per km²" in panel.value
    # An airport zone.
    airports = next(layer for layer in m.scenario_layers if layer.name.startswith("airport zones"))
    f = airports.data["features"][0]
    airports._hover_callbacks(event="mouseover", feature=f, properties=f["properties"])
    assert 'data-kind="airport"' in panel.value and f["properties"]["zone"].replace("_", " ") in panel.value
    # A segment: its row of the risk table.
    seg = m.risk_segments_layer.data["features"][0]
    m.risk_segments_layer._hover_callbacks(event="mouseover", feature=seg, properties=seg["properties"])
    row = s.risk_table.iloc[0]
    assert 'data-kind="segment"' in panel.value and risk_number(float(row["total_per_fh"])) in panel.value
    assert ("over" if row["over_threshold"] else "under") + " the acceptable" in re.sub("<[^>]+>", "", panel.value)


# --- colours with one meaning -------------------------------------------------------------------------------


def _warm(colour: str) -> bool:
    _, a, b = srgb_to_lab(hex_rgb(colour))
    return a > 10 and b > 10


def test_the_path_and_the_selected_route_keep_their_colours_and_risk_is_warm(small_city):
    from skyrisk.dashboard.map_view import CONTEXT_PANE, DENSITY_PANE, RISK_PANE

    d = Dashboard(small_city, offline=True)
    s, m, p = d.state, d.map_view, d.pareto_view
    s.threshold = 1e-12  # every segment over
    assert s.wait_risk(TIMEOUT)
    path_style = m.draw.data[0]["properties"]["style"]
    assert path_style["color"] == palette.PATH_COLOUR
    segments, outlines = m.risk_features()
    assert all(_warm(f["properties"]["style"]["color"]) for f in segments)
    assert all(f["properties"]["style"]["color"] == palette.OVER_COLOUR for f in outlines) and outlines
    s.threshold = 1.0  # none over: greys
    segments, outlines = m.risk_features()
    assert not outlines and all(not _warm(f["properties"]["style"]["color"]) for f in segments)
    # The bands lie under the path and the routes; zones and airspace under the bands.
    assert m.risk_segments_layer.pane == m.risk_over_layer.pane == RISK_PANE and m.overlay.pane == DENSITY_PANE
    assert m.geozones_layer.pane == CONTEXT_PANE and m.selected_layer.pane in ("", None, "overlayPane")
    # A selection: the route black and dashed, the path still blue, in the map and in the plot.
    s.compute_frontier().join(TIMEOUT)
    s.selected_route = 0
    assert s.wait_risk(TIMEOUT)
    assert m.selected_layer.data["features"][0]["properties"]["style"]["color"] == palette.SELECTED_COLOUR
    assert m.draw.data[0]["properties"]["style"]["color"] == palette.PATH_COLOUR
    assert p.routes.selected_style["stroke"] == palette.SELECTED_COLOUR and p.path_point.colors == [palette.PATH_COLOUR]
    assert set(p.routes.colors) <= set(palette.FAMILY_COLOURS)


def test_a_grid_without_a_crs_says_why_there_is_no_risk(small_city):
    from skyrisk.scenarios import get_scenario

    d = Dashboard(get_scenario("paper-instance"), offline=True)
    assert d.state.wait_risk(TIMEOUT) and d.summary_view.route_risk.wait(TIMEOUT)
    text = d.summary_view.html.value
    assert "not assessed: the risk assessment needs a georeferenced grid" in text and "assessing" not in text
    assert d.map_view.map is None and d.layout_view.main.children[0] is d.map_view.widget  # the notice in its place


def test_a_refused_or_short_replan_unfolds_what_it_says_to_look_at():
    """The offer "replan anyway" and the list of segments that stay over sit under "advanced": in the
    presenter's view a replanning that needs them opens it (else the message points at nothing)."""
    d = Dashboard.demo(offline=True, mode="presenter")
    view = d.layout_view
    assert view.advanced.selected_index is None
    d.state.replan_outside_offer = True
    assert view.advanced.selected_index == 0
    view.advanced.selected_index = None
    view.switch.value = "expert"
    d.state.replan_outside_offer = False
    d.state.replan_outside_offer = True
    assert view.advanced.selected_index is None  # the expert's view shows them anyway


def test_the_card_s_number_is_what_the_command_line_prints_for_the_same_path(demo, tmp_path, capsys):
    """The path written as a flight plan file and assessed by ``skyrisk assess --json``, the
    operator's command: its totals are the card's, not only the same library call's."""
    from skyrisk.cli import main

    s = demo.state
    assert s.scenario.name == "synthetic-city" and s.vehicle == "delivery_drone"
    plan = FlightPlan.from_vertices(np.asarray(s.path, dtype=float), s.grid.crs, s.altitude, s.cruise_speed(),
                                    vehicle=s.vehicle)
    plan.write(tmp_path / "path.geojson")
    capsys.readouterr()
    assert main(["assess", "--plan", str(tmp_path / "path.geojson"), "--scenario", "synthetic-city", "--json"]) == 0
    totals = json.loads(capsys.readouterr().out)["totals"]
    card = demo.summary_view.route_risk.path
    assert card["total_per_fh"] == pytest.approx(totals["total_per_fh"], rel=1e-9)
    assert card["total_per_flight"] == pytest.approx(totals["total_per_flight"], rel=1e-9)
