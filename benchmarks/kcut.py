"""The k-cut table of issue 21: one straight line cut into k collinear pieces, both air readings.

    .venv/bin/python benchmarks/kcut.py [--grid FILE]   (default: the data registry's Norrköping grid)

A straight 4.8 km line near Norrköping's airport ESSP (SWEREF 99 TM, 60 m above ground,
15 m/s, the scenario's vehicle and every layer of the ``norrkoping`` scenario), cut into k
equal collinear pieces (in the grid's CRS), assessed with the default air model
(``air_model="skyrisk"``, additive), with the paper's per-segment air reading
(``air_model="su2022"``) and with all of the paper's readings (``RiskModel.paper()``: its zone
tables, descent, air reading and rectangles; the time weights are not optional). Each row gives the per-flight components and, in brackets, their
change relative to k = 1. With the default every column is constant (to ~1e-9); with
``"su2022"`` the air risk falls as 1/k. Not a timing: the figures are the result.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import table  # noqa: E402

from skyrisk.assessment.model import RiskModel  # noqa: E402
from skyrisk.assessment.risk import assess, assessment_totals  # noqa: E402
from skyrisk.datasets import MissingDataError, data_file  # noqa: E402
from skyrisk.flightplan.plan import FlightPlan  # noqa: E402
from skyrisk.scenarios.registry import get_scenario  # noqa: E402

COLUMNS = ("ground_people", "ground_vehicles", "air_aircraft", "air_tfr", "total")


def line_near_essp(scenario) -> tuple[np.ndarray, np.ndarray]:
    """The ends of the 4.8 km line [m], in the scenario's CRS."""
    centre = np.array(scenario.airports[0]["runway_restricted"].polygon.centroid.coords[0])
    a = centre + np.array([-3400.0, -1500.0])
    return a, a + np.array([4400.0, 1900.0])


MODELS = {"RiskModel() (default)": RiskModel(), "RiskModel(air_model='su2022')": RiskModel(air_model="su2022"),
          "RiskModel.paper()": RiskModel.paper()}
"""The models compared: skyrisk's default, its paper air reading alone, and all of the paper's readings."""


def per_flight(scenario, a, b, k: int, model: RiskModel) -> dict:
    xy = a + np.linspace(0.0, 1.0, k + 1)[:, None] * (b - a)
    plan = FlightPlan.from_vertices(xy, scenario.grid.crs, 60.0, 15.0)
    table_ = assess(plan, scenario.vehicle, scenario, model=model)
    totals = assessment_totals(table_)
    return {c: totals[f"{c}_per_flight"] for c in COLUMNS}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=Path, default=None,
                        help="Statistics Sweden's Norrköping grid (default: the data registry's, skyrisk data list)")
    args = parser.parse_args(argv)
    if args.grid is None:
        try:
            args.grid = data_file("norrkoping_scb_100m.geojson")
        except MissingDataError as exc:
            print(f"skipped: {exc}")
            return 0
    scenario = get_scenario("norrkoping", grid_path=args.grid)
    a, b = line_near_essp(scenario)
    print(f"a straight {np.hypot(*(b - a)):,.0f} m line near ESSP, cut into k equal collinear pieces; "
          "expected fatalities per flight (relative change from k = 1)\n")
    for label, model in MODELS.items():
        rows, base = [], None
        for k in (1, 2, 4, 16):
            values = per_flight(scenario, a, b, k, model)
            base = base or values
            change = {c: (values[c] / base[c] - 1) if base[c] else 0.0 for c in COLUMNS}
            rows.append([k] + [f"{values[c]:.4e} ({change[c]:+.1e})" for c in COLUMNS])
        print(label)
        print(table(["k", *(f"{c}_per_flight" for c in COLUMNS)], rows))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
