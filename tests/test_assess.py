"""Flight-plan risk assessment and the ground risk raster, by hand and against each other."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from shapely.geometry import LineString, box

import skyrisk
from skyrisk.assessment import (
    ASSESSMENT_COLUMNS,
    DEFAULT_THRESHOLD_PER_FH,
    RISK_COLUMNS,
    RISK_COMPONENTS,
    Layers,
    RiskModel,
    assess,
    assessment_totals,
    risk_raster,
)
from skyrisk.exposure import edge_weights
from skyrisk.flightplan import FlightPlan
from skyrisk.models import (
    DALAMAGKIDIS_2008,
    DEFAULT_FLOWS,
    SHELTER_FACTORS,
    default_speed_limit,
    drift_offset,
    get_vehicle,
    ground_risk_area,
    ground_risk_parameters,
    make_roads,
    make_zones,
    vehicle_density,
)
from skyrisk.population import PopulationGrid

EPSG = 32633
X0, Y0 = 500_000.0, 6_500_000.0
G = 9.80665
RHO_AIR = 1.225
ALPHA, BETA = DALAMAGKIDIS_2008["alpha"], DALAMAGKIDIS_2008["beta"]


def _pf(e, c):
    """[1] Eq. 3, the Dalamagkidis form, written out."""
    return 1.0 / (1.0 + math.sqrt(ALPHA / BETA) * (BETA / e) ** (1.0 / (4.0 * c)))


def _drone_by_hand(h=50.0, v=6.5):
    """Table III's delivery drone falling from h at speed v: L_threat, E, v_z, A_exp by hand."""
    m, cd, av = 1.4, 0.45, 0.02
    vt = math.sqrt(2 * m * G / (RHO_AIR * cd * av))
    t = (vt / G) * math.acosh(math.exp(G * h / vt**2))
    vz = vt * math.sqrt(1 - math.exp(-2 * G * h / vt**2))
    reach = 0.3 + 0.3  # half the 0.6 m span + a person's 0.3 m radius
    a_exp = math.pi * reach**2 + (2 * reach * 1.8 * v / vz if v > 0 else 0.0)
    return {"lt": v * t, "e": 0.5 * m * (vz**2 + v**2), "vz": vz, "a_exp": a_exp}


def _uniform_grid(per_cell=5.0, n=60, d=25.0):
    return PopulationGrid(np.full((n, n), per_cell), X0, Y0, d, EPSG)


def _plan(xy, alt=50.0, speed=6.5, timed=False):
    xy = np.asarray(xy, dtype=float)
    times = None
    if timed:  # durations L/v with L the length in the grid's CRS
        lengths = np.hypot(*np.diff(xy, axis=0).T)
        times = np.concatenate([[0.0], np.cumsum(lengths / speed)])
    return FlightPlan.from_vertices(xy, EPSG, alt, speed, times=times)


ROUTE = [(X0 + 300.0, Y0 - 300.0), (X0 + 900.0, Y0 - 450.0), (X0 + 1000.0, Y0 - 1100.0)]


# --- a plan by hand ---------------------------------------------------------------------------------


def test_uniform_grid_by_hand():
    grid = _uniform_grid()
    rho = 5.0 / 625.0  # persons/m²
    # the paper's rectangles, one per segment (the mitred joints have their own tests)
    table = assess(_plan(ROUTE), "delivery_drone", grid, model=RiskModel(joints="su2022"))
    assert list(table.columns) == [*ASSESSMENT_COLUMNS, "geometry"]
    assert table.crs.to_epsg() == EPSG and table.attrs["people_source"] == "grid"
    hand = _drone_by_hand()
    # R = P_crash · C_linear·ρ·A_GRA · P_fatality with C_linear = A_exp / A_GRA:
    # crash rate × density × exposed area × fatality, whatever the segment's length
    expected = 1e-3 * rho * hand["a_exp"] * _pf(hand["e"], 0.5)
    np.testing.assert_allclose(table["ground_people_per_fh"], expected, rtol=1e-9)
    np.testing.assert_allclose(table["half_width_m"], hand["lt"], rtol=1e-9)
    np.testing.assert_allclose(table["impact_energy_j"], hand["e"], rtol=1e-9)
    metric = _plan(ROUTE).to_metric(EPSG).xy
    lengths = np.hypot(*np.diff(metric, axis=0).T)
    np.testing.assert_allclose(table["area_m2"], 2 * hand["lt"] * lengths, rtol=1e-12)
    np.testing.assert_allclose(table["people_exposed"], rho * 2 * hand["lt"] * lengths, rtol=1e-9)
    # per flight: the rate over the segment's duration (geodesic length / planned speed)
    durations = np.array([s.length3d_m / 6.5 for s in _plan(ROUTE).segments()])
    np.testing.assert_allclose(table["duration_s"], durations, rtol=1e-12)
    np.testing.assert_allclose(table["ground_people_per_flight"], expected * durations / 3600, rtol=1e-9)
    for c in ("ground_vehicles", "air_aircraft", "air_tfr"):
        assert (table[f"{c}_per_fh"] == 0).all() and (table[f"{c}_per_flight"] == 0).all()
    np.testing.assert_allclose(table["total_per_fh"], table["ground_people_per_fh"], rtol=0)
    # the geometry is the ground risk area of each segment
    for k, geom in enumerate(table.geometry):
        ref = ground_risk_area(metric[k], metric[k + 1], "delivery_drone", 50.0)
        assert geom.symmetric_difference(ref).area < 1e-6 * ref.area


def test_splitting_a_leg_changes_nothing():
    grid = PopulationGrid(np.random.default_rng(1).gamma(1.0, 5.0, (60, 60)), X0, Y0, 25.0, EPSG)
    a, b = np.array(ROUTE[0]), np.array(ROUTE[1])
    whole = assess(_plan([a, b]), "delivery_drone", grid)
    halves = assess(_plan([a, 0.5 * (a + b), b]), "delivery_drone", grid)
    # per flight adds up; per flight hour of the leg is the duration-weighted mean
    assert halves["ground_people_per_flight"].sum() == pytest.approx(whole["ground_people_per_flight"][0], rel=1e-9)
    assert assessment_totals(halves)["ground_people_per_fh"] == pytest.approx(whole["ground_people_per_fh"][0], rel=1e-9)
    assert halves["people_exposed"].sum() == pytest.approx(whole["people_exposed"][0], rel=1e-9)


