"""Issue 24 without a browser: fresh state, the replanning's words and offers, the tooltips, the
keyboard's route list and where a click puts its vertex."""

from __future__ import annotations

import numpy as np
import pytest

from skyrisk.dashboard.app import Dashboard
from skyrisk.dashboard.path_edit import insert_vertex, insertion_index
from skyrisk.dashboard.risk_view import REPLAN_METHOD_TOOLTIPS, RiskView
from skyrisk.dashboard.route_list import RouteListView
from skyrisk.dashboard.state import REFINED, AppState
from skyrisk.scenarios import Scenario

from .test_dashboard import TIMEOUT, computed

# --- fresh state ------------------------------------------------------------------------------


def test_an_error_clears_once_its_input_is_fixed(small_city):
    d = Dashboard(small_city)
    d.risk_view.threshold.value = "lots"
    assert d.state.message_level == "error" and "threshold must be a number" in d.state.message
    d.risk_view.threshold.value = "2e-7"
    assert d.state.threshold == 2e-7 and d.state.message == ""
    assert "skyrisk-message-text" not in d.message_view.html.value
    # An error the change itself causes is shown, not cleared.
    d.state.path = [[-1e7, -1e7], [-1e7 + 10, -1e7]]
    d.state.r = 30.0
    assert d.state.compute_frontier() is None and d.state.message_level == "error"
    message = d.state.message
    d.state.r_mode = "manual"  # not a change: the error stays
    assert d.state.message == message


def test_progress_and_frontier_clear_with_their_inputs(small_city):
    s = computed(AppState(small_city))
    assert s.progress == 1.0
    s.r = s.r + 5.0
    assert s.frontier is None and s.progress == 0.0 and s.progress_message == ""
    computed(s)
    s.path = s.path[:1] + [[s.path[0][0] + 30.0, s.path[0][1] - 30.0]] + s.path[1:]  # a bend: the same ends
    assert s.frontier is not None
    s.path = [s.path[0], [s.path[-1][0] - 100.0, s.path[-1][1] + 100.0]]  # another goal: redrawn
    assert s.frontier is None and s.progress == 0.0
    computed(s)
    s.path = []  # cleared
    assert s.frontier is None


def test_a_scenario_switch_keeps_the_r_mode(small_city):
    from skyrisk.models.impact import impact_radius

    s = AppState(small_city)
    s.r_mode = "vehicle"
    s.load_scenario(small_city)
    assert s.r_mode == "vehicle"
    assert s.r == pytest.approx(impact_radius(s.vehicle, s.altitude, wind_speed=s.wind_speed, rule=s.impact_rule))
    s.r_mode = "manual"
    s.load_scenario(small_city)
    assert s.r_mode == "manual" and s.r == small_city.r


# --- tooltips and names -------------------------------------------------------------------------


def test_each_replan_method_shows_its_own_tooltip(small_city):
    view = RiskView(AppState(small_city))
    shown = dict(zip([v for _, v in view.method.options], view.method.tooltips))
    assert shown == REPLAN_METHOD_TOOLTIPS
    assert "Pareto hull" in shown["pareto"] and "replan_pareto" in shown["pareto"]
    assert "circles" in shown["obstacles"] and "replan_obstacles" in shown["obstacles"]
    assert view.method.description  # an accessible name for the group


# --- the keyboard's route list --------------------------------------------------------------------


def test_the_route_list_selects_as_a_click_on_the_plot_does(small_city):
    s = AppState(small_city)
    view = RouteListView(s)
    assert view.widget.options == () and view.widget.disabled and view.widget.description == "routes"
    computed(s)
    n = len(s.frontier.routes)
    assert [v for _, v in view.widget.options] == list(range(n)) and not view.widget.disabled
    assert all(label.startswith(f"route {k}: ") for label, k in view.widget.options)
    view.widget.value = n - 1  # an arrow key moves the list box's value
    assert s.selected_route == n - 1 and s.selected_exposure["index"] == n - 1
    s.selected_route = 0  # a click on the plot
    assert view.widget.value == 0
    s.r = s.r + 5.0  # the frontier goes: so do its routes
    assert view.widget.options == () and view.widget.value is None


# --- replanning: plain words and the off-grid offer ---------------------------------------------------


