"""Airport zones, runways, air risk near airports and TFRs (Su et al. 2022, Eq. 29–32), by hand."""

from __future__ import annotations

import math

import numpy as np
import pyproj
import pytest
from scipy.integrate import quad
from shapely.geometry import LineString, Point, Polygon

import skyrisk.models.airspace.runways as runways_module
from skyrisk.geometry import rectangle_corners
from skyrisk.models import (
    AIRCRAFT_DENSITY,
    AIRPORT_ZONE_DIMENSIONS,
    AirportZones,
    Runway,
    TemporaryFlightRestriction,
    Zone,
    air_risk,
    airport_zones,
    circle_overlap_area,
    closing_speed,
    collision_energy,
    fatality_probability,
    get_vehicle,
    impact_radius,
    runway_zones,
    runways_for,
    segment_rectangle,
    segment_zone_overlap,
    tfr_for_emergency,
    tfr_risk,
)

L, W = 2000.0, 45.0  # a runway from (0, 0) to (L, 0), width W [m]
H0 = W / 2 + 50.0  # half-width of the restricted zone [m]
GEOD = pyproj.Geod(ellps="WGS84")


@pytest.fixture(scope="module")
def zones():
    return runway_zones((0.0, 0.0), (L, 0.0), W)


def _width_at(geom, x):
    """Extent across the axis of ``geom`` on the vertical line at ``x`` [m]."""
    return geom.intersection(LineString([(x, -1e6), (x, 1e6)])).length


def _part_beyond(multi, x_sign):
    parts = [p for p in multi.geoms if np.sign(p.centroid.x - L / 2) == x_sign]
    assert len(parts) == 1
    return parts[0]


# --- zone geometry of a known runway ----------------------------------------------------------


def test_zone_names_order_and_altitude_ranges(zones):
    assert zones.names == ("runway_restricted", "altitude_60m", "altitude_150m", "enhanced_warning", "warning")
    assert zones["runway_restricted"].altitude_range == (0.0, math.inf)
    assert zones["altitude_60m"].altitude_range == (60.0, math.inf)
    assert zones["altitude_150m"].altitude_range == (150.0, math.inf)
    assert zones["enhanced_warning"].altitude_range == (0.0, math.inf)
    assert zones["warning"].altitude_range == (0.0, math.inf)
    assert zones.epsg is None and len(zones) == 5
    assert set(AIRCRAFT_DENSITY) == set(zones.names)
    with pytest.raises(KeyError, match="no zone 'nope'"):
        zones["nope"]


def test_restricted_zone_is_runway_widened_by_50m(zones):
    z = zones["runway_restricted"].polygon
    assert z.area == pytest.approx(L * (W + 2 * 50.0), rel=1e-12)  # 2000 × 145 = 290,000 m²
    assert z.bounds == pytest.approx((0.0, -H0, L, H0), abs=1e-9)


@pytest.mark.parametrize("name, angle", [("altitude_60m", 9.0), ("altitude_150m", 15.0)])
def test_altitude_trapezoids_by_hand(zones, name, angle):
    multi = zones[name].polygon
    assert len(multi.geoms) == 2
    h1 = H0 + L * math.tan(math.radians(angle))  # half-width one runway length past the end
    for sign, x_end, x_far in ((1, L, 2 * L), (-1, 0.0, -L)):
        trap = _part_beyond(multi, sign)
        # widths: the restricted zone's at the runway end, widened by 2·s·tan θ at distance s
        assert _width_at(trap, x_end + sign * 1e-6) == pytest.approx(2 * H0, rel=1e-6)
        assert _width_at(trap, x_end + sign * L / 2) == pytest.approx(2 * (H0 + L / 2 * math.tan(math.radians(angle))), rel=1e-12)
        assert _width_at(trap, x_far - sign * 1e-6) == pytest.approx(2 * h1, rel=1e-6)
        assert trap.area == pytest.approx(L * (H0 + h1), rel=1e-12)  # (2·H0 + 2·h1)/2 · L
        xs = sorted({round(x, 6) for x, _ in trap.exterior.coords})
        assert xs == sorted([round(x_end, 6), round(x_far, 6)])
        # the angle of each long edge with the axis, from its end points
        for y_sign in (1, -1):
            near = (x_end, y_sign * H0)
            far = (x_far, y_sign * h1)
            assert any(np.allclose(c, near) for c in trap.exterior.coords)
            assert any(np.allclose(c, far) for c in trap.exterior.coords)
            edge = math.degrees(math.atan2(abs(far[1] - near[1]), abs(far[0] - near[0])))
            assert edge == pytest.approx(angle, abs=1e-12)
    # 60 m: 2000·(72.5 + 389.25) = 923,501 m² per end (tan 9° = 0.158384)
    if angle == 9.0:
        assert multi.area == pytest.approx(2 * L * (2 * H0 + L * 0.15838444032453627), rel=1e-12)


