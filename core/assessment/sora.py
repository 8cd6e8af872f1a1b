"""JARUS SORA 2.5 intrinsic ground risk class (iGRC) of a vehicle and of each segment of a plan.

The Specific Operations Risk Assessment (SORA) of JARUS, version 2.5 [1], classifies the
intrinsic ground risk of an operation (Step #2, main body Table 2) from two things:

* the **maximum population density** in the iGRC footprint [people/km²], in bands
  (a controlled ground area, < 5, < 50, < 500, < 5,000, < 50,000, ≥ 50,000), the rows;
* the **UA's maximum characteristic dimension** [m] and **maximum speed** [m/s], in five
  columns (≤ 1 m / 25 m/s, ≤ 3 m / 35 m/s, ≤ 8 m / 75 m/s, ≤ 20 m / 120 m/s,
  ≤ 40 m / 200 m/s). The column is the larger of the column the dimension falls in and the
  column the speed falls in: a UA must meet both limits of a column to be classed in it.

A UA of MTOM ≤ 250 g and maximum speed ≤ 25 m/s has iGRC 1 whatever the population (the
"250 g rule"). Annex F [2] gives the quantitative basis (critical areas and population
densities behind each cell); the classes here are the table's, and ``tests/test_casex.py``
checks them against Annex F's model as the PyPI package casex [3] implements it: in every cell
of the density rows casex's iGRC at the band's representative density (2.5, 25, 250, 2,500,
25,000 and 250,000 people/km²) is the table's; the controlled-ground-area row and the grey cells
are not derived from a density (casex gives 1, 2, 3, 4, 5 at 0.25 people/km² against the table's
1, 1, 2, 3, 3, and 9, 10, 11 where the table is grey).

How this module reads it:

* **Bands.** A density d falls in the first band whose bound it is strictly below (``d < 5``
  is the "< 5" row, d = 5 is the "< 50" row); d ≥ 50,000 is the last row. A dimension or speed
  falls in the first column whose limit it does not exceed (1 m is the 1 m column, 1.01 m the
  3 m one).
* **Out of scope.** The cells of the ≥ 50,000 row in the 8 m, 20 m and 40 m columns are
  outside the SORA (grey, "not applicable": such operations belong to the certified
  category). :func:`igrc` returns the sentinel :data:`NOT_APPLICABLE` (−1) there, so that a
  vectorised call over many densities still gives a value for every one; pass
  ``not_applicable="raise"`` to get a ValueError instead. A dimension above 40 m or a speed
  above 200 m/s is beyond every column: that always raises, whatever the density.
* **Segments** (:func:`segment_igrc`). The iGRC footprint of a segment is taken to be its
  ground risk area (:mod:`skyrisk.models.ground_risk`: the width-2·L_threat rectangle, moved by the
  wind drift; SORA's footprint is the operational volume plus the ground risk buffer, of which
  this is the project's analogue). Its maximum population density is the largest density
  ``people / δ²`` (converted to people/km²) among the grid cells the area overlaps with a
  positive area (cells it only touches along an edge or at a corner do not count). Parts of
  the area outside the grid count nobody, as everywhere in the project; the fraction outside is
  reported. A segment on the ground (both ends at altitude 0: :func:`skyrisk.assessment.risk.assess` gives
  it an empty area) has no footprint: density NaN and iGRC :data:`NO_GROUND_RISK_AREA` (0).
  SORA also allows averaging the density over a footprint-sized window; the per-cell maximum
  is the conservative choice, and it depends on the grid's cell size.

References
----------
.. [1] JARUS, "JARUS guidelines on Specific Operations Risk Assessment (SORA)", edition 2.5,
   main body (JAR-DEL-SRM-SORA-MB-2.5), Step #2, Table 2 (intrinsic UA ground risk class).
.. [2] JARUS, SORA 2.5 Annex F, "Theoretical basis for ground risk classification and
   mitigation".
.. [3] casex, "Casualty expectation toolbox" (la Cour-Harbo et al., PyPI, CC BY 4.0), version
   1.2.3: ``casex.AnnexFParms.iGRC`` and ``casex.AnnexFTables``.
"""

from __future__ import annotations

import math

import numpy as np

from skyrisk.models.vehicles import as_vehicle
from skyrisk.population.grid import PopulationGrid
from skyrisk.validate import choice, positive_scalar

