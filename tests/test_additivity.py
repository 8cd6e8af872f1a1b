"""A plan's risk does not depend on how it is cut (issue 21; DESIGN.md, "Additivity").

On seeded random plans over the synthetic city (people, zones, roads, an airport and a TFR) and
over Norrköping's real grid with the zones of ESSP:

* cutting one straight segment into k = 2…16 collinear pieces (random cut points, the same
  speed and altitude) changes every per-flight component by at most 1e-9 relative (air, TFR,
  road vehicles) and 1e-6 (people on the ground);
* reversing a plan leaves its totals unchanged when there is no wind;
* flying a plan there and back doubles every component.

The paper's per-segment air reading (``air_model="su2022"``) is the counter-example: cut in k
pieces its per-flight air risk falls as 1/k, which :func:`test_su2022_air_falls_as_one_over_k`
keeps measured, so that the option reproduces the paper.
"""

from __future__ import annotations

import numpy as np
import pytest

from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.risk import RISK_COMPONENTS, assess, assessment_totals
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.scenarios.registry import get_scenario

TOLERANCE = {"ground_people": 1e-6, "ground_vehicles": 1e-9, "air_aircraft": 1e-9, "air_tfr": 1e-9, "total": 1e-6}
"""Largest relative change of a per-flight component under a collinear cut."""


def _scenario(name, shared_data):
    if name == "norrkoping":
        return get_scenario("norrkoping", grid_path=shared_data / "norrkoping_scb_100m.geojson")
    return get_scenario(name)


@pytest.fixture(params=["synthetic-city", "norrkoping"])
def scenario(request):
    if request.param == "norrkoping":
        return _scenario("norrkoping", request.getfixturevalue("shared_data"))
    return _scenario(request.param, None)


def _random_vertices(rng, scenario, n) -> np.ndarray:
    """n vertices inside the middle of the scenario's grid (norrkoping: near its airport)."""
    x0, y0, x1, y1 = scenario.grid.bounds
    if scenario.name == "norrkoping":  # around ESSP, so that the airport zones are crossed
        cx, cy = scenario.airports[0]["runway_restricted"].polygon.centroid.coords[0]
        x0, x1, y0, y1 = cx - 5000, cx + 5000, cy - 4000, cy + 4000
    w, h = x1 - x0, y1 - y0
    return np.column_stack([x0 + w * rng.uniform(0.2, 0.8, n), y0 + h * rng.uniform(0.2, 0.8, n)])


def _plan(xy, scenario, altitude, speeds) -> FlightPlan:
    return FlightPlan.from_vertices(xy, scenario.grid.crs, altitude, speeds)


def _cut(xy, speeds, k_segment, fractions):
    """The same polyline with segment ``k_segment`` cut at ``fractions`` of its length (collinear)."""
    a, b = xy[k_segment], xy[k_segment + 1]
    inner = a + np.asarray(fractions)[:, None] * (b - a)
    xy2 = np.vstack([xy[: k_segment + 1], inner, xy[k_segment + 1 :]])
    sp2 = list(speeds[:k_segment]) + [speeds[k_segment]] * (len(fractions) + 1) + list(speeds[k_segment + 1 :])
    return xy2, sp2


def _totals(plan, scenario, **kw):
    table = assess(plan, scenario.vehicle, scenario, model=RiskModel(**kw), allow_outside=True)
    return assessment_totals(table)


def _assert_same(a, b, tolerance, what):
    for c in RISK_COMPONENTS:
        x, y = a[f"{c}_per_flight"], b[f"{c}_per_flight"]
        scale = max(abs(x), abs(y))
        assert abs(x - y) <= tolerance[c] * scale, f"{what}: {c}_per_flight {x!r} vs {y!r}"


@pytest.mark.parametrize("seed", range(4))
def test_collinear_cuts_change_no_component(scenario, seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(2, 5))
    xy = _random_vertices(rng, scenario, n)
    speeds = list(rng.uniform(5.0, 25.0, n - 1))
    altitude = float(rng.uniform(30.0, 140.0))
    base = _totals(_plan(xy, scenario, altitude, speeds), scenario)
    assert base["total_per_flight"] > 0
    for _ in range(2):
        k_segment = int(rng.integers(0, n - 1))
        k = int(rng.integers(2, 17))
        fractions = np.sort(rng.uniform(0.0, 1.0, k - 1))
        xy2, sp2 = _cut(xy, speeds, k_segment, fractions)
        cut = _totals(_plan(xy2, scenario, altitude, sp2), scenario)
        assert cut["n_segments"] == base["n_segments"] + k - 1
        _assert_same(base, cut, TOLERANCE, f"segment {k_segment} cut in {k}")


