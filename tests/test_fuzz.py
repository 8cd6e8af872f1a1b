"""Fuzzing the readers: whatever a file holds, only the project's documented errors escape.

Every reader of user files is fed documents that hypothesis chooses: the path reader
(:func:`skyrisk.flightplan.geojson.read_linestring`, then :func:`skyrisk.flightplan.geojson.to_grid_crs`), the flight-plan
reader (:meth:`skyrisk.flightplan.plan.FlightPlan.read`, and ``from_geojson`` on uploaded bytes) and every
grid loader of :mod:`skyrisk.population.io` (GeoTIFF, vector grid, SSB CSV, class image, ``from_array``,
and ``load``'s dispatch on each kind of file). The documents are near-valid files with members of
the wrong kind, extreme numbers (integers beyond the float range, 1e308, subnormals, NaN
tokens), deep nesting, broken text and bytes. A reader may accept a document or raise
:class:`ValueError` (its documented subclass :class:`skyrisk.population.io._common.GridFileError` included);
anything else — TypeError, KeyError, IndexError, OverflowError, RecursionError,
ZeroDivisionError, MemoryError, a GDAL, PROJ or Pillow exception — fails the test.

How the documents are made: hypothesis draws one seed per example, and a small builder
(:class:`Builder`, a :class:`random.Random` of that seed) makes the whole document from it — its
kind, how many flaws it has and where, its numbers — in microseconds. Composing hypothesis
strategies for every member cost ten times more per example (4 ms against 0.4 ms), which 35,000
examples could not afford; hypothesis still chooses, runs, reproduces and reports, and a failure
prints its seed and document (``note``), which is all it takes to replay it. Each test runs
5,000 examples (``FUZZ_EXAMPLES`` in the environment raises it for a longer soak), derandomized —
the same examples on every run and machine — with no deadline and no time limit.
"""

from __future__ import annotations

import io
import json
import math
import os
import random
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from skyrisk.flightplan import FlightPlan, read_linestring, to_grid_crs
from skyrisk.population import (
    PAPER_DENSITY_CLASSES,
    PopulationGrid,
    from_array,
    load,
    load_class_image,
    load_geotiff,
    load_ssb_csv,
    load_vector_grid,
)

EXAMPLES = max(5_000, int(os.environ.get("FUZZ_EXAMPLES", "5000")))  # FUZZ_EXAMPLES=50000 for a soak

FUZZ = settings(
    max_examples=EXAMPLES,
    derandomize=True,
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)
"""5,000 examples per reader, the same on every run (derandomized), no deadline."""

SEEDS = st.integers(0, 2**32 - 1)


