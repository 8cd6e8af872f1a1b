"""U-space geozones (skyrisk.models.airspace.geozones): ED-269 and ED-318 in, the zones a plan meets out.

Fixtures: the real ED-269 sample of InterUSS (``../shared/data/formats/interuss_ed269_sample.json``),
and small files written here for each rule of the module docstring. The independent reader is the
typed models of ``uas-standards`` (``uas_standards.eurocae_ed269`` / ``eurocae_ed318``); exact circle
areas come from ``pyproj.Geod`` (a 200,000-vertex geodesic polygon).
"""

from __future__ import annotations

import copy
import json
import math
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from skyrisk.crs import geod, transformer, utm_epsg_for
from skyrisk.flightplan.plan import FlightPlan, Waypoint
from skyrisk.models.airspace.geozones import (
    CEILING_SENTINEL,
    CIRCLE_VERTICES,
    WEEKDAYS,
    Applicability,
    DailyPeriod,
    GeoZone,
    GeoZones,
    ZonesMet,
    geodesic_circle,
    no_fly_polygons,
    read_geozones,
    segment_geozones,
    zones_met,
)

UTC = timezone.utc
FOOT = 0.3048
SQUARE = [[[7.0, 46.0], [7.01, 46.0], [7.01, 46.01], [7.0, 46.01], [7.0, 46.0]]]


def volume(**over):
    v = {"uomDimensions": "M", "lowerLimit": 0, "lowerVerticalReference": "AGL", "upperLimit": 120,
         "upperVerticalReference": "AGL", "horizontalProjection": {"type": "Polygon", "coordinates": SQUARE}}
    v.update(over)
    return v


def zone(identifier="Z1", **over):
    z = {"identifier": identifier, "country": "CHE", "name": f"zone {identifier}", "type": "COMMON",
         "restriction": "PROHIBITED", "message": "keep out", "applicability": [{"permanent": "YES"}],
         "zoneAuthority": [{"name": "authority"}], "geometry": [volume()]}
    z.update(over)
    return z


def ed269(*zones):
    return {"title": "test", "features": list(zones) or [zone()]}


def refused(obj, *parts, **kw):
    """read_geozones(obj) raises a ValueError naming each of ``parts``; returns the message."""
    with pytest.raises(ValueError) as info:
        read_geozones(obj, **kw)
    msg = str(info.value)
    for p in parts:
        assert p in msg, msg
    return msg


def lonlat_area(poly) -> float:
    return abs(geod().geometry_area_perimeter(poly)[0])


def exact_circle_area(lon, lat, r, n=200_000) -> float:
    az = np.linspace(0.0, 360.0, n, endpoint=False)
    lo, la, _ = geod().fwd(np.full(n, lon), np.full(n, lat), az, np.full(n, float(r)))
    return abs(geod().polygon_area_perimeter(lo, la)[0])


# --- the real sample ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sample_path(shared_data):
    path = shared_data / "formats" / "interuss_ed269_sample.json"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    return path


def test_the_real_sample_reads_every_volume_of_every_zone(sample_path):
    zones = read_geozones(sample_path)
    assert len(zones) == 10
    assert zones.counts() == {"PROHIBITED": 7, "REQ_AUTHORISATION": 2, "NO_RESTRICTION": 1}
    assert [z.identifier for z in zones[:4]] == ["Montreux Concert Area"] + ["Flugplatz Reichenbach"] * 3
    assert [z.volume for z in zones[1:4]] == [0, 1, 2]
    montreux = zones[0]
    assert (montreux.floor_m, montreux.floor_reference) == (0.0, "AGL")
    assert (montreux.ceiling_m, montreux.ceiling_reference) == (6259.0, "AMSL")
    assert montreux.circle == (6.913146, 46.430758, 3000.0)
    assert not montreux.permanent and montreux.applicability[0].schedule[0].days == ("SAT", "SUN")
    gantrisch = [z for z in zones if z.identifier == "Gantrisch Nature Park"]
    assert [z.restriction for z in gantrisch] == ["NO_RESTRICTION", "REQ_AUTHORISATION"]
    assert gantrisch[0].ceiling_m == pytest.approx(250 * FOOT)
    # Lausanne's second polygon repeats its first vertex: accepted, the vertex dropped, and said so.
    assert any("Lausanne Airport" in w and "repeated vertex" in w for w in zones.warnings)
    assert all(z.polygon.is_valid for z in zones)


def test_the_real_sample_agrees_with_uas_standards(sample_path):
    """Every field read agrees with the typed ED-269 models of uas-standards (InterUSS)."""
    from uas_standards.eurocae_ed269 import ED269Schema

    typed = ED269Schema.from_dict(json.loads(sample_path.read_text(encoding="utf-8-sig")))
    ours = iter(read_geozones(sample_path))
    for feature in typed.features:
        for v, vol in enumerate(feature.geometry):
            z = next(ours)
            assert (z.identifier, z.restriction, z.name, z.message, z.volume) == (
                feature.identifier, feature.restriction.value, feature.name, feature.message, v)
            unit = FOOT if vol.uomDimensions.value == "FT" else 1.0
            assert z.floor_m == pytest.approx(vol.lowerLimit * unit)
            assert z.ceiling_m == pytest.approx(vol.upperLimit * unit)
            assert (z.floor_reference, z.ceiling_reference) == (vol.lowerVerticalReference.value,
                                                                vol.upperVerticalReference.value)
            hp = vol.horizontalProjection
            if hp.type.value == "Circle":
                assert z.circle == (hp.center[0], hp.center[1], hp.radius * unit)
            else:
                ring = [tuple(p) for p in hp.coordinates[0]]
                deduped = [p for k, p in enumerate(ring) if k == 0 or p != ring[k - 1]]
                assert list(z.polygon.exterior.coords) in (deduped, deduped[::-1])
            periods = [p for p in feature.applicability if p.permanent.value == "NO"]
            assert len(z.applicability) == len(periods)
            for mine, theirs in zip(z.applicability, periods):
                assert mine.start == theirs.startDateTime.datetime
                assert mine.end == theirs.endDateTime.datetime
                for dp, tp in zip(mine.schedule, theirs.get("schedule") or []):
                    assert dp.days == tuple(d.value for d in tp.day)
                    t0 = tp.startTime.time
                    assert dp.start_s == t0.hour * 3600 + t0.minute * 60 + t0.second
                    assert dp.utc_offset_s == t0.utcoffset().total_seconds()
    assert next(ours, None) is None


