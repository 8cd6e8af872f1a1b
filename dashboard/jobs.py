"""The dashboard's background work: one job type, and the frontier, risk and replan jobs built on it.

A :class:`BackgroundJob` runs its requests in a daemon thread, one at a time, the latest only: a
request submitted while another waits replaces it. Each request carries the job's *generation*
when it was made and its own cancel event; :meth:`BackgroundJob.invalidate` (an input changed)
moves the generation on and sets the event, so a result that arrives afterwards is dropped instead
of shown. Progress goes to the state at most every :data:`PROGRESS_INTERVAL` s (:class:`Throttle`).
An exception becomes one line for the user (a message or a note), never a traceback; unexpected
ones are logged with theirs. The work itself is an operation of :mod:`skyrisk.dashboard.ops`, run by the
state's compute (:attr:`skyrisk.dashboard.state.AppState.compute`: the kernel, or the shared worker of
``make app``); the jobs only say what to run and publish what comes back.

Results are published under the state's lock (:attr:`skyrisk.dashboard.state.AppState.lock`), which every
trait assignment and every hold of notifications takes too, so a job never interleaves with the
panel's own writes.

* :class:`FrontierJob`: the Pareto search (hull, exact, tolerance, cover, or exact around the
  selected route), route families and the route table; ``busy``, ``progress``, ``progress_message``.
* :class:`RiskJob`: :func:`skyrisk.assessment.risk.assess` of the selected route, else the path;
  ``risk_busy``, ``risk_table``, ``risk_totals``, ``risk_note``.
* :class:`ReplanJob`: :func:`skyrisk.assessment.pareto_replan.replan_pareto` or ``replan_obstacles``;
  ``replan_busy``, ``replan_message``, ``replan_result``.

"""

from __future__ import annotations

import abc
import logging
import math
import threading
import time

from skyrisk.routing.frontier import Cancelled, LabelBudgetExceeded, NoRouteError
from skyrisk.routing.route_table import refine_range, route_index

from . import _format as fmt
from .replan_summary import OUTSIDE_OFFER, is_outside_refusal, replan_summary_text

__all__ = [
    "PROGRESS_INTERVAL",
    "MAX_LABELS",
    "REFINE_WARM_START",
    "Throttle",
    "BackgroundJob",
    "FrontierJob",
    "RiskJob",
    "ReplanJob",
]

log = logging.getLogger(__name__)

PROGRESS_INTERVAL = 0.1
"""Seconds between progress updates sent to the views."""

MAX_LABELS = 6_000_000
"""Memory guard of the exact search: at most this many labels (64 bytes each, ≈ 380 MB)."""

REFINE_WARM_START = (1e-3, 1e-4)
"""Length tolerances of the passes that prepare "exact around the selected route" when a direct
search needs more than a sixth of :data:`MAX_LABELS` (:func:`skyrisk.routing.workflow.exact_part`):
on the default city's heaviest hull edges they keep every pass within MAX_LABELS and take a third
of the time; on light edges the direct search is as quick."""


class Throttle:
    """Says when to pass a progress report on: at most once every ``interval`` seconds, or when forced."""

    def __init__(self, interval: float = PROGRESS_INTERVAL):
        self.interval = interval
        self._last = 0.0

    def ready(self, force: bool = False) -> bool:
        now = time.perf_counter()
        if force or now - self._last >= self.interval:
            self._last = now
            return True
        return False


