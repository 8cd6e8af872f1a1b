"""Grid readers after issue 22: no silent wrong number, no unbounded work.

* A GeoTIFF's metadata that changes a count is honoured (scale factor, offset, nodata) or refused
  (units other than persons, complex or 1-bit pixels, several bands without ``band``), also in the
  batch's windowed reader and on the CLI (``--band``).
* Every reader refuses a cell of more than 10 persons per m² of its area
  (``PHYSICAL_RANGES["persons_per_area"]``), naming the cell, the value and the bound.
* A Statistics Sweden grid reads only its persons column ``B``.
* A warp onto a metric lattice is sized from the raster's outline before any pixel is read, and
  refused beyond ``max_cells`` (``--max-cells``).
"""

from __future__ import annotations

import json
import math
import tempfile
import warnings
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import rasterio
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image
from rasterio.transform import Affine
from shapely.geometry import box

from skyrisk import cli
from skyrisk.batch.sources import GeoTiffSource, grid_source
from skyrisk.population import from_array, load, load_class_image, load_geotiff, load_ssb_csv, load_vector_grid
from skyrisk.population.io import MAX_WARP_CELLS, GridSizeError, RasterBandError
from skyrisk.ranges import PHYSICAL_RANGES

X0, Y0, D = 565_000.0, 6_496_000.0, 100.0  # SWEREF99 TM, Norrköping
BOUND = PHYSICAL_RANGES["persons_per_area"].high  # [persons/m²]


def write_tif(path, bands, *, dtype=None, crs="EPSG:3006", transform=None, nodata=None, scales=None,
              offsets=None, units=None, **creation):
    """A GeoTIFF of ``bands`` (bands × rows × columns, or rows × columns) with the given metadata."""
    bands = np.asarray(bands)
    if bands.ndim == 2:
        bands = bands[None]
    dtype = dtype or bands.dtype.name
    transform = transform or Affine(D, 0.0, X0, 0.0, -D, Y0)
    with rasterio.open(path, "w", driver="GTiff", count=bands.shape[0], height=bands.shape[1], width=bands.shape[2],
                       dtype=dtype, crs=crs, transform=transform, nodata=nodata, **creation) as dst:
        dst.write(bands.astype(dtype))
        if scales is not None:
            dst.scales = scales
        if offsets is not None:
            dst.offsets = offsets
        if units is not None:
            dst.units = units
    return path


