"""Route families in plain words (issue 24): "passes north of the crowded area …", checked on
routes drawn by hand around the paper instance's block, in every direction of travel."""

from __future__ import annotations

import numpy as np
import pytest

from skyrisk.routing import COMPASS, compass, route_families
from skyrisk.scenarios import paper_instance

from .test_families_smoothing import hand_routes


@pytest.mark.parametrize("k", range(8))
def test_compass_by_hand(k):
    angle = k * np.pi / 4
    assert compass(np.cos(angle), np.sin(angle)) == COMPASS[k]
    assert compass(np.cos(angle + 0.3), np.sin(angle + 0.3)) == COMPASS[k]  # within 22.5°
    assert compass(np.cos(angle - 0.3), np.sin(angle - 0.3)) == COMPASS[k]


def _words(grid, routes):
    names, families, areas = route_families(grid, routes)
    by_name = {f.name: f.words for f in families}
    return [by_name[n] for n in names], areas


def test_around_the_north_and_the_south_going_east():
    grid = paper_instance()
    words, areas = _words(grid, hand_routes(grid))
    people = f"{float(f'{areas[0].people:.2g}'):,.0f}"
    assert words[0] == words[3] == "direct: past every crowded area on the same side as the straight line"
    assert words[1].startswith("passes north of the crowded area of about " + people + " people")
    assert words[2].startswith("passes south of the crowded area")


@pytest.mark.parametrize("turn", [1, 2, 3])
def test_the_words_turn_with_the_routes(turn):
    """The same routes rotated by 90°·turn about the grid's centre: "north" turns with them (west,
    south, east for a quarter, half and three quarters counter-clockwise)."""
    grid = paper_instance()
    xmin, ymin, xmax, ymax = grid.bounds
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    c, s = np.cos(turn * np.pi / 2), np.sin(turn * np.pi / 2)
    rot = np.array([[c, -s], [s, c]])
    # The grid is square and the block central, so the rotated block is where the rotated grid has it.
    people = np.rot90(grid.people, turn)
    turned = type(grid)(people, grid.x0, grid.y0, grid.cell_size, crs=grid.crs)
    routes = [(r - centre) @ rot.T + centre for r in hand_routes(grid)]
    words, _ = _words(turned, routes)
    north, south = {1: ("west", "east"), 2: ("south", "north"), 3: ("east", "west")}[turn]
    assert words[1].startswith(f"passes {north} of the crowded area")
    assert words[2].startswith(f"passes {south} of the crowded area")
    assert words[0].startswith("direct")


def test_flying_over_what_the_straight_line_avoids():
    grid = paper_instance()
    xmin, ymin, xmax, ymax = grid.bounds
    d = grid.cell_size
    # The straight line along the north edge passes the block; a detour dips over it.
    y = grid.y0 - 2 * d
    s, t = (xmin + d / 2, y), (xmax - d / 2, y)
    mid = ((xmin + xmax) / 2, (ymin + ymax) / 2)
    words, _ = _words(grid, [np.array([s, t]), np.array([s, mid, t])])
    assert words[1].startswith("flies over the crowded area")
    assert "south of the middle of the way" in words[1]