class BackgroundJob(abc.ABC):
    """One kind of long work of an :class:`~skyrisk.dashboard.state.AppState`, in a background thread.

    Subclasses set :attr:`name` (the thread's), :attr:`busy_trait` (the state's Bool that is True
    while the job has work), :attr:`failure` (how an error message starts) and implement
    :meth:`run`; the hooks :meth:`started`, :meth:`cancelled`, :meth:`failed` and
    :meth:`finished` say what the user sees.
    """

    name = "skyrisk-job"
    busy_trait = ""
    failure = "could not finish"
    memory_hint = ""

    def __init__(self, state):
        self.state = state
        self.generation = 0
        self._cancel = threading.Event()
        self._pending: dict | None = None
        self._thread: threading.Thread | None = None

    @property
    def lock(self):
        return self.state.lock

    @property
    def busy(self) -> bool:
        return bool(getattr(self.state, self.busy_trait))

    # --- control --------------------------------------------------------------------------
    def submit(self, request: dict) -> threading.Thread:
        """Run ``request`` next (replacing one not started yet); returns the job's thread.

        The request gets ``generation`` (the job's now) and ``cancel`` (its own event).
        """
        with self.lock:
            request = dict(request, generation=self.generation, cancel=threading.Event())
            self._cancel = request["cancel"]
            self._pending = request
            setattr(self.state, self.busy_trait, True)
            thread, new = self._thread, self._thread is None
            if new:  # the thread clears it, under the lock, when it stops
                thread = self._thread = threading.Thread(target=self._work, name=self.name, daemon=True)
        self.started(request)
        if new:
            thread.start()
        return thread

    def invalidate(self) -> None:
        """The inputs changed: the running request's result will be dropped (and it is asked to stop)."""
        with self.lock:
            self.generation += 1
            self._cancel.set()

    def cancel(self) -> bool:
        """Ask the running request to stop; True if one was running."""
        with self.lock:
            running = self.busy
            if running:
                self._cancel.set()
        return running

    def discard_pending(self) -> None:
        """Drop a request that has not started yet."""
        with self.lock:
            self._pending = None

    def is_current(self, request: dict) -> bool:
        """Whether ``request``'s result may still be shown (take the lock around it and the publishing)."""
        return not request["cancel"].is_set() and request["generation"] == self.generation

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until the job has no more work; True when it has none."""
        end = time.perf_counter() + (math.inf if timeout is None else timeout)
        while True:
            with self.lock:  # the thread clears itself and the busy flag together, under the lock
                thread = self._thread
            if thread is None:
                return True
            left = end - time.perf_counter()
            if left <= 0:
                return False
            thread.join(min(0.05, left))

    # --- the thread -----------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            with self.lock:
                request, self._pending = self._pending, None
                if request is None:
                    self._thread = None
                    setattr(self.state, self.busy_trait, False)
                    return
            try:
                self.run(request)
            except Cancelled:
                self.cancelled(request)
            except Exception as exc:  # never a traceback in the app: one line
                if not isinstance(exc, (ValueError, MemoryError)):
                    log.exception("%s failed", self.name)
                self.failed(request, self.error_text(request, exc))
            finally:
                self.finished(request)

    # --- what subclasses say --------------------------------------------------------------
    @abc.abstractmethod
    def run(self, request: dict) -> None:
        """Do the work of ``request`` and publish its result (raise ``Cancelled`` when it is stale)."""

    def started(self, request: dict) -> None:
        """Called in the submitting thread once ``request`` is queued."""

    def cancelled(self, request: dict) -> None:
        """``request`` stopped on :class:`skyrisk.routing.frontier.Cancelled`."""
        self.state.show_info(f"{self.name} cancelled")

    def error_text(self, request: dict, exc: Exception) -> str:
        """The one line the user reads for ``exc``."""
        if isinstance(exc, NoRouteError):
            return f"{self.failure}: no route: {exc}"
        if isinstance(exc, MemoryError):
            return f"{self.failure}: out of memory{self.memory_hint}"
        if isinstance(exc, ValueError):
            return f"{self.failure}: {exc}"
        return f"{self.failure}: {type(exc).__name__}: {exc}"

    def failed(self, request: dict, text: str) -> None:
        """``request`` raised; ``text`` is :meth:`error_text`."""
        self.state.show_error(text)

    def finished(self, request: dict) -> None:
        """Called in the job's thread after ``request``, whatever happened."""


# --- the Pareto frontier ------------------------------------------------------------------------


def _endpoints(state):
    """The path's first and last vertices, checked to lie inside the grid (ValueError else)."""
    if len(state.path) < 2:
        raise ValueError("the frontier runs from the path's first vertex to its last: draw a path "
                         "with at least two vertices first")
    start, goal = tuple(state.path[0]), tuple(state.path[-1])
    g = state.grid
    for name, (x, y) in (("start", start), ("goal", goal)):
        if not g.contains(x, y):
            xmin, ymin, xmax, ymax = g.bounds
            raise ValueError(
                f"the {name} (the path's {'first' if name == 'start' else 'last'} vertex) at "
                f"({x:,.1f}, {y:,.1f}) m lies outside the grid [{xmin:,.0f}, {xmax:,.0f}] × "
                f"[{ymin:,.0f}, {ymax:,.0f}] m; move it inside"
            )
    return start, goal


