"""GPX 1.1 and Litchi mission CSV: every rule of the modules' docstrings, round trips, and cross-checks
against independent readers (GDAL's GPX driver through pyogrio, gpxpy; litchi-wp)."""

from __future__ import annotations

import math
import warnings as pywarnings
from datetime import UTC, datetime

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from skyrisk.flightplan.formats import PlanFileError, ReadOptions, WriteOptions, gpx, litchi, read_plan, write_plan
from skyrisk.flightplan.plan import FlightPlan, Waypoint

GPX_HEAD = '<?xml version="1.0"?>\n<gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">\n'


def _gpx(body: str) -> bytes:
    return (GPX_HEAD + body + "\n</gpx>\n").encode()


def _trkpt(lat, lon, ele=None, time=None, tag="trkpt") -> str:
    inner = (f"<ele>{ele}</ele>" if ele is not None else "") + (f"<time>{time}</time>" if time else "")
    return f'<{tag} lat="{lat}" lon="{lon}">{inner}</{tag}>'


def _iso(s: float) -> str:
    return datetime.fromtimestamp(s, UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _dem(tmp_path, base=100.0):
    """A small GeoTIFF DEM over lon 10..11, lat 59..60: elevation = base + 10 * column (0.1° columns)."""
    import rasterio
    from rasterio.transform import from_origin

    data = base + 10.0 * np.tile(np.arange(10, dtype="float32"), (10, 1))
    path = tmp_path / "dem.tif"
    with rasterio.open(path, "w", driver="GTiff", height=10, width=10, count=1, dtype="float32", crs="EPSG:4326",
                       transform=from_origin(10.0, 60.0, 0.1, 0.1)) as dst:
        dst.write(data, 1)
    return path


def _ogr(path, layer):
    import pyogrio

    with pywarnings.catch_warnings():
        pywarnings.simplefilter("ignore")
        return pyogrio.read_dataframe(path, layer=layer, datetime_as_string=True)


# strategies: plans near Oslo, heights above ground, speeds, optional times
_coord = st.tuples(st.floats(10.0, 10.99, allow_nan=False), st.floats(59.01, 59.99, allow_nan=False),
                   st.floats(0.0, 499.0, allow_nan=False))


@st.composite
def plans(draw, timed=None, max_speed=150.0):
    pts = draw(st.lists(_coord, min_size=2, max_size=8, unique_by=lambda p: (p[0], p[1])))
    speeds = draw(st.lists(st.floats(0.5, max_speed), min_size=len(pts) - 1, max_size=len(pts) - 1))
    name = draw(st.one_of(st.none(), st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")),
                                             min_size=1, max_size=12) | st.just("a\r\nb")))
    timed = draw(st.booleans()) if timed is None else timed
    try:
        plan = FlightPlan.from_points([Waypoint(*p) for p in pts], speeds, name=name, vehicle="quad")
    except ValueError as exc:  # seven 100 km legs at 0.5 m/s: longer than the 7 days skyrisk assesses
        assume("the longest flight skyrisk assesses" not in str(exc))
        raise
    if timed:  # times from the speeds, on a Unix clock
        t = [draw(st.floats(1.6e9, 1.8e9))]
        for s in plan.segments():
            t.append(t[-1] + s.duration_s)
        plan = FlightPlan.from_points([Waypoint(p.lon, p.lat, p.alt, tk) for p, tk in zip(plan.points, t)], speeds,
                                      name=name, vehicle="quad")
    return plan


def _same_plan(a: FlightPlan, b: FlightPlan, time_tol=0.0):
    assert len(a.points) == len(b.points)
    for p, q in zip(a.points, b.points):
        assert abs(p.lon - q.lon) <= 1e-7 and abs(p.lat - q.lat) <= 1e-7
        assert abs(p.alt - q.alt) <= 0.01
        if p.time is None:
            assert q.time is None
        else:
            assert abs(p.time - q.time) <= time_tol
    assert np.allclose(a.speeds, b.speeds, atol=1e-3, rtol=0)


# --- GPX: the real file ---------------------------------------------------------------------


def test_gpx_gdal_file_refuses_ambiguity_and_lists_the_routes_and_tracks(shared_data):
    data = (shared_data / "formats" / "gdal_test.gpx").read_bytes()
    with pytest.raises(PlanFileError, match=r"rte 0 'route name' \(3 points\), trk 0 'track name' \(4 points\).*select=") as e:
        gpx.read(data, "gdal_test.gpx", ReadOptions(home_elevation=0.0, speed=5.0))
    assert e.value.keyword == "select" and "select" not in e.value.detail  # a front end without select= hides it


