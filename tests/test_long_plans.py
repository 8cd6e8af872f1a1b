"""Long plans (issue 23): :func:`skyrisk.assessment.risk.assess` on every segment at once gives the
numbers of the one-segment-at-a-time code it replaced.

The oracle below is that code (``core/assessment/risk.py`` before the batched path): each
segment's ground risk area built on its own (:func:`skyrisk.models.ground_risk.ground_risk_quadrilateral`,
:func:`skyrisk.models.ground_risk.clip_half_plane`), then the four public per-segment models of
:mod:`skyrisk.assessment.components` (``people_rate``, ``road_vehicle_rate``, ``airport_rate``,
``tfr_rate``, which still overlay one area with shapely). Every per-segment column of the table
must agree to 1e-12 relative (plus 1e-300 absolute: zeros stay zeros), the geometry to 1e-12 of
its coordinates, on the synthetic city and on Norrköping with every model option.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from skyrisk.assessment import risk
from skyrisk.assessment.components import airport_rate, people_rate, road_vehicle_rate, tfr_rate
from skyrisk.assessment.exposure_time import SegmentArea, SegmentAreas, axis_moments, axis_moments_many
from skyrisk.assessment.layers import Layers
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.risk import ASSESSMENT_COLUMNS, RISK_COLUMNS, assess
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.geometry.convex import convex_cell_areas, convex_cell_areas_many, polygon_cell_window_areas
from skyrisk.models.ground_risk import (
    drift_offset,
    ground_risk_corners,
    ground_risk_parameters,
    ground_risk_quadrilateral,
    mitre_joints,
)
from skyrisk.scenarios.registry import get_scenario

RTOL = 1e-12
"""Largest relative difference of a per-segment number from the oracle's."""

NUMERIC = [c for c in ASSESSMENT_COLUMNS if c not in ("segment", "over_threshold")]


# --- the oracle: the per-segment code of core/assessment/risk.py before the batched path ------


def _ref_parameters(s, seg, memo):
    k = seg.index
    alt = float(max(s.metric.altitude[k], s.metric.altitude[k + 1]))
    if alt <= 0.0:
        return None
    m = s.model
    horizontal = seg.speed_m_s * (seg.length_m / seg.length3d_m) if seg.length3d_m > 0 else 0.0
    if (alt, horizontal) not in memo:
        memo[alt, horizontal] = ground_risk_parameters(
            s.vehicle, alt, s.wind_speed, horizontal, half_width=m["half_width"],
            critical_area_model=m["critical_area_model"], descent_model=m["descent_model"])
    p = memo[alt, horizontal]
    r = p.area_half_width(bool(np.array_equal(s.metric.xy[k], s.metric.xy[k + 1])))
    return alt, p, r


def _ref_continues(xy, k, before, here):
    d1, d2 = xy[k] - xy[k - 1], xy[k + 1] - xy[k]
    cross = abs(d1[0] * d2[1] - d1[1] * d2[0])
    return (before[2] == here[2] and before[1].drift_m == here[1].drift_m and float(d1 @ d2) > 0
            and cross <= 1e-9 * math.hypot(*d1) * math.hypot(*d2))


def _ref_runs(s):
    xy = s.local
    runs = []
    for k, q in enumerate(s.parameters):
        if q is None or np.array_equal(xy[k], xy[k + 1]):
            continue
        if runs and runs[-1][1] == k - 1 and _ref_continues(xy, k, s.parameters[k - 1], q):
            runs[-1] = (runs[-1][0], k)
        else:
            runs.append((k, k))
    return runs


