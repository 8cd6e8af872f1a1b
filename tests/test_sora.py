"""JARUS SORA 2.5 intrinsic ground risk class: the table, its bands and columns, per segment."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from skyrisk.assessment import (
    DENSITY_BANDS_PER_KM2,
    DIMENSION_LIMITS_M,
    IGRC_ROWS,
    IGRC_TABLE,
    NO_GROUND_RISK_AREA,
    NOT_APPLICABLE,
    SEGMENT_IGRC_COLUMNS,
    SPEED_LIMITS_M_S,
    assess,
    density_row,
    igrc,
    igrc_column,
    segment_igrc,
)
from skyrisk.flightplan import FlightPlan
from skyrisk.population import PopulationGrid

# --- the table as entered -------------------------------------------------------------------------


def test_table_as_entered():
    expected = [
        [1, 1, 2, 3, 3],
        [2, 3, 4, 5, 6],
        [3, 4, 5, 6, 7],
        [4, 5, 6, 7, 8],
        [5, 6, 7, 8, 9],
        [6, 7, 8, 9, 10],
        [7, 8, NOT_APPLICABLE, NOT_APPLICABLE, NOT_APPLICABLE],
    ]
    assert IGRC_TABLE.tolist() == expected
    assert IGRC_TABLE.dtype == np.int64
    assert len(IGRC_ROWS) == IGRC_TABLE.shape[0]
    assert DIMENSION_LIMITS_M == (1.0, 3.0, 8.0, 20.0, 40.0)
    assert SPEED_LIMITS_M_S == (25.0, 35.0, 75.0, 120.0, 200.0)
    with pytest.raises(ValueError):
        IGRC_TABLE[0, 0] = 5  # read-only


# --- bands --------------------------------------------------------------------------------------

EDGES = [
    (0.0, 1),
    (4.999, 1),
    (5.0, 2),
    (49.999, 2),
    (50.0, 3),
    (499.99, 3),
    (500.0, 4),
    (4_999.9, 4),
    (5_000.0, 5),
    (49_999.9, 5),
    (50_000.0, 6),
    (1e7, 6),
]
"""(density, row): a band's bound belongs to the next band."""


@pytest.mark.parametrize("density, row", EDGES)
def test_density_rows_at_band_edges(density, row):
    assert density_row(density) == row
    assert density_row(density, controlled=True) == 0


@pytest.mark.parametrize("column, dim, speed", [(0, 0.6, 6.5), (1, 3.0, 35.0), (2, 8.0, 75.0),
                                                  (3, 20.0, 120.0), (4, 40.0, 200.0)])
def test_lookups_at_band_edges_in_every_column(column, dim, speed):
    densities = np.array([d for d, _ in EDGES])
    rows = np.array([r for _, r in EDGES])
    got = igrc(densities, dim, speed)
    assert got.tolist() == IGRC_TABLE[rows, column].tolist()
    assert igrc(densities, dim, speed, controlled=True).tolist() == [IGRC_TABLE[0, column]] * len(EDGES)


def test_hand_picked_cells():
    assert igrc(1_000.0, 0.6, 20.0) == 5  # < 5,000, 1 m
    assert igrc(1_000.0, 2.0, 30.0) == 6  # < 5,000, 3 m
    assert igrc(3.0, 15.0, 100.0) == 5  # < 5, 20 m
    assert igrc(20_000.0, 40.0, 150.0) == 10  # < 50,000, 40 m
    assert igrc(100_000.0, 0.9, 24.0) == 7  # ≥ 50,000, 1 m
    assert igrc(100_000.0, 2.5, 24.0) == 8  # ≥ 50,000, 3 m
    assert igrc(0.0, 10.0, 50.0, controlled=True) == 3


# --- columns ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "dim, speed, column",
    [
        (0.6, 6.5, 0),  # the delivery drone
        (1.0, 25.0, 0),  # both limits inclusive
        (1.0 + 1e-9, 25.0, 1),  # the dimension governs
        (0.5, 25.0 + 1e-9, 1),  # the speed governs
        (0.5, 30.0, 1),
        (5.0, 20.0, 2),
        (0.3, 70.0, 2),
        (2.0, 100.0, 3),
        (19.0, 5.0, 3),
        (25.0, 10.0, 4),
        (40.0, 200.0, 4),
        (1.0, 121.0, 4),
    ],
)
def test_column_is_the_larger_of_the_two_categories(dim, speed, column):
    assert igrc_column(dim, speed) == column
    assert igrc(100.0, dim, speed) == IGRC_TABLE[3, column]


# --- the 250 g rule -----------------------------------------------------------------------------


