"""The comprehensive model's risk of the drawn path and of every frontier route, for the summary.

:class:`RouteRisk` keeps, for the drawn path and for each route of the frontier, the numbers
``skyrisk assess`` gives for it (:func:`skyrisk.assessment.risk.assess` with the panel's vehicle,
altitude, wind, zone preset, critical-area model and geozones): expected fatalities per flight
hour and per flight, and which restricted airspace its impact strip reaches into. The state's risk table
(:attr:`AppState.risk_totals`: the selected route's, else the path's) is taken over as soon as
it is published, so a route has its numbers 0.1–0.2 s after it is selected and keeps them while
the inputs stay; while a route is selected the path's numbers, when an input changed them, come
from a background job (:class:`RouteRiskJob`, one assessment, dropped when an input changes).
Routes are not assessed before they are selected: the demo's hull has about 260 routes, 20 s of
assessments on a server's shared cores for numbers nobody reads. Imports no widget library.
"""

from __future__ import annotations

import numpy as np
from traitlets import Bool, Dict, HasTraits, Unicode

from skyrisk.routing.frontier import Cancelled

from .jobs import BackgroundJob

__all__ = ["RouteRisk", "RouteRiskJob", "RESTRICTED_GEOZONES", "risk_summary"]

RESTRICTED_GEOZONES = {"PROHIBITED": "a prohibited geozone", "REQ_AUTHORISATION": "a geozone needing authorisation"}
"""Geozone restrictions a flight needs leave for (or may not enter), in words."""

_COMMON = ("scenario", "vehicle", "altitude", "wind_speed", "wind_from", "zones_preset", "critical_area_model",
           "geozones_data")
"""The state's inputs of every assessment besides the plan itself (not the threshold: totals do not
depend on it)."""


def risk_summary(totals: dict, geozones=()) -> dict:
    """What the summary shows of one assessment.

    Parameters
    ----------
    totals : dict
        :func:`skyrisk.dashboard.ops.totals` of the plan's table.
    geozones : sequence of sequences of dict
        Per segment, the geozones it crosses (``restriction`` keys), as :attr:`AppState.risk_geozones`.

    Returns
    -------
    dict
        ``total_per_fh`` [expected fatalities per flight hour], ``total_per_flight`` [expected
        fatalities per flight], ``flight_hours`` [h], ``length_m`` [m], ``outside_fraction`` and
        ``restricted``: the restricted airspace it comes near, in words (an airport zone when
        the air risk near airports is > 0, i.e. its ground risk area overlaps one, a TFR when the TFR risk is > 0, prohibited or authorisation
        geozones), an empty list for none.
    """
    restricted = []
    if float(totals.get("air_aircraft_per_fh", 0.0)) > 0:
        restricted.append("an airport zone")
    if float(totals.get("air_tfr_per_fh", 0.0)) > 0:
        restricted.append("a temporary flight restriction")
    kinds = {str(z.get("restriction")) for zones in geozones or () for z in zones or ()}
    restricted += [words for kind, words in RESTRICTED_GEOZONES.items() if kind in kinds]
    return {"total_per_fh": float(totals["total_per_fh"]), "total_per_flight": float(totals["total_per_flight"]),
            "flight_hours": float(totals.get("flight_hours", 0.0)), "length_m": float(totals.get("length_m", 0.0)),
            "outside_fraction": float(totals.get("outside_fraction", 0.0)), "restricted": restricted}


class RouteRiskJob(BackgroundJob):
    """Assesses what a :class:`RouteRisk` still lacks (the path while a route is selected), in order."""

    name = "skyrisk-route-risk"
    busy_trait = "busy"

    def run(self, request):
        owner = self.state
        s = owner.state
        for source, xy in request["items"]:
            if request["cancel"].is_set():
                raise Cancelled()
            if owner.known(source):
                continue
            args = dict(scenario=request["scenario"], plan=s.make_plan(xy, source), vehicle=request["vehicle"],
                        zones_preset=request["zones_preset"], wind_speed=request["wind_speed"],
                        wind_from=request["wind_from"], threshold=request["threshold"],
                        critical_area_model=request["critical_area_model"])
            if request["geozones_data"] is not None:
                args["geozones"] = request["geozones_data"]
            out = s.compute.run("assess", args, cancel=request["cancel"])
            summary = risk_summary(out["totals"], [m["geozones"] for m in out.get("geozones") or ()])
            with self.lock:
                if not self.is_current(request):
                    raise Cancelled()
                owner.store(source, summary)

    def cancelled(self, request):
        pass  # an input changed: a newer request follows

    def failed(self, request, text):
        with self.lock:
            if self.is_current(request):
                self.state.note = text