@pytest.mark.parametrize("select, layer", [("rte 0", "route_points"), ("trk 0", "track_points"),
                                           ("track name", "track_points")])
def test_gpx_gdal_file_matches_gdal_driver(shared_data, select, layer):
    path = shared_data / "formats" / "gdal_test.gpx"
    pf = gpx.read(path.read_bytes(), "gdal_test.gpx", ReadOptions(home_elevation=1.5, speed=5.0), select=select)
    df = _ogr(path, layer)
    if layer == "track_points":
        df = df[df["track_fid"] == 0]
    else:
        df = df[df["route_fid"] == 0]
    pts = pf.plan.points
    assert [p.lon for p in pts] == list(df.geometry.x)
    assert [p.lat for p in pts] == list(df.geometry.y)
    assert [p.alt for p in pts] == list(df["ele"] - 1.5)
    assert pf.height_reference == "amsl" and pf.height_conversion == "flat_ground_at_home"
    assert pf.plan.speeds == (5.0,) * pf.plan.n_segments and not pf.plan.is_timed
    text = "\n".join(pf.warnings)
    assert "wpt 0 'waypoint name', wpt 1" in text  # waypoints are listed, not flown
    assert "'empty route' has no points" in text and "'empty track 2' has no points" in text
    if layer == "track_points":
        assert "2 track segments are joined" in text
    else:
        assert "route point times are not read" in text


def test_gpx_select_errors_list_what_the_file_holds(shared_data):
    data = (shared_data / "formats" / "gdal_test.gpx").read_bytes()
    with pytest.raises(PlanFileError, match=r"select 'trk 1' matches no .* rte 0 'route name'"):
        gpx.read(data, "g.gpx", ReadOptions(home_elevation=0.0, speed=5.0), select="trk 1")
    with pytest.raises(ValueError, match="select must be a string"):
        gpx.read(data, "g.gpx", ReadOptions(home_elevation=0.0, speed=5.0), select=0)


# --- GPX: round trips and cross-checks -------------------------------------------------------


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plan=plans())
def test_gpx_round_trip_is_exact(plan):
    data = gpx.write(plan, WriteOptions(home_elevation=-12.25))
    pf = gpx.read(data, "rt.gpx", ReadOptions())
    _same_plan(plan, pf.plan, time_tol=1e-6)
    assert pf.plan.speeds == plan.speeds and pf.plan.name == plan.name and pf.plan.vehicle == "quad"
    assert [p.alt for p in pf.plan.points] == [p.alt for p in plan.points]  # skyrisk:agl, exactly
    assert pf.warnings == ()


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plan=plans())
def test_gpx_writer_cross_checked_by_gdal_and_gpxpy(tmp_path, plan):
    import gpxpy

    path = tmp_path / "w.gpx"
    path.write_bytes(gpx.write(plan, WriteOptions(home_elevation=250.0)))
    layer = "track_points" if plan.is_timed else "route_points"
    df = _ogr(path, layer)
    assert np.allclose(df.geometry.x, [p.lon for p in plan.points], atol=1e-9, rtol=0)
    assert np.allclose(df.geometry.y, [p.lat for p in plan.points], atol=1e-9, rtol=0)
    assert np.allclose(df["ele"], [p.alt + 250.0 for p in plan.points], atol=1e-6, rtol=0)
    assert np.allclose(df["skyrisk_agl"].astype(float), [p.alt for p in plan.points], atol=1e-9)
    assert np.allclose(df["skyrisk_speed"].astype(float)[:-1], plan.speeds, atol=1e-9)
    g = gpxpy.parse(path.read_bytes())
    assert (len(g.tracks), len(g.routes)) == ((1, 0) if plan.is_timed else (0, 1))
    if plan.is_timed:
        got = [datetime.fromisoformat(s).timestamp() for s in df["time"]]
        assert np.allclose(got, [p.time for p in plan.points], atol=1e-3, rtol=0)  # GDAL keeps milliseconds
        assert [p.time.timestamp() for p in g.tracks[0].segments[0].points] == pytest.approx(
            [p.time for p in plan.points], abs=1e-6)


