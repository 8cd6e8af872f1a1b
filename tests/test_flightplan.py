"""FlightPlan: segment geometry by hand, validation messages, exact GeoJSON round trips, imports."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pyproj
import pytest

from skyrisk.flightplan import DEFAULT_MAX_BYTES, SCHEMA, FlightPlan, MetricPlan, Segment, Waypoint

GEOD = pyproj.Geod(ellps="WGS84")
A = 6378137.0  # WGS 84 semi-major axis [m]: on the equator a geodesic of Δλ rad is A·Δλ long
EQ_M_PER_DEG = A * math.pi / 180.0

REGIONS = [  # (lon, lat) centres: Norrköping, Oslo, Singapore, Sydney, near the antimeridian, Quito
    (16.19, 58.59),
    (10.75, 59.91),
    (103.82, 1.35),
    (151.21, -33.87),
    (179.7, -16.5),
    (-78.47, -0.18),
]


def wp(lon, lat, alt, time=None):
    return Waypoint(lon, lat, alt, time)


def random_plan(rng: np.random.Generator) -> FlightPlan:
    lon0, lat0 = REGIONS[int(rng.integers(len(REGIONS)))]
    n = int(rng.integers(2, 12))
    lon = np.clip(lon0 + rng.normal(0, 0.05, n), -180, 180)
    lat = lat0 + rng.normal(0, 0.05, n)
    alt = rng.uniform(0, 150, n) * (rng.random(n) > 0.2)  # some exactly 0
    alt[0] = 0.0 if rng.random() < 0.5 else alt[0]
    if rng.random() < 0.5:
        times = None
    else:  # each segment flown at 1-60 m/s (issue 22: every implied speed lies in 0.01-200 m/s)
        start = float(rng.choice([0.0, rng.uniform(1.6e9, 1.8e9)]))  # plan start or Unix epoch
        _, _, dist = pyproj.Geod(ellps="WGS84").inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
        length3d = np.hypot(np.asarray(dist, dtype=float), np.diff(alt))
        times = start + np.concatenate([[0.0], np.cumsum(np.maximum(length3d, 1.0) / rng.uniform(1.0, 60.0, n - 1))])
    tk = [None] * n if times is None else times.tolist()
    pts = [Waypoint(float(lon[k]), float(lat[k]), float(alt[k]), tk[k]) for k in range(n)]
    speeds = float(rng.uniform(1, 60)) if rng.random() < 0.3 else rng.uniform(1, 60, n - 1).tolist()
    name = None if rng.random() < 0.3 else f"plan-{int(rng.integers(1e6))} ö"
    vehicle = None if rng.random() < 0.3 else str(rng.choice(["DJI M300", "EHang 216", "Volocopter 2X"]))
    return FlightPlan.from_points(pts, speeds, name=name, vehicle=vehicle)


def same_segments(a: list[Segment], b: list[Segment]) -> bool:
    """Equal field by field, NaN (no heading, no pitch) equal to NaN."""
    rows = lambda segs: np.array([dataclasses.astuple(s) for s in segs], dtype=float)  # noqa: E731
    return len(a) == len(b) and np.array_equal(rows(a), rows(b), equal_nan=True)


def assert_same_plan(a: FlightPlan, b: FlightPlan):
    assert a == b
    assert len(a.points) == len(b.points)
    for p, q in zip(a.points, b.points):
        assert (p.lon, p.lat, p.alt, p.time) == (q.lon, q.lat, q.alt, q.time)
        assert all(type(v) is float for v in (q.lon, q.lat, q.alt))
    assert a.speeds == b.speeds and a.name == b.name and a.vehicle == b.vehicle


# --- segment geometry ----------------------------------------------------------------------


def test_due_north_segment_has_heading_0_and_geod_length():
    p = FlightPlan(wp(16.2, 58.6, 50), [], wp(16.2, 58.61, 50), 10.0)
    (s,) = p.segments()
    _, _, dist = GEOD.inv(16.2, 58.6, 16.2, 58.61)
    assert s.heading_deg == 0.0
    assert s.length_m == pytest.approx(dist, rel=1e-12)
    assert 0.01 * 111_000 < s.length_m < 0.01 * 112_000  # about 111.4 km per degree at 58.6°N
    assert s.pitch_deg == 0.0 and s.climb_m == 0.0 and s.length3d_m == s.length_m
    assert s.duration_s == pytest.approx(s.length_m / 10.0, rel=1e-15)
    assert (s.index, s.start, s.end) == (0, 0, 1)


def test_due_south_west_and_east_headings():
    south = FlightPlan(wp(16.2, 58.61, 0), [], wp(16.2, 58.6, 0), 1.0).segments()[0]
    assert south.heading_deg == pytest.approx(180.0, abs=1e-12)
    east = FlightPlan(wp(10.0, 0.0, 0), [], wp(10.001, 0.0, 0), 1.0).segments()[0]
    assert east.heading_deg == pytest.approx(90.0, abs=1e-12)
    assert east.length_m == pytest.approx(0.001 * EQ_M_PER_DEG, rel=1e-12)  # along the equator: A·Δλ
    west = FlightPlan(wp(10.001, 0.0, 0), [], wp(10.0, 0.0, 0), 1.0).segments()[0]
    assert west.heading_deg == pytest.approx(270.0, abs=1e-12)
    for s in (south, east, west):
        assert 0.0 <= s.heading_deg < 360.0


def test_heading_matches_geod_forward_azimuth_in_0_360():
    rng = np.random.default_rng(11)
    for _ in range(50):
        lon0, lat0 = REGIONS[int(rng.integers(len(REGIONS)))]
        az = float(rng.uniform(-180, 180))
        lon1, lat1, _ = GEOD.fwd(lon0, lat0, az, float(rng.uniform(10, 5000)))
        s = FlightPlan(wp(lon0, lat0, 0), [], wp(lon1, lat1, 0), 1.0).segments()[0]
        assert 0.0 <= s.heading_deg < 360.0
        gap = abs(s.heading_deg - az % 360.0)
        assert min(gap, 360.0 - gap) < 1e-7


def test_climb_of_30_m_over_30_m_is_45_degrees():
    lon1, lat1, _ = GEOD.fwd(16.2, 58.6, 37.0, 30.0)
    s = FlightPlan(wp(16.2, 58.6, 20), [], wp(lon1, lat1, 50), 3.0).segments()[0]
    assert s.length_m == pytest.approx(30.0, abs=1e-9)
    assert s.climb_m == 30.0
    assert s.pitch_deg == pytest.approx(45.0, abs=1e-9)
    assert s.length3d_m == pytest.approx(30.0 * math.sqrt(2.0), abs=1e-9)
    assert s.duration_s == pytest.approx(30.0 * math.sqrt(2.0) / 3.0, abs=1e-9)
    down = FlightPlan(wp(lon1, lat1, 50), [], wp(16.2, 58.6, 20), 3.0).segments()[0]
    assert down.pitch_deg == pytest.approx(-45.0, abs=1e-9)


def test_three_segment_plan_by_hand_untimed():
    # Vertical take-off to 100 m, 0.01° east along the equator, then back 0.005° west while
    # descending to the ground.
    plan = FlightPlan(
        wp(0.0, 0.0, 0.0), [wp(0.0, 0.0, 100.0), wp(0.01, 0.0, 100.0)], wp(0.005, 0.0, 0.0), [5.0, 20.0, 10.0]
    )
    s0, s1, s2 = plan.segments()
    assert all(isinstance(s, Segment) for s in (s0, s1, s2))
    assert [(s.start, s.end) for s in (s0, s1, s2)] == [(0, 1), (1, 2), (2, 3)]
    # 0: vertical climb: no heading, pitch 90°, 100 m at 5 m/s.
    assert s0.length_m == 0.0 and s0.climb_m == 100.0 and s0.length3d_m == 100.0
    assert math.isnan(s0.heading_deg) and s0.pitch_deg == 90.0
    assert s0.duration_s == 20.0
    # 1: level, due east, A·0.01° long at 20 m/s.
    l1 = 0.01 * EQ_M_PER_DEG
    assert s1.length_m == pytest.approx(l1, rel=1e-12) and s1.pitch_deg == 0.0
    assert s1.heading_deg == pytest.approx(90.0, abs=1e-12)
    assert s1.duration_s == pytest.approx(l1 / 20.0, rel=1e-12)
    # 2: due west, descending 100 m over A·0.005°.
    l2 = 0.005 * EQ_M_PER_DEG
    assert s2.length_m == pytest.approx(l2, rel=1e-12)
    assert s2.heading_deg == pytest.approx(270.0, abs=1e-12)
    assert s2.pitch_deg == pytest.approx(-math.degrees(math.atan(100.0 / l2)), abs=1e-10)
    assert s2.length3d_m == pytest.approx(math.hypot(l2, 100.0), rel=1e-12)
    assert s2.duration_s == pytest.approx(math.hypot(l2, 100.0) / 10.0, rel=1e-12)
    # Untimed: the clock starts at 0 at take-off and adds the durations.
    assert (s0.start_time_s, s0.end_time_s) == (0.0, 20.0)
    assert s1.start_time_s == 20.0 and s2.start_time_s == s1.end_time_s
    assert plan.duration_s == pytest.approx(20.0 + l1 / 20.0 + math.hypot(l2, 100.0) / 10.0, rel=1e-12)
    assert plan.length_m == pytest.approx(l1 + l2, rel=1e-12)
    assert not plan.is_timed and plan.n_segments == 3


def test_three_segment_plan_timed_uses_the_times():
    t0 = 1_700_000_000.0
    plan = FlightPlan(
        wp(0.0, 0.0, 0.0, t0),
        [wp(0.0, 0.0, 100.0, t0 + 40.0), wp(0.01, 0.0, 100.0, t0 + 140.0)],
        wp(0.005, 0.0, 0.0, t0 + 200.0),
        15.0,
    )
    assert plan.speeds == (15.0, 15.0, 15.0)
    d = [s.duration_s for s in plan.segments()]
    assert d == [40.0, 100.0, 60.0]
    assert [s.start_time_s for s in plan.segments()] == [t0, t0 + 40.0, t0 + 140.0]
    assert plan.segments()[-1].end_time_s == t0 + 200.0
    assert plan.duration_s == 200.0 and plan.is_timed


def test_hover_and_duplicate_points():
    # A hover (same point, later time) and a duplicate point at the same time are allowed.
    hover = [wp(5.0, 50.0, 30.0, 60.0), wp(5.0, 50.0, 30.0, 60.0)]
    plan = FlightPlan(wp(5.0, 50.0, 30.0, 0.0), hover, wp(5.001, 50.0, 30.0, 90.0), 2.0)
    s0, s1, s2 = plan.segments()
    assert s0.length3d_m == 0.0 and math.isnan(s0.heading_deg) and math.isnan(s0.pitch_deg)
    assert s0.duration_s == 60.0 and s1.duration_s == 0.0 and s2.duration_s == 30.0


# --- validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(lon=180.5, lat=0, alt=0), r"lon must lie in \[-180, 180\] deg, got 180.5"),
        (dict(lon=-181, lat=0, alt=0), r"lon must lie in \[-180, 180\] deg, got -181"),
        (dict(lon=0, lat=90.01, alt=0), r"lat must lie in \[-90, 90\] deg, got 90.01"),
        (dict(lon=0, lat=-91, alt=0), r"lat must lie in \[-90, 90\] deg, got -91"),
        (dict(lon=float("nan"), lat=0, alt=0), r"lon must be a finite number \[deg\], got nan"),
        (dict(lon=0, lat=float("inf"), alt=0), r"lat must be a finite number \[deg\], got inf"),
        (dict(lon=0, lat=0, alt=float("-inf")), r"alt must be a finite number \[m\], got -inf"),
        (dict(lon=0, lat=0, alt=-0.5), r"alt must be ≥ 0 m above ground, got -0.5"),
        (dict(lon=0, lat=0, alt=0, time=float("nan")), r"time must be a finite number \[s\], got nan"),
        (dict(lon=0, lat=0, alt=0, time="2024-05-01T12:00:00Z"), r"time must be a finite number \[s\], got '2024-05-01T12:00:00Z'; ISO-8601 strings are not read"),
        (dict(lon="16.2", lat=0, alt=0), r"lon must be a finite number \[deg\], got '16.2'"),
        (dict(lon=0, lat=True, alt=0), r"lat must be a finite number \[deg\], got True"),
    ],
)
def test_waypoint_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Waypoint(**kwargs)


def test_waypoint_bounds_are_inclusive_and_values_become_floats():
    w = Waypoint(np.float64(-180), 90, np.int64(0), 3)
    assert (w.lon, w.lat, w.alt, w.time) == (-180.0, 90.0, 0.0, 3.0)
    assert all(type(v) is float for v in (w.lon, w.lat, w.alt, w.time))


def test_fewer_than_two_points():
    with pytest.raises(ValueError, match=r"points must hold at least two points \(take-off and landing\), got 1"):
        FlightPlan.from_points([wp(0, 0, 0)], 5.0)
    with pytest.raises(ValueError, match="got 0"):
        FlightPlan.from_points([], 5.0)
    with pytest.raises(ValueError, match=r"xy must have at least 2 vertices, got 1"):
        FlightPlan.from_vertices([[500_000.0, 6_500_000.0]], 32633, 50.0, 10.0)
    obj = {"type": "LineString", "coordinates": [[16.2, 58.6, 10.0]]}
    with pytest.raises(ValueError, match=r"at least two points \(take-off and landing\), got 1"):
        FlightPlan.from_geojson(obj, default_speed=5.0)


def test_points_must_be_waypoints():
    with pytest.raises(ValueError, match=r"takeoff must be a Waypoint, got \(0, 0, 0\)"):
        FlightPlan((0, 0, 0), [], wp(0, 0, 0), 1.0)
    with pytest.raises(ValueError, match=r"waypoints\[1\] must be a Waypoint, got \[1, 1, 1\]"):
        FlightPlan(wp(0, 0, 0), [wp(0, 0, 1), [1, 1, 1]], wp(0, 0, 0), 1.0)
    with pytest.raises(ValueError, match=r"landing must be a Waypoint, got None"):
        FlightPlan(wp(0, 0, 0), [], None, 1.0)
    with pytest.raises(ValueError, match=r"waypoints must be a sequence of Waypoint"):
        FlightPlan(wp(0, 0, 0), wp(0, 0, 1), wp(0, 0, 0), 1.0)


@pytest.mark.parametrize(
    "speeds, message",
    [
        (0.0, r"speeds must be a finite number > 0 \[m/s\], got 0.0"),
        (-3, r"speeds must be a finite number > 0 \[m/s\], got -3"),
        (float("inf"), r"speeds must be a finite number \[m/s\], got inf"),
        ([5.0, float("nan")], r"speeds\[1\] must be a finite number \[m/s\], got nan"),
        ([5.0, 0.0], r"speeds\[1\] must be a finite number > 0 \[m/s\], got 0.0"),
        ([5.0, 6.0, 7.0], r"speeds must hold one value per segment \(2\) or a single value, got 3 values"),
        ([], r"speeds must hold one value per segment \(2\) or a single value, got 0 values"),
        ("10", r"speeds must be a finite number \[m/s\], got '10'"),
    ],
)
def test_speed_validation(speeds, message):
    with pytest.raises(ValueError, match=message):
        FlightPlan(wp(0, 0, 0), [wp(0, 0.001, 10)], wp(0, 0.002, 0), speeds)


def test_one_speed_for_all_and_one_per_segment():
    a = FlightPlan(wp(0, 0, 0), [wp(0, 0.001, 10)], wp(0, 0.002, 0), 7)
    b = FlightPlan(wp(0, 0, 0), [wp(0, 0.001, 10)], wp(0, 0.002, 0), [7.0])
    c = FlightPlan(wp(0, 0, 0), [wp(0, 0.001, 10)], wp(0, 0.002, 0), np.array([7.0, 7.0]))
    assert a.speeds == b.speeds == c.speeds == (7.0, 7.0) and a == b == c


def test_time_validation():
    with pytest.raises(
        ValueError,
        match=r"times must be given for every point or for none: point 0 \(takeoff\) has a time but point 1 \(waypoints\[0\]\) has none",
    ):
        FlightPlan(wp(0, 0, 0, 0.0), [wp(0, 0.001, 10)], wp(0, 0.002, 0, 50.0), 5.0)
    with pytest.raises(
        ValueError,
        match=r"times must not decrease along the plan: point 2 \(landing\) is at 9.5 s, before point 1 \(waypoints\[0\]\) at 10.0 s",
    ):
        FlightPlan(wp(0, 0, 0, 0.0), [wp(0, 0.001, 10, 10.0)], wp(0, 0.002, 0, 9.5), 5.0)
    with pytest.raises(
        ValueError,
        match=r"point 0 \(takeoff\) and point 1 \(waypoints\[0\]\) are both at 0.0 s but 10.0 m apart; equal times are allowed only for a zero-length segment",
    ):
        FlightPlan(wp(0, 0, 0, 0.0), [wp(0, 0, 10, 0.0)], wp(0, 0.002, 0, 9.5), 5.0)


def test_name_and_vehicle_must_be_strings():
    with pytest.raises(ValueError, match=r"name must be a string or None, got 42"):
        FlightPlan(wp(0, 0, 0), [], wp(0, 0.001, 0), 5.0, name=42)
    with pytest.raises(ValueError, match=r"vehicle must be a string or None, got \['x'\]"):
        FlightPlan(wp(0, 0, 0), [], wp(0, 0.001, 0), 5.0, vehicle=["x"])


def test_plans_are_immutable():
    plan = FlightPlan(wp(0, 0, 0), [wp(0, 0.001, 10)], wp(0, 0.002, 0), 5.0)
    assert isinstance(plan.waypoints, tuple)
    with pytest.raises(AttributeError):
        plan.name = "x"


# --- GeoJSON round trips -------------------------------------------------------------------


def test_geojson_layout_and_schema():
    plan = FlightPlan(
        wp(16.2, 58.6, 0.0, 0.0), [wp(16.21, 58.6, 60.0, 30.0)], wp(16.22, 58.61, 0.0, 95.5), [4.0, 12.5],
        name="NKP-1", vehicle="DJI M300",
    )
    obj = plan.to_geojson()
    assert obj == {
        "type": "Feature",
        "geometry": {
            "type": "LineString",
            "coordinates": [[16.2, 58.6, 0.0], [16.21, 58.6, 60.0], [16.22, 58.61, 0.0]],
        },
        "properties": {
            "skyrisk": SCHEMA,
            "name": "NKP-1",
            "vehicle": "DJI M300",
            "speeds_m_s": [4.0, 12.5],
            "times_s": [0.0, 30.0, 95.5],
            "takeoff_time_s": 0.0,
            "landing_time_s": 95.5,
        },
    }
    untimed = FlightPlan(wp(16.2, 58.6, 0.0), [], wp(16.22, 58.61, 0.0), 4.0).to_geojson()["properties"]
    assert untimed["times_s"] is None and untimed["takeoff_time_s"] is None and untimed["landing_time_s"] is None
    assert untimed["name"] is None and untimed["vehicle"] is None


def test_round_trip_is_exact_on_random_plans(tmp_path):
    rng = np.random.default_rng(2022)
    for k in range(200):
        plan = random_plan(rng)
        # dict → plan
        assert_same_plan(plan, FlightPlan.from_geojson(plan.to_geojson()))
        # through JSON text, as the dashboard would store it
        text = json.dumps(plan.to_geojson())
        assert_same_plan(plan, FlightPlan.from_geojson(json.loads(text)))
        assert_same_plan(plan, FlightPlan.from_geojson(text.encode("utf-8")))
        # file → plan
        path = tmp_path / f"plan{k}.geojson"
        assert plan.write(path) == path
        back = FlightPlan.read(path)
        assert_same_plan(plan, back)
        assert same_segments(plan.segments(), back.segments())
        assert back.to_geojson() == plan.to_geojson()
        assert FlightPlan.from_geojson(str(path)) == plan


def test_round_trip_keeps_awkward_floats(tmp_path):
    plan = FlightPlan(  # awkward floats, physical speeds (issue 22: 0.01-200 m/s, implied ones too)
        wp(0.1 + 0.2, -0.0, 5e-324, 1e-300),
        [wp(0.1 + 0.2 + 1e-5, 1e-5, 123.456789012345678, 10 + 1 / 3)],
        wp(0.30003, -2e-5, 0.0, 20 + 2 / 3),
        [1 / 3, 0.01 + 2.0 ** -20],
        name="", vehicle="",
    )
    plan.write(tmp_path / "p.geojson")
    back = FlightPlan.read(tmp_path / "p.geojson")
    assert_same_plan(plan, back)
    assert math.copysign(1.0, back.takeoff.lat) == -1.0  # -0.0 survives


def test_read_accepts_ints_single_speed_and_absent_redundant_times():
    obj = {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": [0, 0]}, "properties": {}},
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [[16, 58, 0], [16, 59, 100]]},
                "properties": {"skyrisk": SCHEMA, "name": "a", "vehicle": None, "speeds_m_s": 12, "times_s": [0, 600]},
            },
        ],
    }
    plan = FlightPlan.from_geojson(obj)
    assert plan.speeds == (12.0,) and plan.landing.time == 600.0 and plan.name == "a"


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(skyrisk="flightplan/9"), r"properties.skyrisk is 'flightplan/9'; this version reads 'flightplan/1'"),
        (dict(speeds_m_s=[5.0]), None),  # a single speed in a list is fine
        (dict(speeds_m_s=[5.0, 6.0]), r"properties.speeds_m_s must hold one value per segment \(1\) or a single value, got 2 values"),
        (dict(speeds_m_s=[-1.0]), r"properties.speeds_m_s\[0\] must be a finite number > 0 \[m/s\], got -1.0"),
        (dict(times_s=[0.0]), r"properties.times_s must be null or one time per coordinate \(2\), got \[0.0\]"),
        (dict(times_s=[0.0, "12:00"]), r"properties.times_s\[1\]: time must be a finite number \[s\], got '12:00'"),
        (dict(times_s=[10.0, 5.0], takeoff_time_s=10.0, landing_time_s=5.0), r"times must not decrease along the plan"),
        (dict(takeoff_time_s=3.0), r"properties.takeoff_time_s is 3.0 but times_s gives 0.0; they must agree"),
        (dict(landing_time_s=None), r"properties.landing_time_s is None but times_s gives 60.0; they must agree"),
        (dict(name=7), r"name must be a string or None, got 7"),
    ],
)
def test_skyrisk_property_validation(change, message):
    plan = FlightPlan(wp(16.2, 58.6, 0.0, 0.0), [], wp(16.21, 58.6, 50.0, 60.0), 5.0)
    obj = plan.to_geojson()
    obj["properties"].update(change)
    if message is None:
        FlightPlan.from_geojson(obj)
        return
    with pytest.raises(ValueError, match=message):
        FlightPlan.from_geojson(obj)


def test_skyrisk_requires_keys_and_3d():
    obj = FlightPlan(wp(16.2, 58.6, 0.0), [], wp(16.21, 58.6, 50.0), 5.0).to_geojson()
    del obj["properties"]["times_s"]
    with pytest.raises(ValueError, match=r"properties.times_s is missing \(required by 'flightplan/1'\)"):
        FlightPlan.from_geojson(obj)
    obj = FlightPlan(wp(16.2, 58.6, 0.0), [], wp(16.21, 58.6, 50.0), 5.0).to_geojson()
    obj["geometry"]["coordinates"] = [c[:2] for c in obj["geometry"]["coordinates"]]
    with pytest.raises(ValueError, match=r"a 'flightplan/1' Feature must have \[lon, lat, alt\] positions"):
        FlightPlan.from_geojson(obj, default_altitude=10.0)


def test_bad_positions_name_the_coordinate():
    base = {"type": "LineString", "coordinates": [[16.2, 58.6, 0.0], [16.2, 95.0, 10.0]]}
    with pytest.raises(ValueError, match=r"GeoJSON: coordinates\[1\]: lat must lie in \[-90, 90\] deg, got 95.0"):
        FlightPlan.from_geojson(base, default_speed=5.0)
    base["coordinates"][1] = [16.2, 58.6, -1]
    with pytest.raises(ValueError, match=r"coordinates\[1\]: alt must be ≥ 0 m above ground, got -1"):
        FlightPlan.from_geojson(base, default_speed=5.0)
    base["coordinates"][1] = [16.2, 58.6, 1, 2]
    with pytest.raises(ValueError, match=r"coordinates\[1\] must be \[lon, lat\] or \[lon, lat, alt\], got \[16.2, 58.6, 1, 2\]"):
        FlightPlan.from_geojson(base, default_speed=5.0)
    base["coordinates"][1] = [16.2, 58.6]
    with pytest.raises(ValueError, match=r"coordinates must be all \[lon, lat\] or all \[lon, lat, alt\]"):
        FlightPlan.from_geojson(base, default_speed=5.0, default_altitude=3.0)
    base["coordinates"][1] = [16.2, None, 1.0]
    with pytest.raises(ValueError, match=r"coordinates\[1\]: lat must be a finite number \[deg\], got None"):
        FlightPlan.from_geojson(base, default_speed=5.0)


def test_not_a_flight_plan_geojson(tmp_path):
    with pytest.raises(ValueError, match=r"expected a LineString geometry, got 'Polygon'"):
        FlightPlan.from_geojson({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": []}})
    with pytest.raises(ValueError, match=r"expected exactly one LineString feature, found 0"):
        FlightPlan.from_geojson({"type": "FeatureCollection", "features": []})
    with pytest.raises(ValueError, match=r"expected a LineString geometry, Feature or FeatureCollection, got type 'Point'"):
        FlightPlan.from_geojson({"type": "Point", "coordinates": [0, 0]})
    with pytest.raises(ValueError, match=r"'crs' member declares EPSG:3006; reproject it, or build the plan with FlightPlan.from_vertices"):
        FlightPlan.from_geojson(
            {"type": "LineString", "coordinates": [[565_000, 6_495_000], [566_000, 6_495_000]],
             "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::3006"}}},
            default_altitude=50.0, default_speed=5.0,
        )
    with pytest.raises(ValueError, match=r"source must be a GeoJSON dict, a file path or the bytes of a file, got list"):
        FlightPlan.from_geojson([1, 2])
    with pytest.raises(ValueError, match=r"does not exist or is not a file"):
        FlightPlan.read(tmp_path / "missing.geojson")
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "LineString", "coordinates": [[0, 0, NaN], [1, 1, 1]]}')
    with pytest.raises(ValueError, match=r"is not valid JSON \(NaN is not a JSON number\)"):
        FlightPlan.read(bad, default_speed=5.0)
    bad.write_text("not json")
    with pytest.raises(ValueError, match=r"is not valid JSON"):
        FlightPlan.read(bad)
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError, match=r"is not UTF-8 text"):
        FlightPlan.read(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(ValueError, match=r"expected a GeoJSON object, got list"):
        FlightPlan.read(bad)
    with pytest.raises(ValueError, match=r"path must be a file path, got 3"):
        FlightPlan.read(3)


def _plan_text(speeds="5.0", times="null", alt="50.0", takeoff=None):
    """A skyrisk flight-plan file's text with the given JSON literals spliced in."""
    extra = "" if takeoff is None else f', "takeoff_time_s": {takeoff}'
    return ('{"type": "Feature", "geometry": {"type": "LineString", "coordinates": '
            f'[[16.2, 58.6, {alt}], [16.21, 58.6, 50.0]]}}, "properties": {{"skyrisk": "flightplan/1", '
            f'"speeds_m_s": {speeds}, "times_s": {times}{extra}}}}}')


