"""The ground risk raster: the people's risk per cell, additive over a route, for the Pareto engine.

:func:`risk_raster` turns a population grid into a grid of expected fatalities per flight that
:func:`skyrisk.exposure.path.edge_weights` sums along a route exactly as :func:`skyrisk.assessment.risk.assess`
sums its segments' ground risk to people (see its docstring for where the two differ);
:func:`shift_raster` moves a raster one wind drift downwind by exact area weights.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Eq. 3, 26.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.options import RASTER_OPTIONS
from skyrisk.crs import metric_epsg
from skyrisk.models.dasymetric import cell_overlaps, dasymetric_densities
from skyrisk.models.fatality import fatality_probability
from skyrisk.models.ground_risk import drift_offset, ground_risk_parameters
from skyrisk.models.vehicles import as_vehicle
from skyrisk.models.zone_presets import ZONE_CLASS_COLUMN, resolved_shelter_factors, zone_preset
from skyrisk.models.zones import validate_zones
from skyrisk.population.grid import PopulationGrid
from skyrisk.validate import finite_scalar, nonnegative_scalar, positive_scalar

__all__ = ["risk_raster", "shift_raster"]


def _take(arr, di: int, dj: int) -> np.ndarray:
    """``out[i, j] = arr[i + di, j + dj]``, 0 where that falls outside."""
    n, m = arr.shape
    out = np.zeros_like(arr)
    i0, i1 = max(0, -di), min(n, n - di)
    j0, j1 = max(0, -dj), min(m, m - dj)
    if i0 < i1 and j0 < j1:
        out[i0:i1, j0:j1] = arr[i0 + di : i1 + di, j0 + dj : j1 + dj]
    return out


def shift_raster(values: np.ndarray, dx: float, dy: float, d: float) -> np.ndarray:
    """``out[c] = Σ_c' values[c'] · area((cell c + (dx, dy)) ∩ cell c') / δ²``: what lies one
    drift downwind of each cell, by exact area weights (bilinear in the fractional shift)."""
    if dx == 0.0 and dy == 0.0:
        return values.copy()
    sx = dx / d  # columns east
    sy = -dy / d  # rows south
    jx, fx = math.floor(sx), sx - math.floor(sx)
    iy, fy = math.floor(sy), sy - math.floor(sy)
    out = np.zeros_like(values)
    for di, wi in ((iy, 1.0 - fy), (iy + 1, fy)):
        if wi == 0.0:
            continue
        for dj, wj in ((jx, 1.0 - fx), (jx + 1, fx)):
            if wj == 0.0:
                continue
            out += wi * wj * _take(values, di, dj)
    return out


def risk_raster(
    grid: PopulationGrid,
    vehicle,
    altitude: float | None = None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    zones=None,
    *,
    speed: float | None = None,
    model: RiskModel | None = None,
    regional_total: float | None = None,
    **deprecated,
) -> np.ndarray:
    """Ground risk to people per cell, additive over a route's rectangles: the Pareto weight grid.

    Cell c holds

        w_c = (λ / 3600) · A_exp / (2·L_threat·v) · Σ_pieces people · P_fatality(E, c_piece)

    over the pieces (cell ∩ zone) of the people the vehicle endangers while cell c lies inside
    its wind-free rectangle — the cell's own people with no wind, the people of the cell's
    square moved one drift downwind with wind. It is **the expected number of fatalities, per
    flight, among those people, for one flight at ground speed v whose width-2·L_threat
    rectangle covers the cell**: a person inside a segment's ground risk area is struck with
    probability ``λ·T·A_exp/A_GRA = λ·A_exp/(2·L_threat·v)`` (λ per second) over the segment's
    flight time T = L/v, whatever the segment's length.

    Hence, for a route flown at constant speed v and altitude, with ``r = L_threat`` (see
    :func:`skyrisk.models.ground_risk.ground_risk_parameters`):

    * ``skyrisk.exposure.path.edge_weights(grid.with_people(w), route, r)`` are the segments'
      ``ground_people_per_flight`` of :func:`skyrisk.assessment.risk.assess`, when each segment's duration is
      L/v with L its length in the grid's CRS (exact up to rounding with no wind and no zones
      or cell-aligned zones; see below), and their sum the route's expected fatalities per
      flight — the additive weight the Pareto engine minimises;
    * the route's expected fatalities **per flight hour** are that sum over the route's flight
      time in hours, ``Σ w · 3600·v / L_route``; a segment's ``ground_people_per_fh`` is its
      edge weight × 3600·v / L. (A rate per flight hour is a mean over the flight, not a sum,
      so no raster sums to it; this one sums to the per-flight risk, whose minimisation is the
      per-flight-hour minimisation at a given length.)

    When does it differ from :func:`skyrisk.assessment.risk.assess`? With wind, the moved people are spread over the
    whole cell again (area weights), so a rectangle edge inside a cell sees them smoothed over
    one cell; zones that cut cells give each cell the mean of its zones' fatality
    probabilities, while :func:`skyrisk.assessment.risk.assess` splits every piece exactly; a plan's durations that are
    not L/v in the grid's CRS (UTM's scale factor 0.9996–1.001, climbs, timed plans) scale a
    segment by L/(v·T); climbs change the altitude and so the energy.

    Parameters
    ----------
    grid : PopulationGrid
        The lattice, and the people unless ``regional_total`` is given.
    vehicle : Vehicle or str
    altitude : float, optional
        Flight altitude H [m], > 0; default the vehicle's.
    wind_speed : float, default 0
        [m/s], ≥ 0.
    wind_from : float, default 0
        [deg, clockwise from north].
    zones : geopandas.GeoDataFrame, optional
        Functional zones: the shelter factor of the people inside them (and, with
        ``regional_total``, the people).
    speed : float, optional
        Ground speed along the route v [m/s], > 0; default the vehicle's cruise speed (also
        the speed at the failure of a rotorcraft, as in :func:`skyrisk.assessment.risk.assess`).
    model : RiskModel, optional
        The risk model (:class:`skyrisk.assessment.model.RiskModel`; default ``RiskModel()``): the
        options of :data:`skyrisk.assessment.options.RASTER_OPTIONS` are used (half width, shelter
        of people outside every zone, zone preset and user tables, weight reading, fatality,
        critical-area and descent models).
    regional_total : float, optional
        People in the region of the zones [persons]: the people come from the zones'
        dasymetric densities instead of the grid.
    **deprecated
        The options as keywords (``half_width``, ``shelter_factor``, ...), still read for one
        release with a ``DeprecationWarning``; pass ``model=`` instead.

    Returns
    -------
    ndarray, shape grid.shape
        w [expected fatalities per flight], ≥ 0; ``grid.with_people(w)`` is a PopulationGrid
        the Pareto engine can use as it is.
    """
    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid, got {type(grid).__name__}")
    model = _raster_model(model, deprecated)
    v = as_vehicle(vehicle)
    h = v.altitude if altitude is None else positive_scalar("altitude", altitude, "m")
    wind_speed = nonnegative_scalar("wind_speed", wind_speed, "m/s")
    wind_from = finite_scalar("wind_from", wind_from)
    vg = v.cruise_speed if speed is None else positive_scalar("speed", speed, "m/s")
    p = ground_risk_parameters(v, h, wind_speed, vg, half_width=model.half_width,
                               critical_area_model=model.critical_area_model, descent_model=model.descent_model)
    if p.half_width_m <= 0:
        raise ValueError("half_width: the vehicle's threat distance is 0; pass half_width > 0")
    zones = _raster_zones(grid, zones, model, regional_total)
    weighted = _sheltered_people(grid, zones, p.impact_energy_j, model, regional_total)
    dx, dy = drift_offset(p.drift_m, wind_from)
    moved = shift_raster(weighted, dx, dy, grid.cell_size)
    factor = (p.crash_rate_per_fh / 3600.0) * p.person_exposed_area_m2 / (2.0 * p.half_width_m * vg)
    return np.clip(moved * factor, 0.0, None)


def _raster_model(model, deprecated: dict) -> RiskModel:
    unknown = [k for k in deprecated if k not in RASTER_OPTIONS]
    if unknown:
        raise TypeError(f"risk_raster() got an unexpected keyword argument {unknown[0]!r}")
    if deprecated:
        if model is not None:
            raise ValueError(f"risk_raster: pass the risk model as model= or as {', '.join(deprecated)}=, not both")
        warnings.warn(f"risk_raster(..., {', '.join(f'{k}=' for k in deprecated)}) is deprecated and will be removed "
                      "in the next release: pass model=RiskModel(...)", DeprecationWarning, stacklevel=3)
        return RiskModel.from_options(deprecated, name="risk_raster")
    if model is None:
        return RiskModel()
    if not isinstance(model, RiskModel):
        raise ValueError(f"model must be a skyrisk.assessment.model.RiskModel, got {type(model).__name__}")
    return model


def _raster_zones(grid, zones, model: RiskModel, regional_total):
    """The zones validated in the grid's CRS, and the combination of options they allow."""
    if zones is not None:
        zones = validate_zones(zones, preset=zone_preset(model.zones_preset, zones))
        if zones.crs is not None and grid.crs is not None and metric_epsg(zones.crs, "zones.crs") != grid.crs:
            zones = zones.to_crs(epsg=grid.crs)
    if regional_total is not None and zones is None:
        raise ValueError("regional_total needs zones (the dasymetric densities are per zone class)")
    if model.density_weights is not None and regional_total is None:
        raise ValueError(
            "density_weights apply only to the dasymetric densities from regional_total; pass "
            "regional_total or drop density_weights"
        )
    return zones