def test_gpx_write_refuses_without_home_elevation_or_terrain():
    plan = FlightPlan.from_points([Waypoint(10.1, 59.1, 30.0), Waypoint(10.2, 59.1, 30.0)], 5.0)
    with pytest.raises(PlanFileError, match=r"terrain= / --terrain DEM.*home_elevation= / --home-elevation"):
        gpx.write(plan, WriteOptions())


def test_gpx_terrain_converts_ele_both_ways(tmp_path):
    dem = _dem(tmp_path)
    plan = FlightPlan.from_points([Waypoint(10.05, 59.5, 30.0), Waypoint(10.55, 59.5, 40.0)], 5.0)
    data = gpx.write(plan, WriteOptions(terrain=dem))
    (tmp_path / "t.gpx").write_bytes(data)
    assert list(_ogr(tmp_path / "t.gpx", "route_points")["ele"]) == [130.0, 190.0]  # 100 + 0, 100 + 50
    # a foreign file (no skyrisk:agl) through the DEM: agl = ele - ground
    foreign = _gpx("<rte>" + _trkpt(59.5, 10.05, 130, tag="rtept") + _trkpt(59.5, 10.55, 190, tag="rtept") + "</rte>")
    pf = gpx.read(foreign, "f.gpx", ReadOptions(terrain=dem, speed=5.0))
    assert [p.alt for p in pf.plan.points] == [30.0, 40.0]
    assert pf.height_conversion == "terrain" and pf.height_reference == "amsl"


# --- GPX: heights ----------------------------------------------------------------------------


ROUTE = _gpx("<rte><name>r</name>" + _trkpt(59.1, 10.1, 120, tag="rtept") + _trkpt(59.2, 10.1, 130, tag="rtept")
             + "</rte>")


def test_gpx_ele_needs_terrain_or_home_elevation_or_altitude():
    with pytest.raises(PlanFileError, match=r"terrain= .*home_elevation= .*altitude= / --altitude"):
        gpx.read(ROUTE, "r.gpx", ReadOptions(speed=5.0))
    pf = gpx.read(ROUTE, "r.gpx", ReadOptions(speed=5.0, home_elevation=100.0))
    assert [p.alt for p in pf.plan.points] == [20.0, 30.0]
    assert any("assumed flat ground at the home elevation, 100 m" in w for w in pf.warnings)
    assert pf.plan.name == "r"


def test_gpx_altitude_flies_every_point_at_that_height():
    pf = gpx.read(ROUTE, "r.gpx", ReadOptions(speed=5.0, altitude=42.0))
    assert [p.alt for p in pf.plan.points] == [42.0, 42.0]
    assert pf.height_reference == "above_ground" and any("not read" in w and "altitude=" in w for w in pf.warnings)


def test_gpx_below_ground_is_refused():
    with pytest.raises(PlanFileError, match="below ground"):
        gpx.read(ROUTE, "r.gpx", ReadOptions(speed=5.0, home_elevation=125.0))


def test_gpx_heights_all_or_none():
    partial = _gpx("<rte>" + _trkpt(59.1, 10.1, 120, tag="rtept") + _trkpt(59.2, 10.1, tag="rtept") + "</rte>")
    with pytest.raises(PlanFileError, match=r"rtept 1 has no <ele> but rte 0 rtept 0 has one"):
        gpx.read(partial, "p.gpx", ReadOptions(speed=5.0, home_elevation=0.0))
    flat = _gpx("<rte>" + _trkpt(59.1, 10.1, tag="rtept") + _trkpt(59.2, 10.1, tag="rtept") + "</rte>")
    with pytest.raises(PlanFileError, match=r"no point has a height.*altitude="):
        gpx.read(flat, "f.gpx", ReadOptions(speed=5.0))
    pf = gpx.read(flat, "f.gpx", ReadOptions(speed=5.0, default_altitude=25.0))
    assert [p.alt for p in pf.plan.points] == [25.0, 25.0] and any("default_altitude" in w for w in pf.warnings)


def test_gpx_route_needs_a_speed():
    with pytest.raises(PlanFileError, match=r"speed= \(--speed"):
        gpx.read(ROUTE, "r.gpx", ReadOptions(home_elevation=100.0))
    pf = gpx.read(ROUTE, "r.gpx", ReadOptions(home_elevation=100.0, default_speed=8.0))
    assert pf.plan.speeds == (8.0,)