def test_per_hour_and_per_flight_agree_and_totals_add_up():
    grid = PopulationGrid(np.random.default_rng(2).gamma(0.8, 8.0, (60, 60)), X0, Y0, 25.0, EPSG)
    roads = make_roads([LineString([(X0, Y0 - 500.0), (X0 + 1500.0, Y0 - 520.0)])], "primary", crs=EPSG)
    plan = _plan(ROUTE, timed=True)
    table = assess(plan, "delivery_drone", Layers(grid, roads=roads), wind_speed=4.0, wind_from=250.0)
    hours = table["duration_s"].to_numpy() / 3600
    for c in RISK_COMPONENTS:
        np.testing.assert_allclose(table[f"{c}_per_flight"], table[f"{c}_per_fh"] * hours, rtol=1e-15)
    parts = sum(table[f"{c}_per_fh"] for c in RISK_COMPONENTS[:-1])
    np.testing.assert_allclose(table["total_per_fh"], parts, rtol=1e-15)
    assert (table["ground_vehicles_per_fh"] > 0).any()
    totals = assessment_totals(table)
    assert totals["n_segments"] == 2
    assert totals["duration_s"] == pytest.approx(plan.duration_s, rel=1e-12)
    assert totals["length_m"] == pytest.approx(plan.length_m, rel=1e-12)
    for c in RISK_COMPONENTS:
        assert totals[f"{c}_per_flight"] == pytest.approx(table[f"{c}_per_flight"].sum(), rel=1e-14)
        assert totals[f"{c}_per_fh"] == pytest.approx(table[f"{c}_per_flight"].sum() / totals["flight_hours"], rel=1e-14)
    mean = float((table["total_per_fh"] * hours).sum() / hours.sum())
    assert totals["total_per_fh"] == pytest.approx(mean, rel=1e-12)
    with pytest.raises(ValueError, match="lacks the columns"):
        assessment_totals(table.drop(columns="total_per_fh"))


def test_threshold_flags():
    people = np.full((60, 60), 0.05)
    people[:, :30] = 20.0  # dense west half, sparse east half
    grid = PopulationGrid(people, X0, Y0, 25.0, EPSG)
    route = [(X0 + 100.0, Y0 - 700.0), (X0 + 600.0, Y0 - 700.0), (X0 + 900.0, Y0 - 700.0), (X0 + 1400.0, Y0 - 700.0)]
    free = assess(_plan(route), "delivery_drone", grid)
    assert free.attrs["threshold_per_fh"] == DEFAULT_THRESHOLD_PER_FH == 1e-7
    west, east = free["total_per_fh"][0], free["total_per_fh"][2]
    assert west > 100 * east
    limit = math.sqrt(west * east)
    table = assess(_plan(route), "delivery_drone", grid, threshold=limit)
    assert table["over_threshold"].dtype == bool
    assert list(table["over_threshold"]) == [True, True, False]  # the middle one straddles, mostly west
    totals = assessment_totals(table)
    assert totals["threshold_per_fh"] == limit and totals["segments_over_threshold"] == 2
    assert totals["over_threshold"] == (totals["total_per_fh"] > limit)
    assert not assess(_plan(route), "delivery_drone", grid, threshold=10 * west)["over_threshold"].any()
    for bad in (0.0, -1e-7, math.inf, "x"):
        with pytest.raises(ValueError, match="threshold must be a finite number"):
            assess(_plan(route), "delivery_drone", grid, threshold=bad)


def test_hover_and_ground_segments():
    grid = _uniform_grid()
    p = (X0 + 700.0, Y0 - 700.0)
    q = (X0 + 900.0, Y0 - 700.0)
    plan = FlightPlan.from_vertices([p, p, q], EPSG, [50.0, 50.0, 50.0], 6.5, times=[0.0, 60.0, 60.0 + 200.0 / 6.5])
    table = assess(plan, "delivery_drone", grid)
    hover = table.iloc[0]
    hand = _drone_by_hand(v=0.0)  # a hovering rotorcraft falls straight down
    assert hover["length_m"] == 0.0 and hover["duration_s"] == pytest.approx(60.0)
    assert hover["area_m2"] == pytest.approx(hand["a_exp"], rel=1e-12)  # the square of side √A_exp
    assert hover["impact_energy_j"] == pytest.approx(0.5 * 1.4 * hand["vz"] ** 2, rel=1e-9)
    expected = 1e-3 * (5.0 / 625.0) * hand["a_exp"] * _pf(hover["impact_energy_j"], 0.5)
    assert hover["ground_people_per_fh"] == pytest.approx(expected, rel=1e-9)
    assert hover["ground_people_per_flight"] == pytest.approx(expected * 60 / 3600, rel=1e-9)
    # a taxi on the ground (both ends at 0 m) cannot fall: no risk, no area
    ground = assess(FlightPlan.from_vertices([p, q], EPSG, 0.0, 3.0), "delivery_drone", grid)
    assert ground.geometry.iloc[0].is_empty and (ground[list(RISK_COLUMNS)] == 0).all(axis=None)


def test_zones_only_dasymetric_by_hand():
    zones = make_zones([box(X0, Y0 - 2000, X0 + 2000, Y0)], "residential", crs=EPSG)
    total = 32_000.0
    table = assess(_plan(ROUTE), "delivery_drone", Layers(zones=zones, regional_total=total))
    assert table.attrs["people_source"] == "zones"
    hand = _drone_by_hand()
    rho = total / 4e6
    expected = 1e-3 * rho * hand["a_exp"] * _pf(hand["e"], SHELTER_FACTORS["residential"])
    np.testing.assert_allclose(table["ground_people_per_fh"], expected, rtol=1e-9)
    # two classes: each piece with its own density and shelter
    zones2 = make_zones(
        [box(X0, Y0 - 2000, X0 + 600, Y0), box(X0 + 600, Y0 - 2000, X0 + 2000, Y0)], ["commercial", "green"], crs=EPSG
    )
    one = assess(_plan(ROUTE[:2]), "delivery_drone", Layers(zones=zones2, regional_total=total))
    area = one.geometry.iloc[0]
    from skyrisk.models import DENSITY_WEIGHTS

    w_sum = DENSITY_WEIGHTS["commercial"] * 1.2e6 + DENSITY_WEIGHTS["green"] * 2.8e6
    pieces = [
        (DENSITY_WEIGHTS[k] * total / w_sum, area.intersection(g).area, SHELTER_FACTORS[k])
        for k, g in zip(zones2["zone_class"], zones2.geometry)
    ]
    by_hand = 1e-3 * hand["a_exp"] / area.area * sum(r * a * _pf(hand["e"], c) for r, a, c in pieces)
    assert one["ground_people_per_fh"][0] == pytest.approx(by_hand, rel=1e-9)
    with pytest.raises(ValueError, match="regional_total is required"):
        assess(_plan(ROUTE), "delivery_drone", Layers(zones=zones))


