"""Replanning around high-risk runs: obstacles on G_σ and the Pareto hull on the risk raster.

The scenario: a 1 km × 1 km grid of 10 m cells at 100 people/km² with a 150 m × 150 m block
at 20,000 people/km² in its middle; the delivery drone's plan flies take-off → waypoint →
waypoint → landing on the straight line through the block. A segment entirely over the block
carries ≈ 7.7e-7 expected fatalities per flight hour, one over the surroundings ≈ 3.9e-9; the
threshold 5e-8 lies between, and the straight leg crossing the block (≈ 2.0e-7) is over it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString

from skyrisk.assessment import (
    COMPARISON_COLUMNS,
    Layers,
    ReplanResult,
    RiskModel,
    assess,
    assessment_totals,
    compare_replanning,
    prepare_pareto,
    replan_obstacles,
    replan_pareto,
)
from skyrisk.flightplan import FlightPlan
from skyrisk.population import PopulationGrid
from skyrisk.routing import Cancelled

EPSG = 32633
X0, Y0 = 500_000.0, 6_501_000.0
CELL = 10.0
N = 100
BLOCK = slice(43, 58)
THRESHOLD = 5e-8
VEHICLE = "delivery_drone"


def _per_cell(per_km2: float) -> float:
    return per_km2 * CELL * CELL / 1e6


def _grid(crs=EPSG) -> PopulationGrid:
    people = np.full((N, N), _per_cell(100.0))
    people[BLOCK, BLOCK] = _per_cell(20_000.0)
    return PopulationGrid(people, X0, Y0, CELL, crs)


def _local(x, y):
    """World coordinates of a point (x east, y south) metres from the grid's top-left corner."""
    return [X0 + x, Y0 - y]


def _plan() -> FlightPlan:
    xy = np.array([_local(100, 500), _local(200, 500), _local(800, 500), _local(900, 500)])
    return FlightPlan.from_vertices(xy, EPSG, 50.0, 6.5, name="through the block")


@pytest.fixture(scope="module")
def scenario():
    return _grid(), _plan()


@pytest.fixture(scope="module")
def obstacles_result(scenario):
    grid, plan = scenario
    return replan_obstacles(plan, VEHICLE, THRESHOLD, grid, max_iterations=5)


@pytest.fixture(scope="module")
def pareto_result(scenario):
    grid, plan = scenario
    return replan_pareto(plan, VEHICLE, THRESHOLD, grid, search="hull")


@pytest.fixture(scope="module")
def budget_result(scenario):
    grid, plan = scenario
    return replan_pareto(plan, VEHICLE, THRESHOLD, grid)


def _same_point(p, q):
    return (p.lon, p.lat, p.alt) == (q.lon, q.lat, q.alt)


def _under(result):
    return bool((result.table["total_per_fh"].to_numpy() <= THRESHOLD).all())


# --- the scenario -------------------------------------------------------------------------------


def test_scenario_puts_the_threshold_between_block_and_surroundings(scenario):
    grid, plan = scenario
    table = assess(plan, VEHICLE, grid, threshold=THRESHOLD)
    assert table["over_threshold"].tolist() == [False, True, False]
    inside = FlightPlan.from_vertices(np.array([_local(460, 500), _local(540, 500)]), EPSG, 50.0, 6.5)
    outside = FlightPlan.from_vertices(np.array([_local(100, 100), _local(300, 100)]), EPSG, 50.0, 6.5)
    block_risk = float(assess(inside, VEHICLE, grid)["total_per_fh"].iloc[0])
    around_risk = float(assess(outside, VEHICLE, grid)["total_per_fh"].iloc[0])
    assert around_risk < THRESHOLD < block_risk
    assert block_risk / around_risk == pytest.approx(200.0, rel=1e-6)


# --- obstacles ----------------------------------------------------------------------------------


