"""KML / KMZ and DJI WPML flight plans: skyrisk.flightplan.formats.kml and .wpml.

Round trips (positions within 1e-7 deg, heights 1 cm, speeds 1 mm/s; these writers are exact), the
rules of each module docstring (which path is flown, altitudeMode / executeHeightMode, speeds,
refusals), and cross-checks against independent readers: GDAL's KML drivers (pyogrio) and fastkml.

No real WPML mission is available, so the WPML fixtures are written here after the structure of
DJI's published WPML documentation: "waylines.wpml" and "template.kml" in DJI Cloud API, DJI WPML
(https://developer.dji.com/doc/cloud-api-tutorial/en/api-reference/dji-wpml/waylines-wpml.html,
.../template-kml.html, .../common-element.html; WPML 1.0.0 and 1.0.2 namespaces): a ``kml`` root
with the ``wpml`` namespace, ``wpml:missionConfig``, one ``Folder`` per wayline with
``wpml:executeHeightMode``, ``wpml:autoFlightSpeed`` and ``Placemark``\\ s holding a ``Point``,
``wpml:index``, ``wpml:executeHeight`` and ``wpml:waypointSpeed``; template.kml's Folder with
``wpml:templateType``, ``wpml:waylineCoordinateSysParam/wpml:heightMode`` and Placemarks with
``wpml:height``, ``wpml:useGlobalHeight`` and ``wpml:useGlobalSpeed``.
"""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from skyrisk.flightplan.formats import (
    PlanFileError,
    ReadOptions,
    WriteOptions,
    format_of,
    plan_bytes,
    read_plan,
    read_plan_bytes,
    write_plan,
)
from skyrisk.flightplan.plan import FlightPlan, Waypoint

KML_NS = "http://www.opengis.net/kml/2.2"
GX_NS = "http://www.google.com/kml/ext/2.2"
SPEED = ReadOptions(speed=8.0)


def kml_doc(body: str, ns: str = KML_NS) -> bytes:
    xmlns = f' xmlns="{ns}"' if ns else ""
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<kml{xmlns} xmlns:gx="{GX_NS}"><Document>{body}'
            "</Document></kml>").encode()


def line_placemark(coords: str, mode: str | None = "relativeToGround", name: str = "route") -> str:
    alt = f"<altitudeMode>{mode}</altitudeMode>" if mode else ""
    return f"<Placemark><name>{name}</name><LineString>{alt}<coordinates>{coords}</coordinates></LineString></Placemark>"


def read_kml(data: bytes, options: ReadOptions = SPEED):
    return read_plan_bytes(data, "kml", "t.kml", options)


def assert_same_plan(got: FlightPlan, want: FlightPlan, speeds: bool = True) -> None:
    assert len(got.points) == len(want.points)
    for a, b in zip(got.points, want.points):
        assert abs(a.lon - b.lon) <= 1e-7 and abs(a.lat - b.lat) <= 1e-7
        assert abs(a.alt - b.alt) <= 0.01
        assert (a.time is None) == (b.time is None)
        if a.time is not None:
            assert a.time == pytest.approx(b.time, abs=1e-6)
    if speeds:
        assert np.allclose(got.speeds, want.speeds, atol=1e-3, rtol=0)


# --- plans for round trips -------------------------------------------------------------------------------
@st.composite
def plans(draw, timed=None, named=True):
    n = draw(st.integers(2, 7))
    lon0 = draw(st.floats(-179.0, 179.0))
    lat0 = draw(st.floats(-80.0, 80.0))
    offsets = st.floats(-0.02, 0.02, allow_subnormal=False)
    pts = [Waypoint(lon0 + draw(offsets), lat0 + draw(offsets), draw(st.floats(0.0, 500.0, allow_subnormal=False)))
           for _ in range(n)]
    speeds = [draw(st.floats(0.5, 60.0)) for _ in range(n - 1)]
    name = draw(st.one_of(st.none(), st.text("abc xyz&<>é-_", min_size=1, max_size=12).map(str.strip)
                          .filter(bool))) if named else None
    vehicle = draw(st.one_of(st.none(), st.sampled_from(["dji_m30", "quadcopter"]))) if named else None
    plan = FlightPlan.from_points(pts, speeds, name=name, vehicle=vehicle)
    if timed if timed is not None else draw(st.booleans()):
        t0 = draw(st.floats(0.0, 2e9))
        times = [t0]
        for seg in plan.segments():
            times.append(times[-1] + seg.duration_s)
        plan = FlightPlan.from_points([Waypoint(p.lon, p.lat, p.alt, t) for p, t in zip(plan.points, times)],
                                      speeds, name=name, vehicle=vehicle)
    return plan


ROUTE = FlightPlan.from_points([Waypoint(24.90, 60.10, 0.0), Waypoint(24.91, 60.11, 50.5),
                                Waypoint(24.925, 60.105, 80.0), Waypoint(24.92, 60.10, 0.0)],
                               [5.0, 7.25, 6.0], name="route 1", vehicle="dji_m30")


def dem(tmp_path, base: float = 100.0, step: float = 10.0):
    """A GeoTIFF in lon/lat, 0.01 deg cells over lon 24.85..25.00, lat 60.05..60.15: ground = base + step·column."""
    import rasterio
    from rasterio.transform import from_origin

    data = (base + step * np.arange(15, dtype=np.float32))[None, :].repeat(10, axis=0)
    path = tmp_path / "dem.tif"
    with rasterio.open(path, "w", driver="GTiff", width=15, height=10, count=1, dtype="float32", crs="EPSG:4326",
                       transform=from_origin(24.85, 60.15, 0.01, 0.01)) as dst:
        dst.write(data, 1)
    return path