def test_a_plan_across_the_sample_meets_the_zones_it_crosses(sample_path):
    zones = read_geozones(sample_path)
    # Across Lausanne Airport at 50 m, then to Montreux's concert area (a Saturday evening zone).
    plan = FlightPlan.from_points([Waypoint(6.60, 46.54, 0.0), Waypoint(6.615, 46.545, 50.0),
                                   Waypoint(6.913, 46.43, 50.0), Waypoint(6.92, 46.43, 0.0)], 15.0)
    untimed = segment_geozones(plan, zones)
    assert [g["identifier"] for g in untimed[0].geozones] == ["Lausanne Airport"]
    assert not untimed[0].time_assumed_active and not untimed[0].flat_ground_assumed
    assert "Montreux Concert Area" in [g["identifier"] for g in untimed[1].geozones]
    assert untimed[1].time_assumed_active and untimed[1].flat_ground_assumed  # time-limited, AMSL ceiling
    saturday_evening = segment_geozones(plan, zones, departure=datetime(2022, 7, 2, 17, 30, tzinfo=UTC),
                                        ground_elevation=400.0)
    assert "Montreux Concert Area" in [g["identifier"] for g in saturday_evening[2].geozones]
    assert not saturday_evening[2].time_assumed_active and not saturday_evening[2].flat_ground_assumed
    monday = segment_geozones(plan, zones, departure=datetime(2022, 7, 4, 17, 30, tzinfo=UTC))
    assert "Montreux Concert Area" not in [g["identifier"] for g in monday[2].geozones]
    after = segment_geozones(plan, zones, departure=datetime(2023, 7, 1, 17, 30, tzinfo=UTC))  # past endDateTime
    assert "Montreux Concert Area" not in [g["identifier"] for g in after[2].geozones]


# --- quirks of real files -------------------------------------------------------------------------


def test_a_utf8_byte_order_mark_is_skipped_and_said():
    data = json.dumps(ed269()).encode()
    plain = read_geozones(data)
    bom = read_geozones(b"\xef\xbb\xbf" + data)
    assert [z.identifier for z in bom] == [z.identifier for z in plain] == ["Z1"]
    assert any("byte-order mark" in w for w in bom.warnings)
    assert not any("byte-order mark" in w for w in plain.warnings)


def test_utf16_and_non_json_are_refused_naming_the_source(tmp_path):
    path = tmp_path / "zones.json"
    path.write_text(json.dumps(ed269()), encoding="utf-16")
    refused(path, "zones.json", "UTF-16")
    path.write_bytes(b'{"features": [NaN]}')
    refused(path, "zones.json", "NaN")
    path.write_bytes(b'{"features": [')
    refused(path, "zones.json", "not JSON")
    refused(tmp_path / "missing.json", "missing.json", "not a file")


def test_a_file_bigger_than_max_bytes_is_refused_unread(tmp_path):
    path = tmp_path / "big.json"
    path.write_text(json.dumps(ed269()))
    refused(path, "big.json", "max_bytes", max_bytes=10)
    assert len(read_geozones(path, max_bytes=10_000)) == 1


def test_limits_given_as_strings_are_read_as_numbers_and_said():
    zones = read_geozones(ed269(zone(geometry=[volume(lowerLimit="30", upperLimit=" 120.5 ")])))
    assert (zones[0].floor_m, zones[0].ceiling_m) == (30.0, 120.5)
    assert sum("string" in w for w in zones.warnings) == 2
    refused(ed269(zone("Bad-7", geometry=[volume(upperLimit="12O")])), "Bad-7", "upperLimit", "'12O'")
    refused(ed269(zone("Bad-8", geometry=[volume(upperLimit=True)])), "Bad-8", "upperLimit")
    refused(ed269(zone("Bad-9", geometry=[volume(upperLimit=None)])), "Bad-9", "upperLimit is missing")


def test_the_ceiling_sentinel_reads_as_unlimited():
    f = ed269(zone(geometry=[volume(upperLimit=99999, upperVerticalReference="AMSL")]))
    zones = read_geozones(f)
    assert zones[0].ceiling_m == math.inf
    assert any("sentinel" in w for w in zones.warnings)
    assert read_geozones(f, ceiling_sentinel=None)[0].ceiling_m == 99999.0
    assert read_geozones(ed269(zone(geometry=[volume(upperLimit=99998)])))[0].ceiling_m == 99998.0
    refused(ed269(zone("Floor-1", geometry=[volume(lowerLimit=CEILING_SENTINEL, upperLimit=CEILING_SENTINEL + 1)])),
            "Floor-1", "lowerLimit", "sentinel")
    # An unlimited ceiling is met at any height.
    met = zones_met(zones, Point(7.005, 46.005), 5000.0, 5000.0)
    assert [g["identifier"] for g in met.geozones] == ["Z1"]