def _ref_corners(s):
    runs = _ref_runs(s)
    ends = [(s.local[k0], s.local[k1 + 1]) for k0, k1 in runs]
    mitred = np.zeros(len(runs) + 1, dtype=bool)
    if s.model["joints"] == "mitre" and runs:
        chains, start = [], 0
        for j in range(1, len(runs) + 1):
            if j == len(runs) or runs[j][0] != runs[j - 1][1] + 1:
                chains.append((start, j))
                start = j
        for j0, j1 in chains:
            xy = np.vstack([ends[j][0] for j in range(j0, j1)] + [ends[j1 - 1][1]])
            r = [s.parameters[runs[j][0]][2] for j in range(j0, j1)]
            drift = [s.parameters[runs[j][0]][1].drift_m for j in range(j0, j1)]
            mitred[j0:j1 + 1] |= mitre_joints(xy, r, drift)
    out = {}
    for j, (k0, k1) in enumerate(runs):
        _, p, r = s.parameters[k0]
        a, b = ends[j]
        quad = ground_risk_quadrilateral(a, b, r, p.drift_m, s.wind_from,
                                         before=ends[j - 1][0] if mitred[j] and j > 0 else None,
                                         after=ends[j + 1][1] if mitred[j + 1] and j + 1 < len(runs) else None)
        if k0 == k1:
            out[k0] = quad
            continue
        # the pieces of a cut leg: the same geometry as the batched path's (tested against shapely in
        # tests/test_joints.py); this oracle checks the batching around it
        shift = np.array(drift_offset(p.drift_m, s.wind_from))
        out.update(risk._run_pieces(quad, a, b, r, shift, s.local[k0:k1 + 2], k0))
    return out


def _ref_area(s, k, r, drift):
    a, b = s.local[k], s.local[k + 1]
    zero = bool(np.array_equal(a, b))
    if zero:
        corners = ground_risk_corners(a, a, r, drift, s.wind_from)
        area = 4.0 * r * r
    else:
        corners = s.corners[k]
        area = 2.0 * r * math.hypot(b[0] - a[0], b[1] - a[1])
    dx, dy = drift_offset(drift, s.wind_from)
    length = 0.0 if zero else float(math.hypot(*(b - a)))
    axis = np.zeros(2) if zero else (b - a) / length
    start = s.metric.xy[k] + np.array([dx, dy])
    return SegmentArea(Polygon(corners + s.origin), corners + s.origin, area, start, axis, length, s.omega[k]), corners


def _ref_heading(a, b, fallback):
    if np.array_equal(a, b):
        return float(fallback) if math.isfinite(fallback) else 0.0
    return math.degrees(math.atan2(b[0] - a[0], b[1] - a[1])) % 360.0


def _ref_outside(polygon, extent):
    if extent is None or polygon.is_empty or polygon.area <= 0:
        return 0.0
    return float(min(1.0, polygon.difference(extent).area / polygon.area))


def _ref_row(s, seg):
    k = seg.index
    rec = {"segment": k, "start_time_s": seg.start_time_s, "end_time_s": seg.end_time_s, "length_m": seg.length_m,
           "duration_s": seg.duration_s, "altitude_m": float(max(s.metric.altitude[k], s.metric.altitude[k + 1])),
           "speed_m_s": seg.speed_m_s}
    if s.parameters[k] is None:
        rec.update(half_width_m=0.0, drift_m=0.0, area_m2=0.0, impact_energy_j=0.0, people_exposed=0.0,
                   vehicles_exposed=0.0, outside_fraction=0.0)
        rec.update({c: 0.0 for c in RISK_COLUMNS})
        return rec, Polygon()
    alt, p, r = s.parameters[k]
    m = s.model
    area, corners = _ref_area(s, k, r, p.drift_m)
    people, people_fh = people_rate(area, s.people, corners, p, m["fatality_model"])
    vehicles, vehicle_fh = 0.0, 0.0
    if s.roads is not None and len(s.roads):
        vehicles, vehicle_fh = road_vehicle_rate(area, s.roads, p, _ref_heading(s.local[k], s.local[k + 1],
                                                                                 seg.heading_deg),
                                                 m["fatality_model"], m["occupancy"])
    air_fh = airport_rate(area, alt, s.airport_zones, s.vehicle, p, seg.speed_m_s, m["air_model"], s.air_options)
    tfr_fh = tfr_rate(area, alt, s.tfrs, s.vehicle, p, seg.speed_m_s, m["air_model"], s.tfr_options) if s.tfrs else 0.0
    rec.update(half_width_m=r, drift_m=p.drift_m, area_m2=area.area_m2, impact_energy_j=p.impact_energy_j,
               people_exposed=people, vehicles_exposed=vehicles, outside_fraction=_ref_outside(area.polygon, s.extent))
    hours = seg.duration_s / 3600.0
    rates = {"ground_people": people_fh, "ground_vehicles": vehicle_fh, "air_aircraft": air_fh, "air_tfr": tfr_fh}
    rates["total"] = people_fh + vehicle_fh + air_fh + tfr_fh
    for name, rate in rates.items():
        rec[f"{name}_per_fh"] = rate
        rec[f"{name}_per_flight"] = rate * hours
    return rec, area.polygon


