"""The dashboard's state: one traitlets model that every view observes and writes to.

:class:`AppState` imports no widget library, so it can be driven from plain Python (tests, a
notebook without a front end) exactly as the views drive it. Inputs are validated with
``@validate`` and raise :class:`traitlets.TraitError` with a message that names the input, the
value and what would be valid; the views catch it and show it as :attr:`AppState.message`.
Derived values are recomputed by one observer per group, listing all of the group's inputs:

* ``exposure`` (length, additive and union people, EFR, outside fraction of the drawn path)
  ← ``path``, ``r``, ``scenario``;
* ``r`` when ``r_mode == "vehicle"`` ← ``r_mode``, ``vehicle``, ``altitude``, ``wind_speed``,
  ``impact_rule`` (:func:`skyrisk.models.impact.impact_radius`);
* ``geozones_no_fly`` (the polygons of the loaded geozones that routes avoid, WKB in the grid's
  CRS) ← ``geozones``, ``scenario``;
* ``frontier`` is cleared (and a running search cancelled) ← ``scenario``, ``r``, ``sigma``,
  ``weight``, ``geozones_no_fly``;
* ``route_table`` and ``selected_route`` ← ``frontier`` (the table's union exposure and EFR
  follow from the background job);
* ``selected_exposure`` ← ``selected_route``, ``frontier``;
* ``risk_table`` (:func:`skyrisk.assessment.risk.assess` of the selected route, else the drawn path) and
  ``risk_totals``, with ``replan_result`` cleared ← ``path``, ``selected_route``, ``frontier``,
  ``scenario``, ``vehicle``, ``altitude``, ``wind_speed``, ``wind_from``, ``threshold``,
  ``zones_preset`` (the zone classes and Tables I–II: the paper's by default), ``critical_area_model``,
  ``geozones`` (assessed by the risk job, the latest request only; a threshold change only re-flags);
  ``risk_geozones`` (the geozones each segment of it crosses) with them.

U-space geozones (:meth:`AppState.load_geozones`, EUROCAE ED-269 JSON or ED-318 GeoJSON,
:mod:`skyrisk.models.airspace.geozones`) are read here, in the kernel, and reach the compute as plain
data only: the frontier gets the polygons to avoid as WKB in the grid's CRS (those of
:data:`GEOZONE_AVOID`, whatever their height band and times: a route is planned in 2-D), the risk
assessment the file's bytes (it lists the zones each segment meets at its altitude, by
:func:`skyrisk.models.airspace.geozones.segment_geozones`; without a departure time a time-limited zone
counts as active, and the risk note says so).

The long work (the frontier, the risk assessment, the replanning) runs in the background jobs of
:mod:`skyrisk.dashboard.jobs`; the downloads are built by :mod:`skyrisk.dashboard.exports`; G_σ is cached by
:class:`skyrisk.dashboard.graphs.GraphCache`.

Coordinates are the grid's CRS in metres throughout; the map view converts at its edge.
"""

from __future__ import annotations

import contextlib
import math
import threading
from dataclasses import replace

import numpy as np
from traitlets import (
    Bool,
    Dict,
    Enum,
    Float,
    HasTraits,
    Instance,
    Int,
    List,
    TraitError,
    Unicode,
    observe,
    validate,
)

from skyrisk.assessment.options import DEFAULT_THRESHOLD_PER_FH
from skyrisk.exposure.weights import DEFAULT_WEIGHT, WEIGHTS
from skyrisk.flightplan.formats import ReadOptions, format_of, read_plan_bytes
from skyrisk.flightplan.geojson import KeywordError
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.models import (
    CRITICAL_AREA_MODELS,
    DEFAULT_ZONE_PRESET,
    IMPACT_RADIUS_RULES,
    VEHICLES,
    ZONE_PRESETS,
    impact_radius,
)
from skyrisk.ranges import check_range
from skyrisk.routing.frontier import Frontier
from skyrisk.routing.route_table import REFINED, frontier_certificate, route_rows
from skyrisk.scenarios.base import Scenario

from . import _format as fmt
from . import exports
from .compute import WorkerGone, default_compute
from .exports import RISK_TABLE_COLUMNS
from .jobs import MAX_LABELS, REFINE_WARM_START, FrontierJob, ReplanJob, RiskJob

__all__ = [
    "AppState",
    "ROUTE_METHODS",
    "R_MODES",
    "MAX_SIGMA_CELLS",
    "MAX_PATH_VERTICES",
    "MAX_UPLOAD_BYTES",
    "MAX_GEOZONES_BYTES",
    "GEOZONE_AVOID",
    "MAX_LABELS",
    "EXPOSURE_KEYS",
    "REPLAN_METHODS",
    "REFINED",
    "REFINE_WARM_START",
    "RISK_TABLE_COLUMNS",
    "ZONES_PRESETS",
    "frontier_certificate",
]

ROUTE_METHODS = ("hull", "exact", "tolerance", "cover")
"""Frontier methods: the lower convex hull, the exact frontier, the exact frontier within a tolerance,
a certified ε-cover of it (:func:`skyrisk.routing.cover.certified_cover` at its default ε = 0.5 %, ε_l = 0.1 %)."""

R_MODES = ("manual", "vehicle")
"""Where r comes from: the slider, or the vehicle's descent (:func:`skyrisk.models.impact.impact_radius`)."""