def test_gpx_partial_skyrisk_extensions_fall_back_with_a_warning():
    plan = FlightPlan.from_points([Waypoint(10.1, 59.1, 30.0), Waypoint(10.2, 59.1, 31.0), Waypoint(10.3, 59.1, 32.0)],
                                  [4.0, 6.0])
    text = gpx.write(plan, WriteOptions(home_elevation=0.0)).decode()
    text = text.replace("<skyrisk:agl>31</skyrisk:agl><skyrisk:speed>6</skyrisk:speed>", "", 1)
    pf = gpx.read(text.encode(), "e.gpx", ReadOptions(home_elevation=0.0, speed=9.0))
    assert [p.alt for p in pf.plan.points] == [30.0, 31.0, 32.0] and pf.plan.speeds == (9.0, 9.0)
    assert any("skyrisk:agl" in w for w in pf.warnings) and any("skyrisk:speed" in w for w in pf.warnings)


# --- GPX: recorded tracks --------------------------------------------------------------------


T0 = 1_700_000_000.0


def _track(rows) -> bytes:
    return _gpx("<trk><name>rec</name><trkseg>" + "".join(_trkpt(*r) for r in rows) + "</trkseg></trk>")


def test_gpx_track_times_become_plan_times_and_speeds():
    rows = [(59.1, 10.1, 100, _iso(T0)), (59.1001, 10.1, 100, _iso(T0 + 2)), (59.1001, 10.1, 100, _iso(T0 + 7)),
            (59.1003, 10.1, 104, _iso(T0 + 10))]
    pf = gpx.read(_track(rows), "t.gpx", ReadOptions(home_elevation=90.0))
    plan = pf.plan
    assert plan.is_timed and [p.time for p in plan.points] == [T0, T0 + 2, T0 + 7, T0 + 10]
    segs = plan.segments()
    assert plan.speeds[0] == pytest.approx(segs[0].length3d_m / 2, rel=1e-12)
    assert segs[1].length3d_m == 0 and plan.speeds[1] == plan.speeds[0]  # the hover takes the speed before it
    assert plan.speeds[2] == pytest.approx(segs[2].length3d_m / 3, rel=1e-12)
    assert [s.duration_s for s in segs] == [2.0, 5.0, 3.0]


def test_gpx_track_exact_duplicates_are_dropped_with_a_warning():
    rows = [(59.1, 10.1, 100, _iso(T0)), (59.1, 10.1, 100, _iso(T0)), (59.1001, 10.1, 100, _iso(T0 + 2)),
            (59.1001, 10.1, 100, _iso(T0 + 2)), (59.1001, 10.1, 100, _iso(T0 + 2)), (59.1002, 10.1, 100, _iso(T0 + 4))]
    pf = gpx.read(_track(rows), "d.gpx", ReadOptions(home_elevation=90.0))
    assert [p.time for p in pf.plan.points] == [T0, T0 + 2, T0 + 4]
    (w,) = [w for w in pf.warnings if "dropped" in w]
    assert "3 point(s)" in w and "trkpt 0" in w and "trkpt 2" in w and "trkpt 3" in w


def test_gpx_track_time_rules_name_the_points():
    back = [(59.1, 10.1, 100, _iso(T0 + 5)), (59.1001, 10.1, 100, _iso(T0))]
    with pytest.raises(PlanFileError, match=r"trkpt 1 at .* is before .*trkpt 0"):
        gpx.read(_track(back), "b.gpx", ReadOptions(home_elevation=90.0))
    same = [(59.1, 10.1, 100, _iso(T0)), (59.1001, 10.1, 100, _iso(T0))]
    with pytest.raises(PlanFileError, match=r"trkpt 1 .* at the same time as"):
        gpx.read(_track(same), "s.gpx", ReadOptions(home_elevation=90.0))
    partial = [(59.1, 10.1, 100, _iso(T0)), (59.1001, 10.1, 100, None)]
    with pytest.raises(PlanFileError, match=r"trkpt 1 has no <time> but .*trkpt 0 has one"):
        gpx.read(_track(partial), "p.gpx", ReadOptions(home_elevation=90.0))
    fast = [(59.1, 10.1, 100, _iso(T0)), (59.2, 10.1, 100, _iso(T0 + 1))]  # 11 km in 1 s
    with pytest.raises(PlanFileError, match=r"trkpt 0 to .*trkpt 1: .* m/s"):
        gpx.read(_track(fast), "f.gpx", ReadOptions(home_elevation=90.0))


