"""The dashboard without a browser: state, derived values, views' widgets, threads, errors.

Small grids where speed matters: the paper instance (local frame, no map) and a 50×50-cell
crop of the synthetic city (SWEREF99 TM, so it has a map). The notebook itself runs in
tests/test_notebooks.py.
"""

from __future__ import annotations

import base64
import datetime
import html
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from traitlets import TraitError

from skyrisk.dashboard.app import Dashboard
from skyrisk.dashboard.state import MAX_UPLOAD_BYTES, REFINE_WARM_START, REFINED, AppState
from skyrisk.exposure import path_exposure
from skyrisk.flightplan import FlightPlan
from skyrisk.scenarios import Scenario, default_scenario, get_scenario

NOW = datetime.datetime.now(datetime.timezone.utc)
TIMEOUT = 120  # seconds to wait for a background computation


@pytest.fixture(scope="module")
def paper() -> Scenario:
    return get_scenario("paper-instance")


def computed(state: AppState) -> AppState:
    thread = state.compute_frontier()
    assert thread is not None, state.message
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "the frontier computation did not finish in time"
    assert state.frontier is not None, state.message
    return state


def href(html_text: str) -> str:
    start = html_text.index('href="') + len('href="')
    return html_text[start:html_text.index('"', start)]


def decode_data_url(url: str) -> str:
    head, payload = url.split(",", 1)
    assert head.endswith(";base64"), head
    return base64.b64decode(payload).decode("utf-8")


# --- the state alone ------------------------------------------------------------------------