def test_degenerate_polygons_keep_what_is_unambiguous():
    repeated = [[[7.0, 46.0], [7.0, 46.0], [7.01, 46.0], [7.01, 46.01], [7.01, 46.01], [7.0, 46.0]]]
    zones = read_geozones(ed269(zone(geometry=[volume(horizontalProjection={"type": "Polygon",
                                                                           "coordinates": repeated})])))
    assert len(zones[0].polygon.exterior.coords) == 4  # a triangle, closed
    assert any("2 repeated vertex" in w for w in zones.warnings)
    unclosed = [SQUARE[0][:-1]]
    zones = read_geozones(ed269(zone(geometry=[volume(horizontalProjection={"type": "Polygon",
                                                                           "coordinates": unclosed})])))
    assert zones[0].polygon.equals(shapely.Polygon(SQUARE[0]))
    assert any("closed" in w for w in zones.warnings)
    line = [[[7.0, 46.0], [7.01, 46.0], [7.01, 46.0], [7.0, 46.0]]]
    refused(ed269(zone("Deg-1", geometry=[volume(horizontalProjection={"type": "Polygon", "coordinates": line})])),
            "Deg-1", "2 distinct vertices")
    bowtie = [[[7.0, 46.0], [7.01, 46.01], [7.01, 46.0], [7.0, 46.01], [7.0, 46.0]]]
    refused(ed269(zone("Deg-2", geometry=[volume(horizontalProjection={"type": "Polygon", "coordinates": bowtie})])),
            "Deg-2", "not a valid polygon", "Self-intersection")
    flat = [[[7.0, 46.0], [7.01, 46.0], [7.02, 46.0], [7.0, 46.0]]]
    refused(ed269(zone("Deg-3", geometry=[volume(horizontalProjection={"type": "Polygon", "coordinates": flat})])),
            "Deg-3", "geometry[0].horizontalProjection.coordinates")
    wide = [[[-170.0, 10.0], [170.0, 10.0], [170.0, 11.0], [-170.0, 11.0], [-170.0, 10.0]]]
    refused(ed269(zone("Deg-4", geometry=[volume(horizontalProjection={"type": "Polygon", "coordinates": wide})])),
            "Deg-4", "antimeridian")


def test_circle_centres_are_lon_lat_and_lat_lon_is_refused_unless_asked():
    circle = {"type": "Circle", "center": [7.5, 46.5], "radius": 500}
    zones = read_geozones(ed269(zone(geometry=[volume(horizontalProjection=circle)])))
    assert zones[0].circle == (7.5, 46.5, 500.0)
    assert zones[0].polygon.contains(Point(7.5, 46.5))
    # Northern Norway written [lat, lon]: the second value cannot be a latitude.
    swapped = {"type": "Circle", "center": [69.6, 118.9], "radius": 500}
    refused(ed269(zone("Swap-1", geometry=[volume(horizontalProjection=swapped)])), "Swap-1", "center",
            "position_order='latlon'")
    assert read_geozones(ed269(zone(geometry=[volume(horizontalProjection=swapped)])),
                         position_order="latlon")[0].circle == (118.9, 69.6, 500.0)
    refused(ed269(zone("Circ-2", geometry=[volume(horizontalProjection={**circle, "radius": 0})])), "Circ-2", "radius")
    refused(ed269(zone("Circ-3", geometry=[volume(horizontalProjection={**circle, "radius": 6e5})])),
            "Circ-3", "radius")
    refused(ed269(zone("Circ-4", geometry=[volume(horizontalProjection={**circle, "center": [7.5]})])),
            "Circ-4", "center")
    refused(ed269(zone("Circ-5", geometry=[volume(horizontalProjection={**circle, "type": "Ellipse"})])),
            "Circ-5", "'Ellipse'")


def test_feet_convert_to_metres_for_limits_and_ed269_radii():
    circle = {"type": "Circle", "center": [7.5, 46.5], "radius": 1000}
    z = read_geozones(ed269(zone(geometry=[volume(uomDimensions="FT", lowerLimit=100, upperLimit=400,
                                                  horizontalProjection=circle)])))[0]
    assert (z.floor_m, z.ceiling_m) == (pytest.approx(30.48), pytest.approx(121.92))
    assert z.circle[2] == pytest.approx(304.8)
    assert lonlat_area(z.polygon) == pytest.approx(math.pi * 304.8 ** 2, rel=1e-3)
    refused(ed269(zone("Uom-1", geometry=[volume(uomDimensions="NM")])), "Uom-1", "uomDimensions", "'FT'")
    missing = volume()
    del missing["uomDimensions"]
    refused(ed269(zone("Uom-2", geometry=[missing])), "Uom-2", "uomDimensions is missing")


def test_vertical_references_wgs84_needs_the_geoid_and_others_are_refused():
    f = ed269(zone("Ell-1", geometry=[volume(lowerVerticalReference="AMSL", lowerLimit=500,
                                             upperVerticalReference="WGS84", upperLimit=700)]))
    refused(f, "Ell-1", "upperVerticalReference", "geoid_undulation_m")
    z = read_geozones(f, geoid_undulation_m=48.0)[0]
    assert (z.ceiling_m, z.ceiling_reference) == (652.0, "AMSL")
    refused(ed269(zone("Ref-1", geometry=[volume(lowerVerticalReference="STD")])), "Ref-1", "lowerVerticalReference")
    refused(ed269(zone("Ord-1", geometry=[volume(lowerLimit=120, upperLimit=120)])), "Ord-1", "must be below")


def test_every_refusal_names_the_file_zone_and_field(tmp_path):
    path = tmp_path / "authority.json"
    bad = zone("CHE-17", restriction="FORBIDDEN")
    path.write_text(json.dumps(ed269(zone(), bad)))
    msg = refused(path, "authority.json", "CHE-17", "features[1]", "restriction", "FORBIDDEN")
    assert msg.count("\n") == 0
    refused(ed269(zone("Low-1", restriction="prohibited")), "Low-1", "restriction")
    refused(ed269({"name": "no id", "geometry": [volume()]}), "features[0]", "identifier")
    refused(ed269(zone("Geo-1", geometry=[])), "Geo-1", "geometry")
    refused({"type": "Topology"}, "neither ED-269")


def test_a_numeric_identifier_is_read_as_its_text():
    assert read_geozones(ed269(zone(4711)))[0].identifier == "4711"
    refused(ed269(zone("")), "features[0]", "identifier")


def test_a_permanent_zone_may_keep_a_weekly_schedule():
    z = read_geozones(ed269(zone(applicability=[{"permanent": "YES", "schedule": [
        {"day": ["SUN"], "startTime": "10:00Z", "endTime": "12:00Z"}]}])))[0]
    assert not z.permanent and z.applicability[0].start is None and z.applicability[0].end is None
    assert z.active_during(at(2031, 6, 1, 11)) and not z.active_during(at(2031, 6, 2, 11))  # a Sunday, a Monday


