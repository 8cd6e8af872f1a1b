"""The coefficient tables entered in core against their published sources, as transcribed in
../shared/data (skipped with the reason when that folder is absent, required under CI=true).

* ``su2022_zone_tables.csv``: Su, Xu and Inalhan (DASC 2022), Table I (density weight of each
  functional-zone class) and Table II (shelter factor, and "Ground vehicles" = 0.5).
* ``sora25_igrc_table.csv``: JARUS SORA 2.5 main body (JAR-DEL-SRM-SORA-MB-2.5), Step #2, Table 2,
  the intrinsic ground risk class, ``NA`` in the grey cells.
"""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest

from skyrisk.assessment import (
    DENSITY_BANDS_PER_KM2,
    DIMENSION_LIMITS_M,
    IGRC_ROWS,
    IGRC_TABLE,
    NOT_APPLICABLE,
    SPEED_LIMITS_M_S,
    density_row,
    igrc,
)
from skyrisk.models import (
    ROAD_SHELTER_FACTOR,
    SU2022_CLASS_LABELS,
    SU2022_DENSITY_WEIGHTS,
    SU2022_GROUND_VEHICLE_SHELTER,
    SU2022_PRESET,
    SU2022_SHELTER_FACTORS,
    SU2022_ZONE_CLASSES,
)


def _rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def su2022_tables(shared_data):
    return _rows(shared_data / "su2022_zone_tables.csv")


@pytest.fixture(scope="module")
def sora_table(shared_data):
    return _rows(shared_data / "sora25_igrc_table.csv")


def test_su2022_preset_is_tables_i_and_ii(su2022_tables):
    by_label = {label: key for key, label in SU2022_CLASS_LABELS.items()}
    classes = [r for r in su2022_tables if r["zone_class"] != "Ground vehicles"]
    # the same classes, one row each, in the paper's order
    assert [by_label[r["zone_class"]] for r in classes] == list(SU2022_ZONE_CLASSES)
    for r in classes:
        key = by_label[r["zone_class"]]
        assert SU2022_DENSITY_WEIGHTS[key] == float(r["density_weight"]), key  # Table I
        assert SU2022_SHELTER_FACTORS[key] == float(r["shelter_factor"]), key  # Table II
        assert SU2022_PRESET.density_weights[key] == float(r["density_weight"])
        assert SU2022_PRESET.shelter_factors[key] == float(r["shelter_factor"])
    vehicles = [r for r in su2022_tables if r["zone_class"] == "Ground vehicles"]
    assert len(vehicles) == 1 and vehicles[0]["density_weight"] == ""
    assert SU2022_GROUND_VEHICLE_SHELTER == ROAD_SHELTER_FACTOR == float(vehicles[0]["shelter_factor"])


def _band(label: str):
    """'< 5,000' → 5000.0; '>= 50000' → ('>=', 50000.0); 'controlled ground area' → None."""
    if label == "controlled ground area":
        return None
    m = re.fullmatch(r"(<|>=|≥)\s*([\d,]+)", label.strip())
    assert m, label
    return m.group(1).replace("≥", ">="), float(m.group(2).replace(",", ""))


def test_sora_igrc_table_bands_and_grey_cells(sora_table):
    columns = [c for c in sora_table[0] if c != "max_population_density_per_km2"]
    # the columns: dimension and speed limits of each
    limits = [tuple(float(x) for x in re.fullmatch(r"dim_(\d+)m_speed_(\d+)", c).groups()) for c in columns]
    assert [d for d, _ in limits] == list(DIMENSION_LIMITS_M)
    assert [v for _, v in limits] == list(SPEED_LIMITS_M_S)
    # the rows: the same bands, in order
    assert len(sora_table) == len(IGRC_ROWS) == IGRC_TABLE.shape[0]
    bands = [_band(r["max_population_density_per_km2"]) for r in sora_table]
    assert bands[0] is None and IGRC_ROWS[0] == "controlled ground area"
    assert [b[1] for b in bands[1:-1]] == list(DENSITY_BANDS_PER_KM2) and all(b[0] == "<" for b in bands[1:-1])
    assert bands[-1] == (">=", DENSITY_BANDS_PER_KM2[-1])
    for label, band in zip(IGRC_ROWS[1:], bands[1:]):
        assert _band(label) == band
    # every cell, grey ones included
    published = np.array([[NOT_APPLICABLE if r[c] == "NA" else int(r[c]) for c in columns] for r in sora_table])
    np.testing.assert_array_equal(IGRC_TABLE, published)


def test_sora_igrc_reads_the_published_table_at_every_band_edge(sora_table):
    columns = [c for c in sora_table[0] if c != "max_population_density_per_km2"]
    for j, c in enumerate(columns):
        dim, speed = DIMENSION_LIMITS_M[j], SPEED_LIMITS_M_S[j]
        expected = [NOT_APPLICABLE if r[c] == "NA" else int(r[c]) for r in sora_table]
        assert igrc(0.0, dim, speed, controlled=True) == expected[0]
        for i, bound in enumerate(DENSITY_BANDS_PER_KM2, start=1):
            below = np.nextafter(bound, 0.0)
            assert density_row(below) == i and igrc(below, dim, speed) == expected[i], (c, bound)
            assert density_row(bound) == i + 1  # a band's bound belongs to the next row
        assert igrc(DENSITY_BANDS_PER_KM2[-1], dim, speed) == expected[-1]
        assert igrc(1e9, dim, speed) == expected[-1]
