"""What the presenter's view (issue 24) adds to a map click: the panel with its summary card and
legend beside the panel as it was (controls, map, plot, risk view; no summary, no layout).

    .venv/bin/python benchmarks/dashboard_summary.py

Both on the default scenario (the synthetic city), computing in the kernel, the same 40 seeded
clicks through ipyleaflet's interaction callback, the two panels interleaved click by click.
Two latencies: click → the union-exposure label (what the user reads first; target ≤ 50 ms,
issue 5) and click → the comprehensive risk of the path published (the baseline: the state's
``risk_totals``; the presenter's: the summary card's number), target 0.1–0.2 s (issue 24).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import fmt_seconds, table  # noqa: E402

from skyrisk.dashboard.app import Dashboard  # noqa: E402
from skyrisk.dashboard.compute import LocalCompute  # noqa: E402
from skyrisk.dashboard.controls import ControlsView  # noqa: E402
from skyrisk.dashboard.map_view import MapView  # noqa: E402
from skyrisk.dashboard.pareto_view import ParetoView  # noqa: E402
from skyrisk.dashboard.risk_view import RiskView  # noqa: E402
from skyrisk.dashboard.state import AppState  # noqa: E402

CLICKS = 40


class Baseline:
    """The views of the panel before issue 24, without the summary card and the layout."""

    def __init__(self):
        self.state = AppState(compute=LocalCompute())
        self.controls_view = ControlsView(self.state)
        self.map_view = MapView(self.state, offline=True)
        self.pareto_view = ParetoView(self.state)
        self.risk_view = RiskView(self.state)

    def risk_shown(self, before) -> bool:
        return self.state.risk_totals is not None and self.state.risk_totals is not before and not self.state.risk_busy


def _presenter():
    d = Dashboard(state=AppState(compute=LocalCompute()), offline=True, mode="presenter")
    d.risk_shown = lambda before: (d.summary_view.route_risk.path is not None and d.state.risk_totals is not before
                                   and not d.state.risk_busy and "skyrisk-summary-path-risk\">assessing" not in
                                   d.summary_view.html.value)
    return d


def _click(panel, lon, lat) -> tuple[float, float]:
    m, label = panel.map_view, panel.controls_view.exposure_union
    before = panel.state.risk_totals
    t0 = time.perf_counter()
    m.map._interaction_callbacks(type="click", coordinates=[lat, lon])
    _ = label.value
    numbers = time.perf_counter() - t0
    while not panel.risk_shown(before):
        time.sleep(0.001)
    return numbers, time.perf_counter() - t0


def main() -> None:
    panels = {"before issue 24": Baseline(), "presenter's view": _presenter()}
    for p in panels.values():
        p.state.wait_risk(120)
        p.map_view.clear_button.click()
    grid = next(iter(panels.values())).state.grid
    xmin, ymin, xmax, ymax = grid.bounds
    rng = np.random.default_rng(0)
    proj = next(iter(panels.values())).map_view.projection
    times = {name: ([], []) for name in panels}
    for n in range(CLICKS):
        lon, lat = proj.to_lonlat([[rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)]])[0]
        for name, p in panels.items():
            if n == 0:
                p.map_view.map._interaction_callbacks(type="click", coordinates=[lat, lon])
                continue
            a, b = _click(p, lon, lat)
            times[name][0].append(a)
            times[name][1].append(b)
    rows = []
    for name, (numbers, risk) in times.items():
        rows.append([name, fmt_seconds(statistics.median(numbers)), fmt_seconds(max(numbers)),
                     fmt_seconds(statistics.median(risk)), fmt_seconds(max(risk))])
    base, ours = (statistics.median(times[k][1]) for k in panels)
    print(table(["panel", "click → exposure: median", "worst", "click → risk shown: median", "worst"], rows))
    print(f"\nrisk shown, presenter / before: {ours / base:.2f}× (medians of {CLICKS - 1} clicks, paths of 2–{CLICKS} "
          "vertices)")


if __name__ == "__main__":
    main()