def ground(lon: float, base: float = 100.0, step: float = 10.0) -> float:
    return base + step * int(np.floor((lon - 24.85) / 0.01))


# --- KML: round trips and independent readers ------------------------------------------------------------
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plans(), st.sampled_from(["kml", "kmz"]))
def test_kml_round_trip_is_exact(plan, fmt):
    got = read_plan_bytes(plan_bytes(plan, fmt), fmt, f"t.{fmt}")
    assert got.plan == plan  # exact: repr floats, speeds and times in skyrisk's ExtendedData
    assert got.format == fmt and got.warnings == () and got.height_reference == "above_ground"


def test_kml_round_trip_keeps_a_plan_on_the_ground():
    # skyrisk's own file holds exactly the plan: all-zero heights are not the GIS 2.5-D case
    plan = FlightPlan.from_points([Waypoint(24.9, 60.1, 0.0), Waypoint(24.91, 60.1, 0.0)], 3.0)
    assert read_kml(plan_bytes(plan, "kml"), ReadOptions()).plan == plan


def test_kml_writer_is_read_by_fastkml():
    from fastkml import kml as fastkml

    doc = fastkml.KML.from_string(plan_bytes(ROUTE, "kml"))
    placemark = next(iter(next(iter(doc.features)).features))
    assert placemark.name == "route 1"
    assert placemark.kml_geometry.altitude_mode.value == "relativeToGround"
    assert np.array_equal(np.asarray(placemark.geometry.coords), [(p.lon, p.lat, p.alt) for p in ROUTE.points])
    data = {d.name: d.value for d in placemark.extended_data.elements}
    assert [float(v) for v in data["skyrisk:speeds"].split()] == list(ROUTE.speeds)


@pytest.mark.parametrize("fmt", ["kml", "kmz"])
def test_kml_writer_is_read_by_gdal(tmp_path, fmt):
    pyogrio = pytest.importorskip("pyogrio")
    path = write_plan(ROUTE, tmp_path / f"route.{fmt}")
    df = pyogrio.read_dataframe(path)
    assert len(df) == 1 and df["Name"][0] == "route 1"
    assert np.array_equal(np.asarray(df.geometry[0].coords), [(p.lon, p.lat, p.alt) for p in ROUTE.points])
    if "altitudeMode" in df:  # LIBKML reports it; the plain KML driver does not
        assert df["altitudeMode"][0] == "relativeToGround"


def test_kml_reader_agrees_with_gdal_on_files_gdal_writes(tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    import geopandas as gpd
    import shapely

    line = shapely.LineString([(24.9, 60.1, 10.0), (24.9123456789, 60.11, 20.25), (24.93, 60.12, 35.5)])
    frame = gpd.GeoDataFrame({"Name": ["gdal line"], "altitudeMode": ["relativeToGround"]}, geometry=[line], crs=4326)
    libkml = tmp_path / "libkml.kml"
    pyogrio.write_dataframe(frame, libkml, driver="LIBKML")
    got = read_plan(libkml, options=SPEED)
    gdal = np.asarray(pyogrio.read_dataframe(libkml).geometry[0].coords)
    assert np.array_equal([(p.lon, p.lat, p.alt) for p in got.plan.points], gdal)
    assert got.plan.name == "gdal line" and got.plan.speeds == (8.0, 8.0)
    # GDAL's plain KML driver writes no altitudeMode: KML's default, clampToGround, a line on the ground
    plain = tmp_path / "plain.kml"
    pyogrio.write_dataframe(frame[["Name", "geometry"]], plain, driver="KML")
    with pytest.raises(PlanFileError, match=r"clampToGround.*altitude="):
        read_plan(plain, options=SPEED)
    got = read_plan(plain, options=ReadOptions(speed=8.0, altitude=40.0))
    lonlat = np.asarray(pyogrio.read_dataframe(plain).geometry[0].coords)[:, :2]
    assert np.array_equal([(p.lon, p.lat) for p in got.plan.points], lonlat)
    assert [p.alt for p in got.plan.points] == [40.0] * 3


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 6), data=st.data(), ns=st.sampled_from([KML_NS, "http://earth.google.com/kml/2.1", ""]),
       wrap=st.sampled_from(["plain", "folder", "multigeometry", "nested"]), spaces=st.booleans())
def test_kml_reader_agrees_with_gdal_on_hand_written_files(tmp_path_factory, n, data, ns, wrap, spaces):
    pyogrio = pytest.importorskip("pyogrio")
    lon0, lat0 = data.draw(st.floats(-179, 179)), data.draw(st.floats(-85, 85))
    near = st.floats(-0.5, 0.5)
    pts = [(lon0 + data.draw(near), lat0 + data.draw(near), data.draw(st.floats(1, 3000))) for _ in range(n)]
    sep = ", " if spaces else ","
    coords = "\n ".join(sep.join(repr(v) for v in p) for p in pts)
    line = f"<LineString><altitudeMode>relativeToGround</altitudeMode><coordinates>{coords}</coordinates></LineString>"
    geometry = {"plain": line, "folder": line, "multigeometry": f"<MultiGeometry>{line}</MultiGeometry>",
                "nested": f"<MultiGeometry><MultiGeometry>{line}</MultiGeometry></MultiGeometry>"}[wrap]
    body = f"<Placemark><name>x</name>{geometry}</Placemark><Placemark><name>pin</name><Point><coordinates>1,2</coordinates></Point></Placemark>"
    if wrap in ("folder", "nested"):
        body = f"<Folder><name>f</name><Folder>{body}</Folder></Folder>"
    path = tmp_path_factory.mktemp("kml") / "hand.kml"
    path.write_bytes(kml_doc(body, ns))
    got = read_plan(path, options=SPEED)
    def lines_of(g):  # GDAL gives a nested MultiGeometry as a GeometryCollection
        if g is None or g.geom_type == "Point":
            return []
        return [g] if g.geom_type == "LineString" else [x for part in g.geoms for x in lines_of(part)]

    lines = [x for layer, _ in pyogrio.list_layers(path)  # GDAL: a layer per Folder
             for g in pyogrio.read_dataframe(path, layer=layer).geometry for x in lines_of(g)]
    assert len(lines) == 1
    gdal = np.asarray(lines[0].coords)
    assert np.allclose([(p.lon, p.lat, p.alt) for p in got.plan.points], gdal, rtol=0, atol=1e-9)
    assert got.warnings == ("t.kml: placemark 1 ('pin'): Point, not a path; skipped".replace("t.kml", str(path)),)


