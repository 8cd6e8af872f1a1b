"""skyrisk.geometry.convex.convex_cell_areas against shapely, and its memory for polygons larger than the grid.

The kernel sizes its output from the polygon's bounding box; before the box was clipped to the
grid, a plan across a continent over a city's 13 m cells asked numpy for hundreds of GiB (issue 22).
The oracle: shapely's area of the polygon ∩ each cell box (tests/oracles.py).
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from skyrisk.geometry.convex import _capacity, convex_cell_areas
from skyrisk.geometry.rectangle import rectangle_corners
from tests.oracles import cell_boxes

X0, Y0, D, SHAPE = -1600.0, 1600.0, 13.0, (250, 250)


def _oracle(corners):
    boxes = cell_boxes(X0, Y0, D, SHAPE)
    return shapely.area(shapely.intersection(boxes, Polygon(corners)))


@pytest.mark.parametrize("seed", range(6))
def test_cell_areas_match_shapely_for_polygons_of_any_size(seed):
    rng = np.random.default_rng(seed)
    scale = [100.0, 3000.0, 2e6][seed % 3]  # inside the grid, about its size, a continent
    a = rng.uniform(-scale, scale, 2)
    b = rng.uniform(-scale, scale, 2)
    corners = rectangle_corners(a, b, float(rng.uniform(5.0, 200.0)))
    rows, cols, areas, _ = convex_cell_areas(corners, X0, Y0, D, SHAPE)
    want = _oracle(corners)
    got = np.zeros(SHAPE)
    got[rows, cols] = areas
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * D * D)
    # no more room asked for than the grid has (plus its margin)
    assert _capacity(corners[:, 0], corners[:, 1], X0, Y0, D, SHAPE) <= SHAPE[0] * SHAPE[1]


def test_a_polygon_beside_the_grid_asks_for_one_cell():
    corners = rectangle_corners((1e6, 1e6), (2e6, 2e6), 50.0)
    assert _capacity(corners[:, 0], corners[:, 1], X0, Y0, D, SHAPE) == 1
    rows, _, areas, area = convex_cell_areas(corners, X0, Y0, D, SHAPE)
    assert rows.size == 0 and area == pytest.approx(2 * 50.0 * np.hypot(1e6, 1e6))
