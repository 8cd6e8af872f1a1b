"""The marker a batch result carries: which skyrisk wrote it, from which inputs.

Every file ``skyrisk batch`` writes (the routes and summary GeoParquet files, each chunk of an
unfinished run, each layer of a GeoPackage) holds one JSON object under :data:`MARKER_KEY`: in a
GeoParquet file's schema metadata (beside GeoParquet's own ``geo``), in a GeoPackage layer's
metadata. It says what the results were computed from:

* ``grid``: the grid's SHA-256 (of the file's bytes and sidecars with its reading options, or of
  a grid in memory's people array; :meth:`skyrisk.batch.GridSource.fingerprint`), its lattice and
  a description;
* ``parameters``: r, σ, method, weight, max_detour and the SHA-256 of the no-fly polygons (WKB);
* ``limits``: max_window_cells and max_labels (they decide whether a pair completes, not its
  routes, so a resume may change them).

The pairs' coordinates are kept per id in the summary's ``start_x … goal_y`` columns (float64,
exact), where a resume compares them. A file without the marker was not written by
``skyrisk batch``, and a batch never writes over it.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from pathlib import Path

__all__ = ["MARKER_KEY", "MARKER_VERSION", "run_marker", "read_marker", "marker_differences"]

MARKER_KEY = b"skyrisk"
"""Schema-metadata key of the marker in a GeoParquet file (``skyrisk`` in a GeoPackage layer's metadata)."""

MARKER_KIND = "skyrisk batch result"

MARKER_VERSION = 1
"""Version of the marker's layout; a result with another version is not resumed."""


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("skyrisk")
    except Exception:  # noqa: BLE001 - a source checkout without installed metadata
        return "unknown"


def _no_fly_digest(polygons) -> str:
    import shapely

    h = hashlib.sha256()
    for polygon in polygons:
        h.update(shapely.to_wkb(polygon, byte_order=1))
    return h.hexdigest()


def run_marker(source, params) -> dict:
    """The marker of a run of ``params`` (:class:`skyrisk.batch.PairParameters`) on ``source``."""
    return {
        "kind": MARKER_KIND,
        "version": MARKER_VERSION,
        "skyrisk": _version(),
        "grid": source.fingerprint(),
        "parameters": {"r_m": params.r, "sigma_m": params.sigma, "method": params.method, "weight": params.weight,
                       "max_detour": params.max_detour, "no_fly_polygons": len(params.no_fly),
                       "no_fly_sha256": _no_fly_digest(params.no_fly)},
        "limits": {"max_window_cells": params.max_window_cells, "max_labels": params.max_labels},
    }


def _encode(marker: dict) -> bytes:
    return json.dumps(marker, sort_keys=True, allow_nan=False).encode()


def _decode(raw) -> dict | None:
    try:
        marker = json.loads(raw)
    except (TypeError, ValueError):
        return None
    return marker if isinstance(marker, dict) and marker.get("kind") == MARKER_KIND else None


def write_parquet(frame, path, marker: dict) -> None:
    """Write the GeoDataFrame ``frame`` to ``path`` as GeoParquet with ``marker`` in its schema
    metadata (geopandas writes the table and its ``geo`` metadata, the marker is added beside)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    table = pq.read_table(pa.BufferReader(buffer.getvalue()))
    metadata = {**(table.schema.metadata or {}), MARKER_KEY: _encode(marker)}
    pq.write_table(table.replace_schema_metadata(metadata), path)


def gpkg_layer_metadata(marker: dict) -> dict:
    """``layer_metadata`` for :meth:`geopandas.GeoDataFrame.to_file` (pyogrio) carrying ``marker``."""
    return {MARKER_KEY.decode(): _encode(marker).decode()}


def read_marker(path) -> dict | None:
    """The marker of a file ``skyrisk batch`` wrote (GeoParquet, or a GeoPackage's ``routes``
    and ``summary`` layers, which must both carry one); None for any other file, also one that
    cannot be read as either."""
    path = Path(path)
    if path.suffix.lower() == ".gpkg":
        import pyogrio

        markers = []
        for layer in ("routes", "summary"):
            try:
                info = pyogrio.read_info(path, layer=layer)
            except Exception:  # noqa: BLE001 - not a GeoPackage, or no such layer: not ours
                return None
            markers.append(_decode((info.get("layer_metadata") or {}).get(MARKER_KEY.decode())))
        return markers[0] if markers[0] is not None and markers[0] == markers[1] else None
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowException):
        return None
    return _decode(metadata.get(MARKER_KEY))


def _same_number(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def marker_differences(stored: dict, current: dict, names: dict) -> list[str]:
    """What differs between a stored result's marker and this run's, one phrase each to follow
    "holds results" (empty: the same inputs). ``names`` maps ``grid``, ``no_fly``, ``r_m``, ``sigma_m``, ``method``,
    ``weight``, ``max_detour`` to the names the caller's interface gives them."""
    if stored.get("version") != current["version"]:
        return [f"whose marker has version {stored.get('version')!r} (written by skyrisk "
                f"{stored.get('skyrisk', 'unknown')}), this skyrisk writes version {current['version']}"]
    out = []
    have, want = stored.get("parameters", {}), current["parameters"]
    for key in ("r_m", "sigma_m", "method", "weight", "max_detour"):
        if not _same_number(have.get(key), want[key]):
            out.append(f"computed with {key} = {have.get(key)!r} ({names[key]}), not {want[key]!r}")
    if have.get("no_fly_sha256") != want["no_fly_sha256"]:
        then, now = have.get("no_fly_polygons", "?"), want["no_fly_polygons"]
        out.append(f"computed with other no-fly areas ({names['no_fly']}: {then} polygon{'' if then == 1 else 's'} "
                   f"then, {now} now, and not the same ones)")
    grid_then, grid_now = stored.get("grid", {}), current["grid"]
    if grid_then.get("sha256") != grid_now["sha256"]:
        same_lattice = grid_then.get("lattice") == grid_now["lattice"]
        what = "the same lattice, other people" if same_lattice else "another lattice"
        out.append(f"computed on another grid ({names['grid']}; {what}): then {grid_then.get('description', '?')}, "
                   f"sha256 {str(grid_then.get('sha256', '?'))[:12]}… of {grid_then.get('of', '?')}; now "
                   f"{grid_now['description']}, sha256 {grid_now['sha256'][:12]}… of {grid_now['of']}")
    return out