def reference_assess(plan, vehicle, scenario, model=None, wind_speed=0.0, wind_from=0.0):
    """The table's numbers (dict of columns, and the geometries) one segment at a time."""
    layers, model = risk._inputs(scenario, model, {})
    s = risk._setup(plan, vehicle, layers, {"wind_speed": wind_speed, "wind_from": wind_from, "threshold": None,
                                                "epsg": None, "allow_outside": True}, model)
    memo = {}
    s.parameters = [_ref_parameters(s, seg, memo) for seg in s.segments]
    s.corners = _ref_corners(s)
    rows = [_ref_row(s, seg) for seg in s.segments]
    columns = {c: np.array([rec[c] for rec, _ in rows]) for c in NUMERIC}
    return columns, [g for _, g in rows]


def assert_same_as_reference(table, reference):
    columns, geometry = reference
    for c in NUMERIC:
        got = table[c].to_numpy(dtype=np.float64)
        np.testing.assert_allclose(got, columns[c], rtol=RTOL, atol=1e-300, err_msg=c)
    assert len(geometry) == len(table)
    for k, (got, want) in enumerate(zip(table.geometry.values, geometry)):
        assert got.is_empty == want.is_empty, k
        if want.is_empty:
            continue
        a, b = shapely.get_coordinates(got), shapely.get_coordinates(want)
        assert a.shape == b.shape, k
        np.testing.assert_allclose(a, b, rtol=RTOL, atol=0, err_msg=f"geometry of segment {k}")


# --- plans --------------------------------------------------------------------------------------