def lonlat_tif(path, n, value=0, dtype="uint8"):
    """An n × n raster of 3″ pixels in EPSG:4326 near Norrköping, one populated pixel, compressed."""
    a = np.full((n, n), value, dtype=dtype)
    a[n // 2, n // 2] = 5
    res = 3 / 3600
    return write_tif(path, a, crs="EPSG:4326", transform=Affine(res, 0.0, 16.0, 0.0, -res, 58.6),
                     compress="deflate", tiled=True)


RAW = np.arange(1, 13, dtype="int32").reshape(3, 4) * 100


# --- GeoTIFF metadata: scale, offset, nodata, units, pixel type, bands ----------------------------


def test_scale_factor_of_a_packed_count_is_applied(tmp_path):
    """The issue's case: counts stored as integers with scale 0.01 count 1/100 of the raw values."""
    path = write_tif(tmp_path / "packed.tif", RAW, scales=(0.01,), offsets=(0.0,))
    grid = load_geotiff(path)
    np.testing.assert_allclose(grid.people, RAW * 0.01, rtol=1e-15)
    assert grid.total == pytest.approx(RAW.sum() / 100, rel=1e-12)
    assert load(path).total == pytest.approx(RAW.sum() / 100, rel=1e-12)


def test_offset_applies_to_every_pixel_but_nodata(tmp_path):
    raw = RAW.copy()
    raw[0, 0] = -9999
    path = write_tif(tmp_path / "offset.tif", raw, nodata=-9999, scales=(0.5,), offsets=(3.0,))
    people = load_geotiff(path).people
    assert people[0, 0] == 0.0  # nodata compares with the raw value and counts nobody
    np.testing.assert_allclose(people.ravel()[1:], raw.ravel()[1:] * 0.5 + 3.0)


def test_scale_making_a_pixel_negative_is_refused_naming_the_encoding(tmp_path):
    path = write_tif(tmp_path / "neg.tif", RAW, scales=(1.0,), offsets=(-150.0,))
    with pytest.raises(ValueError, match=r"pixel \(row 0, column 0\) holds -50\.0.*raw · 1 \+ -150"):
        load_geotiff(path)


@pytest.mark.parametrize("scale, offset", [(0.0, 0.0), (math.nan, 0.0), (math.inf, 0.0), (1.0, math.nan)])
def test_scale_and_offset_that_encode_nothing_are_refused(tmp_path, scale, offset):
    path = write_tif(tmp_path / "bad.tif", RAW, scales=(scale,), offsets=(offset,))
    with pytest.raises(ValueError, match=r"scale factor .* and offset .*finite, non-zero scale"):
        load_geotiff(path)


def test_several_bands_need_band_and_band_is_validated(tmp_path):
    path = write_tif(tmp_path / "three.tif", np.stack([RAW, 2 * RAW, 3 * RAW]))
    with pytest.raises(RasterBandError, match=r"three\.tif has 3 bands; pass band= \(an integer in 1\.\.3\)"):
        load_geotiff(path)
    with pytest.raises(RasterBandError, match=r"has 3 bands"):
        load(path)
    assert load_geotiff(path, band=2).total == 2 * RAW.sum()
    assert load(path, band=3).total == 3 * RAW.sum()
    for bad in (0, 4, True, 1.0, "2"):
        with pytest.raises(RasterBandError, match=r"band must be an integer in 1\.\.3 for three\.tif"):
            load_geotiff(path, band=bad)


def test_each_band_is_scaled_by_its_own_factor(tmp_path):
    path = write_tif(tmp_path / "two.tif", np.stack([RAW, RAW]), scales=(1.0, 0.1), offsets=(0.0, 1.0))
    assert load_geotiff(path, band=1).total == RAW.sum()
    assert load_geotiff(path, band=2).total == pytest.approx(RAW.sum() * 0.1 + RAW.size)


@pytest.mark.parametrize("units", ["", "persons", "People", "population", "persons per pixel", "Count / cell"])
def test_person_units_are_accepted(tmp_path, units):
    path = write_tif(tmp_path / "u.tif", RAW, units=(units,))
    assert load_geotiff(path).total == RAW.sum()


@pytest.mark.parametrize("units", ["m", "km2", "persons/km2", "people per km²", "per pixel", "kg"])
def test_other_units_are_refused(tmp_path, units):
    path = write_tif(tmp_path / "u.tif", RAW, units=(units,))
    with pytest.raises(ValueError, match=rf"states its units as {units!r}, but a population raster holds persons"):
        load_geotiff(path)


@pytest.mark.parametrize("dtype", ["complex64", "complex128"])
def test_complex_pixels_are_refused_without_a_numpy_warning(tmp_path, dtype):
    path = write_tif(tmp_path / "c.tif", RAW, dtype=dtype)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the old reader cast with a ComplexWarning
        with pytest.raises(ValueError, match=rf"holds complex pixels \({dtype}\)"):
            load_geotiff(path)


def test_one_bit_pixels_are_refused(tmp_path):
    path = write_tif(tmp_path / "mask.tif", np.ones((3, 4)), dtype="uint8", nbits=1)
    with rasterio.open(path) as src:
        assert src.tags(1, ns="IMAGE_STRUCTURE").get("NBITS") == "1"
    with pytest.raises(ValueError, match=r"1-bit \(boolean\) pixels, a mask"):
        load_geotiff(path)


_DTYPES = {"uint8": (0, 255), "int16": (-100, 30_000), "uint16": (0, 60_000), "int32": (-1000, 10**6),
           "float32": (0, 1e5), "float64": (0, 1e6)}


@st.composite
def raster_metadata(draw):
    """A small raster's bands, pixel type, scale, offset, nodata and the band asked for."""
    dtype = draw(st.sampled_from(sorted(_DTYPES)))
    lo, hi = _DTYPES[dtype]
    count = draw(st.integers(1, 3))
    shape = (count, draw(st.integers(1, 4)), draw(st.integers(1, 4)))
    raw = np.array(draw(st.lists(st.integers(max(lo, 0), min(hi, 5000)), min_size=int(np.prod(shape)),
                                 max_size=int(np.prod(shape)))), dtype=dtype).reshape(shape)
    scales = tuple(draw(st.sampled_from([1.0, 0.01, 0.5, 2.0, 1e-3, 0.25])) for _ in range(count))
    offsets = tuple(draw(st.sampled_from([0.0, 0.0, 1.0, 2.5])) for _ in range(count))
    nodata = draw(st.sampled_from([None, lo if dtype[0] in "ui" else -1.0, hi if dtype[0] in "ui" else math.nan]))
    if nodata is not None and draw(st.booleans()):
        raw.flat[draw(st.integers(0, raw.size - 1))] = nodata
    band = draw(st.sampled_from([None, *range(1, count + 1)]))
    return raw, dtype, scales, offsets, nodata, band


def _expected(raw, scales, offsets, nodata, band):
    values = raw[band - 1].astype(np.float64)
    keep = ~np.isnan(values) if nodata is not None and math.isnan(nodata) else np.ones(values.shape, bool)
    if nodata is not None and not math.isnan(nodata):
        keep &= values != nodata
    return np.where(keep, values * scales[band - 1] + offsets[band - 1], 0.0)


_SETTINGS = settings(max_examples=120, deadline=None, derandomize=True, database=None,
                     suppress_health_check=[HealthCheck.too_slow])


@_SETTINGS
@given(meta=raster_metadata())
def test_property_geotiff_counts_follow_the_metadata(meta):
    """For any pixel type, scale, offset, nodata and band count: the reader returns
    raw · scale + offset of the chosen band (nodata 0), or refuses a multi-band file without band,
    and the batch's windowed reader agrees pixel for pixel."""
    raw, dtype, scales, offsets, nodata, band = meta
    with tempfile.TemporaryDirectory() as tmp:
        path = write_tif(Path(tmp) / "m.tif", raw, dtype=dtype, nodata=nodata, scales=scales, offsets=offsets)
        if band is None and raw.shape[0] > 1:
            with pytest.raises(RasterBandError, match=rf"has {raw.shape[0]} bands"):
                load_geotiff(path)
            with pytest.raises(RasterBandError, match=rf"has {raw.shape[0]} bands"):
                grid_source(path)
            return
        expected = _expected(raw, scales, offsets, nodata, band or 1)
        grid = load_geotiff(path, band=band)
        np.testing.assert_allclose(grid.people, expected, rtol=1e-12, atol=0.0)
        source = GeoTiffSource(path, band=band)
        window = source.read(0, source.lattice.nrows, 0, source.lattice.ncols)
        np.testing.assert_array_equal(window.people, grid.people)


@_SETTINGS
@given(dtype=st.sampled_from(["complex64", "complex128"]), count=st.integers(1, 2))
def test_property_complex_bands_are_refused_in_every_reader(dtype, count):
    with tempfile.TemporaryDirectory() as tmp:
        path = write_tif(Path(tmp) / "c.tif", np.stack([RAW] * count), dtype=dtype)
        for call in (lambda: load_geotiff(path, band=count), lambda: grid_source(path, band=count)):
            with pytest.raises(ValueError, match="complex pixels"):
                call()


# --- persons per cell: a physical bound, in every reader --------------------------------------------


def test_persons_per_area_bound_is_documented():
    rng = PHYSICAL_RANGES["persons_per_area"]
    assert (rng.low, rng.high, rng.unit) == (0.0, 10.0, "persons/m²")
    assert "crowd" in rng.reason and "0.1 persons/m²" in rng.reason


def test_geotiff_at_the_bound_is_read_and_beyond_it_refused_naming_pixel_value_bound(tmp_path):
    top = BOUND * D * D  # 100,000 persons in a 100 m pixel
    ok = np.zeros((2, 3))
    ok[1, 2] = top
    assert load_geotiff(write_tif(tmp_path / "ok.tif", ok)).total == top
    bad = ok.copy()
    bad[1, 2] = 1e300
    with pytest.raises(ValueError, match=r"pixel \(row 1, column 2\) holds 1e\+300 persons on 10000 m².*"
                                         r"more than the 10 persons/m²"):
        load_geotiff(write_tif(tmp_path / "bad.tif", bad))
    bad[1, 2] = np.nextafter(top, np.inf)
    with pytest.raises(ValueError, match=r"more than the 10 persons/m²"):
        load_geotiff(write_tif(tmp_path / "bad2.tif", bad))


def test_a_scale_that_lifts_a_pixel_past_the_bound_is_refused(tmp_path):
    path = write_tif(tmp_path / "s.tif", np.full((2, 2), 20_000, dtype="int32"), scales=(10.0,))
    with pytest.raises(ValueError, match="persons/m²"):
        load_geotiff(path)


def test_lonlat_raster_names_the_source_pixel(tmp_path):
    a = np.zeros((4, 5))
    a[2, 3] = 1e12
    res = 3 / 3600
    path = write_tif(tmp_path / "ll.tif", a, crs="EPSG:4326", transform=Affine(res, 0.0, 16.0, 0.0, -res, 58.6))
    with pytest.raises(ValueError, match=r"source cell \(row 2, column 3\) holds 1e\+12 persons on \d+.*m²"):
        load_geotiff(path)


def _cells(tmp_path, people, name="cells.gpkg", extra=None):
    nrows, ncols = people.shape
    geoms = [box(X0 + j * D, Y0 - (i + 1) * D, X0 + (j + 1) * D, Y0 - i * D) for i in range(nrows) for j in range(ncols)]
    frame = gpd.GeoDataFrame({"population": people.ravel(), **(extra or {})}, geometry=geoms, crs=3006)
    path = tmp_path / name
    frame.to_file(path)
    return path


def test_vector_grid_refuses_a_cell_beyond_the_bound(tmp_path):
    people = np.ones((2, 3))
    people[0, 1] = 1e300
    with pytest.raises(ValueError, match=r"cells\.gpkg column 'population'.*cell \(row 0, column 1\) holds 1e\+300"):
        load_vector_grid(_cells(tmp_path, people), "population")
    people[0, 1] = BOUND * D * D
    assert load_vector_grid(_cells(tmp_path, people, "ok.gpkg"), "population").total == pytest.approx(5 + 1e5)


def test_ssb_csv_refuses_a_line_beyond_the_bound_in_loader_and_batch(tmp_path):
    path = tmp_path / "rute.csv"
    cell = (2_000_000 + 262_000) * 10**7 + 6_650_000
    path.write_text(f"rute_100m sum\n{cell} 5\n{cell + 100} 1e300\n")
    with pytest.raises(ValueError, match=r"rute\.csv line 3: cell \d+ holds 1e\+300 persons, more than the 100000"):
        load_ssb_csv(path)
    with pytest.raises(ValueError, match=r"rute\.csv line 3: .*more than the 100000"):
        grid_source(path)
    path.write_text(f"rute_100m sum\n{cell} 5\n{cell + 100} 100000\n")
    assert load_ssb_csv(path).total == 100_005


def test_from_array_and_class_image_refuse_beyond_the_bound(tmp_path):
    people = np.ones((3, 3))
    people[2, 0] = 1e300
    with pytest.raises(ValueError, match=r"people: cell \(row 2, column 0\) holds 1e\+300 persons on 10000 m²"):
        from_array(people, X0, Y0, D, 3006)
    assert from_array(np.full((2, 2), BOUND), 0.0, 2.0, 1.0, None).total == 4 * BOUND
    image = tmp_path / "classes.png"
    Image.new("RGBA", (3, 2), (255, 255, 255, 255)).save(image)
    with pytest.raises(ValueError, match=r"classes\.png .*pixel \(row 0, column 0\) holds 1e\+303 persons"):
        load_class_image(image, {(255, 255, 255): 1e300}, 10.0, persons_per_weight=1000.0)
    assert load_class_image(image, {(255, 255, 255): 1000.0}, 10.0).total == 6000.0


def test_batch_geotiff_window_refuses_beyond_the_bound(tmp_path):
    a = np.zeros((3, 3))
    a[2, 1] = 1e300
    source = grid_source(write_tif(tmp_path / "w.tif", a))
    assert isinstance(source, GeoTiffSource)
    source.read(0, 2, 0, 3)  # the window without the cell is fine
    with pytest.raises(ValueError, match=r"w\.tif band 1 .*holds 1e\+300 persons .*10 persons/m²"):
        source.read(0, 3, 0, 3)


# --- Statistics Sweden grids: only the persons column -----------------------------------------------


def test_scb_grid_reads_only_column_b(tmp_path):
    people = np.array([[3.0, 0.0, 12.0], [7.0, 1.0, 0.0]])
    extra = {"B": people.ravel(), "T": people.ravel() * 1e-6, "v": np.full(6, 47.3), "p": np.full(6, 0.031)}
    path = _cells(tmp_path, people, "scb.gpkg", extra)
    assert load_vector_grid(path, "B").total == people.sum()
    for column in ("v", "p", "population"):
        with pytest.raises(ValueError, match=rf"column '{column}' of scb\.gpkg is not its count of persons: .*"
                                             r"Statistics Sweden \(SCB\) grid, whose only persons column is 'B'"):
            load_vector_grid(path, column)
    with pytest.raises(ValueError, match=r"its persons column is 'B'"):
        load_vector_grid(path, None)


def test_a_grid_that_is_not_scb_keeps_any_count_column(tmp_path):
    people = np.array([[3.0, 0.0, 12.0], [7.0, 1.0, 0.0]])
    path = _cells(tmp_path, people, "other.gpkg", {"v": people.ravel() * 2, "T": people.ravel()})
    assert load_vector_grid(path, "v").total == 2 * people.sum()
    assert load_vector_grid(path, "population").total == people.sum()


@pytest.mark.shared_data
def test_real_scb_grid_reads_as_before_and_refuses_its_derived_fields(shared_data):
    path = shared_data / "norrkoping_scb_100m.geojson"
    grid = load(path, column="B")
    assert grid.total == 117_180.0 and grid.crs == 3006 and grid.cell_size == 100.0
    for column in ("v", "p", "T"):
        with pytest.raises(ValueError, match=r"only persons column is 'B'"):
            load(path, column=column)
    helsinki = load(shared_data / "helsinki_hsy_250m_2020.gpkg", column="population")
    assert helsinki.total == pytest.approx(71_724.0)


# --- the size of a warp, bounded before allocating ---------------------------------------------------


def test_a_lonlat_raster_too_large_to_warp_is_refused_before_its_pixels_are_read(tmp_path, monkeypatch):
    """6,000² zero pixels compress to tens of kB; warped they would hold ≈ 7·10⁷ cells."""
    path = lonlat_tif(tmp_path / "big.tif", 6000)
    assert path.stat().st_size < 200_000

    def no_read(*args, **kwargs):
        raise AssertionError("the pixels were read before the size was checked")

    monkeypatch.setattr(rasterio.io.DatasetReader, "read", no_read)
    with pytest.raises(GridSizeError) as info:
        load_geotiff(path)
    message = str(info.value)
    assert "36,000,000 source cells" in message and "GiB" in message
    assert f"more than max_cells = {MAX_WARP_CELLS:,}" in message and "pass a larger max_cells=" in message
    with pytest.raises(GridSizeError):
        load(path)


def test_the_warp_estimate_is_the_lattice_built(tmp_path):
    """The bound is exact: the lattice estimated from the outline is the one the warp builds."""
    path = lonlat_tif(tmp_path / "ll.tif", 120, value=1)
    grid = load_geotiff(path)
    needed = 120 * 120 + grid.people.size
    assert load_geotiff(path, max_cells=needed).total == pytest.approx(120 * 120 - 1 + 5, rel=1e-12)
    with pytest.raises(GridSizeError, match=rf"would hold {needed:,} cells .*more than max_cells = {needed - 1:,}"):
        load_geotiff(path, max_cells=needed - 1)
    with pytest.raises(GridSizeError, match=r"more than max_cells = 1,000"):  # the source pixels alone
        load_geotiff(path, max_cells=1000)
    with pytest.raises(GridSizeError, match=r"lattice of 10 m cells"):  # a finer cell_size costs cells
        load_geotiff(path, cell_size=10.0, max_cells=needed)


def test_non_square_projected_pixels_are_bounded_too(tmp_path):
    path = write_tif(tmp_path / "ns.tif", np.ones((40, 40)), transform=Affine(100.0, 0.0, X0, 0.0, -50.0, Y0))
    assert load_geotiff(path).total == pytest.approx(1600.0)
    with pytest.raises(GridSizeError, match=r"more than max_cells = 2,000"):
        load_geotiff(path, max_cells=2000)


@pytest.mark.parametrize("bad", [0, -1, True, 2.5, "10"])
def test_max_cells_is_validated(tmp_path, bad):
    path = write_tif(tmp_path / "p.tif", RAW)
    with pytest.raises(ValueError, match=r"max_cells must be an integer ≥ 1"):
        load_geotiff(path, max_cells=bad)


def test_lonlat_vector_cells_are_bounded_before_the_lattice_is_allocated(tmp_path):
    res = 0.001
    geoms = [box(16.0, 58.6, 16.0 + res, 58.6 + res), box(16.0 + 6000 * res, 58.6 + 5000 * res,
                                                         16.0 + 6001 * res, 58.6 + 5001 * res)]
    path = tmp_path / "far.geojson"
    gpd.GeoDataFrame({"population": [5.0, 7.0]}, geometry=geoms, crs=4326).to_file(path)
    with pytest.raises(GridSizeError, match=r"far\.geojson column 'population': warping its 5,001 × 6,001 = 30,011,001 source cells"):
        load_vector_grid(path, "population", candidates=())
    small = tmp_path / "near.geojson"
    gpd.GeoDataFrame({"population": [5.0, 7.0]}, geometry=[geoms[0], box(16.0 + res, 58.6, 16.0 + 2 * res, 58.6 + res)],
                     crs=4326).to_file(small)
    assert load_vector_grid(small, "population", candidates=()).total == pytest.approx(12.0)


# --- the CLI: --band and --max-cells -------------------------------------------------------------------


def _cli(capsys, *args):
    status = cli.main(["exposure", *args, "--path", "nowhere.geojson", "--r", "10"])
    return status, capsys.readouterr().err


def test_cli_multi_band_needs_band(tmp_path, capsys):
    path = write_tif(tmp_path / "three.tif", np.stack([RAW, RAW, RAW]))
    status, err = _cli(capsys, "--grid", str(path))
    assert status == 2 and "three.tif has 3 bands; pass --band N (an integer in 1..3)" in err and "band=" not in err
    status, err = _cli(capsys, "--grid", str(path), "--band", "4")
    assert status == 2 and "--band must be an integer in 1..3 for three.tif, got 4" in err
    status, err = _cli(capsys, "--grid", str(path), "--band", "0")
    assert status == 2 and "--band must be an integer ≥ 1, got 0" in err


def test_batch_multi_band_needs_band(tmp_path, capsys):
    """skyrisk batch reads a GeoTIFF window by window: the same --band, in the same words."""
    path = write_tif(tmp_path / "three.tif", np.stack([RAW, RAW, RAW]))
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("id,start_x,start_y,goal_x,goal_y\na,1,1,2,2\n")
    status = cli.main(["batch", "--grid", str(path), "--pairs", str(pairs), "--r", "10", "--sigma", "30",
                       "--out", str(tmp_path / "out.parquet")])
    err = capsys.readouterr().err
    assert status == 2 and "three.tif has 3 bands; pass --band N" in err and "band=" not in err


def test_cli_band_and_max_cells_apply_to_their_kinds_only(tmp_path, capsys):
    path = tmp_path / "rute.csv"
    path.write_text(f"rute_100m sum\n{(2_000_000 + 262_000) * 10**7 + 6_650_000} 5\n")
    status, err = _cli(capsys, "--grid", str(path), "--band", "1")
    assert status == 2 and "--band applies to GeoTIFFs only; rute.csv is a SSB rute CSV" in err
    status, err = _cli(capsys, "--grid", str(path), "--max-cells", "10")
    assert status == 2 and "--max-cells applies to GeoTIFFs and vector grids only" in err


def test_cli_warp_bound_names_max_cells(tmp_path, capsys):
    path = lonlat_tif(tmp_path / "ll.tif", 120)
    status, err = _cli(capsys, "--grid", str(path), "--max-cells", "1000")
    assert status == 2 and "more than --max-cells 1000; crop the file, or pass a larger --max-cells" in err
    assert "max_cells=" not in err and "cell_size" not in err


def test_cli_band_reads_the_chosen_band(tmp_path, capsys):
    grid_path = write_tif(tmp_path / "two.tif", np.stack([np.zeros((20, 20)), np.full((20, 20), 50.0)]))
    line = {"type": "LineString", "coordinates": [[X0 + 150.0, Y0 - 1000.0], [X0 + 1850.0, Y0 - 1000.0]],
            "crs": {"type": "name", "properties": {"name": "EPSG:3006"}}}
    path = tmp_path / "line.geojson"
    path.write_text(json.dumps(line))
    assert cli.main(["exposure", "--grid", str(grid_path), "--band", "2", "--path", str(path), "--r", "50",
                     "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    # the union buffer of a straight 1,700 m run, r = 50 m: a 1,700 × 100 m strip and two half discs
    assert result["people_union"] == pytest.approx(50.0 * (1700 * 100 + math.pi * 50**2) / 100**2, rel=1e-6)
