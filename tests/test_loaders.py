"""Tests of skyrisk.population.io (and the batched rasteriser it uses from skyrisk.geometry.convex).

Small files are written into tmp_path by each test; the real grids in ../shared/data are read
by the tests marked ``shared_data`` and skipped when that folder is absent.
"""

from __future__ import annotations

import time

import geopandas as gpd
import numpy as np
import pyproj
import pytest
import rasterio
import shapely
from PIL import Image
from rasterio.transform import Affine
from shapely.geometry import Polygon, box

from skyrisk.geometry import rasterise_convex_polygons
from skyrisk.population import (
    PAPER_DENSITY_CLASSES,
    PAPER_PERSONS_PER_WEIGHT,
    PAPER_PIXEL_SIZE,
    GridFileError,
    PopulationGrid,
    from_array,
    load,
    load_class_image,
    load_geotiff,
    load_ssb_csv,
    load_vector_grid,
)

from .oracles import cell_boxes

# The real grids are read through conftest's ``shared_data`` fixture: ../shared/data beside the
# project (Path(__file__).resolve().parents[1].parent / "shared" / "data"), skipped with the
# reason when absent.


# --- helpers ---------------------------------------------------------------------------------


def from_origin(west, north, dx, dy):
    """North-up affine (rasterio's from_origin, without its deprecated Affine product)."""
    return Affine(dx, 0.0, west, 0.0, -dy, north)


def write_tif(path, array, transform, crs, nodata=None):
    array = np.asarray(array)
    with rasterio.open(
        path, "w", driver="GTiff", height=array.shape[0], width=array.shape[1], count=1,
        dtype=array.dtype, crs=crs, transform=transform, nodata=nodata,
    ) as dst:
        dst.write(array, 1)
    return path


def square_cells(x0, y0, d, people, crs):
    """GeoDataFrame of the nonzero-or-not cells of a lattice (row 0 north), column 'pop'."""
    nrows, ncols = people.shape
    geoms, values = [], []
    for i in range(nrows):
        for j in range(ncols):
            geoms.append(box(x0 + j * d, y0 - (i + 1) * d, x0 + (j + 1) * d, y0 - i * d))
            values.append(people[i, j])
    return gpd.GeoDataFrame({"pop": values, "name": [f"c{k}" for k in range(len(values))]},
                            geometry=geoms, crs=crs)


def grid_people_by_shapely(quad, value, grid: PopulationGrid):
    """Exact share of a polygon's value in every cell of ``grid`` (shapely overlay)."""
    boxes = cell_boxes(grid.x0, grid.y0, grid.cell_size, grid.shape)
    areas = shapely.area(shapely.intersection(boxes.ravel(), quad)).reshape(grid.shape)
    return value * areas / quad.area


@pytest.fixture
def people_3x4():
    return np.array([[1, 0, 2, 3], [0, 5, 0, 7], [4, 0, 0, 9]], dtype=float)


# --- rasterise_convex_polygons (oracle: shapely) ----------------------------------------------


@pytest.mark.small_oracle
def test_rasterise_matches_shapely_overlay():
    rng = np.random.default_rng(7)
    centres = rng.uniform(20, 80, size=(6, 2))
    angles = np.sort(rng.uniform(0, 2 * np.pi, size=(6, 5)), axis=1)
    radii = rng.uniform(3, 25, size=(6, 1))
    polys = centres[:, None, :] + radii[..., None] * np.stack([np.cos(angles), np.sin(angles)], -1)
    values = rng.uniform(1, 100, size=6)
    grid = PopulationGrid(np.zeros((10, 10)), 0.0, 100.0, 10.0)
    out, outside = rasterise_convex_polygons(polys, values, 0.0, 100.0, 10.0, (10, 10))
    expected = sum(grid_people_by_shapely(Polygon(p), v, grid) for p, v in zip(polys, values))
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)
    assert outside == pytest.approx(0.0, abs=1e-12)
    assert out.sum() == pytest.approx(values.sum(), rel=1e-14)