def test_250_g_rule():
    assert igrc(100_000.0, 0.2, 25.0, mass_kg=0.25) == 1
    assert igrc(1e9, 0.2, 10.0, mass_kg=0.1) == 1
    assert igrc(100_000.0, 0.2, 25.0, mass_kg=0.2501) == 7  # heavier: the table
    assert igrc(100_000.0, 0.2, 25.1, mass_kg=0.2) == 8  # faster: the table (3 m column by speed)
    assert igrc(100_000.0, 0.2, 25.0) == 7  # no mass given: no rule
    assert igrc([1.0, 1e3, 1e6], 0.2, 20.0, mass_kg=0.249).tolist() == [1, 1, 1]
    # Even in a column-0 grey-free row the rule wins over the controlled-ground class.
    assert igrc(0.0, 0.2, 20.0, mass_kg=0.2, controlled=True) == 1


# --- vectorisation ------------------------------------------------------------------------------


def test_vectorised_over_density():
    d = np.array([[0.0, 10.0, 100.0], [1_000.0, 10_000.0, 100_000.0]])
    got = igrc(d, 0.6, 6.5)
    assert isinstance(got, np.ndarray) and got.dtype == np.int64 and got.shape == (2, 3)
    assert got.tolist() == [[2, 3, 4], [5, 6, 7]]
    assert igrc([4.0, 5.0], 2.0, 20.0).tolist() == [3, 4]
    scalar = igrc(np.float64(10.0), 0.6, 6.5)
    assert type(scalar) is int and scalar == 3
    ctl = igrc(d, 0.6, 6.5, controlled=np.array([True, False, False]))
    assert ctl.tolist() == [[1, 3, 4], [1, 6, 7]]
    assert np.asarray(density_row(d)).shape == (2, 3)


# --- out of scope -------------------------------------------------------------------------------