# --- KML: which path ---------------------------------------------------------------------------------------
def test_kml_refuses_several_paths_and_lists_them():
    body = line_placemark("1,2,10 1.01,2,10", name="first") + line_placemark("3,4,10 3.01,4,10", name="second")
    with pytest.raises(PlanFileError, match=r"2 paths \(placemark 0 'first' LineString; placemark 1 'second' "
                                            r"LineString\); skyrisk reads one flight plan per file"):
        read_kml(kml_doc(body))
    two = ("<Placemark><name>pair</name><MultiGeometry><LineString><altitudeMode>relativeToGround</altitudeMode>"
           "<coordinates>1,2,10 1.01,2,10</coordinates></LineString><LineString><coordinates>3,4,5 3.1,4,5"
           "</coordinates></LineString></MultiGeometry></Placemark>")
    with pytest.raises(PlanFileError, match="2 paths"):
        read_kml(kml_doc(two))


def test_kml_select_names_the_placemark_to_read():
    body = line_placemark("1,2,10 1.01,2,10", name="first") + line_placemark("3,4,10 3.01,4,10", name="second")
    with pytest.raises(PlanFileError, match=r"2 paths .*pass select= 'placemark N' or the placemark's name"):
        read_kml(kml_doc(body))
    assert read_kml(kml_doc(body), ReadOptions(speed=5.0, select="placemark 1")).plan.points[0].lon == 3.0
    assert read_kml(kml_doc(body), ReadOptions(speed=5.0, select="first")).plan.points[0].lon == 1.0
    with pytest.raises(PlanFileError, match=r"select 'third' names no placemark with a path; the file's are: "
                                            r"placemark 0 'first', placemark 1 'second'"):
        read_kml(kml_doc(body), ReadOptions(speed=5.0, select="third"))


def test_kml_refuses_a_file_without_a_path():
    with pytest.raises(PlanFileError, match=r"no LineString or gx:Track.*1 placemark"):
        read_kml(kml_doc("<Placemark><Point><coordinates>1,2,3</coordinates></Point></Placemark>"))


def test_kml_skipped_placemarks_are_listed_with_their_index():
    body = ("<Placemark><name>home</name><Point><coordinates>1,2</coordinates></Point></Placemark>"
            "<Placemark><name>area</name><Polygon><outerBoundaryIs><LinearRing><coordinates>0,0 1,0 1,1 0,0"
            "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>" + line_placemark("1,2,10 1.01,2,12"))
    got = read_kml(kml_doc(body))
    assert got.warnings == ("t.kml: placemark 0 ('home'): Point, not a path; skipped",
                            "t.kml: placemark 1 ('area'): Polygon, not a path; skipped")
    assert got.plan.name == "route"


# --- KML: heights -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", [None, "clampToGround"])
def test_kml_clamped_line_needs_altitude(mode):
    data = kml_doc(line_placemark("1,2,30 1.01,2,30", mode))
    with pytest.raises(PlanFileError, match=r"clampToGround: the path lies on the ground.*altitude= \(--altitude M\)"):
        read_kml(data)
    got = read_kml(data, ReadOptions(speed=5.0, altitude=45.0))
    assert [p.alt for p in got.plan.points] == [45.0, 45.0] and got.warnings == ()


@pytest.mark.parametrize("mode", ["clampToSeaFloor", "relativeToSeaFloor"])
def test_kml_sea_floor_modes_are_refused_unless_altitude(mode):
    data = kml_doc(f"<Placemark><LineString><gx:altitudeMode>{mode}</gx:altitudeMode>"
                   "<coordinates>1,2,30 1.01,2,30</coordinates></LineString></Placemark>")
    with pytest.raises(PlanFileError, match=rf"altitudeMode {mode}.*altitude="):
        read_kml(data)
    got = read_kml(data, ReadOptions(speed=5.0, altitude=20.0))
    assert [p.alt for p in got.plan.points] == [20.0, 20.0]


def test_kml_unknown_altitude_mode_is_refused():
    with pytest.raises(PlanFileError, match=r"altitudeMode is 'onTheMoon'; KML defines relativeToGround"):
        read_kml(kml_doc(line_placemark("1,2,3 1.1,2,3", "onTheMoon")))


def test_kml_altitude_replaces_heights_with_a_warning():
    got = read_kml(kml_doc(line_placemark("1,2,30 1.01,2,50")), ReadOptions(speed=5.0, altitude=10.0))
    assert [p.alt for p in got.plan.points] == [10.0, 10.0]
    assert got.warnings == (("t.kml: placemark 0 ('route'): LineString: its relativeToGround heights were replaced "
                             "by altitude= 10 m above ground"),)


def test_kml_relative_to_ground_zero_heights_are_refused():
    with pytest.raises(PlanFileError, match=r"every point is 0 m above ground.*altitude="):
        read_kml(kml_doc(line_placemark("1,2,0 1.01,2,0")))