@pytest.mark.small_oracle
def test_rasterise_reports_outside_and_rejects_non_convex():
    half_out = np.array([[[-5.0, 0.0], [5.0, 0.0], [5.0, 10.0], [-5.0, 10.0]]])
    out, outside = rasterise_convex_polygons(half_out, [8.0], 0.0, 10.0, 10.0, (1, 1))
    assert out.sum() == pytest.approx(4.0) and outside == pytest.approx(4.0)
    dart = np.array([[[0.0, 0.0], [4.0, 2.0], [8.0, 0.0], [4.0, 8.0]]])
    with pytest.raises(ValueError, match="polygon 0"):
        rasterise_convex_polygons(dart, [1.0], 0.0, 10.0, 10.0, (1, 1))
    with pytest.raises(ValueError, match="values must have shape"):
        rasterise_convex_polygons(half_out, [1.0, 2.0], 0.0, 10.0, 10.0, (1, 1))


# --- from_array ------------------------------------------------------------------------------


def test_from_array(people_3x4):
    grid = from_array(people_3x4, 500.0, 1300.0, 100.0, 3006)
    assert grid.crs == 3006 and grid.shape == (3, 4) and grid.total == 31.0
    with pytest.raises(ValueError, match="geographic"):
        from_array(people_3x4, 0.0, 0.0, 1.0, 4326)


# --- GeoTIFF ---------------------------------------------------------------------------------


def test_geotiff_projected_north_up_is_direct(tmp_path, people_3x4):
    path = write_tif(tmp_path / "p.tif", people_3x4.astype("float32"),
                     from_origin(560000, 6490300, 100, 100), "EPSG:3006")
    grid = load_geotiff(path)
    assert (grid.crs, grid.cell_size, grid.x0, grid.y0) == (3006, 100.0, 560000.0, 6490300.0)
    np.testing.assert_array_equal(grid.people, people_3x4)
    assert load(path).total == 31.0


def test_geotiff_nodata_is_zero(tmp_path):
    ints = np.array([[-9999, 3], [4, -9999]], dtype="int32")
    grid = load_geotiff(write_tif(tmp_path / "i.tif", ints, from_origin(0, 200, 100, 100),
                                  "EPSG:32633", nodata=-9999))
    np.testing.assert_array_equal(grid.people, [[0, 3], [4, 0]])
    floats = np.array([[np.nan, 1.5], [2.5, np.nan]], dtype="float32")
    grid = load_geotiff(write_tif(tmp_path / "f.tif", floats, from_origin(0, 200, 100, 100),
                                  "EPSG:32633", nodata=np.nan))
    np.testing.assert_array_equal(grid.people, [[0, 1.5], [2.5, 0]])


def test_geotiff_bad_values_raise(tmp_path):
    neg = np.array([[1.0, -2.0]], dtype="float32")
    path = write_tif(tmp_path / "n.tif", neg, from_origin(0, 100, 100, 100), "EPSG:3006", nodata=-9999)
    with pytest.raises(ValueError, match=r"row 0, column 1.*-2\.0"):
        load_geotiff(path)
    nan = np.array([[1.0, np.nan]], dtype="float32")
    path = write_tif(tmp_path / "nan.tif", nan, from_origin(0, 100, 100, 100), "EPSG:3006")
    with pytest.raises(ValueError, match="nan"):
        load_geotiff(path)
    with pytest.raises(ValueError, match="band must be an integer in 1..1"):
        load_geotiff(path, band=2)


def test_geotiff_rotated_raises_and_south_up_flips(tmp_path, people_3x4):
    rotated = Affine(100, 10, 0, 10, -100, 1000)
    path = write_tif(tmp_path / "r.tif", people_3x4, rotated, "EPSG:3006")
    with pytest.raises(ValueError, match="rotated or sheared"):
        load_geotiff(path)
    south_up = Affine(100, 0, 0, 0, 100, 700)  # row 0 is the south edge at y = 700
    grid = load_geotiff(write_tif(tmp_path / "s.tif", people_3x4, south_up, "EPSG:3006"))
    np.testing.assert_array_equal(grid.people, people_3x4[::-1])
    assert grid.y0 == 1000.0


