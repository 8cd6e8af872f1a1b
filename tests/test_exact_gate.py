"""Issue 24: "exact" only where an estimate says it fits. The panel's exact search stops within
seconds when its own early reports put it far beyond the label guard, and shows the lower hull
with what to do instead; searches that fit run to the end."""

from __future__ import annotations

import pytest

from skyrisk.dashboard.compute import LocalCompute
from skyrisk.dashboard.exact_gate import ESTIMATE_AFTER, ESTIMATE_MARGIN, ExactGate, ExactOutOfReach, labels_in_progress
from skyrisk.dashboard.jobs import MAX_LABELS
from skyrisk.dashboard.state import AppState
from skyrisk.routing import build_graph, exact_frontier
from skyrisk.scenarios import get_scenario

TIMEOUT = 300


def test_the_label_count_is_read_from_the_search_s_own_reports(small_city):
    sc = small_city
    texts = []
    found = exact_frontier(build_graph(sc.grid, sc.r, sc.sigma), sc.start, sc.goal,
                           progress=lambda f, t: texts.append((f, t)) and False)
    counts = [labels_in_progress(t) for _, t in texts]
    assert counts[-1] == found.stats["labels"] and texts[-1][0] == 1.0
    assert labels_in_progress("exact frontier: lower hull of 12 routes done") is None
    assert labels_in_progress("exact frontier: 3 routes, 1,234,567 labels (75 MiB of 2 GiB)") == 1_234_567


def test_the_gate_by_hand():
    seen = []
    gate = ExactGate(6_000_000, lambda f, t: seen.append(f) or f > 0.9)
    # Too few labels to judge: passed on, whatever the fraction.
    assert gate(0.0, f"exact frontier: 1 routes, {ESTIMATE_AFTER - 1:,} labels") is False
    # The demo's first report (1.91 M labels at 1.7 %: 112 M estimated) stops it …
    with pytest.raises(ExactOutOfReach) as stopped:
        gate(0.0171, "exact frontier: 50 routes, 1,910,212 labels (117 MiB of 366 MiB)")
    assert stopped.value.estimate == pytest.approx(1_910_212 / 0.0171)
    assert "too large to compute here" in stopped.value.words and "labels" not in stopped.value.words
    # … and so does its first report by people first (1.67 M labels at 9.8 %: 17 M, beyond two guards) …
    with pytest.raises(ExactOutOfReach):
        gate(0.098, "exact frontier: 120 routes, 1,670,000 labels")
    # … B2's (1.30 M labels at 13.1 %: 9.9 M, under two guards) runs on, and so does a finished one.
    assert gate(0.131, "exact frontier: 300 routes, 1,296,283 labels") is False
    assert gate(1.0, "exact frontier: 1,395 routes, 4,936,082 labels") is True  # progress's answer passed on
    assert seen == [0.0, 0.131, 1.0]
    # The boundary: exactly the margin runs on, just beyond stops.
    edge = ESTIMATE_MARGIN * 6_000_000
    assert gate(1_000_000 / edge, "1,000,000 labels") is False
    with pytest.raises(ExactOutOfReach):
        gate(1_000_000 / edge * 0.99, "1,000,000 labels")
    with pytest.raises(ExactOutOfReach):  # a front that has not moved
        gate(0.0, "1,000,000 labels")


@pytest.mark.slow
def test_exact_on_the_demo_city_stops_early_and_shows_the_hull_with_advice():
    s = AppState(compute=LocalCompute(), method="exact")
    s.compute_frontier().join(TIMEOUT)
    f = s.frontier
    assert f is not None and f.method == "hull" and len(f.routes) > 100, s.message
    est = f.stats["exact_estimate"]
    assert est["limit"] == MAX_LABELS and est["estimate"] > ESTIMATE_MARGIN * MAX_LABELS
    assert ESTIMATE_AFTER <= est["labels"] < MAX_LABELS  # stopped before the guard
    assert s.message_level == "info" and "too large to compute here" in s.message
    assert "exact around the selected route" in s.message and "'cover'" in s.message
    assert "labels" not in s.message
    # The way out it names works: exact around a selected route.
    s.selected_route = len(f.routes) // 2
    s.refine_frontier().join(TIMEOUT)
    assert s.frontier.method != "hull" and len(s.frontier.routes) >= len(f.routes), s.message


@pytest.mark.slow
def test_a_search_that_fits_runs_to_the_end(shared_data):
    # Norrköping at r = 300 m by people first: its first report 1.06 M labels at 50 % of the
    # length range (2.1 M estimated), the whole 2.27 M labels (by length first: beyond the guard).
    s = AppState(get_scenario("norrkoping"), compute=LocalCompute(), method="exact")
    s.r = 300.0
    s.compute_frontier().join(TIMEOUT)
    assert s.frontier is not None and s.frontier.method == "exact", s.message
    assert "note" not in s.frontier.stats and ESTIMATE_AFTER < s.frontier.stats["labels"] < MAX_LABELS
    assert len(s.frontier.routes) > 3000
