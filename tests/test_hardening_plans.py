"""Issue 22, flight plans and the command's own text: plans with all heights 0, every implied
speed in range, no overflow, the plan's vehicle, bounded plans and paths, the buffer bound at
small r, user text escaped, MemoryError as one line, and remedies that name real options."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pyproj
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from skyrisk.cli import _MAX_EXTENT_DEFAULT_M, _MAX_POINTS_DEFAULT, _MAX_VERTICES_DEFAULT, _OPTION_OF_KEYWORD, main
from skyrisk.flightplan.geojson import DEFAULT_MAX_PATH_VERTICES, KeywordError, read_linestring
from skyrisk.flightplan.plan import (
    DEFAULT_MAX_EXTENT_M,
    DEFAULT_MAX_POINTS,
    MAX_DURATION_S,
    MAX_TIME_S,
    SCHEMA,
    SPEED_RANGE,
    FlightPlan,
    Waypoint,
)
from skyrisk.validate import printable

from .conftest import random_grid, random_path
from .oracles import buffer_cell_areas_shapely

GEOD = pyproj.Geod(ellps="WGS84")
LON, LAT = 16.18, 58.59  # Norrköping


def run(capsys, *argv):
    status = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return status, out, err


def feature(coords, **props) -> dict:
    return {"type": "Feature", "properties": props, "geometry": {"type": "LineString", "coordinates": coords}}


def skyrisk_feature(coords, speeds=10.0, times=None, **props) -> dict:
    return feature(coords, skyrisk=SCHEMA, speeds_m_s=speeds, times_s=times, **props)


def east(metres: float, lon: float = LON, lat: float = LAT) -> list[float]:
    """[lon, lat] of the point ``metres`` east of (lon, lat) on the WGS 84 geodesic."""
    x, y, _ = GEOD.fwd(lon, lat, 90.0, metres)
    return [x, y]


@pytest.fixture(scope="module")
def city():
    """The default scenario and lon/lat of three points across its grid."""
    from skyrisk.scenarios import default_scenario

    sc = default_scenario()
    tr = pyproj.Transformer.from_crs(sc.grid.crs, 4326, always_xy=True)
    xy = [sc.start, ((sc.start[0] + sc.goal[0]) / 2, (sc.start[1] + sc.goal[1]) / 2 + 300), sc.goal]
    return sc, [list(tr.transform(x, y)) for x, y in xy]


def write(tmp_path, name, obj):
    path = tmp_path / name
    path.write_text(json.dumps(obj))
    return path


# --- 1. heights all 0 ----------------------------------------------------------------------


@pytest.mark.parametrize("name", [None, "from QGIS"])
def test_a_plain_line_whose_heights_are_all_zero_is_refused_naming_altitude(name):
    coords = [[LON, LAT, 0.0], east(500.0) + [0.0], east(900.0) + [0]]
    obj = feature(coords) if name is None else feature(coords, name=name)
    with pytest.raises(KeywordError, match=r"every point's altitude is 0 m.*pass altitude=M to fly every point") as info:
        FlightPlan.from_geojson(obj, default_speed=10.0)
    assert info.value.keyword == "altitude"
    plan = FlightPlan.from_geojson(obj, default_speed=10.0, altitude=60.0)
    assert [p.alt for p in plan.points] == [60.0] * 3


def test_a_skyrisk_file_keeps_its_heights_and_altitude_overrides_them(tmp_path):
    ground = FlightPlan.from_points([Waypoint(LON, LAT, 0.0), Waypoint(*east(500.0), 0.0)], 5.0)
    ground.write(tmp_path / "ground.geojson")
    assert FlightPlan.read(tmp_path / "ground.geojson") == ground  # write then read stays exact
    lifted = FlightPlan.read(tmp_path / "ground.geojson", altitude=80.0)
    assert [p.alt for p in lifted.points] == [80.0, 80.0] and lifted.speeds == ground.speeds


def test_a_plan_on_the_ground_in_part_is_read_as_it_is():
    coords = [[LON, LAT, 0.0], east(500.0) + [50.0], east(900.0) + [0.0]]
    plan = FlightPlan.from_geojson(feature(coords), default_speed=10.0)
    assert [p.alt for p in plan.points] == [0.0, 50.0, 0.0]


@pytest.mark.parametrize("bad", [0.0, -1.0, 2500.0, float("nan")])
def test_altitude_outside_its_range_is_refused(bad):
    coords = [[LON, LAT, 0.0], east(500.0) + [0.0]]
    with pytest.raises(ValueError, match=r"altitude"):
        FlightPlan.from_geojson(feature(coords), default_speed=10.0, altitude=bad)


def test_cli_refuses_zero_heights_naming_altitude_and_assesses_with_it(city, tmp_path, capsys):
    sc, ll = city
    zero = write(tmp_path, "z0.geojson", feature([c + [0.0] for c in ll]))
    flat = write(tmp_path, "2d.geojson", feature(ll))
    status, out, err = run(capsys, "assess", "--plan", zero, "--scenario", sc.name)
    assert status == 2 and out == "" and err.count("\n") == 1
    assert "pass --altitude M to fly every point" in err and "altitude=" not in err
    status, out, err = run(capsys, "assess", "--plan", zero, "--scenario", sc.name, "--altitude", 60, "--json")
    assert status == 0, err
    got = json.loads(out)["totals"]
    status, out, err = run(capsys, "assess", "--plan", flat, "--scenario", sc.name, "--altitude", 60, "--json")
    want = json.loads(out)["totals"]
    assert got == want and got["total_per_fh"] > 0


# --- 2. speeds and times -------------------------------------------------------------------


@pytest.mark.parametrize("speed, ok", [(1e-300, False), (0.0099, False), (0.01, True), (200.0, True),
                                       (200.01, False), (1_080_000.0, False)])
def test_cruise_speeds_must_lie_in_the_speed_range(speed, ok):
    pts = [Waypoint(LON, LAT, 50.0), Waypoint(*east(50.0), 50.0)]
    if ok:
        assert FlightPlan.from_points(pts, speed).speeds == (speed,)
    else:
        with pytest.raises(ValueError, match=r"speeds must be 0.01 ≤ x ≤ 200 m/s"):
            FlightPlan.from_points(pts, speed)


def _timed(metres: float, seconds: float, start: float = 0.0) -> FlightPlan:
    return FlightPlan.from_points([Waypoint(LON, LAT, 50.0, start), Waypoint(*east(metres), 50.0, start + seconds)], 10.0)


@settings(max_examples=200, deadline=None)
@given(metres=st.floats(1.0, 50_000.0), log_speed=st.floats(-6.0, 8.0), start=st.sampled_from([0.0, 1.7e9]))
def test_speeds_implied_by_times_must_lie_in_the_same_range(metres, log_speed, start):
    speed = 10.0 ** log_speed
    seconds = metres / speed
    if not (SPEED_RANGE.low * 1.001 < speed < SPEED_RANGE.high / 1.001 or not
            SPEED_RANGE.low / 1.001 <= speed <= SPEED_RANGE.high * 1.001):
        return  # within rounding of a bound
    if seconds > MAX_DURATION_S or seconds < 1e-9 * max(start, 1.0):
        return  # another refusal (too long), or a time step lost in the clock's rounding
    if SPEED_RANGE.low <= speed <= SPEED_RANGE.high:
        plan = _timed(metres, seconds, start)
        seg = plan.segments()[0]
        assert SPEED_RANGE.low <= seg.length3d_m / seg.duration_s <= SPEED_RANGE.high
    else:
        with pytest.raises(ValueError, match=r"times: .* imply .* a speed of .* m/s; every speed a plan implies must be"):
            _timed(metres, seconds, start)


def test_one_million_metres_per_second_from_times_is_refused_as_speeds_m_s_is(tmp_path):
    coords = [[LON, LAT, 50.0], east(1080.0) + [50.0]]
    with pytest.raises(ValueError, match=r"properties.times_s: .* a speed of 1\.08e\+06 m/s"):
        FlightPlan.from_geojson(skyrisk_feature(coords, 10.0, [0.0, 0.001]))
    with pytest.raises(ValueError, match=r"properties.speeds_m_s must be 0.01 ≤ x ≤ 200 m/s, got 1080000.0"):
        FlightPlan.from_geojson(skyrisk_feature(coords, 1_080_000.0, None))


def test_hovers_and_slow_climbs_keep_working():
    here = (LON, LAT)
    plan = FlightPlan.from_points([Waypoint(*here, 0.0, 0.0), Waypoint(*here, 30.0, 30.0), Waypoint(*here, 30.0, 630.0),
                                   Waypoint(*east(600.0), 30.0, 690.0), Waypoint(*east(600.0), 0.0, 990.0)], 10.0)
    durations = [s.duration_s for s in plan.segments()]
    assert durations == [30.0, 600.0, 60.0, 300.0]  # climb 1 m/s, hover, cruise 10 m/s, descent 0.1 m/s
    assert math.isnan(plan.segments()[1].heading_deg) and plan.segments()[1].length3d_m == 0.0


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(times=st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3))
def test_no_time_can_overflow(times):
    """Any finite times: a plan whose arithmetic is finite, or a ValueError; never an OverflowError."""
    pts = [Waypoint(LON, LAT, 50.0), Waypoint(*east(100.0), 50.0), Waypoint(*east(200.0), 50.0)]
    try:
        plan = FlightPlan.from_points([Waypoint(p.lon, p.lat, p.alt, t) for p, t in zip(pts, times)], 10.0)
    except ValueError:
        return
    assert all(abs(t) <= MAX_TIME_S for t in times)
    assert 0 < plan.duration_s <= MAX_DURATION_S
    assert all(math.isfinite(s.duration_s) for s in plan.segments())


def test_a_time_span_near_1e308_is_a_message_not_an_overflow(tmp_path, capsys, city):
    sc, ll = city
    path = write(tmp_path, "huge.geojson", skyrisk_feature([c + [50.0] for c in ll], 10.0, [-1e308, 0.0, 1e308]))
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name)
    assert status == 2 and "Traceback" not in err and "time must lie within ±10,000,000,000 s" in err


def test_milliseconds_are_refused_with_a_hint():
    with pytest.raises(ValueError, match=r"milliseconds must be divided by 1000"):
        Waypoint(LON, LAT, 50.0, 1.7e12)


def test_a_plan_longer_than_seven_days_is_refused_timed_or_not():
    with pytest.raises(ValueError, match=r"times: the plan lasts .* longer than 604,800 s"):
        FlightPlan.from_points([Waypoint(LON, LAT, 50.0, 0.0), Waypoint(LON, LAT, 50.0, 8 * 86_400.0)], 10.0)
    with pytest.raises(ValueError, match=r"speeds: the plan lasts .* longer than 604,800 s"):
        FlightPlan.from_points([Waypoint(LON, LAT, 50.0), Waypoint(*east(10_000.0), 50.0)], 0.01)  # 11.6 days


# --- 3. the plan's vehicle -----------------------------------------------------------------


def test_assess_takes_the_plan_s_vehicle_unless_vehicle_says_otherwise(city, tmp_path, capsys):
    sc, ll = city
    coords = [c + [50.0] for c in ll]
    own = write(tmp_path, "own.geojson", skyrisk_feature(coords, 20.0, None, vehicle="air_taxi"))
    plain = write(tmp_path, "plain.geojson", feature(coords))
    args = ("--scenario", sc.name, "--json")

    def totals(*argv):
        status, out, err = run(capsys, "assess", *argv, *args)
        assert status == 0, err
        got = json.loads(out)
        return got["vehicle"], got["vehicle_source"], got["totals"]

    vehicle, source, by_plan = totals("--plan", own)
    assert (vehicle, source) == ("air_taxi", "plan")
    assert totals("--plan", own, "--vehicle", "air_taxi")[2] == by_plan
    vehicle, source, by_flag = totals("--plan", own, "--vehicle", "delivery_drone")
    assert (vehicle, source) == ("delivery_drone", "--vehicle") and by_flag != by_plan
    assert totals("--plan", plain)[:2] == (sc.vehicle, "scenario")
    status, out, _ = run(capsys, "assess", "--plan", own, "--scenario", sc.name)
    assert "vehicle air_taxi (the plan's)" in out.splitlines()[0]


def test_a_plan_vehicle_outside_the_catalogue_is_refused_naming_vehicle(city, tmp_path, capsys):
    sc, ll = city
    path = write(tmp_path, "v.geojson", skyrisk_feature([c + [50.0] for c in ll], 10.0, None, vehicle="DJI M300"))
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name)
    assert status == 2 and "'DJI M300' is not in the catalogue" in err and "pass --vehicle NAME" in err
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name, "--vehicle", "delivery_drone")
    assert status == 0, err


# --- 4. bounded plans and paths ------------------------------------------------------------


def test_the_cli_defaults_are_the_library_s():
    assert _MAX_POINTS_DEFAULT == DEFAULT_MAX_POINTS
    assert _MAX_EXTENT_DEFAULT_M == DEFAULT_MAX_EXTENT_M
    assert _MAX_VERTICES_DEFAULT == DEFAULT_MAX_PATH_VERTICES


def test_a_plan_to_the_antipode_is_refused_before_any_allocation(city, tmp_path, capsys):
    sc, ll = city
    lon, lat = ll[0]
    obj = feature([[lon, lat, 50.0], [lon - 180.0, -lat, 50.0]])
    with pytest.raises(KeywordError, match=r"lies 20,0\d\d\.\d km from the take-off, farther than the bound of "
                                           r"1,000\.0 km .*pass max_extent_m=METRES") as info:
        FlightPlan.from_geojson(obj, default_speed=190.0)
    assert info.value.keyword == "max_extent_m"
    plan = FlightPlan.from_geojson(obj, default_speed=190.0, max_extent_m=2.1e7)
    assert plan.extent_m == pytest.approx(2.0e7, rel=1e-3)
    path = write(tmp_path, "antipode.geojson", obj)
    started = time.perf_counter()
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name)
    assert status == 2 and "pass --max-extent METRES to raise the bound" in err and "max_extent_m" not in err
    assert time.perf_counter() - started < 30


def test_max_points_bounds_a_plan_and_names_the_option(city, tmp_path, capsys):
    sc, ll = city
    coords = [[ll[0][0] + 1e-5 * k, ll[0][1], 50.0] for k in range(12)]
    with pytest.raises(KeywordError, match=r"has 12 points, more than the bound of 11 .*pass max_points=N"):
        FlightPlan.from_geojson(feature(coords), default_speed=10.0, max_points=11)
    assert len(FlightPlan.from_geojson(feature(coords), default_speed=10.0, max_points=12).points) == 12
    path = write(tmp_path, "many.geojson", feature(coords))
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name, "--max-points", 5)
    assert status == 2 and "more than the bound of 5" in err and "pass --max-points N" in err


def test_exposure_bounds_the_path_s_vertices(tmp_path, capsys):
    grid = tmp_path / "grid.csv"
    grid.write_text("rute_100m sum\n22600006640000 10\n22601006640000 20\n")
    crs = {"type": "name", "properties": {"name": "EPSG:3006"}}
    line = {"type": "LineString", "crs": crs,
            "coordinates": [[226_010.0 + k, 6_640_050.0 + (k % 2)] for k in range(50)]}
    path = write(tmp_path, "path.geojson", line)
    with pytest.raises(KeywordError, match=r"has 50 vertices, more than the bound of 49 .*pass max_vertices=N"):
        read_linestring(path, max_vertices=49)
    status, out, err = run(capsys, "exposure", "--grid", grid, "--path", path, "--r", 10, "--max-vertices", 10)
    assert status == 2 and "pass --max-vertices N to raise the bound" in err
    assert run(capsys, "exposure", "--grid", grid, "--path", path, "--r", 10, "--max-vertices", 50)[0] == 0
    # the default refuses a path past it at once
    line["coordinates"] = [[226_010.0 + k * 1e-3, 6_640_050.0] for k in range(DEFAULT_MAX_PATH_VERTICES + 1)]
    big = write(tmp_path, "big.geojson", line)
    started = time.perf_counter()
    status, out, err = run(capsys, "exposure", "--grid", grid, "--path", big, "--r", 10)
    assert status == 2 and f"{DEFAULT_MAX_PATH_VERTICES + 1:,} vertices" in err
    assert time.perf_counter() - started < 20


# --- 5. the buffer bound at small r --------------------------------------------------------


@pytest.mark.parametrize("seed", range(12))
def test_the_buffer_bound_holds_at_the_smallest_accepted_r(seed):
    from skyrisk.exposure.path import buffer_bound, minimum_r, union_exposure

    rng = np.random.default_rng(22_000 + seed)
    grid = random_grid(rng, max_cells=8)
    v = random_path(rng, grid, max_vertices=6)
    low = minimum_r(grid, v)
    for r in (low, 3.0 * low, 100.0 * low):
        union = union_exposure(grid, v, r)
        assert buffer_bound(grid, v, r) >= union * (1.0 - 1e-9), (r, union)
        # the union against shapely's polygonised buffer, in coordinates near the origin
        local = v - (grid.x0, grid.y0)
        areas, _ = buffer_cell_areas_shapely(local, r, 0.0, 0.0, grid.cell_size, grid.shape)
        want = float((grid.people * areas).sum() / grid.cell_size**2)
        assert union == pytest.approx(want, rel=1e-4, abs=1e-9 * r * grid.people.max())
    with pytest.raises(ValueError, match=r"r must be at least .* m here \(1e-07 × .*got"):
        union_exposure(grid, v, low / 2)
    with pytest.raises(ValueError, match=r"r must be at least"):
        buffer_bound(grid, v, low / 2)


def test_cli_refuses_r_below_the_minimum_naming_r(tmp_path, capsys):
    grid = tmp_path / "grid.csv"
    grid.write_text("rute_100m sum\n22600006640000 10\n22601006640000 20\n")
    line = {"type": "LineString", "crs": {"type": "name", "properties": {"name": "EPSG:3006"}},
            "coordinates": [[226_010.0, 6_640_050.0], [226_190.0, 6_640_060.0]]}
    path = write(tmp_path, "path.geojson", line)
    status, out, err = run(capsys, "exposure", "--grid", grid, "--path", path, "--r", 1e-9)
    assert status == 2 and err.startswith("skyrisk exposure: error: --r must be at least")
    status, out, err = run(capsys, "pareto", "--grid", grid, "--r", 1e-9, "--sigma", 150, "--start", 226_050, 6_640_050,
                           "--goal", 226_150, 6_640_050)
    assert status == 2 and err.startswith("skyrisk pareto: error: --r must be at least")


# --- 6. user text escaped; MemoryError ------------------------------------------------------


def test_printable_escapes_what_a_terminal_acts_on():
    assert printable("a\x1b[2J\nb\r\tc\x7f\u202e\u2028") == "a\\x1b[2J\\nb\\r\\tc\\x7f\\u202e\\u2028"
    assert printable("Öckerö é 😀 C:\\plans\\a.geojson") == "Öckerö é 😀 C:\\plans\\a.geojson"


@settings(max_examples=300, deadline=None)
@given(st.text())
def test_printable_is_printable_and_keeps_printable_text(text):
    out = printable(text)
    assert out.isprintable()
    if text.isprintable():
        assert out == text


FORGED = "a\x1b[2J\nskyrisk assess: error: forged"


def test_a_plan_s_name_cannot_clear_the_screen_or_forge_a_line(city, tmp_path, capsys):
    sc, ll = city
    path = write(tmp_path, "p\x1b[31m.geojson", feature([c + [50.0] for c in ll], name=FORGED))
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name)
    assert status == 0, err
    assert "\x1b" not in out + err
    assert not any(line.startswith("skyrisk assess: error") for line in out.splitlines())
    assert out.splitlines()[0].startswith("a\\x1b[2J\\nskyrisk assess: error: forged: 2 segments")
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name, "--json")
    assert status == 0 and out.isascii() and out.count("\n") == 1 and "\x1b" not in out  # json.dumps escapes


def test_an_error_quoting_a_file_is_one_escaped_line(city, tmp_path, capsys):
    sc, ll = city
    path = write(tmp_path, "v.geojson", skyrisk_feature([c + [50.0] for c in ll], 10.0, None, vehicle=FORGED))
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", sc.name)
    assert status == 2 and err.count("\n") == 1 and "\x1b" not in err and err.startswith("skyrisk assess: error: ")


def test_memory_error_is_one_line(monkeypatch, capsys):
    import skyrisk.cli

    def exhausted(args):
        raise MemoryError("Unable to allocate 115. GiB for an array with shape (15412263000,) and data type int64")

    monkeypatch.setattr(skyrisk.cli, "_cmd_vehicles", exhausted)
    status, out, err = run(capsys, "vehicles")
    assert status == 1 and out == "" and err.count("\n") == 1
    assert err.startswith("skyrisk vehicles: error: out of memory (Unable to allocate 115. GiB")


# --- 7. remedies name real options ---------------------------------------------------------


def test_every_remedy_option_exists_in_the_command_that_raises_it():
    from skyrisk.cli import _parser

    sub = next(a for a in _parser()._actions if a.dest == "command")
    flags = {name: {s for a in p._actions for s in a.option_strings} for name, p in sub.choices.items()}
    where = {"altitude": "assess", "max_points": "assess", "max_extent_m": "assess", "max_vertices": "exposure",
             "select": "assess"}
    assert set(where) == set(_OPTION_OF_KEYWORD)
    for keyword, command in where.items():
        assert _OPTION_OF_KEYWORD[keyword].strip() in flags[command]
    err = KeywordError("x has 3", "max_points", "pass {option}N to raise the bound")
    assert str(err) == "x has 3; pass max_points=N to raise the bound"
    assert err.worded("--max-points ") == "x has 3; pass --max-points N to raise the bound"


def test_to_metric_names_its_epsg_argument_not_a_crs_in_words():
    plan = FlightPlan.from_points([Waypoint(40.9, 60.17, 50.0), Waypoint(40.91, 60.17, 50.0)], 10.0)
    with pytest.raises(KeywordError, match=r"beyond the 1% allowed; pass epsg=32637 \(the local UTM zone\)$") as info:
        plan.to_metric(3006)
    assert "use the local UTM zone" not in str(info.value) and info.value.keyword == "epsg"
    polar = FlightPlan.from_points([Waypoint(24.9, 85.17, 50.0), Waypoint(24.91, 85.17, 50.0)], 10.0)
    with pytest.raises(KeywordError, match=r"pass epsg=CODE, a projected CRS in metres \(here WGS 84 / UPS North, "
                                           r"EPSG:5041\)"):
        polar.to_metric()


def test_the_cli_drops_a_remedy_naming_a_keyword_it_has_no_option_for(monkeypatch, capsys):
    import skyrisk.cli

    def refused(args):
        raise KeywordError("the plan is off scale", "epsg", "pass {option}32637")

    monkeypatch.setattr(skyrisk.cli, "_cmd_vehicles", refused)
    status, out, err = run(capsys, "vehicles")
    assert status == 2 and err == "skyrisk vehicles: error: the plan is off scale\n"


def test_a_path_file_too_big_for_max_vertices_is_refused_unparsed(tmp_path, monkeypatch):
    import skyrisk.flightplan.geojson as geojson

    line = {"type": "LineString", "coordinates": [[16.0, 58.0], [16.001, 58.0]]}
    path = tmp_path / "padded.geojson"
    path.write_text(json.dumps(line) + " " * 70_000)  # two vertices, 70 kB
    assert read_linestring(path, max_vertices=100)[0].shape == (2, 2)  # 256·100 + 65,536 bytes allowed
    monkeypatch.setattr(geojson, "parse_json", lambda *a, **k: pytest.fail("parsed a file over the bound"))
    with pytest.raises(KeywordError, match=r"is 70,0\d\d bytes, more than the 68,096 that a path of at most 10 "
                                           r"vertices takes .*pass max_vertices=N"):
        read_linestring(path, max_vertices=10)
