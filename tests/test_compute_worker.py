"""The shared compute worker gives every kernel what the kernel would compute itself, and only that.

A real :mod:`skyrisk.dashboard.worker` process (as ``make app`` starts it) serves these tests over its Unix
socket. The oracle is the same operation run in this process (:class:`skyrisk.dashboard.compute.LocalCompute`):
a request through the worker must give the identical numbers, tables and errors, and a kernel
that computes in the worker must load none of the numerical stack. Every wait is a hang guard.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest

from skyrisk.dashboard.compute import LocalCompute, ScenarioRef, WorkerCompute, WorkerGone, default_compute
from skyrisk.dashboard.state import EXPOSURE_KEYS, AppState
from skyrisk.routing import Cancelled, NoRouteError
from skyrisk.scenarios import default_scenario, get_scenario

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 120  # s, hang guard
# Worker processes that load the numerics (one for the module): one xdist worker runs them
# (make test: --dist loadgroup); not in make test-fast.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("compute_worker")]


def start_worker(socket_path: Path, *args: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "skyrisk.dashboard.worker", "--socket", str(socket_path), *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={k: v for k, v in os.environ.items() if k != "SKYRISK_WORKER"})
    t0 = time.monotonic()
    while not socket_path.exists():
        if proc.poll() is not None or time.monotonic() - t0 > TIMEOUT:
            proc.kill()
            raise AssertionError(f"the worker did not start: {proc.stdout.read()}")
        time.sleep(0.05)
    return proc


@pytest.fixture(scope="module")
def worker(tmp_path_factory):
    socket_path = tmp_path_factory.mktemp("worker") / "w.sock"
    proc = start_worker(socket_path, "--parent", str(os.getpid()))
    try:
        yield WorkerCompute(str(socket_path), connect_timeout=TIMEOUT), proc
    finally:
        proc.terminate()
        proc.wait(TIMEOUT)


@pytest.fixture(scope="module")
def scenario():
    return default_scenario()


def random_paths(scenario, n: int, seed: int):
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = scenario.grid.bounds
    for _ in range(n):
        k = int(rng.integers(2, 12))
        yield np.column_stack([rng.uniform(xmin - 100, xmax + 100, k), rng.uniform(ymin - 100, ymax + 100, k)])


def test_the_worker_s_socket_is_its_owner_s_only(worker):
    compute, _ = worker
    assert os.stat(compute.address).st_mode & 0o777 == 0o600


def test_exposure_through_the_worker_is_the_kernel_s(worker, scenario):
    remote, _ = worker
    remote_scenario = remote.scenario()
    local = LocalCompute()
    for xy in random_paths(scenario, 25, seed=12):
        r = float(np.random.default_rng(len(xy)).uniform(10, 200))
        want = local.run("exposure", dict(scenario=scenario, vertices=xy, r=r, keys=EXPOSURE_KEYS))
        got = remote.run("exposure", dict(scenario=remote_scenario, vertices=xy, r=r, keys=EXPOSURE_KEYS))
        assert got == want  # the same code on the same data: bit for bit


def test_the_worker_s_scenario_is_sent_by_name(worker, scenario):
    remote, _ = worker
    s = remote.scenario()
    assert s.name == scenario.name and np.array_equal(s.grid.density, scenario.grid.density)
    assert remote._outgoing({"scenario": s}) == {"scenario": ScenarioRef(s.name)}
    other = default_scenario()  # not the worker's object: sent by value
    assert remote._outgoing({"scenario": other})["scenario"] is other


def test_a_panel_on_the_worker_shows_what_a_panel_computing_itself_shows(worker, scenario):
    remote, _ = worker
    here = AppState(scenario, compute=LocalCompute())
    there = AppState(compute=remote)
    for s in (here, there):
        assert s.wait_risk(TIMEOUT)
        thread = s.compute_frontier()
        assert thread is not None, s.message
        thread.join(TIMEOUT)
        assert s.frontier is not None, s.message
    assert there.exposure == here.exposure
    assert there.risk_totals == here.risk_totals
    pd.testing.assert_frame_equal(there.risk_table.drop(columns="geometry"), here.risk_table.drop(columns="geometry"))
    assert list(there.risk_table.geometry.to_wkb()) == list(here.risk_table.geometry.to_wkb())
    assert np.array_equal(there.frontier.points, here.frontier.points)
    assert there.route_table == here.route_table
    there.selected_route = here.selected_route = len(here.frontier.routes) // 2
    assert there.selected_exposure == here.selected_exposure
    assert there.wait_risk(TIMEOUT) and here.wait_risk(TIMEOUT)
    assert there.risk_source == here.risk_source == f"route {here.selected_route}"
    assert there.risk_totals == here.risk_totals
    # A threshold change re-flags the table through the compute too.
    there.threshold = here.threshold = here.risk_totals["max_segment_per_fh"] / 2
    assert there.risk_totals == here.risk_totals and there.risk_totals["segments_over_threshold"] >= 1


def test_replanning_through_the_worker_is_the_kernel_s(worker, scenario):
    remote, _ = worker
    results = []
    for compute, s in ((LocalCompute(), scenario), (remote, remote.scenario())):
        state = AppState(s, compute=compute, threshold=2e-7)
        assert state.wait_risk(TIMEOUT)
        thread = state.replan()
        assert thread is not None, state.message
        thread.join(TIMEOUT)
        assert state.replan_result is not None, state.message
        results.append(state.replan_result)
    here, there = results
    assert there.totals == here.totals and there.reason == here.reason
    assert [(p.lon, p.lat) for p in there.plan.points] == [(p.lon, p.lat) for p in here.plan.points]


def test_the_population_image_is_the_kernel_s(worker, scenario):
    remote, _ = worker
    assert remote.run("density_image", {"grid": scenario.grid}) == LocalCompute().run("density_image",
                                                                                        {"grid": scenario.grid})


def test_errors_arrive_as_they_were_raised(worker, scenario):
    remote, _ = worker
    s = remote.scenario()
    messages = []
    for compute, sc in ((LocalCompute(), scenario), (remote, s)):
        with pytest.raises(ValueError) as info:
            compute.run("exposure", dict(scenario=sc, vertices=[[0, 0], [1, 1]], r=-5.0, keys=EXPOSURE_KEYS))
        messages.append((type(info.value), str(info.value)))
    assert messages[0] == messages[1] and "r" in messages[0][1]
    # A search that finds no route: the same exception type and message.
    x0, y0, x1, y1 = scenario.grid.bounds
    args = dict(r=s.r, sigma=s.sigma, weight="buffer", method="hull", start=(x0 - 500, y0 - 500), goal=(x1, y1))
    messages = []
    for compute, sc in ((LocalCompute(), scenario), (remote, s)):
        with pytest.raises((NoRouteError, ValueError)) as info:
            compute.run("frontier", dict(args, scenario=sc))
        messages.append((type(info.value), str(info.value)))
    assert messages[0] == messages[1]


def children_of(proc) -> set[int]:
    try:
        return {c.pid for c in psutil.Process(proc.pid).children()}
    except psutil.NoSuchProcess:
        return set()


def wait_children(proc, allowed: set[int], what: str) -> None:
    """Wait until the worker has no children besides ``allowed`` (the quick calls' connection's)."""
    t0 = time.monotonic()
    while children_of(proc) - allowed:
        assert time.monotonic() - t0 < TIMEOUT, what
        time.sleep(0.1)


def test_cancelling_stops_the_worker_s_child(worker):
    remote, proc = worker
    s = remote.scenario()
    cancel = threading.Event()
    reports = []

    def report(fraction, text, force=False):
        reports.append(text)
        if fraction > 0.1:  # the search has started
            cancel.set()
        return False

    args = dict(scenario=s, r=s.r, sigma=s.sigma, weight="buffer", method="exact", tolerance=0.0,
                start=s.start, goal=s.goal)
    before = children_of(proc)
    with pytest.raises(Cancelled):
        remote.run("frontier", args, report=report, cancel=cancel)
    assert reports
    wait_children(proc, before, "the cancelled search's child is still running")


def test_a_kernel_that_leaves_stops_the_worker_s_child(worker):
    remote, proc = worker
    s = remote.scenario()

    def leave(kind, value):
        raise Cancelled("the kernel has gone")

    args = dict(scenario=s, r=s.r, sigma=s.sigma, weight="buffer", method="hull", start=s.start, goal=s.goal)
    before = children_of(proc)
    with pytest.raises(Cancelled):
        remote.run("frontier", args, emit=leave)  # the route table was next: nobody reads it now
    wait_children(proc, before, "the child of a connection closed early is still running")


def test_the_quick_calls_share_one_child_and_survive_errors(worker, scenario):
    remote, proc = worker
    s = remote.scenario()
    args = dict(scenario=s, vertices=[s.start, s.goal], r=s.r, keys=EXPOSURE_KEYS)
    first = remote.run("exposure", args)
    children = children_of(proc)
    with pytest.raises(ValueError):  # an error answered on the shared connection leaves it usable
        remote.run("exposure", dict(args, r=-1.0))
    for _ in range(5):
        assert remote.run("exposure", args) == first
    assert children_of(proc) == children  # no child per call


def test_a_missing_worker_is_named():
    compute = WorkerCompute("/nonexistent/skyrisk.sock", connect_timeout=0.2)
    with pytest.raises(WorkerGone, match="/nonexistent/skyrisk.sock is not running"):
        compute.run("scenario", {"name": None})


def test_the_environment_chooses_the_compute(monkeypatch):
    monkeypatch.delenv("SKYRISK_WORKER", raising=False)
    assert isinstance(default_compute(), LocalCompute)
    monkeypatch.setenv("SKYRISK_WORKER", "/tmp/some.sock")
    assert isinstance(default_compute(), WorkerCompute) and default_compute().address == "/tmp/some.sock"


def test_the_worker_stops_with_its_parent_and_cleans_up(tmp_path):
    folder = tmp_path / "private"
    folder.mkdir()
    parent = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    proc = start_worker(folder / "w.sock", "--parent", str(parent.pid), "--remove-dir")
    try:
        parent.kill()
        parent.wait()
        proc.wait(TIMEOUT)
    finally:
        proc.kill()
    assert proc.returncode == 0 and not folder.exists()


def test_a_second_worker_on_the_same_socket_is_refused(worker):
    remote, _ = worker
    out = subprocess.run([sys.executable, "-m", "skyrisk.dashboard.worker", "--socket", remote.address], cwd=ROOT,
                         capture_output=True, text=True, timeout=TIMEOUT)
    assert out.returncode == 1 and "exists already" in out.stderr
    assert remote.scenario().name  # the first one still serves


KERNEL = """
import json, sys
from skyrisk.dashboard.app import Dashboard
d = Dashboard.demo(offline=True)
assert d.state.wait_risk(120)
first = {"heavy": [m for m in ("numba", "llvmlite", "scipy", "rasterio") if m in sys.modules],
         "exposure": d.state.exposure, "risk": d.state.risk_totals}