@pytest.fixture(scope="module")
def edge() -> Scenario:
    """600 m × 600 m of 10 m cells (SWEREF99 TM), a dense block by its east edge."""
    from skyrisk.population import PopulationGrid

    people = np.full((60, 60), 0.05)
    people[20:40, 40:60] = 2.0
    grid = PopulationGrid(people, 500_000.0, 6_500_000.0, 10.0, 3006)
    return Scenario("edge", "a dense block by the grid's east edge", grid, (500_050.0, 6_499_700.0),
                    (500_550.0, 6_499_700.0), 40.0, 40.0)


def test_a_path_beyond_the_data_is_offered_a_replan_counting_the_outside_as_unknown(edge):
    d = Dashboard(edge)
    s = d.state
    s.path = [[500_300.0, 6_499_700.0], [500_900.0, 6_499_700.0]]  # half of it east of the grid
    assert s.wait_risk(TIMEOUT) and s.risk_table is not None  # assessed (the outside counts nobody)
    s.threshold = max(1e-12, s.risk_totals["max_segment_per_fh"] / 10)
    thread = s.replan()
    assert thread is not None, s.message
    thread.join(TIMEOUT)
    assert s.replan_result is None and s.replan_outside_offer
    assert s.message_level == "info" and "replan anyway" in s.message and "allow_outside" not in s.message
    button = d.risk_view.outside_button
    assert button.layout.display == "" and button.description == "replan anyway" and button.tooltip
    button.click()
    assert s.wait_replan(TIMEOUT)
    with s.lock:  # the job clears replan_busy under the lock just after its thread is done
        assert not s.replan_busy
    assert s.replan_result is not None, s.message
    assert not s.replan_outside_offer and button.layout.display == "none"
    summary = d.risk_view.summary.value
    assert "skyrisk-replan-summary-text" in summary and "details" in summary
    if not s.replan_result.converged:
        assert "cannot be met everywhere" in summary and "data-segment" in summary
    s.threshold = s.threshold * 2  # an input of the plan changed: the result and the offer go
    assert s.replan_result is None and d.risk_view.summary.value == ""


# --- where a click puts its vertex ----------------------------------------------------------------


def _oracle_indices(path, point) -> set[int]:
    """The same rule by shapely: into a nearest segment (any of those equally near, as where the
    nearest point is a vertex two segments share), its ends by projection."""
    from shapely.geometry import LineString, Point

    p = Point(point)
    segments = [LineString([path[k], path[k + 1]]) for k in range(len(path) - 1)]
    d = [seg.distance(p) for seg in segments]
    out = set()
    for k in (j for j in range(len(d)) if d[j] <= min(d) * (1 + 1e-9) + 1e-9):
        along = segments[k].project(p)
        if k == len(segments) - 1 and along >= segments[k].length * (1 - 1e-12):
            out.add(len(path))
        elif k == 0 and along <= segments[k].length * 1e-12:
            out.add(0)
        else:
            out.add(k + 1)
    return out


@pytest.mark.parametrize("seed", range(20))
def test_a_click_goes_into_the_nearest_segment(seed):
    rng = np.random.default_rng(seed)
    path = rng.uniform(0, 1000, (int(rng.integers(2, 9)), 2)).round(1).tolist()
    for point in rng.uniform(-200, 1200, (50, 2)).round(1).tolist():
        k = insertion_index(path, point)
        assert k in _oracle_indices(path, point)
        out = insert_vertex(path, point)
        assert out[k] == point and out[:k] + out[k + 1:] == path


def test_a_click_extends_a_short_path():
    assert insert_vertex([], [1.0, 2.0]) == [[1.0, 2.0]]
    assert insert_vertex([[0.0, 0.0]], [1.0, 2.0]) == [[0.0, 0.0], [1.0, 2.0]]
    assert insert_vertex([[0.0, 0.0], [10.0, 0.0]], [15.0, 1.0])[-1] == [15.0, 1.0]  # beyond the goal
    assert insert_vertex([[0.0, 0.0], [10.0, 0.0]], [5.0, 3.0])[1] == [5.0, 3.0]  # beside the segment


def test_exact_around_the_route_shows_its_progress_beside_its_button(small_city):
    d = Dashboard(small_city)
    s = computed(d.state)
    s.selected_route = len(s.frontier.routes) // 2
    shown = []
    d.controls_view.refine_status.observe(lambda change: shown.append(change["new"]), "value")
    d.controls_view.refine.click()
    assert s.wait(TIMEOUT)
    with s.lock:
        assert not s.busy
    assert s.frontier is not None and s.frontier.method == REFINED, s.message
    assert any("⏳" in v for v in shown), shown  # while it ran
    assert d.controls_view.refine_status.value == ""  # and gone once done