def _wiggly(scenario, n, seed=0, centre=None, size=None):
    """A recorded-track-like plan: n segments of a few metres wiggling over the scenario."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = scenario.grid.bounds
    if centre is not None:
        (cx, cy), (w, h) = centre, size
        x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
    t = np.linspace(0, 1, n + 1)
    xy = np.column_stack([x0 + 300 + (x1 - x0 - 600) * (0.5 + 0.45 * np.sin(6.28 * 3 * t)),
                          y0 + 300 + (y1 - y0 - 600) * t]) + rng.normal(0, 5, (n + 1, 2))
    return xy


def _mixed_plan(scenario, n=160, seed=1, edge=False, **where) -> FlightPlan:
    """A timed plan with everything a track holds: wiggles, straight legs cut into collinear
    pieces, a hover (two equal positions; n ≥ 100), climbs (altitudes change) and ground segments; with
    ``edge``, a detour over the edge of the grid."""
    rng = np.random.default_rng(seed)
    xy = _wiggly(scenario, n, seed, **where)
    # A straight leg cut in four collinear pieces, and a hover.
    a, b = xy[40], xy[40] + np.array([120.0, 35.0])
    xy = np.vstack([xy[:41], a + np.linspace(0.25, 1.0, 4)[:, None] * (b - a), xy[41:] + (b - a)])
    xy = np.vstack([xy[:90], xy[89:90], xy[90:]])
    if edge:  # out over the grid's western edge and back
        x0 = scenario.grid.bounds[0]
        xy = np.vstack([xy[:130], [[x0 + 15.0, xy[130, 1]], [x0 + 15.0, xy[130, 1] + 60.0]], xy[130:]])
    m = len(xy)
    alt = np.full(m, 60.0)
    alt[:3] = [0.0, 0.0, 30.0]  # on the ground, then climbing
    climb = int(0.6 * m)
    alt[climb:climb + 10] = np.linspace(60.0, 120.0, 10)
    alt[climb + 10:] = 120.0
    alt[-2:] = 0.0
    speeds = np.where(rng.uniform(size=m - 1) < 0.5, 8.0, 12.0)
    speeds[40:45] = 10.0  # the collinear pieces fly alike
    dist = np.hypot(*np.diff(xy, axis=0).T)
    times = np.r_[0.0, np.cumsum(np.where(dist > 0, dist / speeds, 5.0))]
    return FlightPlan.from_vertices(xy, scenario.grid.crs, alt, speeds, times=times)


@pytest.fixture(scope="module")
def city():
    return get_scenario("synthetic-city")


@pytest.fixture(scope="module")
def norrkoping(shared_data):
    return get_scenario("norrkoping", grid_path=shared_data / "norrkoping_scb_100m.geojson")


MODELS = {
    "default": RiskModel(),
    "su2022-air": RiskModel(air_model="su2022"),
    "su2022-joints": RiskModel(joints="su2022"),
    "skyrisk-zones": RiskModel(zones_preset="skyrisk"),
    "su2022-zones": RiskModel(zones_preset="su2022"),
    "paper": RiskModel.paper(),
    "casex-jarus": RiskModel(descent_model="casex", critical_area_model="jarus", fatality_model="su2022_printed"),
}


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("wind", [(0.0, 0.0), (7.0, 250.0)])
def test_city_every_option_matches_the_per_segment_code(city, name, wind):
    plan = _mixed_plan(city, edge=True)
    model = MODELS[name]
    table = assess(plan, city.vehicle, city, model=model, wind_speed=wind[0], wind_from=wind[1], allow_outside=True)
    assert_same_as_reference(table, reference_assess(plan, city.vehicle, city, model, *wind))


def test_city_plan_meets_every_layer(city):
    """The comparisons above mean something: the plan is over people, zones, roads, the airport's
    zones and the TFR, has hovers, ground segments, cut legs and parts outside the grid."""
    plan = _mixed_plan(city, edge=True)
    table = assess(plan, city.vehicle, city, allow_outside=True)
    for c in ("ground_people_per_fh", "ground_vehicles_per_fh", "air_aircraft_per_fh", "air_tfr_per_fh"):
        assert (table[c] > 0).sum() >= 3, c
    assert (table["area_m2"] == 0).sum() >= 2  # on the ground
    assert (table["length_m"] == 0).any()  # the hover
    assert (table["outside_fraction"] > 0).any()
    assert len(risk._straight_runs(risk._setup(plan, city.vehicle, Layers.of(city, None), {
        "wind_speed": 0.0, "wind_from": 0.0, "threshold": None, "epsg": None, "allow_outside": True}, RiskModel()))) < len(table) - 5


@pytest.mark.parametrize("name", ["default", "su2022-air", "su2022-joints", "skyrisk-zones", "paper"])
def test_norrkoping_every_option_matches_the_per_segment_code(norrkoping, name):
    runway = norrkoping.airports[0]["runway_restricted"].polygon.centroid.coords[0]
    plan = _mixed_plan(norrkoping, n=120, centre=runway, size=(9000.0, 7000.0))
    model = MODELS[name]
    table = assess(plan, norrkoping.vehicle, norrkoping, model=model, wind_speed=5.0, wind_from=30.0,
                   allow_outside=True)
    assert (table["air_aircraft_per_fh"] > 0).any() and (table["ground_people_per_fh"] > 0).any()
    assert_same_as_reference(table, reference_assess(plan, norrkoping.vehicle, norrkoping, model, 5.0, 30.0))


@pytest.mark.parametrize("regional_total", [None, 250_000.0])
def test_people_from_zones_alone_match_the_per_segment_code(city, regional_total):
    """No grid: the people come from the zones (their density, or a regional total's dasymetric
    densities)."""
    zones = city.zones
    if regional_total is None:
        zones = zones.assign(density=np.linspace(1e-4, 5e-3, len(zones)))
    layers = Layers(zones=zones, roads=city.roads, airports=city.airports, tfrs=city.tfrs,
                    regional_total=regional_total)
    plan = _mixed_plan(city, n=100, seed=3)
    table = assess(plan, city.vehicle, layers, allow_outside=True)
    assert table.attrs["people_source"] == "zones" and (table["ground_people_per_fh"] > 0).any()
    assert_same_as_reference(table, reference_assess(plan, city.vehicle, layers))


def test_a_long_track_matches_the_per_segment_code(city):
    """1,500 segments of a few metres, the shape of a recorded GPX track."""
    plan = FlightPlan.from_vertices(_wiggly(city, 1500, seed=7), city.grid.crs, 60.0, 10.0)
    table = assess(plan, city.vehicle, city)
    assert_same_as_reference(table, reference_assess(plan, city.vehicle, city))


def test_air_options_reach_the_batched_strike_model(city):
    """Options of the air models (densities, dimensions, the TFR circle's resolution) give the
    per-segment code's numbers, and an unknown zone density is still refused."""
    plan = _mixed_plan(city, n=100, seed=5)
    model = RiskModel(air_options={"aircraft_density": {"warning": 2e-8}, "occupants": 3.0,
                                   "aircraft_dimensions": {"radius": 10.0, "height": 4.0}},
                      tfr_options={"quad_segs": 16, "shelter_factor": 0.8})
    table = assess(plan, city.vehicle, city, model=model, allow_outside=True)
    assert_same_as_reference(table, reference_assess(plan, city.vehicle, city, model))


# --- the batched pieces against their one-at-a-time forms ---------------------------------------


@pytest.mark.parametrize("chunk", [None, 1, 150])
def test_convex_cell_areas_many_is_convex_cell_areas_of_each(monkeypatch, chunk):
    """Also when the polygons are taken in chunks (of one polygon, or a few)."""
    from skyrisk.geometry import convex

    if chunk is not None:
        monkeypatch.setattr(convex, "_CHUNK_CELLS", chunk)
    rng = np.random.default_rng(11)
    polys, counts = np.zeros((40, 6, 2)), np.zeros(40, np.int64)
    for k in range(40):
        n = int(rng.integers(3, 7))
        angle = np.sort(rng.uniform(0, 2 * np.pi, n))
        centre = rng.uniform(-20, 120, 2) * [1, -1]
        polys[k, :n] = centre + rng.uniform(3, 40) * np.column_stack([np.cos(angle), np.sin(angle)])
        counts[k] = n
    owner, rows, cols, areas, total = convex_cell_areas_many(polys, counts, 0.0, 0.0, 13.0, (8, 9))
    for k in range(40):
        i, j, a, t = convex_cell_areas(polys[k, :counts[k]], 0.0, 0.0, 13.0, (8, 9))
        mine = owner == k
        np.testing.assert_array_equal(rows[mine], i)
        np.testing.assert_array_equal(cols[mine], j)
        np.testing.assert_array_equal(areas[mine], a)
        assert total[k] == t


def test_convex_cell_areas_many_refuses_bad_counts():
    with pytest.raises(ValueError, match="counts must lie in"):
        convex_cell_areas_many(np.zeros((2, 4, 2)), [4, 2], 0.0, 0.0, 1.0, (3, 3))
    with pytest.raises(ValueError, match="polygons must be an"):
        convex_cell_areas_many(np.zeros((2, 4)), [4, 4], 0.0, 0.0, 1.0, (3, 3))


def test_window_areas_are_shapely_overlays():
    """zone ∩ polygon ∩ cell by the clipping kernel equals shapely's, for zones with holes and
    of several parts (non-convex rings)."""
    rng = np.random.default_rng(5)
    d = 10.0
    ring = shapely.Point(35, -35).buffer(28, quad_segs=9)
    star = shapely.Polygon([(35 + (25 if k % 2 else 9) * math.cos(k * math.pi / 7),
                             -35 + (25 if k % 2 else 9) * math.sin(k * math.pi / 7)) for k in range(14)])
    zones = np.array([ring.difference(shapely.Point(33, -38).buffer(9)), star,
                      shapely.MultiPolygon([shapely.box(0, -20, 15, 0), shapely.box(40, -70, 70, -45)])], dtype=object)
    polys, counts = np.zeros((30, 4, 2)), np.full(30, 4)
    for k in range(30):
        a, b = rng.uniform(0, 70, 2) * [1, -1], rng.uniform(0, 70, 2) * [1, -1]
        polys[k] = ground_risk_corners(a, b, rng.uniform(2, 15))
    owner, rows, cols, _, _ = convex_cell_areas_many(polys, counts, 0.0, 0.0, d, (7, 7))
    which = rng.integers(0, 3, len(owner))
    got = polygon_cell_window_areas(polys, counts, owner, rows, cols, d, zones, which)
    boxes = shapely.box(cols * d, -(rows + 1) * d, (cols + 1) * d, -rows * d)
    want = shapely.area(shapely.intersection(shapely.intersection(boxes, shapely.polygons(polys[owner])),
                                             zones[which]))
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-9)
    assert (want > 0).sum() > 20 and (want == 0).sum() > 5


