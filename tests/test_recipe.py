"""The README's recipe for any other place runs: a GeoTIFF of counts plus an OSM extract."""

from __future__ import annotations

import os

import numpy as np
import pyproj
import pytest
import rasterio
from rasterio.transform import from_origin


def test_readme_recipe_for_any_other_place(tmp_path):
    import pyrosm

    from skyrisk.assessment import assess
    from skyrisk.flightplan import FlightPlan
    from skyrisk.models import get_vehicle
    from skyrisk.osm import roads_from_osm, zones_from_osm
    from skyrisk.population import load
    from skyrisk.scenarios import Scenario

    # A population raster over central Helsinki (the extract pyrosm ships), in ETRS-TM35FIN.
    x0, y0 = pyproj.Transformer.from_crs(4326, 3067, always_xy=True).transform(24.935, 60.180)
    people = np.random.default_rng(0).gamma(1.0, 20.0, (36, 20))
    tif = tmp_path / "population.tif"
    with rasterio.open(tif, "w", driver="GTiff", width=20, height=36, count=1, dtype="float64", crs="EPSG:3067",
                       transform=from_origin(round(x0), round(y0), 50.0, 50.0)) as dst:
        dst.write(people, 1)

    grid = load(tif)
    osm = pyrosm.OSM(os.path.join(os.path.dirname(pyrosm.__file__), "data", "Helsinki.osm.pbf"))
    zones = zones_from_osm(osm.get_landuse(), crs=grid.crs)
    roads = roads_from_osm(osm.get_network(network_type="driving"), crs=grid.crs)
    xmin, ymin, xmax, ymax = grid.bounds
    place = Scenario("my-city", "my city", grid, start=(xmin + 200, ymin + 200), goal=(xmax - 200, ymax - 200),
                     r=50.0, sigma=4 * grid.cell_size, zones=zones, roads=roads)
    assert grid.total == pytest.approx(people.sum(), rel=1e-12) and len(zones) and len(roads)

    drone = get_vehicle("delivery_drone")
    plan = FlightPlan.from_vertices(np.array([place.start, place.goal]), grid.crs, altitude=50.0, speed=drone.cruise_speed)
    table = assess(plan, drone, place)
    assert float(table["ground_people_per_fh"].sum()) > 0 and float(table["ground_vehicles_per_fh"].sum()) > 0