def test_state_imports_no_widget_library():
    code = ("import sys, skyrisk.dashboard.state; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('ipywidgets', 'ipyleaflet', 'bqplot', 'IPython')]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_first_render_imports_no_matplotlib():
    # Its two colour maps are skyrisk.dashboard._colormaps (kernel start-up: issue 12).
    code = ("import sys; from skyrisk.dashboard.app import Dashboard; Dashboard.demo(offline=True).state.wait_risk(120); "
            "assert 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("name", ["magma_r", "viridis"])
def test_colour_maps_are_matplotlib_s(name):
    import matplotlib
    from matplotlib.colors import LogNorm

    from skyrisk.dashboard._colormaps import COLORMAPS, log_norm

    rng = np.random.default_rng(0)
    values = np.concatenate([rng.lognormal(3.0, 3.0, 20_000), [0.0, -1.0, np.nan, np.inf, 0.7, 2e4]])
    want = matplotlib.colormaps[name](LogNorm(vmin=0.7, vmax=2e4)(values), bytes=True)
    assert np.array_equal(COLORMAPS[name](log_norm(values, 0.7, 2e4), bytes=True), want)
    fractions = np.concatenate([np.linspace(0.0, 1.0, 16), rng.uniform(-0.2, 1.2, 1000), [np.nan]])
    assert np.array_equal(COLORMAPS[name](fractions), matplotlib.colormaps[name](fractions))


def test_path_exposure_follows_path_r_and_scenario(small_city, paper):
    s = AppState(small_city)
    assert s.path == [list(small_city.start), list(small_city.goal)]
    e = path_exposure(small_city.grid, s.path, small_city.r)
    assert s.exposure["people_union"] == pytest.approx(e.people_union)
    assert s.exposure["people_additive"] == pytest.approx(e.people_additive)
    assert s.exposure["efr_per_flight_hour"] == pytest.approx(e.efr_per_flight_hour)

    path = [[small_city.start[0], small_city.start[1]], [small_city.start[0] + 300, small_city.start[1] - 200],
            list(small_city.goal)]
    s.path = path
    assert s.exposure["length_m"] == pytest.approx(path_exposure(small_city.grid, path, s.r).length_m)
    before = s.exposure["people_union"]
    s.r = 15.0
    assert s.exposure["people_union"] == pytest.approx(path_exposure(small_city.grid, path, 15.0).people_union)
    assert s.exposure["people_union"] < before

    s.path = s.path[:1]
    assert s.exposure is None  # one vertex: no path yet
    s.load_scenario(paper)
    assert s.r == paper.r and s.sigma == paper.sigma and s.exposure is not None
    assert s.exposure["outside_fraction"] > 0  # the paper's start and goal sit on the grid's edges


@pytest.mark.parametrize("name, value, match", [
    ("r", -5.0, "r must be > 0 m"),
    ("r", float("nan"), "r must be a finite number"),
    ("r", 1e7, "larger side"),
    ("sigma", 1.0, "sigma must lie between one cell"),
    ("altitude", 0.0, r"altitude must be 0 < x ≤ 2000 m, got 0.0"),
    ("wind_speed", -1.0, "wind_speed must be 0 ≤ x ≤ 32.7 m/s"),
    ("wind_from", 400.0, "wind direction"),
    ("tolerance", -1.0, "tolerance must be"),
    ("vehicle", "broomstick", "vehicle must be one of"),
    ("path", [[0.0, 0.0], [float("inf"), 1.0]], "finite"),
    ("path", [[0.0, 0.0, 1.0]], "pair"),
    ("selected_route", 0, "no frontier"),
])
def test_inputs_are_validated_with_clear_messages(paper, name, value, match):
    s = AppState(paper)
    old = getattr(s, name)
    with pytest.raises(TraitError, match=match):
        setattr(s, name, value)
    assert getattr(s, name) == old


def test_r_from_vehicle(small_city):
    import skyrisk.models.impact as descent
    s = AppState(small_city)
    d = Dashboard(state=s)
    s.vehicle = "heavy_multirotor"
    assert s.altitude == pytest.approx(100.0)  # the vehicle's cruise altitude
    s.r_mode = "vehicle"
    assert s.r == pytest.approx(descent.impact_radius("heavy_multirotor", 100.0, wind_speed=0.0))
    assert d.controls_view.r.disabled and d.controls_view.r.value == pytest.approx(s.r)
    union = d.controls_view.exposure_union.value
    s.wind_speed = 8.0
    assert s.r == pytest.approx(descent.impact_radius("heavy_multirotor", 100.0, wind_speed=8.0))
    assert d.controls_view.exposure_union.value != union
    d.controls_view.altitude.value = 60.0  # through the widget
    assert s.r == pytest.approx(descent.impact_radius("heavy_multirotor", 60.0, wind_speed=8.0))
    s.impact_rule = "easa_1to1"
    assert s.r == pytest.approx(60.0)
    s.r_mode = "manual"
    assert not d.controls_view.r.disabled


def test_vehicle_r_too_large_for_the_grid_is_a_message(paper):
    s = AppState(paper)  # 650 m square: the fixed-wing's 1 km glide does not fit
    s.vehicle = "small_fixed_wing"
    s.r_mode = "vehicle"
    assert s.message_level == "error" and "larger side" in s.message
    assert s.r == paper.r


# --- the views ------------------------------------------------------------------------------


def test_r_slider_updates_the_union_label_and_clears_the_frontier(small_city):
    d = Dashboard(small_city)
    c = d.controls_view
    union = c.exposure_union.value
    assert union.endswith("people")
    computed(d.state)
    c.r.value = 25.0
    assert d.state.r == 25.0
    assert c.exposure_union.value != union
    e = path_exposure(small_city.grid, d.state.path, 25.0)
    assert c.exposure_union.value == f"{e.people_union:,.1f} people"
    assert d.state.frontier is None and len(d.pareto_view.routes.x) == 0  # computed for another r


def test_invalid_input_in_a_widget_becomes_a_message_and_reverts(small_city):
    d = Dashboard(small_city)
    c = d.controls_view
    c.altitude.value = -3.0
    assert d.state.message_level == "error" and "altitude must be 0 < x" in d.state.message
    assert c.altitude.value == d.state.altitude == 50.0
    assert "altitude must be" in d.message_view.html.value
    assert "skyrisk-message-error" in d.message_view.html._dom_classes
    c.tolerance.value = -10.0
    assert "tolerance must be" in d.state.message and c.tolerance.value == 0.0


def test_compute_in_background_fills_the_scatter_table_and_downloads(small_city):
    d = Dashboard(small_city)
    s = d.state
    p = d.pareto_view
    assert "no frontier" in p.figure.title
    computed(s)
    n = len(s.frontier.routes)
    assert n >= 2 and len(p.routes.x) == n and len(p.routes.colors) == n
    np.testing.assert_allclose(p.routes.x, s.frontier.points[:, 0] / 1000)
    assert all(r.on_hull for r in s.frontier.routes) and len(p.hull.x) == 0  # rings only among non-hull routes
    assert all(r.family for r in s.frontier.routes)
    assert len(s.route_table) == n and all(row["people_union"] is not None for row in s.route_table)
    assert s.progress == 1.0 and not s.busy and not p.compute_button.disabled and p.cancel_button.disabled
    groups = len({r.family for r in s.frontier.routes})
    assert "routes from start to goal" in s.message and f"in {groups} group" in s.message
    assert "families" not in s.message and "route grid" not in s.message  # the plain words of issue 24
    csv_text = decode_data_url(href(d.controls_view.download_csv.value))
    lines = csv_text.strip().splitlines()
    assert lines[0].startswith("index,length_m,people,people_union") and len(lines) == n + 1
    assert "select a route" in d.controls_view.download_geojson.value


def test_selecting_a_route_updates_label_map_and_download(small_city):
    d = Dashboard(small_city)
    s = computed(d.state)
    k = len(s.frontier.routes) // 2
    route = s.frontier.routes[k]
    d.pareto_view.routes.selected = [k]  # a click on the point
    assert s.selected_route == k
    info = d.pareto_view.info.value
    e = path_exposure(small_city.grid, route.vertices, s.r)
    assert f"{e.people_union:,.1f} people" in info and f"{route.people:,.1f} people" in info
    assert route.family in info
    assert not d.pareto_view.adopt_button.disabled
    feature = d.map_view.selected_layer.data["features"][0]
    assert feature["properties"]["style"]["className"] == "skyrisk-selected-route"
    xy = d.map_view.projection.to_xy(feature["geometry"]["coordinates"])
    np.testing.assert_allclose(xy, route.vertices, atol=1e-6)

    text = decode_data_url(href(d.controls_view.download_geojson.value))
    obj = json.loads(text)
    assert obj["properties"]["skyrisk"] == "flightplan/1" and obj["properties"]["vehicle"] == s.vehicle
    plan = FlightPlan.from_geojson(text.encode())
    np.testing.assert_allclose(plan.to_metric(epsg=small_city.grid.crs).xy, route.vertices, atol=1e-6)
    assert all(p.alt == s.altitude for p in plan.points)
    # the same route for the operators' tools: a QGC mission that takes off and lands, read back
    from skyrisk.flightplan.formats import read_plan_bytes

    html_text = d.controls_view.download_geojson.value
    assert "QGroundControl .plan" in html_text and "Google Earth KML" in html_text
    qgc = html_text[html_text.index('.plan" href="') + len('.plan" href="'):]
    mission = read_plan_bytes(decode_data_url(qgc[:qgc.index('"')]).encode(), "qgc", "download.plan").plan
    assert mission.points[0].alt == 0.0 and mission.points[-1].alt == 0.0
    np.testing.assert_allclose(mission.to_metric(epsg=small_city.grid.crs).xy[1:-1], route.vertices, atol=1e-3)

    s.selected_route = 0  # from the state side: the scatter follows
    assert list(d.pareto_view.routes.selected) == [0]
    d.pareto_view.routes.selected = None
    assert s.selected_route is None and d.map_view.selected_layer.data["features"] == []


def test_adopt_selected_route(small_city):
    d = Dashboard(small_city)
    s = computed(d.state)
    assert not s.adopt_selected_route() and "no route selected" in s.message
    s.selected_route = 1
    d.pareto_view.adopt_button.click()
    route = s.frontier.routes[1]
    np.testing.assert_allclose(s.path, route.vertices)
    assert s.exposure["length_m"] == pytest.approx(route.length_m)
    assert s.exposure["people_buffer"] == pytest.approx(route.people, rel=1e-9)  # the default weight's value
    assert d.map_view.draw.data[0]["geometry"]["type"] == "LineString"
    assert len(d.map_view.vertices_layer.data["features"]) == len(route.vertices)
    assert s.frontier is not None  # same start and goal: the frontier still holds


def test_exact_and_tolerance_methods(paper):
    d = Dashboard(state=AppState(paper, method="exact"))
    s = computed(d.state)
    exact = len(s.frontier.routes)
    assert s.frontier.method == "exact" and exact > 20
    hull = [r for r in s.frontier.routes if r.on_hull]
    assert 2 <= len(hull) < exact and len(d.pareto_view.hull.x) == len(hull)  # rings mark the hull
    assert "lower hull" in d.pareto_view.legend.value
    assert "no Pareto route is left out" in d.pareto_view.certificate.value
    s.method, s.tolerance = "tolerance", 200.0
    computed(s)
    assert s.frontier.method == "tolerance" and len(s.frontier.routes) <= exact
    s.method = "cover"
    computed(s)
    assert s.frontier.method == "cover" and s.frontier.stats["certificate"].certified
    assert "a proven cover</b> of the exact frontier at ε = 0.5% people, ε_l = 0.1% length" in d.pareto_view.certificate.value
    s.selected_route = 0
    assert "skyrisk-selected-gap" in d.pareto_view.info.value


def test_weight_control_switches_what_the_search_counts(small_city):
    d = Dashboard(small_city)
    s = computed(d.state)
    assert s.weight == "buffer" and d.controls_view.weight.value == "buffer"
    assert "buffer bound" in d.pareto_view.y_axis.label
    assert d.pareto_view.path_point.y[0] == pytest.approx(s.exposure["people_buffer"])
    assert "certified by the hull line" in d.pareto_view.certificate.value
    buffer_points = s.frontier.points
    for route in s.frontier.routes:  # never below the people under the route
        assert route.people >= path_exposure(small_city.grid, route.vertices, s.r).people_union * (1 - 1e-9)
    d.controls_view.weight.value = "rectangle"
    assert s.weight == "rectangle" and s.frontier is None  # a new count: the frontier is recomputed
    assert "rectangles" in d.pareto_view.y_axis.label
    assert d.pareto_view.path_point.y[0] == pytest.approx(s.exposure["people_additive"])
    computed(s)
    route = s.frontier.routes[-1]
    assert route.people == pytest.approx(path_exposure(small_city.grid, route.vertices, s.r).people_additive, rel=1e-9)
    assert not np.array_equal(buffer_points, s.frontier.points)
    labels = [lab.value for lab in (d.controls_view.exposure_union, d.controls_view.exposure_buffer, d.controls_view.exposure_additive)]
    assert all(v.endswith(" people") for v in labels)


def test_graph_is_built_once_per_scenario_and_sigma(monkeypatch, paper):
    import skyrisk.routing

    calls = []
    real = skyrisk.routing.build_graph
    monkeypatch.setattr(skyrisk.routing, "build_graph", lambda *a, **k: calls.append(a[1:]) or real(*a, **k))
    s = AppState(paper)
    computed(s)
    s.r = 30.0
    computed(s)
    s.r = paper.r
    computed(s)
    assert len(calls) == 1  # the other r come from Graph.with_r
    s.sigma = 2 * paper.grid.cell_size
    computed(s)
    assert len(calls) == 2


def test_refine_replaces_part_of_the_hull_by_the_exact_frontier(small_city):
    from skyrisk.routing import build_graph, exact_frontier

    d = Dashboard(small_city)
    s = d.state
    button = d.controls_view.refine
    assert button.disabled  # nothing to refine yet
    assert s.refine_frontier() is None and "select a route" in s.message
    computed(s)
    hull = s.frontier
    k = len(hull.routes) // 2
    s.selected_route = k
    assert not button.disabled
    button.click()
    s.wait(TIMEOUT)
    f = s.frontier
    assert f.method == "hull, exact in part", s.message
    selected = f.routes[s.selected_route]  # still the route refined around
    assert (selected.length_m, selected.people) == pytest.approx((hull.routes[k].length_m, hull.routes[k].people),
                                                                 rel=1e-9)
    lo, hi = hull.routes[k - 1].length_m, hull.routes[k + 1].length_m
    assert f.stats["refined_range_m"] == (lo, hi)
    # Independent check: the exact frontier of the same graph, restricted to [lo, hi].
    graph = build_graph(small_city.grid, s.r, s.sigma)
    def inside(length):
        return lo * (1 - 1e-9) <= length <= hi * (1 + 1e-9)

    want = [p for p in exact_frontier(graph, hull.start, hull.goal).points if inside(p[0])]
    got = [p for p in f.points if inside(p[0])]
    assert len(got) == len(want) > 3
    assert np.allclose(got, want, rtol=1e-9, atol=0)
    # Outside the range the hull routes are kept as they were, and every hull route is still marked.
    outside = [(rt.length_m, rt.people) for rt in hull.routes if not inside(rt.length_m)]
    assert [(rt.length_m, rt.people) for rt in f.routes if not inside(rt.length_m)] == outside
    assert sum(rt.on_hull for rt in f.routes) == len(hull.routes)
    assert all(rt.family for rt in f.routes) and len(s.route_table) == len(f.routes)
    assert s.message_level == "info"
    # The route table: rows of kept routes come from the hull's table, new ones are computed.
    for k in range(len(f.routes)):
        row, route = s.route_table[k], f.routes[k]
        e = path_exposure(small_city.grid, route.vertices, s.r)
        assert row["index"] == k and row["length_m"] == route.length_m
        assert row["people_union"] == pytest.approx(e.people_union, rel=1e-12)


def test_refine_warm_starts_when_the_direct_search_is_too_large(small_city, monkeypatch):
    import skyrisk.routing.exact
    import skyrisk.routing.frontier
    import skyrisk.routing.workflow

    real = skyrisk.routing.exact.exact_frontier
    calls = []

    def exact_frontier(*args, **kwargs):
        if "progress" in kwargs:  # the dashboard's calls (the passes of a warm start come through here too)
            calls.append(kwargs.get("warm_start", ()))
            if not kwargs.get("warm_start"):
                raise skyrisk.routing.frontier.LabelBudgetExceeded("max_labels: the search needs more than 10 labels; raise max_labels")
        return real(*args, **kwargs)

    s = computed(AppState(small_city))
    hull = s.frontier
    s.selected_route = k = len(hull.routes) // 2
    monkeypatch.setattr(skyrisk.routing.workflow, "exact_frontier", exact_frontier)  # where the refinement looks it up
    s.refine_frontier().join(TIMEOUT)
    monkeypatch.undo()
    assert calls == [(), REFINE_WARM_START]
    assert s.frontier.method == REFINED, s.message
    assert [p["length_tolerance"] for p in s.frontier.stats["refine_stats"]["passes"]] == [*REFINE_WARM_START, 0.0]
    lo, hi = hull.routes[k - 1].length_m, hull.routes[k + 1].length_m
    want = real(s.graphs.get(small_city, s.sigma, s.r), hull.start, hull.goal, length_range=(lo, hi), hull=hull)
    got = [p for p in s.frontier.points if lo * (1 - 1e-9) <= p[0] <= hi * (1 + 1e-9)]
    assert np.allclose(got, want.points, rtol=1e-9, atol=0)


def test_refine_refuses_an_exact_frontier(paper):
    s = AppState(paper, method="exact")
    computed(s)
    s.selected_route = 0
    assert s.refine_frontier() is None and "already exact" in s.message


def test_cancel(small_city):
    s = AppState(default_scenario())  # the full city: the hull takes seconds
    thread = s.compute_frontier()
    assert s.busy and s.compute_frontier() is None and "already running" in s.message
    assert s.cancel()
    thread.join(TIMEOUT)
    assert not thread.is_alive()
    assert s.frontier is None and not s.busy and "cancelled" in s.message
    assert not s.cancel()  # nothing to cancel any more


def test_changing_r_during_a_computation_drops_its_result(small_city):
    s = AppState(default_scenario())
    thread = s.compute_frontier()
    s.r = 100.0
    thread.join(TIMEOUT)
    assert s.frontier is None and not s.busy
    assert "dropped" in s.message or "cancelled" in s.message


def test_errors_become_messages(paper):
    s = AppState(paper)
    s.path = [[-100.0, -100.0], [300.0, 300.0]]
    assert s.compute_frontier() is None
    assert s.message_level == "error" and "outside the grid" in s.message and "start" in s.message
    s.path = [[100.0, 100.0]]
    assert s.compute_frontier() is None and "at least two vertices" in s.message
    s.path = [[100.0, 100.0], [103.0, 101.0]]  # one cell: start and goal snap together
    computed_thread = s.compute_frontier()
    computed_thread.join(TIMEOUT)
    assert s.frontier is None and s.message_level == "error" and "same vertex" in s.message
    assert "Traceback" not in s.message


def test_bad_uploads_become_messages(small_city, paper):
    d = Dashboard(small_city)
    s = d.state
    path = list(s.path)
    upload = d.controls_view.upload
    for content, expect in [
        (b"this is not json", "not valid JSON"),
        (json.dumps({"type": "Point", "coordinates": [16.1, 58.6]}).encode(), "LineString"),
        (b"\xff\xfe\x00", "UTF-8"),
    ]:
        s.message = ""
        upload.value = ({"name": "bad.geojson", "type": "application/json", "size": len(content),
                         "content": memoryview(content), "last_modified": NOW},)
        assert s.message_level == "error" and expect in s.message, s.message
        assert s.path == path and upload.value == ()
    big = b" " * (MAX_UPLOAD_BYTES + 1)
    assert not s.load_flight_plan(big, name="big.geojson") and "more than" in s.message
    p = AppState(paper)
    assert not p.load_flight_plan(b"{}") and "no CRS" in p.message


def test_upload_a_flight_plan(small_city):
    d = Dashboard(small_city)
    s = d.state
    xy = np.array([small_city.start, [small_city.start[0] + 250, small_city.start[1] - 100], small_city.goal])
    plan = FlightPlan.from_vertices(xy, small_city.grid.crs, altitude=80.0, speed=12.0, vehicle="heavy_multirotor")
    content = json.dumps(plan.to_geojson()).encode()
    d.controls_view.upload.value = ({"name": "plan.geojson", "type": "application/geo+json", "size": len(content),
                                     "content": memoryview(content), "last_modified": NOW},)
    assert s.message_level == "info" and "3 points" in s.message, s.message
    np.testing.assert_allclose(s.path, xy, atol=1e-6)
    assert s.altitude == 80.0
    if s.vehicle != "delivery_drone":  # the catalogue is there: the plan's vehicle is selected
        assert s.vehicle == "heavy_multirotor"
    # a plain LineString in lon/lat, 2-D positions: takes the current altitude
    lonlat = d.map_view.projection.to_lonlat(xy[:2]).tolist()
    assert s.load_flight_plan(json.dumps({"type": "LineString", "coordinates": lonlat}).encode())
    np.testing.assert_allclose(s.path, xy[:2], atol=1e-6)
    # a GIS line written in 3-D with every height 0: flown at the panel's altitude, and the message says so
    s.altitude = 65.0
    flat = [[*c, 0.0] for c in lonlat]
    assert s.load_flight_plan(json.dumps({"type": "LineString", "coordinates": flat}).encode(), "flat.geojson")
    assert s.message_level == "info" and "heights are all 0" in s.message and "65 m" in s.message, s.message
    assert s.altitude == 65.0


def test_upload_an_operators_mission(small_city, shared_data):
    """A QGroundControl mission from its own test suite, uploaded: read by its format, warnings shown."""
    s = AppState(small_city)
    data = (shared_data / "formats" / "qgc_simple_square.plan").read_bytes()
    s.load_flight_plan(data, "qgc_simple_square.plan")
    # the square lies elsewhere on Earth than the synthetic city: loaded all the same, said so
    assert s.message_level == "info" and "points" in s.message and "outside the grid" in s.message, s.message


def test_a_failed_load_leaves_the_whole_state_as_it_was(small_city):
    # A plan naming another vehicle whose altitude is out of range: the vehicle would be
    # selected first, then the altitude refused — nothing may change, the message says why.
    s = AppState(small_city)
    before = (s.vehicle, s.altitude, list(s.path), s.exposure)
    xy = np.array([small_city.start, small_city.goal])
    plan = FlightPlan.from_vertices(xy, small_city.grid.crs, altitude=1999.0, speed=12.0, vehicle="heavy_multirotor")
    doc = plan.to_geojson()
    for feature in doc["features"] if "features" in doc else [doc]:
        coords = feature["geometry"]["coordinates"]
        feature["geometry"]["coordinates"] = [[*c[:2], 5000.0] for c in coords]
    assert not s.load_flight_plan(json.dumps(doc).encode(), "high.geojson")
    assert s.message_level == "error" and "altitude must be" in s.message and "2000" in s.message, s.message
    assert (s.vehicle, s.altitude, list(s.path), s.exposure) == before
    with pytest.raises(TraitError, match="wind_speed must be"):
        s.wind_speed = 40.0


def test_map_clicks_and_draw_events_edit_the_path(small_city):
    d = Dashboard(small_city)
    s, m = d.state, d.map_view
    m.clear_button.click()
    assert s.path == [] and m.draw.data == [] and m.count_label.value == "0 vertices"
    assert d.controls_view.exposure_union.value == "–"
    lonlat = m.projection.to_lonlat([small_city.start, small_city.goal])
    m.map._interaction_callbacks(type="click", coordinates=[lonlat[0][1], lonlat[0][0]])  # what Leaflet sends
    assert len(s.path) == 1 and m.draw.data == []
    assert m.vertices_layer.data["features"][0]["properties"]["style"]["className"].endswith("skyrisk-path-start")
    m.map._interaction_callbacks(type="click", coordinates=[lonlat[1][1], lonlat[1][0]])
    np.testing.assert_allclose(s.path, [small_city.start, small_city.goal], atol=1e-6)
    feature = m.draw.data[0]
    assert feature["geometry"]["type"] == "LineString"
    assert feature["properties"]["style"]["className"] == "skyrisk-path"
    assert d.controls_view.exposure_union.value.endswith("people")
    m.map._interaction_callbacks(type="mousemove", coordinates=[lonlat[1][1], lonlat[1][0]])
    assert len(s.path) == 2  # only clicks add vertices
    m.click_mode.value = False
    m.map._interaction_callbacks(type="click", coordinates=[lonlat[1][1], lonlat[1][0]])
    assert len(s.path) == 2
    m.undo_button.click()
    assert len(s.path) == 1

    # The front end reports a polyline drawn with the Geoman tool (no skyrisk marker) ...
    mid = m.projection.to_lonlat([[small_city.start[0] + 200, small_city.start[1] - 300]])[0]
    drawn = {"type": "Feature", "properties": {"type": "polyline", "style": {}},
             "geometry": {"type": "LineString", "coordinates": [lonlat[0].tolist(), mid.tolist(), lonlat[1].tolist()]}}
    m.draw.data = [drawn]
    assert len(s.path) == 3
    assert m.draw.data[0]["properties"]["skyrisk"] == "path"  # tidied: one marked feature
    # ... an edit (vertex dragged) keeps the marker ...
    edited = json.loads(json.dumps(m.draw.data[0]))
    edited["geometry"]["coordinates"][1] = lonlat[1].tolist()
    m.draw.data = [edited]
    np.testing.assert_allclose(s.path[1], small_city.goal, atol=1e-6)
    # ... and a removal empties the path.
    m.draw.data = []
    assert s.path == []


def test_grid_without_crs_shows_a_notice_instead_of_a_map(paper):
    d = Dashboard(paper)
    assert d.map_view.map is None
    assert "no CRS" in d.map_view.notice.value or "without a CRS" in d.map_view.notice.value
    computed(d.state)  # the rest works
    d.state.selected_route = 0
    assert "route" in d.pareto_view.info.value
    assert "no CRS" in d.controls_view.download_geojson.value
    d.controls_view.scenario.value = "synthetic-city"  # switching scenario brings the map
    assert d.state.scenario.name == "synthetic-city" and d.map_view.map is not None
    assert d.map_view.widget.children[-2:] == (d.map_view.map, d.map_view.legends)  # legends under the map


def test_scenario_dropdown_keeps_a_custom_scenario(small_city):
    d = Dashboard(small_city)
    c = d.controls_view
    assert "small-city" in c.scenario.options and "paper-instance" in c.scenario.options
    c.scenario.value = "paper-instance"
    assert d.state.scenario.name == "paper-instance" and d.map_view.map is None
    c.scenario.value = "small-city"
    assert d.state.scenario is small_city and d.map_view.map is not None
    assert d.state.path == [list(small_city.start), list(small_city.goal)]


def test_offline_basemap(monkeypatch, small_city):
    online = Dashboard(small_city, offline=False).map_view.map
    assert [l.name for l in online.layers if l.base] == ["blank", "OpenStreetMap"]
    offline = Dashboard(small_city, offline=True).map_view.map
    bases = [l for l in offline.layers if l.base]
    assert [l.name for l in bases] == ["blank"] and bases[0].url.startswith("data:image/png;base64,")
    monkeypatch.setenv("SKYRISK_OFFLINE", "1")
    assert [l.name for l in Dashboard(small_city).map_view.map.layers if l.base] == ["blank"]


def test_unexpected_errors_in_callbacks_are_one_line_messages(small_city):
    from skyrisk.dashboard._guard import guarded

    s = AppState(small_city)

    def broken(_):
        raise RuntimeError("boom")

    guarded(s, broken)(None)
    assert s.message == "RuntimeError: boom" and s.message_level == "error"


def test_demo_builds_and_map_clicks_update_the_numbers():
    """Each click on the map appends a vertex and the union label follows (its latency is measured
    by benchmarks/dashboard_edits.py, not asserted here)."""
    d = Dashboard.demo()
    assert isinstance(d, Dashboard) and d.state.scenario.name == "synthetic-city"
    sc = d.state.scenario
    assert d.state.path == [list(sc.start), list(sc.goal)] and d.state.frontier is None
    assert d.map_view.map is not None and "skyrisk-dashboard" in d._dom_classes
    m, label = d.map_view, d.controls_view.exposure_union
    rng = np.random.default_rng(0)
    xmin, ymin, xmax, ymax = sc.grid.bounds
    m.clear_button.click()
    for k in range(6):
        x, y = rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)
        lon, lat = m.projection.to_lonlat([[x, y]])[0]
        before = label.value
        m.map._interaction_callbacks(type="click", coordinates=[lat, lon])
        assert len(d.state.path) == k + 1
        if len(d.state.path) >= 2:
            assert label.value != before


# --- comprehensive risk (issue 5 §2) -----------------------------------------------------------

BLOCK_EPSG, BLOCK_X0, BLOCK_Y0, BLOCK_CELL = 32633, 500_000.0, 6_501_000.0, 10.0
BLOCK_THRESHOLD = 5e-8  # between a segment over the dense block (≈ 2e-7) and one beside it (≈ 4e-9)


def _block_xy(x, y):
    """World coordinates (x east, y south of the top-left corner) [m] of the block scenario."""
    return [BLOCK_X0 + x, BLOCK_Y0 - y]


@pytest.fixture(scope="module")
def block() -> Scenario:
    """1 km² of 10 m cells at 100 people/km², a 150 m block at 20,000 /km² on the straight line."""
    from skyrisk.population import PopulationGrid

    people = np.full((100, 100), 100.0 * BLOCK_CELL ** 2 / 1e6)
    people[43:58, 43:58] = 20_000.0 * BLOCK_CELL ** 2 / 1e6
    grid = PopulationGrid(people, BLOCK_X0, BLOCK_Y0, BLOCK_CELL, BLOCK_EPSG)
    return Scenario("block", "a dense block on the straight line", grid, tuple(_block_xy(100, 500)),
                    tuple(_block_xy(900, 500)), 40.0, 4 * BLOCK_CELL)


def _block_state(block, **kwargs) -> AppState:
    s = AppState(block, threshold=BLOCK_THRESHOLD, **kwargs)
    s.path = [_block_xy(100, 500), _block_xy(200, 500), _block_xy(800, 500), _block_xy(900, 500)]
    assert s.wait_risk(TIMEOUT)
    return s


def test_risk_table_follows_path_vehicle_and_threshold(block):
    from skyrisk.assessment import DEFAULT_THRESHOLD_PER_FH

    assert AppState(block).threshold == DEFAULT_THRESHOLD_PER_FH
    s = _block_state(block)
    t = s.risk_table
    assert s.risk_source == "path" and list(t["segment"]) == [0, 1, 2]
    assert t["over_threshold"].tolist() == [False, True, False]
    assert s.risk_totals["segments_over_threshold"] == 1 and s.risk_totals["n_segments"] == 3
    for col in ("ground_people_per_fh", "ground_vehicles_per_fh", "air_aircraft_per_fh", "air_tfr_per_fh"):
        assert col in t.columns
    # The path: one vertex more, one segment more.
    s.path = s.path + [_block_xy(900, 800)]
    assert s.wait_risk(TIMEOUT) and len(s.risk_table) == 4
    # The vehicle: another crash rate, mass and speed → other numbers.
    before = s.risk_totals["total_per_flight"]
    other = next(v for v in __import__("skyrisk.models.vehicles", fromlist=["VEHICLES"]).VEHICLES if v != s.vehicle)
    s.vehicle = other
    assert s.wait_risk(TIMEOUT)
    assert s.risk_totals["total_per_flight"] != before
    s.vehicle = "delivery_drone"
    assert s.wait_risk(TIMEOUT)
    # The threshold re-flags without a new assessment.
    totals = s.risk_table["total_per_fh"].to_numpy()
    s.threshold = 1e-6
    assert not s.risk_busy and not s.risk_table["over_threshold"].any()
    assert np.array_equal(s.risk_table["total_per_fh"].to_numpy(), totals)
    s.threshold = 1e-12
    assert s.risk_table["over_threshold"].all() and s.risk_totals["threshold_per_fh"] == 1e-12
    for bad in (0.0, -1e-7, float("nan")):
        with pytest.raises(TraitError, match="threshold"):
            s.threshold = bad
    # No path → no table, a note instead.
    s.path = s.path[:1]
    assert s.risk_table is None and "two distinct vertices" in s.risk_note


def test_risk_of_a_path_reaching_beyond_the_data_says_so(block):
    # The panel assesses it (a drawn path may run off the map) and warns how much counts nobody.
    s = _block_state(block)
    assert s.risk_note == ""
    x0, y0, x1, y1 = block.grid.bounds
    s.path = [s.path[0], (x1 + 2000.0, s.path[0][1])]
    assert s.wait_risk(TIMEOUT) and s.risk_table is not None
    share = s.risk_table.attrs["outside_fraction"]
    assert share > 0.05 and f"{share:.1%} of the ground risk area lies outside the population data" in s.risk_note


def test_risk_table_of_the_selected_route_and_no_crs(small_city, paper):
    s = computed(AppState(small_city))
    s.selected_route = 0
    assert s.wait_risk(TIMEOUT) and s.risk_source == "route 0"
    assert len(s.risk_table) == len(s.risk_lonlat) - 1 >= 1
    s.selected_route = None
    assert s.wait_risk(TIMEOUT) and s.risk_source == "path"
    p = AppState(paper)
    assert p.risk_table is None and "CRS" in p.risk_note
    assert p.replan() is None and p.message_level == "error" and "CRS" in p.message


def test_risk_table_cells_and_totals_are_addressable(block):
    """Browser tests find a segment's column by ``data-col`` and a total by ``data-total``."""
    import re

    from skyrisk.dashboard.state import RISK_TABLE_COLUMNS

    d = Dashboard(state=_block_state(block), offline=True)
    s, v = d.state, d.risk_view
    table = v.table.value
    shown = [c for c in RISK_TABLE_COLUMNS if c != "total_per_flight"]  # per flight: in the CSV only
    for col in shown:
        assert table.count(f'data-col="{col}"') == len(s.risk_table)
    total = s.risk_table["total_per_fh"].iloc[1]
    assert re.search(r'data-segment="1">.*?<td data-col="total_per_fh">.*?</span>' + re.escape(f"{total:.3g}") + "</td>",
                     table)
    for key in ("length_m", "n_segments", "segments_over_threshold", "total_per_fh", "max_segment_per_fh"):
        assert re.search(rf"<tr data-total='{key}'><th[^>]*>[^<]*</th><td class=\"skyrisk-totals-original\">", v.totals.value)
    assert re.search(r"<tr data-total='n_segments'>.*?<td class=\"skyrisk-totals-original\">3</td>", v.totals.value)


def test_risk_view_map_layer_and_csv(block):
    d = Dashboard(state=_block_state(block), offline=True)
    s, m, v = d.state, d.map_view, d.risk_view
    assert m.risk_layer in m.map.layers and m.replanned_layer in m.map.layers
    segments = m.risk_segments_layer.data["features"]
    outlines = m.risk_over_layer.data["features"]
    assert len(segments) == 3 and [f["properties"]["segment"] for f in outlines] == [1]
    assert outlines[0]["properties"]["style"]["className"] == "skyrisk-risk-over"
    assert all("skyrisk-risk-segment" in f["properties"]["style"]["className"] for f in segments)
    assert len({f["properties"]["style"]["color"] for f in segments[:2]}) == 2  # coloured by risk
    assert "skyrisk-risk-legend" in m.risk_legend.value
    html_table = v.table.value
    assert 'class="skyrisk-risk-table"' in html_table
    assert html_table.count('class="skyrisk-risk-row') == 3 and html_table.count("skyrisk-risk-over") == 1
    assert "skyrisk-totals-original" in v.totals.value and "skyrisk-totals-replanned" not in v.totals.value
    # The threshold box writes the state; a bad entry is a message and reverts.
    v.threshold.value = "1e-6"
    assert s.threshold == 1e-6 and m.risk_over_layer.data["features"] == []
    assert "skyrisk-risk-over" not in v.table.value
    v.threshold.value = "lots"
    assert s.message_level == "error" and "threshold" in s.message and v.threshold.value == "1e-06"
    v.threshold.value = "-3"
    assert s.message_level == "error" and s.threshold == 1e-6
    # The CSV download holds the segments.
    link = d.controls_view.download_risk_csv.value
    assert "skyrisk-download-link" in link and 'download="skyrisk-segment-risk.csv"' in link
    lines = decode_data_url(href(link)).strip().splitlines()
    assert lines[0].split(",") == ["segment", "length_m", "ground_people_per_fh", "ground_vehicles_per_fh",
                                   "air_aircraft_per_fh", "air_tfr_per_fh", "total_per_fh", "total_per_flight",
                                   "over_threshold"]
    assert [line.split(",")[0] for line in lines[1:]] == ["0", "1", "2"]
    assert float(lines[2].split(",")[6]) == pytest.approx(float(s.risk_table["total_per_fh"].iloc[1]))


@pytest.mark.parametrize("method", ["obstacles", "pareto"])
def test_replan_in_background_ends_under_the_threshold(block, method):
    d = Dashboard(state=_block_state(block), offline=True)
    s, m, v = d.state, d.map_view, d.risk_view
    v.method.value = method
    assert s.replan_method == method
    v.replan_button.click()
    assert s.wait_replan(TIMEOUT) and not s.replan_busy
    r = s.replan_result
    assert r is not None, s.message
    assert r.converged and (r.table["total_per_fh"].to_numpy() <= BLOCK_THRESHOLD).all(), r.reason
    assert s.message_level == "info" and "replanned the path" in s.message
    # Drawn beside the original, totals side by side, downloadable.
    feature, = m.replanned_layer.data["features"]
    assert len(feature["geometry"]["coordinates"]) == len(r.plan.points) > 4
    assert m.replanned_layer.style["className"] == "skyrisk-replanned-route"
    assert "skyrisk-totals-replanned" in v.totals.value and not v.adopt_button.disabled
    assert "skyrisk-replanned.geojson" in d.controls_view.download_replanned.value
    # Using it makes it the path, whose new assessment is all under the threshold.
    v.adopt_button.click()
    assert s.wait_risk(TIMEOUT) and len(s.path) == len(r.plan.points)
    assert not s.risk_table["over_threshold"].any() and s.replan_result is None
    assert m.replanned_layer.data["features"] == []
    # Already under the threshold: nothing to replan, said so.
    assert s.replan() is None and "nothing to replan" in s.message


def test_replan_errors_and_stale_results_are_messages(block):
    s = _block_state(block)
    # A changed input during the replanning drops its result.
    thread = s.replan()
    assert thread is not None
    s.threshold = 4e-8
    thread.join(TIMEOUT)
    assert s.replan_result is None and not s.replan_busy
    # A threshold nothing can meet (every segment over it, also beside the block): it says why not.
    s.threshold = 1e-12
    s.replan_method = "pareto"  # one pass (the obstacle method tries 10 iterations first)
    thread = s.replan()
    assert thread is not None
    thread.join(TIMEOUT)
    r = s.replan_result
    assert r is None or not r.converged
    assert "Traceback" not in s.message and "\n" not in s.message
    if r is None:
        assert s.message_level == "error" and s.message.startswith("could not replan")
    else:  # a finding, in plain words, not an error; the replanner's own account sits under "details"
        assert s.message_level == "info" and s.message.startswith("replanned the path (pareto) in ")
        assert "no route keeps every segment under the threshold" in s.message
        view = Dashboard(state=s).risk_view
        assert html.escape(r.reason) in view.summary.value and "cannot be met everywhere" in view.summary.value


def test_scenario_layers_on_the_map():
    from skyrisk.dashboard.map_view import scenario_layers

    d = Dashboard.demo()
    names = [layer.name for layer in d.map_view.scenario_layers]
    assert names[:2] == ["functional zones", "roads"] and any(n.startswith("airport zones") for n in names)
    assert "flight restrictions" in names
    from shapely.geometry import shape

    for layer in d.map_view.scenario_layers:
        assert layer in d.map_view.map.layers and layer.data["features"]
        for feature in layer.data["features"]:
            lon0, lat0, lon1, lat1 = shape(feature["geometry"]).bounds
            assert 15 < lon0 <= lon1 < 18 and 58 < lat0 <= lat1 < 59.5  # lon/lat around the fictional city
    assert scenario_layers(get_scenario("paper-instance")) == []


# --- cosmetics found by the browser-test review -------------------------------------------------


def test_counts_agree_in_number(block):
    from skyrisk.dashboard import _format as fmt

    assert fmt.count(1, "segment") == "1 segment" and fmt.count(2, "segment") == "2 segments"
    assert fmt.count(0, "route") == "0 routes" and fmt.count(1_234, "route") == "1,234 routes"
    assert fmt.count(1, "vertex", "vertices") == "1 vertex" and fmt.count(3, "vertex", "vertices") == "3 vertices"
    d = Dashboard(state=_block_state(block), offline=True)
    s, c, m = d.state, d.controls_view, d.map_view
    assert "(3 segments) as CSV" in c.download_risk_csv.value and m.count_label.value == "4 vertices"
    s.path = s.path[:2]
    assert s.wait_risk(TIMEOUT) and len(s.risk_table) == 1
    assert "(1 segment) as CSV" in c.download_risk_csv.value and "segments" not in c.download_risk_csv.value
    assert m.count_label.value == "2 vertices"
    s.path = s.path[:1]
    assert m.count_label.value == "1 vertex"


def test_risk_table_overflow_note_agrees_in_number(block):
    from skyrisk.dashboard.risk_view import risk_table_html

    s = _block_state(block)
    assert "first 2 of 3 segments shown" in risk_table_html(s.risk_table, s.threshold, max_rows=2)
    assert "skyrisk-risk-more" not in risk_table_html(s.risk_table, s.threshold, max_rows=3)


@pytest.mark.parametrize("threshold", [1e-7, 5e-8, 1e-4])
def test_risk_legend_rows_do_not_wrap(threshold):
    """The end tick (``1e-5`` for 1e-7) sits at ``left:100%``: without nowrap it breaks after its hyphen."""
    import re

    from skyrisk.dashboard._risk_style import risk_legend_html

    text = risk_legend_html(threshold)
    root = re.match(r'<div class="skyrisk-risk-legend" style="([^"]*)">', text)
    assert root, text[:200]
    style = root.group(1)
    assert "white-space:nowrap" in style  # inherited by every row
    assert "width:max-content" in style and "min-width:230px" in style  # as wide as its widest row
    ticks = re.findall(r'<span style="position:absolute;[^"]*">(1e-?\d+)</span>', text)
    decades = range(math.ceil(math.log10(threshold) - 3 - 1e-9), math.floor(math.log10(threshold) + 2 + 1e-9) + 1)
    assert ticks == [f"1e{e}" for e in decades]  # from 1e-10 to 1e-5 for 1e-7
    assert text.count("transform:translateX(-50%);white-space:nowrap") == len(ticks)


def _d3_ticks(lo: float, hi: float, count: int = 10) -> list[float]:
    """The ticks of d3's ``linear.ticks(count)`` (d3-array ``tickIncrement``), which bqplot's axes show."""
    raw = (hi - lo) / count
    power = 10.0 ** math.floor(math.log10(raw))
    error = raw / power
    step = power * (10 if error >= math.sqrt(50) else 5 if error >= math.sqrt(10) else 2 if error >= math.sqrt(2)
                    else 1)
    return [k * step for k in range(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1)]


def _tick_labels(scale, axis, values) -> list[str]:
    lo = scale.min if scale.min is not None else float(np.min(values))
    hi = scale.max if scale.max is not None else float(np.max(values))
    assert lo < hi
    return [format(t, axis.tick_format) for t in _d3_ticks(lo, hi)]


def test_pareto_axes_of_a_single_point_are_padded_with_distinct_ticks(small_city):
    d = Dashboard(small_city)
    s, p = d.state, d.pareto_view
    assert s.frontier is None and len(p.routes.x) == 0 and len(p.path_point.x) == 1  # the drawn path's cross
    for scale, axis, value in ((p.x_scale, p.x_axis, p.path_point.x[0]), (p.y_scale, p.y_axis, p.path_point.y[0])):
        assert scale.min is not None and scale.max is not None and 0 <= scale.min < value < scale.max
        labels = _tick_labels(scale, axis, [value])
        assert len(labels) >= 3 and len(set(labels)) == len(labels), labels
    assert p.x_axis.tick_format == ",.2f"  # ~0.9 km ± 0.1 km: ticks 0.05 km apart
    # A frontier spreads the points: bqplot fits the scales again, the ticks still read differently.
    computed(s)
    assert p.x_scale.min is None and p.x_scale.max is None and p.y_scale.min is None
    for scale, axis, values in ((p.x_scale, p.x_axis, np.append(p.routes.x, p.path_point.x)),
                                (p.y_scale, p.y_axis, np.append(p.routes.y, p.path_point.y))):
        labels = _tick_labels(scale, axis, values)
        assert len(set(labels)) == len(labels), labels
    # No path: no cross, the default formats.
    s.path = []
    assert len(p.path_point.x) == 0 and p.x_scale.min is None and p.y_axis.tick_format == ",.0f"


def test_an_assignment_during_another_threads_hold_is_validated_and_notified_in_order(small_city):
    # A background job holds notifications (as the risk job does when it publishes); the panel
    # assigns meanwhile. traitlets alone would skip the assignment's validation (the hold's
    # cross-validation lock) and fire its notification late from the job's thread; here the
    # assignment waits for the hold, then is validated and notified in its own thread.
    import threading

    s = AppState(small_city)
    seen = []
    s.observe(lambda change: seen.append((change["new"], threading.current_thread().name)), "threshold")
    entered, release = threading.Event(), threading.Event()

    def job():
        with s.hold_trait_notifications():
            entered.set()
            release.wait(10)
            s.risk_note = "published"

    errors = []

    def panel(value):
        try:
            s.threshold = value
        except TraitError as exc:
            errors.append(str(exc))

    worker = threading.Thread(target=job, name="job")
    worker.start()
    assert entered.wait(10)
    bad = threading.Thread(target=panel, args=(-1.0,), name="panel")
    good = threading.Thread(target=panel, args=(1e-6,), name="panel")
    bad.start()
    good.start()
    release.set()
    for t in (worker, bad, good):
        t.join(10)
    assert len(errors) == 1 and "threshold" in errors[0]
    assert seen == [(1e-6, "panel")] and s.threshold == 1e-6