class FrontierJob(BackgroundJob):
    """The Pareto search from the path's first vertex to its last, its families and route table.

    The result arrives in ``frontier``, then the route table's union exposure and EFR in
    ``route_table``; progress in ``progress`` / ``progress_message``; errors in ``message``.
    """

    name = "skyrisk-frontier"
    busy_trait = "busy"
    failure = "could not compute the frontier"
    memory_hint = "; use the hull or a larger tolerance"

    def compute(self) -> threading.Thread | None:
        """Start the search of ``state.method``; None (and a message) when nothing was started."""
        s = self.state
        with self.lock:
            if self.busy:
                s.show_error("a frontier computation is already running: wait for it or cancel it")
                return None
            try:
                start, goal = _endpoints(s)
            except ValueError as exc:
                s.show_error(exc)
                return None
            return self.submit(dict(scenario=s.scenario, r=s.r, sigma=s.sigma, weight=s.weight, method=s.method,
                                    tolerance=s.tolerance if s.method == "tolerance" else 0.0,
                                    start=start, goal=goal, no_fly=tuple(s.geozones_no_fly)))

    def refine(self) -> threading.Thread | None:
        """Start "exact around the selected route"; None (and a message) when nothing was started."""
        s = self.state
        with self.lock:
            if self.busy:
                s.show_error("a frontier computation is already running: wait for it or cancel it")
                return None
            base = s.frontier
            if base is None or s.selected_route is None:
                s.show_error("select a route of the frontier first (click a point of the Pareto plot)")
                return None
            if base.method == "exact":
                s.show_error("this frontier is already exact")
                return None
            k = s.selected_route
            length_range, _ = refine_range(base, k)
            return self.submit(dict(scenario=s.scenario, r=s.r, sigma=s.sigma, weight=s.weight, method="refine",
                                    start=base.start, goal=base.goal, base=base, k=k, range=length_range,
                                    known={rt.path: row for rt, row in zip(base.routes, s.route_table)},
                                    selected=base.routes[k], no_fly=tuple(s.geozones_no_fly)))

    def started(self, request):
        self.state.progress = 0.0
        self.state.progress_message = "starting"

    def run(self, request):
        s, cancel = self.state, request["cancel"]
        throttle = Throttle()

        def report(fraction, text, force=False) -> bool:
            if throttle.ready(force):
                s.progress = min(1.0, max(0.0, float(fraction)))
                s.progress_message = str(text)
            return cancel.is_set()

        def publish(kind, frontier):
            with self.lock:  # the inputs may have changed meanwhile: then the result is stale
                if not self.is_current(request) or scenario is not s.scenario:
                    raise Cancelled("inputs changed")
                s.frontier = frontier
                if method == "refine":  # keep the route selected that was refined around
                    s.selected_route = route_index(frontier, request["selected"])
            request["published"] = frontier
            groups = len({rt.family for rt in frontier.routes})
            avoided = (f", avoiding {fmt.count(len(request['no_fly']), 'restricted zone')}"
                       if request["no_fly"] else "")
            # Start and goal snap to the nearest vertex of G_σ: said only when it is more than a few metres.
            snapped = max(frontier.start_snap_m, frontier.goal_snap_m)
            moved = (f"; start and goal moved {frontier.start_snap_m:.0f} m and {frontier.goal_snap_m:.0f} m to the "
                     "nearest points routes run through" if snapped > 10 else "")
            s.show_info(
                f"{fmt.count(len(frontier.routes), 'route')} from start to goal in {time.perf_counter() - t0:.1f} s"
                f"{avoided}, in {fmt.count(groups, 'group')} (told under the plot): click one on the plot or in "
                f"the list to see it on the map{moved}"
                + (f"; {frontier.stats['note']}" if frontier.stats.get("note") else "")
            )

        t0 = time.perf_counter()
        scenario, method = request["scenario"], request["method"]
        args = {key: request[key] for key in ("scenario", "r", "sigma", "weight", "method", "start", "goal")}
        if request["no_fly"]:  # plain WKB: the worker rebuilds the polygons
            args["no_fly"] = list(request["no_fly"])
        if method == "refine":
            args.update(base=request["base"], k=request["k"], known=request["known"])
        else:
            args.update(tolerance=request["tolerance"])
        rows = s.compute.run("frontier", args, report=report, cancel=cancel, emit=publish)
        frontier = request.get("published")
        with self.lock:
            if frontier is not None and s.frontier is frontier:
                s.route_table = rows

    def cancelled(self, request):
        s, frontier = self.state, request.get("published")
        if frontier is not None and s.frontier is frontier:
            s.show_info("route table cancelled: its union exposure and EFR stay empty")
        elif request["generation"] != self.generation:
            s.show_info("the inputs changed during the computation, so its result was dropped; compute again")
        else:
            s.show_info("frontier computation cancelled")

    def error_text(self, request, exc):
        if isinstance(exc, NoRouteError):
            return f"no route: {exc}"
        if isinstance(exc, LabelBudgetExceeded):
            if request["method"] == "refine":
                lo, hi = request["range"]
                text = (f"the exact frontier between {lo:,.0f} m and {hi:,.0f} m needs more than {MAX_LABELS:,} "
                        "labels (memory guard); select a route elsewhere on the frontier, or use method "
                        "'tolerance'")
            else:
                text = (f"the exact search needs more than {MAX_LABELS:,} labels (memory guard); use the hull, "
                        "select a route and press 'exact around the selected route', or method 'tolerance' "
                        "with a larger tolerance")
            return f"{self.failure}: {text}"
        if request.get("no_fly") and isinstance(exc, ValueError) and "no-fly area" in str(exc):
            return (f"{self.failure}: {exc}; the no-fly areas include the prohibited geozones: move the path's "
                    "first or last vertex out of them")
        return super().error_text(request, exc)

    def finished(self, request):
        s, frontier = self.state, request.get("published")
        s.progress = 1.0 if frontier is not None and s.frontier is frontier else 0.0
        s.progress_message = ""