__all__ = [
    "NOT_APPLICABLE",
    "NO_GROUND_RISK_AREA",
    "IGRC_TABLE",
    "IGRC_ROWS",
    "DENSITY_BANDS_PER_KM2",
    "DIMENSION_LIMITS_M",
    "SPEED_LIMITS_M_S",
    "MICRO_MASS_KG",
    "MICRO_SPEED_M_S",
    "NOT_APPLICABLE_MODES",
    "SEGMENT_IGRC_COLUMNS",
    "igrc",
    "igrc_column",
    "density_row",
    "segment_igrc",
]

NOT_APPLICABLE = -1
"""iGRC sentinel of a grey cell of Table 2: the operation is outside the SORA ("not
applicable"; the certified category)."""

NO_GROUND_RISK_AREA = 0
"""iGRC sentinel of a segment with no ground risk area (on the ground, altitude 0)."""

IGRC_ROWS = (
    "controlled ground area",
    "< 5",
    "< 50",
    "< 500",
    "< 5,000",
    "< 50,000",
    "≥ 50,000",
)
"""Row labels of :data:`IGRC_TABLE`: maximum population density bands [people/km²]."""

DENSITY_BANDS_PER_KM2 = (5.0, 50.0, 500.0, 5_000.0, 50_000.0)
"""Exclusive upper bounds of the density rows after the controlled ground area
[people/km²]; a density at or above the last is the ≥ 50,000 row."""

DIMENSION_LIMITS_M = (1.0, 3.0, 8.0, 20.0, 40.0)
"""Maximum characteristic dimension of each column [m] (inclusive)."""

SPEED_LIMITS_M_S = (25.0, 35.0, 75.0, 120.0, 200.0)
"""Maximum speed of each column [m/s] (inclusive)."""

MICRO_MASS_KG = 0.25
"""The 250 g rule: MTOM at most this [kg] ..."""

MICRO_SPEED_M_S = 25.0
"""... and maximum speed at most this [m/s] give iGRC 1 at any population density."""

_X = NOT_APPLICABLE

IGRC_TABLE = np.array(
    [
        # 1 m    3 m    8 m    20 m   40 m    max characteristic dimension
        # 25     35     75     120    200     max speed [m/s]
        [1, 1, 2, 3, 3],  # controlled ground area
        [2, 3, 4, 5, 6],  # < 5 people/km²
        [3, 4, 5, 6, 7],  # < 50
        [4, 5, 6, 7, 8],  # < 500
        [5, 6, 7, 8, 9],  # < 5,000
        [6, 7, 8, 9, 10],  # < 50,000
        [7, 8, _X, _X, _X],  # ≥ 50,000 (grey: not part of the SORA)
    ],
    dtype=np.int64,
)
"""JARUS SORA 2.5 main body, Table 2, intrinsic UA ground risk class: rows
:data:`IGRC_ROWS` (population density bands), columns the five dimension / speed categories
(:data:`DIMENSION_LIMITS_M`, :data:`SPEED_LIMITS_M_S`); :data:`NOT_APPLICABLE` in the grey
cells.

Source: JARUS, SORA edition 2.5 (JAR-DEL-SRM-SORA-MB-2.5), Step #2, Table 2. Checked cell by
cell, grey cells included, against a transcription of the published table
(``tests/test_published_tables.py``); Annex F [2] gives their quantitative basis, checked
against casex [3] in ``tests/test_casex.py``."""
IGRC_TABLE.setflags(write=False)

NOT_APPLICABLE_MODES = ("sentinel", "raise")
"""What :func:`igrc` does in a grey cell: return :data:`NOT_APPLICABLE`, or raise."""

SEGMENT_IGRC_COLUMNS = (
    "segment",
    "max_density_per_km2",
    "density_row",
    "igrc",
    "outside_fraction",
)
"""Columns of :func:`segment_igrc` besides ``geometry``: ``segment`` (k),
``max_density_per_km2`` [people/km²] (NaN without a footprint), ``density_row`` (a label of
:data:`IGRC_ROWS`, or ``"none"``), ``igrc`` (int; sentinels :data:`NOT_APPLICABLE`,
:data:`NO_GROUND_RISK_AREA`) and ``outside_fraction`` [-] (the part of the area outside the
grid, which counts nobody)."""


# --- the table ----------------------------------------------------------------------------------


def _category(name: str, value, limits, unit: str) -> int:
    x = positive_scalar(name, value, unit)
    for k, limit in enumerate(limits):
        if x <= limit:
            return k
    raise ValueError(
        f"{name} must be ≤ {limits[-1]:g} {unit} for the SORA 2.5 iGRC table (its largest column), "
        f"got {value!r}; a larger UA is outside the SORA (certified category)"
    )