def test_grid_with_zones_uses_the_zones_shelter():
    grid = _uniform_grid()
    zones = make_zones([box(X0, Y0 - 1000, X0 + 1000, Y0)], "green", crs=EPSG)
    hand = _drone_by_hand()
    table = assess(_plan(ROUTE[:2]), "delivery_drone", Layers(grid, zones=zones), model=RiskModel(shelter_factor=0.9))
    expected = 1e-3 * (5 / 625) * hand["a_exp"] * _pf(hand["e"], SHELTER_FACTORS["green"])
    assert table["ground_people_per_fh"][0] == pytest.approx(expected, rel=1e-9)
    # outside every zone: shelter_factor
    edge = [(X0 + 990.0, Y0 - 700.0), (X0 + 1040.0, Y0 - 700.0)]  # a fifth of it in the zone
    outside = assess(_plan(edge), "delivery_drone", Layers(grid, zones=zones), model=RiskModel(shelter_factor=0.9))
    mixed = 1e-3 * (5 / 625) * hand["a_exp"]
    got = outside["ground_people_per_fh"][0] / mixed
    area = outside["area_m2"][0]
    inside = outside.geometry.iloc[0].intersection(zones.geometry.iloc[0]).area / area
    assert inside == pytest.approx(0.2, rel=1e-6)
    assert got == pytest.approx(inside * _pf(hand["e"], SHELTER_FACTORS["green"]) + (1 - inside) * _pf(hand["e"], 0.9), rel=1e-9)


def test_road_vehicles_by_hand():
    grid = PopulationGrid(np.zeros((60, 60)), X0, Y0, 25.0, EPSG)
    hand = _drone_by_hand()
    drone = get_vehicle("delivery_drone")
    a, b = (X0 + 200.0, Y0 - 700.0), (X0 + 800.0, Y0 - 700.0)  # flying east
    # a two-way primary road across the route, crossing the whole area
    cross = make_roads([LineString([(X0 + 500.0, Y0 - 1000.0), (X0 + 500.0, Y0 - 400.0)])], "primary", crs=EPSG)
    table = assess(_plan([a, b]), drone, Layers(grid, roads=cross))
    row = table.iloc[0]
    k = vehicle_density(DEFAULT_FLOWS["primary"], default_speed_limit("primary"))
    assert row["vehicles_exposed"] == pytest.approx(2 * k * 2 * hand["lt"], rel=1e-9)
    p = ground_risk_parameters(drone, 50.0, 0.0, 6.5)
    vc = default_speed_limit("primary")
    # crossing at right angles: v_rel² = v_z² + v_h² + v_c² for both directions ([1] Eq. 27–28)
    e_rel = 0.5 * 1.4 * (hand["vz"] ** 2 + 6.5**2 + vc**2)
    expected = 1e-3 * p.car_exposed_area_m2 / row["area_m2"] * row["vehicles_exposed"] * _pf(e_rel, 0.5)
    assert row["ground_vehicles_per_fh"] == pytest.approx(expected, rel=1e-9)
    assert row["ground_people_per_fh"] == 0.0
    # a one-way road under the route, traffic with the drone at its speed: only the fall counts
    along = make_roads([LineString([(X0, Y0 - 700.0), (X0 + 1500.0, Y0 - 700.0)])], "service", speed=6.5, oneway=True, crs=EPSG)
    row = assess(_plan([a, b]), drone, Layers(grid, roads=along), model=RiskModel(occupancy=1.5)).iloc[0]
    vehicles = DEFAULT_FLOWS["service"] / (3600 * 6.5) * 600.0
    assert row["vehicles_exposed"] == pytest.approx(vehicles, rel=1e-9)
    expected = 1e-3 * p.car_exposed_area_m2 / row["area_m2"] * vehicles * 1.5 * _pf(0.5 * 1.4 * hand["vz"] ** 2, 0.5)
    assert row["ground_vehicles_per_fh"] == pytest.approx(expected, rel=1e-9)
    # roads in another CRS are reprojected
    moved = make_roads([LineString([(X0 + 500.0, Y0 - 1000.0), (X0 + 500.0, Y0 - 400.0)])], "primary", crs=EPSG)
    moved = moved.to_crs(epsg=3006).assign(centreline=moved["centreline"].to_crs(epsg=3006))
    again = assess(_plan([a, b]), drone, Layers(grid, roads=moved)).iloc[0]
    assert again["vehicles_exposed"] == pytest.approx(2 * k * 2 * hand["lt"], rel=1e-3)


# --- the raster as the Pareto weight ------------------------------------------------------------------