def test_gpx_untimed_track_flies_the_cruise_speed_and_naive_times_are_utc():
    rows = [(59.1, 10.1, 100, None), (59.1001, 10.1, 100, None)]
    pf = gpx.read(_track(rows), "u.gpx", ReadOptions(home_elevation=90.0, speed=3.0))
    assert not pf.plan.is_timed and pf.plan.speeds == (3.0,)
    naive = [(59.1, 10.1, 100, "2023-11-14T22:13:20"), (59.1001, 10.1, 100, "2023-11-14T22:13:30")]
    pf = gpx.read(_track(naive), "n.gpx", ReadOptions(home_elevation=90.0))
    assert pf.plan.takeoff.time == T0 and any("read as UTC" in w for w in pf.warnings)


def test_gpx_long_recorded_track_is_bounded_by_max_points_and_reads_past_it():
    n = 20_000
    lat = 59.1 + 1e-5 * np.arange(n)  # ~1.1 m/s
    body = "".join(f'<trkpt lat="{a:.7f}" lon="10.1"><ele>100</ele><time>{_iso(T0 + k)}</time></trkpt>'
                   for k, a in enumerate(lat))
    data = _gpx(f"<trk><trkseg>{body}</trkseg></trk>")
    with pytest.raises(ValueError, match=r"long.gpx: trk 0 has 20,000 points, more than the bound of 10,000.*max_points="):
        gpx.read(data, "long.gpx", ReadOptions(home_elevation=90.0, max_points=10_000))
    pf = gpx.read(data, "long.gpx", ReadOptions(home_elevation=90.0, max_points=n))
    assert pf.plan.n_segments == n - 1 and pf.plan.duration_s == n - 1


def test_gpx_refuses_what_is_not_gpx():
    with pytest.raises(PlanFileError, match="DOCTYPE"):
        gpx.read(b'<?xml version="1.0"?><!DOCTYPE gpx [<!ENTITY a "b">]><gpx version="1.1"/>', "x.gpx",
                 ReadOptions())
    with pytest.raises(PlanFileError, match="root element is <kml>"):
        gpx.read(b"<kml/>", "x.gpx", ReadOptions())
    with pytest.raises(PlanFileError, match="not a readable GPX file"):
        gpx.read(b"<gpx", "x.gpx", ReadOptions())
    with pytest.raises(PlanFileError, match="holds no route .* or track"):
        gpx.read(_gpx('<wpt lat="1" lon="2"/>'), "x.gpx", ReadOptions())
    with pytest.raises(PlanFileError, match=r"lie outside \[-90, 90\]"):
        gpx.read(_gpx("<rte>" + _trkpt(95, 10, tag="rtept") + _trkpt(59, 10, tag="rtept") + "</rte>"), "x.gpx",
                 ReadOptions(altitude=10.0, speed=5.0))


# --- Litchi ----------------------------------------------------------------------------------


def _litchi_row(**values) -> list[str]:
    row = dict.fromkeys(litchi.HEADER, "0")
    row.update({f"actiontype{i}": "-1" for i in range(1, 16)})
    row.update({"photo_timeinterval": "-1", "photo_distinterval": "-1", "altitudemode": "1"})
    row.update({k: str(v) for k, v in values.items()})
    return [row[h] for h in litchi.HEADER]


def _csv(rows, header=litchi.HEADER) -> bytes:
    return ("\n".join([",".join(header)] + [",".join(r) for r in rows]) + "\n").encode()


MISSION = [_litchi_row(latitude=59.1, longitude=10.1, **{"altitude(m)": 30, "speed(m/s)": 4}),
           _litchi_row(latitude=59.101, longitude=10.1, **{"altitude(m)": 40, "speed(m/s)": 0}),
           _litchi_row(latitude=59.102, longitude=10.102, **{"altitude(m)": 50, "speed(m/s)": 9})]