MAX_SIGMA_CELLS = 8
"""Largest σ offered, in cells: G_σ's memory grows with σ² (≈ 120 offsets at 8 cells)."""

MAX_PATH_VERTICES = 5000
"""Most vertices a path may have (a drawn path has tens; an adopted route a few hundred)."""

MAX_UPLOAD_BYTES = 1_000_000
"""Largest flight-plan upload read [bytes] (a flight plan is a few kB)."""

MAX_GEOZONES_BYTES = 8_000_000
"""Largest geozones upload read [bytes]: a city's or a small country's ED-269 file is tens of kB to a
few MB; the risk job sends the file to the compute with each assessment."""

GEOZONE_AVOID = ("PROHIBITED",)
"""Restrictions of the geozones that frontier routes never enter (as ``skyrisk pareto --geozones``)."""

EXPOSURE_KEYS = ("length_m", "people_additive", "people_buffer", "people_union", "efr_per_flight_hour",
                 "outside_fraction")
"""The numbers of :attr:`AppState.exposure` (those of :class:`skyrisk.exposure.path.PathExposure`)."""

REPLAN_METHODS = ("obstacles", "pareto")
"""Replanning methods: :func:`skyrisk.assessment.obstacles.replan_obstacles` and :func:`skyrisk.assessment.pareto_replan.replan_pareto`."""

ZONES_PRESETS = tuple(ZONE_PRESETS)
"""Zone presets the risk assessment can use (:data:`skyrisk.models.zone_presets.ZONE_PRESETS`): ``"su2022"``, the
paper's Tables I–II as published (default), and ``"skyrisk"``, this project's classes."""

def _in_physical_range(name: str, value: float) -> float:
    """``value`` if it lies in its range of :data:`skyrisk.ranges.PHYSICAL_RANGES`, else a
    TraitError with that range and its reason."""
    try:
        return check_range(name, value)
    except ValueError as exc:
        raise TraitError(str(exc)) from None