def test_trapezoids_nest_and_meet_the_restricted_zone(zones):
    inner, outer = zones["altitude_60m"].polygon, zones["altitude_150m"].polygon
    assert outer.buffer(1e-6).contains(inner)
    assert inner.intersection(zones["runway_restricted"].polygon).area == pytest.approx(0.0, abs=1e-6)
    # they share the restricted zone's short edges
    assert inner.intersection(zones["runway_restricted"].polygon).length == pytest.approx(4 * H0, rel=1e-9)


def test_warning_circles(zones):
    r_ew, r_w = AIRPORT_ZONE_DIMENSIONS["enhanced_warning_radius_m"], AIRPORT_ZONE_DIMENSIONS["warning_radius_m"]
    assert (r_ew, r_w) == (4630.0, 9260.0)
    for name, r in (("enhanced_warning", r_ew), ("warning", r_w)):
        c = zones[name].polygon
        assert c.centroid.coords[0] == pytest.approx((L / 2, 0.0), abs=1e-6)
        assert c.area == pytest.approx(math.pi * r * r, rel=2e-4)  # 64 segments per quarter
        assert c.area < math.pi * r * r
    fine = runway_zones((0, 0), (L, 0), W, quad_segs=1024)
    assert fine["warning"].polygon.area == pytest.approx(math.pi * r_w**2, rel=1e-6)


def test_rotated_runway_keeps_areas_and_angles():
    theta = math.radians(37.0)
    u = np.array([math.cos(theta), math.sin(theta)])
    a = np.array([500.0, -300.0])
    z = runway_zones(a, a + L * u, W)
    ref = runway_zones((0, 0), (L, 0), W)
    for name in z.names:
        assert z[name].area_m2 == pytest.approx(ref[name].area_m2, rel=1e-9)
    # the long edges of the 15° trapezoid beyond b, measured against the runway axis
    b = a + L * u
    trap = [p for p in z["altitude_150m"].polygon.geoms if np.dot(np.array(p.centroid.coords[0]) - b, u) > 0][0]
    pts = np.array(trap.exterior.coords[:-1]) - b
    along, across = pts @ u, pts @ np.array([-u[1], u[0]])
    near = np.abs(along) < 1e-6
    far = ~near
    spread = (np.abs(across[far]).max() - np.abs(across[near]).max()) / along[far].max()
    assert math.degrees(math.atan(spread)) == pytest.approx(15.0, abs=1e-9)


def test_dimension_overrides():
    z = runway_zones(
        (0, 0), (L, 0), W,
        restricted_margin_m=50 - W / 2,  # the centre-line reading: 50 m either side of the axis
        restricted_end_margin_m=60.0,
        altitude_zones=((30.0, 5.0),),
        altitude_zone_length_m=500.0,
        warning_radius_m=8000.0,
        ceiling_m=300.0,
    )
    assert z.names == ("runway_restricted", "altitude_30m", "enhanced_warning", "warning")
    assert z["runway_restricted"].polygon.bounds == pytest.approx((-60.0, -50.0, L + 60.0, 50.0))
    trap = _part_beyond(z["altitude_30m"].polygon, 1)
    assert trap.bounds[0] == pytest.approx(L + 60.0) and trap.bounds[2] == pytest.approx(L + 560.0)
    assert all(zone.ceiling_m == 300.0 for zone in z)
    with pytest.raises(ValueError, match="unknown zone dimension"):
        runway_zones((0, 0), (L, 0), W, warning_radius=1.0)


# --- runways from OurAirports ------------------------------------------------------------------


