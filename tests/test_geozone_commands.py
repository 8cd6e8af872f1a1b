"""--geozones on the command line: pareto routes around a prohibited zone, assess lists the zones
each segment crosses (issue 23). The zone is an ED-269 circle written here over the synthetic
city's straight start–goal line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from skyrisk.cli import main
from skyrisk.crs import transformer
from skyrisk.flightplan import FlightPlan
from skyrisk.scenarios import get_scenario


def run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture(scope="module")
def city():
    return get_scenario("synthetic-city")


def _zone_file(tmp_path, city, restriction="PROHIBITED", radius=250.0, lower=0, upper=120, applicability=None):
    mid = (np.asarray(city.start) + np.asarray(city.goal)) / 2
    lon, lat = transformer(f"EPSG:{city.grid.crs}", "OGC:CRS84").transform(*mid)
    zone = {"identifier": "TEST-1", "country": "SWE", "name": "test zone", "type": "COMMON",
            "restriction": restriction, "restrictionConditions": [], "region": 0, "reason": ["OTHER"],
            "otherReasonInfo": "", "regulationExemption": "NO", "uSpaceClass": "", "message": "keep out",
            "zoneAuthority": [{"name": "test", "service": "", "email": "", "contactName": "", "siteURL": "",
                               "phone": "", "purpose": "AUTHORIZATION", "intervalBefore": ""}],
            "applicability": applicability or [{"permanent": "YES"}],
            "geometry": [{"uomDimensions": "M", "lowerLimit": lower, "lowerVerticalReference": "AGL",
                          "upperLimit": upper, "upperVerticalReference": "AGL",
                          "horizontalProjection": {"type": "Circle", "center": [lon, lat], "radius": radius}}],
            "extendedProperties": {}}
    path = tmp_path / "zones.json"
    path.write_text(json.dumps({"title": "test", "description": "", "features": [zone]}))
    return path, Point(*mid).buffer(radius)


@pytest.mark.slow  # skyrisk pareto around zones on the city: ~5 s
def test_pareto_routes_never_enter_a_prohibited_zone(tmp_path, capsys, city):
    path, circle = _zone_file(tmp_path, city)
    status, out, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--json")
    free = json.loads(out)
    assert any(LineString(r["vertices"]).intersects(circle) for r in free["routes"])  # the zone is in the way
    status, out, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--geozones", path, "--json")
    assert status == 0, err
    routes = json.loads(out)["routes"]
    assert routes and not any(LineString(r["vertices"]).intersects(circle.buffer(-1.0)) for r in routes)
    status, _, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--geozones", path, "--avoid", "NOWHERE")
    assert status == 2 and "--avoid: unknown restriction" in err and "REQ_AUTHORISATION" in err
    status, _, err = run(capsys, "pareto", "--scenario", "synthetic-city", "--avoid", "CONDITIONAL")
    assert status == 2 and "--avoid applies with --geozones" in err


@pytest.mark.slow  # skyrisk pareto around zones on the city, twice: ~5 s
def test_a_conditional_zone_is_avoided_only_when_asked(tmp_path, capsys, city):
    path, circle = _zone_file(tmp_path, city, restriction="CONDITIONAL")
    status, out, _ = run(capsys, "pareto", "--scenario", "synthetic-city", "--geozones", path, "--json")
    assert any(LineString(r["vertices"]).intersects(circle) for r in json.loads(out)["routes"])
    status, out, _ = run(capsys, "pareto", "--scenario", "synthetic-city", "--geozones", path, "--avoid",
                         "CONDITIONAL", "--json")
    assert not any(LineString(r["vertices"]).intersects(circle.buffer(-1.0)) for r in json.loads(out)["routes"])


def _straight_plan(tmp_path, city, altitude):
    plan = FlightPlan.from_vertices(np.array([city.start, city.goal], dtype=float), city.grid.crs, altitude, 10.0)
    return plan.write(tmp_path / f"straight-{altitude:g}.geojson")


def test_assess_lists_the_zones_each_segment_crosses(tmp_path, capsys, city):
    path, _ = _zone_file(tmp_path, city)
    plan = _straight_plan(tmp_path, city, 60.0)
    status, out, err = run(capsys, "assess", "--plan", plan, "--scenario", "synthetic-city", "--geozones", path,
                           "--json")
    assert status == 0, err
    got = json.loads(out)
    assert got["segments"][0]["geozones"] == [{"identifier": "TEST-1", "restriction": "PROHIBITED",
                                               "name": "test zone"}]
    assert got["totals"]["geozones"]["zones"][0]["segments"] == [0]
    assert got["totals"]["geozones"]["time_assumed_active"] is False  # a permanent zone
    # above the zone's ceiling: crosses nothing
    above = _straight_plan(tmp_path, city, 150.0)
    got = json.loads(run(capsys, "assess", "--plan", above, "--scenario", "synthetic-city", "--geozones", path,
                         "--json")[1])
    assert got["segments"][0]["geozones"] == [] and got["totals"]["geozones"]["zones"] == []
    status, out, _ = run(capsys, "assess", "--plan", plan, "--scenario", "synthetic-city", "--geozones", path)
    assert status == 0 and "geozone TEST-1 (PROHIBITED, test zone): segments 0" in out


def test_assess_departure_checks_a_zones_times(tmp_path, capsys, city):
    window = [{"permanent": "NO", "startDateTime": "2027-03-01T08:00:00+00:00",
               "endDateTime": "2027-03-01T10:00:00+00:00"}]
    path, _ = _zone_file(tmp_path, city, applicability=window)
    plan = _straight_plan(tmp_path, city, 60.0)
    base = ["assess", "--plan", plan, "--scenario", "synthetic-city", "--geozones", path, "--json"]
    unknown = json.loads(run(capsys, *base)[1])
    assert unknown["segments"][0]["geozones"] and unknown["totals"]["geozones"]["time_assumed_active"] is True
    inside = json.loads(run(capsys, *base, "--departure", "2027-03-01T09:00+00:00")[1])
    assert inside["segments"][0]["geozones"] and inside["totals"]["geozones"]["time_assumed_active"] is False
    later = json.loads(run(capsys, *base, "--departure", "2027-03-01T12:00+00:00")[1])
    assert later["segments"][0]["geozones"] == []
    status, _, err = run(capsys, *base, "--departure", "2027-03-01T09:00")
    assert status == 2 and "--departure needs its UTC offset" in err
