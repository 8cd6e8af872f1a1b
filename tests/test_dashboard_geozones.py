"""The dashboard's U-space geozones (issue 23) without a browser: upload, map layer, frontier, risk table.

The scenario is a 50×50-cell crop of the synthetic city (mapped, its hull takes ~0.1 s) with an
ED-269 PROHIBITED circle written here over its straight start–goal line, as
tests/test_geozone_commands.py does for the command line.
"""

from __future__ import annotations

import datetime
import json
import pickle
import re

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from skyrisk.crs import transformer
from skyrisk.dashboard import ops
from skyrisk.dashboard._risk_style import GEOZONE_COLOURS
from skyrisk.dashboard.app import Dashboard
from skyrisk.dashboard.state import MAX_GEOZONES_BYTES, AppState

NOW = datetime.datetime.now(datetime.UTC)
TIMEOUT = 120  # seconds to wait for a background computation
RADIUS = 90.0  # [m] of the prohibited circle


def _zone(city, identifier="TEST-1", restriction="PROHIBITED", radius=RADIUS, offset=(0.0, 0.0),
          message="keep out: test range", applicability=None) -> dict:
    mid = (np.asarray(city.start) + np.asarray(city.goal)) / 2 + np.asarray(offset)
    lon, lat = transformer(f"EPSG:{city.grid.crs}", "OGC:CRS84").transform(*mid)
    return {"identifier": identifier, "country": "SWE", "name": f"zone {identifier}", "type": "COMMON",
            "restriction": restriction, "restrictionConditions": [], "region": 0, "reason": ["OTHER"],
            "otherReasonInfo": "", "regulationExemption": "NO", "uSpaceClass": "", "message": message,
            "zoneAuthority": [{"name": "test", "service": "", "email": "", "contactName": "", "siteURL": "",
                               "phone": "", "purpose": "AUTHORIZATION", "intervalBefore": ""}],
            "applicability": applicability or [{"permanent": "YES"}],
            "geometry": [{"uomDimensions": "M", "lowerLimit": 0, "lowerVerticalReference": "AGL",
                          "upperLimit": 120, "upperVerticalReference": "AGL",
                          "horizontalProjection": {"type": "Circle", "center": [lon, lat], "radius": radius}}],
            "extendedProperties": {}}


def _file(*zones) -> bytes:
    return json.dumps({"title": "test", "description": "", "features": list(zones)}).encode()


def _circle(city, radius=RADIUS, offset=(0.0, 0.0)):
    mid = (np.asarray(city.start) + np.asarray(city.goal)) / 2 + np.asarray(offset)
    return Point(*mid).buffer(radius)


def _upload(widget, content: bytes, name: str = "zones.json"):
    widget.value = ({"name": name, "type": "application/json", "size": len(content), "content": memoryview(content),
                     "last_modified": NOW},)


def _frontier(state: AppState):
    thread = state.compute_frontier()
    assert thread is not None, state.message
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "the frontier computation did not finish in time"
    assert state.frontier is not None, state.message
    return state.frontier


def _routes(frontier) -> list:
    return [np.asarray(r.vertices, dtype=float) for r in frontier.routes]