@pytest.mark.parametrize(
    "text, match",
    [
        # issue 12, section 3: each of these was a traceback
        ('{"type": "FeatureCollection", "features": null}', r"a FeatureCollection needs a 'features' list"),
        ('{"type": "FeatureCollection", "features": 3}', r"a FeatureCollection needs a 'features' list"),
        ('{"type": "Feature", "geometry": "LineString"}', r"expected a LineString geometry, got the string 'LineString'"),
        (_plan_text(speeds="1" + "0" * 400), r"is not valid JSON \(the integer 10+… \(401 digits\) is beyond the float range"),
        (_plan_text(speeds="[" + "9" * 320 + "]"), r"is not valid JSON \(the integer 999999999999… is beyond the float range"),
        (_plan_text(alt="1" + "0" * 309), r"the integer 10+… is beyond the float range"),
        (_plan_text(times="[0, " + "1" * 5000 + "]"), r"the integer 111111111111… \(5000 digits\) is beyond the float range"),
        (_plan_text(times="[0, 1e400]"), r"the number 1e400 is beyond the float range"),
        (_plan_text(times="[0, 10]", takeoff="1" + "0" * 330), r"beyond the float range"),
        ("[" * 50_000 + "]" * 50_000, r"is not valid JSON that skyrisk reads \(arrays or objects nested too deeply\)"),
        ('{"type": "LineString", "coordinates": [[16.2, 58.6], [16.3, 58.6]], '
         '"crs": {"type": "name", "properties": {"name": "EPSG:99999"}}}',
         r"the 'crs' member declares \{'type': 'name', 'properties': \{'name': 'EPSG:99999'\}\}"),
        ('{"type": "LineString", "coordinates": [[16.2, 58.6], [16.3, 58.6]], "crs": 3006}',
         r"the 'crs' member declares 3006"),
    ],
)
def test_broken_files_raise_one_value_error_naming_file_and_member(tmp_path, text, match):
    path = tmp_path / "plan.geojson"
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        FlightPlan.read(path, default_altitude=50.0, default_speed=5.0)
    assert "plan.geojson" in str(info.value)
    with pytest.raises(ValueError, match=match):  # the same bytes uploaded
        FlightPlan.from_geojson(text.encode(), default_altitude=50.0, default_speed=5.0)