def only_documented_errors(call, *args, **kwargs):
    """Run ``call``; return its result, or None if it raised a ValueError (documented)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy and GDAL warnings are not errors
        try:
            return call(*args, **kwargs)
        except ValueError:  # ValueError and its documented subclasses (GridFileError)
            return None


def check_grid(grid):
    """A grid that a loader accepted is a valid PopulationGrid."""
    if grid is None:
        return
    assert isinstance(grid, PopulationGrid)
    assert grid.people.ndim == 2 and grid.people.size > 0
    assert np.isfinite(grid.people).all() and (grid.people >= 0).all()
    assert math.isfinite(grid.cell_size) and grid.cell_size > 0


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def write(path, data: bytes):
    """Write a new file at ``path`` (unlinking the old one: rewriting a file in place can make
    the filesystem flush it, 4 ms a time here, which would dominate the run)."""
    path.unlink(missing_ok=True)
    path.write_bytes(data)
    return path


# --- the builder ------------------------------------------------------------------------------

HUGE_INTS = (10**308, 2**1024, -(10**309), 10**400, 2**63, -(2**63) - 1, 2**64, 10**20)
EXTREME_FLOATS = (1e308, -1.7976931348623157e308, 5e-324, -5e-324, 1e-300, -0.0, 0.0, 1e15, 2.0**53 + 1)
WORDS = ("LineString", "Feature", "FeatureCollection", "Point", "Polygon", "MultiPolygon", "EPSG:3006", "1e400",
         "", "x", "NaN", "é", "\x00", "12", "2021-05-01T10:00:00Z")
KEYS = ("type", "features", "geometry", "coordinates", "properties", "crs", "name", "skyrisk", "speeds_m_s",
        "times_s", "takeoff_time_s", "landing_time_s", "vehicle", "B", "x")
CRS_NAMES = ("EPSG:3006", "urn:ogc:def:crs:EPSG::3006", "EPSG:4326", "urn:ogc:def:crs:OGC:1.3:CRS84", "EPSG:3857",
             "EPSG:99999", "EPSG:0", "EPSG:5773", "EPSG:4979", "EPSG:" + "9" * 30, "epsg:32633", "CRS84", "EPSG:",
             "EPSG:2263", "nope")


class Builder:
    """Random document parts from one seed: near-valid, with a flaw now and then.

    Each builder draws its *badness* ``p`` first: a quarter of the documents have no flaw in
    their structure (only extreme but valid values), the others a flaw at each decision point
    with probability ``p`` up to 0.3. Clean documents reach the code behind the parsing (lattice
    fitting, warping, geodesics); flawed ones the checks.
    """

    def __init__(self, seed: int):
        self.r = random.Random(seed)
        self.p = self.r.choice((0.0, 0.0, 0.01, 0.03, 0.1, 0.3, 0.3, 1.0))

    def chance(self, p: float) -> bool:
        return self.r.random() < p

    def bad(self, weight: float = 1.0) -> bool:
        """Whether to put a flaw here (probability ``p`` × ``weight``)."""
        return self.r.random() < self.p * weight

    def pick(self, options):
        return options[self.r.randrange(len(options))]

    def number(self):
        k = self.r.randrange(8)
        if k == 0:
            return self.r.randint(-200, 200)
        if k == 1:
            return self.r.uniform(-200.0, 200.0)
        if k == 2:
            return self.pick(HUGE_INTS)
        if k == 3:
            return self.pick(EXTREME_FLOATS)
        if k == 4:
            return self.pick((math.nan, math.inf, -math.inf))  # NaN / Infinity tokens in the text
        if k == 5:
            return self.r.uniform(-1.0, 1.0) * 10.0 ** self.r.randint(-320, 308)
        return self.r.uniform(0.0, 1000.0)

    def scalar(self):
        k = self.r.randrange(6)
        if k == 0:
            return None
        if k == 1:
            return self.chance(0.5)
        if k == 2:
            return self.pick(WORDS)
        return self.number()

    def junk(self, depth: int = 2):
        if depth <= 0 or self.chance(0.5):
            return self.scalar()
        n = self.r.randrange(4)
        if self.chance(0.5):
            return [self.junk(depth - 1) for _ in range(n)]
        return {self.pick(KEYS): self.junk(depth - 1) for _ in range(n)}

    def maybe(self, make, weight: float = 1.0):
        """``make()``, or junk of any kind when a flaw goes here."""
        return self.junk() if self.bad(weight) else make()

    def value(self, low: float, high: float, weight: float = 1.0):
        """A number in [low, high] (its ends included now and then), or a flawed one."""
        if self.bad(weight):
            return self.pick((self.number(), self.scalar(), str(low), [low]))
        return self.pick((low, high)) if self.chance(0.05) else self.r.uniform(low, high)

    # GeoJSON parts
    def position(self, lon, lat):
        def make():
            x, y = self.value(*lon), self.value(*lat)
            k = self.r.randrange(10)
            if self.bad(0.5):
                return [x, y, 1.0, 2.0][: self.r.randrange(5)]
            return [x, y, self.value(0.0, 300.0)] if k < 6 else [x, y]
        return self.maybe(make, 0.3)

    def coordinates(self, lon, lat, dims: int):
        n = self.r.randrange(0, 2) if self.bad() else self.r.randint(2, 6)
        coords = [self.position(lon, lat) for _ in range(n)]
        if not self.bad():  # one kind of position per LineString, as a flight plan needs
            coords = [c[:2] + ([c[2] if len(c) > 2 else 50.0] if dims == 3 else []) if isinstance(c, list) and len(c) >= 2
                      else c for c in coords]
        return self.maybe(lambda: coords, 0.3)

    def geometry(self, lon, lat, dims: int):
        kind = self.pick(("Point", "Polygon", None)) if self.bad() else "LineString"
        return self.maybe(lambda: {"type": kind, "coordinates": self.coordinates(lon, lat, dims)}, 0.3)

    def crs(self):
        if self.bad():
            return self.junk()
        name = self.pick(CRS_NAMES) if self.bad(2.0) else self.pick(CRS_NAMES[:4])
        return {"type": "link" if self.bad(0.3) else "name", "properties": self.maybe(lambda: {"name": name}, 0.3)}

    def properties(self, n_points: int):
        if self.chance(0.3):  # a plain LineString
            return self.maybe(lambda: {"name": self.pick(("a path", 3, None))}, 0.3)
        n = max(1, n_points - 1)
        speeds = [self.value(0.5, 40.0) for _ in range(n + (self.r.randint(-1, 1) if self.bad() else 0))]
        if self.chance(0.3):
            speeds = self.value(0.5, 40.0)
        times = None
        if self.chance(0.5):
            times = sorted(self.r.uniform(0.0, 1e4) for _ in range(n_points))
            if self.bad():
                times = [self.maybe(lambda t=t: t) for t in times][: self.r.randrange(n_points + 1)]
            if self.bad(0.5):
                self.r.shuffle(times)
        props = {"skyrisk": self.pick(("flightplan/2", None, 1)) if self.bad(0.3) else "flightplan/1",
                 "speeds_m_s": self.maybe(lambda: speeds, 0.3), "times_s": self.maybe(lambda: times, 0.3)}
        if isinstance(times, list) and times and self.chance(0.5):
            props["takeoff_time_s"] = self.scalar() if self.bad() else times[0]
            props["landing_time_s"] = self.scalar() if self.bad() else times[-1]
        for key in ("name", "vehicle"):
            if self.chance(0.3):
                props[key] = self.scalar() if self.bad() else "plan"
        for key in ("speeds_m_s", "times_s"):
            if self.bad(0.2):
                del props[key]
        return self.maybe(lambda: props, 0.3)

    def document(self, kind: str, lon=(17.5, 18.5), lat=(59.0, 59.6)):
        dims = self.pick((2, 3, 3))
        geometry = self.geometry(lon, lat, dims)
        coords = geometry.get("coordinates") if isinstance(geometry, dict) else None
        feature = {"type": "Feature", "geometry": geometry}
        if not self.bad(0.3):
            feature["properties"] = self.properties(len(coords) if isinstance(coords, list) else 2)
        if kind == "LineString":
            doc = geometry
        elif kind == "Feature":
            doc = feature
        elif kind == "FeatureCollection":
            others = [self.maybe(lambda: {"type": "Feature", "geometry": self.pick((None, {"type": "Point",
                                                                                        "coordinates": [1, 2]}))})
                      for _ in range(self.r.randrange(3))]
            if self.bad(0.5):
                others.append(json.loads(json.dumps(feature)))  # two LineStrings
            features = [feature] + others
            self.r.shuffle(features)
            doc = {"type": "FeatureCollection", "features": self.maybe(lambda: features, 0.5)}
        else:
            doc = self.junk(3)
        if isinstance(doc, dict) and self.chance(0.3):
            doc = {**doc, "crs": self.crs()}
        return doc


MUTATIONS = ("none",) * 20 + ("truncate", "deep", "huge_int", "huge_float", "bom", "latin1", "garbage", "empty")
KINDS = ("LineString", "Feature", "Feature", "Feature", "FeatureCollection", "FeatureCollection", "junk")


def mutate(text: str, how: str, r: random.Random) -> bytes:
    """The document's bytes, possibly broken the way real files break."""
    if how == "truncate":
        return text[: r.randrange(len(text) + 1)].encode()
    if how == "deep":  # nest one value far beyond the JSON parser's recursion limit
        depth = r.choice((900, 1_100, 5_000, 100_000))
        return text.replace("[", "[" * depth, 1).replace("]", "]" * depth, 1).encode()
    if how == "huge_int":
        return text.replace("1", "1" + "7" * r.choice((310, 400, 4_400)), 1).encode()
    if how == "huge_float":
        return text.replace("1", "1e999", 1).encode()
    if how == "bom":
        return b"\xef\xbb\xbf" + text.encode()
    if how == "latin1":
        return text.encode() + b"\xe9\xff"
    if how == "garbage":
        return bytes(r.randrange(256) for _ in range(r.randrange(64)))
    if how == "empty":
        return b""
    return text.encode()