def test_uploaded_zones_are_drawn_by_restriction_with_their_message_on_hover(small_city):
    d = Dashboard(small_city, offline=True)
    s, c, m = d.state, d.controls_view, d.map_view
    assert s.geozones is None and c.clear_geozones.disabled and m.geozones_layer.data["features"] == []
    assert c.geozones_upload.accept == ".json,.geojson"
    content = _file(_zone(small_city), _zone(small_city, "TEST-2", "CONDITIONAL", 40.0, (200.0, 150.0),
                                             message="fly with care"))
    _upload(c.geozones_upload, content)
    assert s.message_level == "info" and "2 zone volumes" in s.message and "1 PROHIBITED polygon" in s.message, \
        s.message
    assert c.geozones_upload.value == () and not c.clear_geozones.disabled
    assert "zones.json" in c.geozones_status.value and "routes avoid 1 polygon" in c.geozones_status.value
    features = m.geozones_layer.data["features"]
    assert m.geozones_layer in m.map.layers
    assert [f["properties"]["identifier"] for f in features] == ["TEST-1", "TEST-2"]
    prohibited, conditional = (f["properties"] for f in features)
    assert prohibited["style"]["fillColor"] == GEOZONE_COLOURS["PROHIBITED"] == "#D55E00"
    assert conditional["style"]["fillColor"] == GEOZONE_COLOURS["CONDITIONAL"] == "#56B4E9"
    assert "skyrisk-geozone-prohibited" in prohibited["style"]["className"]
    # The drawn circle is the zone: its area in the grid's CRS is that of the 90 m circle.
    poly = shapely.geometry.shape(features[0]["geometry"])
    xy = transformer("OGC:CRS84", f"EPSG:{small_city.grid.crs}").transform(*np.asarray(poly.exterior.coords).T)
    assert shapely.Polygon(np.column_stack(xy)).area == pytest.approx(np.pi * RADIUS ** 2, rel=1e-3)
    legend = m.geozone_legend.value
    assert "skyrisk-geozone-legend" in legend and 'data-restriction="PROHIBITED"' in legend
    assert 'data-restriction="CONDITIONAL"' in legend and "#D55E00" in legend
    # Hovering a zone (what ipyleaflet's on_hover calls) shows its message.
    m.geozones_layer._hover_callbacks(event="mouseover", feature=features[1], properties=features[1]["properties"])
    assert "fly with care" in m.geozone_info.value and "CONDITIONAL" in m.geozone_info.value
    assert "0 m AGL to 120 m AGL" in m.geozone_info.value
    # Clearing removes them from the map.
    c.clear_geozones.click()
    assert s.geozones is None and m.geozones_layer.data["features"] == [] and m.geozone_legend.value == ""
    assert c.clear_geozones.disabled and "no geozones" in c.geozones_status.value


def test_frontier_routes_avoid_the_prohibited_zone_and_clearing_restores_it(small_city):
    s = AppState(small_city)
    free = _frontier(s)
    circle = _circle(small_city)
    assert any(LineString(v).intersects(circle) for v in _routes(free))  # the zone is in the way
    assert s.load_geozones(_file(_zone(small_city)), "zones.json")
    assert s.frontier is None and len(s.geozones_no_fly) == 1  # the zones changed what routes may do
    avoided = _frontier(s)
    assert "avoiding 1 restricted zone" in s.message
    assert avoided.routes and not any(LineString(v).intersects(circle.buffer(-1.0)) for v in _routes(avoided))
    # removing the zones gives back the frontier of before, route for route
    assert s.clear_geozones() and s.frontier is None and s.geozones_no_fly == []
    again = _frontier(s)
    assert len(again.routes) == len(free.routes)
    for a, b in zip(_routes(again), _routes(free)):
        np.testing.assert_array_equal(a, b)
    # an empty upload removes them too
    assert s.load_geozones(_file(_zone(small_city)), "zones.json") and s.frontier is None
    assert s.load_geozones(b"", "empty.json") and s.geozones is None and s.geozones_no_fly == []
    assert s.message == "geozones removed"


def test_a_path_starting_in_a_prohibited_zone_is_a_message(small_city):
    s = AppState(small_city)
    assert s.load_geozones(_file(_zone(small_city, radius=2000.0)), "big.json")
    thread = s.compute_frontier()
    assert thread is not None and s.wait(TIMEOUT)
    assert s.frontier is None and s.message_level == "error"
    assert "lies in a no-fly area" in s.message and "include the prohibited geozones" in s.message and "\n" not in s.message, s.message


def test_a_byte_order_mark_is_accepted_and_said(small_city):
    s = AppState(small_city)
    assert s.load_geozones(b"\xef\xbb\xbf" + _file(_zone(small_city)), "bom.json")
    assert s.message_level == "info" and s.message.endswith("; a UTF-8 byte-order mark was skipped"), s.message
    assert s.message.count("bom.json") == 1


def test_a_conditional_zone_is_drawn_and_listed_but_not_avoided(small_city):
    s = AppState(small_city)
    assert s.load_geozones(_file(_zone(small_city, restriction="CONDITIONAL")), "c.json")
    assert s.geozones_no_fly == [] and "0 PROHIBITED polygons" in s.message
    assert any(LineString(v).intersects(_circle(small_city)) for v in _routes(_frontier(s)))


def test_the_frontier_operation_takes_the_zones_as_plain_wkb(small_city):
    # What the worker gets: bytes only, which pickle; the op rebuilds the polygons.
    s = AppState(small_city)
    s.load_geozones(_file(_zone(small_city)))
    no_fly = list(s.geozones_no_fly)
    assert all(isinstance(b, bytes) for b in no_fly) and pickle.loads(pickle.dumps(no_fly)) == no_fly
    rows = []

    def emit(kind, value):
        rows.append(value)

    ops.frontier(ops.Context(emit=emit), scenario=small_city, r=s.r, sigma=s.sigma, weight=s.weight,
                 method="hull", start=small_city.start, goal=small_city.goal, no_fly=no_fly)
    circle = _circle(small_city).buffer(-1.0)
    assert rows and not any(LineString(r.vertices).intersects(circle) for r in rows[0].routes)