def igrc_column(characteristic_dimension_m: float, max_speed_m_s: float) -> int:
    """Column of Table 2 for a UA: the larger of its dimension's and its speed's category.

    Parameters
    ----------
    characteristic_dimension_m : float
        Maximum characteristic dimension (span, rotor tip to tip) [m], > 0, ≤ 40.
    max_speed_m_s : float
        Maximum speed [m/s], > 0, ≤ 200.

    Returns
    -------
    int
        0–4: the 1 m / 3 m / 8 m / 20 m / 40 m column.

    Raises
    ------
    ValueError
        If either is not finite and > 0, or lies beyond the last column (40 m, 200 m/s).
    """
    dim = _category("characteristic_dimension_m", characteristic_dimension_m, DIMENSION_LIMITS_M, "m")
    spd = _category("max_speed_m_s", max_speed_m_s, SPEED_LIMITS_M_S, "m/s")
    return max(dim, spd)


def _densities(value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"density_per_km2 must be a number or an array of numbers [people/km²], got {value!r}"
        ) from None
    bad = ~np.isfinite(arr) | (arr < 0)
    if bad.any():
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        where = "" if arr.ndim == 0 else f" ({int(bad.sum())} of {arr.size} values), first bad value"
        raise ValueError(f"density_per_km2 must be finite and ≥ 0 people/km²; got{where} {first!r}")
    return arr


def density_row(density_per_km2, controlled=False):
    """Row of Table 2 for population densities: 0 controlled, 1 (< 5) … 6 (≥ 50,000).

    Parameters
    ----------
    density_per_km2 : float or array_like
        Maximum population density [people/km²], finite and ≥ 0.
    controlled : bool or array_like of bool, default False
        Whether the ground area is controlled (no uninvolved people): row 0 whatever the
        density; broadcast against ``density_per_km2``.

    Returns
    -------
    int or ndarray of int64
    """
    d = _densities(density_per_km2)
    rows = 1 + np.searchsorted(np.asarray(DENSITY_BANDS_PER_KM2), d, side="right")
    ctl = _controlled(controlled)
    rows = np.where(ctl, 0, rows).astype(np.int64)
    return int(rows) if rows.ndim == 0 else rows


def _controlled(controlled) -> np.ndarray:
    arr = np.asarray(controlled)
    if arr.dtype != bool:
        raise ValueError(f"controlled must be True, False or an array of booleans, got {controlled!r}")
    return arr


def igrc(
    density_per_km2,
    characteristic_dimension_m: float,
    max_speed_m_s: float,
    mass_kg: float | None = None,
    controlled=False,
    *,
    not_applicable: str = "sentinel",
):
    """Intrinsic ground risk class of JARUS SORA 2.5 (main body Table 2), vectorised over density.

    Parameters
    ----------
    density_per_km2 : float or array_like
        Maximum population density in the iGRC footprint [people/km²], finite and ≥ 0.
    characteristic_dimension_m : float
        The UA's maximum characteristic dimension [m], > 0, ≤ 40.
    max_speed_m_s : float
        The UA's maximum speed [m/s], > 0, ≤ 200.
    mass_kg : float, optional
        MTOM [kg], > 0, for the 250 g rule (≤ 0.25 kg and ≤ 25 m/s: iGRC 1 everywhere);
        ``None`` does not apply the rule.
    controlled : bool or array_like of bool, default False
        Controlled ground area (the first row), broadcast against the densities.
    not_applicable : {"sentinel", "raise"}, default "sentinel"
        In a grey cell (≥ 50,000 people/km² in the 8 m, 20 m or 40 m column): return
        :data:`NOT_APPLICABLE` (−1) there, or raise ValueError.

    Returns
    -------
    int or ndarray of int64
        The iGRC (1–10, or :data:`NOT_APPLICABLE`); an int for scalar inputs, else an array of
        the broadcast shape.

    Raises
    ------
    ValueError
        On a density that is not finite and ≥ 0, a dimension or speed that is not finite and
        > 0 or beyond the table's last column (out of the SORA's scope at any density), a mass
        that is not finite and > 0, a non-boolean ``controlled``, or a grey cell with
        ``not_applicable="raise"``.

    Examples
    --------
    >>> igrc(1_000.0, 0.6, 20.0)     # 500–5,000 people/km², 1 m column
    5
    >>> igrc([4.0, 5.0], 2.0, 20.0)  # the 3 m column; 5 is already the "< 50" band
    array([3, 4])
    """
    choice("not_applicable", not_applicable, NOT_APPLICABLE_MODES)
    column = igrc_column(characteristic_dimension_m, max_speed_m_s)
    micro = False
    if mass_kg is not None:
        m = positive_scalar("mass_kg", mass_kg, "kg")
        micro = m <= MICRO_MASS_KG and float(max_speed_m_s) <= MICRO_SPEED_M_S
    rows = np.asarray(density_row(density_per_km2, controlled))
    out = IGRC_TABLE[rows, column].astype(np.int64)
    if micro:
        out = np.ones_like(out)
    elif not_applicable == "raise" and (out == NOT_APPLICABLE).any():
        d = np.broadcast_to(_densities(density_per_km2), out.shape)
        first = float(d[out == NOT_APPLICABLE].flat[0])
        raise ValueError(
            f"density_per_km2: {first:g} people/km² (the ≥ 50,000 band) with a UA in the "
            f"{DIMENSION_LIMITS_M[column]:g} m / {SPEED_LIMITS_M_S[column]:g} m/s column is outside the SORA "
            "(not applicable: certified category)"
        )
    return int(out) if out.ndim == 0 else out