def document_bytes(b: Builder, **where) -> bytes:
    kind, how = b.pick(KINDS), b.pick(MUTATIONS)
    text = json.dumps(b.document(kind, **where), allow_nan=True)  # allow_nan writes NaN / Infinity tokens
    note(f"document: {text[:2000]}; mutation {how}")
    return mutate(text, how, b.r)


# --- the path reader ----------------------------------------------------------------------------


@FUZZ
@given(seed=SEEDS)
def test_fuzz_path_reader(workdir, seed):
    b = Builder(seed)
    path = write(workdir / "path.geojson", document_bytes(b))
    grid_crs = b.pick((3006, 32633, None))
    result = only_documented_errors(read_linestring, path)
    if result is None:
        return
    vertices, crs = result
    assert vertices.ndim == 2 and vertices.shape[1] == 2 and vertices.shape[0] >= 2
    assert np.isfinite(vertices).all()
    placed = only_documented_errors(to_grid_crs, vertices, crs, grid_crs)
    if placed is not None:
        assert placed.shape == vertices.shape and np.isfinite(placed).all()


# --- the flight-plan reader ---------------------------------------------------------------------


@FUZZ
@given(seed=SEEDS)
def test_fuzz_flight_plan_reader(workdir, seed):
    b = Builder(seed)
    as_file = b.chance(0.5)
    where = {"lon": (-180.0, 180.0), "lat": (-90.0, 90.0)} if b.chance(0.5) else {}
    data = document_bytes(b, **where)
    options = {
        "default_altitude": b.pick((None, 50.0, 0.0, b.number(), b.scalar())),
        "default_speed": b.pick((None, 10.0, 15.0, b.number(), b.scalar())),
    }
    if as_file:
        path = workdir / "plan.geojson"
        write(path, data)
        plan = only_documented_errors(FlightPlan.read, path, **options)
    else:
        plan = only_documented_errors(FlightPlan.from_geojson, data, **options)
    if plan is None:
        return
    segments = plan.segments()
    assert len(segments) == plan.n_segments >= 1
    assert all(math.isfinite(s.length_m) and s.length_m >= 0.0 for s in segments)
    metric = only_documented_errors(plan.to_metric)
    if metric is not None:
        assert np.isfinite(metric.xy).all()