@settings(max_examples=40, deadline=None)
@given(plan=plans(timed=False, max_speed=15.0))
def test_litchi_round_trip_is_exact_and_litchi_wp_reads_every_row(plan):
    from litchi_wp.enums import AltitudeMode
    from litchi_wp.waypoint import Waypoint as LitchiWaypoint

    data = litchi.write(plan, WriteOptions())
    lines = data.decode().splitlines()
    assert lines[0] == ",".join(litchi.HEADER) and len(litchi.HEADER) == 46
    pf = litchi.read(data, "m.csv", ReadOptions(name=plan.name, vehicle="quad"))
    assert pf.plan == plan and pf.warnings == () and pf.height_reference == "above_ground"
    for k, line in enumerate(lines[1:]):
        w = LitchiWaypoint.from_line(line)  # its regex refuses exponents and missing columns
        p = plan.points[k]
        assert (w.lat, w.lon, w.altitude.value, w.altitude.mode) == (p.lat, p.lon, p.alt, AltitudeMode.AGL)
        assert w.speed == (plan.speeds[k] if k < plan.n_segments else 0.0)


def test_litchi_reads_what_litchi_wp_writes():
    from litchi_wp.enums import AltitudeMode
    from litchi_wp.waypoint import Waypoint as LitchiWaypoint

    a = LitchiWaypoint(59.1, 10.1, 40, speed=5)
    a.set_action(0, 2000)  # stay for 2 s
    a.set_action(1)  # take photo
    a.set_poi(59.2, 10.3, 10)
    b = LitchiWaypoint(59.11, 10.1, 45, speed=0)
    c = LitchiWaypoint(59.12, 10.1, 45)
    c.set_altitude(45, AltitudeMode.MSL)  # litchi-wp's name for mode 0, above take-off
    text = LitchiWaypoint.get_header() + a.to_line() + b.to_line() + c.to_line()
    pf = litchi.read(text.encode(), "lw.csv", ReadOptions(speed=7.0))
    assert [(p.lat, p.lon, p.alt) for p in pf.plan.points] == [(59.1, 10.1, 40.0), (59.11, 10.1, 45.0),
                                                              (59.12, 10.1, 45.0)]
    assert pf.plan.speeds == (5.0, 7.0)  # speed 0 = the cruise speed
    text = "\n".join(pf.warnings)
    assert "waypoints 0 have a point of interest" in text
    assert "waypoints 0 (stay for 2 s, take photo)" in text
    assert "relative to home and no terrain" in text and pf.height_reference == "home"
    assert pf.height_conversion == "flat_ground_at_home"


def test_litchi_columns_match_by_header_name():
    order = list(reversed(litchi.HEADER)) + ["note"]
    rows = [[dict(zip(litchi.HEADER, r))[h] if h in litchi.HEADER else "x" for h in order] for r in MISSION]
    shuffled = litchi.read(_csv(rows, order).replace(b",latitude,note", b", Latitude ,note"), "s.csv", ReadOptions(speed=6.0))
    plain = litchi.read(_csv(MISSION), "p.csv", ReadOptions(speed=6.0))
    assert shuffled.plan == plain.plan and plain.plan.speeds == (4.0, 6.0)
    assert [p.alt for p in plain.plan.points] == [30.0, 40.0, 50.0]
    assert any("columns not read: note" in w for w in shuffled.warnings)


def test_litchi_bom_crlf_and_blank_lines():
    data = b"\xef\xbb\xbf" + _csv(MISSION).replace(b"\n", b"\r\n") + b"\r\n\r\n"
    assert litchi.read(data, "b.csv", ReadOptions(speed=6.0)).plan == litchi.read(_csv(MISSION), "p.csv",
                                                                                  ReadOptions(speed=6.0)).plan


def test_litchi_above_take_off_through_the_terrain(tmp_path):
    dem = _dem(tmp_path)  # ground 100 m at lon 10.05, 150 m at lon 10.55
    rows = [_litchi_row(latitude=59.5, longitude=10.05, altitudemode=0, **{"altitude(m)": 30, "speed(m/s)": 5}),
            _litchi_row(latitude=59.5, longitude=10.55, altitudemode=0, **{"altitude(m)": 80})]
    pf = litchi.read(_csv(rows), "t.csv", ReadOptions(terrain=dem))
    assert [p.alt for p in pf.plan.points] == [30.0, 30.0]  # 100 + 80 - 150
    assert pf.height_conversion == "terrain" and pf.warnings == ()
    pf = litchi.read(_csv(rows), "t.csv", ReadOptions(terrain=dem, home_elevation=110.0))
    assert [p.alt for p in pf.plan.points] == [40.0, 40.0]  # the take-off's ground given, not sampled