def test_kml_points_without_height_take_default_altitude():
    data = kml_doc(line_placemark("1,2 1.01,2,25"))
    with pytest.raises(PlanFileError, match=r"coordinates\[0\] has no height.*default_altitude="):
        read_kml(data)
    got = read_kml(data, ReadOptions(speed=5.0, default_altitude=12.0))
    assert [p.alt for p in got.plan.points] == [12.0, 25.0]


def test_kml_absolute_heights_need_terrain_or_home_elevation(tmp_path):
    data = kml_doc(line_placemark("24.905,60.1,150 24.935,60.1,180.5", "absolute"))
    with pytest.raises(PlanFileError, match=r"above mean sea level.*terrain=.*home_elevation="):
        read_kml(data)
    flat = read_kml(data, ReadOptions(speed=5.0, home_elevation=100.0))
    assert [p.alt for p in flat.plan.points] == [50.0, 80.5]
    assert (flat.height_reference, flat.height_conversion) == ("amsl", "flat_ground_at_home")
    assert any("flat ground at the home elevation, 100 m" in w for w in flat.warnings)
    dem_path = dem(tmp_path)
    through = read_kml(data, ReadOptions(speed=5.0, terrain=dem_path))
    assert [p.alt for p in through.plan.points] == pytest.approx([150 - ground(24.905), 180.5 - ground(24.935)])
    assert through.height_conversion == "terrain" and through.warnings == ()
    with pytest.raises(PlanFileError, match="below ground"):
        read_kml(kml_doc(line_placemark("24.905,60.1,10 24.935,60.1,180", "absolute")),
                 ReadOptions(speed=5.0, terrain=dem_path))


# --- KML: speeds and times ----------------------------------------------------------------------------------
def test_kml_speed_comes_from_the_options():
    data = kml_doc(line_placemark("1,2,10 1.01,2,10 1.02,2,10"))
    assert read_kml(data, ReadOptions(default_speed=4.5)).plan.speeds == (4.5, 4.5)
    assert read_kml(data, ReadOptions(speed=6.0, default_speed=4.5)).plan.speeds == (6.0, 6.0)
    with pytest.raises(PlanFileError, match=r"stores no speed; pass speed="):
        read_kml(data, ReadOptions())
    with pytest.raises(PlanFileError, match=r"speed= .* 300"):
        read_kml(data, ReadOptions(speed=300.0))


def test_kml_skyrisk_speeds_win_and_are_checked():
    plan_kml = plan_bytes(ROUTE, "kml")
    got = read_kml(plan_kml, ReadOptions(speed=9.0))
    assert got.plan.speeds == ROUTE.speeds
    assert got.warnings == (("t.kml: placemark 0 ('route 1'): LineString: speed= 9 m/s not used: the file stores a "
                             "speed per segment (skyrisk:speeds)"),)
    short = plan_kml.replace(b"<value>5.0 7.25 6.0</value>", b"<value>5.0 7.25</value>")
    with pytest.raises(PlanFileError, match=r"skyrisk:speeds holds 2 speeds for 3 segments"):
        read_kml(short)
    bad = plan_kml.replace(b"<value>5.0 7.25 6.0</value>", b"<value>5.0 fast 6.0</value>")
    with pytest.raises(PlanFileError, match=r"skyrisk:speeds\[1\] is 'fast', not a number"):
        read_kml(bad)


def track(whens, coords, mode="relativeToGround"):
    w = "".join(f"<when>{t}</when>" for t in whens)
    c = "".join(f"<gx:coord>{x}</gx:coord>" for x in coords)
    return kml_doc(f"<Placemark><name>log</name><gx:Track><altitudeMode>{mode}</altitudeMode>{w}{c}</gx:Track>"
                   "</Placemark>")


def test_kml_gx_track_times_become_plan_times():
    got = read_kml(track(["2024-05-01T10:00:00Z", "2024-05-01T10:00:20Z", "2024-05-01T10:01:20Z",
                          "2024-05-01T10:01:30+00:00"],
                         ["24.9 60.1 30", "24.901 60.1 30", "24.901 60.1 30", "24.901 60.1 40"]), ReadOptions())
    plan = got.plan
    assert [p.time - plan.points[0].time for p in plan.points] == [0.0, 20.0, 80.0, 90.0]
    seg = plan.segments()
    assert plan.speeds[0] == pytest.approx(seg[0].length_m / 20.0)
    assert plan.speeds[2] == pytest.approx(10.0 / 10.0)
    assert plan.speeds[1] == 0.01  # the hover
    assert got.warnings == (("t.kml: placemark 0 ('log'): gx:Track: 1 segment(s) of zero length (hovers) fly the "
                             "least speed, 0.01 m/s; their times give their durations"),)


def test_kml_gx_track_refusals():
    with pytest.raises(PlanFileError, match=r"holds 1 <when> times for 2 gx:coord"):
        read_kml(track(["2024-05-01T10:00:00Z"], ["24.9 60.1 30", "24.901 60.1 30"]))
    with pytest.raises(PlanFileError, match=r"when\[1\] is 'yesterday', not an ISO 8601"):
        read_kml(track(["2024-05-01T10:00:00Z", "yesterday"], ["24.9 60.1 30", "24.901 60.1 30"]))
    with pytest.raises(PlanFileError, match=r"gx:coord\[1\] is '24.901,60.1,30'"):
        read_kml(track([], ["24.9 60.1 30", "24.901,60.1,30"]))
    untimed = read_kml(track([], ["24.9 60.1 30", "24.901 60.1 30"]))
    assert not untimed.plan.is_timed and untimed.plan.speeds == (8.0,)