def test_grey_cells_give_the_sentinel_or_raise():
    assert igrc(50_000.0, 8.0, 20.0) == NOT_APPLICABLE
    assert igrc(49_999.0, 8.0, 20.0) == 8
    assert igrc(60_000.0, 1.0, 76.0) == NOT_APPLICABLE  # the speed puts it in the 8 m column
    assert igrc([10.0, 60_000.0], 10.0, 50.0).tolist() == [6, NOT_APPLICABLE]  # 20 m column
    with pytest.raises(ValueError, match="outside the SORA"):
        igrc([10.0, 60_000.0], 10.0, 50.0, not_applicable="raise")
    assert igrc([10.0, 40_000.0], 10.0, 50.0, not_applicable="raise").tolist() == [6, 9]
    with pytest.raises(ValueError, match="not_applicable"):
        igrc(10.0, 1.0, 10.0, not_applicable="ignore")


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        ((10.0, 40.1, 10.0), {}, "characteristic_dimension_m"),
        ((10.0, 1.0, 200.1), {}, "max_speed_m_s"),
        ((10.0, 0.0, 10.0), {}, "characteristic_dimension_m"),
        ((10.0, 1.0, math.nan), {}, "max_speed_m_s"),
        ((-1.0, 1.0, 10.0), {}, "density_per_km2"),
        (([1.0, math.nan], 1.0, 10.0), {}, "density_per_km2"),
        (("many", 1.0, 10.0), {}, "density_per_km2"),
        ((10.0, 1.0, 10.0), {"mass_kg": 0.0}, "mass_kg"),
        ((10.0, 1.0, 10.0), {"controlled": "yes"}, "controlled"),
    ],
)
def test_out_of_scope_and_bad_arguments_raise(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        igrc(*args, **kwargs)


# --- per segment --------------------------------------------------------------------------------

EPSG = 32633
X0, Y0 = 500_000.0, 6_500_200.0
CELL = 10.0


def _cells(per_km2):
    return per_km2 * CELL * CELL / 1e6


@pytest.fixture(scope="module")
def small():
    """20×20 cells of 10 m at 100 people/km²; a 3,000 people/km² cell the first segment's area
    overlaps by 6.4 m, a 60,000 people/km² cell just beyond its edge (row 7)."""
    people = np.full((20, 20), _cells(100.0))
    people[8, 5] = _cells(3_000.0)
    people[7, 6] = _cells(60_000.0)
    grid = PopulationGrid(people, X0, Y0, CELL, EPSG)
    y = Y0 - 105.0  # the middle of row 10; the area (half-width 21.44 m) reaches y0 − 83.56, row 8
    xy = np.array([[X0 + 20.0, y], [X0 + 150.0, y], [X0 + 150.0, Y0 - 190.0], [X0 + 230.0, Y0 - 190.0]])
    plan = FlightPlan.from_vertices(xy, EPSG, 50.0, 6.5)
    return grid, plan


def _oracle_max_density(grid, polygon):
    """Largest density [people/km²] of the cells whose square meets the polygon with positive area."""
    best = 0.0
    nrows, ncols = grid.shape
    for i in range(nrows):
        for j in range(ncols):
            cell = box(grid.x0 + j * CELL, grid.y0 - (i + 1) * CELL, grid.x0 + (j + 1) * CELL, grid.y0 - i * CELL)
            if shapely.intersection(cell, polygon).area > 0:
                best = max(best, grid.people[i, j] / CELL**2 * 1e6)
    return best


def test_segment_igrc_takes_the_densest_cell_under_the_area(small):
    grid, plan = small
    out = segment_igrc(plan, grid, "delivery_drone")
    assert tuple(c for c in out.columns if c != "geometry") == SEGMENT_IGRC_COLUMNS
    assert out["segment"].tolist() == [0, 1, 2]
    first = out.iloc[0]
    assert first["max_density_per_km2"] == pytest.approx(3_000.0)  # not the 60,000 cell beyond
    assert first["density_row"] == "< 5,000"
    assert first["igrc"] == 5
    for k, polygon in enumerate(out.geometry.values):
        assert out["max_density_per_km2"].iloc[k] == pytest.approx(_oracle_max_density(grid, polygon))
    assert out.attrs["column"] == 0
    assert out.attrs["max_speed_m_s"] == 6.5
    assert out.attrs["mass_kg"] == 1.4
    assert out.attrs["igrc_max"] == int(out["igrc"].max())
    # The last segment runs to the grid's east edge (x0 + 200 m): part of its area lies outside.
    assert out["outside_fraction"].iloc[2] > 0.0
    assert out["outside_fraction"].iloc[0] == pytest.approx(0.0, abs=1e-12)


def test_segment_igrc_from_a_table_equals_from_the_plan(small):
    grid, plan = small
    table = assess(plan, "delivery_drone", grid, allow_outside=True)  # its last segment reaches the edge
    a = segment_igrc(plan, grid, "delivery_drone")
    b = segment_igrc(table, grid, "delivery_drone")
    assert a.drop(columns="geometry").equals(b.drop(columns="geometry"))


def test_segment_igrc_options(small):
    grid, plan = small
    table = assess(plan, "delivery_drone", grid, allow_outside=True)  # its last segment reaches the edge
    assert segment_igrc(table, grid, "delivery_drone", max_speed=30.0)["igrc"].iloc[0] == 6  # 3 m column
    assert segment_igrc(table, grid, "delivery_drone", controlled=True)["igrc"].tolist() == [1, 1, 1]
    per_segment = segment_igrc(table, grid, "delivery_drone", controlled=np.array([True, False, False]))
    assert per_segment["density_row"].iloc[0] == IGRC_ROWS[0]
    assert segment_igrc(table, grid, "delivery_drone", mass=0.2)["igrc"].tolist() == [1, 1, 1]
    with pytest.raises(ValueError, match="controlled"):
        segment_igrc(table, grid, "delivery_drone", controlled=np.array([True, False]))
    with pytest.raises(ValueError, match="max_speed"):
        segment_igrc(table, grid, "delivery_drone", max_speed=250.0)
    with pytest.raises(ValueError, match="table_or_plan"):
        segment_igrc(table.drop(columns="speed_m_s"), grid, "delivery_drone")
    other = PopulationGrid(grid.people, 565_000.0, 6_496_000.0, CELL, 3006)
    with pytest.raises(ValueError, match="EPSG"):
        segment_igrc(table, other, "delivery_drone")


def test_segment_igrc_grey_cells_and_ground_segments(small):
    grid, _ = small
    y = Y0 - 75.0  # the middle of row 7, over the 60,000 people/km² cell
    xy = np.array([[X0 + 20.0, y], [X0 + 40.0, y], [X0 + 120.0, y]])
    plan = FlightPlan.from_vertices(xy, EPSG, [0.0, 0.0, 50.0], 6.5)
    out = segment_igrc(plan, grid, "delivery_drone", characteristic_dimension=10.0)
    assert out.attrs["column"] == 3
    ground, flown = out.iloc[0], out.iloc[1]
    assert math.isnan(ground["max_density_per_km2"]) and ground["igrc"] == NO_GROUND_RISK_AREA
    assert ground["density_row"] == "none"
    assert flown["max_density_per_km2"] == pytest.approx(60_000.0)
    assert flown["igrc"] == NOT_APPLICABLE
    assert out.attrs["igrc_max"] == NOT_APPLICABLE
    with pytest.raises(ValueError, match="outside the SORA"):
        segment_igrc(plan, grid, "delivery_drone", characteristic_dimension=10.0, not_applicable="raise")
    assert segment_igrc(plan, grid, "delivery_drone")["igrc"].tolist() == [NO_GROUND_RISK_AREA, 7]


def test_density_bands_are_the_tables():
    assert DENSITY_BANDS_PER_KM2 == (5.0, 50.0, 500.0, 5_000.0, 50_000.0)
    assert IGRC_ROWS[1:] == ("< 5", "< 50", "< 500", "< 5,000", "< 50,000", "≥ 50,000")
