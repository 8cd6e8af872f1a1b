"""Scenarios: the embedded ones build, the synthetic city's layers agree with its population,
and the SCB grids load from ../shared/data when it is there."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Point, box

import skyrisk.scenarios.city as built
from skyrisk.scenarios import (
    SCENARIOS,
    Scenario,
    default_scenario,
    get_scenario,
    scenarios_table,
    synthetic_city_layers,
)

BUILT_BY_CODE = ("synthetic-city", "paper-instance")


@pytest.fixture(scope="module")
def city() -> Scenario:
    return get_scenario("synthetic-city")


def _grid_box(grid):
    return box(*grid.bounds)


# --- every scenario ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILT_BY_CODE)
def test_embedded_scenarios_build(name):
    s = get_scenario(name)
    assert isinstance(s, Scenario) and s.name == name and s.description
    xmin, ymin, xmax, ymax = s.grid.bounds
    for x, y in (s.start, s.goal):
        assert xmin <= x <= xmax and ymin <= y <= ymax
    assert s.r > 0 and s.sigma > 0 and s.grid.total > 0
    assert get_scenario(name) is s  # cached


def test_registry_and_default():
    assert set(SCENARIOS) == {"synthetic-city", "paper-instance", "helsinki", "norrkoping", "ockero", "vastervik"}
    assert default_scenario() is get_scenario("synthetic-city")


def test_unknown_scenario_lists_valid_names():
    with pytest.raises(ValueError) as exc:
        get_scenario("atlantis")
    for name in SCENARIOS:
        assert repr(name) in str(exc.value)
    assert "'atlantis'" in str(exc.value)


def test_code_built_scenarios_refuse_a_grid_path(tmp_path):
    with pytest.raises(ValueError, match="takes no grid_path"):
        get_scenario("synthetic-city", grid_path=tmp_path / "x.geojson")


def test_scenarios_table():
    rows = scenarios_table()
    assert [r["name"] for r in rows] == list(SCENARIOS)
    keys = {"name", "description", "available", "grid_shape", "cell_size_m", "crs", "has_zones", "has_roads",
            "has_airports", "has_tfrs"}
    for row in rows:
        assert keys <= set(row)
    city_row = rows[0]
    assert city_row["grid_shape"] == (250, 250) and city_row["cell_size_m"] == 13.0
    assert city_row["crs"] == "EPSG:3006"
    assert all(city_row[k] for k in ("has_zones", "has_roads", "has_airports", "has_tfrs"))
    paper = rows[1]
    assert paper["crs"] is None and not any(paper[k] for k in ("has_zones", "has_roads", "has_airports", "has_tfrs"))


# --- the synthetic city's layers --------------------------------------------------------------


def test_city_builds_deterministically():
    # How fast it builds is measured by benchmarks/scenario_load.py, not asserted here.
    built.synthetic_city_scenario.cache_clear()
    a = built.synthetic_city_scenario(0)
    built.synthetic_city_scenario.cache_clear()
    b = built.synthetic_city_scenario(0)
    assert a is not b
    np.testing.assert_array_equal(a.grid.people, b.grid.people)
    assert a.zones.geom_equals(b.zones).all() and list(a.zones.zone_class) == list(b.zones.zone_class)
    assert a.roads.geom_equals(b.roads).all()
    assert a.airports[0].zones[0].polygon.equals(b.airports[0].zones[0].polygon)
    assert a.tfrs == b.tfrs
    c = built.synthetic_city_scenario(1)  # another seed: other districts, still a valid city
    assert not np.array_equal(c.grid.people, a.grid.people)
    from skyrisk.models import validate_zones

    validate_zones(c.zones)
    assert c.zones.union_all().symmetric_difference(_grid_box(c.grid)).area < 1e-3
    built.synthetic_city_scenario.cache_clear()


def test_layers_agree_with_the_population(city):
    layers = synthetic_city_layers(0, city.grid.shape)
    np.testing.assert_allclose(layers.density * city.grid.cell_size**2 / 1e6, city.grid.people, rtol=1e-12)


def test_city_zones_tile_the_grid_and_agree_with_the_population(city):
    from skyrisk.models import ZONE_CLASSES, validate_zones

    zones = validate_zones(city.zones)  # valid classes, polygons, no overlaps
    assert set(zones.zone_class) <= set(ZONE_CLASSES)
    assert {"residential", "commercial", "industrial", "education", "medical", "green", "water"} <= set(zones.zone_class)
    assert zones.crs.to_epsg() == 3006
    frame = _grid_box(city.grid)
    assert zones.union_all().symmetric_difference(frame).area < 1e-6 * frame.area
    # every cell's centre lies in one zone; populated districts in built-up zones, empty cells in green/water
    grid = city.grid
    i, j = np.nonzero(np.ones(grid.shape, dtype=bool))
    x, y = grid.cell_centre(i, j)
    import geopandas as gpd

    pts = gpd.GeoDataFrame(geometry=gpd.points_from_xy(x, y), crs=zones.crs)
    hit = gpd.sjoin(pts, zones[["zone_class", "density", "geometry"]], predicate="within", how="left")
    assert len(hit) == grid.people.size and hit.zone_class.notna().all()
    people = np.asarray(grid.people)[i, j]
    density = people / grid.cell_size**2
    built_up = hit.zone_class.isin(["residential", "commercial", "industrial", "education", "medical"]).to_numpy()
    assert built_up[density >= 1000 / 1e6].all()  # ≥ 1,000 residents/km²
    assert hit.zone_class.isin(["green", "water"]).to_numpy()[people == 0].all()
    np.testing.assert_allclose(hit.density.to_numpy(), density, rtol=1e-9, atol=1e-15)
    # the zones' people add up to the grid's
    np.testing.assert_allclose((zones.density * zones.area).sum(), grid.total, rtol=1e-9)


def test_city_roads_validate(city):
    from skyrisk.models import ROAD_CLASSES, validate_roads

    roads = validate_roads(city.roads)
    assert roads.crs.to_epsg() == 3006
    assert set(roads.road_class) == {"primary", "secondary", "trunk"} <= set(ROAD_CLASSES)
    speeds = roads.groupby("road_class").speed_m_s.unique()
    assert speeds["primary"] == pytest.approx([50 / 3.6]) and speeds["trunk"] == pytest.approx([70 / 3.6])
    frame = _grid_box(city.grid).buffer(20.0)
    assert roads.within(frame).all()
    # no road on the lake (the river is bridged): the lake's cells as boxes
    import shapely

    grid = city.grid
    layers = synthetic_city_layers(0, grid.shape)
    i, j = np.nonzero(layers.lake)
    assert len(i) > 0
    d = grid.cell_size
    x0, y0 = grid.x0 + j * d, grid.y0 - (i + 1) * d
    lake = shapely.union_all(shapely.box(x0, y0, x0 + d, y0 + d))
    assert roads.intersection(lake).area.sum() < 1e-6
    river_cells = layers.river & ~layers.lake
    i, j = np.nonzero(river_cells)
    x0, y0 = grid.x0 + j * d, grid.y0 - (i + 1) * d
    assert roads.intersects(shapely.union_all(shapely.box(x0, y0, x0 + d, y0 + d))).any()  # bridges


def test_city_airport_at_the_edge_and_tfr_inside(city):
    from skyrisk.models import AirportZones, TemporaryFlightRestriction

    (airport,) = city.airports
    assert isinstance(airport, AirportZones) and airport.epsg == 3006 and airport.runways == ("09/27",)
    frame = _grid_box(city.grid)
    restricted = airport["runway_restricted"].polygon
    # 2,000 m × (45 + 2·50) m, just outside the southern edge
    assert restricted.area == pytest.approx(2000 * 145, rel=1e-3)
    assert 0 < frame.distance(restricted) <= 100.0
    assert airport["altitude_60m"].polygon.intersects(frame)
    assert frame.within(airport["warning"].polygon)
    (tfr,) = city.tfrs
    assert isinstance(tfr, TemporaryFlightRestriction) and tfr.epsg == 3006
    assert tfr.polygon().within(frame)
    medical = city.zones[city.zones.zone_class == "medical"].union_all()
    assert medical.contains(Point(tfr.x, tfr.y))


def test_assess_across_the_city(city):
    from skyrisk.assessment import assess, assessment_totals
    from skyrisk.flightplan import FlightPlan

    plan = FlightPlan.from_vertices(np.array([city.start, city.goal]), 3006, 50.0, 10.0)
    table = assess(plan, city.vehicle, city)
    totals = assessment_totals(table)
    assert totals["ground_people_per_flight"] > 0
    assert totals["ground_vehicles_per_flight"] > 0
    assert totals["air_aircraft_per_flight"] > 0  # inside the airport's warning circles
    tfr = city.tfrs[0]
    through = FlightPlan.from_vertices(np.array([city.start, (tfr.x, tfr.y), city.goal]), 3006, 50.0, 10.0)
    totals = assessment_totals(assess(through, city.vehicle, city))
    assert totals["air_tfr_per_flight"] > 0


# --- Statistics Sweden's grids ----------------------------------------------------------------


def test_norrkoping_from_shared_data(shared_data):
    path = shared_data / "norrkoping_scb_100m.geojson"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    s = get_scenario("norrkoping", grid_path=path)
    assert get_scenario("norrkoping") is s  # the default path is the same file, cached
    assert s.grid.total == pytest.approx(117_180)
    assert s.grid.cell_size == 100.0 and s.grid.crs == 3006
    assert s.r == 120.0 and s.sigma == 500.0
    (essp,) = s.airports
    assert essp.airport == "ESSP" and essp.epsg == 3006
    frame = _grid_box(s.grid)
    for name in ("runway_restricted", "altitude_60m", "altitude_150m"):
        assert essp[name].polygon.within(frame), name
    assert essp["warning"].polygon.intersects(frame)
    # The paper's start and goal, from its map registered on this grid (skyrisk.population.registration).
    assert s.start == pytest.approx((567_300.76, 6_496_202.29), abs=0.01)
    assert s.goal == pytest.approx((571_087.02, 6_493_332.06), abs=0.01)
    assert s.grid.contains(*s.start) and s.grid.contains(*s.goal)


def test_paper_map_registers_on_the_scb_grid(shared_data):
    from skyrisk.population import (
        PAPER_DENSITY_CLASSES,
        PAPER_NORRKOPING_ORIGIN,
        PAPER_PERSONS_PER_WEIGHT,
        PAPER_PIXEL_SIZE,
        load,
        load_class_image,
        register_translation,
    )

    image = load_class_image(shared_data / "paper_norrkoping_density_classes.png", PAPER_DENSITY_CLASSES,
                             PAPER_PIXEL_SIZE, PAPER_PERSONS_PER_WEIGHT)
    scb = load(shared_data / "norrkoping_scb_100m.geojson", column="B")
    reg = register_translation(image, scb)
    assert (reg.x0, reg.y0) == PAPER_NORRKOPING_ORIGIN
    assert reg.correlation > 0.8  # measured 0.83; a wrong shift gives < 0.75 (see the neighbours)
    from skyrisk.population import PopulationGrid

    # Without its 40 westmost pixel columns, the map's corner moves 40 pixels (611 m) east.
    cropped = register_translation(PopulationGrid(image.people[:, 40:], 0.0, image.y0, PAPER_PIXEL_SIZE, None), scb)
    assert cropped.x0 == pytest.approx(reg.x0 + 40 * PAPER_PIXEL_SIZE, abs=100.0) and cropped.y0 == reg.y0


def test_registration_finds_a_known_shift():
    from skyrisk.population import PopulationGrid, register_translation

    rng = np.random.default_rng(1)
    fixed = PopulationGrid(rng.gamma(0.3, 50.0, (60, 80)) * (rng.random((60, 80)) > 0.4), 1_000.0, 9_000.0, 100.0, 3006)
    # The moving grid is the fixed one's block from row 7, column 12, at 25 m cells (4×4 each).
    block = np.repeat(np.repeat(fixed.people[7:47, 12:62], 4, axis=0), 4, axis=1) / 16.0
    reg = register_translation(PopulationGrid(block, 0.0, 0.0, 25.0, None), fixed)
    assert reg.shift_cells == (7, 12) and (reg.x0, reg.y0) == (fixed.x0 + 1200.0, fixed.y0 - 700.0)
    assert reg.correlation == pytest.approx(1.0)


@pytest.mark.parametrize("name, persons", [("ockero", 19_182), ("vastervik", 28_773)])
def test_other_scb_grids(shared_data, name, persons):
    path = shared_data / f"{name}_scb_100m.geojson"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    s = get_scenario(name, grid_path=str(path))
    assert s.grid.total == pytest.approx(persons) and s.airports == ()
    xmin, ymin, xmax, ymax = s.grid.bounds
    for x, y in (s.start, s.goal):
        assert xmin < x < xmax and ymin < y < ymax
    assert s.start != s.goal


def test_missing_grid_path_is_a_clear_error(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="does not exist"):
        get_scenario("norrkoping", grid_path=tmp_path / "nowhere.geojson")
    monkeypatch.setenv("SKYRISK_DATA_DIR", str(tmp_path))  # a data folder without the grid
    with pytest.raises(ValueError, match="pass grid_path"):
        get_scenario("norrkoping")
    rows = {r["name"]: r for r in scenarios_table()}
    assert rows["norrkoping"]["available"] is False and rows["norrkoping"]["has_airports"] is True
    assert rows["synthetic-city"]["available"] is True


def test_helsinki_is_registered_and_takes_no_grid_path():
    sc = get_scenario("helsinki")
    assert sc.name == "helsinki" and sc.zones is not None and sc.roads is not None
    with pytest.raises(ValueError, match="takes no grid_path"):
        get_scenario("helsinki", grid_path="x.tif")


def test_airport_restricted_zones_are_no_fly_for_the_routes(shared_data):
    from skyrisk.routing import build_graph, lower_hull

    sc = get_scenario("norrkoping")
    no_fly = sc.no_fly()
    assert len(no_fly) == 1 and no_fly[0].area > 100_000  # ESSP 09/27: ~2.2 km × 145 m
    graph = build_graph(sc.grid, sc.r, sc.sigma, no_fly=no_fly)
    assert graph.no_fly.sum() > 0
    hull = lower_hull(graph, sc.start, sc.goal)
    for route in hull.routes:
        i, j = np.divmod(np.asarray(route.path), sc.grid.shape[1])
        assert not graph.no_fly[i, j].any()


def test_scenarios_without_airports_have_no_no_fly():
    assert get_scenario("paper-instance").no_fly() == []