def test_obstacles_converge_under_the_threshold(obstacles_result):
    r = obstacles_result
    assert isinstance(r, ReplanResult) and r.method == "obstacles"
    assert r.converged
    assert 1 <= r.iterations <= 5
    assert r.reason.startswith("converged")
    assert _under(r)
    assert r.totals["segments_over_threshold"] == 0
    assert r.max_segment_per_fh <= THRESHOLD
    assert len(r.history) == r.iterations + 1
    assert r.history[0]["segments_over_threshold"] == 1
    assert r.history[-1]["max_segment_per_fh"] == pytest.approx(r.max_segment_per_fh)


def test_obstacles_keep_start_end_and_breakpoints(scenario, obstacles_result):
    _, plan = scenario
    new = obstacles_result.plan
    assert _same_point(new.takeoff, plan.takeoff)
    assert _same_point(new.landing, plan.landing)
    # The run is segment 1; its breakpoints are the two waypoints, kept as they are.
    assert _same_point(new.points[1], plan.points[1])
    assert _same_point(new.points[-2], plan.points[-2])
    assert new.n_segments > plan.n_segments
    assert new.length_m > plan.length_m
    assert not new.is_timed
    assert all(p.alt == 50.0 for p in new.points)


def test_obstacles_track_avoids_every_circle(scenario, obstacles_result):
    grid, _ = scenario
    r = obstacles_result
    assert r.obstacles
    track = LineString(r.plan.to_metric(grid.crs).xy)
    centre = np.array(_local(500, 500))
    first = r.obstacles[0]
    # The first circle sits at the run's midpoint, the block's centre, and covers the block.
    assert math.dist(first.centroid.coords[0], centre) < 1e-6
    assert first.buffer(1e-6).contains(first.centroid.buffer(75.0 * math.sqrt(2)))
    for circle in r.obstacles:
        assert not track.intersects(circle)
    run = r.details["iterations"][0]["runs"][0]
    assert run["segments"] == (1, 1) and run["breakpoints"] == (1, 2)


def test_obstacles_build_g_sigma_once_and_add_the_circles_to_it(scenario, monkeypatch):
    """G_σ's people do not depend on the circles: one build per replanning, and per iteration
    one graph with that iteration's circles added; the same plan as building each from scratch."""
    import skyrisk.assessment.obstacles
    import skyrisk.routing.graph

    grid, plan = scenario
    builds, added = [], []
    real_build, real_add = skyrisk.assessment.obstacles.build_graph, skyrisk.routing.graph.Graph.with_no_fly
    monkeypatch.setattr(skyrisk.assessment.obstacles, "build_graph", lambda *a, **k: builds.append(a) or real_build(*a, **k))
    monkeypatch.setattr(skyrisk.routing.graph.Graph, "with_no_fly", lambda g, m: added.append(m) or real_add(g, m))
    fast = replan_obstacles(plan, VEHICLE, THRESHOLD, grid, max_iterations=5, obstacle_scale=0.1)
    assert fast.converged and fast.iterations == 3
    assert len(builds) == 1
    assert len(added) == fast.iterations
    # The oracle: every graph built from scratch with all the circles as no-fly cells.
    monkeypatch.setattr(
        skyrisk.routing.graph.Graph, "with_no_fly",
        lambda g, m: real_build(g.grid, g.r, g.sigma, no_fly=m | g.no_fly, no_fly_mode=g.no_fly_mode),
    )
    slow = replan_obstacles(plan, VEHICLE, THRESHOLD, grid, max_iterations=5, obstacle_scale=0.1)
    assert [(p.lon, p.lat, p.alt) for p in fast.plan.points] == [(p.lon, p.lat, p.alt) for p in slow.plan.points]
    assert fast.details["iterations"] == slow.details["iterations"]
    for circle in fast.obstacles:
        assert not LineString(fast.plan.to_metric(grid.crs).xy).intersects(circle)