def test_geotiff_lonlat_is_warped_keeping_total_and_place(tmp_path):
    rng = np.random.default_rng(3)
    counts = rng.integers(0, 40, size=(12, 16)).astype("float64")
    transform = from_origin(16.10, 58.60, 0.0025, 0.00125)  # ~145 m × 139 m near Norrköping
    path = write_tif(tmp_path / "ll.tif", counts, transform, "EPSG:4326", nodata=-1)
    grid = load_geotiff(path)
    assert grid.crs == 32633  # the WGS 84 UTM zone of the raster's centre
    assert grid.total == pytest.approx(counts.sum(), rel=1e-9)
    # documented default: √(mean pixel area) ≈ √(145 m · 139 m) rounded to two figures
    assert grid.cell_size == 140.0

    # One populated pixel: every target cell holds exactly its share of the pixel's quad.
    one = np.zeros((12, 16))
    one[5, 9] = 1000.0
    grid = load_geotiff(write_tif(tmp_path / "one.tif", one, transform, "EPSG:4326"), cell_size=50)
    lon = 16.10 + 0.0025 * np.array([9, 10, 10, 9])
    lat = 58.60 - 0.00125 * np.array([5, 5, 6, 6])
    x, y = pyproj.Transformer.from_crs(4326, 32633, always_xy=True).transform(lon, lat)
    quad = Polygon(np.column_stack([x, y]))
    np.testing.assert_allclose(grid.people, grid_people_by_shapely(quad, 1000.0, grid), atol=1e-9)
    assert grid.total == pytest.approx(1000.0, rel=1e-12)
    i, j = np.nonzero(grid.people)
    cx, cy = grid.cell_centre(i, j)
    w = grid.people[i, j]
    centre = shapely.Point((cx * w).sum() / w.sum(), (cy * w).sum() / w.sum())
    assert centre.distance(quad.centroid) < 5.0


def test_geotiff_non_square_projected_pixels_are_resampled(tmp_path, people_3x4):
    path = write_tif(tmp_path / "ns.tif", people_3x4, from_origin(1000, 5000, 100, 50), "EPSG:3006")
    grid = load_geotiff(path, cell_size=25)
    assert grid.crs == 3006 and grid.cell_size == 25
    assert grid.total == pytest.approx(31.0, rel=1e-12)
    # the first 100 m block holds the two 100 × 50 m pixels of column 0, rows 0 and 1
    assert grid.aggregate(4).people[0, 0] == pytest.approx(people_3x4[0, 0] + people_3x4[1, 0])


# --- vector grids ----------------------------------------------------------------------------


def test_vector_projected_squares(tmp_path, people_3x4):
    cells = square_cells(560000, 6490300, 100, people_3x4, "EPSG:3006")
    cells.to_file(tmp_path / "p.gpkg")
    grid = load_vector_grid(tmp_path / "p.gpkg", "pop")
    assert (grid.crs, grid.cell_size, grid.x0, grid.y0) == (3006, 100.0, 560000.0, 6490300.0)
    np.testing.assert_array_equal(grid.people, people_3x4)


@pytest.mark.parametrize(
    "crs, x0, y0, d",
    [(3006, 560000, 6490300, 100), (3067, 385000, 6672250, 250), (3035, 4560050, 3940050, 100)],
)
def test_vector_lonlat_of_projected_grid_is_detected(tmp_path, people_3x4, crs, x0, y0, d):
    cells = square_cells(x0, y0, d, people_3x4, f"EPSG:{crs}").iloc[::-1]  # order is irrelevant
    cells = cells[cells["pop"] > 0].to_crs(4326)  # sparse, as published
    cells.to_file(tmp_path / "ll.geojson")
    grid = load(tmp_path / "ll.geojson", "pop")
    assert (grid.crs, grid.cell_size) == (crs, float(d))
    # the lattice offset (50 m for EPSG:3035) is kept; empty border rows/columns are not stored
    assert grid.x0 == x0 and grid.y0 == y0
    np.testing.assert_array_equal(grid.people, people_3x4)


def test_vector_tolerance_follows_coordinate_rounding(tmp_path, people_3x4):
    # lon/lat rounded to 5 decimals (≈ 1.1 m) still identify a 250 m grid, not a 10 m one
    cells = square_cells(385000, 6672250, 250, people_3x4, "EPSG:3067").to_crs(4326)
    cells.to_file(tmp_path / "p5.geojson", COORDINATE_PRECISION=5)
    grid = load_vector_grid(tmp_path / "p5.geojson", "pop")
    assert (grid.crs, grid.cell_size, grid.x0, grid.y0) == (3067, 250.0, 385000.0, 6672250.0)
    np.testing.assert_array_equal(grid.people, people_3x4)
    fine = square_cells(385000, 6672250, 10, people_3x4, "EPSG:3067").to_crs(4326)
    fine.to_file(tmp_path / "f5.geojson", COORDINATE_PRECISION=5)
    with pytest.raises(ValueError, match="rounding to 1e-05"):
        load_vector_grid(tmp_path / "f5.geojson", "pop")


