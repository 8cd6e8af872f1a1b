"""Latency from a map click (a new path vertex) to the panel's exposure numbers: in the kernel, and through the worker.

    .venv/bin/python benchmarks/dashboard_edits.py

Builds the panel on the default scenario (the synthetic city) without a browser, clicks the map
through ipyleaflet's interaction callback, and times until the union-exposure label has its new
value, for paths of growing length: once with the kernel computing itself (JupyterLab, ``make
app WORKER=0``), once through a compute worker (``make app``'s default: ``skyrisk.dashboard.worker``
started here on a temporary socket, one forked child per request). The same seeded clicks in
both. Target (issue 5): ≤ 50 ms on the default scenario. The risk table is assessed in the
background and is not part of this latency.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import fmt_seconds, table  # noqa: E402

from skyrisk.dashboard.app import Dashboard  # noqa: E402
from skyrisk.dashboard.compute import LocalCompute, WorkerCompute  # noqa: E402
from skyrisk.dashboard.state import AppState  # noqa: E402


def click_times(compute) -> dict[int, list[float]]:
    """Seconds from each of 40 seeded clicks to the new union exposure, grouped by path length."""
    d = Dashboard(state=AppState(compute=compute), offline=True)
    m, label = d.map_view, d.controls_view.exposure_union
    xmin, ymin, xmax, ymax = d.state.scenario.grid.bounds
    rng = np.random.default_rng(0)
    m.clear_button.click()
    times: dict[int, list[float]] = {}
    for n in range(1, 41):
        x, y = rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)
        lon, lat = m.projection.to_lonlat([[x, y]])[0]
        t0 = time.perf_counter()
        m.map._interaction_callbacks(type="click", coordinates=[lat, lon])
        _ = label.value
        times.setdefault(10 * ((n - 1) // 10) + 10, []).append(time.perf_counter() - t0)
    d.state.wait_risk()
    return times


def main() -> None:
    local = click_times(LocalCompute())
    with tempfile.TemporaryDirectory() as tmp:
        address = os.path.join(tmp, "worker.sock")
        env = {k: v for k, v in os.environ.items() if k != "SKYRISK_WORKER"}
        worker = subprocess.Popen([sys.executable, "-m", "skyrisk.dashboard.worker", "--socket", address],
                                  env=env, stderr=subprocess.DEVNULL)
        try:
            remote = click_times(WorkerCompute(address))
        finally:
            worker.terminate()
            worker.wait()
    rows = [[f"{k - 9}–{k} vertices", fmt_seconds(statistics.median(local[k])), fmt_seconds(max(local[k])),
             fmt_seconds(statistics.median(remote[k])), fmt_seconds(max(remote[k]))] for k in local]
    print(table(["path length", "kernel: median click → numbers", "kernel: worst", "worker: median", "worker: worst"],
                rows))


if __name__ == "__main__":
    main()