def test_obstacles_with_an_impossible_threshold_stop_at_max_iterations(scenario):
    grid, plan = scenario
    r = replan_obstacles(plan, VEHICLE, 1e-10, grid, max_iterations=2)
    assert not r.converged
    assert r.iterations == 2
    # The reason says it did not converge, why, and what is left over the threshold.
    assert r.reason.startswith("not converged: max_iterations (2) reached; ")
    over = int(r.table["over_threshold"].sum())
    assert over > 0 and f"{over} of {len(r.table)} segments still over the threshold 1e-10 per flight hour" in r.reason
    assert f"the largest at {r.max_segment_per_fh:.3g}" in r.reason
    assert f"people on the ground in {over}" in r.reason  # a grid alone: all of it
    assert f"from {plan.length_m:,.0f} m to {r.length_m:,.0f} m" in r.reason
    assert len(r.history) == 3
    assert _same_point(r.plan.takeoff, plan.takeoff) and _same_point(r.plan.landing, plan.landing)


def test_obstacles_never_claim_convergence_they_do_not_have(scenario):
    grid, plan = scenario
    r = replan_obstacles(plan, VEHICLE, 1e-10, grid, max_iterations=10)
    assert not r.converged
    assert r.iterations <= 10
    assert r.reason.startswith(("not converged: max_iterations", "not converged: stalled"))


def _assert_returns_the_best_iteration(r, plan):
    best = min(h["max_segment_per_fh"] for h in r.history)
    k = r.details["returned_iteration"]
    assert r.history[k]["max_segment_per_fh"] == best == r.max_segment_per_fh
    assert r.totals["length_m"] == pytest.approx(r.history[k]["length_m"], rel=1e-12)
    if k == 0:
        assert r.plan is plan
    if k != r.iterations:
        assert f"returned the plan of iteration {k}" in r.reason


def test_a_replanning_that_does_not_converge_returns_its_best_iteration(scenario):
    grid, plan = scenario
    r = replan_obstacles(plan, VEHICLE, 1e-10, grid, max_iterations=3)
    assert not r.converged
    _assert_returns_the_best_iteration(r, plan)


def test_detours_that_make_the_demo_city_worse_return_the_original_plan():
    # The dashboard's default city at the default threshold: detours through the dense districts
    # and across roads raise the largest segment risk (3.96e-7 → 7.8e-7 after 10 iterations), so
    # the best plan the obstacle method saw is the original one.
    from skyrisk.assessment import DEFAULT_THRESHOLD_PER_FH
    from skyrisk.scenarios import default_scenario

    city = default_scenario()
    plan = FlightPlan.from_vertices(np.array([city.start, city.goal]), city.grid.crs, 50.0, 6.5)
    layers = city.assess_layers()
    r = replan_obstacles(plan, VEHICLE, DEFAULT_THRESHOLD_PER_FH, layers.pop("grid"), **layers, sigma=65.0)
    assert not r.converged and r.iterations > 0
    _assert_returns_the_best_iteration(r, plan)
    assert r.details["returned_iteration"] < r.iterations
    assert max(h["max_segment_per_fh"] for h in r.history) > r.max_segment_per_fh


def test_a_plan_already_under_the_threshold_is_returned_as_it_is(scenario):
    grid, plan = scenario
    for fn in (replan_obstacles, replan_pareto):
        r = fn(plan, VEHICLE, 1e-6, grid)
        assert r.converged and r.iterations == 0
        assert r.plan is plan
        assert "already" in r.reason


# --- Pareto -------------------------------------------------------------------------------------


def test_pareto_converges_with_the_shortest_feasible_hull_route(scenario, pareto_result):
    _, plan = scenario
    r = pareto_result
    assert r.method == "pareto"
    assert r.converged and r.iterations == 1
    assert _under(r)
    assert _same_point(r.plan.takeoff, plan.takeoff)
    assert _same_point(r.plan.landing, plan.landing)
    run = r.details["runs"][0]
    assert run["breakpoints"] == (1, 2)
    chosen = run["chosen"]
    candidates = run["candidates"]
    assert candidates[chosen]["feasible"]
    assert not any(c["feasible"] for c in candidates[:chosen])  # every shorter hull route is over
    # The straight leg is the hull's shortest route, and it is over the threshold.
    assert not candidates[0]["feasible"]