def _finite(name: str, value, unit: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise TraitError(f"{name} must be a finite number [{unit}], got {value!r}") from None
    if not math.isfinite(out):
        raise TraitError(f"{name} must be a finite number [{unit}], got {value!r}")
    return out


INPUTS = frozenset({"scenario", "path", "r", "r_mode", "vehicle", "impact_rule", "altitude", "wind_speed",
                    "wind_from", "sigma", "method", "weight", "tolerance", "selected_route", "threshold",
                    "replan_method", "zones_preset", "critical_area_model", "geozones"})
"""The traits a user sets: a change of one clears an error shown before it (fresh state)."""


def _ends(path) -> tuple | None:
    """A path's first and last vertices, or None without two."""
    return (tuple(path[0]), tuple(path[-1])) if len(path) >= 2 else None


def _differs(old, new) -> bool:
    """Whether assigning ``new`` changes a trait holding ``old`` (arrays and odd types: assume so)."""
    try:
        return bool(old != new)
    except (TypeError, ValueError):
        return True


def _geozone_text(error) -> str:
    """A reader's message or warning about an upload, on one line, without the reader's name for the
    bytes (the panel's message names the file)."""
    text = " ".join(str(error).split())
    return text.removeprefix("the geozone bytes: ").replace("the geozone bytes", "the file")


class AppState(HasTraits):
    """Everything the dashboard shows and edits, for one scenario.

    Parameters
    ----------
    scenario : skyrisk.scenarios.base.Scenario, optional
        Default :func:`skyrisk.scenarios.registry.default_scenario` (from the compute). The path starts
        as the scenario's start → goal, r and σ as its defaults.
    compute : skyrisk.dashboard.compute.LocalCompute or skyrisk.dashboard.compute.WorkerCompute, optional
        Where the exposure, frontier, risk and replanning are computed (default
        :func:`skyrisk.dashboard.compute.default_compute`: the worker of ``make app``, else this process).
    **kwargs
        Initial values of other traits (e.g. ``r=80.0``), applied after the scenario.

    Notes
    -----
    :meth:`compute_frontier` runs the Pareto search in a background thread (:mod:`skyrisk.dashboard.jobs`);
    progress, results and errors arrive as trait changes (``progress``, ``frontier``, ``message``).
    Traits set from that thread notify observers in that thread.

    Attributes
    ----------
    lock : threading.RLock
        Taken by every trait assignment and every hold of notifications; the jobs publish under it.
    graphs : skyrisk.dashboard.graphs.GraphCache
        G_σ of the current scenario.
    risk_lonlat : list
        [[lon, lat], ...] of the assessed plan's points (segment k: k → k + 1).
    """

    # --- inputs -------------------------------------------------------------------------
    scenario = Instance(Scenario, help="The scenario: grid, default start, goal, r, σ, vehicle.")
    path = List(help="The editable path: vertices [[x, y], ...] in the grid's CRS [m].")
    r = Float(120.0, help="Impact half-width r [m].")
    r_mode = Enum(R_MODES, default_value="manual", help="'manual' (slider) or 'vehicle' (descent model).")
    vehicle = Unicode("delivery_drone", help="Vehicle name (skyrisk.models.vehicles.VEHICLES).")
    impact_rule = Unicode("descent", help="Rule of skyrisk.models.impact.impact_radius: 'descent' or 'easa_1to1'.")
    altitude = Float(50.0, help="Flight altitude above ground [m].")
    wind_speed = Float(0.0, help="Wind speed [m/s].")
    wind_from = Float(0.0, help="Direction the wind blows from [deg clockwise from north].")
    sigma = Float(65.0, help="Neighbourhood radius σ of G_σ [m].")
    method = Enum(ROUTE_METHODS, default_value="hull", help="'hull', 'exact', 'tolerance' or 'cover'.")
    weight = Enum(WEIGHTS, default_value=DEFAULT_WEIGHT,
                  help="People counted per edge of G_σ: 'buffer' (the buffer bound, never below the people "
                       "under a route) or 'rectangle' (the paper's no-cap rectangles).")
    tolerance = Float(0.0, help="Tolerance δ of method 'tolerance' [persons].")
    selected_route = Int(None, allow_none=True, help="Index of the selected frontier route, or None.")

    # --- results and derived values -------------------------------------------------------
    frontier = Instance(Frontier, allow_none=True, help="The last computed frontier, or None.")
    route_table = List(help="One dict per frontier route: index, length_m, people, on_hull, family, "
                            "people_union, efr_per_flight_hour (the last two None until computed).")
    selected_exposure = Dict(default_value=None, allow_none=True,
                             help="The selected route's numbers: EXPOSURE_KEYS plus index, people (additive), "
                                  "on_hull, family, vertices; or None.")
    exposure = Dict(default_value=None, allow_none=True, help="Exposure of the path (EXPOSURE_KEYS), or None.")
    busy = Bool(False, help="Whether a frontier computation is running.")
    progress = Float(0.0, help="Progress of the running computation, 0…1.")
    progress_message = Unicode("", help="What the running computation is doing.")
    message = Unicode("", help="Information or an error for the user.")
    message_level = Enum(("info", "error"), default_value="info")

    # --- comprehensive risk ---------------------------------------------------------------
    threshold = Float(DEFAULT_THRESHOLD_PER_FH,
                      help="Acceptable risk of a segment [expected fatalities per flight hour], > 0.")
    replan_method = Enum(REPLAN_METHODS, default_value="pareto",
                         help="'pareto' (default: converges on the demo in seconds) or 'obstacles'.")
    zones_preset = Enum(ZONES_PRESETS, default_value=DEFAULT_ZONE_PRESET,
                        help="Zone classes and their density weights and shelter factors (skyrisk.models.zone_presets.ZONE_PRESETS): "
                             "'su2022' (Su, Xu, Inalhan 2022, Tables I-II as published) or 'skyrisk'.")
    critical_area_model = Enum(CRITICAL_AREA_MODELS, default_value="dalamagkidis",
                               help="A person's exposed area of an impact (skyrisk.models.ground_risk.CRITICAL_AREA_MODELS).")
    risk_source = Unicode("", help="What risk_table assesses: 'route k', 'path', or '' (nothing).")
    risk_table = Instance(object, allow_none=True,
                          help="skyrisk.assessment.risk.assess of the selected route, else of the path (a GeoDataFrame), or None.")
    risk_totals = Dict(default_value=None, allow_none=True, help="skyrisk.assessment.risk.assessment_totals of risk_table, or None.")
    risk_note = Unicode("", help="Why there is no risk table (no path, no CRS, an error), what to know about the "
                                 "one shown (part of it outside the population data), or ''.")
    risk_busy = Bool(False, help="Whether the background worker is assessing the route.")
    replan_result = Instance(object, allow_none=True, help="The last skyrisk.assessment.replanning.ReplanResult, or None.")
    replan_busy = Bool(False, help="Whether a replanning is running.")
    replan_message = Unicode("", help="What the running replanning is doing.")
    replan_outside_offer = Bool(False, help="Whether the last replanning refused a plan reaching beyond the population "
                                            "data, so that the panel offers replan(allow_outside=True).")

    # --- U-space geozones -------------------------------------------------------------------
    geozones = Instance(object, allow_none=True,
                        help="The loaded geozones (skyrisk.models.airspace.geozones.GeoZones), or None.")
    geozones_data = Instance(bytes, allow_none=True, help="The loaded geozones file's bytes (what the compute reads), or None.")
    geozones_name = Unicode("", help="The loaded geozones file's name, or ''.")
    geozones_no_fly = List(help="WKB of the polygons, in the grid's CRS, of the geozones routes avoid (GEOZONE_AVOID).")
    risk_geozones = List(help="Per segment of risk_table: the geozones it crosses, [{identifier, restriction, name}, "
                              "...]; [] without geozones.")

    def __init__(self, scenario: Scenario | None = None, *, compute=None, **kwargs):
        super().__init__()
        self.lock = threading.RLock()
        self.compute = default_compute() if compute is None else compute
        self.risk_lonlat: list = []
        self._frontier_job = FrontierJob(self)
        self._risk_job = RiskJob(self)
        self._replan_job = ReplanJob(self)
        self.load_scenario(self.compute.scenario() if scenario is None else scenario)
        if kwargs:
            with self.hold_trait_notifications():
                for name, value in kwargs.items():
                    if not self.has_trait(name):
                        raise TypeError(f"AppState has no trait {name!r}")
                    setattr(self, name, value)

    # --- one thread at a time ------------------------------------------------------------
    # The panel sets traits on the kernel's main thread, the frontier, risk and replan jobs on
    # theirs. traitlets' hold_trait_notifications swaps the object's notifier for the whole
    # hold, so an assignment from another thread meanwhile would skip its validation and have
    # its notification fired late, by the holding thread (seen as a Pareto plot that did not
    # follow a selection). Every trait assignment and every hold therefore takes the jobs' lock
    # (re-entrant, the only lock here, so no two locks can be taken in opposite orders).
    def __setattr__(self, name, value):
        lock = self.__dict__.get("lock")
        if lock is None or not self.has_trait(name):
            super().__setattr__(name, value)
            return
        with lock:
            if name in INPUTS and self.message_level == "error" and self.message and _differs(getattr(self, name), value):
                self.message = ""  # the error was about the inputs before this change (a new one shows itself)
            super().__setattr__(name, value)

    @contextlib.contextmanager
    def hold_trait_notifications(self):
        lock = self.__dict__.get("lock")
        with lock if lock is not None else contextlib.nullcontext(), super().hold_trait_notifications():
            yield

    @property
    def graphs(self):
        """The compute's G_σ cache (:class:`skyrisk.dashboard.graphs.GraphCache`) when the kernel computes
        itself; None when a worker does (its children build their own)."""
        return getattr(self.compute, "graphs", None)

    # --- messages -----------------------------------------------------------------------
    def show_info(self, text: str) -> None:
        """Show ``text`` to the user as information."""
        self.message_level = "info"
        self.message = str(text)

    def show_error(self, error) -> None:
        """Show an error (an exception or a string) to the user; never a traceback."""
        text = error if isinstance(error, str) else (str(error) or type(error).__name__)
        self.message_level = "error"
        self.message = text

    # --- validation ---------------------------------------------------------------------
    @property
    def grid(self):
        """The scenario's :class:`skyrisk.population.grid.PopulationGrid`."""
        return self.scenario.grid

    def max_r(self) -> float:
        """Largest r accepted [m]: the grid's :attr:`skyrisk.population.grid.PopulationGrid.reach_m`, its larger
        side (a strip that wide covers the whole grid), as everywhere in core."""
        return float(self.grid.reach_m)

    @validate("r")
    def _valid_r(self, proposal):
        r = _finite("r", proposal.value, "m")
        top = self.max_r() if self.scenario is not None else math.inf
        if not 0.0 < r <= top:
            raise TraitError(
                f"r must be > 0 m and at most the grid's larger side ({top:,.0f} m); got {proposal.value!r}"
            )
        return r

    @validate("sigma")
    def _valid_sigma(self, proposal):
        sigma = _finite("sigma", proposal.value, "m")
        if self.scenario is None:
            return sigma
        d = self.grid.cell_size
        lo, hi = d, MAX_SIGMA_CELLS * d
        if not lo * (1 - 1e-9) <= sigma <= hi * (1 + 1e-9):
            raise TraitError(
                f"sigma must lie between one cell ({lo:g} m) and {MAX_SIGMA_CELLS} cells ({hi:g} m); "
                f"got {proposal.value!r}"
            )
        return sigma

    @validate("altitude")
    def _valid_altitude(self, proposal):
        h = _finite("altitude", proposal.value, "m")
        return _in_physical_range("altitude", h)

    @validate("wind_speed")
    def _valid_wind_speed(self, proposal):
        v = _finite("wind_speed", proposal.value, "m/s")
        return _in_physical_range("wind_speed", v)

    @validate("wind_from")
    def _valid_wind_direction(self, proposal):
        d = _finite("wind_from", proposal.value, "deg")
        if not 0.0 <= d <= 360.0:
            raise TraitError(f"wind direction must lie between 0 and 360 degrees (from north); got {proposal.value!r}")
        return d

    @validate("tolerance")
    def _valid_tolerance(self, proposal):
        t = _finite("tolerance", proposal.value, "persons")
        if t < 0.0:
            raise TraitError(f"tolerance must be ≥ 0 persons; got {proposal.value!r}")
        return t

    @validate("vehicle")
    def _valid_vehicle(self, proposal):
        name = proposal.value
        if name not in VEHICLES:
            raise TraitError(f"vehicle must be one of {', '.join(map(repr, sorted(VEHICLES)))}; got {name!r}")
        return name

    @validate("impact_rule")
    def _valid_impact_rule(self, proposal):
        if proposal.value not in IMPACT_RADIUS_RULES:
            raise TraitError(f"impact rule must be one of {', '.join(map(repr, IMPACT_RADIUS_RULES))}; got {proposal.value!r}")
        return proposal.value

    @validate("path")
    def _valid_path(self, proposal):
        value = proposal.value
        if len(value) > MAX_PATH_VERTICES:
            raise TraitError(f"path must have at most {MAX_PATH_VERTICES:,} vertices; got {len(value):,}")
        out = []
        for k, vertex in enumerate(value):
            try:
                x, y = (float(c) for c in vertex)
            except (TypeError, ValueError):
                raise TraitError(f"path vertex {k} must be a pair [x, y] of numbers [m]; got {vertex!r}") from None
            if not (math.isfinite(x) and math.isfinite(y)):
                raise TraitError(f"path vertex {k} must have finite coordinates [m]; got {vertex!r}")
            out.append([x, y])
        return out

    @validate("threshold")
    def _valid_threshold(self, proposal):
        t = _finite("threshold", proposal.value, "fatalities per flight hour")
        if not t > 0.0:
            raise TraitError(f"threshold must be > 0 expected fatalities per flight hour; got {proposal.value!r}")
        return t

    @validate("selected_route")
    def _valid_selected_route(self, proposal):
        k = proposal.value
        if k is None:
            return None
        n = 0 if self.frontier is None else len(self.frontier.routes)
        if not 0 <= k < n:
            raise TraitError(f"selected route must be a route index in [0, {n}); got {k!r}"
                             if n else "no frontier to select a route from: compute it first")
        return k

    # --- derived values -----------------------------------------------------------------
    @observe("path", "r", "scenario")
    def _update_exposure(self, change=None):
        """The drawn path's exposure: ≈ 1 ms on the default scenario (exact union kernel)."""
        path = self.path
        if self.scenario is None or len(path) < 2:
            self.exposure = None
            return
        v = np.asarray(path, dtype=np.float64)
        if not np.any(np.diff(v, axis=0)):
            self.exposure = None  # all vertices coincide: no length, no EFR
            return
        try:
            self.exposure = self._exposure_of(v)
        except (ValueError, WorkerGone) as exc:
            self.exposure = None
            self.show_error(exc)

    @observe("r_mode", "vehicle", "altitude", "wind_speed", "impact_rule")
    def _update_r_from_vehicle(self, change=None):
        if self.r_mode != "vehicle":
            return
        try:
            r = float(impact_radius(self.vehicle, self.altitude, wind_speed=self.wind_speed, rule=self.impact_rule))
        except ValueError as exc:
            self.show_error(f"impact radius of {self.vehicle!r}: {exc}")
            return
        try:
            self.r = r
        except TraitError as exc:
            self.show_error(f"the impact radius of {self.vehicle!r} at {self.altitude:g} m is {r:,.1f} m: {exc}")

    @observe("vehicle")
    def _vehicle_defaults(self, change):
        # A vehicle comes with its own cruise altitude; start from it (the user may change it).
        if change["new"] in VEHICLES:
            self.altitude = VEHICLES[change["new"]].altitude

    @observe("geozones", "scenario")
    def _update_geozones_no_fly(self, change=None):
        """The loaded zones' polygons to avoid on this grid; a grid they cannot be placed on unloads them."""
        zones = self.geozones
        if zones is None or self.scenario is None:
            wkb = []
        else:
            try:
                wkb = self._geozone_no_fly_wkb(zones)
            except ValueError as exc:
                with self.hold_trait_notifications():
                    self.geozones = self.geozones_data = None
                    self.geozones_name = ""
                    self.geozones_no_fly = []
                self.show_error(f"the geozones were removed: {exc}")
                return
        if wkb != self.geozones_no_fly:
            self.geozones_no_fly = wkb

    def _geozone_no_fly_wkb(self, zones) -> list:
        """WKB of ``zones``' polygons to avoid (:data:`GEOZONE_AVOID`) that meet the grid, in its CRS.

        Raises ValueError on a grid without a CRS, or zones that do not map into it."""
        if self.grid.crs is None:
            raise ValueError(f"scenario {self.scenario.name!r}'s grid has no CRS (a local frame), so lon/lat "
                             "geozones cannot be placed on it")
        import shapely

        from skyrisk.models.airspace.geozones import no_fly_polygons

        polygons = no_fly_polygons(zones, self.grid.crs, GEOZONE_AVOID, bounds=self.grid.bounds)
        return [shapely.to_wkb(p) for p in polygons]

    @observe("scenario", "r", "sigma", "weight", "geozones_no_fly")
    def _invalidate_frontier(self, change=None):
        self._frontier_job.invalidate()  # a running search's result would be for other inputs
        if self.frontier is not None:
            self.frontier = None

    @observe("path")
    def _frontier_follows_the_ends(self, change=None):
        """A frontier runs from the path's first vertex to its last: moving either (a redrawn or
        cleared path) clears it, and drops a search running for the old ends. An adopted route
        keeps it: its ends are the frontier's, snapped to the lattice."""
        if change is None or (self.frontier is None and not self.busy) or _ends(change["old"]) == _ends(change["new"]):
            return
        f = self.frontier
        if f is not None and len(self.path) >= 2 and self._near_ends(f):
            return
        self._frontier_job.invalidate()
        if f is not None:
            self.frontier = None

    def _near_ends(self, f) -> bool:
        """Whether the path's ends lie where ``f`` starts and ends (within the snap and half a cell)."""
        half = 0.5 * self.grid.cell_size
        return (math.dist(self.path[0], f.start) <= f.start_snap_m + half
                and math.dist(self.path[-1], f.goal) <= f.goal_snap_m + half)

    @observe("frontier")
    def _progress_follows_the_frontier(self, change=None):
        if self.frontier is None and not self.busy and (self.progress or self.progress_message):
            self.progress, self.progress_message = 0.0, ""  # a full bar beside "no frontier yet" reads as done

    @observe("frontier")
    def _update_route_table(self, change=None):
        f = self.frontier
        if f is None:
            rows = []
        else:
            rows = route_rows(self.grid, f)
        with self.hold_trait_notifications():
            self.selected_route = None
            self.route_table = rows

    @observe("selected_route", "frontier")
    def _update_selected_exposure(self, change=None):
        """The selected route's exposure, as for the path (≤ 40 ms for a 500-vertex route)."""
        k = self.selected_route
        if k is None or self.frontier is None:
            self.selected_exposure = None
            return
        route = self.frontier.routes[k]
        out = self._exposure_of(route.vertices)
        out.update(index=k, people=float(route.people), on_hull=bool(route.on_hull), family=route.family,
                   vertices=len(route.vertices))
        self.selected_exposure = out

    def _exposure_of(self, vertices) -> dict:
        """:data:`EXPOSURE_KEYS` of ``vertices`` [m] at ``r`` (:func:`skyrisk.exposure.path.path_exposure`, by the compute)."""
        return self.compute.run("exposure", dict(scenario=self.scenario, vertices=np.asarray(vertices, dtype=np.float64),
                                                 r=self.r, keys=EXPOSURE_KEYS))

    # --- comprehensive risk ---------------------------------------------------------------
    def risk_vertices(self):
        """(xy, source) of what :attr:`risk_table` assesses: the selected route, else the path.

        Raises ValueError without two distinct vertices or on a grid without a CRS.
        """
        if self.selected_route is not None and self.frontier is not None:
            xy, source = np.asarray(self._selected().vertices, dtype=float), f"route {self.selected_route}"
        else:
            xy, source = np.asarray(self.path, dtype=float).reshape(-1, 2), "path"
        if len(xy) >= 2:
            keep = np.concatenate([[True], np.any(np.diff(xy, axis=0) != 0, axis=1)])
            xy = xy[keep]  # repeated vertices make zero-length segments
        if len(xy) < 2:
            raise ValueError("draw a path of at least two distinct vertices to assess its risk")
        if self.grid.crs is None:
            raise ValueError("the risk assessment needs a georeferenced grid; this scenario's grid is in a "
                             "local frame (no CRS), so a flight plan cannot be placed on it")
        return xy, source

    def make_plan(self, xy, source: str):
        """A flight plan through ``xy`` [m] at ``altitude`` and the vehicle's cruise speed, named after ``source``."""
        return FlightPlan.from_vertices(xy, self.grid.crs, self.altitude, self.cruise_speed(),
                                        name=f"skyrisk {source} ({self.scenario.name})", vehicle=self.vehicle)

    def risk_plan(self):
        """The plan :attr:`risk_table` assesses: the selected route if any, else the path.

        Returns
        -------
        (skyrisk.flightplan.plan.FlightPlan, str)
            The plan (``from_vertices`` at ``altitude`` and the vehicle's cruise speed) and what
            it is (``"route k"`` or ``"path"``).

        Raises
        ------
        ValueError
            Without two distinct vertices, or on a grid without a CRS.
        """
        xy, source = self.risk_vertices()
        return self.make_plan(xy, source), source

    @observe("path", "selected_route", "frontier", "scenario", "vehicle", "altitude", "wind_speed",
             "wind_from", "threshold", "zones_preset", "critical_area_model", "geozones")
    def _update_risk(self, change=None):
        """Assess the selected route (else the path) in the background worker.

        A threshold change alone only flags the segments again (no assessment). Otherwise the
        request replaces any pending one and the risk job (:class:`skyrisk.dashboard.jobs.RiskJob`)
        assesses the latest (a long route over zones and roads takes ~0.1–0.5 s); ``risk_busy`` is
        True meanwhile.
        """
        self._replan_job.drop()  # made for other inputs
        self._risk_job.request()

    def wait_risk(self, timeout: float | None = 60.0) -> bool:
        """Wait until the background assessment is done; True when it is."""
        return self._risk_job.wait(timeout)

    def replan(self, allow_outside: bool = False) -> threading.Thread | None:
        """Replan the assessed plan around its segments over ``threshold``, in the background.

        ``replan_method`` "obstacles" (:func:`skyrisk.assessment.obstacles.replan_obstacles`) or "pareto"
        (:func:`skyrisk.assessment.pareto_replan.replan_pareto`), with the scenario's grid and layers, the vehicle, the
        wind and σ. The result arrives in ``replan_result`` (shown beside the original); why it
        stopped, or an error, in ``message``. A change of the plan's inputs drops a running one.
        A plan whose ground risk area reaches beyond the population data is refused, with
        ``replan_outside_offer`` set; ``allow_outside=True`` replans it anyway, nobody counted there.

        Returns
        -------
        threading.Thread or None
            The running thread, or None when nothing was started (then ``message`` says why).
        """
        return self._replan_job.start(allow_outside)

    def wait_replan(self, timeout: float | None = None) -> bool:
        """Wait for the running replanning; True when none is running any more."""
        return self._replan_job.wait(timeout)

    def replanned_xy(self) -> np.ndarray | None:
        """The replanned plan's vertices in the grid's CRS [m], or None."""
        result = self.replan_result
        if result is None:
            return None
        return np.asarray(result.plan.to_metric(epsg=self.grid.crs).xy, dtype=float)

    def adopt_replanned(self) -> bool:
        """Make the replanned route the editable path (the route selection is cleared)."""
        xy = self.replanned_xy()
        if xy is None:
            self.show_error("nothing replanned yet: press replan first")
            return False
        with self.hold_trait_notifications():
            self.selected_route = None
            self.path = xy.tolist()
        self.show_info(f"the replanned route ({fmt.count(len(xy), 'vertex', 'vertices')}) is now the path")
        return True

    def risk_table_csv(self) -> str:
        """The segment table (:data:`RISK_TABLE_COLUMNS`, and the zones each segment crosses while
        geozones are loaded) as CSV text; empty without one."""
        return exports.risk_table_csv(self.risk_table, list(self.risk_geozones) or None)

    # --- scenario -----------------------------------------------------------------------
    def load_scenario(self, scenario: Scenario) -> None:
        """Switch to ``scenario``: path start → goal, its r (or the vehicle's, in r mode "vehicle": the
        mode is the user's and stays), σ and vehicle, no frontier."""
        if not isinstance(scenario, Scenario):
            raise TraitError(f"scenario must be a skyrisk.scenarios.base.Scenario, got {type(scenario).__name__}")
        self.cancel()
        with self.hold_trait_notifications():
            self.scenario = scenario
            self.r = scenario.r  # in r mode "vehicle", replaced by the vehicle's below
            self.sigma = scenario.sigma
            if scenario.vehicle in VEHICLES:
                self.vehicle = scenario.vehicle
            self.path = [list(map(float, scenario.start)), list(map(float, scenario.goal))]
            self.frontier = None
        self._update_r_from_vehicle()  # the user's r mode stays: "from vehicle" gives this grid its r
        self.compute.forget()

    # --- the frontier -------------------------------------------------------------------
    def compute_frontier(self) -> threading.Thread | None:
        """Start the Pareto search from the path's first vertex to its last, in the background.

        Uses ``method`` ("hull": :func:`skyrisk.routing.hull.lower_hull`; "exact" / "tolerance":
        :func:`skyrisk.routing.exact.exact_frontier` with ``tolerance``), then assigns route families
        (:func:`skyrisk.routing.families.route_families`) and the route table. Progress arrives in
        ``progress`` / ``progress_message``; the result in ``frontier``; errors (no route, a
        start outside the grid or in a no-fly area, a search too large) in ``message``.

        Returns
        -------
        threading.Thread or None
            The running thread (join it, or call :meth:`wait`), or None when nothing was started
            (then ``message`` says why).
        """
        return self._frontier_job.compute()

    def refine_frontier(self) -> threading.Thread | None:
        """Replace the frontier between the selected route's neighbours on the lower hull by the
        exact frontier there, in the background.

        The exact frontier of a large instance (the default city's has tens of thousands of
        routes) is out of reach as a whole, but the part between two adjacent hull routes takes
        seconds (:func:`skyrisk.routing.exact.exact_frontier` with ``length_range``, reusing the hull). The
        result is a frontier of method :data:`REFINED`: the hull's routes, with the exact ones
        in that length range. Runs from the frontier's own start and goal; errors and progress
        as for :meth:`compute_frontier`.

        Returns
        -------
        threading.Thread or None
            The running thread, or None when nothing was started (then ``message`` says why).
        """
        return self._frontier_job.refine()

    def cancel(self) -> bool:
        """Ask the running computation to stop; True if one was running."""
        running = self._frontier_job.cancel()
        if running:
            self.progress_message = "cancelling…"
        return running

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the running computation; True when none is running any more."""
        return self._frontier_job.wait(timeout)

    # --- routes and the path ------------------------------------------------------------
    def _selected(self):
        if self.selected_route is None or self.frontier is None:
            raise ValueError("no route selected: compute the frontier and click a point of the Pareto plot")
        return self.frontier.routes[self.selected_route]

    def adopt_selected_route(self) -> bool:
        """Make the selected route the editable path; False (and a message) without a selection."""
        try:
            route = self._selected()
        except ValueError as exc:
            self.show_error(exc)
            return False
        self.path = np.asarray(route.vertices, dtype=float).tolist()
        self.show_info(f"route {self.selected_route} ({route.length_m / 1000:.2f} km, "
                       f"{fmt.count(len(route.vertices), 'vertex', 'vertices')}) is now the path")
        return True

    def cruise_speed(self) -> float:
        """The vehicle's cruise speed [m/s]."""
        return float(VEHICLES[self.vehicle].cruise_speed)


    def load_flight_plan(self, data, name: str | None = None) -> bool:
        """Make an uploaded GeoJSON flight plan (or plain LineString) the path.

        Parameters
        ----------
        data : bytes
            The file's bytes, at most :data:`MAX_UPLOAD_BYTES`; read by
            :meth:`skyrisk.flightplan.plan.FlightPlan.from_geojson` (2-D positions take the current
            altitude, plain LineStrings the vehicle's cruise speed).
        name : str, optional
            The file name, for messages.

        Returns
        -------
        bool
            Whether the path was replaced; otherwise ``message`` says why. A plan naming a
            catalogue vehicle selects it; its highest altitude becomes ``altitude``.
        """
        label = f"flight plan {name!r}" if name else "the flight plan"
        try:
            size = len(data)
        except TypeError:
            self.show_error(f"{label}: expected the bytes of a GeoJSON file, got {type(data).__name__}")
            return False
        if size > MAX_UPLOAD_BYTES:
            self.show_error(f"{label} is {size:,} bytes, more than the {MAX_UPLOAD_BYTES:,} bytes accepted; "
                            "a flight plan is a few kB")
            return False
        if self.grid.crs is None:
            self.show_error(f"{label}: this scenario's grid has no CRS (a local frame), so a lon/lat flight "
                            "plan cannot be placed on it")
            return False
        flat = ""
        try:
            file_format = format_of(name or "upload.geojson", bytes(data))
            options = ReadOptions(default_altitude=self.altitude, default_speed=self.cruise_speed(),
                                  max_points=MAX_PATH_VERTICES)
            try:
                read = read_plan_bytes(bytes(data), file_format, name or "the upload", options)
            except KeywordError as exc:
                if exc.keyword != "altitude":
                    raise
                # Every height 0 (a GIS line written in 3-D): flown at the panel's altitude, and said so.
                read = read_plan_bytes(bytes(data), file_format, name or "the upload",
                                       replace(options, altitude=self.altitude))
                flat = (f"; its heights are all 0, so it is flown at the altitude set here, {self.altitude:g} m "
                        "(change the altitude to assess another)")
            plan = read.plan
            flat += "".join(f"; {w}" for w in read.warnings)
            metric = plan.to_metric(epsg=self.grid.crs)
            xy = np.asarray(metric.xy, dtype=float)
            if len(xy) > MAX_PATH_VERTICES:
                raise ValueError(f"it has {len(xy):,} points, more than the {MAX_PATH_VERTICES:,} accepted")
        except (ValueError, TypeError) as exc:
            # A bound the panel has no control for: the refusal without the library's keyword.
            self.show_error(f"could not read {label}: {exc.detail if isinstance(exc, KeywordError) else exc}")
            return False
        before = (self.vehicle, self.altitude, list(self.path))
        try:
            if plan.vehicle and plan.vehicle in VEHICLES:
                self.vehicle = plan.vehicle  # first: a vehicle change resets the altitude
            with self.hold_trait_notifications():
                top = float(np.max(metric.altitude))
                if top > 0:
                    self.altitude = top
                self.path = xy.tolist()
        except (TraitError, ValueError) as exc:
            # All or nothing: a plan that fails half-way leaves vehicle, altitude and path as
            # they were (and with them the exposure and risk on screen).
            self.vehicle, self.altitude, self.path = before
            self.show_error(f"could not use {label}: {exc}")
            return False
        inside = int(self.grid.contains(xy[:, 0], xy[:, 1]).sum())
        where = "" if inside == len(xy) else f"; {len(xy) - inside} of them outside the grid (counted as nobody)"
        self.show_info(f"loaded {label}: {fmt.count(len(xy), 'point')}{where}{flat}")
        return True

    # --- U-space geozones -------------------------------------------------------------------
    def load_geozones(self, data, name: str | None = None) -> bool:
        """Load U-space geozones: routes avoid the prohibited ones, the risk table lists those crossed.

        Parameters
        ----------
        data : bytes
            The file's bytes, EUROCAE ED-269 JSON or ED-318 GeoJSON
            (:func:`skyrisk.models.airspace.geozones.read_geozones`), at most :data:`MAX_GEOZONES_BYTES`.
            Empty bytes remove the loaded zones (:meth:`clear_geozones`).
        name : str, optional
            The file name, for messages.

        Returns
        -------
        bool
            Whether the zones were loaded (or removed); otherwise ``message`` says why and the
            zones loaded before stay.
        """
        label = f"geozones {name!r}" if name else "the geozones"
        try:
            raw = bytes(data)
        except TypeError:
            self.show_error(f"{label}: expected the bytes of an ED-269 or ED-318 JSON file, got {type(data).__name__}")
            return False
        if not raw:
            return self.clear_geozones()
        if len(raw) > MAX_GEOZONES_BYTES:
            self.show_error(f"{label} is {len(raw):,} bytes, more than the {MAX_GEOZONES_BYTES:,} bytes accepted; "
                            "cut the file to the zones around the grid")
            return False
        try:
            from skyrisk.models.airspace.geozones import read_geozones

            zones = read_geozones(raw, max_bytes=MAX_GEOZONES_BYTES)
            avoided = len(self._geozone_no_fly_wkb(zones))
        except ValueError as exc:
            self.show_error(f"could not read {label}: {_geozone_text(exc)}")
            return False
        with self.hold_trait_notifications():
            self.geozones_data = raw
            self.geozones_name = name or ""
            self.geozones = zones
        counts = ", ".join(f"{n} {r}" for r, n in zones.counts().items()) or "none"
        avoid = "/".join(GEOZONE_AVOID)
        warned = "".join(f"; {_geozone_text(w)}" for w in zones.warnings)
        self.show_info(f"loaded {label}: {fmt.count(len(zones), 'zone volume')} ({counts}); "
                       f"{fmt.count(avoided, f'{avoid} polygon')} on this grid, which routes of the frontier avoid"
                       f"{warned}")
        return True

    def clear_geozones(self) -> bool:
        """Remove the loaded geozones: the frontier and the risk table are then as without them."""
        had = self.geozones is not None
        with self.hold_trait_notifications():
            self.geozones = self.geozones_data = None
            self.geozones_name = ""
        self.show_info("geozones removed" if had else "no geozones loaded")
        return True

    def selected_route_plan(self) -> FlightPlan:
        """The selected route as a flight plan (lon/lat) at ``altitude`` and the vehicle's cruise speed.

        Raises
        ------
        ValueError
            Without a selected route, or on a grid without a CRS (no lon/lat).
        """
        route = self._selected()
        return exports.route_flight_plan(route.vertices, self.grid.crs, self.altitude, self.cruise_speed(),
                                         name=f"skyrisk route {self.selected_route} ({self.scenario.name})",
                                         vehicle=self.vehicle)

    def selected_route_geojson(self) -> dict:
        """The selected route as a skyrisk flight-plan GeoJSON Feature (:meth:`selected_route_plan`,
        :meth:`skyrisk.flightplan.plan.FlightPlan.to_geojson`)."""
        return self.selected_route_plan().to_geojson()

    def route_table_csv(self) -> str:
        """The route table as CSV text (one row per frontier route); empty without a frontier."""
        return exports.route_table_csv(self.route_table)
