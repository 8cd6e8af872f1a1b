"""The panel's colours: one meaning each, told apart with protanopia and deuteranopia.

The simulation is Machado, Oliveira and Fernandes (IEEE TVCG 15(6), 2009), severity 1.0
(:data:`skyrisk.dashboard.palette.MACHADO_2009`); the distance CIEDE2000, checked here against
Sharma, Wu and Dalal (Color Res. Appl. 30(1), 2005), Table 1. Every pair of categorical
colours that the panel shows side by side must stay at least :data:`MIN_DELTA_E` apart under
normal vision and both deficiencies: the Okabe–Ito palette's closest pairs are about 11.6 apart
under deuteranopia (orange / yellow); the palette the panel had before (matplotlib's tab10 for
route families, crimson path, red outline, orange replanned route) had pairs 0–5 apart.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from skyrisk.dashboard import palette
from skyrisk.dashboard._risk_style import GEOZONE_COLOURS, OVER_STOPS, UNDER_STOPS, risk_colours
from skyrisk.dashboard.palette import (
    MACHADO_2009,
    ciede2000,
    delta_e,
    hex_rgb,
    simulate_cvd,
    srgb_to_lab,
)

MIN_DELTA_E = 10.0
"""Least CIEDE2000 distance between two categories (1 is just noticeable)."""

VISIONS = ("normal", "protanopia", "deuteranopia")

# Sharma, Wu and Dalal (2005), Table 1: pairs 1, 2, 3, 7, 17, 25 and 34 (L*, a*, b*; ΔE00).
SHARMA_2005 = [
    ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
    ((50.0, 3.1571, -77.2803), (50.0, 0.0, -82.7485), 2.8615),
    ((50.0, 2.8361, -74.0200), (50.0, 0.0, -82.7485), 3.4412),
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ((2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082),
]


@pytest.mark.parametrize("lab1, lab2, want", SHARMA_2005)
def test_ciede2000_matches_sharma_s_table(lab1, lab2, want):
    assert ciede2000(lab1, lab2) == pytest.approx(want, abs=5e-5)
    assert ciede2000(lab2, lab1) == pytest.approx(want, abs=5e-5)


def test_srgb_to_lab_matches_published_values():
    # sRGB red and white in CIELAB (D65), as IEC 61966-2-1 and CIE 15 give them.
    assert srgb_to_lab(hex_rgb("#FF0000")) == pytest.approx([53.2408, 80.0925, 67.2032], abs=2e-3)
    assert srgb_to_lab(hex_rgb("#FFFFFF")) == pytest.approx([100.0, 0.0, 0.0], abs=1e-6)
    assert srgb_to_lab(hex_rgb("#000000")) == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


def _slow_simulation(colour: str, matrix) -> list[float]:
    """The CVD simulation written out channel by channel: decode, mix, clip, encode."""
    text = colour.lstrip("#")
    encoded = [int(text[k:k + 2], 16) / 255 for k in (0, 2, 4)]
    linear = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in encoded]
    out = []
    for row in matrix:
        v = min(1.0, max(0.0, sum(m * c for m, c in zip(row, linear))))
        out.append(12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055)
    return out


@pytest.mark.parametrize("deficiency", sorted(MACHADO_2009))
def test_cvd_simulation(deficiency):
    matrix = MACHADO_2009[deficiency]
    assert matrix.sum(axis=1) == pytest.approx(np.ones(3), abs=1e-5)  # greys stay grey
    assert simulate_cvd("#808080", deficiency) == pytest.approx(hex_rgb("#808080"), abs=1e-5)
    rng = np.random.default_rng(7)
    for _ in range(50):
        colour = "#" + "".join(f"{v:02x}" for v in rng.integers(0, 256, 3))
        assert simulate_cvd(colour, deficiency) == pytest.approx(_slow_simulation(colour, matrix), abs=1e-12)
    # What the deficiency is about: an orange and a green, far apart to normal vision, come close.
    assert delta_e("#FF7F0E", "#2CA02C") > 50 > 3 * delta_e("#FF7F0E", "#2CA02C", deficiency)
    with pytest.raises(ValueError, match="deficiency must be"):
        simulate_cvd("#000000", "tritanopia")


def _closest(colours: dict):
    return min((delta_e(a, b, vision), ka, kb, vision) for (ka, a), (kb, b) in itertools.combinations(colours.items(), 2)
               for vision in VISIONS)


CATEGORIES = {
    "route families (Pareto plot)": dict(enumerate(palette.FAMILY_COLOURS)),
    "functional zones": palette.ZONE_COLOURS,
    "geozone restrictions": GEOZONE_COLOURS,
    "map lines": {"drawn path": palette.PATH_COLOUR, "selected route": palette.SELECTED_COLOUR,
                  "replanned route": palette.REPLANNED_COLOUR, "airport zones": palette.AIRPORT_COLOUR,
                  "TFRs": palette.TFR_COLOUR, "roads": palette.ROAD_COLOUR, "over the threshold": palette.OVER_COLOUR},
    "path and selected route over the risk bands": {
        "drawn path": palette.PATH_COLOUR, "selected route": palette.SELECTED_COLOUR,
        **{f"under {k}": c for k, c in enumerate(UNDER_STOPS)}, **{f"over {k}": c for k, c in enumerate(OVER_STOPS)}},
    "Pareto plot marks": {"drawn path's cross": palette.PATH_COLOUR, "selected ring": palette.SELECTED_COLOUR,
                          **{f"family {k}": c for k, c in enumerate(palette.FAMILY_COLOURS)}},
}


@pytest.mark.parametrize("name", sorted(CATEGORIES))
def test_categories_stay_apart_with_colour_blindness(name):
    distance, a, b, vision = _closest(CATEGORIES[name])
    assert distance >= MIN_DELTA_E, f"{name}: {a} and {b} are {distance:.1f} apart with {vision} vision"


def test_the_old_palette_fails_the_same_check():
    """The check tells: the colours the panel had before issue 24 fail it."""
    old = {"path": "#e8175d", "over outline": "#d62728", "replanned": "#ff7f0e", "family 1": "#1f77b4",
           "family 2": "#ff7f0e", "family 3": "#2ca02c"}
    assert _closest(old)[0] < MIN_DELTA_E
    assert _closest({"family 2": "#ff7f0e", "family 3": "#2ca02c"})[0] < 2  # orange / green with protanopia


def test_categorical_colours_are_okabe_ito():
    okabe = {c.upper() for c in palette.OKABE_ITO.values()}
    for colour in (*palette.FAMILY_COLOURS, palette.PATH_COLOUR, palette.SELECTED_COLOUR, palette.REPLANNED_COLOUR,
                   palette.OVER_COLOUR, palette.AIRPORT_COLOUR, palette.TFR_COLOUR, *GEOZONE_COLOURS.values()):
        assert colour.upper() in okabe, colour
    assert sum(c.upper() in okabe for c in palette.ZONE_COLOURS.values()) == len(palette.ZONE_COLOURS) - 1  # + a grey


@pytest.mark.parametrize("threshold", [1e-7, 5e-8, 3e-6])
def test_risk_scale_is_grey_under_the_threshold_and_warm_over_it(threshold):
    under, over = risk_colours([threshold * 0.98, threshold * 1.02], threshold)
    assert under.upper() == UNDER_STOPS[-1].upper() or delta_e(under, UNDER_STOPS[-1]) < 1
    assert delta_e(over, OVER_STOPS[0]) < 1
    for vision in VISIONS:
        assert delta_e(under, over, vision) >= 3 * MIN_DELTA_E  # the step at the threshold
    assert risk_colours([threshold], threshold) == [risk_colours([threshold * (1 - 1e-9)], threshold)[0]]  # T is not over
    # Greys have no hue; warm colours have a* > 0 and b* > 0 (red-yellow quadrant).
    values = threshold * np.logspace(-3, 2, 41)
    colours = risk_colours(values, threshold)
    labs = [srgb_to_lab(hex_rgb(c)) for c in colours]
    for v, lab in zip(values, labs):
        if v <= threshold:
            assert abs(lab[1]) < 1 and abs(lab[2]) < 1
        else:
            assert lab[1] > 10 and lab[2] > 10
    # Darker with more risk in each part, with every kind of vision.
    for vision in VISIONS:
        light = [srgb_to_lab(simulate_cvd(c, vision))[0] for c in colours]
        under_l = [l for v, l in zip(values, light) if v <= threshold]
        over_l = [l for v, l in zip(values, light) if v > threshold]
        assert np.all(np.diff(under_l) <= 1e-9) and np.all(np.diff(over_l) <= 1e-9), vision