def test_pareto_with_an_impossible_threshold_takes_the_least_risk_route_and_says_so(scenario):
    grid, plan = scenario
    r = replan_pareto(plan, VEHICLE, 1e-10, grid, search="hull")
    assert not r.converged
    assert "least-risk" in r.reason and "not converged" in r.reason
    run = r.details["runs"][0]
    risks = [c["total_per_flight"] for c in run["candidates"]]
    assert run["chosen"] == int(np.argmin(risks))


# --- comparison ---------------------------------------------------------------------------------


def test_compare_replanning(scenario):
    grid, plan = scenario
    frame, results = compare_replanning(plan, VEHICLE, THRESHOLD, grid, obstacle_options={"max_iterations": 5},
                                        return_results=True)
    assert list(frame.index) == ["original", "obstacles", "pareto"]
    assert tuple(frame.columns) == COMPARISON_COLUMNS
    assert not frame.loc["original", "converged"]
    for method in ("obstacles", "pareto"):
        assert frame.loc[method, "converged"]
        assert frame.loc[method, "max_segment_per_fh"] <= THRESHOLD
        assert frame.loc[method, "segments_over_threshold"] == 0
        assert frame.loc[method, "length_m"] > frame.loc["original", "length_m"]
        assert frame.loc[method, "length_m"] == pytest.approx(results[method].length_m)
    # Both under the threshold; on this scenario the Pareto route hugs the block, while the
    # obstacle circle (sized by the run's risk/threshold) is wider than the block: the Pareto
    # plan is the shorter one for the same threshold.
    assert frame.loc["pareto", "length_m"] < frame.loc["obstacles", "length_m"]
    assert frame.attrs["shorter"] == "pareto"
    assert frame.attrs["threshold_per_fh"] == THRESHOLD
    row = frame.loc["pareto"]
    assert row["total_per_fh"] == pytest.approx(row["total_per_flight"] / (row["duration_s"] / 3600.0))


# --- arguments ----------------------------------------------------------------------------------


def test_local_frame_grid_needs_epsg(scenario):
    _, plan = scenario
    local = _grid(crs=None)
    with pytest.raises(ValueError, match="epsg is required"):
        replan_obstacles(plan, VEHICLE, THRESHOLD, local)
    r = replan_obstacles(plan, VEHICLE, THRESHOLD, local, epsg=EPSG, max_iterations=5)
    assert r.converged


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"threshold": -1.0}, "threshold"),
        ({"threshold": float("nan")}, "threshold"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"max_iterations": 2.5}, "max_iterations"),
        ({"obstacle_scale": 0.0}, "obstacle_scale"),
        ({"no_fly_mode": "near"}, "no_fly_mode"),
        ({"sigma": 5.0}, "sigma"),
        ({"altitude": 0.0}, "altitude"),
        ({"speed": -3.0}, "speed"),
        ({"wind_speed": -1.0}, "wind_speed"),
        ({"vehicle": "zeppelin"}, "vehicle"),
        ({"grid": None}, "grid"),
        ({"epsg": 3006}, "epsg"),
        ({"assess_options": {"grid": None}}, "assess_options"),
        ({"smooth": "yes"}, "smooth"),
        ({"progress": 3}, "progress"),
    ],
)
def test_bad_arguments_name_themselves(scenario, kwargs, match):
    grid, plan = scenario
    args = {"plan": plan, "vehicle": VEHICLE, "threshold": THRESHOLD, "grid": grid}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        replan_obstacles(**args)


def test_bad_plan_and_options(scenario):
    grid, plan = scenario
    with pytest.raises(ValueError, match="plan"):
        replan_pareto("plan.geojson", VEHICLE, THRESHOLD, grid)
    with pytest.raises(ValueError, match="max_candidates"):
        replan_pareto(plan, VEHICLE, THRESHOLD, grid, max_candidates=0)
    with pytest.raises(ValueError, match="obstacle_options"):
        compare_replanning(plan, VEHICLE, THRESHOLD, grid, obstacle_options=[1])