def test_numbers_beyond_the_float_range_in_a_parsed_plan():
    big = 10**400
    with pytest.raises(ValueError, match=r"lon must be a finite number \[deg\], got an integer beyond the float range"):
        Waypoint(big, 58.6, 0.0)
    with pytest.raises(ValueError, match=r"time must be a finite number \[s\], got an integer beyond the float range"):
        Waypoint(16.2, 58.6, 0.0, big)
    with pytest.raises(ValueError, match=r"speeds\[0\] must be a finite number \[m/s\], got an integer beyond"):
        FlightPlan(wp(16.2, 58.6, 0.0), [], wp(16.21, 58.6, 0.0), [big])
    doc = json.loads(_plan_text(times="[0, 10]"))
    doc["properties"]["takeoff_time_s"] = big  # a dict given directly: never parsed by the strict reader
    with pytest.raises(ValueError, match=r"properties.takeoff_time_s is 10+\.\.\. but times_s gives 0.0; they must agree"):
        FlightPlan.from_geojson(doc)


def test_size_limit(tmp_path):
    plan = FlightPlan(wp(16.2, 58.6, 0.0), [wp(16.21, 58.6, 80.0)] * 3, wp(16.22, 58.6, 0.0), 5.0)
    path = plan.write(tmp_path / "plan.geojson")
    size = path.stat().st_size
    assert FlightPlan.read(path, max_bytes=size) == plan
    with pytest.raises(ValueError, match=rf"is {size:,} bytes, more than max_bytes={size - 1:,}"):
        FlightPlan.read(path, max_bytes=size - 1)
    data = path.read_bytes()
    assert FlightPlan.from_geojson(memoryview(data), max_bytes=size) == plan
    with pytest.raises(ValueError, match=rf"the uploaded GeoJSON is {size:,} bytes, more than max_bytes=100"):
        FlightPlan.from_geojson(data, max_bytes=100)
    big = tmp_path / "big.geojson"
    big.write_bytes(b" " * (DEFAULT_MAX_BYTES + 1))
    with pytest.raises(ValueError, match=r"is 1,000,001 bytes, more than max_bytes=1,000,000"):
        FlightPlan.read(big)
    for bad in (0, -5, 1.5, True, "1000", None):
        with pytest.raises(ValueError, match=rf"max_bytes must be a positive integer number of bytes, got {bad!r}"):
            FlightPlan.read(path, max_bytes=bad)


