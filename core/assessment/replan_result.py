"""What a replanning returns: :class:`ReplanResult`, and the replanning methods' names.

The replanners themselves (:func:`skyrisk.assessment.obstacles.replan_obstacles`,
:func:`skyrisk.assessment.pareto_replan.replan_pareto`, both :func:`skyrisk.assessment.replan_driver.replan`
by name) and their shared steps are in :mod:`skyrisk.assessment.replanning` and
:mod:`skyrisk.assessment.replan_loop`; this module needs no numerical library, so that a result
computed in another process (the dashboard's compute worker) can be read where none is loaded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from skyrisk.flightplan.plan import FlightPlan

__all__ = ["REPLAN_METHODS", "DEFAULT_MAX_ITERATIONS", "ReplanResult"]


REPLAN_METHODS = ("obstacles", "pareto")
"""Names of the replanning methods: :func:`replan_obstacles` and :func:`replan_pareto` (the keys of
:data:`skyrisk.assessment.replan_driver.REPLAN_STRATEGIES`)."""


DEFAULT_MAX_ITERATIONS = 10
"""Replans :func:`replan_obstacles` tries at most by default (it stops sooner when two in a row
bring no progress: :data:`skyrisk.assessment.replan_loop.DEFAULT_PATIENCE`)."""


@dataclass(frozen=True)
class ReplanResult:
    """The outcome of a replanning.

    Attributes
    ----------
    method : str
        One of :data:`REPLAN_METHODS`.
    plan : FlightPlan
        The final plan (the input plan when nothing was replanned); untimed when replanned. An
        obstacle replanning that does not converge returns its iteration with the lowest largest
        segment risk (``details["returned_iteration"]``; 0 is the input plan), since detours can
        make a plan worse.
    table : geopandas.GeoDataFrame
        :func:`skyrisk.assessment.risk.assess` of ``plan``.
    totals : dict
        :func:`skyrisk.assessment.risk.assessment_totals` of ``table``, plus ``max_segment_per_fh``, the
        largest segment ``total_per_fh`` [expected fatalities per flight hour].
    iterations : int
        Replans done: for the obstacle method the iterations of assess → obstacles → route, for
        the Pareto method 1 (0 when the plan was already under the threshold).
    converged : bool
        Whether every segment of ``plan`` is under the threshold (``total_per_fh`` ≤ it).
    reason : str
        Why it stopped, in words: "converged: …" when every segment is under the threshold,
        else "not converged: …" with the cause (max_iterations reached; stalled, no run could
        be replanned; stalled, ``patience`` iterations improved neither the largest segment
        risk nor the risk over the threshold; the Pareto method's one pass, with its runs' notes
        such as no route under the threshold, the least-risk one taken), how many segments are
        still over, which risk component dominates them, how the plan's length and largest
        segment risk changed, which plan was returned, and which segments stay over (and which
        of them start at the take-off or end at the landing, which no replanning moves).
    history : tuple of dict
        ``totals`` of the plan before the first replan and after each one (``iteration``
        0, 1, …), each with ``max_segment_per_fh`` and ``excess_per_flight`` (the risk above
        the threshold's share of the segments over it, [expected fatalities per flight],
        :func:`skyrisk.assessment.replan_loop.excess_per_flight`).
    obstacles : tuple of shapely.geometry.Polygon
        The circles placed (obstacle method; empty for the Pareto method), in the grid's CRS.
    details : dict
        Per-method particulars: the threshold, r, σ, the runs replanned per iteration, and for
        the Pareto method the hull candidates examined (length, risk, feasible) per run; for
        both, ``returned_iteration``.
    """

    method: str
    plan: FlightPlan
    table: object = field(repr=False)
    totals: dict = field(repr=False)
    iterations: int
    converged: bool
    reason: str
    history: tuple = field(default=(), repr=False)
    obstacles: tuple = field(default=(), repr=False)
    details: dict = field(default_factory=dict, repr=False)

    @property
    def length_m(self) -> float:
        """Horizontal length of the final plan [m]."""
        return float(self.totals["length_m"])

    @property
    def max_segment_per_fh(self) -> float:
        """Largest segment risk of the final plan [expected fatalities per flight hour]."""
        return float(self.totals["max_segment_per_fh"])