def test_risk_raster_sums_to_the_assessment_without_wind():
    rng = np.random.default_rng(7)
    grid = PopulationGrid(rng.gamma(0.7, 12.0, (60, 60)) * (rng.random((60, 60)) > 0.2), X0, Y0, 25.0, EPSG)
    speed = 6.5
    plan = _plan(ROUTE, speed=speed, timed=True)
    metric = plan.to_metric(EPSG).xy
    table = assess(plan, "delivery_drone", grid, model=RiskModel(joints="su2022"))  # the raster's rectangles
    raster = risk_raster(grid, "delivery_drone", 50.0, speed=speed)
    assert raster.shape == grid.shape and (raster >= 0).all()
    r = ground_risk_parameters("delivery_drone", 50.0, 0.0, speed).half_width_m
    w = edge_weights(grid.with_people(raster), metric, r)
    # the Pareto engine's edge weights on the raster are the segments' expected fatalities per flight
    # assess follows the projection's scale along each segment (skyrisk.assessment.exposure_time), the raster
    # does not: they differ by its drift over a segment, here below 1e-8.
    np.testing.assert_allclose(w, table["ground_people_per_flight"], rtol=1e-8)
    assert w.sum() == pytest.approx(assessment_totals(table)["ground_people_per_flight"], rel=1e-9)
    # and per flight hour: the weight over the segment's flight time L/v
    lengths = np.hypot(*np.diff(metric, axis=0).T)
    np.testing.assert_allclose(w * 3600 * speed / lengths, table["ground_people_per_fh"], rtol=1e-9)
    # an untimed plan flies the geodesic length: each segment scales by L_CRS / (v·T)
    untimed = assess(_plan(ROUTE, speed=speed), "delivery_drone", grid, model=RiskModel(joints="su2022"))
    scale = lengths / (speed * untimed["duration_s"].to_numpy())
    assert np.all(np.abs(scale - 1) < 2e-3) and np.all(scale != 1)
    np.testing.assert_allclose(w, untimed["ground_people_per_flight"] * scale, rtol=1e-9)


def test_risk_raster_with_cell_aligned_zones_matches():
    rng = np.random.default_rng(8)
    grid = PopulationGrid(rng.gamma(1.0, 6.0, (60, 60)), X0, Y0, 25.0, EPSG)
    zones = make_zones(
        [box(X0, Y0 - 500, X0 + 750, Y0), box(X0 + 750, Y0 - 1500, X0 + 1500, Y0 - 250), box(X0, Y0 - 1500, X0 + 500, Y0 - 1000)],
        ["commercial", "green", "medical"],
        crs=EPSG,
    )
    plan = _plan(ROUTE, timed=True)
    table = assess(plan, "delivery_drone", Layers(grid, zones=zones),
                   model=RiskModel(shelter_factor=0.3, joints="su2022"))
    raster = risk_raster(grid, "delivery_drone", 50.0, zones=zones, model=RiskModel(shelter_factor=0.3))
    r = ground_risk_parameters("delivery_drone", 50.0).half_width_m
    w = edge_weights(grid.with_people(raster), plan.to_metric(EPSG).xy, r)
    # assess follows the projection's scale along each segment (skyrisk.assessment.exposure_time), the raster
    # does not: they differ by its drift over a segment, here below 1e-8.
    np.testing.assert_allclose(w, table["ground_people_per_flight"], rtol=1e-8)
    # dasymetric people instead of the grid's
    dasy = risk_raster(grid, "delivery_drone", 50.0, zones=zones, regional_total=1e5)
    assert dasy.sum() > 0 and dasy[30, 5] == 0.0  # that cell is in no zone


def test_risk_raster_with_wind_moves_the_people_upwind():
    grid = _uniform_grid()
    calm = risk_raster(grid, "delivery_drone", 50.0)
    windy = risk_raster(grid, "delivery_drone", 50.0, wind_speed=6.0, wind_from=300.0)
    # uniform people: the interior is unchanged, the risk only moves
    np.testing.assert_allclose(windy[5:-5, 5:-5], calm[5:-5, 5:-5], rtol=1e-12)
    table_calm = assess(_plan(ROUTE), "delivery_drone", grid)
    table_wind = assess(_plan(ROUTE), "delivery_drone", grid, wind_speed=6.0, wind_from=300.0)
    np.testing.assert_allclose(table_wind["ground_people_per_fh"], table_calm["ground_people_per_fh"], rtol=1e-9)
    # one populated cell: the raster keeps its total and its centroid moves by minus the drift
    people = np.zeros((60, 60))
    people[30, 30] = 100.0
    point = PopulationGrid(people, X0, Y0, 25.0, EPSG)
    raster = risk_raster(point, "delivery_drone", 50.0, wind_speed=6.0, wind_from=300.0)
    base = risk_raster(point, "delivery_drone", 50.0)
    assert raster.sum() == pytest.approx(base.sum(), rel=1e-12)
    drift = ground_risk_parameters("delivery_drone", 50.0, 6.0).drift_m
    dx, dy = drift_offset(drift, 300.0)
    rows, cols = np.indices(grid.shape)
    xc, yc = point.cell_centre(rows, cols)
    cx, cy = (raster * xc).sum() / raster.sum(), (raster * yc).sum() / raster.sum()
    bx, by = point.cell_centre(30, 30)
    assert (cx, cy) == pytest.approx((float(bx) - dx, float(by) - dy), abs=1e-9)


# --- air risk through skyrisk.models.airspace --------------------------------------------------------------------


def test_air_components_come_from_airspace():
    import skyrisk.models.airspace as airspace
    grid = _uniform_grid()
    plan = _plan(ROUTE, timed=True)
    airports = airspace.runway_zones((X0 + 2500.0, Y0 - 600.0), (X0 + 4500.0, Y0 - 600.0), 45.0, epsg=EPSG)
    tfr = airspace.TemporaryFlightRestriction(X0 + 900.0, Y0 - 500.0, 300.0, 0.0, 200.0, epsg=EPSG)
    table = assess(plan, "delivery_drone", Layers(grid, airports=airports, tfrs=[tfr, tfr]),
                   model=RiskModel(air_model="su2022"))
    for seg, row in zip(plan.segments(), table.itertuples()):
        air = airspace.air_risk(row.geometry, row.altitude_m, airports, "delivery_drone", drone_speed=seg.speed_m_s, duration_s=seg.duration_s)
        assert row.air_aircraft_per_fh == pytest.approx(air.risk_per_flight_hour, rel=1e-12)
        t = airspace.tfr_risk(row.geometry, row.altitude_m, tfr, "delivery_drone", drone_speed=seg.speed_m_s, duration_s=seg.duration_s)
        assert row.air_tfr_per_fh == pytest.approx(2 * t.risk_per_flight_hour, rel=1e-12)
    assert (table["air_aircraft_per_fh"] > 0).all() and (table["air_tfr_per_fh"] > 0).any()
    other = airspace.runway_zones((0.0, 0.0), (2000.0, 0.0), 45.0, epsg=3006)
    with pytest.raises(ValueError, match="airports.*EPSG:3006.*EPSG:32633"):
        assess(plan, "delivery_drone", Layers(grid, airports=other))


