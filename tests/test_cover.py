"""The certified ε-cover (skyrisk.routing.cover) against the label-correcting oracle's exact frontier.

On the seeded instances of tests/test_pareto.py (both weights) and several (ε, ε_l): every
Pareto-optimal point of the oracle is covered by a returned route within the tolerances, the
certificate says so, and its per-route bound on what an unreturned route could save holds for
every oracle point. The certificate itself is checked by hand on a two-route hull.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyrisk.routing import certificate, certified_cover, lower_hull

from .test_pareto import N_RANDOM, assert_frontier_shape, assert_valid_route, random_instance

TOLERANCES = [(0.005, 0.001), (0.05, 0.01), (0.2, 0.05), (0.0, 0.0)]


def covered(p, routes, eps, eps_l) -> bool:
    l, w = p
    return any(q.length_m <= (1 + eps_l) * l * (1 + 1e-9) + 1e-9 and q.people <= (1 + eps) * w * (1 + 1e-9) + 1e-9
               for q in routes)


@pytest.mark.parametrize("mode", ["completions", "previous"])
@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", range(0, N_RANDOM, 3))
def test_cover_covers_the_oracle_frontier_and_its_certificate_holds(seed, weight, mode):
    # Both ways of searching an edge: one pass with completions (the default), and the previous
    # direct search then warm start.
    completions = mode != "previous"
    graph, start, goal, s, t, want = random_instance(seed, weight=weight)
    hull = lower_hull(graph, start, goal)
    for eps, eps_l in TOLERANCES:
        cover = certified_cover(graph, start, goal, eps, eps_l, hull=hull, workers=2, completions=completions)
        assert cover.method == "cover"
        assert_frontier_shape(cover)
        for route in cover.routes:
            assert_valid_route(graph, route, s, t)
        assert {r.path for r in hull.routes} <= {r.path for r in cover.routes}
        cert = cover.stats["certificate"]
        assert cert.certified, (seed, eps, eps_l, cert)
        assert len(cert.gap_relative) == len(cover.routes)
        for p in want:
            assert covered(p[:2], cover.routes, eps, eps_l), (seed, eps, eps_l, p[:2])
        # Per route: no Pareto route of the lengths route J stands for saves more than gap_people[J].
        lengths = np.array([r.length_m for r in cover.routes])
        for l, w, _ in want:
            j = int(np.searchsorted(lengths, (1 + eps_l) * l * (1 + 1e-12), side="right")) - 1
            saving = cover.routes[j].people - w
            assert saving <= cert.gap_people[j] * (1 + 1e-9) + 1e-9, (seed, eps, eps_l, j, saving, cert.gap_people[j])
        if eps == 0 and eps_l == 0:
            assert np.allclose(cover.points, [p[:2] for p in want], rtol=1e-9, atol=0)


def test_the_hull_line_certifies_edges_on_its_own():
    # Over the seeded instances, a coarse tolerance lets the hull certify some edges unsearched.
    by_hull = searched = 0
    for seed in range(N_RANDOM):
        graph, start, goal, *_ = random_instance(seed)
        cert = certified_cover(graph, start, goal, 0.2, 0.05, workers=1).stats["certificate"]
        by_hull += cert.hull_certified_edges
        searched += cert.searched_edges
        assert cert.hull_certified_edges + cert.searched_edges >= cert.edges
    assert by_hull > 0 and searched > 0, (by_hull, searched)


def test_certificate_by_hand():
    hull = [(10.0, 100.0), (20.0, 50.0)]
    # ε_l = 0: route 0 stands for lengths [10, 20); a route just shorter than 20 m could have just
    # over 50 people, so the gap is 100 / 50 − 1.
    c = certificate(hull, hull, 0.5, 0.0)
    assert c.gap_relative == pytest.approx((1.0, 0.0))
    assert c.gap_people == pytest.approx((50.0, 0.0))
    assert c.by == ("open", "hull") and not c.certified
    assert (c.edges, c.hull_certified_edges, c.searched_edges) == (1, 0, 0)
    # ε_l = 10 %: route 1 covers every length from 20 / 1.1 m on, where the hull line is at
    # 100 − 50·(20/1.1 − 10)/10 people.
    floor = 100.0 - 50.0 * (20.0 / 1.1 - 10.0) / 10.0
    c = certificate(hull, hull, 0.7, 0.1)
    assert c.gap_relative[0] == pytest.approx(100.0 / floor - 1.0)
    assert c.certified and c.hull_certified_edges == 1
    # A route inside the edge halves route 0's lengths.
    c = certificate([(10.0, 100.0), (15.0, 60.0), (20.0, 50.0)], hull, 0.5, 0.0)
    assert c.gap_relative == pytest.approx((100.0 / 75.0 - 1.0, 60.0 / 50.0 - 1.0, 0.0))
    assert c.certified
    # A searched edge is covered within ε whatever the hull line says.
    c = certificate(hull, hull, 0.01, 0.0, searched=[(10.0, 20.0)])
    assert c.by == ("search", "hull") and c.certified and c.searched_edges == 1
    assert c.gap_relative[0] == pytest.approx(0.01)
    assert c.gap_people[0] == pytest.approx(100.0 * 0.01 / 1.01)
    assert c.as_dict()["certified"] is True and c.as_dict()["max_gap_relative"] == pytest.approx(0.01)


def test_cover_bad_input_and_an_edge_left_open():
    graph, start, goal, *_ = random_instance(8)
    for bad in (-0.1, math.nan, True, "0.1"):
        with pytest.raises(ValueError, match="relative_tolerance must be a finite number ≥ 0"):
            certified_cover(graph, start, goal, relative_tolerance=bad)
    with pytest.raises(ValueError, match="length_tolerance must be a finite number ≥ 0"):
        certified_cover(graph, start, goal, length_tolerance=-1.0)
    with pytest.raises(ValueError, match="sorted by increasing length"):
        certificate([(2.0, 1.0), (1.0, 2.0)], [(1.0, 2.0), (2.0, 1.0)])
    # A label guard too small for any search: the edges that need one stay open, and say so.
    for seed in range(N_RANDOM):
        graph, start, goal, *_ = random_instance(seed)
        cover = certified_cover(graph, start, goal, 0.0, 0.0, workers=1, max_labels=graph.offsets.shape[0] + 1)
        cert = cover.stats["certificate"]
        if not cert.certified:
            assert "open" in cert.by
            assert any("max_labels" in e.get("error", "") for e in cover.stats["cover_edges"])
            break
    else:
        pytest.fail("no instance needed more labels than the guard")


def cover_result(cover) -> tuple:
    """Everything a cover returns but its timings: routes (costs, paths, hull flags) in order, the
    certificate, and each searched edge's figures."""
    routes = [(r.length_m, r.people, r.path, r.on_hull) for r in cover.routes]
    edges = [{k: v for k, v in e.items() if k != "seconds"} for e in cover.stats["cover_edges"]]
    return routes, cover.stats["certificate"], edges


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", range(1, N_RANDOM, 4))
def test_cover_on_any_number_of_threads_is_the_one_thread_cover(seed, weight):
    # The edges' searches run side by side and finish in any order; the result is the serial one,
    # route for route (including which of two equally good routes is kept).
    graph, start, goal, *_ = random_instance(seed, weight=weight)
    for eps, eps_l in TOLERANCES:
        serial = cover_result(certified_cover(graph, start, goal, eps, eps_l, workers=1))
        for workers in (2, 3):
            cover = certified_cover(graph, start, goal, eps, eps_l, workers=workers)
            assert cover.stats["workers"] == workers
            assert cover_result(cover) == serial, (seed, weight, eps, eps_l, workers)


def test_an_edge_beyond_its_share_of_the_guard_is_searched_again_with_all_of_it():
    # With two workers each search holds at most half the guard; an edge that needs more is
    # searched again alone with the whole guard, so the cover is the one-worker cover.
    checked = 0
    for seed in range(N_RANDOM):
        graph, start, goal, *_ = random_instance(seed)
        free = certified_cover(graph, start, goal, 0.0, 0.0, workers=1, max_labels=None)
        labels = max((e["labels_all_passes"] for e in free.stats["cover_edges"]), default=0)
        guard = labels + labels // 2  # one edge's labels > guard // 2: more than a worker's share
        if labels // 2 < graph.offsets.shape[0] + 2:
            continue  # a share that small is raised to one expansion's worth
        serial = certified_cover(graph, start, goal, 0.0, 0.0, workers=1, max_labels=guard)
        assert serial.stats["certificate"].certified
        assert cover_result(certified_cover(graph, start, goal, 0.0, 0.0, workers=2, max_labels=guard)) == \
            cover_result(serial), seed
        checked += 1
        if checked == 3:
            break
    assert checked == 3