def test_req_authorization_spelling_reads_as_the_ed269_name():
    zones = read_geozones(ed269(zone(restriction="REQ_AUTHORIZATION")))
    assert zones[0].restriction == "REQ_AUTHORISATION"
    assert any("REQ_AUTHORIZATION" in w for w in zones.warnings)


# --- time ---------------------------------------------------------------------------------------


def scheduled(periods, start="2024-01-01T00:00:00Z", end="2024-12-31T23:59:59Z"):
    app = {"permanent": "NO", "schedule": periods}
    if start:
        app["startDateTime"] = start
    if end:
        app["endDateTime"] = end
    return read_geozones(ed269(zone(applicability=[app])))[0]


def at(*args):
    return datetime(*args, tzinfo=UTC)


def test_a_weekly_schedule_is_on_only_on_its_days_and_hours():
    z = scheduled([{"day": ["MON", "WED"], "startTime": "08:00:00.00Z", "endTime": "17:00:00.00Z"}])
    assert z.active_during(at(2024, 6, 3, 8))  # Monday 08:00, the closed start
    assert z.active_during(at(2024, 6, 5, 17))  # Wednesday 17:00, the closed end
    assert not z.active_during(at(2024, 6, 5, 17, 0, 1))
    assert not z.active_during(at(2024, 6, 4, 12))  # Tuesday
    assert z.active_during(at(2024, 6, 4, 12), at(2024, 6, 5, 8))  # a window reaching Wednesday 08:00
    assert not z.active_during(at(2025, 6, 2, 12))  # a Monday after endDateTime
    assert not z.active_during(at(2023, 12, 25, 12))  # a Monday before startDateTime


def test_a_period_across_midnight_and_utc_offsets():
    z = scheduled([{"day": ["FRI"], "startTime": "22:00+02:00", "endTime": "02:00+02:00"}])
    # Friday 22:00 at +02:00 is Friday 20:00 UTC; it runs to Saturday 00:00 UTC.
    assert z.active_during(at(2024, 6, 7, 20))
    assert z.active_during(at(2024, 6, 7, 23, 59))
    assert z.active_during(at(2024, 6, 8, 0))
    assert not z.active_during(at(2024, 6, 8, 0, 1))
    assert not z.active_during(at(2024, 6, 7, 19, 59))
    all_day = scheduled([{"day": ["ANY"], "startTime": "00:00Z", "endTime": "24:00Z"}])
    assert all(all_day.active_during(at(2024, 6, d, 13)) for d in range(1, 8))


def test_bad_times_are_refused_naming_the_zone():
    def bad(app, *parts):
        refused(ed269(zone("T-1", applicability=[app])), "T-1", *parts)

    bad({"permanent": "NO", "startDateTime": "2024-01-01T00:00:00"}, "startDateTime", "UTC offset")
    bad({"permanent": "NO", "startDateTime": "next monday"}, "startDateTime", "ISO-8601")
    bad({"permanent": "NO", "startDateTime": "2024-02-01T00:00Z", "endDateTime": "2024-01-01T00:00Z"},
        "endDateTime", "before")
    bad({"permanent": "YES", "startDateTime": "2024-01-01T00:00Z"}, "permanent is 'YES'")
    bad({"permanent": "NO"}, "permanent is 'NO'")
    bad({"permanent": "MAYBE"}, "permanent")
    bad({"permanent": "NO", "schedule": [{"day": ["MON"], "startTime": "08:00Z", "endTime": "08:00Z"}]},
        "same instant")
    bad({"permanent": "NO", "schedule": [{"day": ["MON"], "startTime": "08:00", "endTime": "09:00Z"}]},
        "startTime", "UTC offset")
    bad({"permanent": "NO", "schedule": [{"day": ["MON"], "startEvent": "SR", "endTime": "09:00Z"}]},
        "startEvent", "sunrise")
    bad({"permanent": "NO", "schedule": [{"day": ["MONDAY"], "startTime": "08:00Z", "endTime": "09:00Z"}]},
        "day")
    bad({"permanent": "NO", "schedule": [{"day": ["MON"], "startTime": "24:00Z", "endTime": "09:00Z"}]},
        "startTime")
    refused(ed269(zone("T-2", applicability=None)), "T-2", "applicability is missing")


def test_times_given_to_the_library_must_be_aware():
    z = scheduled([{"day": ["MON"], "startTime": "08:00Z", "endTime": "09:00Z"}])
    with pytest.raises(ValueError, match="timezone-aware"):
        z.active_during(datetime(2024, 6, 3, 8, 30))
    with pytest.raises(ValueError, match="time"):
        zones_met([z], Point(7.005, 46.005), 10, 10, datetime(2024, 6, 3, 8, 30))
    plan = FlightPlan.from_points([Waypoint(7.005, 46.005, 10), Waypoint(7.006, 46.005, 10)], 5.0)
    with pytest.raises(ValueError, match="departure"):
        segment_geozones(plan, [z], departure=datetime(2024, 6, 3, 8, 30))