def test_bad_input():
    grid = _uniform_grid()
    plan = _plan(ROUTE)
    with pytest.raises(ValueError, match="plan must be a skyrisk.flightplan.plan.FlightPlan"):
        assess(ROUTE, "delivery_drone", grid)
    with pytest.raises(ValueError, match="vehicle must be one of"):
        assess(plan, "blimp", grid)
    with pytest.raises(ValueError, match="wind_speed must be a finite number ≥ 0"):
        assess(plan, "delivery_drone", grid, wind_speed=-2.0)
    with pytest.raises(ValueError, match="wind_from must be a finite number"):
        assess(plan, "delivery_drone", grid, wind_from=math.nan)
    with pytest.raises(ValueError, match="shelter_factor must lie in"):
        assess(plan, "delivery_drone", grid, model=RiskModel(shelter_factor=0.0))
    with pytest.raises(ValueError, match="grid is in EPSG:32633"):
        assess(plan, "delivery_drone", grid, epsg=3006)
    with pytest.raises(ValueError, match="epsg is required"):
        assess(plan, "delivery_drone", PopulationGrid(np.ones((3, 3)), 0.0, 0.0, 10.0))
    with pytest.raises(ValueError, match="fatality_model"):
        assess(plan, "delivery_drone", grid, model=RiskModel(fatality_model="linear"))
    with pytest.raises(ValueError, match="half_width must be a finite number > 0"):
        assess(plan, "delivery_drone", grid, model=RiskModel(half_width=-1.0))
    import geopandas as gpd

    zones = gpd.GeoDataFrame({"zone_class": ["swamp"]}, geometry=[box(X0, Y0 - 10, X0 + 10, Y0)], crs=f"EPSG:{EPSG}")
    with pytest.raises(ValueError, match="class of a zone preset.*residential.*got 'swamp'"):
        assess(plan, "delivery_drone", Layers(grid, zones=zones))
    with pytest.raises(ValueError, match="regional_total needs zones"):
        risk_raster(grid, "delivery_drone", regional_total=10.0)
    # Arguments that would be ignored are refused, not dropped.
    green = make_zones([box(X0, Y0 - 1000, X0 + 1000, Y0)], "green", crs=EPSG)
    with pytest.raises(ValueError, match=r"regional_total=1000: the people come from the grid"):
        assess(plan, "delivery_drone", Layers(grid, zones=green, regional_total=1000.0))
    with pytest.raises(ValueError, match="regional_total needs zones"):
        assess(plan, "delivery_drone", Layers(regional_total=1000.0))
    with pytest.raises(ValueError, match="density_weights apply only to the dasymetric densities from regional_total"):
        assess(plan, "delivery_drone", Layers(grid, zones=green), model=RiskModel(density_weights={"green": 2.0}))
    with pytest.raises(ValueError, match="density_weights apply only to the dasymetric densities from regional_total"):
        risk_raster(grid, "delivery_drone", zones=green, model=RiskModel(density_weights={"green": 2.0}))
    with pytest.raises(ValueError, match="speed must be a finite number > 0"):
        risk_raster(grid, "delivery_drone", speed=0.0)
    with pytest.raises(ValueError, match="grid must be a skyrisk.population.grid.PopulationGrid"):
        risk_raster(np.ones((3, 3)), "delivery_drone")


def test_half_width_override_and_fixed_wing():
    grid = _uniform_grid()
    plan = _plan(ROUTE)
    easa = assess(plan, "delivery_drone", grid, model=RiskModel(half_width=50.0))  # the 1:1 rule: r = H
    np.testing.assert_allclose(easa["half_width_m"], 50.0)
    base = assess(plan, "delivery_drone", grid)
    # a uniform density: the rate does not depend on the width of the area
    np.testing.assert_allclose(easa["ground_people_per_fh"], base["ground_people_per_fh"], rtol=1e-9)
    glide = assess(_plan([(X0 + 1400, Y0 - 100), (X0 + 100, Y0 - 1400)], alt=100.0, speed=18.0), "small_fixed_wing",
                   grid, allow_outside=True)
    assert glide["half_width_m"][0] == pytest.approx(1000.0, rel=1e-12)  # H·K, outside the grid in part
    assert 0 < glide["people_exposed"][0] < (5 / 625) * glide["area_m2"][0]
    assert 0.3 < glide["outside_fraction"][0] < 0.5  # 40 %: refused without allow_outside
    with pytest.raises(ValueError, match="outside the population data"):
        assess(_plan([(X0 + 1400, Y0 - 100), (X0 + 100, Y0 - 1400)], alt=100.0, speed=18.0), "small_fixed_wing", grid)


def test_grid_and_zones_against_a_shapely_oracle():
    from shapely.geometry import Polygon

    rng = np.random.default_rng(11)
    d = 25.0
    grid = PopulationGrid(rng.gamma(0.9, 7.0, (40, 40)), X0, Y0, d, EPSG)
    zones = make_zones(
        [
            Polygon([(X0 + 130, Y0 - 90), (X0 + 610, Y0 - 170), (X0 + 540, Y0 - 420), (X0 + 170, Y0 - 380)]),
            box(X0 + 612.3, Y0 - 733.1, X0 + 901.7, Y0 - 301.9),
        ],
        ["commercial", "green"],
        crs=EPSG,
    )
    route = [(X0 + 150.0, Y0 - 250.0), (X0 + 800.0, Y0 - 500.0)]
    row = assess(_plan(route), "delivery_drone", Layers(grid, zones=zones), wind_speed=3.0, wind_from=20.0).iloc[0]
    area = row.geometry
    p = ground_risk_parameters("delivery_drone", 50.0, 3.0, 6.5)
    pf = {k: _pf(p.impact_energy_j, c) for k, c in SHELTER_FACTORS.items()}
    expected = 0.0
    people = 0.0
    for i in range(40):
        for j in range(40):
            cell = box(X0 + j * d, Y0 - (i + 1) * d, X0 + (j + 1) * d, Y0 - i * d).intersection(area)
            if cell.is_empty:
                continue
            rest = cell.area
            for cls, z in zip(zones["zone_class"], zones.geometry):
                a = cell.intersection(z).area
                expected += grid.people[i, j] * a / d**2 * pf[cls]
                rest -= a
            expected += grid.people[i, j] * rest / d**2 * _pf(p.impact_energy_j, 0.5)
            people += grid.people[i, j] * cell.area / d**2
    assert row["people_exposed"] == pytest.approx(people, rel=1e-9)
    assert row["ground_people_per_fh"] == pytest.approx(1e-3 * p.person_exposed_area_m2 / row["area_m2"] * expected, rel=1e-9)


