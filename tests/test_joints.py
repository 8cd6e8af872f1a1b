"""Ground risk areas that meet at a vertex count each point of the ground once per pass (issue 21).

The oracle is shapely's flat-capped, mitre-joined buffer of the polyline: the union of the mitred
quadrilaterals of :func:`skyrisk.models.ground_risk.ground_risk_quadrilateral` must be it, with no
overlap between them; and :func:`skyrisk.assessment.risk.assess` must count the people under it,
cell by cell (shapely intersection areas), where the paper's rectangles (``joints="su2022"``)
count the inner corner of a turn twice.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from skyrisk.assessment.layers import Layers
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.risk import assess
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.models.ground_risk import ground_risk_parameters, ground_risk_quadrilateral, mitre_joints
from skyrisk.population.grid import PopulationGrid

EPSG = 3006
X0, Y0 = 500000.0, 6500000.0


def _polyline(rng, n, turn_max_deg=80.0, r=40.0):
    heading = rng.uniform(0, 2 * np.pi)
    xy = [np.zeros(2)]
    for _ in range(n - 1):
        length = rng.uniform(4 * r, 12 * r)
        xy.append(xy[-1] + length * np.array([np.cos(heading), np.sin(heading)]))
        heading += np.radians(rng.uniform(-turn_max_deg, turn_max_deg))
    return np.array(xy)


@pytest.mark.parametrize("seed", range(8))
def test_mitred_areas_tile_shapelys_mitre_buffer(seed):
    rng = np.random.default_rng(seed)
    r = 40.0
    xy = _polyline(rng, int(rng.integers(3, 7)), r=r)
    n = len(xy) - 1
    mitred = mitre_joints(xy, [r] * n, [0.0] * n)
    assert mitred[1:-1].all() and not mitred[0] and not mitred[-1]
    quads = [Polygon(ground_risk_quadrilateral(xy[k], xy[k + 1], r, before=xy[k - 1] if k else None,
                                               after=xy[k + 2] if k + 2 <= n else None)) for k in range(n)]
    for k, q in enumerate(quads):
        assert q.is_valid and q.area == pytest.approx(2 * r * np.hypot(*(xy[k + 1] - xy[k])), rel=1e-12)
    union = shapely.union_all(quads)
    oracle = LineString(xy).buffer(r, cap_style="flat", join_style="mitre", mitre_limit=10.0)
    assert union.symmetric_difference(oracle).area <= 1e-9 * oracle.area
    assert sum(q.area for q in quads) == pytest.approx(union.area, rel=1e-9)  # no overlap


def test_where_joints_are_mitred():
    xy = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 500.0], [510.0, 0.0]])
    # 90° turn: mitred; a U-turn (≈ 179°): not
    np.testing.assert_array_equal(mitre_joints(xy, [40.0] * 3, [0.0] * 3), [False, True, False, False])
    # a 10 m segment is too short for the 40 m a 90° mitre takes from its inner side
    assert not mitre_joints(np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 10.0]]), [40.0] * 2, [0.0] * 2).any()
    # different half widths (altitudes) or drifts: their strips do not line up, no mitre
    assert not mitre_joints(xy[:3], [40.0, 30.0], [0.0, 0.0]).any()
    assert not mitre_joints(xy[:3], [40.0, 40.0], [0.0, 5.0]).any()
    assert mitre_joints(xy[:3], [40.0, 40.0], [5.0, 5.0])[1]


def _oracle_people(grid, geom):
    """Σ_cells people · area(cell ∩ geom) / δ²: shapely, cell by cell."""
    d = grid.cell_size
    rows, cols = np.indices(grid.shape)
    boxes = shapely.box(grid.x0 + cols * d, grid.y0 - (rows + 1) * d, grid.x0 + (cols + 1) * d, grid.y0 - rows * d)
    return float((grid.people * shapely.area(shapely.intersection(boxes, geom))).sum() / d**2)


@pytest.mark.parametrize("seed", range(4))
def test_assess_counts_the_people_under_the_mitred_strip_once(seed):
    rng = np.random.default_rng(50 + seed)
    grid = PopulationGrid(rng.gamma(0.8, 10.0, (80, 80)), X0, Y0, 25.0, EPSG)
    r = ground_risk_parameters("delivery_drone", 50.0).half_width_m
    local = _polyline(rng, 4, r=r)
    xy = local - local.mean(axis=0) + [X0 + 1000.0, Y0 - 1000.0]
    plan = FlightPlan.from_vertices(xy, EPSG, 50.0, 12.0)
    table = assess(plan, "delivery_drone", Layers(grid=grid), model=RiskModel(half_width=r))
    oracle = _oracle_people(grid, LineString(xy).buffer(r, cap_style="flat", join_style="mitre", mitre_limit=10.0))
    assert table["people_exposed"].sum() == pytest.approx(oracle, rel=1e-9)
    # the paper's rectangles: the inner corners twice, the outer wedges never
    paper = assess(plan, "delivery_drone", Layers(grid=grid), model=RiskModel(half_width=r, joints="su2022"))
    rects = [Polygon(c) for c in paper.geometry]
    twice = sum(_oracle_people(grid, rects[k].intersection(rects[k + 1])) for k in range(len(rects) - 1))
    missed = _oracle_people(grid, LineString(xy).buffer(r, cap_style="flat", join_style="mitre", mitre_limit=10.0)
                            .difference(shapely.union_all(rects)))
    assert paper["people_exposed"].sum() == pytest.approx(oracle + twice - missed, rel=1e-9)
    assert twice > 0 and missed > 0


def test_a_person_at_the_inner_corner_counts_once():
    people = np.zeros((80, 80))
    grid = PopulationGrid(people, X0, Y0, 25.0, EPSG)
    r = 40.0
    # a 90° left turn at (X0 + 1000, Y0 - 1000); the cell just inside the corner holds 100 people
    xy = np.array([[X0 + 400.0, Y0 - 1000.0], [X0 + 1000.0, Y0 - 1000.0], [X0 + 1000.0, Y0 - 400.0]])
    i, j = 39, 39  # the cell [975, 1000] × [-1000, -975] relative to the origin: inside the turn
    people[i, j] = 100.0
    grid = PopulationGrid(people, X0, Y0, 25.0, EPSG)
    plan = FlightPlan.from_vertices(xy, EPSG, 50.0, 12.0)
    mitre = assess(plan, "delivery_drone", Layers(grid=grid), model=RiskModel(half_width=r))
    paper = assess(plan, "delivery_drone", Layers(grid=grid), model=RiskModel(half_width=r, joints="su2022"))
    assert mitre["people_exposed"].sum() == pytest.approx(100.0, rel=1e-12)
    assert paper["people_exposed"].sum() == pytest.approx(200.0, rel=1e-12)


@pytest.mark.parametrize("cut", [30.0, 5.0, 0.5])
def test_cutting_a_leg_close_to_a_turn_changes_nothing(cut):
    """The mitre is the straight leg's, not the piece's: a collinear vertex within r·tan(θ/2) of a
    turn (where a piece alone could not take the mitre) leaves every count as it was."""
    rng = np.random.default_rng(7)
    grid = PopulationGrid(rng.gamma(0.8, 10.0, (80, 80)), X0, Y0, 25.0, EPSG)
    r = 40.0
    turn = np.array([X0 + 1000.0, Y0 - 1000.0])
    xy = np.array([turn - [600.0, 0.0], turn, turn + [0.0, 600.0]])
    cut_xy = np.array([xy[0], turn - [cut, 0.0], turn, xy[2]])
    model = RiskModel(half_width=r)
    whole = assess(FlightPlan.from_vertices(xy, EPSG, 50.0, 12.0), "delivery_drone", Layers(grid=grid), model=model)
    cut_t = assess(FlightPlan.from_vertices(cut_xy, EPSG, 50.0, 12.0), "delivery_drone", Layers(grid=grid), model=model)
    assert cut_t["people_exposed"].sum() == pytest.approx(whole["people_exposed"].sum(), rel=1e-9)
    assert cut_t["ground_people_per_flight"].sum() == pytest.approx(whole["ground_people_per_flight"].sum(), rel=1e-9)
    # the pieces tile the whole leg's mitred area
    union = shapely.union_all(list(cut_t.geometry))
    assert union.symmetric_difference(shapely.union_all(list(whole.geometry))).area < 1e-6


@pytest.mark.parametrize("cut", [30.0, 5.0, 0.5])
def test_every_piece_of_a_cut_leg_has_the_legs_rate_on_uniform_people(cut):
    """Over uniform people, every piece of a straight leg cut near a mitred turn has the leg's rate
    per flight hour and an area of exactly 2·r·L (found in review: a perpendicular cut gave a 0.5 m
    piece the whole corner, six times the leg's rate, and a false over-threshold flag)."""
    grid = PopulationGrid(np.full((80, 80), 4.0), X0, Y0, 25.0, EPSG)
    r = 40.0
    turn = np.array([X0 + 1000.0, Y0 - 1000.0])
    heading = np.radians(60.0)
    xy = np.array([turn - [600.0, 0.0], turn - [cut, 0.0], turn, turn + 600.0 * np.array([np.cos(heading),
                                                                                           np.sin(heading)])])
    table = assess(FlightPlan.from_vertices(xy, EPSG, 50.0, 12.0), "delivery_drone", Layers(grid=grid),
                   model=RiskModel(half_width=r))
    areas = np.array([g.area for g in table.geometry])
    np.testing.assert_allclose(areas, table["area_m2"], rtol=1e-9)
    rates = table["ground_people_per_fh"].to_numpy()
    # equal up to the cell clipping's rounding on a 0.5 m piece (~1e-9); it was 6× before the fix
    np.testing.assert_allclose(rates[:2], rates[0], rtol=1e-7)
    assert all(g.is_valid for g in table.geometry)