# --- per segment --------------------------------------------------------------------------------


def _table_epsg(table) -> int | None:
    code = table.attrs.get("epsg") if hasattr(table, "attrs") else None
    if code is None and getattr(table, "crs", None) is not None:
        code = table.crs.to_epsg()
    return None if code is None else int(code)


def _max_density(polygon, grid: PopulationGrid) -> tuple[float, float]:
    """Largest density [people/km²] of the cells a convex polygon overlaps, and the fraction of
    its area outside the grid."""
    from skyrisk.geometry.convex import convex_cell_areas

    if polygon is None or polygon.is_empty or polygon.area <= 0:
        return math.nan, math.nan
    corners = np.asarray(polygon.exterior.coords, dtype=float)[:-1]
    origin = np.array([grid.x0, grid.y0])
    rows, cols, areas, total = convex_cell_areas(corners - origin, 0.0, 0.0, grid.cell_size, grid.shape)
    outside = max(0.0, 1.0 - float(areas.sum()) / total) if total > 0 else math.nan
    if rows.size == 0:
        return 0.0, outside
    density = grid.people[rows, cols] / (grid.cell_size**2) * 1e6
    return float(density.max()), outside


def segment_igrc(
    table_or_plan,
    grid: PopulationGrid,
    vehicle,
    *,
    max_speed: float | None = None,
    characteristic_dimension: float | None = None,
    mass: float | None = None,
    controlled=False,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    epsg: int | None = None,
    half_width: float | None = None,
    not_applicable: str = "sentinel",
):
    """SORA 2.5 iGRC of each segment of a plan, from the densest cell under its ground risk area.

    Parameters
    ----------
    table_or_plan : geopandas.GeoDataFrame or FlightPlan
        The table of :func:`skyrisk.assessment.risk.assess` (its ``geometry`` are the ground risk areas), or
        a plan, which is assessed here with ``grid``, ``wind_speed``, ``wind_from``, ``epsg``
        and ``half_width``.
    grid : PopulationGrid
        People per cell; in the table's CRS.
    vehicle : Vehicle or str
        Its ``characteristic_dimension`` and ``mass`` (taken as the MTOM) by default.
    max_speed : float, optional
        The UA's maximum speed [m/s], > 0; default the larger of the vehicle's cruise speed and
        the fastest planned segment (``speed_m_s``). Pass the UA's real maximum when known:
        SORA classes the aircraft's capability, not the plan.
    characteristic_dimension : float, optional
        [m], > 0; default the vehicle's.
    mass : float, optional
        MTOM [kg], > 0, for the 250 g rule; default the vehicle's mass.
    controlled : bool or array_like of bool, default False
        Controlled ground area, for all segments or per segment.
    wind_speed, wind_from, epsg, half_width
        For assessing a plan (as :func:`skyrisk.assessment.risk.assess`); unused with a table.
    not_applicable : {"sentinel", "raise"}, default "sentinel"
        As :func:`igrc`.

    Returns
    -------
    geopandas.GeoDataFrame
        One row per segment, columns :data:`SEGMENT_IGRC_COLUMNS`, geometry the ground risk
        area, the table's CRS. ``attrs``: ``column`` (0–4), ``characteristic_dimension_m``,
        ``max_speed_m_s``, ``mass_kg``, and ``igrc_max``, the plan's iGRC (the largest over
        its segments; :data:`NOT_APPLICABLE` if any segment is).

    Raises
    ------
    ValueError
        On a bad argument (the message names it), a table without the assessment's columns or
        in another CRS than the grid, or as :func:`igrc`.
    """
    import geopandas as gpd

    v = as_vehicle(vehicle)
    table = _igrc_input(table_or_plan, grid, v, dict(wind_speed=wind_speed, wind_from=wind_from, epsg=epsg,
                                                     half_width=half_width))
    dim, speed, m = _ua_figures(v, table, max_speed, characteristic_dimension, mass)
    column = igrc_column(dim, speed)
    n = len(table)
    ctl = _controlled(controlled)
    if ctl.ndim and ctl.shape != (n,):
        raise ValueError(f"controlled must be one boolean or one per segment ({n}), got shape {ctl.shape}")
    ctl = np.broadcast_to(ctl, (n,))
    densities = np.empty(n)
    outside = np.empty(n)
    for k, polygon in enumerate(table.geometry.values):
        densities[k], outside[k] = _max_density(polygon, grid)
    has_area = np.isfinite(densities)
    classes = np.full(n, NO_GROUND_RISK_AREA, dtype=np.int64)
    labels = np.full(n, "none", dtype=object)
    if has_area.any():
        classes[has_area] = igrc(densities[has_area], dim, speed, m, ctl[has_area], not_applicable=not_applicable)
        rows = np.atleast_1d(density_row(densities[has_area], ctl[has_area]))
        labels[has_area] = [IGRC_ROWS[i] for i in rows]
    out = gpd.GeoDataFrame(
        {
            "segment": table["segment"].to_numpy(dtype=np.int64),
            "max_density_per_km2": densities,
            "density_row": labels,
            "igrc": classes,
            "outside_fraction": outside,
        },
        geometry=list(table.geometry.values),
        crs=table.crs,
    )
    out.attrs.update(column=column, characteristic_dimension_m=dim, max_speed_m_s=speed, mass_kg=m,
                     igrc_max=_plan_igrc(classes[has_area]))
    return out