def test_runways_for_essp():
    rws = runways_for("ESSP")
    assert [r.name for r in rws] == ["09/27", "11/29"]
    main, grass = rws
    assert main.width_m == pytest.approx(148 * 0.3048, abs=1e-9) == pytest.approx(45.11, abs=0.01)
    assert main.surface == "ASP" and grass.surface == "GRS"
    assert main.published_length_m == pytest.approx(7228 * 0.3048)
    _, _, dist = GEOD.inv(main.le_lon, main.le_lat, main.he_lon, main.he_lat)
    assert dist == pytest.approx(7228 * 0.3048, rel=0.03)
    assert main.length_m == pytest.approx(dist, rel=1e-12)
    assert main.le_elevation_m == pytest.approx(13 * 0.3048)
    lon, lat = main.midpoint
    assert (lat, lon) == pytest.approx((58.586, 16.25), abs=0.005)
    assert [r.name for r in runways_for("  essp ")] == ["09/27", "11/29"]


def test_essp_zones_lie_around_the_airport():
    z = airport_zones("ESSP")
    assert z.epsg == 32633 and z.airport == "ESSP" and z.runways == ("09/27", "11/29")
    for name in z.names:
        c = z.lonlat(name).centroid
        assert (c.y, c.x) == pytest.approx((58.586, 16.25), abs=0.01)
    assert z.lonlat("warning").contains(Point(16.250601, 58.5863))  # OurAirports' reference point
    # the restricted zone of 09/27 alone: ≈ 2204 m × (45.11 + 100) m, within the UTM scale error
    main = airport_zones(runways_for("ESSP")[0])
    expected = runways_for("ESSP")[0].length_m * (148 * 0.3048 + 100.0)
    assert main["runway_restricted"].area_m2 == pytest.approx(expected, rel=2e-3)
    # both runways: the union is larger
    assert z["runway_restricted"].area_m2 > main["runway_restricted"].area_m2


def test_runways_for_errors():
    with pytest.raises(ValueError, match="'XXXX' was not found in OurAirports' runways table"):
        runways_for("XXXX")
    with pytest.raises(ValueError, match="not found.*'ESSP'"):
        runways_for("NRK")  # Norrköping's IATA code
    with pytest.raises(ValueError, match="non-empty string"):
        runways_for("")
    with pytest.raises(ValueError, match="non-empty string"):
        runways_for(None)


def _row(**changes):
    row = dict(
        airport_ident="ZZZZ", length_ft="3000", width_ft="100", surface="ASP", closed="0",
        le_ident="01", le_latitude_deg="10.0", le_longitude_deg="20.0", le_elevation_ft="",
        he_ident="19", he_latitude_deg="10.008", he_longitude_deg="20.0", he_elevation_ft="",
    )
    row.update(changes)
    return row


def test_runways_for_skips_closed_and_incomplete_rows(monkeypatch):
    rows = [
        _row(le_ident="01"),
        _row(le_ident="02", closed="1"),
        _row(le_ident="03", he_latitude_deg=""),
        _row(le_ident="04", width_ft=""),
        _row(le_ident="05", he_latitude_deg="10.0"),  # both ends at one point
    ]
    monkeypatch.setattr(runways_module, "_runway_rows", lambda: {"ZZZZ": rows})
    assert [r.le_ident for r in runways_for("ZZZZ")] == ["01"]
    both = runways_for("ZZZZ", default_width_m=30.0)
    assert [r.le_ident for r in both] == ["01", "04"] and both[1].width_m == 30.0
    assert both[0].width_m == pytest.approx(30.48)
    monkeypatch.setattr(runways_module, "_runway_rows", lambda: {"ZZZZ": rows[1:]})
    with pytest.raises(ValueError, match="none of its 4 runways.*1 closed.*default_width_m"):
        runways_for("ZZZZ")


def test_runway_validation():
    good = dict(airport_ident="X", le_ident="09", he_ident="27", le_lon=16.0, le_lat=58.0, he_lon=16.03, he_lat=58.0, width_m=40.0)
    Runway(**good)
    for change, pattern in (
        ({"width_m": -1.0}, "width_m must be a finite number > 0"),
        ({"width_m": 0.0}, "width_m"),
        ({"le_lat": 95.0}, r"le end must lie in"),
        ({"he_lon": 16.0}, "ends coincide"),
        ({"le_ident": ""}, "le_ident must be a non-empty string"),
    ):
        with pytest.raises(ValueError, match=pattern):
            Runway(**{**good, **change})


# --- altitude gating and overlaps --------------------------------------------------------------