def brute_force_on(period: DailyPeriod, t0: datetime, t1: datetime) -> bool:
    """Oracle: sample [t0, t1] every 30 s (the test's times are on whole minutes) and the ends."""
    tz = timezone(timedelta(seconds=period.utc_offset_s))
    n = int((t1 - t0).total_seconds() // 30)
    for k in range(n + 2):
        t = min(t0 + timedelta(seconds=30 * k), t1)
        for back in (0, 1):  # the occurrence that started on this local day or the day before
            local = t.astimezone(tz)
            day = (local - timedelta(days=back)).date()
            if WEEKDAYS[day.weekday()] not in period.days:
                continue
            midnight = datetime(day.year, day.month, day.day, tzinfo=tz)
            s = (t - midnight).total_seconds()
            if period.start_s <= s <= period.end_s:
                return True
    return False


@settings(max_examples=150, deadline=None)
@given(days=st.sets(st.sampled_from(WEEKDAYS), min_size=1), start=st.integers(0, 24 * 60 - 1),
       length=st.integers(1, 24 * 60), offset=st.integers(-12, 14), t0=st.integers(0, 14 * 24 * 60),
       span=st.integers(0, 3 * 24 * 60))
def test_daily_periods_agree_with_a_brute_force_oracle(days, start, length, offset, t0, span):
    period = DailyPeriod(tuple(d for d in WEEKDAYS if d in days), start * 60.0, (start + length) * 60.0,
                         offset * 3600.0)
    a = at(2024, 1, 1) + timedelta(minutes=t0)
    b = a + timedelta(minutes=span)
    assert period.overlaps(a, b) == brute_force_on(period, a, b)


def test_a_window_longer_than_a_week_is_decided_exactly():
    period = DailyPeriod(("SUN",), 3600.0, 7200.0)
    a = at(2024, 6, 3)  # a Monday
    assert not period.overlaps(a, a + timedelta(days=6))
    assert period.overlaps(a, a + timedelta(days=6, hours=1))
    assert period.overlaps(a, a + timedelta(days=400))
    bounded = Applicability(at(2024, 6, 3), at(2024, 6, 8), (period,))  # Monday to Saturday: no Sunday
    assert not bounded.overlaps(a - timedelta(days=30), a + timedelta(days=30))


# --- vertical bands -----------------------------------------------------------------------------


def band_zone(floor, ceiling, floor_ref="AGL", ceiling_ref="AGL", identifier="B"):
    return GeoZone(identifier, "PROHIBITED", box(7.0, 46.0, 7.01, 46.01), floor, ceiling, floor_ref, ceiling_ref)


@pytest.mark.parametrize("low, high, met", [
    (10, 20, False), (10, 30, True), (30, 30, True), (40, 60, True), (120, 130, True), (121, 130, False),
    (0, 500, True)])
def test_the_segment_band_meets_the_zone_band_closed(low, high, met):
    z = band_zone(30.0, 120.0)
    got = zones_met([z], Point(7.005, 46.005), low, high)
    assert bool(got.geozones) is met
    assert not got.flat_ground_assumed


def test_amsl_limits_convert_through_the_ground_elevation():
    z = band_zone(500.0, 700.0, "AMSL", "AMSL")
    seg = LineString([(6.99, 46.005), (7.02, 46.005)])
    # Ground at 450 m AMSL: the zone spans 50–250 m above ground.
    assert zones_met([z], seg, 60, 60, ground_elevation=450.0).geozones
    assert not zones_met([z], seg, 40, 40, ground_elevation=450.0).geozones
    assert not zones_met([z], seg, 260, 260, ground_elevation=450.0).geozones
    # Without it, flat ground at 0 m AMSL: 500–700 m above ground, and the result says so.
    flat = zones_met([z], seg, 60, 60)
    assert not flat.geozones and flat.flat_ground_assumed
    assert zones_met([z], seg, 600, 600).flat_ground_assumed
    # Mixed references (Montreux: AGL floor, AMSL ceiling).
    mixed = band_zone(0.0, 600.0, "AGL", "AMSL")
    assert zones_met([mixed], seg, 100, 100, ground_elevation=450.0).geozones
    assert not zones_met([mixed], seg, 200, 200, ground_elevation=450.0).geozones
    # An AGL zone needs no terrain: no flag.
    assert not zones_met([band_zone(0, 120)], seg, 60, 60).flat_ground_assumed


def test_the_flags_say_only_what_was_assumed():
    timed = GeoZone("T", "PROHIBITED", box(7.0, 46.0, 7.01, 46.01), 0.0, 120.0,
                    applicability=(Applicability(at(2024, 6, 1), at(2024, 6, 2)),))
    far = GeoZone("F", "PROHIBITED", box(8.0, 47.0, 8.01, 47.01), 0.0, 120.0, "AMSL", "AMSL",
                  applicability=timed.applicability)
    seg = Point(7.005, 46.005)
    unknown = zones_met([timed, far], seg, 50, 50)
    assert unknown.to_dict() == {"geozones": [{"identifier": "T", "restriction": "PROHIBITED", "name": None}],
                                 "time_assumed_active": True, "flat_ground_assumed": False}
    assert not zones_met([timed], seg, 50, 50, at(2024, 7, 1)).geozones
    assert zones_met([timed], seg, 50, 50, (at(2024, 5, 31), at(2024, 6, 1))).geozones
    assert not zones_met([timed], seg, 50, 50, at(2024, 6, 1, 12)).time_assumed_active
    assert zones_met([far], seg, 50, 50) == ZonesMet()


def test_bad_bands_and_segments_are_refused_by_keyword():
    z = [band_zone(0, 120)]
    with pytest.raises(ValueError, match="altitude_agl_high"):
        zones_met(z, Point(7.005, 46.005), 50, 40)
    with pytest.raises(ValueError, match="altitude_agl_low"):
        zones_met(z, Point(7.005, 46.005), -5, 40)
    with pytest.raises(ValueError, match="epsg="):
        zones_met(z, Point(380_000.0, 5_095_000.0), 10, 10)
    with pytest.raises(ValueError, match="ground_elevation"):
        zones_met(z, Point(7.005, 46.005), 10, 10, ground_elevation=math.nan)


def test_a_metric_segment_meets_the_same_zones_as_in_lon_lat():
    z = GeoZones([band_zone(0, 120, identifier="A"), GeoZone("C", "CONDITIONAL", geodesic_circle(7.03, 46.005, 400),
                                                             0, 120)])
    epsg = utm_epsg_for(7.0, 46.0)
    tr = transformer("OGC:CRS84", f"EPSG:{epsg}")
    for line in ([(6.99, 46.005), (7.02, 46.005)], [(7.02, 46.005), (7.04, 46.005)], [(7.015, 46.02), (7.02, 46.03)]):
        metric = LineString(np.column_stack(tr.transform(*np.array(line).T)))
        assert zones_met(z, LineString(line), 50, 50).geozones == zones_met(z, metric, 50, 50, epsg=epsg).geozones


# --- circles ------------------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(lon=st.floats(-170.0, 170.0), lat=st.floats(-79.0, 80.0), radius=st.floats(5.0, 100_000.0))
def test_circle_areas_match_the_exact_geodesic_circle(lon, lat, radius):
    poly = geodesic_circle(lon, lat, radius)
    assert len(poly.exterior.coords) == CIRCLE_VERTICES + 1
    exact = exact_circle_area(lon, lat, radius, n=50_000)
    assert lonlat_area(poly) == pytest.approx(exact, rel=1e-3)
    assert lonlat_area(poly) >= exact * (1 - 1e-6)  # circumscribed, not inscribed


def test_a_circle_s_vertices_lie_at_the_circumscribed_geodesic_distance():
    for lon, lat, r in ((6.913146, 46.430758, 3000.0), (0.0, 0.0, 250.0), (25.0, 70.0, 50_000.0)):
        poly = geodesic_circle(lon, lat, r)
        x, y = np.asarray(poly.exterior.coords)[:-1].T
        _, _, d = geod().inv(np.full(x.size, lon), np.full(x.size, lat), x, y)
        np.testing.assert_allclose(d, r / math.cos(math.pi / CIRCLE_VERTICES), rtol=1e-9)
        assert lonlat_area(poly) / exact_circle_area(lon, lat, r) - 1 == pytest.approx(
            math.tan(math.pi / CIRCLE_VERTICES) / (math.pi / CIRCLE_VERTICES) - 1, abs=2e-6)


def test_the_sample_s_circles_are_within_a_thousandth_of_their_area(sample_path):
    for z in read_geozones(sample_path):
        if z.circle is not None:
            assert lonlat_area(z.polygon) == pytest.approx(exact_circle_area(*z.circle), rel=1e-3)


def test_bad_circles_are_refused():
    with pytest.raises(ValueError, match="radius_m"):
        geodesic_circle(7.0, 46.0, -1.0)
    with pytest.raises(ValueError, match="UTM"):
        geodesic_circle(7.0, 85.0, 100.0)
    with pytest.raises(ValueError, match="antimeridian"):
        geodesic_circle(179.9, 10.0, 50_000.0)
    with pytest.raises(ValueError, match="vertices"):
        geodesic_circle(7.0, 46.0, 100.0, vertices=30)


# --- ED-318 -------------------------------------------------------------------------------------


def ed318_file():
    """An ED-318 FeatureCollection: a two-layer wedding cake, a circle, a MultiPolygon; as [2] and [3]."""
    layer = {"upper": 120, "upperReference": "AGL", "lower": 0, "lowerReference": "AGL", "uom": "m"}
    return {
        "type": "FeatureCollection",
        "name": "test",
        "metadata": {"provider": [{"text": "test", "lang": "en-GB"}]},
        "features": [
            {"type": "Feature", "properties": {
                "identifier": "FRA-1", "country": "FRA", "name": [{"text": "LFPG-2", "lang": "en-GB"}],
                "type": "REQ_AUTHORIZATION", "variant": "COMMON",
                "message": [{"text": "ask first", "lang": "en-GB"}, {"text": "demandez", "lang": "fr-FR"}],
                "limitedApplicability": [{"startDateTime": "2024-01-01T00:00:00Z",
                                          "schedule": [{"day": ["ANY"], "startTime": "16:00:00Z",
                                                        "endTime": "17:00:00Z"}]}],
                "zoneAuthority": [{"purpose": "AUTHORIZATION"}]},
             "geometry": {"type": "GeometryCollection", "geometries": [
                 {"type": "Polygon", "coordinates": [[[2.58, 49.02], [2.61, 48.98], [2.73, 48.98], [2.70, 49.04],
                                                      [2.58, 49.02]]],
                  "layer": {**layer, "upper": 150, "lower": 50}},
                 {"type": "Point", "coordinates": [2.65, 49.01], "extent": {"subType": "Circle", "radius": 1500},
                  "layer": {**layer, "upper": 164, "uom": "ft"}}]}},
            {"type": "Feature", "properties": {
                "identifier": "FRA-2", "country": "FRA", "name": "two parks", "type": "PROHIBITED",
                "variant": "COMMON", "zoneAuthority": [{"purpose": "INFORMATION"}]},
             "geometry": {"type": "MultiPolygon", "coordinates": [
                 [[[2.0, 48.0], [2.01, 48.0], [2.01, 48.01], [2.0, 48.0]]],
                 [[[2.1, 48.0], [2.11, 48.0], [2.11, 48.01], [2.1, 48.0]]]],
                 "layer": {**layer, "upperReference": "AMSL", "upper": 99999, "lowerReference": "AMSL", "lower": 100}}},
        ],
    }


def test_ed318_geojson_reads_layers_circles_and_texts():
    zones = read_geozones(json.dumps(ed318_file()).encode())
    assert [(z.identifier, z.volume) for z in zones] == [("FRA-1", 0), ("FRA-1", 1), ("FRA-2", 0)]
    cake, circle, parks = zones
    assert cake.restriction == circle.restriction == "REQ_AUTHORISATION"
    assert (cake.name, cake.message) == ("LFPG-2", "ask first")
    assert (cake.floor_m, cake.ceiling_m) == (50.0, 150.0)
    assert circle.ceiling_m == pytest.approx(164 * FOOT)
    assert circle.circle == (2.65, 49.01, 1500.0)  # ED-318 radii are metres whatever the uom
    assert lonlat_area(circle.polygon) == pytest.approx(math.pi * 1500.0 ** 2, rel=1e-3)
    assert cake.applicability[0].end is None and cake.applicability[0].schedule[0].days == WEEKDAYS
    assert parks.permanent and parks.polygon.geom_type == "MultiPolygon" and parks.ceiling_m == math.inf
    assert any("2 texts" in w for w in zones.warnings)


def test_ed318_agrees_with_uas_standards():
    """Properties, and the layer and extent of a Point zone, against uas_standards.eurocae_ed318.

    uas-standards 4.4 parses only Point geometries into its typed union (a Polygon fails with
    "does not match required Literal Point"), so the properties are parsed with the geometry
    left out, and the circle on its own."""
    from uas_standards.eurocae_ed318 import ED318Schema

    raw = ed318_file()
    ours = read_geozones(raw)
    bare = copy.deepcopy(raw)
    for f in bare["features"]:
        f["geometry"] = None
    # ED-318 writes names as lists of texts; this file's second zone writes a plain string (read too).
    bare["features"][1]["properties"]["name"] = [{"text": "two parks", "lang": "en-GB"}]
    typed = ED318Schema.from_dict(bare)
    for feature in typed.features:
        p = feature.properties
        mine = [z for z in ours if z.identifier == p.identifier]
        assert mine
        expected = p.type.value.replace("AUTHORIZATION", "AUTHORISATION")
        name = p.name if isinstance(p.name, str) else (p.name[0].text if p.name else None)
        message = p.message[0].text if p.get("message") else None
        periods = p.get("limitedApplicability") or []
        for z in mine:
            assert (z.restriction, z.name, z.message) == (expected, name, message)
            assert len(z.applicability) == len(periods)
            for a, t in zip(z.applicability, periods):
                assert a.start == (t.startDateTime.datetime if t.get("startDateTime") else None)
                assert a.end == (t.endDateTime.datetime if t.get("endDateTime") else None)
                assert [d.days for d in a.schedule] == [
                    WEEKDAYS if "ANY" in [x.value for x in d.day] else tuple(x.value for x in d.day)
                    for d in t.schedule]
    point = copy.deepcopy(raw)
    point["features"] = [point["features"][0]]
    point["features"][0]["geometry"] = raw["features"][0]["geometry"]["geometries"][1]
    g = ED318Schema.from_dict(point).features[0].geometry
    z = read_geozones(point)[0]
    assert z.circle == (g.coordinates[0], g.coordinates[1], g.extent.radius)
    unit = FOOT if g.layer.uom.value == "ft" else 1.0
    assert (z.floor_m, z.ceiling_m) == (g.layer.lower * unit, pytest.approx(g.layer.upper * unit))
    assert (z.floor_reference, z.ceiling_reference) == (g.layer.lowerReference.value, g.layer.upperReference.value)


def test_the_layered_geojson_draft_with_ed269_properties_reads_too():
    draft = ed318_file()
    props = draft["features"][0]["properties"]
    props.pop("limitedApplicability")
    props["type"] = "COMMON"
    props["restriction"] = "REQ_AUTHORISATION"
    props["applicability"] = [{"permanent": "YES"}]
    zones = read_geozones(draft)
    assert zones[0].restriction == "REQ_AUTHORISATION" and zones[0].permanent


def test_ed318_refusals_name_the_zone():
    def bad(mutate, *parts):
        f = ed318_file()
        mutate(f["features"][0])
        refused(f, "FRA-1", *parts)

    bad(lambda f: f["geometry"]["geometries"][0].pop("layer"), "layer is missing")
    bad(lambda f: f["geometry"]["geometries"][0]["layer"].pop("uom"), "uom is missing")
    bad(lambda f: f["geometry"]["geometries"][1].pop("extent"), "Circle")
    bad(lambda f: f["geometry"]["geometries"][0].update(type="LineString"), "LineString")
    bad(lambda f: f["properties"].update(type="USPACE", restriction="PROHIBITED"), "disagree")
    bad(lambda f: f["properties"].update(applicability=[{"permanent": "YES"}]), "both")
    bad(lambda f: f["properties"].update(type="COMMON"), "properties.type")


def test_uspace_is_its_own_restriction():
    f = ed318_file()
    f["features"][0]["properties"]["type"] = "USPACE"
    zones = read_geozones(f)
    assert zones.by_restriction("USPACE").counts() == {"USPACE": 2}
    assert no_fly_polygons(zones, 32631) == no_fly_polygons(zones.by_restriction("PROHIBITED"), 32631)


# --- plans, collections, routing -----------------------------------------------------------------


def test_segments_take_their_time_windows_from_the_plan_clock():
    # Active only from 12:00 to 12:10 UTC on 1 June 2024, across the plan's second segment.
    z = GeoZone("W", "PROHIBITED", box(7.009, 46.0, 7.011, 46.01), 0.0, 120.0,
                applicability=(Applicability(at(2024, 6, 1, 12), at(2024, 6, 1, 12, 10)),))
    pts = [Waypoint(7.000, 46.005, 50, 1000.0), Waypoint(7.005, 46.005, 50, 1400.0),
           Waypoint(7.015, 46.005, 50, 1800.0), Waypoint(7.020, 46.005, 50, 2000.0)]
    plan = FlightPlan.from_points(pts, 10.0)
    dep = at(2024, 6, 1, 11, 55)  # take-off; segment 1 is flown 12:01:40 to 12:08:20
    got = [bool(r.geozones) for r in segment_geozones(plan, [z], departure=dep)]
    assert got == [False, True, False]
    late = [bool(r.geozones) for r in segment_geozones(plan, [z], departure=dep + timedelta(minutes=20))]
    assert late == [False, False, False]
    unknown = segment_geozones(plan, [z])
    assert [bool(r.geozones) for r in unknown] == [False, True, False] and unknown[1].time_assumed_active


def test_segment_heights_and_ground_elevation_per_segment():
    z = band_zone(500.0, 700.0, "AMSL", "AMSL")
    plan = FlightPlan.from_points([Waypoint(6.99, 46.005, 10), Waypoint(7.005, 46.005, 100),
                                   Waypoint(7.02, 46.005, 100)], 10.0)
    got = segment_geozones(plan, [z], ground_elevation=[450.0, 300.0])
    assert [bool(r.geozones) for r in got] == [True, False]  # 10–100 m meets 50–250 m; 100 m misses 200–400 m
    assert not any(r.flat_ground_assumed for r in got)
    with pytest.raises(ValueError, match="ground_elevation"):
        segment_geozones(plan, [z], ground_elevation=[450.0])


def test_a_hover_and_a_climb_inside_a_zone_meet_it():
    z = band_zone(0, 120)
    plan = FlightPlan.from_points([Waypoint(7.005, 46.005, 0, 0.0), Waypoint(7.005, 46.005, 50, 10.0),
                                   Waypoint(7.005, 46.005, 50, 70.0)], 5.0)
    assert all(r.geozones for r in segment_geozones(plan, [z]))


def test_duplicate_identifiers_are_listed_once_per_restriction():
    zones = read_geozones(ed269(zone("G", geometry=[volume(), volume(lowerLimit=50)]),
                                zone("G", restriction="NO_RESTRICTION")))
    met = zones_met(zones, Point(7.005, 46.005), 60, 60)
    assert [(g["identifier"], g["restriction"]) for g in met.geozones] == [("G", "PROHIBITED"),
                                                                          ("G", "NO_RESTRICTION")]


def test_far_zones_do_not_stop_a_plan_from_being_assessed():
    far = GeoZone("NZ", "PROHIBITED", box(174.0, -41.0, 174.1, -40.9), 0.0, 120.0)
    near = band_zone(0, 120)
    plan = FlightPlan.from_points([Waypoint(6.99, 46.005, 50), Waypoint(7.02, 46.005, 50)], 10.0)
    assert [g["identifier"] for g in segment_geozones(plan, [far, near])[0].geozones] == ["B"]
    assert GeoZones([far]).in_crs(32632)[0].is_valid  # far, but mapped exactly (PROJ's exact Mercator)
    # 90° from UTM 32's meridian (9° E): on it PROJ gives infinities, near it finite points that
    # are off by 20 m (their way back shows it).
    for ident, where in (("EQ", (98.9, -0.05, 99.1, 0.05)), ("TH", (99.5, 9.5, 100.5, 10.5))):
        singular = GeoZone(ident, "PROHIBITED", box(*where), 0.0, 120.0)
        with pytest.raises(ValueError, match=f"'{ident}'.*GeoZones.intersecting"):
            GeoZones([near, singular]).in_crs(32632)
        assert [g["identifier"] for g in segment_geozones(plan, [singular, near])[0].geozones] == ["B"]


def test_geozones_is_a_tuple_with_filters():
    zones = read_geozones(ed269(zone("A"), zone("B", restriction="CONDITIONAL"), zone("C")))
    assert isinstance(zones, tuple) and len(zones) == 3
    assert isinstance(zones[1:], GeoZones) and zones[1:].warnings == zones.warnings
    assert [z.identifier for z in zones.by_restriction(["PROHIBITED"])] == ["A", "C"]
    assert [z.identifier for z in zones.by_restriction("CONDITIONAL")] == ["B"]
    with pytest.raises(ValueError, match="REQ_AUTHORISATION"):
        zones.by_restriction("REQUIRED")
    polys = zones.in_crs(32632)
    assert len(polys) == 3 and all(p.area == pytest.approx(lonlat_area(z.polygon), rel=2e-3)
                                    for p, z in zip(polys, zones))
    with pytest.raises(ValueError, match="epsg"):
        zones.in_crs(4326)


def test_no_fly_polygons_select_by_restriction_height_time_and_bounds():
    zones = read_geozones(ed269(
        zone("P-low", geometry=[volume(lowerLimit=0, upperLimit=50)]),
        zone("P-high", geometry=[volume(lowerLimit=60, upperLimit=120)]),
        zone("R", restriction="REQ_AUTHORISATION"),
        zone("C", restriction="CONDITIONAL", applicability=[{"permanent": "NO", "startDateTime": "2030-01-01T00:00Z"}]),
        zone("P-far", geometry=[volume(horizontalProjection={"type": "Circle", "center": [8.5, 47.3], "radius": 300})]),
    ))
    epsg = utm_epsg_for(7.0, 46.0)
    assert len(no_fly_polygons(zones, epsg)) == 3
    assert len(no_fly_polygons(zones, epsg, altitude=80)) == 2  # P-high and P-far
    assert len(no_fly_polygons(zones, epsg, avoid=("PROHIBITED", "REQ_AUTHORISATION", "CONDITIONAL"))) == 5
    assert len(no_fly_polygons(zones, epsg, avoid=["CONDITIONAL"], time=at(2024, 6, 1))) == 0
    tr = transformer("OGC:CRS84", f"EPSG:{epsg}")
    x0, y0 = tr.transform(6.99, 45.99)
    x1, y1 = tr.transform(7.02, 46.02)
    assert len(no_fly_polygons(zones, epsg, bounds=(x0, y0, x1, y1))) == 2  # not P-far
    # The polygons are in metres: each contains its zone's transformed interior point.
    for poly, z in zip(no_fly_polygons(zones, epsg), zones.by_restriction("PROHIBITED")):
        c = z.polygon.representative_point()
        assert poly.contains(Point(tr.transform(c.x, c.y)))
    with pytest.raises(ValueError, match="avoid"):
        no_fly_polygons(zones, epsg, avoid="FORBIDDEN")
    with pytest.raises(ValueError, match="bounds"):
        no_fly_polygons(zones, epsg, bounds=(1, 2, 0, 3))


def test_no_fly_polygons_rasterise_onto_a_grid():
    from skyrisk.population import PopulationGrid
    from skyrisk.routing import rasterise_no_fly

    epsg = utm_epsg_for(7.0, 46.0)
    cx, cy = transformer("OGC:CRS84", f"EPSG:{epsg}").transform(7.0, 46.0)
    zones = [GeoZone("Z", "PROHIBITED", geodesic_circle(7.0, 46.0, 500.0), 0.0, 120.0)]
    grid = PopulationGrid(np.ones((40, 40)), cx - 1000.0, cy + 1000.0, 50.0, epsg)
    mask = rasterise_no_fly(grid, no_fly_polygons(zones, epsg))
    # The cells touched by a 500 m disc of 50 m cells: about π·(500 + 35)² / 50² of them.
    assert 300 < mask.sum() < 380
    assert mask[20, 20] and not mask[0, 0]
