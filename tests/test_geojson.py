"""The path reader (skyrisk.flightplan.geojson): the broken files of issue 12, each one clear ValueError that
names the file and the member; and the CRS rule (a Web Mercator path is reprojected, so its length
is the ground length)."""

from __future__ import annotations

import json
import math

import numpy as np
import pyproj
import pytest

from skyrisk.cli import main
from skyrisk.flightplan import LONLAT, crs_of_geojson, parse_json, read_linestring, to_grid_crs

LINE = {"type": "LineString", "coordinates": [[18.0, 59.3], [18.01, 59.31]]}


def _named(name):
    return {"type": "name", "properties": {"name": name}}


@pytest.mark.parametrize(
    "text, match",
    [
        (json.dumps({"type": "FeatureCollection", "features": None}),
         r"member 'features' must be an array of Feature objects, got null"),
        (json.dumps({"type": "FeatureCollection", "features": 3}),
         r"member 'features' must be an array of Feature objects, got the number 3"),
        (json.dumps({"type": "FeatureCollection", "features": [3]}), r"features\[0\] must be a Feature object, got the number 3"),
        (json.dumps({"type": "FeatureCollection", "features": [{"geometry": "x"}]}),
         r"features\[0\]\.geometry must be a geometry object or null, got the string 'x'"),
        (json.dumps({"type": "Feature", "geometry": "LineString"}),
         r"member 'geometry' must be a LineString geometry object, got the string 'LineString'"),
        (json.dumps({**LINE, "crs": 3006}),
         r"member 'crs' must be \{\"type\": \"name\", \"properties\": \{\"name\": \"EPSG:<code>\"\}\} or a CRS84 name; "
         r"got the number 3006"),
        (json.dumps({**LINE, "crs": _named(3006)}), r"member 'crs' must be .*; got an object"),
        (json.dumps({**LINE, "crs": {"type": "name", "properties": "x"}}), r"member 'crs' must be .*; got an object"),
        (json.dumps({**LINE, "crs": _named("EPSG:99999")}),
         r"member 'crs' names 'EPSG:99999', but EPSG:99999 is not in the EPSG database"),
        (json.dumps({**LINE, "crs": _named("EPSG:5773")}), r"EPSG:5773 \(EGM96 height\) is not a 2-D horizontal CRS"),
        (json.dumps({**LINE, "crs": _named("EPSG:" + "9" * 30)}), r"which is no CRS that skyrisk reads"),
        ('{"type": "LineString", "coordinates": ' + "[" * 100_000 + "]" * 100_000 + "}",
         r"is not valid GeoJSON that skyrisk reads \(arrays or objects nested too deeply\)"),
        ('{"type": "LineString", "coordinates": [[1' + "0" * 400 + ', 1], [2, 3]]}',
         r"is not valid GeoJSON \(the integer 10+… \(401 digits\) is beyond the float range"),
        ('{"type": "LineString", "coordinates": [[' + "9" * 320 + ', 1], [2, 3]]}',
         r"the integer 9+… is beyond the float range"),
        ('{"type": "LineString", "coordinates": [[1e400, 1], [2, 3]]}', r"the number 1e400 is beyond the float range"),
        ('{"type": "LineString", "coordinates": [[NaN, 1], [2, 3]]}', r"NaN is not a JSON number"),
        (json.dumps({"type": "LineString", "coordinates": [[[18.0, 59.3]], [[18.1, 59.3]]]}),
         r"coordinates\[0\] must be \[x, y\] or \[x, y, z\] numbers, got \[\[18.0, 59.3\]\]"),
        (json.dumps({"type": "LineString", "coordinates": [[True, 59.3], [18.1, 59.3]]}),
         r"coordinates\[0\] must be \[x, y\] or \[x, y, z\] numbers, got \[true, 59.3\]"),
        (json.dumps({"type": "LineString", "coordinates": "abc"}),
         r"member 'coordinates' must be an array of \[x, y\] or \[x, y, z\] positions, got the string 'abc'"),
        (json.dumps({"type": ["LineString"]}), r"got a member 'type' that is an array of 1 item"),
        (json.dumps({"type": "LineString", "coordinates": [[18.0, 59.3]]}), r"at least 2 vertices, got 1"),
        ("[1, 2]", r"is not a GeoJSON object \(got an array of 2 items\)"),
        ("\udcff", r"is not UTF-8 text"),
    ],
)
def test_broken_path_files_raise_one_value_error(tmp_path, text, match):
    path = tmp_path / "broken.geojson"
    path.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    with pytest.raises(ValueError, match=match) as info:
        read_linestring(path)
    assert "broken.geojson" in str(info.value) and "\n" not in str(info.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ValueError, match=r"does not exist"):
        read_linestring(tmp_path / "none.geojson")
    with pytest.raises(ValueError, match=r"is a directory, not a GeoJSON file"):
        read_linestring(tmp_path)
    with pytest.raises(ValueError, match=r"path must be a file path, got 3"):
        read_linestring(3)


