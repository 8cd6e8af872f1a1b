"""Types at the public boundary (skyrisk.validate) and the CRS rule for computation (skyrisk.population.grid).

Issue 12, section 4: ``cell_size=True``, ``r="120"``, complex arrays were accepted silently; a grid
in EPSG:3857 was computed in as if its metres were ground metres.
"""

from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

from skyrisk.crs import MAX_SCALE_ERROR, check_crs_scale, check_metric_crs
from skyrisk.exposure import path_exposure
from skyrisk.population import PopulationGrid
from skyrisk.validate import (
    choice,
    finite_scalar,
    integer_scalar,
    nonnegative_scalar,
    positive_scalar,
    real_array,
    vertices_array,
)

X0, Y0 = 565_000.0, 6_496_000.0  # SWEREF99 TM, Norrköping


# --- scalars ----------------------------------------------------------------------------------


@pytest.mark.parametrize("value", [3, 3.5, np.float32(3.5), np.int64(3), np.array(3.5), Fraction(7, 2), Decimal("3.5")])
def test_real_numbers_are_accepted(value):
    assert positive_scalar("r", value) == float(value)
    assert isinstance(finite_scalar("r", value), float)


@pytest.mark.parametrize(
    "value, shown",
    [
        (True, r"True \(bool\)"),
        (np.bool_(False), r"(np\.)?False_? \(bool_?\)"),
        ("120", r"'120' \(str\)"),
        (b"120", r"b'120' \(bytes\)"),
        (1 + 0j, r"\(1\+0j\) \(complex\)"),
        (np.complex128(2), r"np\.complex128\(2\+0j\) \(complex128\)"),
        (np.array([120.0]), r"array\(\[120\.\]\) \(ndarray\)"),
        (None, r"None \(NoneType\)"),
        ([120], r"\[120\] \(list\)"),
    ],
)
def test_other_types_are_refused_by_name(value, shown):
    for check in (finite_scalar, positive_scalar, nonnegative_scalar):
        with pytest.raises(ValueError, match=rf"^r must be a finite number, got {shown}$"):
            check("r", value)


def test_integers_beyond_the_float_range():
    with pytest.raises(ValueError, match=r"r must be a finite number, got an integer beyond the float range"):
        positive_scalar("r", 10**400)
    with pytest.raises(ValueError, match=r"beyond the float range .*<integer of \d+ bits>"):
        finite_scalar("r", 10**5000)  # too long even to print
    assert finite_scalar("r", 2**1000) == 2.0**1000


def test_values_keep_their_messages():
    with pytest.raises(ValueError, match=r"^r must be a finite number > 0 m, got 0$"):
        positive_scalar("r", 0, "m")
    with pytest.raises(ValueError, match=r"^r must be a finite number ≥ 0, got -1\.0$"):
        nonnegative_scalar("r", -1.0)
    with pytest.raises(ValueError, match=r"^r must be a finite number, got nan$"):
        finite_scalar("r", math.nan)


def test_integer_scalar():
    assert integer_scalar("max_labels", np.int32(10), 1) == 10 and integer_scalar("k", 0) == 0
    for value in ("10", 10.0, True, np.float64(3), None):
        with pytest.raises(ValueError, match=r"max_labels must be an integer ≥ 1, got"):
            integer_scalar("max_labels", value, 1)
    with pytest.raises(ValueError, match=r"max_labels must be an integer ≥ 1, got 0"):
        integer_scalar("max_labels", 0, 1)


def test_choice_refuses_non_strings():
    assert choice("weight", "buffer", ("buffer", "rectangle")) == "buffer"
    with pytest.raises(ValueError, match=r"weight must be one of 'buffer', 'rectangle'; got 'x'"):
        choice("weight", "x", ("buffer", "rectangle"))
    with pytest.raises(ValueError, match=r"got array\(\['buffer'\], dtype='<U6'\) \(ndarray\)"):
        choice("weight", np.array(["buffer"]), ("buffer", "rectangle"))


# --- arrays -----------------------------------------------------------------------------------


def test_real_array():
    np.testing.assert_array_equal(real_array("v", [[1, 2], [3, 4.5]]), [[1.0, 2.0], [3.0, 4.5]])
    assert real_array("v", np.arange(3, dtype=np.uint8)).dtype == np.float64
    assert real_array("v", np.array([1, 2.5], dtype=object)).tolist() == [1.0, 2.5]
    for values, what in [
        (np.ones(2, dtype=complex), "complex numbers"),
        (np.ones(2, dtype=bool), "booleans"),
        (np.array(["1", "2"]), "strings"),
        (np.array(["2020-01-01"], dtype="M8[D]"), "datetimes"),
    ]:
        with pytest.raises(ValueError, match=rf"v must be an array of real numbers, got an array of {what}"):
            real_array("v", values)
    with pytest.raises(ValueError, match=r"v must hold real numbers only; got None \(NoneType\) at index \(1,\)"):
        real_array("v", [1.0, None])
    with pytest.raises(ValueError, match=r"v holds an integer beyond the float range"):
        real_array("v", [1, 10**400])
    with pytest.raises(ValueError, match=r"rows of equal length"):
        real_array("v", [[1, 2], [3]])