def test_progress_is_reported_and_can_cancel(scenario):
    grid, plan = scenario
    seen = []
    replan_obstacles(plan, VEHICLE, THRESHOLD, grid, progress=lambda f, m: seen.append((f, m)) and False)
    assert seen and all(f is None or 0.0 <= f <= 1.0 for f, _ in seen)
    with pytest.raises(Cancelled):
        replan_obstacles(plan, VEHICLE, THRESHOLD, grid, progress=lambda f, m: True)
    with pytest.raises(Cancelled):
        replan_pareto(plan, VEHICLE, THRESHOLD, grid, progress=lambda f, m: True)


# --- the budget search (replan_pareto's default) ------------------------------------------------


def test_budget_search_converges_under_the_threshold(scenario, budget_result):
    _, plan = scenario
    r = budget_result
    assert r.method == "pareto" and r.details["search"] == "budget"
    assert r.converged and r.iterations == 1 and r.reason.startswith("converged")
    assert _under(r) and r.totals["segments_over_threshold"] == 0
    # Its own table is skyrisk.assessment.risk.assess of the plan it returns.
    again = assess(r.plan, VEHICLE, scenario[0], threshold=THRESHOLD)
    assert np.allclose(again["total_per_fh"].to_numpy(), r.table["total_per_fh"].to_numpy(), rtol=1e-12, atol=0)
    assert _same_point(r.plan.takeoff, plan.takeoff) and _same_point(r.plan.landing, plan.landing)
    assert _same_point(r.plan.points[1], plan.points[1]) and _same_point(r.plan.points[-2], plan.points[-2])
    run = r.details["runs"][0]
    assert run["candidates"][run["chosen"]]["feasible"]
    # Around the block, not through it: no vertex of the detour inside it.
    xy = r.plan.to_metric(EPSG).xy
    inside = ((xy[:, 0] > X0 + 430) & (xy[:, 0] < X0 + 580) & (Y0 - xy[:, 1] > 430) & (Y0 - xy[:, 1] < 580))
    assert not inside.any()


def test_budget_search_caches_rasters_and_graph(scenario):
    grid, plan = scenario
    first = replan_pareto(plan, VEHICLE, THRESHOLD, grid, altitude=60.0)
    second = replan_pareto(plan, VEHICLE, THRESHOLD, grid, altitude=60.0)
    assert second.details["raster_cached"] and second.details["graph_cached"]
    assert np.array_equal(first.plan.to_metric(EPSG).xy, second.plan.to_metric(EPSG).xy)
    other = replan_pareto(plan, VEHICLE, THRESHOLD, grid, altitude=55.0)  # other inputs: built again
    assert not other.details["raster_cached"]
    assert prepare_pareto(grid, VEHICLE, altitude=55.0)  # what the last call cached
    assert not prepare_pareto(grid, VEHICLE, altitude=70.0)
    assert replan_pareto(plan, VEHICLE, THRESHOLD, grid, altitude=70.0).details["raster_cached"]


def test_budget_path_is_the_pruned_weighted_dijkstra():
    """_budget_path against networkx's Dijkstra on the same pruned graph (seeded small grid)."""
    import networkx as nx

    from skyrisk.assessment.pareto_replan import _budget_path, _edge_rates
    from skyrisk.routing import build_graph

    rng = np.random.default_rng(7)
    people = rng.gamma(0.6, 2e-10, size=(24, 30))
    people[8:16, 10:18] *= 40.0  # a hot block
    g = PopulationGrid(people, X0, Y0, CELL, EPSG)
    graph = build_graph(g, 15.0, 3 * CELL)
    speed = 6.5
    rates = _edge_rates(graph, speed)
    finite = rates[np.isfinite(rates)]
    cap = float(np.quantile(finite, 0.7))  # prunes the hot block's edges and some others
    assert (finite > cap).sum() > 100
    mu = 1.0 / cap  # risk_weight 1: an edge at the cap's rate costs twice its length
    a, b = (X0 + 25.0, Y0 - 115.0), (X0 + 285.0, Y0 - 125.0)
    path = _budget_path(graph, rates, cap, a, b, 1.0 * 3600.0 * speed / cap)

    nrows, ncols = g.shape
    G = nx.DiGraph()
    for i in range(nrows):
        for j in range(ncols):
            for k, (di, dj) in enumerate(graph.offsets):
                w = graph.weights[i, j, k]
                if np.isfinite(w) and rates[i, j, k] <= cap:
                    G.add_edge(i * ncols + j, (i + di) * ncols + (j + dj),
                               cost=graph.lengths[k] + mu * 3600.0 * speed * w)
    s, t = graph.snap(*a)[0], graph.snap(*b)[0]
    expected = nx.dijkstra_path_length(G, s, t, weight="cost")
    got = sum(G[u][v]["cost"] for u, v in zip(path[:-1], path[1:]))
    assert path[0] == s and path[-1] == t
    assert got == pytest.approx(expected, rel=1e-9)
    # Every edge it uses is under the cap.
    assert all(G.has_edge(u, v) for u, v in zip(path[:-1], path[1:]))