def test_some_plans_cross_every_layer(scenario):
    """The random plans above are not vacuous: together they meet air zones, and (synthetic city) roads and TFRs."""
    seen = {c: 0.0 for c in RISK_COMPONENTS}
    for seed in range(4):
        rng = np.random.default_rng(100 + seed)
        n = int(rng.integers(2, 5))
        xy = _random_vertices(rng, scenario, n)
        speeds = list(rng.uniform(5.0, 25.0, n - 1))
        t = _totals(_plan(xy, scenario, float(rng.uniform(30.0, 140.0)), speeds), scenario)
        for c in RISK_COMPONENTS:
            seen[c] += t[f"{c}_per_flight"]
    assert seen["ground_people"] > 0 and seen["air_aircraft"] > 0
    if scenario.name == "synthetic-city":
        assert seen["ground_vehicles"] > 0 and seen["air_tfr"] > 0


@pytest.mark.parametrize("seed", range(3))
def test_reversed_plan_has_the_same_totals_without_wind(scenario, seed):
    rng = np.random.default_rng(200 + seed)
    n = int(rng.integers(2, 6))
    xy = _random_vertices(rng, scenario, n)
    speeds = list(rng.uniform(5.0, 25.0, n - 1))
    altitude = float(rng.uniform(30.0, 140.0))
    there = _totals(_plan(xy, scenario, altitude, speeds), scenario)
    back = _totals(_plan(xy[::-1], scenario, altitude, speeds[::-1]), scenario)
    # Road vehicles: the impact speed relative to the car depends on the drone's heading, and
    # reversing turns every car's relative direction around; the two directions of a two-way road
    # carry half the vehicles each, so the sum is symmetric; one-way roads are not.
    oneway = scenario.roads is not None and bool(np.any(scenario.roads["oneway"].to_numpy()))
    tol = dict(TOLERANCE, ground_vehicles=np.inf if oneway else 1e-9, total=1e-6 if not oneway else 1e-2)
    _assert_same(there, back, tol, "reversed")


@pytest.mark.parametrize("seed", range(3))
def test_there_and_back_doubles_every_component(scenario, seed):
    rng = np.random.default_rng(300 + seed)
    n = int(rng.integers(2, 5))
    xy = _random_vertices(rng, scenario, n)
    speeds = list(rng.uniform(5.0, 25.0, n - 1))
    altitude = float(rng.uniform(30.0, 140.0))
    there = _totals(_plan(xy, scenario, altitude, speeds), scenario)
    back = _totals(_plan(xy[::-1], scenario, altitude, speeds[::-1]), scenario)
    both = _totals(_plan(np.vstack([xy, xy[-2::-1]]), scenario, altitude, speeds + speeds[::-1]), scenario)
    for c in RISK_COMPONENTS:
        expected = there[f"{c}_per_flight"] + back[f"{c}_per_flight"]
        assert both[f"{c}_per_flight"] == pytest.approx(expected, rel=1e-9, abs=0.0), c


def test_su2022_air_falls_as_one_over_k(shared_data):
    """The paper's per-segment reading, kept to reproduce it: a straight 4.8 km line near ESSP cut in k."""
    s = _scenario("norrkoping", shared_data)
    centre = np.array(s.airports[0]["runway_restricted"].polygon.centroid.coords[0])
    a = centre + np.array([-3400.0, -1500.0])
    b = a + np.array([4400.0, 1900.0])
    per_flight = {}
    for model in ("skyrisk", "su2022"):
        for k in (1, 2, 4, 16):
            xy = a + np.linspace(0.0, 1.0, k + 1)[:, None] * (b - a)
            totals = _totals(_plan(xy, s, 60.0, [15.0] * k), s, air_model=model)
            per_flight[model, k] = totals["air_aircraft_per_flight"]
    for k in (2, 4, 16):
        assert per_flight["su2022", k] == pytest.approx(per_flight["su2022", 1] / k, rel=1e-6)
        assert per_flight["skyrisk", k] == pytest.approx(per_flight["skyrisk", 1], rel=1e-9)