# --- plain LineStrings ---------------------------------------------------------------------


def test_plain_2d_linestring_needs_default_altitude_and_speed():
    obj = {"type": "LineString", "coordinates": [[16.2, 58.6], [16.21, 58.6], [16.21, 58.61]]}
    with pytest.raises(ValueError, match=r"default_altitude: GeoJSON has 2-D \[lon, lat\] positions and no altitudes; pass default_altitude"):
        FlightPlan.from_geojson(obj, default_speed=5.0)
    with pytest.raises(ValueError, match=r"default_speed: GeoJSON is a plain LineString with no skyrisk speeds; pass default_speed"):
        FlightPlan.from_geojson(obj, default_altitude=60.0)
    with pytest.raises(ValueError, match=r"default_altitude: alt must be ≥ 0 m above ground, got -2"):
        FlightPlan.from_geojson(obj, default_altitude=-2, default_speed=5.0)
    with pytest.raises(ValueError, match=r"default_altitude must be a finite number \[m\], got 'high'"):
        FlightPlan.from_geojson(obj, default_altitude="high", default_speed=5.0)
    with pytest.raises(ValueError, match=r"GeoJSON: default_speed must be a finite number > 0 \[m/s\], got 0"):
        FlightPlan.from_geojson(obj, default_altitude=60.0, default_speed=0)
    plan = FlightPlan.from_geojson(obj, default_altitude=60.0, default_speed=8.0, name="drawn", vehicle="X8")
    assert [(p.lon, p.lat, p.alt, p.time) for p in plan.points] == [
        (16.2, 58.6, 60.0, None), (16.21, 58.6, 60.0, None), (16.21, 58.61, 60.0, None)
    ]
    assert plan.speeds == (8.0, 8.0) and plan.name == "drawn" and plan.vehicle == "X8"
    assert not plan.is_timed


