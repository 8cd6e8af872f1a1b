"""Issue 22: the exact frontier's label memory is bounded (``max_labels``, LABEL_BYTES per label),
the bound is checked before the arrays are allocated and while they grow, and a ``MemoryError``
from numpy becomes a :class:`LabelMemoryError` naming the keyword, the labels, the bytes and the
bound.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import skyrisk.routing.exact as exact
from skyrisk.population import PopulationGrid
from skyrisk.routing import LabelBudgetExceeded, build_graph, exact_frontier, pareto_frontier
from skyrisk.routing.exact import DEFAULT_MAX_LABELS, LABEL_BYTES, LabelMemoryError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@functools.lru_cache(maxsize=None)
def _instance():
    """A 24×24 patchy grid, σ = 2 cells, corner to corner: a few thousand labels without cuts."""
    rng = np.random.default_rng(22)
    people = rng.gamma(0.5, 30.0, (24, 24)) * (rng.random((24, 24)) > 0.4)
    grid = PopulationGrid(people, x0=0.0, y0=2400.0, cell_size=100.0, crs=None)
    graph = build_graph(grid, 120.0, 200.0)
    start, goal = (50.0, 2350.0), (2350.0, 50.0)
    reference = exact_frontier(graph, start, goal, cuts=False, workers=1)
    return graph, start, goal, reference


def _points(frontier):
    return [(r.length_m, r.people) for r in frontier.routes]


def test_the_default_bound_is_two_gib_of_labels():
    assert LABEL_BYTES == 64
    assert DEFAULT_MAX_LABELS * LABEL_BYTES == 2 << 30
    # the label arrays are 4 float64 + 3 int32 label fields, 2 float64 heap keys and 1 int32 item,
    # one row per label
    arrays = exact._label_arrays(10)
    assert all(a.shape[0] == 10 for a in arrays)
    assert sum(a.nbytes for a in arrays) == 10 * LABEL_BYTES


def test_a_small_bound_stops_with_the_keyword_the_labels_and_the_bytes():
    graph, start, goal, reference = _instance()
    labels = reference.stats["labels"]
    assert labels > 1000, labels  # the instance must need more than the bound below
    bound = graph.offsets.shape[0] + 200
    with pytest.raises(LabelMemoryError) as info:
        exact_frontier(graph, start, goal, cuts=False, workers=1, max_labels=bound)
    exc = info.value
    assert isinstance(exc, LabelBudgetExceeded) and isinstance(exc, ValueError)
    message = str(exc)
    assert message.startswith("max_labels:"), message
    assert f"{bound:,} labels" in message and f"max_labels = {bound:,}" in message
    assert f"{LABEL_BYTES} bytes per label" in message and "MiB" in message
    assert "raise max_labels" in message and "tolerance" in message
    assert exc.max_labels == bound and not exc.refused
    assert bound - graph.offsets.shape[0] <= exc.labels <= bound


def test_pareto_frontier_takes_the_bound_its_message_names():
    graph, start, goal, reference = _instance()
    bound = graph.offsets.shape[0] + 200
    with pytest.raises(LabelMemoryError, match="max_labels"):
        pareto_frontier(graph, start, goal, method="exact", max_labels=bound)
    got = pareto_frontier(graph, start, goal, method="exact", max_labels=reference.stats["labels"] * 4)
    assert np.allclose(_points(got), _points(reference))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.0, 1.0))
def test_every_bound_either_stops_clearly_or_gives_the_same_frontier(share):
    graph, start, goal, reference = _instance()
    needed = reference.stats["labels"]
    lo = graph.offsets.shape[0] + 1
    bound = int(lo + share * (2 * needed - lo))
    try:
        got = exact_frontier(graph, start, goal, cuts=False, workers=1, max_labels=bound)
    except LabelMemoryError as exc:
        assert str(exc).startswith("max_labels:") and exc.max_labels == bound
        assert bound < needed + graph.offsets.shape[0]
        return
    assert _points(got) == _points(reference)
    assert got.stats["labels"] <= bound


def test_a_generous_bound_gives_the_frontier_of_no_bound_and_of_growing_arrays(monkeypatch):
    graph, start, goal, reference = _instance()
    whole = exact_frontier(graph, start, goal, cuts=False, workers=1, max_labels=DEFAULT_MAX_LABELS)
    unbounded = exact_frontier(graph, start, goal, cuts=False, workers=1, max_labels=None)
    # under an address-space limit the arrays grow by doubling from a small start instead
    monkeypatch.setattr(exact, "_address_space_headroom", lambda: 0.0)
    monkeypatch.setattr(exact, "FIRST_CAPACITY", 64)
    grown = exact_frontier(graph, start, goal, cuts=False, workers=1)
    for got in (whole, unbounded, grown):
        assert _points(got) == _points(reference)
        assert got.stats["labels"] == reference.stats["labels"]


def test_a_bound_beyond_the_machines_memory_is_refused_before_any_work(monkeypatch):
    graph, start, goal, _ = _instance()
    monkeypatch.setattr(exact, "_physical_memory", lambda: float(1 << 30))  # a 1 GiB machine
    # the default is not the user's choice: it shrinks to what the machine holds, and the search runs
    assert exact._checked_max_labels(exact.DEFAULT_MAX_LABELS) == 16_777_216
    monkeypatch.setattr(exact, "_label_search", lambda *a, **k: pytest.fail("searched"))
    with pytest.raises(ValueError, match=r"max_labels = 40,000,000 allows 2\.38 GiB .* more than this machine's "
                                         r"1\.00 GiB .* give max_labels ≤ 16,777,216"):
        exact_frontier(graph, start, goal, workers=1, max_labels=40_000_000)


def test_no_bound_means_the_machines_memory(monkeypatch):
    graph, start, goal, _ = _instance()
    monkeypatch.setattr(exact, "_physical_memory", lambda: float(300 * LABEL_BYTES))
    with pytest.raises(LabelMemoryError, match="max_labels = 300"):
        exact_frontier(graph, start, goal, cuts=False, workers=1, max_labels=None)


def test_a_refused_allocation_is_a_label_memory_error_not_a_memory_error(monkeypatch):
    graph, start, goal, _ = _instance()

    def refuse(cap):
        raise MemoryError(f"Unable to allocate {cap * 8} bytes")

    monkeypatch.setattr(exact, "_label_arrays", refuse)
    with pytest.raises(LabelMemoryError, match="max_labels: the system refused memory") as info:
        exact_frontier(graph, start, goal, cuts=False, workers=1)
    assert info.value.refused and info.value.max_labels == DEFAULT_MAX_LABELS
    assert "give a tolerance" in str(info.value) and "split=True" in str(info.value)


def test_a_whole_allocation_refused_falls_back_to_growing(monkeypatch):
    graph, start, goal, reference = _instance()
    real = exact._label_arrays

    def small_only(cap):
        if cap > 10_000:
            raise MemoryError("no")
        return real(cap)

    monkeypatch.setattr(exact, "_label_arrays", small_only)
    monkeypatch.setattr(exact, "FIRST_CAPACITY", 64)
    got = exact_frontier(graph, start, goal, cuts=False, workers=1)
    assert _points(got) == _points(reference)


def test_a_memory_error_while_growing_names_the_labels_held(monkeypatch):
    graph, start, goal, _ = _instance()
    monkeypatch.setattr(exact, "_address_space_headroom", lambda: 0.0)
    monkeypatch.setattr(exact, "FIRST_CAPACITY", 256)

    def refuse(a, n):
        raise MemoryError("no")

    monkeypatch.setattr(exact, "grown_array", refuse)
    with pytest.raises(LabelMemoryError, match=r"refused memory for 512 labels .* after \d+ labels") as info:
        exact_frontier(graph, start, goal, cuts=False, workers=1)
    assert info.value.refused and 0 < info.value.labels <= 512


def test_the_split_search_names_the_shared_bound(monkeypatch):
    graph, start, goal, _ = _instance()
    monkeypatch.setattr(exact, "SPLIT_DIRECT_LABELS", 20)
    try:
        exact_frontier(graph, start, goal, split=True, workers=2, max_labels=2 * (graph.offsets.shape[0] + 30))
    except LabelMemoryError as exc:
        assert str(exc).startswith("max_labels:") and "shared by 2 workers" in str(exc), exc
    else:
        pytest.skip("this instance's hull edges were small enough to search under the bound")


def test_progress_reports_the_label_memory():
    graph, start, goal, _ = _instance()
    messages = []
    exact_frontier(graph, start, goal, cuts=False, workers=1, progress=lambda f, m: messages.append(m) and False)
    assert any("labels (" in m and "MiB" in m for m in messages), messages


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS and /proc/self/statm are Linux's")
def test_under_an_address_space_limit_a_small_search_runs():
    # The default bound's 2 GiB of label arrays used to be allocated at once: under a limit that
    # leaves less, every exact search ended in a MemoryError traceback, however small.
    code = textwrap.dedent("""
        import json, resource
        import numpy as np
        from skyrisk.population import PopulationGrid
        from skyrisk.routing import build_graph, exact_frontier
        from skyrisk.routing.exact import LabelMemoryError
        rng = np.random.default_rng(22)
        people = rng.gamma(0.5, 30.0, (24, 24)) * (rng.random((24, 24)) > 0.4)
        graph = build_graph(PopulationGrid(people, x0=0.0, y0=2400.0, cell_size=100.0, crs=None), 120.0, 200.0)
        exact_frontier(graph, (50.0, 2350.0), (2350.0, 50.0), workers=1)  # compiled and warm
        with open("/proc/self/statm") as fh:
            mapped = int(fh.read().split()[0]) * resource.getpagesize()
        limit = mapped + (1 << 30)  # 1 GiB more than the process maps now: less than the 2 GiB bound
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        small = exact_frontier(graph, (50.0, 2350.0), (2350.0, 50.0), cuts=False, workers=1)
        out = {"routes": len(small.routes)}
        try:
            exact_frontier(graph, (50.0, 2350.0), (2350.0, 50.0), cuts=False, workers=1, max_labels=None,
                           tolerance=0.0)
        except LabelMemoryError as exc:
            out["error"] = str(exc)
        print(json.dumps(out))
    """)
    env = {**os.environ, "PYTHONPATH": ROOT, "NUMBA_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    _, _, _, reference = _instance()
    assert out["routes"] == len(reference.routes)
    assert "error" not in out  # a small unbounded search fits too


def test_cli_max_labels_is_one_line_naming_the_option(capsys):
    """skyrisk pareto --method exact --max-labels N: the bound in the command's own words."""
    from skyrisk.cli import main

    status = main(["pareto", "--scenario", "paper-instance", "--method", "exact", "--max-labels", "50"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "--max-labels: the search reached --max-labels 50" in err and "max_labels=" not in err
    assert main(["pareto", "--scenario", "paper-instance", "--max-labels", "0"]) == 2
    assert "--max-labels must be a whole number ≥ 1" in capsys.readouterr().err