def test_the_risk_view_lists_the_zones_each_segment_crosses(small_city):
    d = Dashboard(small_city, offline=True)
    s, v = d.state, d.risk_view
    a, b = np.asarray(small_city.start), np.asarray(small_city.goal)
    s.path = [a.tolist(), (a + (b - a) * 0.25).tolist(), (a + (b - a) * 0.75).tolist(), b.tolist()]
    assert s.wait_risk(TIMEOUT) and 'data-col="geozones"' not in v.table.value  # no zones: no column
    assert s.load_geozones(_file(_zone(small_city), _zone(small_city, "FAR", "REQ_AUTHORISATION", 30.0,
                                                          (250.0, 250.0))), "zones.json")
    assert s.wait_risk(TIMEOUT) and len(s.risk_table) == 3
    assert [[z["identifier"] for z in seg] for seg in s.risk_geozones] == [[], ["TEST-1"], []]
    assert s.risk_geozones[1] == [{"identifier": "TEST-1", "restriction": "PROHIBITED", "name": "zone TEST-1"}]
    table = v.table.value
    assert table.count('data-col="geozones"') == 3 and "<th>geozones</th>" in table
    row = re.search(r'data-segment="1">.*?</tr>', table).group(0)
    assert 'class="skyrisk-segment-geozone" data-identifier="TEST-1" data-restriction="PROHIBITED"' in row
    assert "skyrisk-segment-geozone" not in re.search(r'data-segment="0">.*?</tr>', table).group(0)
    # a threshold change re-flags without a new assessment and keeps the zones
    s.threshold = s.threshold * 10
    assert not s.risk_busy and [len(g) for g in s.risk_geozones] == [0, 1, 0]
    # the selected route of the frontier, which avoids the zone, crosses none
    _frontier(s)
    s.selected_route = 0
    assert s.wait_risk(TIMEOUT) and s.risk_source == "route 0"
    assert len(s.risk_geozones) == len(s.risk_table) and not any(s.risk_geozones)
    # removing the zones removes the column
    s.clear_geozones()
    assert s.wait_risk(TIMEOUT) and s.risk_geozones == [] and 'data-col="geozones"' not in v.table.value


def test_a_time_limited_zone_counts_as_active_and_the_note_says_so(small_city):
    s = AppState(small_city)
    when = [{"permanent": "NO", "startDateTime": "2030-01-01T00:00:00Z", "endDateTime": "2030-01-02T00:00:00Z"}]
    assert s.load_geozones(_file(_zone(small_city, restriction="REQ_AUTHORISATION", applicability=when)))
    assert s.wait_risk(TIMEOUT) and s.risk_geozones == [[{"identifier": "TEST-1", "restriction": "REQ_AUTHORISATION",
                                                          "name": "zone TEST-1"}]]
    assert "time-limited geozones are listed as active" in s.risk_note


@pytest.mark.parametrize("content, expect", [
    (b"this is not json", "not JSON"),
    (b'{"features": [{"identifier": "Z1", "restriction": "FORBIDDEN"}]}', "Z1"),
    (b'{"type": "Point"}', "neither ED-269"),
    (b"\xff\xfe\x00", "UTF-16"),
])
def test_a_bad_file_is_a_one_line_message_and_keeps_the_zones_before(small_city, content, expect):
    d = Dashboard(small_city, offline=True)
    s, c = d.state, d.controls_view
    good = _file(_zone(small_city))
    _upload(c.geozones_upload, good)
    zones = s.geozones
    _upload(c.geozones_upload, content, "bad.json")
    assert s.message_level == "error" and expect in s.message, s.message
    assert "\n" not in s.message and "Traceback" not in s.message
    assert s.message.startswith("could not read geozones 'bad.json': ") and "geozone bytes" not in s.message
    assert s.message.count("bad.json") == 1
    assert s.geozones is zones and len(s.geozones_no_fly) == 1 and c.geozones_upload.value == ()