def test_segment_rectangle_matches_core_geometry():
    rect = segment_rectangle((10.0, 20.0), (110.0, 70.0), 15.0)
    corners = rectangle_corners((10.0, 20.0), (110.0, 70.0), 15.0)
    assert np.allclose(np.array(rect.exterior.coords[:-1]), corners)
    assert rect.area == pytest.approx(2 * 15.0 * math.hypot(100.0, 50.0))
    with pytest.raises(ValueError, match="must differ"):
        segment_rectangle((0, 0), (0, 0), 5.0)
    with pytest.raises(ValueError, match="half_width"):
        segment_rectangle((0, 0), (1, 0), -5.0)


def test_altitude_gating(zones):
    seg = segment_rectangle((L + 200.0, 0.0), (L + 400.0, 0.0), 10.0)  # inside the 9° trapezoid
    z60, z150 = zones["altitude_60m"], zones["altitude_150m"]
    assert segment_zone_overlap(seg, 59.9, z60) == 0.0
    assert segment_zone_overlap(seg, 60.0, z60) == pytest.approx(4000.0)  # floor included
    assert segment_zone_overlap(seg, 120.0, z60) == pytest.approx(4000.0)
    assert segment_zone_overlap(seg, 120.0, z150) == 0.0
    assert segment_zone_overlap(seg, 150.0, z150) == pytest.approx(4000.0)
    capped = runway_zones((0, 0), (L, 0), W, ceiling_m=300.0)
    for zone in capped:
        assert segment_zone_overlap(seg, 300.5, zone) == 0.0  # above every ceiling
    assert segment_zone_overlap(seg, 300.0, capped["altitude_60m"]) == pytest.approx(4000.0)
    r = air_risk(seg, 300.5, capped, "delivery_drone")
    assert r.risk_per_flight_hour == 0.0 and r.zone_areas_m2 == {}
    # a custom zone with a floor and a ceiling
    band = Zone("band", Point(0, 0).buffer(1e4), 100.0, 200.0)
    assert [band.covers_altitude(h) for h in (99.0, 100.0, 200.0, 201.0)] == [False, True, True, False]


def test_air_risk_priority_splits_overlapping_zones(zones):
    seg = segment_rectangle((L - 100.0, 0.0), (L + 300.0, 0.0), 20.0)  # runway end into approach
    low = air_risk(seg, 30.0, zones, "delivery_drone")
    assert low.zone_areas_m2 == pytest.approx({"runway_restricted": 4000.0, "enhanced_warning": 12000.0})
    high = air_risk(seg, 100.0, zones, "delivery_drone")
    assert high.zone_areas_m2 == pytest.approx({"runway_restricted": 4000.0, "altitude_60m": 12000.0})
    assert sum(high.zone_areas_m2.values()) == pytest.approx(seg.area)
    assert high.aircraft_exposed == pytest.approx(4000 * 1e-6 + 12000 * 1e-7)


def test_air_risk_by_hand(zones):
    drone = get_vehicle("delivery_drone")
    seg = segment_rectangle((L + 200.0, -5.0), (L + 400.0, -5.0), 10.0)
    r = air_risk(seg, 80.0, zones, drone, duration_s=200 / drone.cruise_speed)
    energy = 0.5 * drone.mass * (drone.cruise_speed + 72.0) ** 2  # Eq. 31, head-on
    p_f = fatality_probability(energy, 0.5)
    n = AIRCRAFT_DENSITY["altitude_60m"] * 4000.0
    assert r.impact_energy_j == pytest.approx(energy, rel=1e-12)
    assert r.fatality_probability == pytest.approx(p_f, rel=1e-12)
    assert r.aircraft_exposed == pytest.approx(n, rel=1e-12)
    assert r.crash_rate_per_hour == 1e-3
    assert r.risk_per_flight_hour == pytest.approx(1e-3 * n * p_f, rel=1e-12)
    assert r.risk_per_flight == pytest.approx(r.risk_per_flight_hour * 200 / drone.cruise_speed / 3600, rel=1e-12)
    assert air_risk(seg, 80.0, zones, drone).risk_per_flight is None
    four = air_risk(seg, 80.0, zones, drone, occupants=4.0, crash_rate=1e-4)
    assert four.risk_per_flight_hour == pytest.approx(0.4 * r.risk_per_flight_hour, rel=1e-12)