def test_axis_moments_many_is_axis_moments_of_each():
    rng = np.random.default_rng(2)
    geoms = [shapely.box(0, 0, 3, 2), shapely.Point(1, 1).buffer(2).difference(shapely.box(0, 0, 1, 1)),
             shapely.MultiPolygon([shapely.box(5, 5, 6, 7), shapely.box(8, 8, 9, 9)]),
             shapely.GeometryCollection([shapely.box(1, 1, 2, 2), shapely.LineString([(0, 0), (1, 1)]),
                                         shapely.MultiPolygon([shapely.box(3, 3, 4, 5)])]),
             Polygon(), shapely.LineString([(0, 0), (2, 1)])]
    origins = rng.uniform(-5, 5, (len(geoms), 2))
    axes = rng.normal(size=(len(geoms), 2))
    axes /= np.hypot(*axes.T)[:, None]
    got = axis_moments_many(np.array(geoms, dtype=object), origins, axes)
    for k, g in enumerate(geoms):
        np.testing.assert_allclose(got[k], axis_moments(g, origins[k], axes[k]), rtol=1e-13, atol=1e-12)


def test_segment_areas_time_shares_are_segment_area_time_share():
    omega = np.array([[1.0, 0.0, 0.0], [0.9, 0.3, -0.15], [1.2, -0.5, 0.3]])
    starts = np.array([[0.0, 0.0], [1.0, 2.0], [-3.0, 1.0]])
    axes = np.array([[1.0, 0.0], [0.6, 0.8], [0.0, 1.0]])
    lengths = np.array([10.0, 7.0, 4.0])
    polys = np.array([shapely.box(-1, -2, 11, 2), shapely.box(-5, -5, 10, 10), shapely.box(-6, 0, 1, 6)], dtype=object)
    batch = SegmentAreas(polys, np.array([48.0, 225.0, 42.0]), starts, axes, lengths, omega)
    geoms = np.array([shapely.box(0, -1, 4, 1), shapely.box(0, 0, 5, 5), Polygon(), shapely.box(-4, 2, 0, 5),
                      shapely.box(2, -1, 9, 1)], dtype=object)
    owner = np.array([0, 1, 1, 2, 0])
    got = batch.time_shares(geoms, owner)
    xs, ys = np.array([0.5, 3.0, -1.0, 4.0]), np.array([0.0, 4.0, 3.0, 1.0])
    pts_owner = np.array([0, 1, 2, 1])
    w = batch.weights_at(pts_owner, xs, ys)
    for k in range(3):
        one = SegmentArea(polys[k], None, batch.area_m2[k], starts[k], axes[k], lengths[k], omega[k])
        for j in np.flatnonzero(owner == k):
            assert got[j] == pytest.approx(one.time_share(geoms[j]), rel=1e-13, abs=1e-15)
        for j in np.flatnonzero(pts_owner == k):
            assert w[j] == one.weights_at(xs[j], ys[j])