def _igrc_input(table_or_plan, grid, v, conditions: dict):
    """The assessment table :func:`segment_igrc` classifies: the plan assessed on ``grid``, or the
    table given, checked to be an assessment in the grid's CRS."""
    import geopandas as gpd

    from skyrisk.assessment.model import RiskModel
    from skyrisk.assessment.risk import ASSESSMENT_COLUMNS, assess
    from skyrisk.flightplan.plan import FlightPlan

    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid, got {type(grid).__name__}")
    if isinstance(table_or_plan, FlightPlan):
        # Every segment reports its own share outside the grid (``outside_fraction``), so a
        # plan reaching beyond the data is assessed and says so rather than being refused.
        return assess(table_or_plan, v, grid, model=RiskModel(half_width=conditions["half_width"]),
                      wind_speed=conditions["wind_speed"], wind_from=conditions["wind_from"],
                      epsg=conditions["epsg"], allow_outside=True)
    table = table_or_plan
    missing = [c for c in ("segment", "speed_m_s") if c not in getattr(table, "columns", ())]
    if missing or not isinstance(table, gpd.GeoDataFrame):
        raise ValueError(
            "table_or_plan must be a skyrisk.flightplan.plan.FlightPlan or the GeoDataFrame of "
            f"skyrisk.assessment.risk.assess (columns {list(ASSESSMENT_COLUMNS[:3])}…, geometry the ground risk "
            f"areas); got {type(table).__name__}" + (f" lacking {missing}" if missing else "")
        )
    code = _table_epsg(table)
    if code is not None and grid.crs is not None and code != grid.crs:
        raise ValueError(
            f"table_or_plan: the table is in EPSG:{code} but the grid in EPSG:{grid.crs}; "
            "assess the plan on this grid, or pass the plan itself as table_or_plan"
        )
    return table


def _ua_figures(v, table, max_speed, characteristic_dimension, mass) -> tuple[float, float, float]:
    """(characteristic dimension [m], maximum speed [m/s], MTOM [kg]) of the UA for Table 2."""
    dim = v.characteristic_dimension if characteristic_dimension is None else positive_scalar(
        "characteristic_dimension", characteristic_dimension, "m")
    planned = table["speed_m_s"].to_numpy(dtype=float)
    if max_speed is None:
        speed = max([v.cruise_speed, *planned[np.isfinite(planned)].tolist()])
    else:
        speed = positive_scalar("max_speed", max_speed, "m/s")
    m = v.mass if mass is None else positive_scalar("mass", mass, "kg")
    return dim, speed, m


def _plan_igrc(flown: np.ndarray) -> int:
    """The plan's iGRC: its segments' largest, NOT_APPLICABLE if any is, NO_GROUND_RISK_AREA if none flies."""
    if flown.size == 0:
        return NO_GROUND_RISK_AREA
    if (flown == NOT_APPLICABLE).any():
        return NOT_APPLICABLE
    return int(flown.max())