def test_air_risk_monotone_in_density_and_zero_outside(zones):
    seg = segment_rectangle((L + 200.0, 0.0), (L + 400.0, 0.0), 10.0)
    rho = np.logspace(-9, -5, 9)
    risks = [air_risk(seg, 80.0, zones, "delivery_drone", aircraft_density={"altitude_60m": v}).risk_per_flight_hour for v in rho]
    assert np.all(np.diff(risks) > 0)
    assert np.allclose(np.array(risks) / rho, risks[0] / rho[0], rtol=1e-12)  # linear in ρ (Eq. 30)
    assert air_risk(seg, 80.0, zones, "delivery_drone", aircraft_density={"altitude_60m": 0.0}).risk_per_flight_hour == 0.0
    far = segment_rectangle((50_000.0, 0.0), (50_200.0, 0.0), 10.0)
    out = air_risk(far, 80.0, zones, "delivery_drone")
    assert out.risk_per_flight_hour == 0.0 and out.aircraft_exposed == 0.0
    assert all(a == 0.0 for a in out.zone_areas_m2.values())


def test_air_risk_errors(zones):
    seg = segment_rectangle((L + 200.0, 0.0), (L + 400.0, 0.0), 10.0)
    custom = runway_zones((0, 0), (L, 0), W, altitude_zones=((40.0, 9.0),))
    with pytest.raises(ValueError, match="no value for zone 'altitude_40m'"):
        air_risk(seg, 80.0, custom, "delivery_drone")
    with pytest.raises(ValueError, match="altitude must be a finite number ≥ 0"):
        air_risk(seg, -1.0, zones, "delivery_drone")
    with pytest.raises(ValueError, match="altitude"):
        segment_zone_overlap(seg, float("nan"), zones["warning"])
    with pytest.raises(ValueError, match=r"aircraft_density\['enhanced_warning'\] must be a finite number ≥ 0"):
        air_risk(seg, 10.0, zones, "delivery_drone", aircraft_density={"enhanced_warning": -1e-9})
    with pytest.raises(ValueError, match="segment_polygon must be a shapely Polygon"):
        air_risk(LineString([(0, 0), (1, 1)]), 10.0, zones, "delivery_drone")
    with pytest.raises(ValueError, match="vehicle must be one of"):
        air_risk(seg, 10.0, zones, "no_such_drone")


def test_closing_speed_and_energy():
    assert closing_speed(10.0, 70.0) == 80.0  # head-on, Eq. 31
    assert closing_speed(10.0, 70.0, 0.0) == 60.0
    assert closing_speed(30.0, 40.0, 90.0) == pytest.approx(50.0, rel=1e-15)
    assert collision_energy(2.0, 10.0, 70.0) == 0.5 * 2.0 * 80.0**2
    with pytest.raises(ValueError, match="encounter_angle_deg"):
        closing_speed(1.0, 1.0, 200.0)
    with pytest.raises(ValueError, match="aircraft_speed"):
        closing_speed(1.0, -1.0)
    with pytest.raises(ValueError, match="mass"):
        collision_energy(0.0, 1.0, 1.0)


# --- circle overlap (lens) ---------------------------------------------------------------------


def _acos_lens(r1, r2, d):
    """The textbook form, for comparison away from thin lenses."""
    return (
        r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
        + r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
        - 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))
    )


def _quad_lens(r1, r2, d):
    """∫ of the lens's extent across the line of centres, along it (scipy quad): the part left of
    the common chord (at x1) is bounded by circle 2, the part right of it by circle 1."""
    x1 = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    # the square-root zeros at the ends go into quad's algebraic weights (x − a)^α (b − x)^β
    left = quad(lambda x: 2 * math.sqrt(d + r2 - x), d - r2, x1, weight="alg", wvar=(0.5, 0.0), epsabs=0, epsrel=1e-10)[0]
    right = quad(lambda x: 2 * math.sqrt(r1 + x), x1, r1, weight="alg", wvar=(0.0, 0.5), epsabs=0, epsrel=1e-10)[0]
    return left + right


