"""``skyrisk plan`` and the plan formats on the command line; ``skyrisk assess --grid`` without a scenario."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skyrisk.cli import main
from skyrisk.flightplan import FlightPlan


def run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_the_format_choices_are_the_formats():
    from skyrisk.flightplan.formats import FORMATS
    from skyrisk.flightplan.formats.cli import _FORMAT_CHOICES

    assert _FORMAT_CHOICES == tuple(FORMATS)


@pytest.fixture
def plan_file(tmp_path):
    from skyrisk.scenarios import get_scenario

    sc = get_scenario("synthetic-city")
    x0, y0, x1, y1 = sc.grid.bounds
    xy = np.array([[x0 + 400, y0 + 400], [x0 + 1800, y0 + 900], [x1 - 400, y1 - 400]])
    plan = FlightPlan.from_vertices(xy, sc.grid.crs, 55.0, [9.0, 12.0], name="demo")
    path = tmp_path / "demo.geojson"
    plan.write(path)
    return path, plan, sc


def test_plan_show_and_convert_geojson(plan_file, tmp_path, capsys):
    path, plan, _ = plan_file
    status, out, err = run(capsys, "plan", "show", path, "--json")
    assert status == 0, err
    got = json.loads(out)
    assert got["format"] == "geojson" and len(got["points"]) == 3 and got["speeds_m_s"] == [9.0, 12.0]
    assert got["height_reference"] == "above_ground" and got["warnings"] == []
    status, out, err = run(capsys, "plan", "convert", path, tmp_path / "copy.geojson")
    assert status == 0, err
    assert FlightPlan.read(tmp_path / "copy.geojson") == plan
    status, out, _ = run(capsys, "plan", "show", path)
    assert status == 0 and "3 points" in out and "55.00" in out


def test_plan_errors_are_one_line(tmp_path, capsys):
    status, _, err = run(capsys, "plan", "show", tmp_path / "missing.plan")
    assert status == 2 and "no such file" in err and err.count("\n") == 1
    bad = tmp_path / "mission.xyz"
    bad.write_text("?")
    status, _, err = run(capsys, "plan", "show", bad)
    assert status == 2 and "cannot tell the format" in err and "--from" in err


def test_assess_with_a_grid_file_and_no_scenario(plan_file, tmp_path, capsys):
    from skyrisk.assessment import Layers, assess

    path, plan, sc = plan_file
    import rasterio
    from rasterio.transform import from_origin

    g = sc.grid
    grid_path = tmp_path / "grid.tif"
    with rasterio.open(grid_path, "w", driver="GTiff", width=g.shape[1], height=g.shape[0], count=1,
                       dtype="float64", crs=f"EPSG:{g.crs}", transform=from_origin(g.x0, g.y0, g.cell_size,
                                                                                     g.cell_size)) as dst:
        dst.write(g.people, 1)
    status, out, err = run(capsys, "assess", "--plan", path, "--grid", grid_path, "--json")
    assert status == 0, err
    got = json.loads(out)
    table = assess(plan, "delivery_drone", Layers(grid=sc.grid))
    assert [s["ground_people_per_flight"] for s in got["segments"]] == pytest.approx(
        list(table["ground_people_per_flight"]), rel=1e-9)
    assert got["vehicle_source"] == "default"
    status, _, err = run(capsys, "assess", "--plan", path)
    assert status == 2 and "--scenario NAME" in err and "--grid FILE" in err
    status, _, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--zones", grid_path)
    assert status == 2 and "--zones applies with --grid" in err


@pytest.mark.slow  # a whole skyrisk pareto on the city: ~5 s
def test_pareto_ends_in_lonlat_and_a_route_written_as_a_plan(tmp_path, capsys):
    from skyrisk.crs import transformer
    from skyrisk.scenarios import get_scenario

    sc = get_scenario("synthetic-city")
    to_lonlat = transformer(f"EPSG:{sc.grid.crs}", "OGC:CRS84")
    (slon, slat), (glon, glat) = (to_lonlat.transform(*sc.start), to_lonlat.transform(*sc.goal))
    status, out, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--json")
    assert status == 0, err
    metres = json.loads(out)
    status, out, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--start-lonlat", slon, slat,
                           "--goal-lonlat", glon, glat, "--json", "--plan-out", tmp_path / "route.geojson")
    assert status == 0, err
    lonlat = json.loads(out)
    assert [r["length_m"] for r in lonlat["routes"]] == pytest.approx([r["length_m"] for r in metres["routes"]])
    written = FlightPlan.read(tmp_path / "route.geojson")
    least = min(lonlat["routes"], key=lambda r: r["people"])
    assert written.n_segments + 1 == len(least["vertices"]) and written.vehicle == sc.vehicle
    status, _, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--start", *sc.start, "--start-lonlat",
                         slon, slat)
    assert status == 2 and "not both" in err
    status, _, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--plan-out", tmp_path / "x.geojson",
                         "--route", 100000)
    assert status == 2 and "--route must be 0 to" in err


@pytest.mark.slow  # a whole skyrisk pareto on the city: ~5 s
def test_pareto_route_written_as_a_mission_takes_off_and_lands(tmp_path, capsys):
    from skyrisk.flightplan.formats import read_plan

    for name in ("route.plan", "route.waypoints", "route.kml"):
        status, _, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--plan-out", tmp_path / name)
        assert status == 0, err
        plan = read_plan(tmp_path / name).plan
        heights = [p.alt for p in plan.points]
        if name.endswith(".kml"):
            assert min(heights) > 0  # a line at the route's height, as Google Earth shows it
        else:
            assert heights[0] == pytest.approx(0.0) and heights[-1] == pytest.approx(0.0) and max(heights) > 0


def test_convert_between_operators_formats(tmp_path, capsys, shared_data):
    src = shared_data / "formats" / "qgc_simple_square.plan"
    for out in ("copy.waypoints", "copy.kml", "copy.geojson"):
        status, _, err = run(capsys, "plan", "convert", src, tmp_path / out)
        assert status == 0, err
    status, out, err = run(capsys, "plan", "show", tmp_path / "copy.waypoints", "--json")
    again = json.loads(out)
    status, out, err = run(capsys, "plan", "show", src, "--json")
    first = json.loads(out)
    # the square ends in the air: written as a mission it gains a landing (a descent to the ground)
    assert len(again["points"]) == len(first["points"]) + 1
    last, landing = first["points"][-1], again["points"][-1]
    assert (landing["lon"], landing["lat"], landing["height_m"]) == pytest.approx((last["lon"], last["lat"], 0.0))
    for a, b in zip(again["points"], first["points"]):
        assert (a["lon"], a["lat"]) == pytest.approx((b["lon"], b["lat"]), abs=1e-7)
        assert a["height_m"] == pytest.approx(b["height_m"], abs=0.01)


def test_a_qgc_mission_assesses_as_the_same_plan_written_by_hand(tmp_path, capsys):
    """Issue 23: a QGroundControl mission, converted by `skyrisk plan convert` and assessed with
    --geozones, gives the same per-segment numbers as the plan written by hand in skyrisk's GeoJSON
    (home on the ground, TAKEOFF straight up, the waypoints, LAND straight down; heights relative
    to home over flat ground; hoverSpeed for a multirotor)."""
    from skyrisk.crs import transformer
    from skyrisk.scenarios import get_scenario

    sc = get_scenario("synthetic-city")
    to_lonlat = transformer(f"EPSG:{sc.grid.crs}", "OGC:CRS84")
    x0, y0, x1, y1 = sc.grid.bounds
    pts = [to_lonlat.transform(x, y) for x, y in ((x0 + 800, y0 + 900), (x0 + 1600, y0 + 1500),
                                                   (x0 + 2300, y0 + 1200))]
    (hlon, hlat), (alon, alat), (blon, blat) = pts

    def item(seq, command, lat, lon, alt):
        return {"type": "SimpleItem", "autoContinue": True, "command": command, "doJumpId": seq, "frame": 3,
                "params": [0, 0, 0, None, lat, lon, alt], "AltitudeMode": 1, "Altitude": alt}

    mission = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
               "geoFence": {"circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [], "version": 2},
               "mission": {"version": 2, "firmwareType": 3, "vehicleType": 2, "cruiseSpeed": 15, "hoverSpeed": 6,
                           "plannedHomePosition": [hlat, hlon, 30.0],
                           "items": [item(1, 22, hlat, hlon, 50.0), item(2, 16, alat, alon, 50.0),
                                     item(3, 16, blat, blon, 50.0), item(4, 21, blat, blon, 0.0)]}}
    qgc = tmp_path / "mission.plan"
    qgc.write_text(json.dumps(mission))
    status, _, err = run(capsys, "plan", "convert", qgc, tmp_path / "converted.geojson")
    assert status == 0, err
    from skyrisk.flightplan import Waypoint

    by_hand = FlightPlan.from_points([Waypoint(hlon, hlat, 0.0), Waypoint(hlon, hlat, 50.0),
                                      Waypoint(alon, alat, 50.0), Waypoint(blon, blat, 50.0),
                                      Waypoint(blon, blat, 0.0)], [6.0] * 4)
    by_hand.write(tmp_path / "by_hand.geojson")
    zones = tmp_path / "zones.json"
    mid = to_lonlat.transform(x0 + 1600, y0 + 1500)
    zones.write_text(json.dumps({"title": "t", "description": "", "features": [{
        "identifier": "Z1", "country": "SWE", "name": "z", "type": "COMMON", "restriction": "REQ_AUTHORISATION",
        "restrictionConditions": [], "region": 0, "reason": ["OTHER"], "otherReasonInfo": "",
        "regulationExemption": "NO", "uSpaceClass": "", "message": "", "zoneAuthority": [{"name": "t"}],
        "applicability": [{"permanent": "YES"}],
        "geometry": [{"uomDimensions": "M", "lowerLimit": 0, "lowerVerticalReference": "AGL", "upperLimit": 100,
                      "upperVerticalReference": "AGL",
                      "horizontalProjection": {"type": "Circle", "center": list(mid), "radius": 200}}],
        "extendedProperties": {}}]}))
    results = []
    for plan in (qgc, tmp_path / "converted.geojson", tmp_path / "by_hand.geojson"):
        status, out, err = run(capsys, "assess", "--plan", plan, "--scenario", "synthetic-city", "--geozones", zones,
                               "--json")
        assert status == 0, err
        results.append(json.loads(out))
    keys = ("length_m", "duration_s", "altitude_m", "ground_people_per_flight", "ground_vehicles_per_flight",
            "air_aircraft_per_flight", "total_per_flight", "geozones")
    for got in results[:2]:
        assert len(got["segments"]) == len(results[2]["segments"]) == 4
        for a, b in zip(got["segments"], results[2]["segments"]):
            for k in keys:
                assert a[k] == (pytest.approx(b[k], rel=1e-9, abs=1e-15) if k != "geozones" else b[k]), k
    assert results[2]["totals"]["geozones"]["zones"][0]["segments"] == [1, 2]


def test_review_fixes_for_missions_and_plan_out(tmp_path, capsys, shared_data):
    """--altitude is refused (not ignored) for MAVLink missions; plan convert gives a line taking off
    and landing when written as a mission; pareto refuses a --plan-out it cannot write before searching."""
    from skyrisk.flightplan.formats import read_plan

    mission = shared_data / "formats" / "ardupilot_do_change_speed.waypoints"
    status, _, err = run(capsys, "plan", "show", mission, "--altitude", "99")
    assert status == 2 and "--altitude" in err and "does not apply to a WPL mission" in err
    line = FlightPlan.from_points([__import__("skyrisk.flightplan", fromlist=["Waypoint"]).Waypoint(16.1, 58.6, 60.0),
                                   __import__("skyrisk.flightplan", fromlist=["Waypoint"]).Waypoint(16.11, 58.6, 60.0)],
                                  [10.0])
    line.write(tmp_path / "line.geojson")
    status, _, err = run(capsys, "plan", "convert", tmp_path / "line.geojson", tmp_path / "line.plan")
    assert status == 0, err
    heights = [p.alt for p in read_plan(tmp_path / "line.plan").plan.points]
    assert heights[0] == 0.0 and heights[-1] == 0.0 and max(heights) == pytest.approx(60.0)
    status, _, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--plan-out", tmp_path / "r.gpx")
    assert status == 2 and "GPX stores heights above sea level" in err
    status, _, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--route", 2)
    assert status == 2 and "--route applies with --plan-out" in err