def test_litchi_altitude_option_and_missing_altitudemode():
    header = [h for h in litchi.HEADER if h != "altitudemode"]
    rows = [[v for h, v in zip(litchi.HEADER, r) if h != "altitudemode"] for r in MISSION]
    with pytest.raises(PlanFileError, match=r"no altitudemode column.*altitude= \(--altitude M\)"):
        litchi.read(_csv(rows, header), "m.csv", ReadOptions(speed=6.0))
    pf = litchi.read(_csv(rows, header), "m.csv", ReadOptions(speed=6.0, altitude=20.0))
    assert [p.alt for p in pf.plan.points] == [20.0, 20.0, 20.0]


def test_litchi_refusals_name_the_waypoint_line_and_column():
    with pytest.raises(PlanFileError, match="imperial"):
        litchi.read(_csv(MISSION, [h.replace("altitude(m)", "altitude(ft)") for h in litchi.HEADER]), "i.csv",
                    ReadOptions(speed=5.0))
    with pytest.raises(PlanFileError, match="lacks latitude"):
        litchi.read(_csv(MISSION, ["lat"] + list(litchi.HEADER[1:])), "h.csv", ReadOptions(speed=5.0))
    with pytest.raises(PlanFileError, match="names column 'speed\\(m/s\\)' twice"):
        litchi.read(_csv(MISSION, [h.replace("heading(deg)", "speed(m/s)") for h in litchi.HEADER]), "d.csv",
                    ReadOptions(speed=5.0))
    with pytest.raises(PlanFileError, match=r"waypoint 1 \(line 3\) has 45 fields, the header 46"):
        litchi.read(_csv([MISSION[0], MISSION[1][:-1], MISSION[2]]), "w.csv", ReadOptions(speed=5.0))
    bad = [MISSION[0], _litchi_row(latitude="north", longitude=10.1)]
    with pytest.raises(PlanFileError, match=r"waypoint 1 \(line 3\): latitude must be a number, got 'north'"):
        litchi.read(_csv(bad), "n.csv", ReadOptions(speed=5.0))
    bad = [MISSION[0], _litchi_row(latitude=59.2, longitude=10.1, altitudemode=2)]
    with pytest.raises(PlanFileError, match=r"waypoint 1 .*altitudemode must be 0 .* or 1"):
        litchi.read(_csv(bad), "a.csv", ReadOptions(speed=5.0))
    bad = [_litchi_row(latitude=59.1, longitude=10.1, **{"speed(m/s)": -2}), MISSION[1]]
    with pytest.raises(PlanFileError, match=r"waypoint 0 .*speed\(m/s\) must be ≥ 0"):
        litchi.read(_csv(bad), "s.csv", ReadOptions(speed=5.0))
    bad = [_litchi_row(latitude=59.1, longitude=10.1, **{"altitude(m)": -3}), MISSION[1]]
    with pytest.raises(PlanFileError, match=r"waypoint 0 .*below ground"):
        litchi.read(_csv(bad), "g.csv", ReadOptions(speed=5.0))
    with pytest.raises(PlanFileError, match=r"speed= \(--speed"):
        litchi.read(_csv(MISSION), "c.csv", ReadOptions())  # waypoint 1 flies the cruise speed
    with pytest.raises(PlanFileError, match="at least two waypoints, got 1"):
        litchi.read(_csv(MISSION[:1]), "o.csv", ReadOptions(speed=5.0))
    with pytest.raises(PlanFileError, match="not a UTF-8"):
        litchi.read(b"\xff\xfe" + _csv(MISSION), "u.csv", ReadOptions(speed=5.0))


def test_litchi_curved_turns_are_flown_straight_and_listed():
    rows = [MISSION[0], _litchi_row(latitude=59.101, longitude=10.1, **{"curvesize(m)": 5}), MISSION[2]]
    pf = litchi.read(_csv(rows), "c.csv", ReadOptions(speed=5.0))
    assert any("waypoints 1 have curved turns" in w for w in pf.warnings)


def test_litchi_writer_refuses_litchis_limits_by_name():
    high = FlightPlan.from_points([Waypoint(10.1, 59.1, 30.0), Waypoint(10.2, 59.1, 600.0)], 5.0)
    with pytest.raises(PlanFileError, match="point 1 is 600 m above ground; .* at most 500 m"):
        litchi.write(high, WriteOptions())
    fast = FlightPlan.from_points([Waypoint(10.1, 59.1, 30.0), Waypoint(10.2, 59.1, 30.0)], 20.0)
    with pytest.raises(PlanFileError, match="segment 0 flies 20 m/s; .* at most 15 m/s"):
        litchi.write(fast, WriteOptions())