def test_vector_lonlat_rectangles_are_warped(tmp_path):
    polys, pop = [], []
    for i in range(4):
        for j in range(6):
            polys.append(box(16 + 0.01 * j, 58.5 + 0.005 * i, 16 + 0.01 * (j + 1), 58.5 + 0.005 * (i + 1)))
            pop.append(float(3 * i + j))
    gpd.GeoDataFrame({"pop": pop}, geometry=polys, crs=4326).to_file(tmp_path / "r.geojson")
    grid = load_vector_grid(tmp_path / "r.geojson", "pop", cell_size=100)
    assert grid.crs == 32633 and grid.cell_size == 100
    assert grid.total == pytest.approx(sum(pop), rel=1e-9)


def test_vector_split_cells_add_up_and_duplicates_raise(tmp_path, people_3x4):
    cells = square_cells(0, 300, 100, people_3x4, "EPSG:3006")
    west, east = box(100, 100, 150, 200), box(150, 100, 200, 200)  # cell (1, 1) in two halves
    split = cells[cells["name"] != "c5"]
    halves = gpd.GeoDataFrame({"pop": [2.0, 3.0], "name": ["w", "e"]}, geometry=[west, east], crs=3006)
    split = gpd.GeoDataFrame(np.concatenate([split.values, halves.values]), columns=cells.columns,
                             geometry="geometry", crs=3006).astype({"pop": float})
    split.to_file(tmp_path / "split.gpkg")
    np.testing.assert_array_equal(load_vector_grid(tmp_path / "split.gpkg", "pop").people, people_3x4)

    dup = gpd.GeoDataFrame(np.concatenate([cells.values, cells.values[:1]]), columns=cells.columns,
                           geometry="geometry", crs=3006).astype({"pop": float})
    dup.to_file(tmp_path / "dup.gpkg")
    with pytest.raises(ValueError, match="features 0 and 12 are duplicate cells"):
        load_vector_grid(tmp_path / "dup.gpkg", "pop")


@pytest.mark.parametrize(
    "kind, geoms, match",
    [
        ("irregular", [box(0, 0, 100, 100), box(130, 0, 230, 100), box(17, 100, 117, 200)],
         "not inside one cell|off the"),
        ("rectangles", [box(0, 0, 100, 50), box(100, 0, 200, 50)], "no feature is an axis-aligned square"),
        ("mixed sizes", [box(0, 0, 100, 100), box(100, 0, 200, 100), box(200, 0, 400, 200)],
         "different sizes"),
        ("rotated", [shapely.affinity.rotate(box(0, 0, 100, 100), 10)], "no feature is an axis-aligned"),
    ],
)
def test_vector_not_a_square_lattice_raises(tmp_path, kind, geoms, match):
    # near Norrköping, where lon/lat lines are visibly not the SWEREF99 TM axes
    geoms = [shapely.affinity.translate(g, 560000, 6490000) for g in geoms]
    gpd.GeoDataFrame({"pop": np.ones(len(geoms))}, geometry=geoms, crs=3006).to_file(tmp_path / "x.gpkg")
    with pytest.raises(ValueError, match=match):
        load_vector_grid(tmp_path / "x.gpkg", "pop")
    lonlat = gpd.GeoDataFrame({"pop": np.ones(len(geoms))}, geometry=geoms, crs=3006).to_crs(4326)
    lonlat.to_file(tmp_path / "x.geojson")
    with pytest.raises(ValueError, match="do not form a lattice.*EPSG:3006.*EPSG:3067"):
        load_vector_grid(tmp_path / "x.geojson", "pop")


def test_vector_non_polygons_raise(tmp_path):
    gpd.GeoDataFrame({"pop": [1.0]}, geometry=[shapely.Point(0, 0)], crs=3006).to_file(tmp_path / "pt.gpkg")
    with pytest.raises(ValueError, match="feature 0 is a Point"):
        load_vector_grid(tmp_path / "pt.gpkg", "pop")