# --- KML: bad files ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("coords, match", [
    ("1,2,10 1.01,2,10,4", r"coordinates\[1\] is '1.01,2,10,4'; a KML coordinate is lon,lat\[,alt\]"),
    ("1,2,10 east,2,10", r"coordinates\[1\] is 'east', not a number"),
    ("1,2,10 1.01,2,nan", r"coordinates\[1\] is 'nan', not a finite number"),
    ("1,2,10 181,2,10", r"placemark 0 \('route'\): LineString: coordinates\[1\]: lon must lie in \[-180, 180\]"),
    ("1,2,10", r"holds 1 position\(s\)"),
])
def test_kml_bad_coordinates_are_refused_by_index(coords, match):
    with pytest.raises(PlanFileError, match=match):
        read_kml(kml_doc(line_placemark(coords)))


def test_kml_refuses_entities_malformed_xml_and_other_roots():
    bomb = (b'<?xml version="1.0"?><!DOCTYPE kml [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>'
            b'<kml xmlns="http://www.opengis.net/kml/2.2"><Document><name>&b;</name></Document></kml>')
    with pytest.raises(PlanFileError, match=r"declares XML entities"):
        read_kml(bomb)
    with pytest.raises(PlanFileError, match=r"not well-formed XML"):
        read_kml(b"<kml><Document>")
    with pytest.raises(PlanFileError, match=r"root element is 'gpx'.*not a KML <kml>"):
        read_kml(b'<gpx xmlns="http://www.topografix.com/GPX/1/1"/>')


def test_kml_refuses_more_points_than_max_points_before_building_them():
    # the third point is bad: refused for the count first, so no point was built
    from skyrisk.flightplan.geojson import KeywordError

    with pytest.raises(KeywordError, match=r"has 3 points, more than the bound of 2.*max_points="):
        read_kml(kml_doc(line_placemark("1,2,10 1.01,2,10 181,2,10")), ReadOptions(speed=5.0, max_points=2))


def test_kml_writer_refuses_a_name_xml_cannot_carry():
    plan = FlightPlan.from_points(ROUTE.points, ROUTE.speeds, name="bad\x01name")
    with pytest.raises(PlanFileError, match=r"plan.name is 'bad\\x01name'.*XML 1.0 cannot carry"):
        plan_bytes(plan, "kml")


# --- KMZ ---------------------------------------------------------------------------------------------------
def zipped(entries: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            z.writestr(name, data)
    return buf.getvalue()


def test_kmz_reads_doc_kml_else_the_first_kml():
    a = kml_doc(line_placemark("1,2,10 1.01,2,10", name="a"))
    b = kml_doc(line_placemark("1,2,10 1.01,2,10", name="b"))
    assert read_plan_bytes(zipped({"files/b.kml": b, "doc.kml": a}), "kmz", "t.kmz", SPEED).plan.name == "a"
    assert read_plan_bytes(zipped({"files/b.kml": b, "z.kml": a}), "kmz", "t.kmz", SPEED).plan.name == "b"
    with pytest.raises(PlanFileError, match=r"holds no .kml document"):
        read_plan_bytes(zipped({"img.png": b"x"}), "kmz", "t.kmz", SPEED)


def test_kmz_holding_wpmz_is_refused_with_advice():
    data = plan_bytes(ROUTE.__class__.from_points(ROUTE.points, ROUTE.speeds), "wpml")
    with pytest.raises(PlanFileError, match=r"DJI WPML mission.*fmt='wpml', --from wpml"):
        read_plan_bytes(data, "kmz", "t.kmz")
    assert format_of("mission.kmz", data) == "wpml"


def test_kmz_member_bigger_than_the_bound_is_refused_before_inflating(monkeypatch):
    from skyrisk.flightplan import formats

    data = zipped({"doc.kml": kml_doc(line_placemark("1,2,10 1.01,2,10")) + b" " * 5000})
    monkeypatch.setattr(formats, "MAX_PLAN_BYTES", 4096)
    with pytest.raises(PlanFileError, match=r"doc.kml is 5,\d+ bytes uncompressed, more than the 4,096 read"):
        read_plan_bytes(data, "kmz", "t.kmz", SPEED)


def test_kmz_that_is_no_zip_is_refused():
    with pytest.raises(PlanFileError, match="not a readable zip archive"):
        read_plan_bytes(b"PK\x03\x04garbage", "kmz", "t.kmz", SPEED)


# --- WPML: fixtures after DJI's documentation ------------------------------------------------------------------
WPML_NS = "http://www.dji.com/wpmz/1.0.2"


def waylines(placemarks: str, mode: str = "relativeToStartPoint", auto_speed: str | None = "10",
             ns: str = WPML_NS, extra_folder: str = "", config: str = "") -> bytes:
    auto = f"<wpml:autoFlightSpeed>{auto_speed}</wpml:autoFlightSpeed>" if auto_speed else ""
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<kml xmlns="{KML_NS}" xmlns:wpml="{ns}"><Document>'
            "<wpml:missionConfig><wpml:flyToWaylineMode>safely</wpml:flyToWaylineMode><wpml:finishAction>goHome"
            "</wpml:finishAction><wpml:exitOnRCLost>goContinue</wpml:exitOnRCLost><wpml:executeRCLostAction>hover"
            "</wpml:executeRCLostAction><wpml:takeOffSecurityHeight>20</wpml:takeOffSecurityHeight>"
            f"<wpml:globalTransitionalSpeed>10</wpml:globalTransitionalSpeed>{config}<wpml:droneInfo>"
            "<wpml:droneEnumValue>67</wpml:droneEnumValue><wpml:droneSubEnumValue>0</wpml:droneSubEnumValue>"
            "</wpml:droneInfo></wpml:missionConfig>"
            f"<Folder><wpml:templateId>0</wpml:templateId><wpml:executeHeightMode>{mode}</wpml:executeHeightMode>"
            f"<wpml:waylineId>0</wpml:waylineId>{auto}{placemarks}</Folder>{extra_folder}</Document></kml>").encode()


