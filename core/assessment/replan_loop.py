"""The loop every replanning method shares: assess, ask a strategy for a new plan, re-assess, and
stop when every segment is under the threshold, after ``max_iterations`` steps, after
``patience`` steps in a row that lowered neither the largest segment risk nor the risk over the
threshold (:func:`excess_per_flight`) below their lowest so far
(:func:`iterations_without_progress`), or when the strategy can do no more. A replanning that
does not converge returns, for a strategy that ``keeps_best``, the plan of its lowest largest
segment risk, and its reason says why it stopped, what is left over and which segments stay
over (:func:`skyrisk.assessment.replanning.over_segments`).

A *strategy* is an object with one job, a new plan from the last one (the methods are
:class:`skyrisk.assessment.obstacles.ObstacleStrategy` and
:class:`skyrisk.assessment.pareto_replan.ParetoStrategy`, by name in
:data:`skyrisk.assessment.replan_driver.REPLAN_STRATEGIES`). It has

* ``name`` (one of :data:`skyrisk.assessment.replan_result.REPLAN_METHODS`), ``label`` (the
  prefix of its progress messages), ``max_iterations`` (int ≥ 1), ``patience`` (int ≥ 1 or
  None: steps without progress before it stops), ``keeps_best`` (whether a
  replanning that does not converge returns its best iteration rather than its last) and
  ``patience_text`` (why a stop for patience happens, in words);
* ``start(setting) -> state``, called once, before the first step (what it builds for all
  steps: G_σ, rasters);
* ``step(setting, state, plan, table, iteration) -> Step``;
* ``converged_text(state, iterations)``, ``details(setting, state)`` (a dict; ``state`` is None
  when no step was taken) and ``obstacles(state)`` (a tuple of polygons).

:func:`drive` owns the rest: the history of :func:`skyrisk.assessment.replanning.replan_summary`,
progress and cancelling, the stopping rules, the best plan, and the reason in words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skyrisk.assessment.replan_result import ReplanResult
from skyrisk.assessment.replanning import ReplanSetting, over_segments, replan_summary, report_or_cancel, still_over
from skyrisk.flightplan.plan import FlightPlan

__all__ = ["DEFAULT_PATIENCE"]  # the engine of skyrisk.assessment.replan_driver.replan and the public replanners

DEFAULT_PATIENCE = 2
"""Steps of the obstacle method in a row that lower neither the largest segment risk nor the risk
over the threshold below their lowest so far before it stops. On the dashboard's demo city the
first detour has the lowest largest segment risk and the second the least risk over the threshold;
the detours after run through denser districts (10 iterations, 6.7–7.9 s, ended no better; now 4,
2.4 s through the dashboard, ``benchmarks/replan.py``). Two, not one: a small circle's first detour can raise both before the next one
clears the hot spot (``obstacle_scale=0.1`` on the block of tests/test_replan.py)."""


def excess_per_flight(table, limit: float) -> float:
    """The risk a plan carries above what the threshold allows its segments [expected fatalities
    per flight]: Σ over the segments over ``limit`` of ``total_per_flight − limit · duration_s /
    3600``. 0 exactly when every segment is under the threshold; a replanning makes progress
    when it falls (the largest segment risk alone can rise while it does: a detour's short
    segments inside a hot spot have a high rate but carry little risk)."""
    per_fh = table["total_per_fh"].to_numpy(dtype=float)
    per_flight = table["total_per_flight"].to_numpy(dtype=float)
    hours = table["duration_s"].to_numpy(dtype=float) / 3600.0
    over = per_fh > limit
    return float(math.fsum(np.maximum(per_flight[over] - limit * hours[over], 0.0)))


def iterations_without_progress(history) -> int:
    """Iterations since the last that made progress: a ``max_segment_per_fh`` or an
    ``excess_per_flight`` below that of every earlier entry of ``history`` (entry 0, the plan as
    given, counts as progress)."""
    last = 0
    for key in ("max_segment_per_fh", "excess_per_flight"):
        values = [h[key] for h in history]
        last = max(last, values.index(min(values)))
    return len(history) - 1 - last


@dataclass(frozen=True)
class Step:
    """What one step of a strategy did.

    Attributes
    ----------
    plan : FlightPlan or None
        The new plan; None when nothing could be replanned (``stop`` says why).
    table : GeoDataFrame, optional
        Its assessment, when the strategy has it already (else the driver assesses it).
    final : bool
        The strategy has no further step (``stop`` says what it did, if segments stay over).
    stop : str
        Why the replanning ends here, for the reason.
    notes : tuple of str
        Remarks for the reason (e.g. a run kept).
    """

    plan: FlightPlan | None
    table: object = None
    final: bool = False
    stop: str = ""
    notes: tuple = ()


class _Run:
    """The state of one replanning in :func:`drive`."""

    def __init__(self, s: ReplanSetting, strategy, plan: FlightPlan):
        self.s, self.strategy, self.state = s, strategy, None
        self.plan, self.table = plan, s.table0
        self.history = [self.summary(0)]
        self.plans = [(plan, self.table)]  # per iteration, to return the best one when not converging
        self.iterations, self.notes, self.stop = 0, [], ""

    def summary(self, iteration: int) -> dict:
        """:func:`replan_summary` of the current table, with ``excess_per_flight``."""
        out = replan_summary(self.table, iteration)
        out["excess_per_flight"] = excess_per_flight(self.table, self.s.limit)
        return out

    def over(self) -> bool:
        return bool(self.table["over_threshold"].to_numpy(dtype=bool).any())

    def stop_cause(self) -> str:
        """Why no further step is taken ("" to take one)."""
        k, strategy = self.iterations, self.strategy
        if k >= strategy.max_iterations:
            return f"max_iterations ({strategy.max_iterations}) reached"
        idle = iterations_without_progress(self.history)
        if strategy.patience is not None and idle >= strategy.patience:
            best = self.best()
            return (f"stalled: {idle} iterations improved neither the largest segment risk (its lowest, "
                    f"{self.history[best]['max_segment_per_fh']:.3g} per flight hour, at iteration {best}) nor "
                    f"the risk over the threshold: {strategy.patience_text}")
        return ""

    def best(self) -> int:
        """The iteration of the lowest largest segment risk (the later one of equals)."""
        return min(range(len(self.history)), key=lambda k: (self.history[k]["max_segment_per_fh"], -k))

    def advance(self) -> bool:
        """Take one step; False when the replanning stops (``self.stop`` says why)."""
        if self.state is None:
            self.state = self.strategy.start(self.s)
        step = self.strategy.step(self.s, self.state, self.plan, self.table, self.iterations)
        self.notes.extend(step.notes)
        if step.plan is None:
            self.stop = step.stop
            return False
        self.plan = step.plan
        self.table = step.table if step.table is not None else self.s.assess(step.plan)
        self.iterations += 1
        self.history.append(self.summary(self.iterations))
        self.plans.append((self.plan, self.table))
        report_or_cancel(self.s.progress, min(1.0, self.iterations / self.strategy.max_iterations),
                         f"{self.strategy.label}: iteration {self.iterations}, "
                         f"{int(self.table['over_threshold'].sum())} segment(s) over")
        if step.final:
            self.stop = step.stop
            return False
        return True


def drive(s: ReplanSetting, strategy, plan: FlightPlan) -> ReplanResult:
    """Replan ``plan`` (assessed already: ``s.table0``) with ``strategy`` until every segment is
    under the threshold or a stopping rule holds (see the module docstring).

    Returns
    -------
    ReplanResult
        ``method`` the strategy's name; ``details`` the strategy's, with ``returned_iteration``.
    """
    run = _Run(s, strategy, plan)
    report_or_cancel(s.progress, 0.0, f"{strategy.label}: assessed the plan")
    while run.over():
        run.stop = run.stop_cause()
        if run.stop or not run.advance():
            break
    result = _result(run)
    report_or_cancel(s.progress, 1.0, f"{strategy.label}: done")
    return result


def _result(run: _Run) -> ReplanResult:
    """The result of a finished run: its best plan when it did not converge and the strategy keeps
    the best, and the reason in words."""
    s, strategy = run.s, run.strategy
    converged = not run.over()
    returned = run.iterations
    if converged:
        reason = "converged: every segment is under the threshold " + (
            "already" if run.iterations == 0 else strategy.converged_text(run.state, run.iterations))
    else:
        if strategy.keeps_best:  # detours can make a plan worse
            returned = run.best()
        run.plan, run.table = run.plans[returned]
        reason = f"not converged: {run.stop}; " + still_over(run.table, s.limit, run.history[0])
        if returned != run.iterations:
            reason += (f"; returned the plan of iteration {returned}"
                       f"{' (the original)' if returned == 0 else ''}, the lowest largest segment risk of all "
                       f"(the last iteration's was {run.history[-1]['max_segment_per_fh']:.3g} per flight hour)")
        reason += f"; {over_segments(run.table)}"
    if run.notes:
        reason += "; " + "; ".join(run.notes)
    details = dict(strategy.details(s, run.state), returned_iteration=returned)
    return ReplanResult(strategy.name, run.plan, run.table, replan_summary(run.table), run.iterations, converged,
                        reason, tuple(run.history), strategy.obstacles(run.state), details)