def test_vector_column_errors(tmp_path, people_3x4):
    cells = square_cells(0, 300, 100, people_3x4, "EPSG:3006")
    cells.to_file(tmp_path / "c.gpkg")
    with pytest.raises(ValueError, match=r"got 'people'; available columns: 'pop', 'name'"):
        load_vector_grid(tmp_path / "c.gpkg", "people")
    with pytest.raises(ValueError, match="available columns"):
        load(tmp_path / "c.gpkg")
    with pytest.raises(ValueError, match="feature 0 holds 'c0'"):
        load_vector_grid(tmp_path / "c.gpkg", "name")
    bad = cells.copy()
    bad.loc[4, "pop"] = -1.0
    bad.to_file(tmp_path / "neg.gpkg")
    with pytest.raises(ValueError, match="feature 4 holds -1.0"):
        load_vector_grid(tmp_path / "neg.gpkg", "pop")
    bad.loc[4, "pop"] = np.nan
    bad.to_file(tmp_path / "nan.gpkg")
    with pytest.raises(ValueError, match="feature 4 holds nan"):
        load_vector_grid(tmp_path / "nan.gpkg", "pop")


# --- Statistics Norway CSV -------------------------------------------------------------------


def ssb_id(x, y):
    return (x + 2_000_000) * 10**7 + y


def test_ssb_csv_sample(tmp_path):
    lines = ["rute_100m sum", f"{ssb_id(262000, 6650000)} 9", f"{ssb_id(262100, 6650000)} 7",
             f"{ssb_id(262000, 6650200)} 16", ""]
    (tmp_path / "o.csv").write_text("\n".join(lines))
    grid = load_ssb_csv(tmp_path / "o.csv")
    assert (grid.crs, grid.cell_size, grid.x0, grid.y0) == (25833, 100.0, 262000.0, 6650300.0)
    np.testing.assert_array_equal(grid.people, [[16, 0], [0, 0], [9, 7]])
    assert load(tmp_path / "o.csv").total == 32.0


@pytest.mark.parametrize(
    "lines, match",
    [
        (["rute sum", "1 2"], "rute_<size>m sum"),
        (["rute_100m sum", f"{ssb_id(0, 0)} 1", "abc 2"], "line 3"),
        (["rute_100m sum", f"{ssb_id(0, 0)} 1 5"], "line 2"),
        (["rute_100m sum", f"{ssb_id(0, 0)} -1"], "line 2"),
        (["rute_100m sum", f"{ssb_id(0, 0)} 1", f"{ssb_id(50, 0)} 1"], "line 3.*not on the 100 m"),
        (["rute_100m sum", f"{ssb_id(0, 0)} 1", f"{ssb_id(100, 0)} 1", f"{ssb_id(0, 0)} 4"],
         "lines 2 and 4"),
        (["rute_100m sum"], "no cells"),
    ],
)
def test_ssb_csv_errors(tmp_path, lines, match):
    (tmp_path / "bad.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=match):
        load_ssb_csv(tmp_path / "bad.csv")


def test_ssb_header_cell_size_must_agree(tmp_path):
    (tmp_path / "k.csv").write_text(f"rute_1000m sum\n{ssb_id(0, 0)} 3\n")
    with pytest.raises(ValueError, match="cell_size must match"):
        load_ssb_csv(tmp_path / "k.csv")
    assert load_ssb_csv(tmp_path / "k.csv", cell_size=1000).cell_size == 1000.0


# --- class images ----------------------------------------------------------------------------


def test_class_image_sample(tmp_path):
    rgba = np.zeros((2, 3, 4), np.uint8)
    rgba[:] = (255, 255, 255, 255)
    rgba[0, 2] = (27, 0, 31, 255)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "c.png")
    grid = load_class_image(tmp_path / "c.png", PAPER_DENSITY_CLASSES, 10.0, persons_per_weight=0.5)
    np.testing.assert_array_equal(grid.people, [[0.5, 0.5, 500.0], [0.5, 0.5, 0.5]])
    assert (grid.x0, grid.y0, grid.crs) == (0.0, 20.0, None)  # bottom-left at (0, 0)
    rgb_keys = {(255, 255, 255): 1, (27, 0, 31): 2}
    assert load(tmp_path / "c.png", colour_weights=rgb_keys, pixel_size=1.0).total == 7.0


