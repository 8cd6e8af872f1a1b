"""The exact search by people first and by both orders at once, against the label-correcting oracle.

``exact_frontier(order="people")`` is BOA* with the objectives' roles swapped, and
``order="both"`` runs it beside the search by length first, each stopping where the other's
routes cover the rest (``skyrisk.routing.exact._Meeting``). Without a tolerance each must return
the oracle's exact frontier; with one, a cover of it; and the certified cover must hold by either
order. The meeting's stopping rule is also checked by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyrisk.routing import certified_cover, exact_frontier, lower_hull
from skyrisk.routing.exact import LabelBudgetExceeded, _Meeting

from .test_cover import covered
from .test_pareto import N_RANDOM, assert_frontier_shape, assert_same_points, assert_valid_route, random_instance


@pytest.fixture(autouse=True)
def meet_often(monkeypatch):
    """The two searches of order="both" look at each other every few pops (50,000 by default, more
    than these instances need in all), so that their meeting decides where each stops."""
    import skyrisk.routing.exact

    monkeypatch.setattr(skyrisk.routing.exact, "MEETING_CHUNK", 1)


def assert_covers(front, want, delta, eps, eps_l, what):
    """Every oracle point has a returned route within (δ, ε, ε_l)."""
    pts = front.points
    for ls, ws, _ in want:
        lim_l, lim_w = (1 + eps_l) * ls, (1 + eps) * ws + delta
        assert np.any((pts[:, 0] <= lim_l * (1 + 1e-9)) & (pts[:, 1] <= lim_w * (1 + 1e-9))), (
            f"{what}: oracle point {(ls, ws)} not covered within δ={delta}, ε={eps}, ε_l={eps_l} by {pts.tolist()}")


@pytest.mark.parametrize("completions", [False, True])
@pytest.mark.parametrize("order", ["people", "both"])
@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", range(0, N_RANDOM, 2))
def test_either_order_is_the_oracle_s_exact_frontier(seed, weight, order, completions):
    graph, start, goal, s, t, want = random_instance(seed, weight=weight)
    front = exact_frontier(graph, start, goal, order=order, completions=completions)
    assert front.method == "exact"
    assert_same_points(front.points, [p[:2] for p in want], f"order {order!r}")
    assert_frontier_shape(front)
    assert [r.on_hull for r in front.routes] == [r.on_hull for r in exact_frontier(graph, start, goal).routes]
    for route in front.routes:
        assert_valid_route(graph, route, s, t)


@pytest.mark.parametrize("order", ["people", "both"])
@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_either_order_with_tolerances_and_a_range_covers_the_oracle(seed, order):
    graph, start, goal, s, t, want = random_instance(seed)
    span = want[0][1] - want[-1][1]
    delta, eps, eps_l = ((0.05 * span, 0.0, 0.0), (0.0, 0.05, 0.01), (0.02 * span, 0.2, 0.05))[seed % 3]
    front = exact_frontier(graph, start, goal, delta, eps, length_tolerance=eps_l, order=order,
                           completions=bool(seed % 2))
    assert_covers(front, want, delta, eps, eps_l, f"order {order!r}")
    assert_frontier_shape(front)
    for route in front.routes:
        assert_valid_route(graph, route, s, t)
    full = np.array([p[:2] for p in want])
    a, b = sorted(np.random.default_rng(300 + seed).uniform(full[0, 0], full[-1, 0], 2))
    part = exact_frontier(graph, start, goal, relative_tolerance=0.05, length_tolerance=0.01, length_range=(a, b),
                          order=order, completions=True)
    inside = [p for p in want if a <= p[0] <= b]
    assert_covers(part, inside, 0.0, 0.05, 0.01, f"order {order!r}, range {(a, b)}")
    assert np.all(part.points[:, 0] <= b * (1 + 1e-9))


@pytest.mark.parametrize("order", ["people", "length"])
@pytest.mark.parametrize("seed", range(1, N_RANDOM, 3))
def test_the_cover_holds_by_either_order(seed, order):
    graph, start, goal, s, t, want = random_instance(seed)
    hull = lower_hull(graph, start, goal)
    for eps, eps_l in ((0.005, 0.001), (0.05, 0.01)):
        cover = certified_cover(graph, start, goal, eps, eps_l, hull=hull, workers=2, order=order)
        assert cover.stats["certificate"].certified
        for p in want:
            assert covered(p[:2], cover.routes, eps, eps_l), (seed, order, eps, eps_l, p[:2])


def test_the_cover_refuses_an_order_that_depends_on_timing():
    graph, start, goal, *_ = random_instance(0)
    for order in ("both", "People", None):
        with pytest.raises(ValueError, match="order must be 'people' or 'length'"):
            certified_cover(graph, start, goal, order=order)


@pytest.mark.parametrize("order", ["", "width", None, 1])
def test_bad_order(order):
    graph, start, goal, *_ = random_instance(0)
    with pytest.raises(ValueError, match="order must be one of 'length', 'people', 'both'"):
        exact_frontier(graph, start, goal, order=order)


def test_both_orders_name_the_callers_label_bound():
    # The two searches get half of max_labels each: the error names the bound the caller gave.
    graph, start, goal, *_ = random_instance(17)
    with pytest.raises(LabelBudgetExceeded, match=r"the bound max_labels = 200 per order \(400 shared by the "
                                                  r"length-first and people-first searches\)"):
        exact_frontier(graph, start, goal, order="both", max_labels=400)


def test_the_two_orders_meet_in_the_middle():
    # Guard: looking at each other after every few pops, the two searches stop early (together
    # fewer pops than the two alone), yet return the exact frontier (the tests above).
    both = alone = 0
    for seed in range(0, N_RANDOM, 2):
        graph, start, goal, s, t, want = random_instance(seed)
        both += exact_frontier(graph, start, goal, order="both").stats["pops"]
        alone += sum(exact_frontier(graph, start, goal, order=o).stats["pops"] for o in ("length", "people"))
    print(f"both orders: {both:,} pops; the two alone: {alone:,}")
    assert both < 0.9 * alone, (both, alone)


def test_people_first_is_another_search_than_length_first():
    # Guard that the people-first order is a different search, not the length-first one again:
    # on the seeded instances their label counts differ.
    differ = 0
    for seed in range(0, N_RANDOM, 3):
        graph, start, goal, *_ = random_instance(seed)
        a, b = (exact_frontier(graph, start, goal, order=o, relative_tolerance=0.01).stats["labels"]
                for o in ("length", "people"))
        differ += a != b
    assert differ >= 5, differ


def test_the_meeting_s_stopping_rule_by_hand():
    # δ = 2 persons, ε = 10 %, ε_l = 1 %. Side 0 (length first) may stop once its front reaches
    # side 1's shortest route's length / 1.01; side 1 once its front reaches (side 0's least
    # people − 2) / 1.1, each a hair later (1e-9 relative) so that rounding never stops it early.
    meeting = _Meeting((2.0, 0.1, 0.01))
    assert meeting.stop_at(0) == meeting.stop_at(1) == math.inf
    meeting.publish(1, 1010.0)
    assert meeting.stop_at(0) == pytest.approx(1000.0, rel=2e-9) and meeting.stop_at(0) > 1000.0
    assert meeting.stop_at(1) == math.inf
    meeting.publish(0, 112.0)
    meeting.publish(0, 200.0)  # a worse route does not move it back
    assert meeting.stop_at(1) == pytest.approx(100.0, rel=2e-9) and meeting.stop_at(1) > 100.0


def test_progress_counts_along_the_length_range_in_either_order(monkeypatch):
    # By hand on a three-route bracket: length first reads the front's length, people first the
    # hull's length where it has the front's people (an estimate: the routes still to find are
    # shorter than the frontier there, which lies above the hull).
    from skyrisk.routing.exact import _progress_along

    hull = [(100.0, 50.0, None), (200.0, 20.0, None), (300.0, 10.0, None)]
    by_length, by_people = _progress_along(hull, False), _progress_along(hull, True)
    assert [by_length(x) for x in (50.0, 100.0, 150.0, 300.0, 400.0)] == [0.0, 0.0, 0.25, 1.0, 1.0]
    assert [by_people(w) for w in (5.0, 10.0, 15.0, 20.0, 50.0, 80.0)] == [0.0, 0.0, 0.25, 0.5, 1.0, 1.0]
    # A real search's reports, one every 5 pops: in [0, 1], never going back, 1 at the end.
    from skyrisk.routing import exact

    monkeypatch.setattr(exact, "PROGRESS_CHUNK", 5)
    reports = 0
    for seed in range(0, N_RANDOM, 9):
        graph, start, goal, *_ = random_instance(seed)
        for order in ("length", "people"):
            seen = []
            exact_frontier(graph, start, goal, order=order, progress=lambda f, _t: seen.append(f) and False)
            seen = [f for f in seen if f is not None]  # None: a report without a fraction (the hull's)
            assert all(0.0 <= a <= b + 1e-12 <= 1.0 + 1e-12 for a, b in zip(seen, seen[1:])), (seed, order, seen)
            assert seen[-1] == 1.0 or seen == [0.0], (seed, order, seen)  # [0.0]: the hull alone is the frontier
            reports += len(seen)
    assert reports > 100, reports