def test_two_way_road_along_the_route_splits_the_directions():
    grid = PopulationGrid(np.zeros((60, 60)), X0, Y0, 25.0, EPSG)
    hand = _drone_by_hand()
    a, b = (X0 + 200.0, Y0 - 700.0), (X0 + 800.0, Y0 - 700.0)
    road = make_roads([LineString([(X0, Y0 - 705.0), (X0 + 1500.0, Y0 - 705.0)])], "secondary", crs=EPSG)
    row = assess(_plan([a, b]), "delivery_drone", Layers(grid, roads=road)).iloc[0]
    vc = default_speed_limit("secondary")
    p = ground_risk_parameters("delivery_drone", 50.0, 0.0, 6.5)
    vehicles = 2 * vehicle_density(DEFAULT_FLOWS["secondary"], vc) * 600.0
    assert row["vehicles_exposed"] == pytest.approx(vehicles, rel=1e-9)
    with_ = _pf(0.5 * 1.4 * (hand["vz"] ** 2 + (6.5 - vc) ** 2), 0.5)  # half drive east with the drone
    against = _pf(0.5 * 1.4 * (hand["vz"] ** 2 + (6.5 + vc) ** 2), 0.5)  # half meet it head-on
    expected = 1e-3 * p.car_exposed_area_m2 / row["area_m2"] * vehicles * 0.5 * (with_ + against)
    assert row["ground_vehicles_per_fh"] == pytest.approx(expected, rel=1e-9)


def _cell_oracle(grid, zones, area, energy):
    """Σ people · P_fatality over the exact pieces cell ∩ area ∩ zone, cell by cell (shapely)."""
    d = grid.cell_size
    pf = {k: _pf(energy, c) for k, c in SHELTER_FACTORS.items()}
    expected = people = 0.0
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            cell = box(X0 + j * d, Y0 - (i + 1) * d, X0 + (j + 1) * d, Y0 - i * d).intersection(area)
            if cell.is_empty:
                continue
            rest = cell.area
            for cls, z in zip(zones["zone_class"], zones.geometry):
                a = cell.intersection(z).area
                expected += grid.people[i, j] * a / d**2 * pf[cls]
                rest -= a
            expected += grid.people[i, j] * rest / d**2 * _pf(energy, 0.5)
            people += grid.people[i, j] * cell.area / d**2
    return expected, people


def _tiling_zones(d):
    """Zones made of whole cells (as traced from a class raster), tiling a 40×40 grid, plus
    one zone cutting cells inside the last of them."""
    from shapely.geometry import Polygon

    cells = [  # (j0, i0, j1, i1) in cells
        (0, 0, 17, 40), (17, 0, 40, 13), (17, 13, 29, 40), (29, 13, 40, 40),
    ]
    geoms = [box(X0 + j0 * d, Y0 - i1 * d, X0 + j1 * d, Y0 - i0 * d) for j0, i0, j1, i1 in cells]
    cut = Polygon([(X0 + 760.3, Y0 - 400.7), (X0 + 955.1, Y0 - 430.2), (X0 + 901.9, Y0 - 610.4)])
    geoms[3] = geoms[3].difference(cut)
    return make_zones([*geoms, cut], ["residential", "commercial", "green", "industrial", "education"], crs=EPSG)


def test_cell_aligned_zones_need_no_cell_intersections(monkeypatch):
    """Cells wholly inside one zone take the area's part of the cell without a polygon overlay;
    only cells a zone's boundary crosses are intersected (the overlay was slow on 13 m grids)."""
    import shapely

    rng = np.random.default_rng(5)
    d = 25.0
    grid = PopulationGrid(rng.gamma(0.9, 7.0, (40, 40)), X0, Y0, d, EPSG)
    zones = _tiling_zones(d)
    route = [(X0 + 60.0, Y0 - 80.0), (X0 + 620.0, Y0 - 560.0), (X0 + 930.0, Y0 - 180.0), (X0 + 990.0, Y0 - 900.0)]
    intersected = []
    real = shapely.intersection

    def spy(a, b, *args, **kwargs):
        if sys._getframe(1).f_globals["__name__"] == "skyrisk.assessment.risk":
            intersected.append(np.size(a) if isinstance(a, np.ndarray) else 1)
        return real(a, b, *args, **kwargs)

    monkeypatch.setattr(shapely, "intersection", spy)
    table = assess(_plan(route), "delivery_drone", Layers(grid, zones=zones), wind_speed=2.0, wind_from=250.0)
    monkeypatch.undo()
    p = ground_risk_parameters("delivery_drone", 50.0, 2.0, 6.5)
    cells = [box(X0 + j * d, Y0 - (i + 1) * d, X0 + (j + 1) * d, Y0 - i * d) for i in range(40) for j in range(40)]
    boundary = zones.geometry.iloc[4].boundary
    cut_cells = 0
    for _, row in table.iterrows():
        expected, people = _cell_oracle(grid, zones, row.geometry, p.impact_energy_j)
        assert row["people_exposed"] == pytest.approx(people, rel=1e-9)
        assert row["ground_people_per_fh"] == pytest.approx(
            1e-3 * p.person_exposed_area_m2 / row["area_m2"] * expected, rel=1e-9
        )
        cut_cells += sum(1 for c in cells if c.intersection(row.geometry).area > 0 and c.crosses(boundary))
    # Only the cut zone's boundary cells (seen from it and from the zone around it) are
    # intersected, plus one zone ∩ area per such zone.
    assert sum(intersected) <= 2 * cut_cells + 2 * len(table)


