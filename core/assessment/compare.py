"""The two replanning methods side by side on one plan: length, duration and risk of each result.
"""

from __future__ import annotations

import numpy as np

from skyrisk.assessment.obstacles import replan_obstacles
from skyrisk.assessment.pareto_replan import replan_pareto
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.population.grid import PopulationGrid

__all__ = ["COMPARISON_COLUMNS", "compare_replanning"]


COMPARISON_COLUMNS = (
    "length_m",
    "duration_s",
    "total_per_flight",
    "total_per_fh",
    "max_segment_per_fh",
    "segments_over_threshold",
    "n_segments",
    "converged",
    "iterations",
    "reason",
)
"""Columns of :func:`compare_replanning`: length [m], duration [s], the plan's total risk
[expected fatalities per flight] and [expected fatalities per flight hour], its largest segment
``total_per_fh`` [expected fatalities per flight hour], how many segments exceed the threshold,
the number of segments, whether every one is under it, the replans done, and why it stopped."""


def compare_replanning(
    plan: FlightPlan,
    vehicle,
    threshold: float | None,
    grid: PopulationGrid,
    *,
    obstacle_options: dict | None = None,
    pareto_options: dict | None = None,
    return_results: bool = False,
    **common,
):
    """Run :func:`replan_obstacles` and :func:`replan_pareto` on one plan and tabulate them.

    Parameters
    ----------
    plan, vehicle, threshold, grid
        As for :func:`replan_obstacles`.
    obstacle_options, pareto_options : dict, optional
        Keywords for one method only (e.g. ``max_iterations``, ``obstacle_scale``;
        ``max_candidates``).
    return_results : bool, default False
        Also return the two :class:`ReplanResult`.
    **common
        Keywords for both (``zones``, ``roads``, ``airports``, ``tfrs``, ``wind_speed``,
        ``wind_from``, ``epsg``, ``altitude``, ``speed``, ``sigma``, ``smooth``,
        ``assess_options``, ``progress``).

    Returns
    -------
    pandas.DataFrame or (pandas.DataFrame, dict)
        Index ``original``, ``obstacles``, ``pareto``; columns :data:`COMPARISON_COLUMNS`.
        ``attrs["shorter"]`` names the shorter of the two methods among those that converged
        (``None`` if neither did; ``"tie"`` within 1e-9 relative) and
        ``attrs["threshold_per_fh"]`` the threshold. With ``return_results``, also
        ``{"obstacles": ReplanResult, "pareto": ReplanResult}``.

    Raises
    ------
    ValueError
        As the two methods.
    """
    import pandas as pd

    for name, opts in (("obstacle_options", obstacle_options), ("pareto_options", pareto_options)):
        if opts is not None and not isinstance(opts, dict):
            raise ValueError(f"{name} must be a dict of keywords or None, got {opts!r}")
    if not isinstance(return_results, (bool, np.bool_)):
        raise ValueError(f"return_results must be True or False, got {return_results!r}")
    obstacles = replan_obstacles(plan, vehicle, threshold, grid, **common, **(obstacle_options or {}))
    pareto = replan_pareto(plan, vehicle, threshold, grid, **common, **(pareto_options or {}))

    original = obstacles.history[0]
    rows = {
        "original": _row(original, original["segments_over_threshold"] == 0, 0, "the plan as given"),
        "obstacles": _row(obstacles.totals, obstacles.converged, obstacles.iterations, obstacles.reason),
        "pareto": _row(pareto.totals, pareto.converged, pareto.iterations, pareto.reason),
    }
    frame = pd.DataFrame.from_dict(rows, orient="index")[list(COMPARISON_COLUMNS)]
    frame.index.name = "method"
    shorter = _shorter({k: rows[k]["length_m"] for k in ("obstacles", "pareto") if rows[k]["converged"]})
    frame.attrs["shorter"] = shorter
    frame.attrs["threshold_per_fh"] = obstacles.details["threshold_per_fh"]
    if return_results:
        return frame, {"obstacles": obstacles, "pareto": pareto}
    return frame


def _row(totals: dict, converged: bool, iterations: int, reason: str) -> dict:
    """One row of :func:`compare_replanning`: :data:`COMPARISON_COLUMNS` of a plan's totals."""
    out = {c: totals[c] for c in COMPARISON_COLUMNS[:7]}
    out.update(converged=bool(converged), iterations=int(iterations), reason=reason)
    return out


def _shorter(lengths: dict):
    """The method of the shorter converged plan (``lengths``: method → length [m] of those that
    converged), ``"tie"`` within 1e-9 relative, None when none did."""
    if len(lengths) == 2:
        lo, hi = sorted(lengths.values())
        return "tie" if hi - lo <= 1e-9 * hi else min(lengths, key=lengths.get)
    return next(iter(lengths), None)