def test_class_image_unknown_colours_are_listed(tmp_path):
    rgba = np.full((2, 2, 4), 255, np.uint8)
    rgba[0, 0] = (1, 2, 3, 255)
    rgba[1, :] = (9, 9, 9, 128)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "u.png")
    with pytest.raises(ValueError, match=r"2 colour.*\(9, 9, 9, 128\): 2 px, \(1, 2, 3, 255\): 1 px"):
        load_class_image(tmp_path / "u.png", PAPER_DENSITY_CLASSES, 10.0)
    with pytest.raises(ValueError, match="needs the options"):
        load(tmp_path / "u.png")
    with pytest.raises(ValueError, match="colour_weights keys"):
        load_class_image(tmp_path / "u.png", {(300, 0, 0): 1}, 10.0)


# --- missing, garbage and unknown files ------------------------------------------------------


@pytest.mark.parametrize("name", ["g.tif", "g.geojson", "g.gpkg", "g.shp", "g.csv", "g.png", "g.xyz"])
def test_garbage_files_raise_grid_file_error(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(b"\x00\x01 certainly not a population grid \xff")
    with pytest.raises(GridFileError, match="g\\."):
        load(path, column="pop" if name.endswith(("json", "gpkg", "shp")) else None,
             **({"colour_weights": {(0, 0, 0): 1}, "pixel_size": 1} if name.endswith("png") else {}))


def test_missing_file_and_mismatched_kind(tmp_path):
    for fn in (load, load_geotiff, load_ssb_csv):
        with pytest.raises(GridFileError, match="does not exist"):
            fn(tmp_path / "nope.tif")
    with pytest.raises(GridFileError, match="does not exist"):
        load_vector_grid(tmp_path / "nope.geojson", "pop")
    (tmp_path / "grid.dat").write_text("rute_100m sum\n")
    with pytest.raises(ValueError, match="no cells"):  # recognised by content
        load(tmp_path / "grid.dat")
    (tmp_path / "grid.tif").write_text("rute_100m sum\n")
    with pytest.raises(GridFileError, match="suffix of a GeoTIFF but the content of a SSB"):
        load(tmp_path / "grid.tif")
    (tmp_path / "other.csv").write_text("x,y,pop\n1,2,3\n")
    with pytest.raises(GridFileError, match="without the SSB header"):
        load(tmp_path / "other.csv")
    with pytest.raises(ValueError, match="do not apply"):
        load(tmp_path / "grid.dat", colour_weights={})


# --- issue 12: bad input that must not crash, and the CRS rule -------------------------------


@pytest.mark.parametrize(
    "lines, match",
    [
        (["10" + "0" * 19 + " 1"], r"line 2: expected '<cell id> <persons>' \(an id of up to 15 digits"),  # OverflowError
        (["1" * 5000 + " 1"], r"line 2: expected '<cell id> <persons>'"),
        (["22600006640000 1_000"], r"line 2: expected"),  # float() would read it as 1000
        (["22600006640000 nan"], r"line 2: expected"),
        (["22600006640000 ٣"], r"line 2: expected"),  # an Arabic-Indic 3: float() reads it
        (["22600006640000 1e400"], r"line 2: persons must be finite and ≥ 0"),
        (["22600006640000 -1"], r"line 2: persons must be finite and ≥ 0"),
    ],
)
def test_ssb_csv_extremes(tmp_path, lines, match):
    path = tmp_path / "s.csv"
    path.write_text("\n".join(["rute_100m sum", *lines]) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=match):
        load_ssb_csv(path)


def test_ssb_csv_far_apart_cells_are_refused_before_allocating(tmp_path):
    path = tmp_path / "far.csv"
    path.write_text(f"rute_100m sum\n{ssb_id(0, 0)} 1\n{ssb_id(10**7, 9_999_900)} 1\n")
    with pytest.raises(ValueError, match=r"100,000 × 100,001 cells of 100 m"):
        load_ssb_csv(path)


def test_vector_column_without_people_is_refused(tmp_path, people_3x4):
    cells = square_cells(0, 300, 100, people_3x4, "EPSG:3006")
    cells["T"] = people_3x4.ravel() * 1e-6  # like SCB's derived field 'T'
    cells.to_file(tmp_path / "c.gpkg")
    with pytest.raises(ValueError, match=r"column 'T' of c.gpkg holds 3.1e-05 persons in all, less than one person: "
                                         r"it is not a count of people .*; numeric columns with people: 'pop' \(31\)"):
        load(tmp_path / "c.gpkg", column="T")
    with pytest.raises(ValueError, match=r"column must be the name of the count column of c.gpkg \(a string\), got 3"):
        load_vector_grid(tmp_path / "c.gpkg", 3)
    assert load(tmp_path / "c.gpkg", column="pop").total == 31.0


@pytest.mark.parametrize("kwargs, match", [
    ({"cell_size": True}, r"cell_size must be a finite number, got True \(bool\)"),
    ({"cell_size": "100"}, r"cell_size must be a finite number, got '100' \(str\)"),
    ({"cell_size": 1e-300}, r"cell_size must lie in \[0.001, 1,000,000\] m"),
    ({"cell_size": 1e300}, r"cell_size must lie in \[0.001, 1,000,000\] m"),
    ({"band": True}, r"band must be an integer in 1..1 for ll.tif, got True"),
    ({"band": "1"}, r"band must be an integer in 1..1 for ll.tif, got '1'"),
])
def test_loader_options_are_typed(tmp_path, kwargs, match):
    path = write_tif(tmp_path / "ll.tif", np.ones((3, 4)), from_origin(16.1, 58.6, 0.0025, 0.00125), "EPSG:4326")
    with pytest.raises(ValueError, match=match):
        load_geotiff(path, **kwargs)


def test_vector_tolerance_is_typed(tmp_path, people_3x4):
    square_cells(0, 300, 100, people_3x4, "EPSG:3006").to_file(tmp_path / "c.gpkg")
    with pytest.raises(ValueError, match=r"tolerance must be a finite number, got True \(bool\)"):
        load_vector_grid(tmp_path / "c.gpkg", "pop", tolerance=True)
    with pytest.raises(ValueError, match=r"layer must be a layer name, a layer index or None, got \[0\]"):
        load_vector_grid(tmp_path / "c.gpkg", "pop", layer=[0])


def test_web_mercator_geotiff_is_warped_onto_utm(tmp_path, caplog):
    """Web Mercator metres are not ground metres (×1.96 at 59.3° N): the raster is reprojected."""
    counts = np.arange(1.0, 13.0).reshape(3, 4)
    merc = pyproj.Transformer.from_crs(4326, 3857, always_xy=True)
    x0, y0 = merc.transform(18.0, 59.3)
    path = write_tif(tmp_path / "m.tif", counts, from_origin(x0, y0, 200.0, 200.0), "EPSG:3857")
    with caplog.at_level("WARNING", logger="skyrisk.population"):
        grid = load_geotiff(path)
    assert grid.crs == 32634 and "Web Mercator" in caplog.text
    assert grid.total == pytest.approx(counts.sum(), rel=1e-12)
    # 200 CRS metres are 102 m on the ground; the default cell is that rounded to two figures
    assert grid.cell_size == 100.0


def test_web_mercator_vector_cells_are_warped_onto_utm(tmp_path, people_3x4):
    merc = pyproj.Transformer.from_crs(4326, 3857, always_xy=True)
    x0, y0 = merc.transform(18.0, 59.3)
    square_cells(x0, y0, 200.0, people_3x4, "EPSG:3857").to_file(tmp_path / "m.gpkg")
    grid = load_vector_grid(tmp_path / "m.gpkg", "pop")
    assert grid.crs == 32634 and grid.total == pytest.approx(31.0, rel=1e-12)


def test_off_scale_projected_geotiff_is_warped(tmp_path, people_3x4, caplog):
    """World Mercator is conformal but not true to scale at 59° N."""
    merc = pyproj.Transformer.from_crs(4326, 3395, always_xy=True)
    x0, y0 = merc.transform(18.0, 59.3)
    path = write_tif(tmp_path / "w.tif", people_3x4, from_origin(x0, y0, 200.0, 200.0), "EPSG:3395")
    with caplog.at_level("WARNING", logger="skyrisk.population"):
        grid = load_geotiff(path)
    assert grid.crs == 32634 and "is not true to scale where w.tif lies" in caplog.text
    assert grid.total == pytest.approx(31.0, rel=1e-12)


def test_geotiff_far_from_any_place_or_huge_is_refused(tmp_path, people_3x4):
    path = write_tif(tmp_path / "far.tif", people_3x4, from_origin(1e300, 1e300, 100.0, 100.0), "EPSG:32633")
    with pytest.raises(ValueError, match=r"far.tif: the raster cannot be placed in a UTM zone"):
        load_geotiff(path)
    path = write_tif(tmp_path / "tiny.tif", people_3x4, from_origin(500_000.0, 6_500_000.0, 1e-300, 1e-300),
                     "EPSG:32633")
    with pytest.raises(ValueError, match=r"tiny.tif: pixels of 1e-300 × 1e-300 m; .* 0.001 m to 1,000,000 m wide"):
        load_geotiff(path)
    path = write_tif(tmp_path / "deg.tif", people_3x4, from_origin(16.0, 58.0, 1e-300, 1e-300), "EPSG:4326")
    with pytest.raises(ValueError, match=r"mean area of at least 0.001 m squared"):
        load_geotiff(path)


def test_broken_images_are_grid_file_errors(tmp_path):
    image = Image.new("RGBA", (4, 3), (255, 255, 255, 255))
    image.save(tmp_path / "ok.png")
    data = (tmp_path / "ok.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(GridFileError, match=r"is not an image that Pillow can read"):
        load_class_image(tmp_path / "cut.png", PAPER_DENSITY_CLASSES, 10.0)
    header = bytearray(data[:64])
    header[16:24] = (60_000).to_bytes(4, "big") * 2  # IHDR claims 60,000 × 60,000 (its CRC no longer fits)
    (tmp_path / "huge.png").write_bytes(bytes(header))
    with pytest.raises(ValueError, match=r"(is not an image that Pillow can read|more than 50,000,000)"):
        load_class_image(tmp_path / "huge.png", PAPER_DENSITY_CLASSES, 10.0)
    with pytest.raises(ValueError, match=r"crs must be an integer EPSG code of a projected metric CRS, got '3006'"):
        load_class_image(tmp_path / "ok.png", PAPER_DENSITY_CLASSES, 10.0, crs="3006")
    with pytest.raises(ValueError, match=r"EPSG:3857 \(WGS 84 / Pseudo-Mercator\) is Web Mercator"):
        load_class_image(tmp_path / "ok.png", PAPER_DENSITY_CLASSES, 10.0, x0=2e6, y0=8.24e6, crs=3857)


# --- real data in ../shared/data -------------------------------------------------------------


@pytest.mark.shared_data
@pytest.mark.parametrize(
    "name, column, total, crs, cell",
    [
        ("norrkoping_scb_100m.geojson", "B", 117_180, 3006, 100.0),
        ("ockero_scb_100m.geojson", "B", 19_182, 3006, 100.0),
        ("vastervik_scb_100m.geojson", "B", 28_773, 3006, 100.0),
        ("helsinki_hsy_250m_2020.gpkg", "population", 71_724, 3879, 250.0),
        ("oslo_ssb_100m_2015.csv", None, 640_797, 25833, 100.0),
    ],
)
def test_real_grids(shared_data, name, column, total, crs, cell):
    start = time.perf_counter()
    grid = load(shared_data / name, column)
    elapsed = time.perf_counter() - start
    assert grid.total == total  # counts are placed, never resampled: exact
    assert (grid.crs, grid.cell_size) == (crs, cell)
    assert grid.x0 % cell == 0.0  # snapped to the native lattice
    assert elapsed < 5.0


@pytest.mark.shared_data
def test_real_norrkoping_cells_are_where_scb_says(shared_data):
    grid = load_vector_grid(shared_data / "norrkoping_scb_100m.geojson", "B")
    raw = gpd.read_file(shared_data / "norrkoping_scb_100m.geojson").to_crs(3006)
    whole = raw[np.abs(raw.area - 1e4) < 10]
    centres = whole.geometry.centroid
    i, j = grid.cell_of(centres.x.to_numpy(), centres.y.to_numpy())
    np.testing.assert_array_equal(grid.people[i, j], whole["B"].to_numpy())


@pytest.mark.shared_data
def test_real_paper_density_image(shared_data):
    grid = load(shared_data / "paper_norrkoping_density_classes.png",
                colour_weights=PAPER_DENSITY_CLASSES, pixel_size=PAPER_PIXEL_SIZE,
                persons_per_weight=PAPER_PERSONS_PER_WEIGHT)
    assert grid.shape == (1042, 1167) and grid.crs is None
    assert grid.total == pytest.approx(140_900, rel=1e-3)
    x, y = grid.cell_centre(412, 517)  # the published experiment's start pixel (x=517, y=412)
    assert bool(grid.contains(x, y))
    assert tuple(int(v) for v in grid.cell_of(x, y)) == (412, 517)
    assert grid.people[412, 517] > 0