def test_litchi_writes_timed_plans_only_when_the_speeds_carry_the_times():
    a, b = Waypoint(10.1, 59.1, 30.0, 0.0), Waypoint(10.101, 59.1, 30.0, None)
    length = FlightPlan.from_points([Waypoint(10.1, 59.1, 30.0), Waypoint(10.101, 59.1, 30.0)], 5.0).length_m
    consistent = FlightPlan.from_points([a, Waypoint(b.lon, b.lat, b.alt, length / 5.0)], 5.0)
    assert litchi.read(litchi.write(consistent, WriteOptions()), "c.csv", ReadOptions()).plan.speeds == (5.0,)
    off = FlightPlan.from_points([a, Waypoint(b.lon, b.lat, b.alt, length / 4.0)], 5.0)
    with pytest.raises(PlanFileError, match="times imply 4 m/s but its speed is 5 m/s"):
        litchi.write(off, WriteOptions())
    hover = FlightPlan.from_points([a, Waypoint(a.lon, a.lat, a.alt, 10.0), Waypoint(b.lon, b.lat, b.alt, 10.0 + length / 5)],
                                   5.0)
    with pytest.raises(PlanFileError, match="segment 0 is a hover of 10 s"):
        litchi.write(hover, WriteOptions())


# --- both, through the package's entry points ------------------------------------------------


def test_extensions_pick_the_formats(tmp_path):
    plan = FlightPlan.from_points([Waypoint(10.1, 59.1, 30.0), Waypoint(10.2, 59.1, 35.0)], 6.0, name="p")
    write_plan(plan, tmp_path / "p.gpx", options=WriteOptions(home_elevation=10.0))
    write_plan(plan, tmp_path / "p.csv")
    assert read_plan(tmp_path / "p.gpx").plan == plan
    pf = read_plan(tmp_path / "p.csv", options=ReadOptions(name="p"))
    assert pf.plan == plan and pf.format == "litchi"
    assert math.isclose(read_plan(tmp_path / "p.gpx").plan.length_m, plan.length_m)


def test_gpx_a_leading_hover_takes_the_speed_after_it_and_a_still_track_is_refused():
    rows = [(59.1, 10.1, 100, _iso(T0)), (59.1, 10.1, 100, _iso(T0 + 4)), (59.1001, 10.1, 100, _iso(T0 + 6))]
    plan = gpx.read(_track(rows), "h.gpx", ReadOptions(home_elevation=90.0)).plan
    assert plan.speeds[0] == plan.speeds[1] == pytest.approx(plan.segments()[1].length3d_m / 2, rel=1e-12)
    still = [(59.1, 10.1, 100, _iso(T0)), (59.1, 10.1, 100, _iso(T0))]
    with pytest.raises(PlanFileError, match="all 2 points are the same point"):
        gpx.read(_track(still), "s.gpx", ReadOptions(home_elevation=90.0))
    hover = [(59.1, 10.1, 100, _iso(T0)), (59.1, 10.1, 100, _iso(T0 + 3))]
    with pytest.raises(PlanFileError, match="never moves"):
        gpx.read(_track(hover), "s.gpx", ReadOptions(home_elevation=90.0))


def test_gpx_skyrisk_extension_values_must_be_numbers():
    plan = FlightPlan.from_points([Waypoint(10.1, 59.1, 30.0), Waypoint(10.2, 59.1, 31.0)], 4.0)
    text = gpx.write(plan, WriteOptions(home_elevation=0.0)).decode().replace("<skyrisk:agl>31<", "<skyrisk:agl>high<")
    with pytest.raises(PlanFileError, match=r"rtept 1: skyrisk:agl must be a number, got 'high'"):
        gpx.read(text.encode(), "x.gpx", ReadOptions())


def test_litchi_waypoints_are_bounded_by_max_points():
    rows = [_litchi_row(latitude=59.1 + 1e-4 * k, longitude=10.1, **{"altitude(m)": 30, "speed(m/s)": 5})
            for k in range(12)]
    with pytest.raises(ValueError, match=r"m.csv has 12 points, more than the bound of 11.*max_points="):
        litchi.read(_csv(rows), "m.csv", ReadOptions(max_points=11))
    assert litchi.read(_csv(rows), "m.csv", ReadOptions(max_points=12)).plan.n_segments == 11
