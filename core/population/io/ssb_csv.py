"""Statistics Norway's ``rute_100m sum`` text files (cell id, count).
"""

from __future__ import annotations

import math
import re

import numpy as np

from skyrisk.population.grid import PopulationGrid
from skyrisk.population.io._common import MAX_TARGET_CELLS, GridFileError, existing_file
from skyrisk.ranges import PHYSICAL_RANGES
from skyrisk.validate import positive_scalar

__all__ = ["load_ssb_csv"]


SSB_HEADER = re.compile(r"^rute_(\d+(?:\.\d+)?)m\s+sum$", re.ASCII)


SSB_MAX_ID_DIGITS = 15  # x = id // 10^7 − 2,000,000 < 98,000 km: every real id has 14 digits


SSB_ID = re.compile(rf"^\d{{1,{SSB_MAX_ID_DIGITS}}}$", re.ASCII)


SSB_COUNT = re.compile(r"^[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d{1,3})?$", re.ASCII)


def load_ssb_csv(path, cell_size: float = 100.0) -> PopulationGrid:
    """A Statistics Norway (SSB) grid file ``rute_100m sum`` as a population grid in EPSG:25833.

    The file is space-separated text: a header ``rute_<δ>m sum``, then one line per cell with
    its id and persons. An id encodes the cell's lower-left corner in ETRS89 / UTM 33N:
    ``x = id // 10^7 − 2,000,000``, ``y = id % 10^7`` [m].

    Parameters
    ----------
    path : str or path-like
        The text file.
    cell_size : float
        Cell side δ [m]; must equal the δ in the header.

    Returns
    -------
    PopulationGrid
        Persons per cell [persons], EPSG:25833.

    Raises
    ------
    GridFileError
        If the file does not exist, is not text, or its header is not ``rute_<δ>m sum``.
    ValueError
        If ``cell_size`` is not > 0 or differs from the header, a line cannot be parsed as
        ``<id> <count>`` (an id of 1 to 15 ASCII digits, a decimal count: no ``nan``, ``inf``,
        underscores or other scripts' digits), a count is negative or beyond the float range or
        more than 10 persons per m² of the cell (``skyrisk.ranges.PHYSICAL_RANGES["persons_per_area"]``), a
        corner is not on the δ lattice, an id occurs twice (line numbers are given), the cells
        span more than 2·10⁸ lattice cells, or there are no cells.
    """
    p = existing_file(path)
    d = positive_scalar("cell_size", cell_size, "m")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise GridFileError(f"path {str(p)!r} is not a text file ({exc})") from None
    except OSError as exc:
        raise GridFileError(f"path {str(p)!r} cannot be read ({exc.strerror or exc})") from None
    lines = text.splitlines()
    header = lines[0].strip() if lines else ""
    m = SSB_HEADER.match(header)
    if m is None:
        raise GridFileError(
            f"path {str(p)!r} is not an SSB grid file: line 1 must be 'rute_<size>m sum' "
            f"(e.g. 'rute_100m sum'), got {header[:60]!r}"
        )
    if not math.isclose(float(m.group(1)), d, rel_tol=1e-12):
        raise ValueError(
            f"cell_size must match the header of {p.name} ({header!r}), got {cell_size!r}"
        )
    density = PHYSICAL_RANGES["persons_per_area"]
    most = density.high * d * d  # [persons] the most one cell can hold
    ids, people, line_no = [], [], []
    for n, line in enumerate(lines[1:], start=2):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 2 or not SSB_ID.match(parts[0]) or not SSB_COUNT.match(parts[1]):
            raise ValueError(
                f"{p.name} line {n}: expected '<cell id> <persons>' (an id of up to "
                f"{SSB_MAX_ID_DIGITS} digits, a decimal count), got {line.strip()[:60]!r}"
            )
        cell_id = int(parts[0])
        count = float(parts[1])
        if not math.isfinite(count) or count < 0.0:
            raise ValueError(
                f"{p.name} line {n}: persons must be finite and ≥ 0, got {line.strip()[:60]!r}"
            )
        if count > most:
            raise ValueError(
                f"{p.name} line {n}: cell {parts[0]} holds {count:.6g} persons, more than the {most:.6g} a "
                f"{d:g} m cell can hold at {density.high:g} persons/m²: {density.reason}"
            )
        ids.append(cell_id)
        people.append(count)
        line_no.append(n)
    if not ids:
        raise ValueError(f"{p.name} has a header but no cells")
    ids_arr = np.array(ids, dtype=np.int64)
    x = (ids_arr // 10**7 - 2_000_000).astype(np.float64)
    y = (ids_arr % 10**7).astype(np.float64)
    off = (np.fmod(x, d) != 0.0) | (np.fmod(y, d) != 0.0)
    if off.any():
        k = int(np.flatnonzero(off)[0])
        raise ValueError(
            f"{p.name} line {line_no[k]}: cell id {ids[k]} has lower-left corner ({x[k]:.0f}, "
            f"{y[k]:.0f}), which is not on the {d:g} m lattice; {int(off.sum())} such lines"
        )
    order = np.argsort(ids_arr, kind="stable")
    same = np.flatnonzero(ids_arr[order][1:] == ids_arr[order][:-1])
    if same.size:
        a, b = int(order[same[0]]), int(order[same[0] + 1])
        raise ValueError(
            f"{p.name}: cell id {ids[a]} occurs on lines {line_no[a]} and {line_no[b]}; each "
            f"cell must occur once ({same.size} duplicates)"
        )
    j = np.rint((x - x.min()) / d).astype(np.int64)
    i = np.rint((y.max() - y) / d).astype(np.int64)
    nrows, ncols = int(i.max()) + 1, int(j.max()) + 1
    if nrows * ncols > MAX_TARGET_CELLS:
        raise ValueError(
            f"{p.name}: the cells span {nrows:,} × {ncols:,} cells of {d:g} m (x {x.min():.0f}–"
            f"{x.max():.0f} m, y {y.min():.0f}–{y.max():.0f} m), more than {MAX_TARGET_CELLS:,}; "
            "a grid file holds one region"
        )
    grid = np.zeros((nrows, ncols))
    grid[i, j] = np.array(people)
    return PopulationGrid(grid, float(x.min()), float(y.max()) + d, d, 25833)