def test_parse_json_keeps_valid_numbers():
    obj = parse_json(b'\xef\xbb\xbf{"a": [1, -2.5e-300, 1.7976931348623157e308, ' + b"9" * 300 + b"]}", "x")
    assert obj["a"][:3] == [1, -2.5e-300, 1.7976931348623157e308] and obj["a"][3] == int("9" * 300)


def test_crs_member_readings():
    assert crs_of_geojson({}) == LONLAT
    assert crs_of_geojson({"crs": _named("urn:ogc:def:crs:OGC:1.3:CRS84")}) == LONLAT
    assert crs_of_geojson({"crs": _named("EPSG:4326")}) == LONLAT
    assert crs_of_geojson({"crs": _named("urn:ogc:def:crs:EPSG::3006")}) == 3006
    assert crs_of_geojson({"crs": _named("EPSG:3857")}) == 3857


def test_to_grid_crs_refuses_what_it_cannot_place():
    v = np.array([[18.0, 59.3], [18.1, 59.3]])
    with pytest.raises(ValueError, match=r"local unreferenced frame"):
        to_grid_crs(v, LONLAT, None)
    with pytest.raises(ValueError, match=r"outside \[-180, 180\] × \[-90, 90\]"):
        to_grid_crs(v * 10, LONLAT, 3006)
    with pytest.raises(ValueError, match=r"EPSG:99999 is not in the EPSG database"):
        to_grid_crs(v, 99999, 3006)
    with pytest.raises(ValueError, match=r"path vertices must be an array of real numbers, got an array of complex"):
        to_grid_crs(v + 0j, LONLAT, 3006)


def test_web_mercator_path_is_reprojected_to_its_ground_length(tmp_path):
    """Issue 12: a 4.3 km path in EPSG:3857 read as metres would be 8.3 km long at 59° N."""
    geod = pyproj.Geod(ellps="WGS84")
    lon, lat = [18.00, 18.075], [59.33, 59.33]
    ground = geod.line_length(lon, lat)
    merc = pyproj.Transformer.from_crs(4326, 3857, always_xy=True)
    xy = [list(merc.transform(a, b)) for a, b in zip(lon, lat)]
    assert math.dist(*xy) == pytest.approx(ground / math.cos(math.radians(59.33)), rel=5e-3)  # the trap
    path = tmp_path / "merc.geojson"
    path.write_text(json.dumps({"type": "LineString", "coordinates": xy, "crs": _named("EPSG:3857")}))
    vertices, crs = read_linestring(path)
    assert crs == 3857
    placed = to_grid_crs(vertices, crs, 3006)
    assert math.dist(*placed) == pytest.approx(ground, rel=1e-3)  # SWEREF99 TM: true to scale there


def test_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    grid = tmp_path / "grid.csv"
    grid.write_text("rute_100m sum\n22600006640000 10\n22601006640000 20\n")
    for k, doc in enumerate([{"type": "FeatureCollection", "features": None}, {**LINE, "crs": _named("EPSG:99999")}]):
        path = tmp_path / f"bad{k}.geojson"
        path.write_text(json.dumps(doc))
        status = main(["exposure", "--grid", str(grid), "--path", str(path), "--r", "10"])
        out, err = capsys.readouterr()
        assert status == 2 and out == ""
        assert err.count("\n") == 1 and err.startswith("skyrisk exposure: error: ") and f"bad{k}.geojson" in err