def test_plain_3d_linestring_in_a_feature_and_a_file(tmp_path):
    feature = {
        "type": "Feature",
        "properties": {"name": "hand-drawn", "stroke": "#f00"},
        "geometry": {"type": "LineString", "coordinates": [[10.7, 59.9, 0], [10.71, 59.9, 40.5], [10.72, 59.91, 0]]},
    }
    plan = FlightPlan.from_geojson(feature, default_speed=6.0, default_altitude=999.0)  # altitude unused
    assert [p.alt for p in plan.points] == [0.0, 40.5, 0.0]
    assert plan.name == "hand-drawn" and plan.vehicle is None and plan.speeds == (6.0, 6.0)
    assert FlightPlan.from_geojson(feature, default_speed=6.0, name="override").name == "override"
    # A FeatureCollection with one LineString, from a file; writing it gives a skyrisk file.
    path = tmp_path / "drawn.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    read = FlightPlan.read(path, default_speed=6.0)
    assert read == plan
    assert FlightPlan.read(read.write(tmp_path / "out.geojson")) == plan


# --- metric vertices -----------------------------------------------------------------------


@pytest.mark.parametrize("epsg", [32633, 3006, 32756])
def test_from_vertices_to_metric_round_trip(epsg):
    rng = np.random.default_rng(epsg)
    centre = {32633: (565_000.0, 6_495_000.0), 3006: (565_000.0, 6_495_000.0), 32756: (333_000.0, 6_250_000.0)}[epsg]
    for _ in range(20):
        n = int(rng.integers(2, 15))
        xy = np.array(centre) + rng.uniform(-5_000, 5_000, (n, 2))
        alt = rng.uniform(0, 120, n)
        speed = rng.uniform(2, 30, n - 1)
        # times at 2-30 m/s over each segment (issue 22: every implied speed lies in 0.01-200 m/s)
        seconds = np.hypot(np.hypot(*np.diff(xy, axis=0).T), np.diff(alt)) / rng.uniform(2, 30, n - 1)
        times = np.concatenate([[0.0], np.cumsum(seconds)]) if rng.random() < 0.5 else None
        plan = FlightPlan.from_vertices(xy, epsg, alt, speed, times=times, name="route", vehicle="v")
        m = plan.to_metric(epsg)
        assert isinstance(m, MetricPlan) and m.epsg == epsg
        assert m.xy.shape == (n, 2) and m.altitude.shape == (n,)
        assert np.abs(m.xy - xy).max() < 1e-6
        assert m.altitude.tolist() == alt.tolist()
        assert plan.speeds == tuple(speed.tolist())
        assert [p.time for p in plan.points] == ([None] * n if times is None else times.tolist())
        assert plan.name == "route" and plan.vehicle == "v"


