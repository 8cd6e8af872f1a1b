"""PopulationGrid: conventions, transforms, crop, aggregate, validation; synthetic generators."""

from __future__ import annotations

import numpy as np
import pytest

from skyrisk.crs import check_metric_crs, utm_epsg_for
from skyrisk.population import PopulationGrid
from skyrisk.scenarios import DENSITY_CLASSES, paper_instance, synthetic_city


def make(people=None, **kw):
    people = np.arange(12, dtype=float).reshape(3, 4) if people is None else people
    args = dict(x0=1000.0, y0=5000.0, cell_size=10.0, crs=3006) | kw
    return PopulationGrid(people, **args)


def test_row_zero_is_north_and_cells_follow_design():
    g = make()
    assert g.bounds == (1000.0, 4970.0, 1040.0, 5000.0)
    # Cell (i, j) covers [x0 + jδ, x0 + (j+1)δ] × [y0 − (i+1)δ, y0 − iδ].
    i, j = g.cell_of([1000.0, 1039.9, 1015.0], [4999.9, 4970.1, 4985.0])
    assert i.tolist() == [0, 2, 1] and j.tolist() == [0, 3, 1]
    x, y = g.cell_centre(2, 3)
    assert (float(x), float(y)) == (1035.0, 4975.0)
    assert g.contains([1000.0, 1040.0, 999.9], [4970.0, 5000.0, 4980.0]).tolist() == [True, True, False]


def test_world_cell_round_trip_random():
    rng = np.random.default_rng(3)
    g = make(np.ones((40, 30)), x0=565_123.5, y0=6_496_007.25, cell_size=13.0)
    i = rng.integers(0, 40, 200)
    j = rng.integers(0, 30, 200)
    x, y = g.cell_centre(i, j)
    ii, jj = g.cell_of(x, y)
    assert (ii == i).all() and (jj == j).all()


def test_people_are_copied_and_read_only():
    src = np.ones((2, 2))
    g = make(src)
    src[0, 0] = 99
    assert g.people[0, 0] == 1
    with pytest.raises(ValueError):
        g.people[0, 0] = 5


@pytest.mark.parametrize(
    "people, message",
    [
        (np.array([[1.0, -1.0]]), "cell \\(row 0, column 1\\) holds -1.0"),
        (np.array([[np.nan, 1.0]]), "finite and ≥ 0"),
        (np.array([[np.inf, 1.0]]), "finite and ≥ 0"),
        (np.ones(3), "2-D array"),
        (np.ones((0, 3)), "non-empty"),
    ],
)
def test_bad_counts(people, message):
    with pytest.raises(ValueError, match=message):
        make(people)


@pytest.mark.parametrize("crs, message", [(4326, "geographic"), (999999, "EPSG code"), ("abc", "EPSG code"), (2263, "uses")])
def test_non_metric_crs_is_refused(crs, message):
    with pytest.raises(ValueError, match=message):
        make(crs=crs)


def test_cell_size_must_be_positive():
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="cell_size"):
            make(cell_size=bad)


def test_metric_crs_and_utm_zone():
    assert check_metric_crs(3006) == 3006
    assert check_metric_crs(None) is None
    assert utm_epsg_for(16.2, 58.6) == 32633
    assert utm_epsg_for(24.9, 60.2) == 32635
    assert utm_epsg_for(-70.0, -33.0) == 32719
    with pytest.raises(ValueError, match="lon, lat"):
        utm_epsg_for(200.0, 0.0)


def test_crop_widens_to_whole_cells_and_keeps_people_inside():
    g = make()
    c = g.crop(1012.0, 4981.0, 1028.0, 4999.0)
    assert c.bounds == (1010.0, 4980.0, 1030.0, 5000.0)
    assert c.people.tolist() == [[1.0, 2.0], [5.0, 6.0]]
    assert c.crop(*c.bounds).people.tolist() == c.people.tolist()
    with pytest.raises(ValueError, match="does not overlap"):
        g.crop(0, 0, 10, 10)
    with pytest.raises(ValueError, match="xmin < xmax"):
        g.crop(1030, 4980, 1010, 5000)


def test_aggregate_sums_and_pads():
    g = make()
    a = g.aggregate(2)
    assert a.cell_size == 20.0 and a.shape == (2, 2)
    assert a.people.tolist() == [[0 + 1 + 4 + 5, 2 + 3 + 6 + 7], [8 + 9, 10 + 11]]
    assert a.total == g.total and (a.x0, a.y0) == (g.x0, g.y0)
    assert g.aggregate(1).people.tolist() == g.people.tolist()
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="factor"):
            g.aggregate(bad)


def test_aggregate_random_keeps_total():
    rng = np.random.default_rng(11)
    for _ in range(20):
        g = make(rng.gamma(1.0, 5.0, tuple(rng.integers(1, 30, 2))))
        f = int(rng.integers(1, 7))
        assert g.aggregate(f).total == pytest.approx(g.total, rel=1e-12)


def test_paper_instance_shape_and_block():
    g = paper_instance()
    assert g.shape == (50, 50)
    block = g.people[17:32, 10:40]
    rest = g.people.copy()
    rest[17:32, 10:40] = 0
    assert block.shape == (15, 30) and (block == 100.0).all()
    assert rest.sum() == 50 * 50 - 15 * 30
    assert paper_instance(low=0.0).total == 100.0 * 15 * 30


def test_synthetic_city_is_seeded_and_sized_like_the_paper():
    g = synthetic_city(seed=0)
    assert g.shape == (250, 250) and g.cell_size == 13.0 and g.crs == 3006
    assert np.array_equal(synthetic_city(seed=0).people, g.people)
    assert not np.array_equal(synthetic_city(seed=1).people, g.people)
    density = g.people / 169e-6  # persons per km²
    levels = set(np.unique(density.round(6)))
    assert levels <= set(DENSITY_CLASSES) | {0.0}  # piecewise constant, like the paper's classes
    assert max(levels) == DENSITY_CLASSES[0]
    assert (g.people == 0).mean() > 0.05  # parks, the lake and the river hold nobody
    assert synthetic_city(seed=0, scale=2.0).total == pytest.approx(2 * g.total)
    with pytest.raises(ValueError, match="seed"):
        synthetic_city(seed="x")
    with pytest.raises(ValueError, match="scale"):
        synthetic_city(scale=0.0)