def test_lens_special_cases():
    r = 7.0
    assert circle_overlap_area(r, r, r) == pytest.approx(r * r * (2 * math.pi / 3 - math.sqrt(3) / 2), rel=1e-14)
    assert circle_overlap_area(r, r, 0.0) == pytest.approx(math.pi * r * r, rel=1e-15)
    assert circle_overlap_area(3.0, 5.0, 1.0) == pytest.approx(9 * math.pi, rel=1e-15)  # contained
    assert circle_overlap_area(3.0, 5.0, 2.0) == pytest.approx(9 * math.pi, rel=1e-15)  # touching inside
    assert circle_overlap_area(3.0, 5.0, 8.0) == 0.0  # touching outside
    assert circle_overlap_area(3.0, 5.0, 20.0) == 0.0  # apart
    assert circle_overlap_area(0.0, 5.0, 1.0) == 0.0
    assert circle_overlap_area(4.0, 6.0, 5.0) == pytest.approx(circle_overlap_area(6.0, 4.0, 5.0), rel=1e-14)
    got = circle_overlap_area([3.0, 3.0, 3.0], 5.0, np.array([[1.0], [5.0], [9.0]]))
    assert got.shape == (3, 3) and got[0, 0] == pytest.approx(9 * math.pi) and np.all(got[2] == 0.0)


def test_lens_continuous_at_tangencies():
    r1, r2 = 3.0, 5.0
    eps = 1e-9
    assert circle_overlap_area(r1, r2, 2.0 + eps) == pytest.approx(9 * math.pi, rel=1e-8)
    assert circle_overlap_area(r1, r2, 8.0 - eps) < 1e-11
    d = np.linspace(0.0, 9.0, 2001)
    a = circle_overlap_area(r1, r2, d)
    assert np.all(np.diff(a) <= 1e-12)  # non-increasing in the distance


def test_lens_against_acos_and_quadrature():
    rng = np.random.default_rng(20220925)
    for _ in range(200):
        r1, r2 = rng.uniform(0.1, 500.0, 2)
        d = rng.uniform(abs(r1 - r2), r1 + r2)
        got = circle_overlap_area(r1, r2, d)
        if got > 1e-3 * math.pi * min(r1, r2) ** 2:
            assert got == pytest.approx(_acos_lens(r1, r2, d), rel=1e-9)
        assert got == pytest.approx(_quad_lens(r1, r2, d), rel=1e-9, abs=1e-12 * min(r1, r2) ** 2)
    # thin lenses keep their digits (the acos form loses them all by δ = 1e-8)
    r1, r2 = 40.0, 90.0
    for delta in (1e-3, 1e-6):
        assert circle_overlap_area(r1, r2, r1 + r2 - delta) == pytest.approx(_quad_lens(r1, r2, r1 + r2 - delta), rel=1e-9)
    # thinner, against the two-parabola limit (4/3)·δ·sqrt(2ρδ), 1/ρ = 1/r1 + 1/r2, exact to O(δ/ρ)
    rho = r1 * r2 / (r1 + r2)
    for delta in (1e-8, 1e-10, 1e-12):
        d = r1 + r2 - delta
        delta = (r1 + r2) - d  # the penetration the function sees (exact: Sterbenz)
        assert circle_overlap_area(r1, r2, d) == pytest.approx(4 / 3 * delta * math.sqrt(2 * rho * delta), rel=1e-6)


def test_lens_against_shapely_buffers():
    rng = np.random.default_rng(7)
    q = 4096  # 16384 vertices per circle
    cases = [(3.0, 5.0, 1.0), (5.0, 3.0, 0.0), (10.0, 2.0, 7.9), (3.0, 5.0, 8.5), (1.0, 1.0, 5.0)]
    for _ in range(120):
        r1, r2 = rng.uniform(0.5, 200.0, 2)
        cases.append((r1, r2, rng.uniform(0.0, 1.3 * (r1 + r2))))
    kinds = set()
    for r1, r2, d in cases:
        exact = circle_overlap_area(r1, r2, d)
        shp = Point(0.0, 0.0).buffer(r1, quad_segs=q).intersection(Point(d, 0.0).buffer(r2, quad_segs=q)).area
        small = math.pi * min(r1, r2) ** 2
        kinds.add("inside" if d <= abs(r1 - r2) else "apart" if d >= r1 + r2 else "lens")
        if d >= r1 + r2:
            assert exact == 0.0 and shp == 0.0
        elif exact > 1e-3 * small:
            assert shp == pytest.approx(exact, rel=1e-5)
        else:  # thin lens: the polygons' chords dominate, compare against the small circle
            assert abs(shp - exact) <= 1e-6 * small
    assert kinds == {"inside", "apart", "lens"}