def test_from_vertices_scalars_and_default_utm():
    xy = [[565_000.0, 6_495_000.0], [566_000.0, 6_495_000.0], [566_000.0, 6_496_000.0]]
    plan = FlightPlan.from_vertices(xy, 32633, 50.0, 10.0)
    assert [p.alt for p in plan.points] == [50.0] * 3 and plan.speeds == (10.0, 10.0)
    xy_m, alt, epsg = plan.to_metric()  # Norrköping lies in UTM zone 33N
    assert epsg == 32633 and np.abs(xy_m - np.array(xy)).max() < 1e-6 and alt.tolist() == [50.0] * 3
    # In the same UTM zone the projected lengths differ from the geodesic ones by the scale
    # factor only (≈ 0.9996 near the central meridian, 15°E).
    s0, s1 = plan.segments()
    assert s0.length_m == pytest.approx(1000.0, rel=2e-3) and s0.heading_deg == pytest.approx(90.0, abs=1.5)
    assert s1.heading_deg == pytest.approx(0.0, abs=1.5) or s1.heading_deg == pytest.approx(360.0, abs=1.5)


def test_from_vertices_validation():
    xy = [[565_000.0, 6_495_000.0], [566_000.0, 6_495_000.0]]
    with pytest.raises(ValueError, match=r"epsg must be the EPSG code of the projected metric CRS of xy, got None"):
        FlightPlan.from_vertices(xy, None, 50.0, 10.0)
    with pytest.raises(ValueError, match=r"crs must be a projected CRS in metres; EPSG:4326"):
        FlightPlan.from_vertices(xy, 4326, 50.0, 10.0)
    with pytest.raises(ValueError, match=r"xy must be an \(n, 2\) array"):
        FlightPlan.from_vertices([1.0, 2.0], 32633, 50.0, 10.0)
    with pytest.raises(ValueError, match=r"xy must have finite coordinates; vertex 1 is \[nan, 1.0\]"):
        FlightPlan.from_vertices([[0.0, 0.0], [float("nan"), 1.0]], 32633, 50.0, 10.0)
    with pytest.raises(ValueError, match=r"altitude must be one number or one per vertex \(2\), got shape \(3,\)"):
        FlightPlan.from_vertices(xy, 32633, [1.0, 2.0, 3.0], 10.0)
    with pytest.raises(ValueError, match=r"altitude: vertex 1: alt must be ≥ 0 m above ground, got -1.0"):
        FlightPlan.from_vertices(xy, 32633, [1.0, -1.0], 10.0)
    with pytest.raises(ValueError, match=r"times must hold one time per vertex \(2\) or be None, got shape \(1,\)"):
        FlightPlan.from_vertices(xy, 32633, 1.0, 10.0, times=[0.0])
    with pytest.raises(ValueError, match=r"times must not decrease"):
        FlightPlan.from_vertices(xy, 32633, 1.0, 10.0, times=[5.0, 0.0])
    with pytest.raises(ValueError, match=r"speeds must hold one value per segment \(1\) or a single value, got 2 values"):
        FlightPlan.from_vertices(xy, 32633, 1.0, [10.0, 11.0])


def test_to_metric_validation():
    polar = FlightPlan(wp(10.0, 85.0, 0.0), [], wp(10.0, 85.01, 0.0), 5.0)
    with pytest.raises(ValueError, match=r"epsg: no default UTM zone for the take-off point .*; pass epsg"):
        polar.to_metric()
    xy, _, epsg = polar.to_metric(5041)  # UPS North works
    assert epsg == 5041 and np.isfinite(xy).all()
    # NSIDC's polar stereographic is true to scale at 70° N only: 2.8 % off at 85° N
    with pytest.raises(ValueError, match=r"epsg: crs: EPSG:3413 .* is not true to scale where the flight plan lies: "
                                         r"its point scale .* is 0.9717.*; pass epsg=5041 \(WGS 84 / UPS North\)"):
        polar.to_metric(3413)
    with pytest.raises(ValueError, match=r"EPSG:3857 \(WGS 84 / Pseudo-Mercator\) is Web Mercator"):
        FlightPlan(wp(18.0, 59.3, 0.0), [], wp(18.01, 59.3, 0.0), 5.0).to_metric(3857)
    with pytest.raises(ValueError, match=r"crs must be a projected CRS in metres; EPSG:4326"):
        polar.to_metric(4326)
