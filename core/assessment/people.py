"""Where the people under a ground risk area come from, and their shelter ([1] Eq. 26, 3).

:class:`PeopleSource` is set up once for a plan (or a raster) from a population grid and/or
functional zones, and then gives, for any ground risk area, the people in each of its pieces
(cell ∩ zone) with the shelter factor of the piece, and the same people weighted by how long
the segment threatens them (:class:`skyrisk.assessment.exposure_time.SegmentArea`).

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Eq. 3, 26.
"""

from __future__ import annotations

import numpy as np

from skyrisk.geometry.convex import convex_cell_areas, convex_cell_areas_many, polygon_cell_window_areas
from skyrisk.models.dasymetric import zone_densities
from skyrisk.models.zone_presets import ZONE_CLASS_COLUMN, resolved_shelter_factors

__all__ = ["PeopleSource", "PeoplePieces", "ManyPeoplePieces"]


class PeoplePieces:
    """The people of one ground risk area by piece.

    Attributes
    ----------
    people : ndarray
        People in each piece [persons].
    weighted : ndarray
        The same, each times the mean time weight ω over the piece [persons].
    shelter : ndarray
        Shelter factor of each piece [-].
    """

    __slots__ = ("people", "weighted", "shelter")

    def __init__(self, people, weighted, shelter):
        self.people = np.asarray(people, dtype=np.float64)
        self.weighted = np.asarray(weighted, dtype=np.float64)
        self.shelter = np.asarray(shelter, dtype=np.float64)


_NONE = PeoplePieces(np.zeros(0), np.zeros(0), np.zeros(0))


class ManyPeoplePieces(PeoplePieces):
    """The people of many ground risk areas by piece: :class:`PeoplePieces` with ``owner``, the
    area (row of the batch) each piece belongs to. An area with no piece has no people."""

    __slots__ = ("owner",)

    def __init__(self, owner, people, weighted, shelter):
        super().__init__(people, weighted, shelter)
        self.owner = np.asarray(owner, dtype=np.int64)