def test_vertices_array_refuses_complex_and_strings():
    with pytest.raises(ValueError, match=r"path must be an array of real numbers, got an array of complex numbers"):
        vertices_array("path", np.array([[0, 0], [1, 1]], dtype=complex))
    with pytest.raises(ValueError, match=r"got an array of strings"):
        vertices_array("path", [["0", "0"], ["1", "1"]])
    assert vertices_array("path", [[0, 0], [1, 1]]).dtype == np.float64


def test_exposure_refuses_r_as_a_string():
    grid = PopulationGrid(np.ones((10, 10)), X0, Y0, 100.0, 3006)
    path = [[X0 + 150, Y0 - 500], [X0 + 850, Y0 - 500]]
    with pytest.raises(ValueError, match=r"r must be a finite number, got '120' \(str\)"):
        path_exposure(grid, path, "120")
    assert path_exposure(grid, path, 120).length_m == pytest.approx(700.0)


# --- grids ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"cell_size": True}, r"cell_size must be a finite number, got True \(bool\)"),
        ({"cell_size": "100"}, r"cell_size must be a finite number, got '100' \(str\)"),
        ({"x0": "565000"}, r"x0 must be a finite number, got '565000' \(str\)"),
        ({"people": np.ones((2, 2), dtype=complex)}, r"people must be an array of real numbers, got an array of complex"),
        ({"people": np.ones((2, 2), dtype=bool)}, r"people must be an array of real numbers, got an array of booleans"),
        ({"people": [["1", "2"]]}, r"people must be an array of real numbers, got an array of strings"),
        ({"crs": "3006"}, r"crs must be an integer EPSG code of a projected metric CRS, got '3006'"),
        ({"crs": 3006.0}, r"crs must be an integer EPSG code of a projected metric CRS, got 3006.0"),
        ({"crs": True}, r"crs must be an integer EPSG code of a projected metric CRS, got True"),
        ({"crs": [3006]}, r"crs must be an integer EPSG code of a projected metric CRS, got \[3006\]"),
        ({"crs": 99999}, r"got 99999 \(not in the EPSG database\)"),
    ],
)
def test_population_grid_types(kwargs, match):
    args = {"people": np.ones((2, 2)), "x0": X0, "y0": Y0, "cell_size": 100.0, "crs": 3006, **kwargs}
    with pytest.raises(ValueError, match=match):
        PopulationGrid(**args)


def test_grid_coordinates_refuse_complex():
    grid = PopulationGrid(np.ones((2, 2)), X0, Y0, 100.0, 3006)
    with pytest.raises(ValueError, match=r"x must be an array of real numbers"):
        grid.cell_of(np.array([X0 + 1j]), np.array([Y0]))
    with pytest.raises(ValueError, match=r"xmin must be a finite number, got True"):
        grid.crop(True, Y0 - 100, X0 + 100, Y0)


def test_web_mercator_is_refused_for_computation():
    for code in (3857, 3785):
        with pytest.raises(ValueError, match=rf"EPSG:{code} \(.*\) is Web Mercator, a map-display projection"):
            check_metric_crs(code)
    with pytest.raises(ValueError, match=r"is Web Mercator"):
        PopulationGrid(np.ones((2, 2)), 2.0e6, 8.24e6, 100.0, 3857)


def test_a_crs_off_scale_where_the_grid_lies_is_refused():
    # World Mercator at 59.4° N: one CRS metre is half a metre on the ground
    with pytest.raises(ValueError, match=r"EPSG:3395 \(WGS 84 / World Mercator\) is not true to scale where the grid "
                                         r"lies: its point scale .* is 1\.96.*; use the local UTM zone, EPSG:32633"):
        PopulationGrid(np.ones((2, 2)), 2.0e6, 8.24e6, 100.0, 3395)
    PopulationGrid(np.ones((2, 2)), 2.0e6, 100.0, 100.0, 3395)  # on the equator it is true to scale
    # ETRS89-LAEA far from its centre (52° N, 10° E)
    with pytest.raises(ValueError, match=r"EPSG:3035 .* is not true to scale"):
        PopulationGrid(np.ones((2, 2)), 0.0, 0.0, 100.0, 3035)
    # a grid beyond the domain of its CRS
    with pytest.raises(ValueError, match=r"the grid at .* lies outside the domain of EPSG:3006"):
        PopulationGrid(np.ones((2, 2)), 1e300, 0.0, 100.0, 3006)
    # UTM, national grids and LAEA in its area keep working
    for x0, y0, crs in [(X0, Y0, 3006), (385_000.0, 6_672_250.0, 3067), (4_560_050.0, 3_940_050.0, 3035),
                        (0.0, 0.0, 3006), (500_000.0, 0.0, 32633)]:
        assert PopulationGrid(np.ones((2, 2)), x0, y0, 100.0, crs).crs == crs


def test_check_crs_scale_names_the_crs_to_use():
    check_crs_scale(None, [1e300], [1e300])  # a local frame is not checked
    check_crs_scale(3006, [X0], [Y0])
    with pytest.raises(ValueError, match=r"where the plan lies: .* lat 82\.6248°\) is 0\.9739, .*; use the local UTM "
                                         r"zone, EPSG:32623"):
        check_crs_scale(3413, [0.0], [-800_000.0], "the plan")  # NSIDC's polar stereographic at 82.6° N
    with pytest.raises(ValueError, match=r"use WGS 84 / UPS North, EPSG:5041"):
        check_crs_scale(3413, [0.0], [-300_000.0], "the plan")  # 87.3° N: beyond UTM's latitudes
    assert MAX_SCALE_ERROR == 0.01
