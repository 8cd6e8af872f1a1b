"""A plan outside the population data is refused, not read as safe (issue 12, section 4).

The share outside is checked against shapely: each segment's ground risk area against the
grid's extent, and the plan's as their area-weighted mean.
"""

from __future__ import annotations

import json

import numpy as np
import pyproj
import pytest
from shapely.geometry import box

from skyrisk.assessment import OUTSIDE_LIMIT, assess, assessment_totals
from skyrisk.flightplan import FlightPlan
from skyrisk.scenarios import default_scenario

from .test_cli import run


@pytest.fixture(scope="module")
def scenario():
    return default_scenario()


def lonlat_plan(sc, xy, altitude=50.0):
    tr = pyproj.Transformer.from_crs(sc.grid.crs, 4326, always_xy=True)
    coords = [list(tr.transform(x, y)) + [altitude] for x, y in xy]
    return {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": coords}}


def write(tmp_path, doc, name="plan.geojson"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def read(path):
    return FlightPlan.read(path, default_altitude=50.0, default_speed=15.0)


def test_inside_plan_reports_zero_outside(scenario, tmp_path):
    x0, y0, x1, y1 = scenario.grid.bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    plan = read(write(tmp_path, lonlat_plan(scenario, [(cx - 500, cy), (cx + 500, cy + 200)])))
    table = assess(plan, "delivery_drone", scenario.grid)
    assert table["outside_fraction"].tolist() == [0.0]
    assert table.attrs["outside_fraction"] == 0.0
    assert assessment_totals(table)["outside_fraction"] == 0.0


def test_share_outside_matches_shapely(scenario, tmp_path):
    # A plan that leaves the grid across its east edge, partly: assessed with allow_outside,
    # each segment's share outside equals shapely's, and the plan's is their area-weighted mean.
    x0, y0, x1, y1 = scenario.grid.bounds
    cy = (y0 + y1) / 2
    rng = np.random.default_rng(5)
    xy = [(x1 - 1500, cy), (x1 - 300, cy + 100), (x1 + rng.uniform(50, 400), cy + 300), (x1 + 900, cy - 200)]
    plan = read(write(tmp_path, lonlat_plan(scenario, xy)))
    with pytest.raises(ValueError, match="outside the population data"):
        assess(plan, "delivery_drone", scenario.grid)
    table = assess(plan, "delivery_drone", scenario.grid, allow_outside=True)
    extent = box(*scenario.grid.bounds)
    want = [g.difference(extent).area / g.area for g in table.geometry]
    np.testing.assert_allclose(table["outside_fraction"], want, atol=1e-12)
    assert want[0] == 0.0 and want[-1] == pytest.approx(1.0) and 0 < want[1] < 1
    areas = np.array([g.area for g in table.geometry])
    assert table.attrs["outside_fraction"] == pytest.approx(float(np.dot(areas, want) / areas.sum()), rel=1e-9)
    assert assessment_totals(table)["outside_fraction"] == pytest.approx(table.attrs["outside_fraction"], rel=1e-9)


def test_swapped_lon_lat_is_an_error(scenario, tmp_path, capsys):
    # Far from the data the grid's CRS is not true to scale: that error comes first.
    x0, y0, x1, y1 = scenario.grid.bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    doc = lonlat_plan(scenario, [(cx - 500, cy), (cx + 500, cy)])
    doc["geometry"]["coordinates"] = [[lat, lon, z] for lon, lat, z in doc["geometry"]["coordinates"]]
    status, out, err = run(capsys, "assess", "--plan", write(tmp_path, doc), "--scenario", "synthetic-city")
    assert status == 2 and out == "" and "error:" in err and "Traceback" not in err


def test_a_plan_beside_the_data_is_an_error_naming_the_way_out(scenario, tmp_path, capsys):
    x0, y0, x1, y1 = scenario.grid.bounds
    cy = (y0 + y1) / 2
    path = write(tmp_path, lonlat_plan(scenario, [(x1 + 20_000, cy), (x1 + 21_000, cy)]))
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city")
    assert status == 2 and out == ""
    assert "100.0% of its ground risk area lies outside the population data" in err
    assert "--allow-outside" in err and "Traceback" not in err
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--allow-outside", "--json")
    assert status == 0, err
    got = json.loads(out)
    assert got["totals"]["outside_fraction"] == 1.0
    assert [s["outside_fraction"] for s in got["segments"]] == [1.0]
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--allow-outside")
    assert status == 0
    row = [line for line in out.splitlines() if line.strip().startswith("0 ")]
    assert row and row[0].rstrip().endswith("100.0%")
    assert "outside the population data" in err and "lower bounds" in err


def test_a_little_outside_is_assessed_and_said(scenario, tmp_path):
    # Below the limit: assessed without the flag, and the share is in the table.
    x0, y0, x1, y1 = scenario.grid.bounds
    cy = (y0 + y1) / 2
    plan = read(write(tmp_path, lonlat_plan(scenario, [(x0 + 200, cy), (x1 + 60, cy)])))
    table = assess(plan, "delivery_drone", scenario.grid)
    share = table.attrs["outside_fraction"]
    assert 0 < share <= OUTSIDE_LIMIT


def test_allow_outside_must_be_a_bool(scenario, tmp_path):
    x0, y0, x1, y1 = scenario.grid.bounds
    plan = read(write(tmp_path, lonlat_plan(scenario, [(x0 + 500, y0 + 500), (x0 + 900, y0 + 500)])))
    with pytest.raises(ValueError, match="allow_outside"):
        assess(plan, "delivery_drone", scenario.grid, allow_outside="yes")


def test_a_plan_that_takes_no_time_is_refused(scenario):
    # Once a NaN per flight hour; a hover (times given) is a plan and is assessed.
    xy = np.array([scenario.start, scenario.start])
    plan = FlightPlan.from_vertices(xy, scenario.grid.crs, [50.0, 50.0], 10.0)
    with pytest.raises(ValueError, match="plan: it takes no time"):
        assess(plan, "delivery_drone", scenario.grid)
    hover = FlightPlan.from_vertices(xy, scenario.grid.crs, [50.0, 50.0], 10.0, times=[0.0, 60.0])
    table = assess(hover, "delivery_drone", scenario.grid)
    assert table["duration_s"].tolist() == [60.0] and np.isfinite(assessment_totals(table)["total_per_fh"])