# --- the comprehensive risk ---------------------------------------------------------------------


class RiskJob(BackgroundJob):
    """:func:`skyrisk.assessment.risk.assess` of what ``state.risk_vertices()`` names, the latest request only.

    A threshold change alone only flags the segments again, at once (no assessment). An error
    becomes ``risk_note``, not a message: the table is a readout, not an action.
    """

    name = "skyrisk-assess"
    busy_trait = "risk_busy"

    def __init__(self, state):
        super().__init__(state)
        self.key = None  # the inputs of the state's risk_table except the threshold

    def request(self) -> None:
        """Assess the state's current plan (the state's risk observer calls this)."""
        s = self.state
        with self.lock:
            self.invalidate()
            try:
                xy, source = s.risk_vertices()
            except ValueError as exc:
                self.discard_pending()
                self.publish(None, "", str(exc), key=None)
                return
            key = (id(s.scenario), s.vehicle, s.wind_speed, s.wind_from, s.altitude, source,
                   xy.tobytes(), s.zones_preset, s.critical_area_model, id(s.geozones_data))
            table = s.risk_table
            if table is not None and key == self.key:
                # Only the threshold changed: flag again, no new assessment.
                self.discard_pending()
                table = table.copy()
                table["over_threshold"] = table["total_per_fh"].to_numpy() > s.threshold
                table.attrs = dict(s.risk_table.attrs, threshold_per_fh=s.threshold)
                self.publish(table, source, s.risk_note, key=key, lonlat=s.risk_lonlat,
                             totals=s.compute.run("totals", {"table": table}), geozones=s.risk_geozones)
                return
            self.submit(dict(xy=xy, source=source, key=key, scenario=s.scenario, vehicle=s.vehicle,
                             wind_speed=s.wind_speed, wind_from=s.wind_from, threshold=s.threshold,
                             zones_preset=s.zones_preset, critical_area_model=s.critical_area_model,
                             geozones=s.geozones_data))

    def run(self, request):
        s, source, scenario = self.state, request["source"], request["scenario"]
        plan = s.make_plan(request["xy"], source)
        args = dict(scenario=scenario, plan=plan, vehicle=request["vehicle"], zones_preset=request["zones_preset"],
                    wind_speed=request["wind_speed"], wind_from=request["wind_from"], threshold=request["threshold"],
                    critical_area_model=request["critical_area_model"])
        if request["geozones"] is not None:  # the file's bytes: plain data for the worker
            args["geozones"] = request["geozones"]
        out = s.compute.run("assess", args, cancel=request["cancel"])
        table = out["table"]
        outside = table.attrs["outside_fraction"]
        notes = []
        if outside > 0:
            notes.append(f"{outside:.1%} of the ground risk area lies outside the population data and counts "
                         "nobody: these risks are lower bounds")
        met = out.get("geozones") or []
        if any(m["time_assumed_active"] for m in met):
            notes.append("time-limited geozones are listed as active (no departure time is set)")
        if any(m["flat_ground_assumed"] for m in met):
            notes.append("geozone limits above mean sea level were read over flat ground at 0 m AMSL")
        with self.lock:
            if self.is_current(request):  # else stale: a newer request is pending (or was answered at once)
                self.publish(table, source, "; ".join(notes), key=request["key"], lonlat=out["lonlat"],
                             totals=out["totals"], geozones=[m["geozones"] for m in met])

    def error_text(self, request, exc):
        return f"could not assess the {request['source']}: {exc}"

    def failed(self, request, text):
        with self.lock:
            if self.is_current(request):
                self.publish(None, "", text, key=None)

    def publish(self, table, source: str, note: str, key, lonlat=(), totals=None, geozones=()) -> None:
        """Show ``table`` (or none) with its ``totals`` (:func:`skyrisk.dashboard.ops.totals`), source, note
        and the geozones each segment crosses (call under the lock)."""
        s = self.state
        self.key = key
        s.risk_lonlat = [list(p) for p in lonlat]
        with s.hold_trait_notifications():
            s.risk_geozones = [list(g) for g in geozones]
            s.risk_source = source
            s.risk_note = note
            s.risk_totals = totals
            s.risk_table = table