def test_too_big_and_wrong_grids_are_refused(small_city):
    from skyrisk.scenarios import get_scenario

    d = Dashboard(small_city, offline=True)
    s = d.state
    big = b" " * (MAX_GEOZONES_BYTES + 1)
    _upload(d.controls_view.geozones_upload, big)
    assert s.message_level == "error" and "more than the 8,000,000 bytes" in s.message and s.geozones is None
    assert not s.load_geozones(big) and "more than" in s.message
    assert not s.load_geozones("not bytes") and "expected the bytes" in s.message
    paper = AppState(get_scenario("paper-instance"))
    assert not paper.load_geozones(_file(_zone(small_city))) and "no CRS" in paper.message
    # zones loaded, then a scenario without a CRS: removed, and said so
    assert s.load_geozones(_file(_zone(small_city)))
    s.load_scenario(get_scenario("paper-instance"))
    assert s.geozones is None and s.geozones_no_fly == [] and s.message_level == "error"
    assert "geozones were removed" in s.message and "no CRS" in s.message


def test_zones_off_the_grid_are_said_to_be_off_the_map(small_city):
    d = Dashboard(small_city, offline=True)
    s, m = d.state, d.map_view
    assert s.load_geozones(_file(_zone(small_city, offset=(50_000.0, 0.0))))
    assert s.geozones_no_fly == [] and m.geozones_layer.data["features"] == []
    assert "no geozone lies over the map (1 volume loaded)" in m.geozone_legend.value


@pytest.mark.slow  # starts a compute worker (about 6 s), as tests/test_compute_worker.py does
def test_the_worker_routes_around_and_lists_the_zones_as_the_kernel_does(small_city, tmp_path):
    # make app's worker gets the zones as plain data (WKB polygons, the file's bytes) and gives
    # the numbers the kernel computes itself.
    import os

    from skyrisk.dashboard.compute import WorkerCompute
    from tests.test_compute_worker import start_worker

    socket_path = tmp_path / "w.sock"
    proc = start_worker(socket_path, "--parent", str(os.getpid()))
    try:
        results = []
        for compute in (WorkerCompute(str(socket_path), connect_timeout=TIMEOUT), None):
            s = AppState(small_city, compute=compute) if compute is not None else AppState(small_city)
            assert s.load_geozones(_file(_zone(small_city)), "zones.json")
            assert s.wait_risk(TIMEOUT)
            frontier = _frontier(s)
            results.append((_routes(frontier), s.risk_geozones, s.risk_totals))
        (w_routes, w_zones, w_totals), (k_routes, k_zones, k_totals) = results
        assert w_zones == k_zones == [[{"identifier": "TEST-1", "restriction": "PROHIBITED", "name": "zone TEST-1"}]]
        assert w_totals == k_totals and len(w_routes) == len(k_routes)
        for a, b in zip(w_routes, k_routes):
            np.testing.assert_array_equal(a, b)
        assert not any(LineString(v).intersects(_circle(small_city).buffer(-1.0)) for v in w_routes)
    finally:
        proc.terminate()
        proc.wait(TIMEOUT)


def test_the_map_draws_at_most_its_bound_and_says_so(small_city):
    from skyrisk.dashboard._risk_style import geozone_legend_html
    from skyrisk.dashboard.map_view import geozone_features
    from skyrisk.models.airspace.geozones import read_geozones

    zones = read_geozones(_file(_zone(small_city), _zone(small_city, "TEST-2", "REQ_AUTHORISATION", 30.0,
                                                        (150.0, 0.0))))
    features, total = geozone_features(zones, max_features=1)
    assert len(features) == 1 and total == 2
    assert "skyrisk-geozone-req-authorisation" in geozone_features(zones)[0][1]["properties"]["style"]["className"]
    assert "1 of 2 zone volumes drawn" in geozone_legend_html({"PROHIBITED": 1}, 1, 2)
    assert "drawn" not in geozone_legend_html({"PROHIBITED": 1}, 2, 2)


def test_the_risk_csv_carries_the_zones_while_they_are_loaded():
    import pandas as pd

    from skyrisk.dashboard.exports import RISK_TABLE_COLUMNS, risk_table_csv

    table = pd.DataFrame({c: [0, 1] if c == "segment" else [False, True] if c == "over_threshold" else [0.5, 1.5]
                          for c in RISK_TABLE_COLUMNS})
    plain = risk_table_csv(table)
    assert plain.splitlines()[0].split(",") == list(RISK_TABLE_COLUMNS)
    zoned = risk_table_csv(table, [[], [{"identifier": "Z1", "restriction": "PROHIBITED", "name": "z"}]])
    lines = zoned.splitlines()
    assert lines[0].endswith(",geozones") and lines[1].endswith(",") and lines[2].endswith(",Z1 (PROHIBITED)")