def test_lens_errors():
    with pytest.raises(ValueError, match="r1 must be finite and ≥ 0"):
        circle_overlap_area(-1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="r2"):
        circle_overlap_area(1.0, float("inf"), 1.0)
    with pytest.raises(ValueError, match="d must be finite"):
        circle_overlap_area(1.0, 2.0, -0.5)


# --- temporary flight restrictions ([1] Eq. 32) ------------------------------------------------


def test_tfr_for_emergency_uses_threat_distance():
    t = tfr_for_emergency(1000.0, 2000.0, "air_taxi", 300.0)
    taxi = get_vehicle("air_taxi")
    assert t.radius_m == pytest.approx(impact_radius(taxi, 300.0), rel=1e-15)
    assert (t.floor_m, t.ceiling_m) == (0.0, 300.0)
    assert t.aircraft_speed_m_s == taxi.cruise_speed
    windy = tfr_for_emergency(0.0, 0.0, "air_taxi", 300.0, wind_speed=8.0)
    assert windy.radius_m > t.radius_m
    ll = TemporaryFlightRestriction.from_lonlat(16.25, 58.586, 500.0)
    assert ll.epsg == 32633
    x, y = pyproj.Transformer.from_crs(4326, 32633, always_xy=True).transform(16.25, 58.586)
    assert (ll.x, ll.y) == pytest.approx((x, y))


def test_tfr_risk_by_hand():
    drone = get_vehicle("delivery_drone")
    tfr = TemporaryFlightRestriction(0.0, 0.0, 300.0, 0.0, 400.0, aircraft_speed_m_s=30.0)
    r = tfr_risk((100.0, 0.0, 250.0), 50.0, tfr, drone, duration_s=60.0)
    s = circle_overlap_area(250.0, 300.0, 100.0)
    p_impact = s / (math.pi * 300.0**2)  # default C_linear = 1/(π·r²)
    p_f = fatality_probability(0.5 * drone.mass * (drone.cruise_speed + 30.0) ** 2, 0.5)
    assert r.overlap_area_m2 == pytest.approx(s, rel=1e-15)
    assert r.impact_probability == pytest.approx(p_impact, rel=1e-14)
    assert r.risk_per_flight_hour == pytest.approx(1e-3 * p_impact * p_f, rel=1e-12)
    assert r.risk_per_flight == pytest.approx(r.risk_per_flight_hour / 60.0, rel=1e-12)
    c = tfr_risk((100.0, 0.0, 250.0), 50.0, tfr, drone, c_linear=1e-6)
    assert c.impact_probability == pytest.approx(1e-6 * s, rel=1e-14)
    clipped = tfr_risk((100.0, 0.0, 250.0), 50.0, tfr, drone, c_linear=1.0)
    assert clipped.impact_probability == 1.0
    whole = tfr_risk((0.0, 0.0, 1000.0), 50.0, tfr, drone)  # the TFR inside the area
    assert whole.impact_probability == pytest.approx(1.0, rel=1e-15)


def test_tfr_risk_polygon_matches_circle():
    tfr = TemporaryFlightRestriction(0.0, 0.0, 300.0)
    disc = Point(150.0, 40.0).buffer(120.0, quad_segs=1024)
    poly = tfr_risk(disc, 50.0, tfr, "delivery_drone", quad_segs=1024)
    exact = tfr_risk((150.0, 40.0, 120.0), 50.0, tfr, "delivery_drone")
    assert poly.overlap_area_m2 == pytest.approx(exact.overlap_area_m2, rel=1e-5)
    rect = segment_rectangle((-1000.0, 0.0), (1000.0, 0.0), 10.0)  # a strip through the centre
    strip = tfr_risk(rect, 50.0, tfr, "delivery_drone")
    h = 10.0  # strip ∩ circle: 2·(h·sqrt(R² − h²) + R²·asin(h/R))
    assert strip.overlap_area_m2 == pytest.approx(2 * (h * math.sqrt(300**2 - h * h) + 300**2 * math.asin(h / 300)), rel=1e-5)