def test_vehicle_raster_bounds_the_assessed_vehicle_risk():
    """Summed over a segment's rectangle, the raster is the assessment's vehicle risk per flight
    for a drone flying against one-way traffic (the largest impact speed), and above it otherwise."""
    from skyrisk.assessment import vehicle_raster
    from skyrisk.exposure import edge_weights
    from skyrisk.models import make_roads

    grid = _grid()
    y = Y0 - 505.0
    road = make_roads([LineString([(X0 + 50.0, y), (X0 + 950.0, y)])], "primary", width=60.0, oneway=True, crs=EPSG)
    raster = vehicle_raster(grid, road, VEHICLE, 50.0, speed=6.5)
    assert raster.shape == grid.shape and (raster >= 0).all() and raster.sum() > 0
    assert not raster[:40].any() and not raster[60:].any()  # only the road's cells
    for start, end, relation in (((X0 + 800.0, y), (X0 + 300.0, y), "equal"),  # against the traffic
                                 ((X0 + 300.0, y), (X0 + 800.0, y), "above")):  # with it
        plan = FlightPlan.from_vertices(np.array([start, end]), EPSG, 50.0, 6.5)
        assessed = float(assess(plan, VEHICLE, Layers(grid, roads=road))["ground_vehicles_per_flight"].iloc[0])
        summed = float(edge_weights(grid.with_people(raster), np.array([start, end]), 21.44374652271948).sum())
        if relation == "equal":
            assert summed == pytest.approx(assessed, rel=0.02)
        else:
            assert summed > 1.05 * assessed
    assert not vehicle_raster(grid, None, VEHICLE, 50.0).any()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"search": "exhaustive"}, "search must be one of 'budget', 'hull'"),
        ({"assess_options": {"fatality_modle": "dalamagkidis"}}, "assess_options: unknown option.*'fatality_modle'"),
        ({"budget_fractions": (0.5, 0.7)}, "budget_fractions"),
        ({"budget_fractions": (1.5,)}, "budget_fractions"),
        ({"risk_weights": (-1.0,)}, "risk_weights"),
        ({"risk_weights": ()}, "risk_weights"),
    ],
)
def test_budget_bad_arguments_name_themselves(scenario, kwargs, match):
    grid, plan = scenario
    with pytest.raises(ValueError, match=match):
        replan_pareto(plan, VEHICLE, THRESHOLD, grid, **kwargs)


# --- the dashboard's default scenario (issue 12: the demo's replan button) ---------------------


@pytest.fixture(scope="module")
def default_replan():
    """What pressing "replan" does on the default scenario, called as dashboard/state.py calls it."""
    from skyrisk.assessment import DEFAULT_THRESHOLD_PER_FH
    from skyrisk.models import get_vehicle
    from skyrisk.scenarios import default_scenario

    sc = default_scenario()
    vehicle = get_vehicle(sc.vehicle)
    plan = FlightPlan.from_vertices(np.array([sc.start, sc.goal], dtype=float), sc.grid.crs, 50.0,
                                    vehicle.cruise_speed, vehicle=sc.vehicle)
    layers = {k: getattr(sc, k, None) for k in ("zones", "roads", "airports", "tfrs")}
    layers["zones"] = sc.zones_for("su2022")
    kw = dict(layers, wind_speed=0.0, wind_from=0.0, altitude=50.0, speed=vehicle.cruise_speed, sigma=sc.sigma,
              assess_options={"critical_area_model": "dalamagkidis"})
    return sc, plan, kw, replan_pareto(plan, sc.vehicle, DEFAULT_THRESHOLD_PER_FH, sc.grid, **kw)