# --- replanning -----------------------------------------------------------------------------------


class ReplanJob(BackgroundJob):
    """Replanning of the assessed plan around its segments over the threshold.

    The result arrives in ``replan_result``; why it stopped, or an error, in ``message`` (error
    level when it did not converge). Any change of the plan's inputs drops a running one
    (:meth:`drop`).
    """

    name = "skyrisk-replan"
    busy_trait = "replan_busy"
    failure = "could not replan"

    def start(self, allow_outside: bool = False) -> threading.Thread | None:
        """Start replanning the state's risk plan; None (and a message) when nothing was started.

        ``allow_outside``: a plan reaching beyond the population data is replanned anyway, nobody
        counted there (what "replan anyway" does after the refusal, ``state.replan_outside_offer``).
        """
        s = self.state
        with self.lock:
            if self.busy:
                s.show_error("a replanning is already running: wait for it")
                return None
            try:
                plan, source = s.risk_plan()
            except ValueError as exc:
                s.show_error(exc)
                return None
            if not s.risk_busy and s.risk_table is not None and not bool(s.risk_table["over_threshold"].any()):
                s.show_info(f"every segment of the {source} is already under the threshold "
                            f"({s.threshold:.3g} per flight hour): nothing to replan")
                return None
            return self.submit(dict(plan=plan, source=source, scenario=s.scenario, vehicle=s.vehicle,
                                    threshold=s.threshold, wind_speed=s.wind_speed, wind_from=s.wind_from,
                                    method=s.replan_method, sigma=s.sigma, altitude=s.altitude,
                                    speed=s.cruise_speed(), zones_preset=s.zones_preset,
                                    critical_area_model=s.critical_area_model, allow_outside=bool(allow_outside)))

    def drop(self) -> None:
        """The plan's inputs changed: drop the running replanning's result and the shown one."""
        self.invalidate()
        if self.state.replan_result is not None:
            self.state.replan_result = None
        if self.state.replan_outside_offer:
            self.state.replan_outside_offer = False

    def started(self, request):
        self.state.replan_result = None
        self.state.replan_outside_offer = False
        self.state.replan_message = f"replanning the {request['source']} ({request['method']})"

    def run(self, request):
        s, cancel = self.state, request["cancel"]
        throttle = Throttle()

        def progress(fraction, text, force=False):
            if throttle.ready(force):
                s.replan_message = str(text)
            return cancel.is_set()

        t0 = time.perf_counter()
        args = {key: request[key] for key in ("scenario", "plan", "method", "vehicle", "threshold", "zones_preset",
                                              "wind_speed", "wind_from", "altitude", "speed", "sigma",
                                              "critical_area_model")}
        if request["allow_outside"]:
            args["allow_outside"] = True
        result = s.compute.run("replan", args, report=progress, cancel=cancel)
        with self.lock:
            if not self.is_current(request):
                raise Cancelled("inputs changed")
            s.replan_result = result
        # Not meeting the threshold everywhere is a finding, not an error: it says what was found and why.
        s.show_info(replan_summary_text(result, request["source"], time.perf_counter() - t0))

    def failed(self, request, text):
        if is_outside_refusal(text) and not request["allow_outside"]:
            with self.lock:
                if self.is_current(request):
                    self.state.replan_outside_offer = True
            self.state.show_info(OUTSIDE_OFFER[0].upper() + OUTSIDE_OFFER[1:])
            return
        super().failed(request, text)

    def cancelled(self, request):
        self.state.show_info("the route or its inputs changed during the replanning, so its result was dropped")

    def finished(self, request):
        self.state.replan_message = ""