def test_own_zones_of_the_same_name_and_an_unknown_one(city):
    """Zones of two airports share names (their times add up, as one segment's did), and a zone
    whose name has no aircraft density is refused by name, even far from the plan."""
    from skyrisk.models.airspace.zones import Zone

    plan = _mixed_plan(city, n=100, seed=9)
    x0, y0, x1, y1 = city.grid.bounds
    near = [Zone("warning", shapely.box(x0, y0, (x0 + x1) / 2, y1), 0.0, 100.0),
            Zone("enhanced_warning", shapely.box(x0, y0, x1, (y0 + y1) / 2)),
            Zone("warning", shapely.box(x0 + 500, y0 + 500, x1, y1), 50.0, 400.0)]
    layers = Layers(grid=city.grid, airports=near)
    table = assess(plan, city.vehicle, layers, allow_outside=True)
    assert (table["air_aircraft_per_fh"] > 0).sum() > 50
    assert_same_as_reference(table, reference_assess(plan, city.vehicle, layers))
    far = Layers(grid=city.grid, airports=[*near, Zone("heliport", shapely.box(x1 + 1e4, y1, x1 + 2e4, y1 + 1e4))])
    for run in (lambda: assess(plan, city.vehicle, far, allow_outside=True),
                lambda: reference_assess(plan, city.vehicle, far)):
        with pytest.raises(ValueError, match="aircraft_density has no value for zone 'heliport'"):
            run()