# --- zone presets and the named models (issue 11) ---------------------------------------------------


def test_the_papers_preset_by_hand_and_the_models_named():
    """Table II's shelter (Su, Xu, Inalhan 2022) on the paper's classes, by hand; the table
    names the preset and models it used."""
    from skyrisk.models import SU2022_SHELTER_FACTORS

    grid = _uniform_grid()
    zones = make_zones([box(X0, Y0 - 1500, X0 + 1500, Y0)], "central_business_district", crs=EPSG)
    hand = _drone_by_hand()
    table = assess(_plan(ROUTE[:2]), "delivery_drone", Layers(grid, zones=zones))
    expected = 1e-3 * (5 / 625) * hand["a_exp"] * _pf(hand["e"], SU2022_SHELTER_FACTORS["central_business_district"])
    assert table["ground_people_per_fh"][0] == pytest.approx(expected, rel=1e-9)
    assert {k: table.attrs[k] for k in ("zones_preset", "weight_reading", "critical_area_model", "descent_model",
                                        "fatality_model")} == {
        "zones_preset": "su2022", "weight_reading": None, "critical_area_model": "dalamagkidis",
        "descent_model": "su2022", "fatality_model": "dalamagkidis"}
    bare = assess(_plan(ROUTE[:2]), "delivery_drone", grid)
    assert bare.attrs["zones_preset"] is None
    # the preset named must be the zones'
    with pytest.raises(ValueError, match=r"zones.zone_class\[0\] must be one of the 'skyrisk' preset's classes"):
        assess(_plan(ROUTE[:2]), "delivery_drone", Layers(grid, zones=zones), model=RiskModel(zones_preset="skyrisk"))
    with pytest.raises(ValueError, match="zones_preset must be one of 'su2022', 'skyrisk'"):
        assess(_plan(ROUTE[:2]), "delivery_drone", Layers(grid, zones=zones), model=RiskModel(zones_preset="modum"))
    # a user's table on top of the paper's: one class overridden
    mine = assess(_plan(ROUTE[:2]), "delivery_drone", Layers(grid, zones=zones),
                  model=RiskModel(shelter_factors={"central_business_district": 0.6}))
    assert mine["ground_people_per_fh"][0] == pytest.approx(expected * _pf(hand["e"], 0.6) / _pf(hand["e"], 0.25))
    with pytest.raises(ValueError, match="shelter_factors key must be one of the 'su2022' preset's zone classes"):
        assess(_plan(ROUTE[:2]), "delivery_drone", Layers(grid, zones=zones),
               model=RiskModel(shelter_factors={"green": 0.6}))


def test_a_users_preset_and_the_population_share_reading():
    from skyrisk.models import ZonePreset

    mine = ZonePreset("mine", ("busy", "quiet"), {"busy": 3.0, "quiet": 1.0}, {"busy": 0.2, "quiet": 0.9})
    zones = make_zones([box(X0, Y0 - 2000, X0 + 600, Y0), box(X0 + 600, Y0 - 2000, X0 + 2000, Y0)],
                       ["busy", "quiet"], crs=EPSG, preset=mine)
    total = 32_000.0
    hand = _drone_by_hand()
    for reading, rho in (("relative_density", {"busy": 3 * total / (3 * 1.2e6 + 2.8e6), "quiet": total / (3 * 1.2e6 + 2.8e6)}),
                         ("population_share", {"busy": 0.75 * total / 1.2e6, "quiet": 0.25 * total / 2.8e6})):
        one = assess(_plan(ROUTE[:2]), "delivery_drone", Layers(zones=zones, regional_total=total),
                     model=RiskModel(zones_preset=mine, weight_reading=reading))
        area = one.geometry.iloc[0]
        by_hand = 1e-3 * hand["a_exp"] / area.area * sum(
            rho[k] * area.intersection(g).area * _pf(hand["e"], mine.shelter_factors[k])
            for k, g in zip(zones["zone_class"], zones.geometry))
        assert one["ground_people_per_fh"][0] == pytest.approx(by_hand, rel=1e-9)
        assert one.attrs["zones_preset"] == "mine" and one.attrs["weight_reading"] == reading
    with pytest.raises(ValueError, match="weight_reading must be one of"):
        assess(_plan(ROUTE[:2]), "delivery_drone", Layers(zones=zones, regional_total=total),
               model=RiskModel(zones_preset=mine, weight_reading="share"))


def test_critical_area_and_descent_models_in_assess():
    """The people's risk scales with the person's exposed area; the car's does not; casex's
    descent gives its threat distance and impact energy."""
    grid = _uniform_grid()
    roads = make_roads([LineString([(X0, Y0 - 500.0), (X0 + 1500.0, Y0 - 520.0)])], "primary", crs=EPSG)
    plan = _plan(ROUTE)
    base = assess(plan, "delivery_drone", Layers(grid, roads=roads))
    p0 = ground_risk_parameters("delivery_drone", 50.0)
    for model in ("jarus", "jarus_no_obstacles"):
        table = assess(plan, "delivery_drone", Layers(grid, roads=roads), model=RiskModel(critical_area_model=model))
        p = ground_risk_parameters("delivery_drone", 50.0, critical_area_model=model)
        np.testing.assert_allclose(table["ground_people_per_fh"],
                                   base["ground_people_per_fh"] * p.person_exposed_area_m2 / p0.person_exposed_area_m2,
                                   rtol=1e-12)
        np.testing.assert_allclose(table["ground_vehicles_per_fh"], base["ground_vehicles_per_fh"], rtol=1e-12)
        assert table.attrs["critical_area_model"] == model
    cas = assess(plan, "delivery_drone", grid, model=RiskModel(descent_model="casex"))
    d = skyrisk.models.impact.descent("delivery_drone", 50.0, descent_model="casex")
    np.testing.assert_allclose(cas["half_width_m"], d.threat_distance_m, rtol=1e-12)
    np.testing.assert_allclose(cas["impact_energy_j"], d.impact_energy_j, rtol=1e-12)
    assert cas.attrs["descent_model"] == "casex"
    assert (cas["ground_people_per_fh"] < base["ground_people_per_fh"]).all()  # softer, smaller strip
    with pytest.raises(ValueError, match="critical_area_model must be one of"):
        assess(plan, "delivery_drone", grid, model=RiskModel(critical_area_model="rcc"))
    with pytest.raises(ValueError, match="descent_model must be one of"):
        assess(plan, "delivery_drone", grid, model=RiskModel(descent_model="ode"))
    with pytest.raises(ValueError, match="'casex' is a ballistic descent for rotorcraft"):
        assess(plan, "small_fixed_wing", grid, model=RiskModel(descent_model="casex"))


