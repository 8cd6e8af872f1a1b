"""One call for every replanning method: :func:`replan` over the strategies of :data:`REPLAN_STRATEGIES`.

A method is a strategy with one job (:mod:`skyrisk.assessment.replan_loop` says what one is):
``"obstacles"`` (:class:`skyrisk.assessment.obstacles.ObstacleStrategy`) puts circles on the runs
over the threshold and routes around them; ``"pareto"``
(:class:`skyrisk.assessment.pareto_replan.ParetoStrategy`) searches the risk raster within a budget
and repairs what is left. :func:`replan` checks the arguments once and hands the strategy to the
loop that all methods share (:func:`skyrisk.assessment.replan_loop.drive`).
:func:`skyrisk.assessment.obstacles.replan_obstacles` and
:func:`skyrisk.assessment.pareto_replan.replan_pareto` are the same calls with keywords.
"""

from __future__ import annotations

from skyrisk.assessment.layers import Layers
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.obstacles import ObstacleStrategy
from skyrisk.assessment.pareto_replan import ParetoStrategy
from skyrisk.assessment.replan_loop import drive
from skyrisk.assessment.replan_result import ReplanResult
from skyrisk.assessment.replanning import ReplanConditions, ReplanSetting
from skyrisk.flightplan.plan import FlightPlan

__all__ = ["replan", "REPLAN_STRATEGIES", "strategy_of"]

REPLAN_STRATEGIES = {"obstacles": ObstacleStrategy, "pareto": ParetoStrategy}
"""The strategy of each name of :data:`skyrisk.assessment.replan_result.REPLAN_METHODS` (its class;
called without arguments it is the method's defaults)."""



def strategy_of(method):
    """The strategy of ``method``: a name of :data:`REPLAN_STRATEGIES` (its defaults) or a strategy
    object as it is (e.g. ``ObstacleStrategy(patience=None)``).

    Raises
    ------
    ValueError
        For anything else (the message lists the names).
    """
    if isinstance(method, str):
        if method not in REPLAN_STRATEGIES:
            raise ValueError(f"method must be one of {', '.join(map(repr, REPLAN_STRATEGIES))} or a strategy "
                             f"object; got {method!r}")
        return REPLAN_STRATEGIES[method]()
    if isinstance(method, tuple(REPLAN_STRATEGIES.values())):
        return method
    raise ValueError(f"method must be one of {', '.join(map(repr, REPLAN_STRATEGIES))} or a strategy object "
                     f"({', '.join(c.__name__ for c in REPLAN_STRATEGIES.values())}); got {type(method).__name__}")


def replan(
    plan: FlightPlan,
    vehicle,
    scenario,
    *,
    method="obstacles",
    model: RiskModel | None = None,
    threshold: float | None = None,
    conditions: ReplanConditions | None = None,
    progress=None,
) -> ReplanResult:
    """Replan ``plan`` around its segments over the threshold with the strategy ``method``.

    Parameters
    ----------
    plan : FlightPlan
    vehicle : Vehicle or str
    scenario : Scenario, PopulationGrid or Layers
        Where it flies (:meth:`skyrisk.assessment.layers.Layers.of`); it needs a population grid,
        the lattice the routes follow.
    method : str or strategy, default "obstacles"
        A name of :data:`REPLAN_STRATEGIES`, or a strategy with other options
        (``ObstacleStrategy(max_iterations=20, patience=None)``, ``ParetoStrategy(search="hull")``).
    model : RiskModel, optional
        The risk model of the assessments (and of the Pareto method's rasters); default
        ``RiskModel()``.
    threshold : float, optional
        Acceptable risk of a segment [expected fatalities per flight hour], > 0; default
        :data:`skyrisk.assessment.options.DEFAULT_THRESHOLD_PER_FH`.
    conditions : ReplanConditions, optional
        Wind, the detours' altitude and speed, σ, the CRS of a local grid, smoothing,
        ``allow_outside``; default ``ReplanConditions()``.
    progress : callable, optional
        ``progress(fraction, message) -> bool``; returning True cancels.

    Returns
    -------
    ReplanResult

    Raises
    ------
    ValueError, skyrisk.routing.frontier.Cancelled
        As :func:`skyrisk.assessment.obstacles.replan_obstacles`: a bad argument (named in the
        message, here also ``method``, ``model`` and ``conditions``), an assessment's refusal, or
        ``progress`` returning True.
    """
    strategy = strategy_of(method)
    model = RiskModel() if model is None else model
    if not isinstance(model, RiskModel):
        raise ValueError(f"model must be a skyrisk.assessment.model.RiskModel, got {type(model).__name__}")
    layers = Layers.of(scenario, model.zones_preset)
    conditions = ReplanConditions() if conditions is None else conditions
    return drive(ReplanSetting.check(plan, vehicle, layers, model, threshold, conditions, progress), strategy, plan)