# --- grid loaders: the options ------------------------------------------------------------------


def junk_option(b: Builder, good):
    """A loader option: a good value, or (a flaw) a wrong kind or an extreme number."""
    if not b.bad(0.5):
        return good
    return b.pick((True, False, "100", None, -1.0, 0.0, math.nan, math.inf, 1e-300, 1e300, 10**400, 1 + 2j,
                   np.float64(100.0), np.int64(3), [100.0], b.number()))


def load_either_way(b: Builder, loader, path, options: dict):
    """The grid from ``loader``, or from ``load``'s dispatch (half the time, with an unknown
    option as a flaw)."""
    if b.chance(0.5):
        return only_documented_errors(loader, path, **options)
    opts = dict(options)
    if b.bad(0.2):
        opts[b.pick(("band", "column", "colour", "pixel_size", "cell_size"))] = b.scalar()
    return only_documented_errors(load, path, **opts)


# --- GeoTIFF ------------------------------------------------------------------------------------



_TIFF_FORMATS = {"uint8": (8, 1), "int16": (16, 2), "uint16": (16, 1), "int32": (32, 2), "float32": (32, 3),
                 "float64": (64, 3)}
"""numpy dtype → (BitsPerSample, SampleFormat) of TIFF 6.0."""


def geotiff_bytes(values: np.ndarray, affine, epsg: int | None, geographic: bool, nodata) -> bytes:
    """A minimal GeoTIFF (one strip, pixel-interleaved) written by hand.

    Writing with rasterio costs ~2 ms a file, most of an example; this writer takes
    microseconds, and GDAL reads the result as rasterio's own (checked in
    ``test_hand_written_geotiff_reads_as_written``). ``values`` has shape (bands, rows, columns);
    ``affine`` is (a, b, c, d, e, f) as in rasterio; ``epsg`` None writes no CRS.
    """
    import struct as st_

    count, nrows, ncols = values.shape
    bits, fmt = _TIFF_FORMATS[values.dtype.name]
    pixels = np.ascontiguousarray(np.moveaxis(values, 0, -1)).astype(values.dtype.newbyteorder("<")).tobytes()
    a, b_, c, d, e, f = (float(v) for v in affine)
    entries = []  # (tag, type, count, payload bytes)

    def add(tag, kind, items):
        code, size = {"H": (3, 2), "I": (4, 4), "d": (12, 8), "s": (2, 1)}[kind]
        payload = items if kind == "s" else st_.pack(f"<{len(items)}{kind}", *items)
        entries.append((tag, code, len(payload) // size, payload))

    add(256, "I", [ncols])
    add(257, "I", [nrows])
    add(258, "H", [bits] * count)
    add(259, "H", [1])
    add(262, "H", [1])
    add(273, "I", [0])  # strip offset: patched below
    add(277, "H", [count])
    add(278, "I", [nrows])
    add(279, "I", [len(pixels)])
    add(284, "H", [1])
    if count > 1:
        add(338, "H", [0] * (count - 1))
    add(339, "H", [fmt] * count)
    add(34264, "d", [a, b_, 0.0, c, d, e, 0.0, f, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    if epsg is not None:
        keys = [(1024, 0, 1, 2 if geographic else 1), (1025, 0, 1, 1), (2048 if geographic else 3072, 0, 1, epsg)]
        add(34735, "H", [1, 1, 0, len(keys)] + [v for k in keys for v in k])
    if nodata is not None:
        add(42113, "s", repr(float(nodata)).replace("inf", "Infinity").encode() + b"\0")
    entries.sort()
    ifd_size = 2 + 12 * len(entries) + 4
    data_at = 8 + ifd_size
    extra, offsets = b"", []
    for tag, code, n, payload in entries:
        if len(payload) > 4:
            offsets.append(data_at + len(extra))
            extra += payload + b"\0" * (len(payload) % 2)
        else:
            offsets.append(None)
    strip_at = data_at + len(extra)
    out = bytearray(b"II*\0" + st_.pack("<I", 8) + st_.pack("<H", len(entries)))
    for (tag, code, n, payload), off in zip(entries, offsets):
        if tag == 273:
            payload = st_.pack("<I", strip_at)
        field = payload.ljust(4, b"\0") if off is None else st_.pack("<I", off)
        out += st_.pack("<HHI", tag, code, n) + field
    out += st_.pack("<I", 0) + extra + pixels
    return bytes(out)


def _tiff_bytes(b: Builder) -> bytes:
    nrows, ncols = b.r.randint(1, 5), b.r.randint(1, 5)
    count = b.pick((1, 1, 1, 2))
    dtype = b.pick(tuple(_TIFF_FORMATS))
    epsg = b.pick((None, 65000, 4979, 2263)) if b.bad(0.5) else b.pick((3006, 4326, 3857, 32633, 3035))
    if epsg == 4326:  # a few places, from the equator to the poles and across the antimeridian
        x0, y0 = b.pick(((17.9, 59.4), (-0.1, 0.05), (179.99, -16.9), (25.0, 84.01), (-70.0, -79.99), (10.0, 89.9)))
        dx = b.pick((0.001, 0.01, 1 / 1200))
    elif epsg == 3857:
        x0, y0, dx = b.r.uniform(-2e7, 2e7), b.r.uniform(-2e7, 2e7), b.pick((100.0, 30.0))
    else:
        x0, y0, dx = b.r.uniform(2e5, 9e5), b.r.uniform(6.1e6, 7.6e6), b.pick((100.0, 250.0, 1.0, 13.0))
    dy = dx if b.chance(0.8) else dx * b.pick((0.5, 2.0, 1.0000001))
    a, bb, d, e = dx, 0.0, 0.0, -dy
    k = b.r.randrange(6) if b.bad() else (0 if b.chance(0.1) else 6)
    if k == 0:
        e = dy  # south-up
    elif k == 1:
        bb, d = 0.3 * dx, 0.1 * dx  # rotated
    elif k == 2:
        a = -dx  # east to west
    elif k == 3:
        x0, y0 = b.pick((1e308, -1e308, 1e200, 5e-324)), b.pick((1e308, 0.0, -1e300))
    elif k == 4:
        a, e = b.pick((1e-300, 1e300, 1e150)), -b.pick((1e-300, 1e300, 1e150))
    elif k == 5:
        e = 0.0
    values = np.zeros((count, nrows, ncols))
    for band in range(count):
        values[band] = [[b.pick((0.0, 1.0, 7.5, 120.0, b.r.uniform(0, 50))) for _ in range(ncols)] for _ in range(nrows)]
    nodata = b.pick((None, None, -1.0, 0.0, math.nan, 255.0, 1e308))
    if b.chance(0.2) and nodata is not None:
        values.flat[b.r.randrange(values.size)] = nodata
    if b.bad():
        values.flat[b.r.randrange(values.size)] = b.pick((-1.0, math.nan, math.inf, -math.inf, 1e308, 3e38))
    with np.errstate(all="ignore"):
        if dtype[0] in "ui":
            info = np.iinfo(dtype)
            cast = np.clip(np.nan_to_num(values, nan=0.0), info.min, info.max).astype(dtype)
        else:
            cast = values.astype(dtype)
    if b.chance(0.01):  # a CRS without an EPSG code (rare: PROJ takes 0.1–0.2 s to identify one)
        data = _tiff_by_rasterio(cast, (a, bb, x0, d, e, y0), b.pick(RARE_TIFF_CRS), nodata)
    else:
        data = geotiff_bytes(cast, (a, bb, x0, d, e, y0), epsg, epsg in (4326, 4979), nodata)
    return broken(b, data)


def broken(b: Builder, data: bytes) -> bytes:
    """The bytes of a file, or (a flaw) the same truncated or with a few bytes overwritten."""
    if not data or not b.bad(0.3):
        return data
    data = bytearray(data)
    if b.chance(0.5):
        return bytes(data[: b.r.randrange(len(data) + 1)])
    for _ in range(b.r.randint(1, 8)):
        data[b.r.randrange(len(data))] = b.r.randrange(256)
    return bytes(data)


RARE_TIFF_CRS = ('LOCAL_CS["local",UNIT["metre",1]]',
                 "+proj=tmerc +lat_0=0 +lon_0=15 +k=0.9996 +x_0=500000 +y_0=0 +ellps=GRS80 +units=m +no_defs")


def _tiff_by_rasterio(values, affine, crs, nodata) -> bytes:
    import rasterio
    from rasterio.io import MemoryFile
    from rasterio.transform import Affine

    count, nrows, ncols = values.shape
    try:
        with MemoryFile() as mem:
            with mem.open(driver="GTiff", width=ncols, height=nrows, count=count, dtype=values.dtype.name, crs=crs,
                          transform=Affine(*affine), nodata=nodata) as dst:
                dst.write(values)
            return mem.read()
    except (rasterio.errors.RasterioError, ValueError, OverflowError):  # not writable: an empty file instead
        return b""


def test_hand_written_geotiff_reads_as_written(tmp_path):
    import rasterio

    values = np.arange(24, dtype="float32").reshape(2, 3, 4)
    path = tmp_path / "hand.tif"
    write(path, geotiff_bytes(values, (100.0, 0.0, 565_000.0, 0.0, -100.0, 6_496_000.0), 3006, False, -1.0))
    with rasterio.open(path) as src:
        assert src.crs.to_epsg() == 3006 and src.count == 2 and src.shape == (3, 4)
        assert tuple(src.transform)[:6] == (100.0, 0.0, 565_000.0, 0.0, -100.0, 6_496_000.0)
        assert src.nodata == -1.0
        np.testing.assert_array_equal(src.read(), values)
    write(path, geotiff_bytes(values[:1].astype("int16"), (0.01, 0.0, 18.0, 0.0, -0.01, 59.5), 4326, True, None))
    with rasterio.open(path) as src:
        assert src.crs.to_epsg() == 4326 and src.dtypes == ("int16",) and src.nodata is None
        np.testing.assert_array_equal(src.read(1), values[0].astype("int16"))


@FUZZ
@given(seed=SEEDS)
def test_fuzz_geotiff_loader(workdir, seed):
    b = Builder(seed)
    suffix = b.pick((".tif", ".tif", ".tif", ".tiff", ".png", ""))
    path = workdir / f"grid{suffix}"
    write(path, _tiff_bytes(b))
    options = {"band": junk_option(b, b.pick((1, 1, 2))), "cell_size": junk_option(b, b.pick((None, 100.0, 50.0)))}
    note(f"options {options}")
    check_grid(load_either_way(b, load_geotiff, path, options))


# --- vector grids -------------------------------------------------------------------------------

_SCB_X0, _SCB_Y0, _SCB_D = 565_000.0, 6_496_000.0, 100.0


def _lonlat_lattice():
    """Corners of a 5 × 5 block of SWEREF99 TM 100 m cells in lon/lat, computed once."""
    import pyproj

    tr = pyproj.Transformer.from_crs(3006, 4326, always_xy=True)
    xs = _SCB_X0 + _SCB_D * np.arange(6)
    ys = _SCB_Y0 - _SCB_D * np.arange(6)
    gx, gy = np.meshgrid(xs, ys)
    lon, lat = tr.transform(gx, gy)
    return np.asarray(lon), np.asarray(lat)


_LONLAT = _lonlat_lattice()


def _cell_ring(b: Builder, crs: str | None, i: int, j: int):
    if crs in (None, "EPSG:3006") or b.chance(0.05):
        x, y, d = _SCB_X0 + j * _SCB_D, _SCB_Y0 - i * _SCB_D, _SCB_D
        ring = [[x, y - d], [x + d, y - d], [x + d, y], [x, y], [x, y - d]]
    elif crs == "EPSG:3857":
        x, y, d = 2_000_000.0 + j * 200.0, 8_240_000.0 - i * 200.0, 200.0
        ring = [[x, y - d], [x + d, y - d], [x + d, y], [x, y], [x, y - d]]
    else:
        lon, lat = _LONLAT
        ring = [[lon[i + 1, j], lat[i + 1, j]], [lon[i + 1, j + 1], lat[i + 1, j + 1]], [lon[i, j + 1], lat[i, j + 1]],
                [lon[i, j], lat[i, j]], [lon[i + 1, j], lat[i + 1, j]]]
    k = b.r.randrange(5) if b.bad(0.3) else -1
    if k == 0:
        ring[1][0] += b.pick((1.0, 1e-3, 37.0))  # irregular
    elif k == 1:
        ring = ring[:3]  # too few points
    elif k == 2:
        ring[2] = [ring[0][0], ring[2][1]]  # self-touching
    elif k == 3:
        ring[0] = ring[-1] = [b.number(), b.number()]
    elif k == 4:
        ring = [[1e308, 1e308], [-1e308, 1e308], [-1e308, -1e308], [1e308, 1e308]]
    return ring


def _vector_bytes(b: Builder) -> tuple[bytes, str]:
    crs = b.pick((None, "EPSG:99999", "EPSG:2263")) if b.bad(0.3) else b.pick(("CRS84", "EPSG:3006", "EPSG:3857"))
    cells = [(i, j) for i in range(5) for j in range(5)]
    b.r.shuffle(cells)
    features = []
    for i, j in cells[: b.r.randint(0, 2) if b.bad(0.3) else b.r.randint(1, 6)]:
        ring = _cell_ring(b, crs, i, j)
        geom = {"type": b.pick(("MultiPolygon", "MultiPolygon", "Point")) if b.bad(0.3) else "Polygon",
                "coordinates": [ring]}
        if geom["type"] == "MultiPolygon":
            geom["coordinates"] = [[ring]]
        elif geom["type"] == "Point":
            geom["coordinates"] = ring[0]
        if b.bad(0.1):
            geom = b.pick((None, {"type": "Polygon", "coordinates": []}))
        count = b.pick((b.r.randint(0, 300), b.r.randint(0, 300), b.r.uniform(0, 50), 0))
        if b.bad(0.3):
            count = b.scalar()
        features.append({"type": "Feature", "properties": {"B": count, "T": b.r.uniform(0, 1e-6),
                                                           "name": f"c{i}{j}"}, "geometry": geom})
    if features and b.bad(0.2):
        features.append(json.loads(json.dumps(features[0])))  # a duplicate cell
    doc = {"type": "FeatureCollection", "features": features}
    if crs is not None:
        doc["crs"] = {"type": "name", "properties": {"name": crs if crs != "CRS84" else "urn:ogc:def:crs:OGC:1.3:CRS84"}}
    text = json.dumps(doc, allow_nan=True)
    return mutate(text, b.pick(MUTATIONS) if b.bad(0.3) else "none", b.r), crs


@FUZZ
@given(seed=SEEDS)
def test_fuzz_vector_grid_loader(workdir, seed):
    b = Builder(seed)
    suffix = b.pick((".geojson", ".geojson", ".json", ""))
    data, crs = _vector_bytes(b)
    path = workdir / f"cells{suffix}"
    write(path, data)
    column = b.pick(("T", "name", "missing", None, 3, True)) if b.bad(0.3) else "B"
    options = {
        "tolerance": junk_option(b, 1e-3),
        "cell_size": junk_option(b, b.pick((None, None, 100.0, 200.0))),
        "candidates": b.pick(((3857,), (99999,), ("3006",), 3006, [True])) if b.bad(0.2) else b.pick((None, None, (3006,))),
    }
    note(f"crs {crs}, column {column!r}, options {options}")
    if b.chance(0.5):
        check_grid(only_documented_errors(load, path, column=column, **options))
    else:
        check_grid(only_documented_errors(load_vector_grid, path, column, **options))


# --- SSB CSV ------------------------------------------------------------------------------------


def _ssb_id(x: int, y: int) -> int:
    return (x + 2_000_000) * 10**7 + y


def _ssb_text(b: Builder) -> str:
    d = b.pick((100, 100, 250, 1000))
    header = b.pick(("rute_m sum", "sum", "", "rute_1e400m sum", "rute_" + "9" * 400 + "m sum")) if b.bad(0.2) \
        else b.pick((f"rute_{d}m sum", f"rute_{d}m  sum"))
    lines = [header]
    for _ in range(b.r.randint(0, 1) if b.bad(0.2) else b.r.randint(1, 6)):
        x = 260_000 + d * b.r.randint(0, 8)
        y = 6_640_000 + d * b.r.randint(0, 8)
        cell_id = _ssb_id(x, y)
        count = b.pick((str(b.r.randint(0, 400)), f"{b.r.uniform(0, 40):.3f}", "0"))
        k = b.r.randrange(5) if b.bad(0.3) else -1
        if k == 0:
            cell_id = b.pick((10**20, 10**19, 2**63, -5, 10**400, 0, 10**15 + 7))
        elif k == 1:
            cell_id += b.pick((1, 37, d // 2))  # off the lattice
        elif k == 2:
            count = b.pick(("nan", "inf", "-1", "1e400", "1e308", "-0", "x", "1_000", "0x10", "٣"))
        elif k == 3:
            lines.append(b.pick(("", "   ", "1 2 3", "abc", "\t", "\x00\x01")))
            continue
        elif k == 4 and len(lines) > 1:
            lines.append(lines[-1])  # a duplicate id
            continue
        lines.append(f"{cell_id} {count}")
    if b.bad(0.05):  # one far corner: a lattice too large to allocate
        lines.append(f"{_ssb_id(260_000 + d * 10**6, 6_640_000)} 1")
    return b.pick(("\n", "\r\n")).join(lines)


@FUZZ
@given(seed=SEEDS)
def test_fuzz_ssb_loader(workdir, seed):
    b = Builder(seed)
    suffix = b.pick((".csv", ".csv", ".txt", ""))
    encoding = b.pick(("latin-1", "bom")) if b.bad(0.3) else "utf-8"
    text = _ssb_text(b)
    note(f"file: {text[:2000]!r}")
    data = b"\xef\xbb\xbf" + text.encode() if encoding == "bom" else text.encode(encoding, errors="replace")
    if b.bad(0.1):
        data += b"\xff\xfe\xe9"
    path = workdir / f"ssb{suffix}"
    write(path, data)
    options = {"cell_size": junk_option(b, b.pick((100.0, 250.0, 1000.0, 100)))}
    check_grid(load_either_way(b, load_ssb_csv, path, options))


# --- class images -------------------------------------------------------------------------------

PALETTE = list(PAPER_DENSITY_CLASSES)


def _image_bytes(b: Builder, fmt: str) -> bytes:
    from PIL import Image

    w, h = b.r.randint(1, 6), b.r.randint(1, 6)
    mode = b.pick(("RGB", "L", "P", "1", "LA", "I")) if b.bad(0.5) else "RGBA"
    colours = [tuple(b.r.randrange(256) for _ in range(4)) if b.bad(0.2) else b.pick(PALETTE) for _ in range(w * h)]
    im = Image.new("RGBA", (w, h))
    im.putdata(colours)
    if mode != "RGBA":
        im = im.convert(mode)
    out = io.BytesIO()
    try:
        im.save(out, format=fmt)
    except (OSError, ValueError, KeyError):
        im.convert("RGB").save(out, format=fmt)
    data = broken(b, out.getvalue())
    if fmt == "GIF" and b.bad(0.2):  # an animated GIF: two frames
        out = io.BytesIO()
        Image.new("P", (2, 2)).save(out, format="GIF", save_all=True, append_images=[Image.new("P", (2, 2), 1)])
        data = out.getvalue()
    return data


def _colour_weights(b: Builder):
    if not b.bad(0.5):
        return PAPER_DENSITY_CLASSES if b.chance(0.8) else {c[:3]: w for c, w in PAPER_DENSITY_CLASSES.items()}
    return b.pick(({}, {(1, 2): 1.0}, {(1, 2, 3): -1.0}, {(1, 2, 3): "x"}, {(256, 0, 0): 1.0}, {"abc": 1.0},
                   [((1, 2, 3), 1.0)], {(1.5, 2, 3): 1.0}, {(True, 0, 0): 1.0}, {(1, 2, 3): math.nan},
                   {(1, 2, 3): 10**400}, None, {(1, 2, 3, 255): 1.0, (1, 2, 3): 2.0}))


@FUZZ
@given(seed=SEEDS)
def test_fuzz_class_image_loader(workdir, seed):
    b = Builder(seed)
    fmt = b.pick(("PNG", "PNG", "GIF", "BMP"))
    path = workdir / f"classes.{fmt.lower()}"
    write(path, _image_bytes(b, fmt))
    options = {
        "colour_weights": _colour_weights(b),
        "pixel_size": junk_option(b, 15.0),
        "persons_per_weight": junk_option(b, 0.01),
        "x0": junk_option(b, 0.0),
        "y0": junk_option(b, b.pick((None, 1000.0))),
        "crs": junk_option(b, b.pick((None, None, 3006, 3857, 4326, 99999, "3006"))),
    }
    if options["crs"] == 3006 and options["x0"] == 0.0:
        options["x0"], options["y0"] = 565_000.0, 6_496_000.0
    note(f"options {options}")
    check_grid(load_either_way(b, load_class_image, path, options))


# --- arrays -------------------------------------------------------------------------------------


def _people(b: Builder):
    shape = b.pick(((0, 3), (3,), (2, 2, 2), ())) if b.bad(0.3) else b.pick(((2, 3), (1, 1), (4, 4)))
    k = b.r.randrange(4, 10) if b.bad() else 0
    if k < 4:
        return np.abs(np.array([b.r.uniform(0, 50) for _ in range(int(np.prod(shape)))]).reshape(shape))
    if k == 4:
        return np.ones(shape, dtype=b.pick((bool, complex, np.int8, np.uint64, np.float16, object, str, "M8[s]")))
    if k == 5:
        arr = np.ones(shape, dtype=object)
        if arr.size:
            arr.flat[0] = b.scalar()
        return arr
    if k == 6:
        return [[b.scalar() for _ in range(3)] for _ in range(2)]
    if k == 7:
        return [[1.0, 2.0], [3.0]]
    if k == 8:
        arr = np.ones(shape)
        if arr.size:
            arr.flat[0] = b.pick((-1.0, math.nan, math.inf, 1e308))
        return arr
    return b.junk()


@FUZZ
@given(seed=SEEDS)
def test_fuzz_from_array(seed):
    b = Builder(seed)
    people = _people(b)
    crs = junk_option(b, b.pick((None, 3006, 3857, 4326, 32633, 99999, 3395)))
    x0 = junk_option(b, _SCB_X0 if crs is not None else 0.0)
    y0 = junk_option(b, _SCB_Y0 if crs is not None else 0.0)
    cell_size = junk_option(b, b.pick((100.0, 13.0, 1)))
    note(f"people {people!r}, x0 {x0!r}, y0 {y0!r}, cell_size {cell_size!r}, crs {crs!r}")
    check_grid(only_documented_errors(from_array, people, x0, y0, cell_size, crs))