def test_risk_raster_follows_the_models_and_the_preset():
    rng = np.random.default_rng(11)
    grid = PopulationGrid(rng.gamma(1.0, 6.0, (60, 60)), X0, Y0, 25.0, EPSG)
    zones = make_zones([box(X0, Y0 - 500, X0 + 750, Y0), box(X0 + 750, Y0 - 1500, X0 + 1500, Y0 - 250)],
                       ["central_business_district", "high_street_and_promenades"], crs=EPSG)
    plan = _plan(ROUTE, timed=True)
    kw = {"critical_area_model": "jarus", "descent_model": "casex"}
    table = assess(plan, "delivery_drone", Layers(grid, zones=zones), model=RiskModel(joints="su2022", **kw))
    raster = risk_raster(grid, "delivery_drone", 50.0, zones=zones, model=RiskModel(**kw))
    r = ground_risk_parameters("delivery_drone", 50.0, descent_model="casex").half_width_m
    w = edge_weights(grid.with_people(raster), plan.to_metric(EPSG).xy, r)
    # assess follows the projection's scale along each segment (skyrisk.assessment.exposure_time), the raster
    # does not: they differ by its drift over a segment, here below 1e-8.
    np.testing.assert_allclose(w, table["ground_people_per_flight"], rtol=1e-8)


# --- the deprecated keywords (one more release) ----------------------------------------------------------


def _deprecated_inputs():
    rng = np.random.default_rng(13)
    grid = PopulationGrid(rng.gamma(1.0, 6.0, (60, 60)), X0, Y0, 25.0, EPSG)
    zones = make_zones([box(X0, Y0 - 500, X0 + 750, Y0), box(X0 + 750, Y0 - 1500, X0 + 1500, Y0 - 250)],
                       ["commercial", "green"], crs=EPSG)
    roads = make_roads([LineString([(X0, Y0 - 500.0), (X0 + 1500.0, Y0 - 520.0)])], "primary", crs=EPSG)
    return grid, zones, roads, _plan(ROUTE, timed=True)


def _assert_same_table(old, new):
    for c in ASSESSMENT_COLUMNS:
        np.testing.assert_array_equal(old[c].to_numpy(), new[c].to_numpy(), err_msg=c)
    assert old.geometry.geom_equals(new.geometry).all()
    assert old.attrs == new.attrs
    assert assessment_totals(old) == assessment_totals(new)


def test_deprecated_layer_keywords_warn_and_match_layers():
    grid, zones, roads, plan = _deprecated_inputs()
    with pytest.warns(DeprecationWarning, match=r"assess\(\.\.\., grid=, zones=, roads=\) is deprecated and will "
                                                r"be removed in the next release: pass scenario=Scenario or Layers"):
        old = assess(plan, "delivery_drone", grid=grid, zones=zones, roads=roads, wind_speed=3.0, wind_from=40.0)
    new = assess(plan, "delivery_drone", Layers(grid, zones=zones, roads=roads), wind_speed=3.0, wind_from=40.0)
    _assert_same_table(old, new)
    assert (new["ground_people_per_fh"] > 0).all() and (new["ground_vehicles_per_fh"] > 0).any()
    # zones and a regional total without a grid
    with pytest.deprecated_call(match=r"assess\(\.\.\., zones=, regional_total=\) is deprecated"):
        old = assess(plan, "delivery_drone", zones=zones, regional_total=1e5)
    _assert_same_table(old, assess(plan, "delivery_drone", Layers(zones=zones, regional_total=1e5)))


def test_deprecated_option_keywords_warn_and_match_the_risk_model():
    grid, zones, roads, plan = _deprecated_inputs()
    layers = Layers(grid, zones=zones, roads=roads)
    options = {"shelter_factor": 0.3, "occupancy": 1.5, "critical_area_model": "jarus", "descent_model": "casex",
               "joints": "su2022"}
    with pytest.warns(DeprecationWarning, match=r"assess\(\.\.\., shelter_factor=, occupancy=, critical_area_model=, "
                                                r"descent_model=, joints=\) is deprecated and will be removed in the "
                                                r"next release: .* model=RiskModel\(\.\.\.\) for the options"):
        old = assess(plan, "delivery_drone", layers, threshold=1e-6, **options)
    new = assess(plan, "delivery_drone", layers, threshold=1e-6, model=RiskModel(**options))
    _assert_same_table(old, new)
    assert old.attrs["model"] == RiskModel(**options) != RiskModel()
    # both families at once, as the earlier releases took them
    with pytest.deprecated_call(match=r"assess\(\.\.\., grid=, zones=, roads=, shelter_factor=, occupancy=, "):
        both = assess(plan, "delivery_drone", grid=grid, zones=zones, roads=roads, threshold=1e-6, **options)
    _assert_same_table(both, new)


def test_deprecated_risk_raster_options_warn_and_match_the_risk_model():
    grid, zones, _, _ = _deprecated_inputs()
    options = {"shelter_factor": 0.3, "critical_area_model": "jarus", "descent_model": "casex"}
    with pytest.warns(DeprecationWarning, match=r"risk_raster\(\.\.\., shelter_factor=, critical_area_model=, "
                                                r"descent_model=\) is deprecated and will be removed in the next "
                                                r"release: pass model=RiskModel\(\.\.\.\)"):
        old = risk_raster(grid, "delivery_drone", 50.0, wind_speed=4.0, wind_from=120.0, zones=zones, **options)
    new = risk_raster(grid, "delivery_drone", 50.0, wind_speed=4.0, wind_from=120.0, zones=zones,
                      model=RiskModel(**options))
    assert new.sum() > 0
    np.testing.assert_array_equal(old, new)