class PeopleSource:
    """Where the people and their shelter come from, set up once for a plan or a raster.

    Parameters
    ----------
    grid : PopulationGrid or None
        People per cell; when given, the people come from it and zones only set the shelter of
        the part of each cell inside them (people outside every zone get ``shelter_default``).
    zones : geopandas.GeoDataFrame or None
        Functional zones, validated, in the assessment's CRS.
    regional_total, density_weights, preset, reading
        The zones' dasymetric densities when there is no grid
        (:func:`skyrisk.models.dasymetric.zone_densities`).
    shelter_factors : mapping or None
        User shelter factors over the preset's.
    shelter_default : float
        Shelter factor of people outside every zone [-].
    """

    def __init__(self, grid, zones, regional_total, density_weights, shelter_factors, shelter_default,
                 preset, reading):
        import shapely

        self.grid = grid
        self.zones = zones
        self.shelter_default = shelter_default
        self.shelters = resolved_shelter_factors(shelter_factors, preset)
        self.source = "none"
        if zones is not None:
            self.zone_c = np.array([self.shelters[k] for k in zones[ZONE_CLASS_COLUMN]], dtype=np.float64)
            self.zone_geoms = np.asarray(zones.geometry.values, dtype=object)
        if grid is not None:
            self.source = "grid"
            if zones is not None:
                origin = np.array([grid.x0, grid.y0])
                self.zone_local = shapely.transform(self.zone_geoms, lambda xy: xy - origin)
                # Prepared: the covers / intersects tests of every cell against a zone use its index.
                shapely.prepare(self.zone_local)
                self.zone_edges = shapely.boundary(self.zone_local)
                shapely.prepare(self.zone_edges)
                self.tree = shapely.STRtree(self.zone_local)
        elif zones is not None:
            self.source = "zones"
            self.rho = zone_densities(zones, regional_total, density_weights, preset=preset, reading=reading)

    def pieces(self, corners_local, area) -> PeoplePieces:
        """The people of a ground risk area by piece.

        Parameters
        ----------
        corners_local : ndarray, shape (4, 2)
            The area's corners relative to the grid's origin (x0, y0) [m].
        area : skyrisk.assessment.exposure_time.SegmentArea
            The area (its polygon in the assessment's CRS, and its time weights).
        """
        if self.source == "grid":
            return self._grid_pieces(corners_local, area)
        if self.source == "zones":
            return self._zone_pieces(area)
        return _NONE

    def pieces_many(self, corners_local, counts, areas) -> ManyPeoplePieces:
        """:meth:`pieces` of many ground risk areas at once (the same pieces' people, up to the
        order of the sums).

        Parameters
        ----------
        corners_local : ndarray, shape (m, n, 2)
            Each area's corners relative to the grid's origin [m], area k's the first
            ``counts[k]``.
        counts : ndarray of int, shape (m,)
        areas : skyrisk.assessment.exposure_time.SegmentAreas
            The same m areas.
        """
        if self.source == "grid":
            return self._grid_pieces_many(corners_local, counts, areas)
        if self.source == "zones":
            return self._zone_pieces_many(areas)
        return ManyPeoplePieces(np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0))

    def _grid_pieces_many(self, corners_local, counts, areas) -> ManyPeoplePieces:
        import shapely

        g = self.grid
        d = g.cell_size
        d2 = d * d
        m = len(counts)
        owner, rows, cols, cell_area, _ = convex_cell_areas_many(corners_local, counts, 0.0, 0.0, d, g.shape)
        people_cells = g.people[rows, cols]
        omega = areas.weights_at(owner, g.x0 + (cols + 0.5) * d, g.y0 - (rows + 0.5) * d)
        every = np.arange(m)
        if self.zones is None:
            return ManyPeoplePieces(every, np.bincount(owner, people_cells * cell_area, m) / d2,
                                    np.bincount(owner, people_cells * cell_area * omega, m) / d2,
                                    np.full(m, self.shelter_default))
        nz = len(self.zone_local)
        local = _polygons(corners_local, counts)
        # The zones each area meets (zone_cell_areas for each): a zone that covers the whole area
        # holds each of its cells' part (zone ∩ area ∩ cell is area ∩ cell); the others are
        # overlaid cell by cell.
        pair_seg, pair_zone = self.tree.query(local)
        # The zones are prepared: testing them against the areas is faster than the reverse.
        meets = shapely.intersects(self.zone_local[pair_zone], local[pair_seg])
        pair_seg, pair_zone = pair_seg[meets], pair_zone[meets]
        full = shapely.covers(self.zone_local[pair_zone], local[pair_seg])
        lo = np.searchsorted(owner, every, side="left")
        hi = np.searchsorted(owner, every, side="right")
        cell_f, zone_f = _expand(lo, hi, pair_seg[full], pair_zone[full])
        cell, zone = _expand(lo, hi, pair_seg[~full], pair_zone[~full])
        a = np.zeros(len(cell))
        if len(cell):
            # Where each cell lies for each zone, found once per (cell, zone) of the plan: outside,
            # inside (the zone's boundary does not meet it: it holds the area's part of the
            # cell), or crossed by the boundary (intersected; a cell the zone covers up to its
            # boundary, or only touches, gives its part, or 0, to rounding: as zone_cell_areas,
            # which tells them apart with covers and touches, slower).
            ncols = g.shape[1]
            key, back = np.unique((rows[cell] * ncols + cols[cell]) * nz + zone, return_inverse=True)
            back = back.ravel()
            ki, kj, kz = key // nz // ncols, key // nz % ncols, key % nz
            boxes = shapely.box(kj * d, -(ki + 1) * d, (kj + 1) * d, -ki * d)
            meets = shapely.intersects(self.zone_local[kz], boxes)
            crossed = np.zeros(len(key), dtype=bool)
            crossed[meets] = shapely.intersects(self.zone_edges[kz[meets]], boxes[meets])
            meets, crossed = meets[back], crossed[back]
            inside, edge = np.flatnonzero(meets & ~crossed), np.flatnonzero(crossed)
            a[inside] = cell_area[cell[inside]]
            # zone ∩ area ∩ cell for the cells the zone's boundary crosses.
            a[edge] = polygon_cell_window_areas(corners_local, counts, owner[cell[edge]], rows[cell[edge]],
                                                cols[cell[edge]], d, self.zone_local, zone[edge])
        cell = np.concatenate([cell_f, cell])
        zone = np.concatenate([zone_f, zone])
        a = np.concatenate([cell_area[cell_f], a])
        covered = np.bincount(cell, a, len(cell_area))
        pc = people_cells[cell]
        keys, back = np.unique(owner[cell] * nz + zone, return_inverse=True)
        back = back.ravel()
        zone_people = np.bincount(back, pc * a, len(keys)) / d2
        zone_weighted = np.bincount(back, pc * a * omega[cell], len(keys)) / d2
        # Rounding only (a cell's zone pieces add up to its area to ~1e-16 relative): no
        # cell holds fewer than no people outside the zones.
        rest = np.clip(cell_area - covered, 0.0, None)
        return ManyPeoplePieces(
            np.concatenate([keys // nz, every]),
            np.concatenate([zone_people, np.bincount(owner, people_cells * rest, m) / d2]),
            np.concatenate([zone_weighted, np.bincount(owner, people_cells * rest * omega, m) / d2]),
            np.concatenate([self.zone_c[keys % nz], np.full(m, self.shelter_default)]))

    def _zone_pieces_many(self, areas) -> ManyPeoplePieces:
        import shapely

        seg, idx = self.zones.sindex.query(areas.polygon, predicate="intersects")
        parts = shapely.intersection(self.zone_geoms[idx], areas.polygon[seg])
        a = shapely.area(parts)
        shares = areas.time_shares(parts, seg)
        return ManyPeoplePieces(seg, self.rho[idx] * a, self.rho[idx] * shares * areas.area_m2[seg], self.zone_c[idx])

    def _grid_pieces(self, corners_local, area) -> PeoplePieces:
        import shapely

        g = self.grid
        d = g.cell_size
        d2 = d * d
        rows, cols, areas, _ = convex_cell_areas(corners_local, 0.0, 0.0, d, g.shape)
        people_cells = g.people[rows, cols]
        omega = area.weights_at(g.x0 + (cols + 0.5) * d, g.y0 - (rows + 0.5) * d)
        if self.zones is None:
            people = float((people_cells * areas).sum() / d2)
            weighted = float((people_cells * areas * omega).sum() / d2)
            return PeoplePieces([people], [weighted], [self.shelter_default])
        local_poly = shapely.Polygon(corners_local)
        boxes = shapely.box(cols * d, -(rows + 1) * d, (cols + 1) * d, -rows * d)
        covered = np.zeros(areas.shape)
        people, weighted, shelter = [], [], []
        for z in self.tree.query(local_poly, predicate="intersects"):
            a = zone_cell_areas(self.zone_local[z], local_poly, boxes, areas)
            if a is None:
                continue
            covered += a
            people.append(float((people_cells * a).sum() / d2))
            weighted.append(float((people_cells * a * omega).sum() / d2))
            shelter.append(self.zone_c[z])
        # Rounding only (a cell's zone pieces add up to its area to ~1e-16 relative): no
        # cell holds fewer than no people outside the zones.
        rest = np.clip(areas - covered, 0.0, None)
        people.append(float((people_cells * rest).sum() / d2))
        weighted.append(float((people_cells * rest * omega).sum() / d2))
        shelter.append(self.shelter_default)
        return PeoplePieces(people, weighted, shelter)

    def _zone_pieces(self, area) -> PeoplePieces:
        import shapely

        polygon = area.polygon
        idx = self.zones.sindex.query(polygon, predicate="intersects")
        if idx.size == 0:
            return _NONE
        parts = shapely.intersection(self.zone_geoms[idx], polygon)
        a = shapely.area(parts)
        shares = np.array([area.time_share(part) for part in parts])
        return PeoplePieces(self.rho[idx] * a, self.rho[idx] * shares * area.area_m2, self.zone_c[idx])


def zone_cell_areas(zone, area_polygon, boxes, cell_areas):
    """Area [m²] of ``zone ∩ area_polygon`` in each cell, or None when they share no area.

    ``boxes`` are the cells the (convex) area polygon overlaps and ``cell_areas`` the area of
    the polygon in each (:func:`skyrisk.geometry.convex.convex_cell_areas`). A cell the zone covers
    holds exactly the polygon's part of the cell; only the cells the zone's boundary crosses
    need a polygon intersection. ``zone`` should be prepared (``shapely.prepare``).
    """
    import shapely

    out = np.zeros(cell_areas.shape)
    hit = np.flatnonzero(shapely.intersects(zone, boxes))
    if hit.size == 0:
        return None
    inside = shapely.covers(zone, boxes[hit])
    out[hit[inside]] = cell_areas[hit[inside]]
    # Cells the zone only touches (a shared edge or corner) hold none of it.
    edge = hit[~inside]
    edge = edge[~shapely.touches(zone, boxes[edge])]
    if edge.size:
        piece = shapely.intersection(zone, area_polygon)
        if piece.is_empty:
            return None
        out[edge] = shapely.area(shapely.intersection(boxes[edge], piece))
    elif not inside.any():
        return None
    return out


def _polygons(corners, counts):
    """Shapely polygons of the first ``counts[k]`` rows of ``corners[k]``, for every k."""
    import shapely

    out = np.empty(len(counts), dtype=object)
    for n in np.unique(counts):
        k = np.flatnonzero(counts == n)
        out[k] = shapely.polygons(corners[k, :n])
    return out


def _expand(lo, hi, seg, zone):
    """(cell, zone) for every cell ``lo[seg]:hi[seg]`` of each (seg, zone) pair."""
    n = hi[seg] - lo[seg]
    start = np.repeat(lo[seg], n)
    step = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    return (start + step).astype(np.int64), np.repeat(zone, n)