def test_default_scenario_replan_converges_with_pareto(default_replan):
    from skyrisk.assessment import DEFAULT_THRESHOLD_PER_FH

    sc, plan, kw, r = default_replan
    assert r.history[0]["segments_over_threshold"] >= 1  # the straight line is over
    assert r.converged and r.reason.startswith("converged"), r.reason
    # Re-assessed independently: every segment at or under the threshold.
    table = assess(r.plan, sc.vehicle, Layers(sc.grid, **{k: kw[k] for k in ("zones", "roads", "airports", "tfrs")}),
                   threshold=DEFAULT_THRESHOLD_PER_FH, model=RiskModel(critical_area_model="dalamagkidis"))
    assert (table["total_per_fh"].to_numpy() <= DEFAULT_THRESHOLD_PER_FH).all()
    assert not table["over_threshold"].any()
    assert float(table["outside_fraction"].max()) == 0.0  # the border ring keeps it on the data
    assert _same_point(r.plan.takeoff, plan.takeoff) and _same_point(r.plan.landing, plan.landing)
    assert plan.length_m < r.length_m < 1.5 * plan.length_m
    # Nothing is gained by cutting a segment: joining the replanned plan's collinear vertices (a
    # breakpoint where a replaced section continues straight on) leaves every component as it is.
    xy = np.asarray(r.plan.to_metric(epsg=sc.grid.crs).xy, dtype=float)
    d1, d2 = xy[1:-1] - xy[:-2], xy[2:] - xy[1:-1]
    cross = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    dot = (d1 * d2).sum(axis=1)
    straight = (cross <= 1e-6 * np.hypot(*d1.T) * np.hypot(*d2.T)) & (dot > 0)
    assert len(set(r.plan.speeds)) == 1
    joined = FlightPlan.from_vertices(np.vstack([xy[:1], xy[1:-1][~straight], xy[-1:]]), sc.grid.crs, 50.0,
                                      r.plan.speeds[0])
    layers = Layers(sc.grid, **{k: kw[k] for k in ("zones", "roads", "airports", "tfrs")})
    before = assessment_totals(assess(r.plan, sc.vehicle, layers))
    after = assessment_totals(assess(joined, sc.vehicle, layers))
    for c in ("ground_people", "ground_vehicles", "air_aircraft", "air_tfr"):
        assert after[f"{c}_per_flight"] == pytest.approx(before[f"{c}_per_flight"], rel=1e-6), c


def test_prepare_in_background_then_replan_waits_for_it(scenario):
    import skyrisk.assessment.pareto_replan as replan_module

    grid, plan = scenario
    replan_module._RASTERS.clear()
    replan_module._GRAPHS.clear()
    thread = prepare_pareto(grid, VEHICLE, altitude=45.0, background=True)
    r = replan_pareto(plan, VEHICLE, THRESHOLD, grid, altitude=45.0)  # waits rather than builds twice
    thread.join(60)
    assert not thread.is_alive() and r.converged
    assert prepare_pareto(grid, VEHICLE, altitude=45.0)


def test_one_entry_cache_makes_a_key_once_across_threads():
    import threading as th

    from skyrisk.assessment.pareto_replan import _OneEntry

    cache, calls, gate = _OneEntry(), [], th.Event()

    def make():
        calls.append(1)
        gate.wait(5)
        return object()

    grid = object()
    out = []
    workers = [th.Thread(target=lambda: out.append(cache.get((grid, 1.0), make))) for _ in range(3)]
    for w in workers:
        w.start()
    gate.set()
    for w in workers:
        w.join(10)
    assert len(calls) == 1 and len({id(v) for v, _ in out}) == 1
    assert sorted(hit for _, hit in out) == [False, True, True]
    assert cache.get((grid, 1.0), make)[1] and not cache.get((object(), 1.0), make)[1]
