"""QGroundControl .plan and MAVLink waypoint text (QGC WPL 110): every rule of
skyrisk.flightplan.formats.mission, qgc and wpl, the real files, round trips, and cross-checks against
pymavlink's own loader (WPL) and a plain json reading (QGC)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from skyrisk.flightplan.formats import (
    PlanFileError,
    ReadOptions,
    Terrain,
    WriteOptions,
    plan_bytes,
    read_plan,
    read_plan_bytes,
)
from skyrisk.flightplan.formats import mission as mission_rules
from skyrisk.flightplan.plan import FlightPlan, Waypoint

HOME = (8.545594, 47.397742)  # lon, lat of QGC's simple square


# --- helpers -------------------------------------------------------------------------------------


def simple(command, lat=0.0, lon=0.0, alt=0.0, frame=3, params=(0, 0, 0, 0), **extra):
    return {"autoContinue": True, "command": command, "frame": frame,
            "params": [*params, lat, lon, alt], "type": "SimpleItem", **extra}


def qgc(items, home=(47.397742, 8.545594, 488.0), vehicle_type=2, hover=5.0, cruise=15.0, **extra) -> bytes:
    mission = {"cruiseSpeed": cruise, "firmwareType": 3, "hoverSpeed": hover, "items": items,
               "plannedHomePosition": list(home), "vehicleType": vehicle_type, "version": 2}
    doc = {"fileType": "Plan", "geoFence": {"circles": [], "polygons": [], "version": 2},
           "groundStation": "QGroundControl", "mission": mission,
           "rallyPoints": {"points": [], "version": 2}, "version": 1, **extra}
    return json.dumps(doc).encode()


def wpl(rows, home=(-35.363262, 149.165237, 584.09)) -> bytes:
    """rows: (command, frame, p1, p2, p3, p4, lat, lon, alt)."""
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{home[0]}\t{home[1]}\t{home[2]}\t1"]
    for seq, r in enumerate(rows, start=1):
        c, f, *rest = r
        lines.append("\t".join([str(seq), "0", str(f), str(c), *(repr(float(v)) for v in rest), "1"]))
    return ("\n".join(lines) + "\n").encode()


def read_qgc(data, **options):
    return read_plan_bytes(data, "qgc", "m.plan", ReadOptions(**options))


def read_wpl(data, **options):
    return read_plan_bytes(data, "wpl", "m.waypoints", ReadOptions(**options))


def lonlatalt(plan):
    return [(p.lon, p.lat, p.alt) for p in plan.points]


def close(actual, expected):
    """pytest.approx for a list of (lon, lat, alt) tuples."""
    return np.array(actual, dtype=float).shape == np.array(expected, dtype=float).shape and np.allclose(
        np.array(actual, dtype=float), np.array(expected, dtype=float), rtol=1e-12, atol=1e-9)


def dem(tmp_path, elevation, west=8.5, north=47.5, size=0.2, n=40, name="dem.tif"):
    """A north-up EPSG:4326 GeoTIFF: elevation(lon, lat) sampled at cell centres."""
    import rasterio
    from rasterio.transform import from_origin

    d = size / n
    lon = west + (np.arange(n) + 0.5) * d
    lat = north - (np.arange(n) + 0.5) * d
    z = np.array([[elevation(x, y) for x in lon] for y in lat], dtype=np.float64)
    path = tmp_path / name
    with rasterio.open(path, "w", driver="GTiff", height=n, width=n, count=1, dtype="float64", crs="EPSG:4326",
                       transform=from_origin(west, north, d, d)) as dst:
        dst.write(z, 1)
    return path


def assert_same_plan(a, b):
    assert len(a.points) == len(b.points)
    for p, q in zip(a.points, b.points):
        assert abs(p.lon - q.lon) <= 1e-7 and abs(p.lat - q.lat) <= 1e-7
        assert abs(p.alt - q.alt) <= 0.01
    assert np.allclose(a.speeds, b.speeds, rtol=0, atol=1e-3)


# --- real files ------------------------------------------------------------------------------------


def test_qgc_simple_square_real_file(shared_data):
    path = shared_data / "formats" / "qgc_simple_square.plan"
    doc = json.loads(path.read_text())
    pf = read_plan(path)
    assert pf.format == "qgc"
    # Independent expectation from the JSON: home on the ground, the take-off's climb, then each item.
    home = doc["mission"]["plannedHomePosition"]
    expected = [(home[1], home[0], 0.0)]
    expected += [(it["params"][5], it["params"][4], it["params"][6]) for it in doc["mission"]["items"]]
    assert close(lonlatalt(pf.plan), expected)
    assert pf.plan.speeds == (doc["mission"]["hoverSpeed"],) * 5  # vehicleType 2, a quadrotor
    assert pf.home == (home[1], home[0], home[2])
    assert (pf.height_reference, pf.height_conversion) == ("home", "flat_ground_at_home")
    assert any("ends in the air at item 4" in w for w in pf.warnings)
    assert any("assumed flat ground" in w for w in pf.warnings)


def test_qgc_arducopter_sitl_real_file(shared_data):
    path = shared_data / "formats" / "qgc_arducopter_sitl.plan"
    doc = json.loads(path.read_text())
    items = doc["mission"]["items"]
    hlat, hlon, helev = doc["mission"]["plannedHomePosition"]
    pf = read_plan(path)
    pts = lonlatalt(pf.plan)
    assert pts[0] == (hlon, hlat, 0.0)
    assert pts[1] == (hlon, hlat, 30.0)  # TAKEOFF climbs above home...
    assert pts[2] == pytest.approx((items[0]["params"][5], items[0]["params"][4], 30.0))  # ...then flies to it
    assert pts[4][2] == pytest.approx(items[3]["params"][6] - helev)  # frame 0 AMSL, flat ground at home
    assert pts[5][2] == items[5]["Altitude"]  # AltitudeMode 3, params[6] null: above terrain
    assert pts[7][2] == items[7]["params"][6]  # frame 10: above ground as it is
    assert pts[-2] == pytest.approx((items[10]["params"][5], items[10]["params"][4], 15.0))  # LAND: level first
    assert pts[-1][2] == 0.0  # ...then down to the ground
    assert len(pts) == 12  # the ROI (item 4) is no point
    # hoverSpeed until item 2's DO_CHANGE_SPEED to 10 m/s, from the point before it on
    assert pf.plan.speeds == (5.0, 5.0, 5.0) + (10.0,) * 8
    text = "\n".join(pf.warnings)
    assert "item 4: command 201 (MAV_CMD_DO_SET_ROI) is not flown through" in text
    assert "item 6: command 19 (MAV_CMD_NAV_LOITER_TIME)" in text
    assert "different references" in text and "amsl: item 3" in text
    assert pf.height_reference == "amsl"


def test_wpl_ardupilot_real_file_against_pymavlink(shared_data):
    from pymavlink import mavwp

    path = shared_data / "formats" / "ardupilot_do_change_speed.waypoints"
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    wps = [loader.wp(k) for k in range(loader.count())]
    pf = read_plan(path, options=ReadOptions(speed=5.0))
    home = wps[0]
    pts = lonlatalt(pf.plan)
    assert pts[0] == (home.y, home.x, 0.0)
    flown = [w for w in wps[1:] if w.command == 16]
    assert close(pts[2:2 + len(flown)], [(w.y, w.x, w.z) for w in flown])
    assert pts[1] == pytest.approx((home.y, home.x, wps[1].z))  # TAKEOFF at 0, 0 is "here"
    assert pts[-1] == pytest.approx((home.y, home.x, 0.0))  # RTL ends at home, on the ground
    # speed= before the first DO_CHANGE_SPEED, then each one's param2 for the segments after it
    changes = [w.param2 for w in wps if w.command == 178]
    assert pf.plan.speeds == (5.0, changes[0], changes[1], changes[2], changes[3], changes[3], changes[3])
    assert pf.home[2] == pytest.approx(home.z)


def test_wpl_without_speed_names_the_option(shared_data):
    path = shared_data / "formats" / "ardupilot_do_change_speed.waypoints"
    with pytest.raises(PlanFileError, match=r"speed="):
        read_plan(path)


def test_real_files_round_trip(shared_data):
    for name, fmt, options in [("qgc_simple_square.plan", "qgc", ReadOptions()),
                               ("qgc_arducopter_sitl.plan", "qgc", ReadOptions()),
                               ("ardupilot_do_change_speed.waypoints", "wpl", ReadOptions(speed=5.0))]:
        plan = read_plan(shared_data / "formats" / name, options=options).plan
        for out in ("qgc", "wpl"):
            back = read_plan_bytes(plan_bytes(plan, out), out, "back").plan
            assert_same_plan(plan, back)


# --- which items are flown -------------------------------------------------------------------------


def test_positioned_items_not_flown_through_are_skipped_by_name():
    data = qgc([simple(22, alt=20), simple(195, 47.40, 8.55, 0, params=(0, 0, 0, 0)),
                simple(206, params=(25, 0, 1, 0)), simple(16, 47.398, 8.546, 20), simple(206, params=(0, 0, 0, 0))])
    pf = read_qgc(data)
    assert len(pf.plan.points) == 3  # home, take-off, the waypoint: no ROI point
    text = "\n".join(pf.warnings)
    assert "item 1: command 195 (MAV_CMD_DO_SET_ROI_LOCATION) is not flown through" in text
    assert "item 2, item 4: command 206 (MAV_CMD_DO_SET_CAM_TRIGG_DIST)" in text


def test_position_zero_zero_is_here_and_takeoff_climbs_vertically_first():
    data = qgc([simple(22, 47.40, 8.55, 30), simple(16, 0, 0, 50), simple(21, 0, 0, 0)])
    pts = lonlatalt(read_qgc(data).plan)
    assert pts == [(HOME[0], HOME[1], 0.0), (HOME[0], HOME[1], 30.0), (8.55, 47.40, 30.0), (8.55, 47.40, 50.0),
                   (8.55, 47.40, 0.0)]


def test_land_flies_level_then_descends():
    data = qgc([simple(22, alt=30), simple(21, 47.40, 8.55, 7)])
    pts = lonlatalt(read_qgc(data).plan)
    assert pts[-2:] == [(8.55, 47.40, 30.0), (8.55, 47.40, 0.0)]


def test_rtl_ends_at_home_and_later_items_are_listed():
    data = qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 40), simple(20, frame=2), simple(16, 47.41, 8.56, 40)])
    pf = read_qgc(data)
    assert lonlatalt(pf.plan)[-2:] == [(HOME[0], HOME[1], 40.0), (HOME[0], HOME[1], 0.0)]
    assert any("item 3: command 16 (MAV_CMD_NAV_WAYPOINT) after the mission ended at item 2" in w for w in pf.warnings)
    assert not any("ends in the air" in w for w in pf.warnings)


@pytest.mark.parametrize("command", sorted(mission_rules.FLOWN - {20, 21, 85}))
def test_every_flown_command_is_a_point(command):
    pf = read_qgc(qgc([simple(22, alt=10), simple(command, 47.40, 8.55, 25)]))
    assert lonlatalt(pf.plan)[-1] == (8.55, 47.40, 25.0)


def test_holds_and_loiters_are_named_in_the_warnings():
    pf = read_qgc(qgc([simple(22, alt=10), simple(16, 47.40, 8.55, 25, params=(12, 0, 0, 0)),
                       simple(18, 47.41, 8.55, 25, params=(3, 0, 40, 0)), simple(17, 47.41, 8.56, 25)]))
    text = "\n".join(pf.warnings)
    assert "item 1: command 16 (MAV_CMD_NAV_WAYPOINT): its hold of 12 s" in text
    assert "item 2: command 18 (MAV_CMD_NAV_LOITER_TURNS): its 3 loiter turns" in text
    assert "item 3: command 17 (MAV_CMD_NAV_LOITER_UNLIM)" in text


@pytest.mark.parametrize("command, match", [
    (12345, r"item 1: command 12345 is no MAVLink command"),
    (30, r"item 1: command 30 \(MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT\) moves the vehicle"),
    (179, r"item 1: command 179 \(MAV_CMD_DO_SET_HOME\) moves home"),
    (192, r"item 1: command 192 \(MAV_CMD_DO_REPOSITION\)"),
])
def test_commands_that_cannot_be_represented_are_refused(command, match):
    with pytest.raises(PlanFileError, match=r"^m\.plan: (mission\.)?" + match):
        read_qgc(qgc([simple(22, alt=10), simple(command, 47.40, 8.55, 25)]))


def test_other_commands_without_position_are_skipped_with_their_index():
    pf = read_qgc(qgc([simple(22, alt=10), simple(183, frame=2, params=(9, 1500, 0, 0)), simple(16, 47.4, 8.55, 20)]))
    assert any("item 1: command 183 (MAV_CMD_DO_SET_SERVO) has no position" in w for w in pf.warnings)


# --- speeds --------------------------------------------------------------------------------------------


def change_speed(value, kind=1):
    return simple(178, frame=2, params=(kind, value, -1, 0))


def test_do_change_speed_minus_one_keeps_and_minus_two_restores_the_default():
    data = qgc([simple(22, alt=10), change_speed(8), simple(16, 47.40, 8.55, 20), change_speed(-1),
                simple(16, 47.41, 8.55, 20), change_speed(-2), simple(16, 47.41, 8.56, 20)])
    assert read_qgc(data).plan.speeds == (5.0, 8.0, 8.0, 5.0)


def test_climb_speed_is_skipped_and_a_bad_speed_refused():
    pf = read_qgc(qgc([simple(22, alt=10), change_speed(3, kind=2), simple(16, 47.40, 8.55, 20)]))
    assert pf.plan.speeds == (5.0, 5.0)
    assert any("climb or descent speed" in w and "item 1" in w for w in pf.warnings)
    for bad in (0.0, -3.0, 500.0):
        with pytest.raises(PlanFileError, match=r"item 1: command 178 \(MAV_CMD_DO_CHANGE_SPEED\): param2"):
            read_qgc(qgc([simple(22, alt=10), change_speed(bad), simple(16, 47.40, 8.55, 20)]))
    with pytest.raises(PlanFileError, match=r"param1 \(speed type\)"):
        read_qgc(qgc([simple(22, alt=10), change_speed(4, kind=7), simple(16, 47.40, 8.55, 20)]))


@pytest.mark.parametrize("vehicle_type, expected", [(2, 5.0), (13, 5.0), (14, 5.0), (15, 5.0), (1, 15.0), (20, 15.0)])
def test_qgc_default_speed_by_vehicle_type(vehicle_type, expected):
    data = qgc([simple(22, alt=10), simple(16, 47.40, 8.55, 20)], vehicle_type=vehicle_type)
    assert read_qgc(data, speed=3.0).plan.speeds == (expected, expected)


def test_wpl_speed_option_until_do_change_speed():
    data = wpl([(22, 3, 0, 0, 0, 0, 0, 0, 20), (16, 3, 0, 0, 0, 0, -35.362, 149.165, 20), (178, 2, 1, 7, -1, 0, 0, 0, 0),
                (16, 3, 0, 0, 0, 0, -35.361, 149.166, 20)])
    assert read_wpl(data, speed=4.0).plan.speeds == (4.0, 4.0, 7.0)
    assert read_wpl(data, default_speed=6.0).plan.speeds == (6.0, 6.0, 7.0)


# --- DO_JUMP ----------------------------------------------------------------------------------------------


def jump_mission():
    return qgc([simple(22, alt=10, doJumpId=1), simple(16, 47.40, 8.55, 20, doJumpId=2),
                simple(16, 47.41, 8.55, 20, doJumpId=3), simple(177, frame=2, params=(2, 2, 0, 0), doJumpId=4),
                simple(21, 0, 0, 0, doJumpId=5)])


def test_do_jump_is_refused_unless_unrolled():
    with pytest.raises(PlanFileError, match=r"item 3: command 177 \(MAV_CMD_DO_JUMP\).*unroll_jumps=True"):
        read_qgc(jump_mission())
    pts = lonlatalt(read_qgc(jump_mission(), unroll_jumps=True).plan)
    a, b = (8.55, 47.40, 20.0), (8.55, 47.41, 20.0)
    assert pts[2:-1] == [a, b, a, b, a, b]  # the loop flown once and repeated twice
    assert pts[-1] == (8.55, 47.41, 0.0)


def test_wpl_do_jump_targets_the_row_seq():
    data = wpl([(22, 3, 0, 0, 0, 0, 0, 0, 20), (16, 3, 0, 0, 0, 0, -35.362, 149.165, 20),
                (177, 2, 2, 1, 0, 0, 0, 0, 0), (21, 3, 0, 0, 0, 0, 0, 0, 0)])
    pts = lonlatalt(read_wpl(data, speed=5, unroll_jumps=True).plan)
    assert [p for p in pts if p[:2] == (149.165, -35.362)][:2] == [(149.165, -35.362, 20.0)] * 2


def test_do_jump_for_ever_and_to_nowhere_are_refused():
    forever = json.loads(jump_mission())
    forever["mission"]["items"][3]["params"][1] = -1
    with pytest.raises(PlanFileError, match=r"item 3: .*param2 \(repeat count\)"):
        read_qgc(json.dumps(forever).encode(), unroll_jumps=True)
    nowhere = json.loads(jump_mission())
    nowhere["mission"]["items"][3]["params"][0] = 99
    with pytest.raises(PlanFileError, match=r"item 3: .*param1 \(99.0\) names no item"):
        read_qgc(json.dumps(nowhere).encode(), unroll_jumps=True)


def test_points_are_bounded_while_flying(monkeypatch):
    from skyrisk.flightplan.geojson import KeywordError

    with pytest.raises(KeywordError, match=r"m\.plan has more than 4 points \(at item 2.*max_points="):
        read_qgc(jump_mission(), unroll_jumps=True, max_points=4)
    calls = []
    monkeypatch.setattr(mission_rules, "heights_above_ground", lambda *a, **k: calls.append(1))
    with pytest.raises(KeywordError):
        read_qgc(jump_mission(), unroll_jumps=True, max_points=4)
    assert calls == []  # refused before any height was converted


def test_unrolling_is_bounded(monkeypatch):
    monkeypatch.setattr(mission_rules, "MAX_UNROLLED_ITEMS", 10)
    with pytest.raises(PlanFileError, match=r"more than 10 items.*MAX_UNROLLED_ITEMS"):
        read_qgc(jump_mission(), unroll_jumps=True)


# --- heights ---------------------------------------------------------------------------------------------


def test_frames_to_heights_above_ground_without_a_dem():
    data = qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 588.0, frame=0), simple(16, 47.41, 8.55, 45, frame=10),
                simple(16, 47.41, 8.56, 25, frame=6), simple(16, 47.42, 8.56, 600.0, frame=5)])
    pf = read_qgc(data)
    assert [p[2] for p in lonlatalt(pf.plan)] == pytest.approx([0, 30, 100, 45, 25, 112])
    assert pf.height_conversion == "flat_ground_at_home"


def test_amsl_without_home_elevation_is_refused_naming_the_item_and_options():
    data = qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 588.0, frame=0)], home=(47.397742, 8.545594, None))
    with pytest.raises(PlanFileError, match=r"m\.plan: item 1: .*terrain=.*home_elevation="):
        read_qgc(data)
    assert read_qgc(data, home_elevation=500.0).plan.points[-1].alt == pytest.approx(88.0)


def test_home_elevation_option_overrides_the_file_with_a_warning():
    pf = read_qgc(qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 588.0, frame=0)]), home_elevation=538.0)
    assert pf.plan.points[-1].alt == pytest.approx(50.0)
    assert any("replaces the file's home elevation 488 m" in w for w in pf.warnings)
    assert pf.home[2] == 538.0


def test_below_ground_names_the_item():
    with pytest.raises(PlanFileError, match=r"m\.plan: item 1: point 0 would be 88.0 m below ground"):
        read_qgc(qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 400.0, frame=0)]))


def test_heights_through_a_dem(tmp_path):
    path = dem(tmp_path, lambda lon, lat: 400.0 + 1000.0 * (lon - 8.5))  # rises 1 m per 0.001° east
    terrain = Terrain(path)
    ground_home = float(terrain.elevation([HOME[0]], [HOME[1]])[0])
    data = qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 500.0, frame=0), simple(16, 47.41, 8.56, 30, frame=3),
                simple(16, 47.42, 8.57, 40, frame=10)])
    pf = read_qgc(data, terrain=path)
    ground = terrain.elevation([8.55, 8.56], [47.40, 47.41])
    alts = [p[2] for p in lonlatalt(pf.plan)]
    assert alts[0] == 0.0 and alts[1] == pytest.approx(30.0)  # home on the ground; climb above home
    assert alts[2] == pytest.approx(500.0 - ground[0])
    assert alts[3] == pytest.approx(ground_home + 30.0 - ground[1])  # relative to the DEM's home, not the file's 488
    assert alts[4] == 40.0
    assert pf.height_conversion == "terrain"
    assert not any("flat ground" in w for w in pf.warnings)


def test_params6_null_reads_altitude_and_altitude_mode_3_reads_altitude():
    items = [simple(22, alt=30),
             simple(16, 47.40, 8.55, None, frame=0, Altitude=80, AltitudeMode=3),
             simple(16, 47.41, 8.55, 734.0, frame=0, Altitude=70, AltitudeMode=3),  # QGC's AMSL from its terrain
             simple(16, 47.41, 8.56, None, frame=3, Altitude=25, AltitudeMode=1),
             simple(16, 47.42, 8.56, None, frame=0, Altitude=600, AltitudeMode=2),
             simple(16, 47.42, 8.57, None, frame=10, Altitude=35, AltitudeMode=4)]
    alts = [p[2] for p in lonlatalt(read_qgc(qgc(items)).plan)]
    assert alts == pytest.approx([0, 30, 80, 70, 25, 112, 35])
    with pytest.raises(PlanFileError, match=r"item 1: command 16 \(MAV_CMD_NAV_WAYPOINT\): params\[6\] \(altitude\)"):
        read_qgc(qgc([simple(22, alt=30), simple(16, 47.40, 8.55, None)]))


# --- QGC structure: complex items, geofence, rally points -----------------------------------------------------


def test_complex_items_expand_or_are_refused_by_name():
    inner = [simple(16, 47.40, 8.55, 50), simple(206, params=(20, 0, 1, 0)), simple(16, 47.40, 8.56, 50)]
    survey = {"type": "ComplexItem", "complexItemType": "survey", "TransectStyleComplexItem": {"Items": inner}}
    pf = read_qgc(qgc([simple(22, alt=30), survey, simple(16, 47.41, 8.56, 50)]))
    assert lonlatalt(pf.plan)[2:] == [(8.55, 47.40, 50.0), (8.56, 47.40, 50.0), (8.56, 47.41, 50.0)]
    assert any("item 1.1 (survey): command 206" in w for w in pf.warnings)
    landing = {"type": "ComplexItem", "complexItemType": "fwLandingPattern", "landCoordinate": [47.4, 8.55, 0]}
    with pytest.raises(PlanFileError, match=r"item 1: the ComplexItem 'fwLandingPattern' stores no simple items"):
        read_qgc(qgc([simple(22, alt=30), landing]))


def test_geofence_and_rally_points():
    from shapely.geometry import Point

    fence = {"circles": [{"circle": {"center": [47.40, 8.55], "radius": 100.0}, "inclusion": False, "version": 1}],
             "polygons": [{"inclusion": True, "polygon": [[47.39, 8.54], [47.39, 8.56], [47.41, 8.56], [47.41, 8.54]],
                           "version": 1}], "version": 2}
    rally = {"points": [[47.401, 8.551, 30.0]], "version": 2}
    data = qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 40)], geoFence=fence, rallyPoints=rally)
    pf = read_qgc(data)
    (k1, poly), (k2, circle) = pf.geofence
    assert k1 == "inclusion" and poly.contains(Point(8.55, 47.40))
    assert k2 == "exclusion" and len(circle.exterior.coords) == 129
    from skyrisk.crs import geod

    lon, lat = np.array(circle.exterior.coords).T
    _, _, dist = geod().inv(np.full(lon.size, 8.55), np.full(lon.size, 47.40), lon, lat)
    assert np.allclose(dist, 100.0, atol=1e-6)
    assert pf.rally_points == ((8.551, 47.401, 30.0),)


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d.update(fileType="Mission"), r"fileType must be 'Plan'"),
    (lambda d: d.pop("mission"), r"mission is missing"),
    (lambda d: d["mission"].pop("plannedHomePosition"), r"plannedHomePosition is missing"),
    (lambda d: d["mission"].update(version=1), r"mission.version must be 2"),
    (lambda d: d["mission"].update(items=[]), r"the mission has no flown item"),
    (lambda d: d["mission"]["items"].append("x"), r"item 2 must be a JSON object"),
    (lambda d: d["mission"]["items"][1].update(command="16"), r"item 1: command must be an integer"),
    (lambda d: d["mission"]["items"][1]["params"].pop(), r"item 1: params must hold 7 values"),
    (lambda d: d["mission"]["items"][1].update(frame=1),
     r"item 1: command 16 .*frame 1 \(MAV_FRAME_LOCAL_NED\) is not a global frame"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, 123.0),
     r"item 1: .*params\[4\] \(latitude\) must be a latitude in \[-90, 90\]"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(5, 200.0), r"item 1: .*params\[5\] \(longitude\)"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(6, "20"), r"item 1: params\[6\] must be a number"),
    (lambda d: d["mission"].update(plannedHomePosition=[95, 8.5, 0]), r"plannedHomePosition\[0\] must be a latitude"),
    (lambda d: d["geoFence"].update(polygons=[{"polygon": [[47, 8], [47.1, 8]]}]),
     r"geoFence.polygons\[0\].polygon must hold at least 3"),
    (lambda d: d["geoFence"].update(circles=[{"circle": {"center": [47, 8], "radius": 0}}]),
     r"geoFence.circles\[0\].circle.radius must be > 0 m"),
    (lambda d: d["geoFence"].update(version=1, circles=[{"circle": {"center": [47, 8], "radius": 5}}]),
     r"geoFence.version must be 2"),
    (lambda d: d["rallyPoints"].update(points=[[47.4, 8.55]]), r"rallyPoints.points\[0\] must be \[lat, lon, alt\]"),
    (lambda d: d["mission"]["items"][1].pop("params"), r"item 1: the item has no params"),
    (lambda d: d["mission"]["items"][1].update(type="Fancy"), r"item 1: type must be 'SimpleItem' or 'ComplexItem'"),
    (lambda d: d["mission"]["items"][1].update(AltitudeMode=0, Altitude=5) or
     d["mission"]["items"][1]["params"].__setitem__(6, None), r"item 1: AltitudeMode must be 1"),
    (lambda d: d["mission"]["items"][1].update(AltitudeMode=1, Altitude="5") or
     d["mission"]["items"][1]["params"].__setitem__(6, None), r"item 1: Altitude must be a number"),
    (lambda d: d["mission"].update(hoverSpeed=0), r"hoverSpeed must be a speed > 0 m/s"),
])
def test_bad_qgc_files_name_file_item_and_field(mutate, match):
    doc = json.loads(qgc([simple(22, alt=30), simple(16, 47.40, 8.55, 40)]))
    mutate(doc)
    with pytest.raises(PlanFileError, match=r"^m\.plan: (mission\.)?" + match):
        read_qgc(json.dumps(doc).encode())


def test_mission_version_1_coordinate_items_and_speed_option_without_file_speeds():
    items = [{"command": 22, "coordinate": [47.397742, 8.545594, 20], "frame": 3, "params": [0, 0, 0, 0],
              "type": "SimpleItem"},
             {"command": 16, "coordinate": [47.40, 8.55, 25], "frame": 3, "params": [0, 0, 0, 0], "type": "SimpleItem"}]
    doc = json.loads(qgc(items))
    del doc["mission"]["hoverSpeed"], doc["mission"]["cruiseSpeed"]
    pf = read_qgc(json.dumps(doc).encode(), speed=7.0)
    assert lonlatalt(pf.plan)[-1] == (8.55, 47.40, 25.0)
    assert pf.plan.speeds == (7.0, 7.0)
    with pytest.raises(PlanFileError, match=r"speed="):
        read_qgc(json.dumps(doc).encode())


def test_markers_and_delays_are_skipped_with_their_reason():
    pf = read_qgc(qgc([simple(22, alt=20), simple(93, frame=2, params=(30, -1, -1, -1)), simple(16, 47.40, 8.55, 20),
                       simple(189, 47.40, 8.55, 0), simple(21, 47.40, 8.56, 0)]))
    text = "\n".join(pf.warnings)
    assert "item 1: command 93 (MAV_CMD_NAV_DELAY) a delay" in text
    assert "item 3: command 189 (MAV_CMD_DO_LAND_START) is not flown through" in text


def test_not_utf8_is_refused():
    with pytest.raises(PlanFileError, match=r"^m\.plan: not UTF-8 text"):
        read_qgc(b"\xff\xfe{}")
    with pytest.raises(PlanFileError, match=r"^m\.waypoints: not UTF-8 text"):
        read_wpl(b"QGC WPL 110\n\xff")


def test_truncated_and_non_json_qgc():
    data = qgc([simple(22, alt=30)])
    with pytest.raises(PlanFileError, match=r"^m\.plan: not JSON \(line 1"):
        read_qgc(data[: len(data) // 2])
    with pytest.raises(PlanFileError, match=r"^m\.plan: the file must be a JSON object"):
        read_qgc(b"[1, 2]")


# --- WPL structure ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("text, match", [
    ("QGC WPL 100\n0\t1\t0\t16\t0\t0\t0\t0\t1\t1\t0\t1\n", r"line 1: the first line must be 'QGC WPL 110'"),
    ("", r"line 1: the first line must be 'QGC WPL 110'.*an empty file"),
    ("QGC WPL 110\n", r"the file holds no row 0"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t149\t584\n", r"line 2: a row holds 12 fields .* got 11"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t149\tabc\t1\n", r"line 2: z \(altitude\) must be a number"),
    ("QGC WPL 110\n0\t1\t0\t16.5\t0\t0\t0\t0\t-35\t149\t5\t1\n", r"line 2: command must be an integer"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t149\t5\t1\n2\t0\t3\t16\t0\t0\t0\t0\t-35\t149\t5\t1\n",
     r"line 3: seq must be 1"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t5\t1\n", r"row 0 \(home\): x \(latitude\) and y \(longitude\) are 0"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t149\t5\t1\n", r"the mission has no flown item"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-95\t149\t5\t1\n", r"row 0 \(home\): x \(latitude\) must lie in"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t190\t5\t1\n", r"row 0 \(home\): y \(longitude\) must lie in"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t149\tnan\t1\n", r"row 0 \(home\): z \(altitude\) must be the"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t149\t5\t1\n1\t0\t3\t16\t0\t0\t0\t0\t-95\t149\t5\t1\n",
     r"row 1: command 16 \(MAV_CMD_NAV_WAYPOINT\): x \(latitude\) must be a latitude"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35\t149\t5\t1\n1\t0\t4\t16\t0\t0\t0\t0\t-35.1\t149\t5\t1\n",
     r"row 1: command 16 .*frame 4 \(MAV_FRAME_LOCAL_ENU\) is not a global frame"),
])
def test_bad_wpl_files_name_file_row_and_field(text, match):
    with pytest.raises(PlanFileError, match=r"^m\.waypoints: " + match):
        read_wpl(text.encode(), speed=5.0)


def test_wpl_home_row_alt_is_the_home_elevation_and_comments_are_ignored():
    text = "QGC WPL 110\n# a comment\n\n0\t1\t0\t16\t0\t0\t0\t0\t-35.36\t149.16\t500\t1\n" \
           "1\t0\t0\t16\t0\t0\t0\t0\t-35.361\t149.161\t520.5\t1\n"
    pf = read_wpl(text.encode(), speed=5.0)
    assert pf.plan.points[-1].alt == pytest.approx(20.5)
    assert pf.home == (149.16, -35.36, 500.0)


# --- writing ---------------------------------------------------------------------------------------------------


@st.composite
def grounded_plans(draw):
    lon0 = draw(st.floats(-179.0, 179.0))
    lat0 = draw(st.floats(-80.0, 80.0))
    n = draw(st.integers(0, 6))
    points = [Waypoint(lon0, lat0, 0.0), Waypoint(lon0, lat0, draw(st.floats(1.0, 300.0)))]
    for _ in range(n):
        points.append(Waypoint(lon0 + draw(st.floats(-0.05, 0.05)), lat0 + draw(st.floats(-0.05, 0.05)),
                               draw(st.floats(0.01, 400.0))))
    if draw(st.booleans()):
        points.append(Waypoint(points[-1].lon, points[-1].lat, 0.0))
    assume(not any(mission_rules.near_null_island(p.lon, p.lat) for p in points))
    speeds = [draw(st.sampled_from([3.0, 5.0, 12.345678, 20.0])) for _ in range(len(points) - 1)]
    return FlightPlan.from_points(points, speeds)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=grounded_plans(), fmt=st.sampled_from(["qgc", "wpl"]))
def test_round_trip_gives_back_the_plan(plan, fmt):
    pf = read_plan_bytes(plan_bytes(plan, fmt), fmt, "back")
    assert_same_plan(plan, pf.plan)
    if fmt == "qgc":  # JSON keeps every float
        assert pf.plan.points == plan.points and pf.plan.speeds == plan.speeds


def test_round_trip_with_terrain_writes_frame_10(tmp_path):
    path = dem(tmp_path, lambda lon, lat: 300.0 + 5000.0 * (lat - 47.3))
    plan = FlightPlan.from_points([Waypoint(*HOME, 0), Waypoint(*HOME, 40), Waypoint(8.56, 47.41, 60),
                                   Waypoint(8.56, 47.41, 0)], [4, 9, 2])
    for fmt in ("qgc", "wpl"):
        data = plan_bytes(plan, fmt, WriteOptions(terrain=path))
        pf = read_plan_bytes(data, fmt, "back", ReadOptions(terrain=path))
        assert_same_plan(plan, pf.plan)
        assert pf.height_reference == "above_ground"
    doc = json.loads(plan_bytes(plan, "qgc", WriteOptions(terrain=path)))
    assert {it["frame"] for it in doc["mission"]["items"] if it["command"] != 178} == {10}
    assert doc["mission"]["plannedHomePosition"][2] == pytest.approx(float(Terrain(path).elevation([HOME[0]],
                                                                                                   [HOME[1]])[0]))


def square_plan(**kw):
    return FlightPlan.from_points([Waypoint(*HOME, 0), Waypoint(*HOME, 30), Waypoint(8.546594, 47.398742, 30),
                                   Waypoint(8.544594, 47.398742, 35), Waypoint(8.544594, 47.398742, 0)],
                                  [2.0, 6.0, 6.0, 1.5], **kw)


def test_qgc_writer_against_a_plain_json_reading():
    doc = json.loads(plan_bytes(square_plan(), "qgc", WriteOptions(home_elevation=488.0)))
    m = doc["mission"]
    assert doc["fileType"] == "Plan" and m["version"] == 2 and m["plannedHomePosition"] == [HOME[1], HOME[0], 488.0]
    assert m["hoverSpeed"] == m["cruiseSpeed"] == 2.0 and m["vehicleType"] == 2
    assert [it["command"] for it in m["items"]] == [22, 178, 16, 16, 178, 21]
    assert [it["params"][1] for it in m["items"] if it["command"] == 178] == [6.0, 1.5]
    assert {it["frame"] for it in m["items"] if it["command"] != 178} == {3}
    assert [it["params"][4:] for it in m["items"] if it["command"] != 178] == [
        [HOME[1], HOME[0], 30], [47.398742, 8.546594, 30], [47.398742, 8.544594, 35], [47.398742, 8.544594, 0.0]]
    assert [it["doJumpId"] for it in m["items"]] == [1, 2, 3, 4, 5, 6]


def test_wpl_writer_against_pymavlink_loader(tmp_path):
    from pymavlink import mavwp

    plan = square_plan()
    path = tmp_path / "m.waypoints"
    path.write_bytes(plan_bytes(plan, "wpl"))
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == 8
    wps = [loader.wp(k) for k in range(loader.count())]
    assert [w.command for w in wps] == [16, 178, 22, 178, 16, 16, 178, 21]
    assert (wps[0].x, wps[0].y, wps[0].z) == (HOME[1], HOME[0], 0.0)
    assert [w.param2 for w in wps if w.command == 178] == [2.0, 6.0, 1.5]
    positions = [(w.y, w.x, w.z) for w in wps[1:] if w.command in (22, 16, 21)]
    assert close(positions, [(p.lon, p.lat, p.alt) for p in plan.points[1:4]] +
                                      [(plan.points[3].lon, plan.points[3].lat, 0.0)])


def test_reader_reads_what_pymavlink_writes(tmp_path):
    from pymavlink import mavutil, mavwp

    loader = mavwp.MAVWPLoader()
    rows = [(16, 0, 0, -35.3632, 149.1652, 584.0), (22, 3, 0, 0, 0, 25.0), (178, 2, 8.0, 0, 0, 0),
            (16, 3, 0, -35.3620, 149.1660, 40.0), (20, 2, 0, 0, 0, 0)]
    for seq, (command, frame, p2, lat, lon, alt) in enumerate(rows):
        args = [1, 1, seq, frame, command, 0, 1, 1 if command == 178 else 0, p2, -1 if command == 178 else 0, 0,
                lat, lon, alt]
        if mavutil.mavlink20():
            args.append(0)  # mission_type, as MAVWPLoader does
        loader.add(mavutil.mavlink.MAVLink_mission_item_message(*args))
    path = tmp_path / "pymavlink.waypoints"
    loader.save(str(path))
    pf = read_plan(path, options=ReadOptions(speed=3.0))
    assert close(lonlatalt(pf.plan), [(149.1652, -35.3632, 0), (149.1652, -35.3632, 25),
                                                (149.1660, -35.3620, 40), (149.1652, -35.3632, 40),
                                                (149.1652, -35.3632, 0)])
    assert pf.plan.speeds == (3.0, 8.0, 8.0, 8.0)


@pytest.mark.parametrize("fmt", ["qgc", "wpl"])
def test_writer_refusals_name_what_cannot_be_represented(fmt):
    timed = FlightPlan.from_points([Waypoint(*HOME, 0, 0.0), Waypoint(*HOME, 30, 10.0)], 3.0)
    with pytest.raises(PlanFileError, match=r"timed.*stores no times"):
        plan_bytes(timed, fmt)
    in_air = FlightPlan.from_points([Waypoint(*HOME, 50), Waypoint(8.55, 47.40, 50)], 5.0)
    with pytest.raises(PlanFileError, match=r"take-off is 50 m above ground.*grounded"):
        plan_bytes(in_air, fmt)
    diagonal = FlightPlan.from_points([Waypoint(*HOME, 0), Waypoint(8.55, 47.40, 50)], 5.0)
    with pytest.raises(PlanFileError, match=r"first segment .* is not a vertical climb"):
        plan_bytes(diagonal, fmt)
    slope = FlightPlan.from_points([Waypoint(*HOME, 0), Waypoint(*HOME, 50), Waypoint(8.55, 47.40, 0)], 5.0)
    with pytest.raises(PlanFileError, match=r"ends on the ground after a segment \(point 1 to point 2\)"):
        plan_bytes(slope, fmt)
    back = read_plan_bytes(plan_bytes(mission_rules.grounded(in_air), fmt), fmt, "back").plan
    assert lonlatalt(back) == [(*HOME, 0.0), (*HOME, 50.0), (8.55, 47.40, 50.0), (8.55, 47.40, 0.0)]


def test_writer_refuses_points_read_back_as_the_current_position():
    plan = FlightPlan.from_points([Waypoint(*HOME, 0), Waypoint(*HOME, 30), Waypoint(0.0, 0.0, 30)], 150.0)
    for fmt in ("qgc", "wpl"):
        with pytest.raises(PlanFileError, match=r"point 2 lies at latitude 0, longitude 0"):
            plan_bytes(plan, fmt)
    at_null_island = FlightPlan.from_points([Waypoint(0, 0, 0), Waypoint(0, 0, 30), Waypoint(0.001, 0, 30)], 5.0)
    with pytest.raises(PlanFileError, match=r"wpl: the plan's take-off lies at latitude 0, longitude 0"):
        plan_bytes(at_null_island, "wpl")
    assert read_plan_bytes(plan_bytes(at_null_island, "qgc"), "qgc", "back").plan == at_null_island
    with pytest.raises(ValueError, match=r"plan must be a FlightPlan"):
        plan_bytes("a plan", "qgc")
    with pytest.raises(PlanFileError, match=r"grounded: the plan is timed"):
        mission_rules.grounded(FlightPlan.from_points([Waypoint(*HOME, 10, 0.0), Waypoint(*HOME, 30, 10.0)], 3.0))


def test_plan_ending_in_the_air_round_trips_with_a_warning():
    plan = FlightPlan.from_points([Waypoint(*HOME, 0), Waypoint(*HOME, 30), Waypoint(8.55, 47.40, 30)], 5.0)
    pf = read_plan_bytes(plan_bytes(plan, "wpl"), "wpl", "back")
    assert pf.plan == plan
    assert any("ends in the air" in w for w in pf.warnings)


def test_vehicle_type():
    plan = square_plan(vehicle="small_fixed_wing")
    assert json.loads(plan_bytes(plan, "qgc"))["mission"]["vehicleType"] == 1
    assert json.loads(plan_bytes(plan, "qgc", WriteOptions(vehicle_type="hexarotor")))["mission"]["vehicleType"] == 13
    assert json.loads(plan_bytes(plan, "qgc", WriteOptions(vehicle_type="MAV_TYPE_VTOL_QUADROTOR")))[
        "mission"]["vehicleType"] == 20
    with pytest.raises(PlanFileError, match=r"vehicle_type must be a MAV_TYPE name.*got 'zeppelin'"):
        plan_bytes(plan, "qgc", WriteOptions(vehicle_type="zeppelin"))
    with pytest.raises(PlanFileError, match=r"the plan's vehicle 'my drone'.*pass vehicle_type="):
        plan_bytes(square_plan(vehicle="my drone"), "qgc")


def test_written_home_elevation_default_and_option():
    data = plan_bytes(square_plan(), "wpl")
    assert data.decode().splitlines()[1].split("\t")[10] == "0.000000"
    data = plan_bytes(square_plan(), "wpl", WriteOptions(home_elevation=123.25))
    assert data.decode().splitlines()[1].split("\t")[10] == "123.250000"
    assert not math.isnan(read_plan_bytes(data, "wpl", "back").home[2])