def _sheltered_people(grid, zones, energy_j: float, model: RiskModel, regional_total) -> np.ndarray:
    """Σ_pieces people · P_fatality(E, c_piece) per cell ([1] Eq. 3), before the drift and the rate."""
    d2 = grid.cell_size**2
    pf_default = fatality_probability(energy_j, model.shelter_factor, model.fatality_model)
    if zones is None:
        return grid.people * pf_default
    preset = zone_preset(model.zones_preset, zones)
    shelters = resolved_shelter_factors(model.shelter_factors, preset)
    rho = None
    if regional_total is not None:
        total = nonnegative_scalar("regional_total", regional_total, "persons")
        rho = dasymetric_densities(zones, total, model.density_weights, preset=preset, reading=model.weight_reading)
    weighted = np.zeros(grid.shape)
    covered = np.zeros(grid.shape)
    for geom, cls in zip(zones.geometry.values, zones[ZONE_CLASS_COLUMN].to_numpy()):
        rows, cols, areas = cell_overlaps(geom, grid)
        pf = fatality_probability(energy_j, shelters[cls], model.fatality_model)
        if rho is None:
            weighted[rows, cols] += grid.people[rows, cols] * (areas / d2) * pf
            covered[rows, cols] += areas / d2
        else:
            weighted[rows, cols] += rho[cls] * areas * pf
    if rho is None:
        weighted += grid.people * np.clip(1.0 - covered, 0.0, None) * pf_default
    return weighted