def waypoint(index, lon, lat, height, speed=None) -> str:
    idx = "" if index is None else f"<wpml:index>{index}</wpml:index>"
    h = "" if height is None else f"<wpml:executeHeight>{height}</wpml:executeHeight>"
    v = "" if speed is None else f"<wpml:waypointSpeed>{speed}</wpml:waypointSpeed>"
    return (f"<Placemark><Point><coordinates>{lon},{lat}</coordinates></Point>{idx}{h}{v}<wpml:waypointHeadingParam>"
            "<wpml:waypointHeadingMode>followWayline</wpml:waypointHeadingMode></wpml:waypointHeadingParam>"
            "<wpml:waypointTurnParam><wpml:waypointTurnMode>toPointAndStopWithDiscontinuityCurvature"
            "</wpml:waypointTurnMode><wpml:waypointTurnDampingDist>0</wpml:waypointTurnDampingDist>"
            "</wpml:waypointTurnParam><wpml:useStraightLine>1</wpml:useStraightLine></Placemark>")


THREE = (waypoint(0, 24.905, 60.1, 30, 5) + waypoint(1, 24.915, 60.1, 45.5, 7.5) + waypoint(2, 24.935, 60.1, 60))


def read_wpml(entries: dict, options: ReadOptions | None = None):
    return read_plan_bytes(zipped(entries), "wpml", "m.kmz", options or ReadOptions())


def test_wpml_relative_to_start_point_under_flat_ground():
    got = read_wpml({"wpmz/waylines.wpml": waylines(THREE)})
    assert [(p.lon, p.lat, p.alt) for p in got.plan.points] == [(24.905, 60.1, 30.0), (24.915, 60.1, 45.5),
                                                               (24.935, 60.1, 60.0)]
    assert got.plan.speeds == (5.0, 7.5)
    assert (got.height_reference, got.height_conversion) == ("home", "flat_ground_at_home")
    assert any("assumed flat ground" in w for w in got.warnings)
    assert any("not in the file" in w for w in got.warnings)


def test_wpml_speeds_fall_back_to_auto_flight_speed_then_the_options():
    pm = waypoint(0, 24.905, 60.1, 30) + waypoint(1, 24.915, 60.1, 40, 4) + waypoint(2, 24.925, 60.1, 40)
    assert read_wpml({"wpmz/waylines.wpml": waylines(pm, auto_speed="9.5")}).plan.speeds == (9.5, 4.0)
    no_auto = {"wpmz/waylines.wpml": waylines(pm, auto_speed=None)}
    assert read_wpml(no_auto, ReadOptions(speed=3.0)).plan.speeds == (3.0, 4.0)
    with pytest.raises(PlanFileError, match=r"stores no speed; pass speed="):
        read_wpml(no_auto)


def test_wpml_third_coordinate_is_not_a_height_and_speeds_are_checked():
    pm = waypoint(0, 24.905, "60.1,99", 30, 5) + waypoint(1, 24.915, 60.1, 40)
    got = read_wpml({"wpmz/waylines.wpml": waylines(pm)})
    assert [p.alt for p in got.plan.points] == [30.0, 40.0]
    assert any("Placemark(s) [0] give a third coordinate, not read" in w for w in got.warnings)
    with pytest.raises(PlanFileError, match=r"m.kmz!wpmz/waylines.wpml: waypoint 0: its speed \(wpml:waypointSpeed "
                                            r"or autoFlightSpeed\) must be a finite number > 0"):
        read_wpml({"wpmz/waylines.wpml": waylines(waypoint(0, 24.905, 60.1, 30, -3) + waypoint(1, 24.915, 60.1, 40))})


def test_wpml_real_time_follow_surface_is_above_ground():
    got = read_wpml({"wpmz/waylines.wpml": waylines(THREE, "realTimeFollowSurface")})
    assert [p.alt for p in got.plan.points] == [30.0, 45.5, 60.0]
    assert (got.height_reference, got.height_conversion) == ("above_ground", "none")


def test_wpml_wgs84_ellipsoid_heights_are_refused_unless_altitude():
    # DJI's documented sample wayline is in WGS84 mode (executeHeight 116.57)
    entries = {"wpmz/waylines.wpml": waylines(THREE, "WGS84")}
    with pytest.raises(PlanFileError, match=r"WGS84: heights above the WGS 84 ellipsoid.*geoid.*altitude="):
        read_wpml(entries)
    got = read_wpml(entries, ReadOptions(altitude=50.0))
    assert [p.alt for p in got.plan.points] == [50.0] * 3
    assert any("WGS84 heights were replaced by altitude= 50 m" in w for w in got.warnings)


def test_wpml_unknown_height_mode_and_missing_height_are_refused():
    with pytest.raises(PlanFileError, match=r"executeHeightMode is 'EGM2008'; WPML defines relativeToStartPoint"):
        read_wpml({"wpmz/waylines.wpml": waylines(THREE, "EGM2008")})
    pm = waypoint(0, 24.905, 60.1, 30) + waypoint(1, 24.915, 60.1, None)
    with pytest.raises(PlanFileError, match=r"waypoint 1: has no wpml:executeHeight"):
        read_wpml({"wpmz/waylines.wpml": waylines(pm)})