def test_tfr_risk_monotone_in_overlap_and_zero_outside():
    tfr = TemporaryFlightRestriction(0.0, 0.0, 300.0, 0.0, 200.0)
    d = np.linspace(0.0, 700.0, 71)
    res = [tfr_risk((x, 0.0, 150.0), 80.0, tfr, "delivery_drone") for x in d]
    s = np.array([r.overlap_area_m2 for r in res])
    risk = np.array([r.risk_per_flight_hour for r in res])
    assert np.all(np.diff(s) <= 1e-9) and np.all(np.diff(risk) <= 0)
    assert np.all(np.diff(risk)[(s[1:] > 0) & (s[1:] < math.pi * 150.0**2 - 1e-6)] < 0)  # strict in the lens range
    assert risk[-1] == 0.0 and s[-1] == 0.0  # 700 m > 300 + 150: apart
    ratio = risk[s > 0] / s[s > 0]
    assert np.allclose(ratio, ratio[0], rtol=1e-12)  # linear in S (Eq. 32)
    above = tfr_risk((0.0, 0.0, 150.0), 250.0, tfr, "delivery_drone")  # over the TFR's ceiling
    assert above.overlap_area_m2 == 0.0 and above.risk_per_flight_hour == 0.0


def test_tfr_errors():
    with pytest.raises(ValueError, match="radius_m must be a finite number > 0"):
        TemporaryFlightRestriction(0.0, 0.0, -5.0)
    with pytest.raises(ValueError, match="ceiling_m must be a number > floor_m"):
        TemporaryFlightRestriction(0.0, 0.0, 5.0, 100.0, 50.0)
    tfr = TemporaryFlightRestriction(0.0, 0.0, 300.0)
    with pytest.raises(ValueError, match="altitude must be a finite number ≥ 0"):
        tfr_risk((0.0, 0.0, 10.0), -3.0, tfr, "delivery_drone")
    with pytest.raises(ValueError, match="segment r must be a finite number ≥ 0"):
        tfr_risk((0.0, 0.0, -10.0), 30.0, tfr, "delivery_drone")
    with pytest.raises(ValueError, match="segment must be a shapely Polygon"):
        tfr_risk("circle", 30.0, tfr, "delivery_drone")
    with pytest.raises(ValueError, match="c_linear"):
        tfr_risk((0.0, 0.0, 10.0), 30.0, tfr, "delivery_drone", c_linear=-1.0)
    with pytest.raises(ValueError, match="tfr must be a TemporaryFlightRestriction"):
        tfr_risk((0.0, 0.0, 10.0), 30.0, (0, 0, 300), "delivery_drone")


# --- bad zone inputs ------------------------------------------------------------------------------


def test_zone_input_errors():
    with pytest.raises(ValueError, match="width_m must be a finite number > 0"):
        runway_zones((0, 0), (L, 0), -45.0)
    with pytest.raises(ValueError, match="runway ends\\) must differ"):
        runway_zones((5, 5), (5, 5), 45.0)
    with pytest.raises(ValueError, match="half-angle must lie in"):
        runway_zones((0, 0), (L, 0), W, altitude_zones=((60.0, 95.0),))
    with pytest.raises(ValueError, match="leaves the restricted zone no width"):
        runway_zones((0, 0), (L, 0), W, restricted_margin_m=-30.0)
    with pytest.raises(ValueError, match="enhanced_warning_radius_m"):
        runway_zones((0, 0), (L, 0), W, enhanced_warning_radius_m=0.0)
    with pytest.raises(ValueError, match="floor 400.0 m must be below ceiling_m"):
        runway_zones((0, 0), (L, 0), W, ceiling_m=300.0, altitude_zones=((400.0, 9.0),))
    with pytest.raises(ValueError, match="floor_m must be a finite number ≥ 0"):
        Zone("z", Point(0, 0).buffer(1.0), -1.0)
    with pytest.raises(ValueError, match="polygon must be a shapely Polygon"):
        Zone("z", LineString([(0, 0), (1, 0)]))
    with pytest.raises(ValueError, match="zone names must be unique"):
        AirportZones((Zone("z", Point(0, 0).buffer(1.0)), Zone("z", Point(5, 0).buffer(1.0))))
    with pytest.raises(ValueError, match="projected CRS in metres"):
        airport_zones("ESSP", epsg=4326)
    with pytest.raises(ValueError, match="not found"):
        airport_zones("XXXX")
    with pytest.raises(ValueError, match="source must be"):
        airport_zones([1, 2])
    with pytest.raises(ValueError, match="local frame"):
        runway_zones((0, 0), (L, 0), W).lonlat("warning")
    with pytest.raises(ValueError, match="altitude"):
        Zone("z", Polygon([(0, 0), (1, 0), (1, 1)])).covers_altitude(-0.1)