class RouteRisk(HasTraits):
    """Expected fatalities of the drawn path and of each frontier route (the comprehensive model).

    Parameters
    ----------
    state : skyrisk.dashboard.state.AppState

    Attributes
    ----------
    path : dict or None
        :func:`risk_summary` of the drawn path, None until assessed (or without a path).
    routes : dict
        Route index → :func:`risk_summary`, of the routes selected since the inputs last changed.
    busy : bool
        Whether the job is assessing.
    note : str
        Why a number is missing (an error), or ''.
    """

    path = Dict(default_value=None, allow_none=True)
    routes = Dict()
    busy = Bool(False)
    note = Unicode("")

    def __init__(self, state):
        super().__init__()
        self.state = state
        self.lock = state.lock
        self._job = RouteRiskJob(self)
        self._common = None
        self._path_key = None
        self._frontier = None
        state.observe(self._on_inputs, [*_COMMON, "path", "frontier", "selected_route"])
        state.observe(self._on_published, ["risk_totals"])
        self._on_published()
        self._on_inputs()

    # --- what is known ---------------------------------------------------------------------
    def known(self, source: str) -> bool:
        """Whether ``source`` ("path" or "route k") has its numbers."""
        if source == "path":
            return self.path is not None
        return int(source.split()[1]) in self.routes

    def store(self, source: str, summary: dict) -> None:
        """Keep ``summary`` as the numbers of ``source`` (call under the lock)."""
        if source == "path":
            self.path = summary
        else:
            self.routes = {**self.routes, int(source.split()[1]): summary}

    def of(self, source: str) -> dict | None:
        """The numbers of ``source`` ("path" or "route k"), or None."""
        if source == "path":
            return self.path
        return self.routes.get(int(source.split()[1]))

    def wait(self, timeout: float | None = 60.0) -> bool:
        """Wait until the background assessments are done; True when they are."""
        return self._job.wait(timeout)

    # --- the state's changes --------------------------------------------------------------------
    def _keys(self):
        s = self.state
        common = tuple(id(getattr(s, k)) if k in ("scenario", "geozones_data") else getattr(s, k) for k in _COMMON)
        path = np.asarray(s.path, dtype=float).tobytes()
        return common, path, id(s.frontier)

    def _on_published(self, change=None):
        s = self.state
        with self.lock:
            if s.risk_totals is None or s.risk_table is None or not s.risk_source:
                return
            self._forget_stale()
            self.store(s.risk_source, risk_summary(s.risk_totals, s.risk_geozones))

    def _forget_stale(self):
        common, path, frontier = self._keys()
        if common != self._common:
            self._common, self._path_key, self._frontier = common, path, frontier
            self.path, self.routes, self.note = None, {}, ""
            return
        if path != self._path_key:
            self._path_key, self.path, self.note = path, None, ""
        if frontier != self._frontier:
            self._frontier, self.routes, self.note = frontier, {}, ""

    def _on_inputs(self, change=None):
        s = self.state
        with self.lock:
            self._forget_stale()
            self._job.invalidate()
            if s.grid.crs is None:
                return
            items = []
            # Without a selection the state's own risk job assesses the path: taken over when published.
            path = _distinct(s.path)
            if path is not None and self.path is None and s.selected_route is not None:
                items.append(("path", path))
            if items:
                self._job.submit(dict(items=items, scenario=s.scenario, vehicle=s.vehicle, threshold=s.threshold,
                                      wind_speed=s.wind_speed, wind_from=s.wind_from, zones_preset=s.zones_preset,
                                      critical_area_model=s.critical_area_model, geozones_data=s.geozones_data))


def _distinct(vertices):
    """``vertices`` [m] without repeated ones (no zero-length segments), or None with fewer than two."""
    xy = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return None
    xy = xy[np.concatenate([[True], np.any(np.diff(xy, axis=0) != 0, axis=1)])]
    return xy if len(xy) >= 2 else None