def test_wpml_terrain_converts_heights_relative_to_the_take_off(tmp_path):
    dem_path = dem(tmp_path)
    ref = "<wpml:takeOffRefPoint>60.1,24.875,35.2</wpml:takeOffRefPoint>"
    got = read_wpml({"wpmz/waylines.wpml": waylines(THREE, config=ref)}, ReadOptions(terrain=dem_path))
    want = [h + ground(24.875) - ground(lon) for lon, h in ((24.905, 30), (24.915, 45.5), (24.935, 60))]
    assert [p.alt for p in got.plan.points] == pytest.approx(want)
    assert got.home == (24.875, 60.1, None) and got.height_conversion == "terrain"
    with pytest.raises(PlanFileError, match=r"no wpml:takeOffRefPoint.*home_elevation="):
        read_wpml({"wpmz/waylines.wpml": waylines(THREE)}, ReadOptions(terrain=dem_path))
    by_elevation = read_wpml({"wpmz/waylines.wpml": waylines(THREE)},
                             ReadOptions(terrain=dem_path, home_elevation=ground(24.875)))
    assert [p.alt for p in by_elevation.plan.points] == pytest.approx(want)


def test_wpml_waypoints_are_ordered_by_index():
    shuffled = waypoint(2, 24.935, 60.1, 60) + waypoint(0, 24.905, 60.1, 30, 5) + waypoint(1, 24.915, 60.1, 45.5, 7.5)
    got = read_wpml({"wpmz/waylines.wpml": waylines(shuffled)})
    assert [p.lon for p in got.plan.points] == [24.905, 24.915, 24.935] and got.plan.speeds == (5.0, 7.5)
    with pytest.raises(PlanFileError, match="share wpml:index 1"):
        read_wpml({"wpmz/waylines.wpml": waylines(waypoint(1, 24.9, 60.1, 3) + waypoint(1, 24.91, 60.1, 3))})
    with pytest.raises(PlanFileError, match="Placemark 1 has no wpml:index but others do"):
        read_wpml({"wpmz/waylines.wpml": waylines(waypoint(0, 24.9, 60.1, 3) + waypoint(None, 24.91, 60.1, 3))})


def test_wpml_several_waylines_are_refused_and_listed():
    second = ("<Folder><wpml:templateId>0</wpml:templateId><wpml:waylineId>1</wpml:waylineId>"
              + waypoint(0, 24.9, 60.1, 30) + waypoint(1, 24.91, 60.1, 30) + "</Folder>")
    with pytest.raises(PlanFileError, match=r"2 waylines \(Folder 0 \(waylineId 0, 3 waypoints\); Folder 1 "
                                            r"\(waylineId 1, 2 waypoints\)\)"):
        read_wpml({"wpmz/waylines.wpml": waylines(THREE, extra_folder=second)})


@pytest.mark.parametrize("ns, ok", [("http://www.dji.com/wpmz/1.0.0", True), ("http://www.dji.com/wpmz/1.0.6", True),
                                    ("http://www.dji.com/wpmz/2.0.0", False),
                                    ("http://www.autel.com/wpmz/1.0.0", False)])
def test_wpml_namespaces(ns, ok):
    entries = {"wpmz/waylines.wpml": waylines(THREE, ns=ns)}
    if ok:
        assert len(read_wpml(entries).plan.points) == 3
    else:
        with pytest.raises(PlanFileError, match=r"no element in a DJI WPML 1.0.x namespace"):
            read_wpml(entries)


def template(placemarks: str, kind: str = "waypoint", height_mode: str = "relativeToStartPoint") -> bytes:
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<kml xmlns="{KML_NS}" xmlns:wpml="{WPML_NS}"><Document>'
            "<wpml:author>fly</wpml:author><wpml:createTime>1637600807044</wpml:createTime>"
            "<wpml:missionConfig><wpml:flyToWaylineMode>safely</wpml:flyToWaylineMode><wpml:finishAction>goHome"
            "</wpml:finishAction><wpml:takeOffRefPoint>60.1,24.875,100</wpml:takeOffRefPoint></wpml:missionConfig>"
            f"<Folder><wpml:templateType>{kind}</wpml:templateType><wpml:templateId>0</wpml:templateId>"
            "<wpml:waylineCoordinateSysParam><wpml:coordinateMode>WGS84</wpml:coordinateMode>"
            f"<wpml:heightMode>{height_mode}</wpml:heightMode></wpml:waylineCoordinateSysParam>"
            "<wpml:autoFlightSpeed>6</wpml:autoFlightSpeed><wpml:globalHeight>100</wpml:globalHeight>"
            f"{placemarks}</Folder></Document></kml>").encode()


def template_point(index, lon, lat, height, speed=None, global_height=False) -> str:
    use_speed = "1" if speed is None else "0"
    v = "" if speed is None else f"<wpml:waypointSpeed>{speed}</wpml:waypointSpeed>"
    return (f"<Placemark><Point><coordinates>{lon},{lat}</coordinates></Point><wpml:index>{index}</wpml:index>"
            f"<wpml:ellipsoidHeight>{height}</wpml:ellipsoidHeight><wpml:height>{height}</wpml:height>"
            f"<wpml:useGlobalHeight>{int(global_height)}</wpml:useGlobalHeight>"
            f"<wpml:useGlobalSpeed>{use_speed}</wpml:useGlobalSpeed>{v}</Placemark>")


