"""The ``skyrisk`` command: JSON keys, readable tables, and bad input without tracebacks."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin

from skyrisk.cli import main
from skyrisk.exposure import path_exposure
from skyrisk.population import PopulationGrid

X0, Y0, D = 565_000.0, 6_496_000.0, 13.0


@pytest.fixture(scope="module")
def grid_file(tmp_path_factory):
    """A 40×40 GeoTIFF of counts in SWEREF99 TM with a dense block in the middle."""
    people = np.full((40, 40), 0.5)
    people[12:28, 15:25] = 20.0
    path = tmp_path_factory.mktemp("grid") / "people.tif"
    with rasterio.open(path, "w", driver="GTiff", width=40, height=40, count=1, dtype="float64",
                       crs="EPSG:3006", transform=from_origin(X0, Y0, D, D), nodata=-1.0) as dst:
        dst.write(people, 1)
    return path, PopulationGrid(people, X0, Y0, D, 3006)


def write_path(tmp_path, coords, crs=None, name="path.geojson"):
    obj = {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": coords}}
    if crs:
        obj["crs"] = {"type": "name", "properties": {"name": crs}}
    p = tmp_path / name
    p.write_text(json.dumps(obj))
    return p


def run(capsys, *argv):
    status = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return status, out, err


def test_exposure_json_matches_the_library(grid_file, tmp_path, capsys):
    path, grid = grid_file
    coords = [[X0 + 60, Y0 - 100], [X0 + 440, Y0 - 260], [X0 + 400, Y0 - 460]]
    p = write_path(tmp_path, coords, crs="urn:ogc:def:crs:EPSG::3006")
    status, out, err = run(capsys, "exposure", "--grid", path, "--path", p, "--r", 40, "--json")
    assert status == 0, err
    got = json.loads(out)
    want = path_exposure(grid, coords, 40.0)
    for key in ("length_m", "people_additive", "people_buffer", "people_union", "efr_per_flight_hour"):
        assert got[key] == pytest.approx(getattr(want, key), rel=1e-12)
    assert got["outside_fraction"] == 0.0
    assert got["people_buffer"] >= got["people_union"]


def test_exposure_reads_lon_lat_when_no_crs(grid_file, tmp_path, capsys):
    import pyproj

    path, grid = grid_file
    coords = np.array([[X0 + 30, Y0 - 100], [X0 + 500, Y0 - 260]])
    lon, lat = pyproj.Transformer.from_crs(3006, 4326, always_xy=True).transform(coords[:, 0], coords[:, 1])
    p = write_path(tmp_path, [[a, b, 50.0] for a, b in zip(lon, lat)])
    status, out, _ = run(capsys, "exposure", "--grid", path, "--path", p, "--r", 40, "--json")
    assert status == 0
    want = path_exposure(grid, coords, 40.0)
    assert json.loads(out)["people_union"] == pytest.approx(want.people_union, rel=1e-7)


def test_exposure_table_and_outside_warning(grid_file, tmp_path, capsys):
    path, _ = grid_file
    p = write_path(tmp_path, [[X0 - 200, Y0 - 100], [X0 + 200, Y0 - 100]], crs="EPSG:3006")
    status, out, _ = run(capsys, "exposure", "--grid", path, "--path", p, "--r", 40)
    assert status == 0
    assert "people (union)" in out and "EFR" in out
    assert "outside the grid" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--r", "0"], "r must be a finite number > 0"),
        (["--r", "nan"], "r must be a finite number"),
        (["--r", "10", "--column", "nope"], "column"),
    ],
)
def test_exposure_bad_arguments(grid_file, tmp_path, capsys, argv, message):
    path, _ = grid_file
    p = write_path(tmp_path, [[X0 + 30, Y0 - 100], [X0 + 300, Y0 - 100]], crs="EPSG:3006")
    status, out, err = run(capsys, "exposure", "--grid", path, "--path", p, *argv)
    assert status == 2 and out == ""
    assert message in err and "Traceback" not in err


def test_exposure_bad_files(grid_file, tmp_path, capsys):
    path, _ = grid_file
    good = write_path(tmp_path, [[X0 + 30, Y0 - 100], [X0 + 300, Y0 - 100]], crs="EPSG:3006")
    one = write_path(tmp_path, [[X0 + 30, Y0 - 100]], crs="EPSG:3006", name="one.geojson")
    garbage = tmp_path / "garbage.geojson"
    garbage.write_text("{not json")
    for argv, message in [
        (["--grid", tmp_path / "missing.tif", "--path", good], "does not exist"),
        (["--grid", path, "--path", tmp_path / "missing.geojson"], "does not exist"),
        (["--grid", path, "--path", garbage], "not valid GeoJSON"),
        (["--grid", path, "--path", one], "at least 2 vertices"),
    ]:
        status, out, err = run(capsys, "exposure", *argv, "--r", 10)
        assert status == 2, argv
        assert message in err, (argv, err)


def test_pareto_json(grid_file, capsys, tmp_path):
    path, grid = grid_file
    start, goal = (X0 + 20, Y0 - 260), (X0 + 500, Y0 - 260)
    out_geojson = tmp_path / "routes.geojson"
    status, out, err = run(capsys, "pareto", "--grid", path, "--start", *start, "--goal", *goal, "--r", 30,
                           "--sigma", 3 * D, "--method", "exact", "--json", "--geojson", out_geojson, "--smooth")
    assert status == 0, err
    got = json.loads(out)
    assert got["method"] == "exact" and got["seconds"] > 0 and got["weight"] == "buffer"
    routes = got["routes"]
    assert len(routes) >= 2
    lengths = [r["length_m"] for r in routes]
    assert lengths == sorted(lengths)
    assert routes[0]["family"] == "direct"
    assert [r["people"] for r in routes] == sorted((r["people"] for r in routes), reverse=True)
    for r in routes:
        assert set(r) >= {"length_m", "people", "people_union", "efr_per_flight_hour", "family", "vertices"}
        v = np.array(r["vertices"])
        assert isinstance(r["family"], str) and r["family"]
        assert r["smoothed"]["length_m"] <= r["length_m"] * (1 + 1e-12)
        assert r["smoothed"]["people"] <= r["people"] * (1 + 1e-9)
        e = path_exposure(grid, v, 30.0)
        assert r["people_union"] == pytest.approx(e.people_union, rel=1e-9)
        assert r["people"] == pytest.approx(e.people_buffer, rel=1e-9)  # the buffer bound, ≥ the union
        assert r["people"] >= r["people_union"] * (1 - 1e-9)
    features = json.loads(out_geojson.read_text())["features"]
    assert len(features) == len(routes)
    lon, lat = np.array(features[0]["geometry"]["coordinates"]).T
    assert (15 < lon).all() and (lon < 18).all() and (58 < lat).all() and (lat < 59).all()


def test_pareto_weight_rectangle_reproduces_the_paper(grid_file, capsys):
    path, grid = grid_file
    start, goal = (X0 + 20, Y0 - 260), (X0 + 500, Y0 - 260)
    argv = ["pareto", "--grid", path, "--start", *start, "--goal", *goal, "--r", 30, "--sigma", 3 * D, "--json"]
    status, out, err = run(capsys, *argv, "--weight", "rectangle")
    assert status == 0, err
    got = json.loads(out)
    assert got["weight"] == "rectangle"
    for r in got["routes"]:
        assert r["people"] == pytest.approx(path_exposure(grid, np.array(r["vertices"]), 30.0).people_additive, rel=1e-9)
    status, out, err = run(capsys, *argv[:-1], "--weight", "rectangle")
    assert status == 0 and "people: the paper's no-cap rectangles" in out, err
    with pytest.raises(SystemExit) as exit_:
        main(list(map(str, argv)) + ["--weight", "box"])
    assert exit_.value.code == 2
    assert "--weight: invalid choice: 'box' (choose from 'buffer', 'rectangle')" in capsys.readouterr().err


def test_pareto_cover_carries_its_certificate(grid_file, capsys):
    path, grid = grid_file
    start, goal = (X0 + 20, Y0 - 260), (X0 + 500, Y0 - 260)
    argv = ["pareto", "--grid", path, "--start", *start, "--goal", *goal, "--r", 30, "--sigma", 3 * D, "--json"]
    status, out, err = run(capsys, *argv, "--method", "exact")
    exact = json.loads(out)["routes"]
    status, out, err = run(capsys, *argv, "--method", "cover", "--relative-tolerance", 0.01)
    assert status == 0, err
    got = json.loads(out)
    assert got["method"] == "cover"
    cert = got["certificate"]
    assert cert["certified"] is True and cert["relative_tolerance"] == 0.01 and cert["length_tolerance"] == 0.001
    assert cert["edges"] <= cert["hull_certified_edges"] + cert["searched_edges"]
    routes = got["routes"]
    assert all({"gap_people", "gap_relative", "certified_by"} <= set(r) for r in routes)
    assert max(r["gap_relative"] for r in routes) == pytest.approx(cert["max_gap_relative"])
    for e in exact:  # every exact route is covered within the tolerances
        assert any(r["length_m"] <= 1.001 * e["length_m"] * (1 + 1e-9) and r["people"] <= 1.01 * e["people"] * (1 + 1e-9)
                   for r in routes)
    status, out, err = run(capsys, *argv)  # the hull reports what it proves on its own
    assert "certificate" in json.loads(out) and "gap_people" in json.loads(out)["routes"][0]
    status, out, err = run(capsys, *argv[:-1], "--method", "cover")
    assert status == 0 and "certificate at ε = 0.50%, ε_l = 0.10%" in out, err
    status, out, err = run(capsys, *argv, "--method", "cover", "--split")
    assert status == 2 and "apply to --method exact" in err


def test_pareto_length_range_and_tolerances(grid_file, capsys):
    path, _ = grid_file
    common = ["pareto", "--grid", path, "--start", X0 + 20, Y0 - 260, "--goal", X0 + 500, Y0 - 260,
              "--r", 30, "--sigma", 3 * D, "--method", "exact", "--json"]
    status, out, err = run(capsys, *common)
    assert status == 0, err
    lengths = [r["length_m"] for r in json.loads(out)["routes"]]
    lo, hi = lengths[1], lengths[-2]
    status, out, err = run(capsys, *common, "--length-range", lo, hi)
    assert status == 0, err
    assert [r["length_m"] for r in json.loads(out)["routes"]] == pytest.approx(lengths[1:-1], rel=1e-12)
    status, out, err = run(capsys, *common, "--relative-tolerance", 0.5, "--length-tolerance", 0.5)
    assert status == 0, err
    got = json.loads(out)
    assert got["method"] == "tolerance" and 1 <= len(got["routes"]) < len(lengths)
    status, out, err = run(capsys, *common, "--split")
    assert status == 0, err
    assert [r["length_m"] for r in json.loads(out)["routes"]] == pytest.approx(lengths, rel=1e-9)
    status, out, err = run(capsys, *common, "--length-range", hi, lo)
    assert status == 2 and "length_range" in err and "Traceback" not in err


def test_pareto_order(grid_file, capsys):
    # --order: the same exact frontier by people first (the default), by length first and by
    # both; a cover by either single order; refused where it means nothing, in one line.
    path, _ = grid_file
    common = ["pareto", "--grid", path, "--start", X0 + 20, Y0 - 260, "--goal", X0 + 500, Y0 - 260,
              "--r", 30, "--sigma", 3 * D, "--json"]
    points = {}
    for order in (None, "people", "length", "both"):
        status, out, err = run(capsys, *common, "--method", "exact", *(["--order", order] if order else []))
        assert status == 0, err
        assert json.loads(out)["order"] == (order or "people")  # as the search reports it
        points[order] = [v for r in json.loads(out)["routes"] for v in (r["length_m"], r["people"])]
    assert len(points[None]) > 3
    for order in ("people", "length", "both"):
        assert points[order] == pytest.approx(points[None], rel=1e-9), order
    for order in ("people", "length"):
        status, out, err = run(capsys, *common, "--method", "cover", "--order", order)
        assert status == 0 and json.loads(out)["certificate"]["certified"] is True, err
        assert json.loads(out)["order"] == order
    status, out, err = run(capsys, *common, "--method", "cover", "--order", "both")
    assert status == 2 and "order must be 'people' or 'length', got 'both'" in err and "Traceback" not in err
    status, out, err = run(capsys, *common, "--order", "length")
    assert status == 2 and "--order applies to --method exact or cover" in err and "Traceback" not in err


def test_pareto_hull_table(grid_file, capsys):
    path, _ = grid_file
    status, out, _ = run(capsys, "pareto", "--grid", path, "--start", X0 + 20, Y0 - 260, "--goal", X0 + 500, Y0 - 260,
                         "--r", 30, "--sigma", 3 * D)
    assert status == 0
    assert out.startswith("hull frontier:") and "length m" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--start", X0 - 50, Y0 - 100, "--goal", X0 + 300, Y0 - 100, "--r", 30, "--sigma", 39], "outside the grid"),
        (["--start", X0 + 45, Y0 - 100, "--goal", X0 + 47, Y0 - 101, "--r", 30, "--sigma", 39], "same vertex"),
        (["--start", X0 + 50, Y0 - 100, "--goal", X0 + 300, Y0 - 100, "--r", 30, "--sigma", 5], "sigma must be at least"),
        (["--start", X0 + 50, Y0 - 100, "--goal", X0 + 300, Y0 - 100, "--r", -1, "--sigma", 39], "r must be"),
        (["--start", X0 + 50, Y0 - 100, "--goal", X0 + 300, Y0 - 100, "--r", 30, "--sigma", 39, "--tolerance", 1], "tolerance"),
    ],
)
def test_pareto_bad_input(grid_file, capsys, argv, message):
    path, _ = grid_file
    status, out, err = run(capsys, "pareto", "--grid", path, *argv)
    assert status == 2 and message in err and "Traceback" not in err


def test_console_script_exits_2_without_traceback(tmp_path):
    exe = shutil.which("skyrisk", path=str(__import__("pathlib").Path(sys.executable).parent))
    assert exe, "the skyrisk console script is installed beside the interpreter"
    proc = subprocess.run([exe, "exposure", "--grid", str(tmp_path / "x.tif"), "--path", "p.geojson", "--r", "1"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "does not exist" in proc.stderr and "Traceback" not in proc.stderr
    proc = subprocess.run([exe, "exposure", "--grid", "x"], capture_output=True, text=True)
    assert proc.returncode == 2 and "required" in proc.stderr


@pytest.mark.slow  # a whole skyrisk process through its lower hull (521 solves) first: ~25 s each
@pytest.mark.parametrize("extra", [(), ("--split",)])
def test_ctrl_c_stops_a_search_with_one_line_and_130(extra):
    # A long exact search on the default scenario, interrupted once its search has begun:
    # one line, no traceback (numba's SystemError chain included), status 130. The timeout only
    # guards against a hang; how fast it stops is measured, not asserted.
    import signal

    exe = shutil.which("skyrisk", path=str(__import__("pathlib").Path(sys.executable).parent))
    proc = subprocess.Popen([exe, "-v", "pareto", "--scenario", "synthetic-city", "--method", "exact", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if "labels" in line or "hull edge" in line:
            break
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    lines += err.splitlines(keepends=True)
    assert proc.returncode == 130, "".join(lines)
    assert lines[-1].strip() == "skyrisk pareto: interrupted"
    assert "Traceback" not in "".join(lines) and "SystemError" not in "".join(lines)


def test_interrupt_seen_through_a_compiled_kernel():
    from skyrisk.cli import _interrupted

    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("<numba function> returned a result with an exception set")
    except SystemError as exc:
        assert _interrupted(exc)
    assert not _interrupted(SystemError("other"))
    assert not _interrupted(ValueError("x"))


def test_descent_json_keys_and_values(capsys):
    from skyrisk.models import descent, fatality_probability

    status, out, err = run(capsys, "descent", "--vehicle", "delivery_drone", "--altitude", 50, "--wind-speed", 5,
                           "--shelter", 0.5, "--json")
    assert status == 0, err
    got = json.loads(out)
    assert set(got) == {"fall_time_s", "impact_speed_vertical_m_s", "impact_speed_m_s", "impact_energy_j",
                        "threat_distance_m", "wind_drift_m", "fatality_probability"}
    want = descent("delivery_drone", 50.0, 5.0).as_dict()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-12)
    assert got["fatality_probability"] == pytest.approx(fatality_probability(want["impact_energy_j"], 0.5))


def test_descent_custom_rotorcraft_equals_the_catalogue_drone(capsys):
    _, a, _ = run(capsys, "descent", "--vehicle", "delivery_drone", "--altitude", 50, "--json")
    _, b, _ = run(capsys, "descent", "--mass", 1.4, "--area", 0.02, "--drag-coefficient", 0.45, "--speed", 6.5,
                  "--altitude", 50, "--json")
    assert json.loads(a) == pytest.approx(json.loads(b), rel=1e-12)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--vehicle", "nope", "--altitude", 50], "vehicle must be one of"),
        (["--vehicle", "delivery_drone", "--altitude", -5], "altitude"),
        (["--mass", -1, "--area", 0.02, "--drag-coefficient", 0.45, "--speed", 6.5, "--altitude", 50], "mass"),
        (["--mass", 1, "--area", 0, "--drag-coefficient", 0.45, "--speed", 6.5, "--altitude", 50], "area"),
        (["--mass", 1, "--altitude", 50], "--area, --drag-coefficient, --speed must be given"),
        (["--vehicle", "delivery_drone", "--mass", 1, "--altitude", 50], "not both"),
    ],
)
def test_descent_bad_input(capsys, argv, message):
    status, out, err = run(capsys, "descent", *argv)
    assert status == 2 and message in err and "Traceback" not in err


def test_vehicles_lists_the_catalogue(capsys):
    status, out, _ = run(capsys, "vehicles", "--json")
    names = {v["name"]: v for v in json.loads(out)["vehicles"]}
    assert names["delivery_drone"]["mass_kg"] == 1.4 and names["delivery_drone"]["crash_rate_per_flight_hour"] == 1e-3
    status, out, _ = run(capsys, "vehicles")
    assert status == 0 and "air_taxi" in out


@pytest.fixture(scope="module")
def city_plan(tmp_path_factory):
    import pyproj

    from skyrisk.scenarios import default_scenario

    sc = default_scenario()
    tr = pyproj.Transformer.from_crs(sc.grid.crs, 4326, always_xy=True)
    xy = [sc.start, ((sc.start[0] + sc.goal[0]) / 2, (sc.start[1] + sc.goal[1]) / 2 + 300), sc.goal]
    coords = [list(tr.transform(x, y)) + [50.0] for x, y in xy]
    path = tmp_path_factory.mktemp("plan") / "plan.geojson"
    path.write_text(json.dumps({"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": coords}}))
    return path, sc


def test_assess_json(city_plan, capsys):
    from skyrisk.assessment import assess, assessment_totals
    from skyrisk.flightplan import FlightPlan
    from skyrisk.models import get_vehicle

    path, sc = city_plan
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--vehicle", "delivery_drone",
                           "--wind-speed", 5, "--wind-from", 270, "--threshold", 4e-7, "--json")
    assert status == 0, err
    got = json.loads(out)
    assert set(got) == {"segments", "totals", "threshold", "zones_preset", "critical_area_model", "descent_model",
                        "fatality_model", "air_model", "joints", "vehicle", "vehicle_source"} and got["threshold"] == 4e-7
    assert (got["vehicle"], got["vehicle_source"]) == ("delivery_drone", "--vehicle")
    v = get_vehicle("delivery_drone")
    plan = FlightPlan.read(path, default_altitude=v.altitude, default_speed=v.cruise_speed)
    table = assess(plan, v, sc, wind_speed=5.0, wind_from=270.0, threshold=4e-7)
    assert [s["total_per_fh"] for s in got["segments"]] == pytest.approx(list(table["total_per_fh"]), rel=1e-12)
    # The scenario's zones, roads, airport and TFR are assessed, not only its grid.
    for c in ("ground_vehicles_per_fh", "air_aircraft_per_fh"):
        assert sum(s[c] for s in got["segments"]) > 0, c
    assert [s["ground_people_per_fh"] for s in got["segments"]] == pytest.approx(
        list(table["ground_people_per_fh"]), rel=1e-12)
    assert got["totals"]["total_per_flight"] == pytest.approx(assessment_totals(table)["total_per_flight"], rel=1e-12)
    assert [s["over_threshold"] for s in got["segments"]] == list(table["over_threshold"])
    assert any(s["over_threshold"] for s in got["segments"]) and not all(s["over_threshold"] for s in got["segments"])


def test_assess_table_and_bad_input(city_plan, capsys, tmp_path):
    path, _ = city_plan
    status, out, _ = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city")
    assert status == 0 and "expected fatalities per flight hour" in out
    for argv, message in [
        (["--plan", path, "--scenario", "nope"], "scenario must be one of"),
        (["--plan", path, "--scenario", "synthetic-city", "--vehicle", "nope"], "vehicle must be one of"),
        (["--plan", tmp_path / "missing.geojson", "--scenario", "synthetic-city"], "missing.geojson"),
        (["--plan", path, "--scenario", "synthetic-city", "--threshold", -1], "threshold"),
    ]:
        status, out, err = run(capsys, "assess", *argv)
        assert status == 2 and message in err and "Traceback" not in err, (argv, err)


def test_scenarios_command(capsys):
    status, out, _ = run(capsys, "scenarios", "--json")
    names = [s["name"] for s in json.loads(out)["scenarios"]]
    assert {"synthetic-city", "paper-instance", "norrkoping"} <= set(names)
    status, out, _ = run(capsys, "scenarios")
    assert status == 0 and "synthetic-city" in out


def test_scenario_defaults_fill_pareto_and_exposure(capsys, city_plan):
    from skyrisk.scenarios import default_scenario

    sc = default_scenario()
    status, out, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--r", 300, "--json")
    assert status == 0, err
    routes = json.loads(out)["routes"]
    assert routes[0]["vertices"][0] == pytest.approx(list(sc.grid.cell_centre(*sc.grid.cell_of(*sc.start))), abs=1e-6)
    path, _ = city_plan
    status, out, err = run(capsys, "exposure", "--scenario", "synthetic-city", "--path", path, "--json")
    assert status == 0, err
    assert json.loads(out)["people_union"] > 0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["exposure", "--path", "p.geojson"], "give --grid FILE or --scenario NAME"),
        (["pareto", "--scenario", "synthetic-city", "--grid", "x.tif"], "--grid applies only"),
        (["pareto", "--grid", "x.tif", "--r", 10], "--sigma, --start, --goal must be given"),
        (["pareto", "--scenario", "nope"], "scenario must be one of"),
    ],
)
def test_scenario_and_grid_errors(capsys, argv, message):
    status, _, err = run(capsys, *argv)
    assert status == 2 and message in err, err