d.controls_view.scenario.value = "helsinki"  # another scenario of the panel's list: the worker's too
assert d.state.wait_risk(120)
print(json.dumps(dict(first, heavy_after_switch=[m for m in ("numba", "llvmlite", "scipy", "rasterio")
                                                  if m in sys.modules],
                      switched=d.state.scenario.name, switched_risk=d.state.risk_totals)))
"""


def test_a_kernel_on_the_worker_loads_no_numerics_and_shows_the_same(worker, scenario):
    remote, _ = worker
    env = dict(os.environ, SKYRISK_WORKER=remote.address)
    out = subprocess.run([sys.executable, "-c", KERNEL], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=TIMEOUT)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["heavy"] == [] and got["heavy_after_switch"] == []
    here = AppState(scenario, compute=LocalCompute())
    assert here.wait_risk(TIMEOUT)
    assert got["exposure"] == here.exposure
    assert got["risk"] == json.loads(json.dumps(here.risk_totals))
    here.load_scenario(get_scenario("helsinki"))
    assert here.wait_risk(TIMEOUT)
    assert got["switched"] == "helsinki" and got["switched_risk"] == json.loads(json.dumps(here.risk_totals))


def test_a_worker_that_stops_is_named_at_once(tmp_path, scenario, monkeypatch):
    proc = start_worker(tmp_path / "w.sock")
    compute = WorkerCompute(str(tmp_path / "w.sock"), connect_timeout=TIMEOUT)
    state = AppState(compute=compute)
    assert state.exposure is not None
    proc.terminate()
    proc.wait(TIMEOUT)

    def no_waiting(seconds):
        raise AssertionError("waited for a worker that had answered before")

    monkeypatch.setattr("skyrisk.dashboard.compute.time.sleep", no_waiting)
    state.r = state.r / 2  # the exposure is asked again: the panel says the worker has gone
    assert state.exposure is None and "compute worker" in state.message and state.message_level == "error"


def test_sigterm_stops_the_worker_and_removes_its_socket(tmp_path):
    proc = start_worker(tmp_path / "w.sock")
    compute = WorkerCompute(str(tmp_path / "w.sock"), connect_timeout=TIMEOUT)
    assert compute.scenario().name  # serving
    proc.terminate()
    proc.wait(TIMEOUT)
    assert proc.returncode == 0 and not (tmp_path / "w.sock").exists()


def test_the_children_of_closed_connections_exit(worker):
    """Every connection's child ends once its kernel closes the connection: N kernels' quick calls
    (one long-lived connection each, as a page's kernel holds) and one kernel killed outright."""
    remote, proc = worker
    s = remote.scenario()
    args = dict(scenario=ScenarioRef(s.name), vertices=[s.start, s.goal], r=s.r, keys=EXPOSURE_KEYS)
    before = children_of(proc)
    kernels = [WorkerCompute(remote.address, connect_timeout=TIMEOUT) for _ in range(4)]
    for compute in kernels:
        compute.run("exposure", args)
    assert len(children_of(proc) - before) == len(kernels)  # one child per kernel's connection
    for compute in kernels:
        compute.close()
    wait_children(proc, before, "children of closed connections are still running")
    assert kernels[0].run("exposure", args)["length_m"] > 0  # a closed compute connects again
    kernels[0].close()
    wait_children(proc, before, "the child of a reopened connection is still running")

    kernel = subprocess.Popen([sys.executable, "-c", KILLED_KERNEL, remote.address], cwd=ROOT, stdout=subprocess.PIPE,
                              text=True, env={k: v for k, v in os.environ.items() if k != "SKYRISK_WORKER"})
    try:
        assert kernel.stdout.readline().strip() == "connected"
        assert len(children_of(proc) - before) == 1
    finally:
        kernel.kill()  # no clean-up at all: the operating system closes its socket
        kernel.wait(TIMEOUT)
    wait_children(proc, before, "the child of a killed kernel is still running")


KILLED_KERNEL = """
import sys, time
from skyrisk.dashboard.compute import ScenarioRef, WorkerCompute
from skyrisk.dashboard.state import EXPOSURE_KEYS
from skyrisk.scenarios import default_scenario
s = default_scenario()
WorkerCompute(sys.argv[1]).run("exposure", dict(scenario=ScenarioRef(s.name), vertices=[s.start, s.goal], r=s.r,
                                                keys=EXPOSURE_KEYS))
print("connected", flush=True)
time.sleep(600)
"""