def test_wpml_falls_back_to_the_template():
    pm = template_point(0, 24.905, 60.1, 30, 4) + template_point(1, 24.915, 60.1, 0, global_height=True) + \
        template_point(2, 24.925, 60.1, 50)
    got = read_wpml({"wpmz/template.kml": template(pm)})
    assert [p.alt for p in got.plan.points] == [30.0, 100.0, 50.0] and got.plan.speeds == (4.0, 6.0)
    assert got.warnings[0] == "m.kmz: holds no wpmz/waylines.wpml; read the planner's wpmz/template.kml instead"
    assert got.home == (24.875, 60.1, None)
    amsl = read_wpml({"wpmz/template.kml": template(pm, height_mode="EGM96")}, ReadOptions(home_elevation=20.0))
    assert [p.alt for p in amsl.plan.points] == [10.0, 80.0, 30.0] and amsl.height_reference == "amsl"
    agl = read_wpml({"wpmz/template.kml": template(pm, height_mode="aboveGroundLevel")})
    assert [p.alt for p in agl.plan.points] == [30.0, 100.0, 50.0] and agl.height_reference == "above_ground"


def test_wpml_mapping_templates_are_refused_by_name():
    with pytest.raises(PlanFileError, match=r"templateType is 'mapping2d'; only 'waypoint'"):
        read_wpml({"wpmz/template.kml": template(template_point(0, 24.9, 60.1, 30), kind="mapping2d")})


def test_wpml_archive_without_wpmz_files_is_refused():
    with pytest.raises(PlanFileError, match=r"holds neither wpmz/waylines.wpml nor wpmz/template.kml"):
        read_wpml({"doc.kml": b"<kml/>"})


# --- WPML: writing -----------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plans(timed=False, named=False))
def test_wpml_round_trip(plan):
    got = read_plan_bytes(plan_bytes(plan, "wpml"), "wpml", "m.kmz")
    assert got.plan == plan  # exact: repr floats, flat ground at the take-off
    assert got.height_reference == "home" and got.height_conversion == "flat_ground_at_home"


def test_wpml_writer_holds_both_files_with_heights_and_speeds_in_each():
    import xml.etree.ElementTree as ET

    data = plan_bytes(FlightPlan.from_points(ROUTE.points, ROUTE.speeds), "wpml", WriteOptions(vehicle_type="67.1"))
    z = zipfile.ZipFile(io.BytesIO(data))
    assert z.namelist() == ["wpmz/template.kml", "wpmz/waylines.wpml"]
    ns = {"k": KML_NS, "w": WPML_NS}
    way = ET.fromstring(z.read("wpmz/waylines.wpml"))
    assert way.findtext(".//k:Folder/w:executeHeightMode", namespaces=ns) == "relativeToStartPoint"
    assert [float(e.text) for e in way.findall(".//k:Placemark/w:executeHeight", ns)] == [p.alt for p in ROUTE.points]
    assert [float(e.text) for e in way.findall(".//k:Placemark/w:waypointSpeed", ns)] == [5.0, 7.25, 6.0, 6.0]
    assert way.findtext(".//w:missionConfig/w:finishAction", namespaces=ns) == "noAction"
    assert way.findtext(".//w:droneInfo/w:droneSubEnumValue", namespaces=ns) == "1"
    tpl = ET.fromstring(z.read("wpmz/template.kml"))
    assert tpl.findtext(".//w:waylineCoordinateSysParam/w:heightMode", namespaces=ns) == "relativeToStartPoint"
    assert [e.text for e in tpl.findall(".//k:Placemark/w:useGlobalHeight", ns)] == ["0"] * 4
    assert [float(e.text) for e in tpl.findall(".//k:Placemark/w:height", ns)] == [p.alt for p in ROUTE.points]
    # the template alone gives the same plan back (Pilot 2 rebuilds the wayline from it)
    alone = read_wpml({"wpmz/template.kml": z.read("wpmz/template.kml")})
    assert alone.plan.points == ROUTE.points and alone.plan.speeds == ROUTE.speeds


def test_wpml_writer_positions_agree_with_gdal(tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    path = write_plan(ROUTE, tmp_path / "mission.kmz", fmt="wpml")
    for member in ("wpmz/waylines.wpml", "wpmz/template.kml"):
        (tmp_path / "x.kml").write_bytes(zipfile.ZipFile(path).read(member))
        frame = pyogrio.read_dataframe(tmp_path / "x.kml")
        assert [(g.x, g.y) for g in frame.geometry] == [(p.lon, p.lat) for p in ROUTE.points]


def test_wpml_writer_converts_through_terrain(tmp_path):
    dem_path = dem(tmp_path)
    plan = FlightPlan.from_points([Waypoint(24.875, 60.1, 0.0), Waypoint(24.905, 60.1, 40.0),
                                   Waypoint(24.935, 60.1, 25.0)], [5.0, 6.0])
    data = plan_bytes(plan, "wpml", WriteOptions(terrain=dem_path))
    flat = read_plan_bytes(data, "wpml", "m.kmz")
    assert [p.alt for p in flat.plan.points] == pytest.approx(
        [0.0, 40.0 + ground(24.905) - ground(24.875), 25.0 + ground(24.935) - ground(24.875)])
    back = read_plan_bytes(data, "wpml", "m.kmz", ReadOptions(terrain=dem_path, home_elevation=ground(24.875)))
    assert_same_plan(back.plan, plan)


def test_wpml_writer_refusals():
    timed = FlightPlan.from_points([Waypoint(24.9, 60.1, 10, 0.0), Waypoint(24.91, 60.1, 10, 100.0)], 5.0)
    with pytest.raises(PlanFileError, match=r"timed.*WPML stores a speed per waypoint, not times"):
        plan_bytes(timed, "wpml")
    with pytest.raises(PlanFileError, match=r"vehicle_type is 'M30'.*droneEnumValue"):
        plan_bytes(ROUTE, "wpml", WriteOptions(vehicle_type="M30"))
