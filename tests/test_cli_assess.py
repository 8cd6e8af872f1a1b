"""``skyrisk assess`` with a zones preset, a critical-area model and a descent model (issue 11):
the JSON names what it used and matches the library called the same way."""

from __future__ import annotations

import json

import pytest

from skyrisk.cli import (
    _AIR_MODEL_CHOICES,
    _CRITICAL_AREA_CHOICES,
    _DESCENT_CHOICES,
    _JOINTS_CHOICES,
    _ZONES_PRESET_CHOICES,
    main,
)


def run(capsys, *argv):
    status = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    import pyproj

    from skyrisk.scenarios import default_scenario

    sc = default_scenario()
    tr = pyproj.Transformer.from_crs(sc.grid.crs, 4326, always_xy=True)
    xy = [sc.start, ((sc.start[0] + sc.goal[0]) / 2, (sc.start[1] + sc.goal[1]) / 2 + 300), sc.goal]
    coords = [list(tr.transform(x, y)) + [50.0] for x, y in xy]
    path = tmp_path_factory.mktemp("plan") / "plan.geojson"
    path.write_text(json.dumps({"type": "Feature", "properties": {},
                                "geometry": {"type": "LineString", "coordinates": coords}}))
    return path, sc


def test_the_choices_are_the_models_of_core():
    from skyrisk.models import CRITICAL_AREA_MODELS, DESCENT_MODELS, ZONE_PRESETS

    assert _ZONES_PRESET_CHOICES == tuple(ZONE_PRESETS)
    assert _CRITICAL_AREA_CHOICES == CRITICAL_AREA_MODELS
    assert _DESCENT_CHOICES == DESCENT_MODELS
    from skyrisk.assessment import AIR_MODELS
    from skyrisk.models import JOINTS

    assert _AIR_MODEL_CHOICES == AIR_MODELS and _JOINTS_CHOICES == JOINTS


def test_assess_air_model_and_joints_are_the_librarys(plan_file, capsys):
    from skyrisk.assessment import RiskModel, assess
    from skyrisk.flightplan import FlightPlan
    from skyrisk.models import get_vehicle

    path, sc = plan_file
    v = get_vehicle("delivery_drone")
    plan = FlightPlan.read(path, default_altitude=v.altitude, default_speed=v.cruise_speed)
    default = json.loads(run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--json")[1])
    assert (default["air_model"], default["joints"]) == ("skyrisk", "mitre")
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--json",
                           "--air-model", "su2022", "--joints", "su2022")
    assert status == 0, err
    paper = json.loads(out)
    assert (paper["air_model"], paper["joints"]) == ("su2022", "su2022")
    table = assess(plan, v, sc, model=RiskModel(zones_preset="su2022", air_model="su2022", joints="su2022"))
    assert [s["total_per_flight"] for s in paper["segments"]] == pytest.approx(list(table["total_per_flight"]),
                                                                              rel=1e-12)
    assert paper["totals"]["total_per_flight"] != pytest.approx(default["totals"]["total_per_flight"], rel=1e-6)


def test_assess_json_names_the_preset_and_models(plan_file, capsys):
    from skyrisk.assessment import RiskModel, assess
    from skyrisk.flightplan import FlightPlan
    from skyrisk.models import get_vehicle

    path, sc = plan_file
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--json")
    assert status == 0, err
    default = json.loads(out)
    assert {k: default[k] for k in ("zones_preset", "critical_area_model", "descent_model", "fatality_model")} == {
        "zones_preset": "su2022", "critical_area_model": "dalamagkidis", "descent_model": "su2022",
        "fatality_model": "dalamagkidis"}
    v = get_vehicle("delivery_drone")
    plan = FlightPlan.read(path, default_altitude=v.altitude, default_speed=v.cruise_speed)
    for preset, area_model, descent_model in (("skyrisk", "jarus", "casex"), ("su2022", "jarus_no_obstacles", "su2022")):
        status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--json",
                               "--zones-preset", preset, "--critical-area-model", area_model,
                               "--descent-model", descent_model)
        assert status == 0, err
        got = json.loads(out)
        assert (got["zones_preset"], got["critical_area_model"], got["descent_model"]) == (preset, area_model, descent_model)
        table = assess(plan, v, sc, model=RiskModel(zones_preset=preset, critical_area_model=area_model,
                                                    descent_model=descent_model))
        assert [s["ground_people_per_fh"] for s in got["segments"]] == pytest.approx(
            list(table["ground_people_per_fh"]), rel=1e-12)
        assert [s["half_width_m"] for s in got["segments"]] == pytest.approx(list(table["half_width_m"]), rel=1e-12)
    # the paper's shelter factors and this project's give different people's risk on the same zones
    skyrisk = json.loads(run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--json",
                             "--zones-preset", "skyrisk")[1])
    assert skyrisk["totals"]["ground_people_per_fh"] != pytest.approx(default["totals"]["ground_people_per_fh"], rel=1e-3)


def test_assess_text_names_the_models_and_bad_choices(plan_file, capsys):
    path, _ = plan_file
    status, out, _ = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--descent-model", "casex")
    assert status == 0 and "zones preset su2022, critical area dalamagkidis, descent casex" in out
    assert "air skyrisk, joints mitre" in out
    for flag, value in (("--zones-preset", "modum"), ("--critical-area-model", "rcc"), ("--descent-model", "ode"),
                        ("--air-model", "gas"), ("--joints", "round")):
        with pytest.raises(SystemExit) as exit_:
            run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", flag, value)
        err = capsys.readouterr().err
        assert exit_.value.code == 2 and f"{flag}: invalid choice: {value!r}" in err and "Traceback" not in err
    status, _, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--vehicle",
                         "small_fixed_wing", "--descent-model", "casex")
    assert status == 2 and "ballistic descent for rotorcraft" in err


def test_a_plan_flown_on_the_ground_is_warned_about(tmp_path, capsys):
    """A skyrisk plan whose heights are all 0 (kept as written) assesses to zero risk: said on stderr."""
    from skyrisk.flightplan import FlightPlan
    from skyrisk.scenarios import get_scenario

    sc = get_scenario("synthetic-city")
    x0, y0, x1, y1 = sc.grid.bounds
    plan = FlightPlan.from_vertices([[x0 + 500, y0 + 500], [x1 - 500, y1 - 500]], sc.grid.crs, 0.0, 10.0)
    path = tmp_path / "ground.geojson"
    plan.write(path)
    status, out, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--json")
    assert status == 0 and json.loads(out)["totals"]["total_per_flight"] == 0.0
    assert "every point is on the ground" in err and "--altitude M" in err
    status, _, err = run(capsys, "assess", "--plan", path, "--scenario", "synthetic-city", "--altitude", "60")
    assert status == 0 and "on the ground" not in err
