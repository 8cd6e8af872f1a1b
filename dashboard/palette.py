"""The panel's categorical colours (Okabe–Ito) and how they look with colour-vision deficiency.

Every categorical colour of the panel (route families, functional zones, geozones, the drawn
path, the selected and the replanned route, the map's outlines) comes from the Okabe–Ito palette
(Okabe and Ito, *Color Universal Design*, 2002/2008; Wong, "Points of view: Color blindness",
Nature Methods 8, 441, 2011), chosen so that its colours stay apart for people with protanopia
and deuteranopia. :func:`simulate_cvd` shows a colour as they see it, after Machado, Oliveira
and Fernandes, "A physiologically-based model for simulation of color vision deficiency", IEEE
TVCG 15(6), 1291–1298 (2009), severity 1.0 matrices (their Table 1, applied to linear RGB), and
:func:`delta_e` measures the distance of two colours, CIEDE2000 in CIELAB (D65 white).
``tests/test_dashboard_colours.py`` checks every pair of colours the panel needs told apart
under both deficiencies.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OKABE_ITO", "MACHADO_2009", "simulate_cvd", "srgb_to_lab", "ciede2000", "delta_e", "hex_rgb", "PATH_COLOUR",
           "SELECTED_COLOUR", "REPLANNED_COLOUR", "OVER_COLOUR", "AIRPORT_COLOUR", "TFR_COLOUR", "ROAD_COLOUR",
           "FAMILY_COLOURS", "ZONE_COLOURS", "ZONE_OTHER_COLOUR"]

OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky_blue": "#56B4E9",
    "bluish_green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish_purple": "#CC79A7",
}
"""The eight colours of Okabe and Ito (sRGB hex, as Wong 2011 lists them)."""

MACHADO_2009 = {
    "protanopia": np.array([[0.152286, 1.052583, -0.204868],
                            [0.114503, 0.786281, 0.099216],
                            [-0.003882, -0.048116, 1.051998]]),
    "deuteranopia": np.array([[0.367322, 0.860646, -0.227968],
                              [0.280085, 0.672501, 0.047413],
                              [-0.011820, 0.042940, 0.968881]]),
}
"""Machado et al. (2009), Table 1 at severity 1.0: linear RGB → linear RGB as seen with the
deficiency (each row sums to 1, so greys stay grey)."""

_XYZ_D65 = np.array([[0.4124564, 0.3575761, 0.1804375],
                     [0.2126729, 0.7151522, 0.0721750],
                     [0.0193339, 0.1191920, 0.9503041]])
"""Linear sRGB → CIE XYZ (IEC 61966-2-1, D65)."""
_WHITE_D65 = _XYZ_D65.sum(axis=1)


def hex_rgb(colour: str) -> np.ndarray:
    """``"#RRGGBB"`` → sRGB in [0, 1], shape (3,)."""
    text = colour.strip().lstrip("#")
    if len(text) != 6:
        raise ValueError(f"colour must be '#RRGGBB'; got {colour!r}")
    return np.array([int(text[k:k + 2], 16) for k in (0, 2, 4)], dtype=float) / 255.0


def _linear(srgb: np.ndarray) -> np.ndarray:
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def _encoded(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def simulate_cvd(colour: str, deficiency: str) -> np.ndarray:
    """sRGB in [0, 1] of ``colour`` as seen with ``deficiency`` ("protanopia", "deuteranopia"),
    or as it is with ``"normal"``."""
    rgb = hex_rgb(colour)
    if deficiency == "normal":
        return rgb
    if deficiency not in MACHADO_2009:
        raise ValueError(f"deficiency must be 'normal' or one of {', '.join(map(repr, MACHADO_2009))}; "
                         f"got {deficiency!r}")
    return _encoded(MACHADO_2009[deficiency] @ _linear(rgb))


def srgb_to_lab(srgb) -> np.ndarray:
    """sRGB in [0, 1] → CIELAB (L* in 0…100), D65 white."""
    xyz = _XYZ_D65 @ _linear(np.asarray(srgb, dtype=float)) / _WHITE_D65
    eps, kappa = 216 / 24389, 24389 / 27
    f = np.where(xyz > eps, np.cbrt(xyz), (kappa * xyz + 16) / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def ciede2000(lab1, lab2) -> float:
    """CIEDE2000 colour difference ΔE00 of two CIELAB colours (k_L = k_C = k_H = 1).

    Sharma, Wu and Dalal, "The CIEDE2000 color-difference formula: implementation notes,
    supplementary test data, and mathematical observations", Color Res. Appl. 30(1), 21–30
    (2005), Eqs. (1)–(22); their Table 1 checks it in the tests.
    """
    L1, a1, b1 = (float(v) for v in lab1)
    L2, a2, b2 = (float(v) for v in lab2)
    c_mean = (np.hypot(a1, b1) + np.hypot(a2, b2)) / 2
    g = 0.5 * (1 - np.sqrt(c_mean ** 7 / (c_mean ** 7 + 25.0 ** 7)))
    a1p, a2p = (1 + g) * a1, (1 + g) * a2
    c1p, c2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.degrees(np.arctan2(b1, a1p)) % 360 if c1p else 0.0
    h2p = np.degrees(np.arctan2(b2, a2p)) % 360 if c2p else 0.0
    dLp, dCp = L2 - L1, c2p - c1p
    if c1p * c2p == 0:
        dhp = 0.0
    else:
        dhp = h2p - h1p
        dhp = dhp - 360 if dhp > 180 else dhp + 360 if dhp < -180 else dhp
    dHp = 2 * np.sqrt(c1p * c2p) * np.sin(np.radians(dhp / 2))
    Lp, Cp = (L1 + L2) / 2, (c1p + c2p) / 2
    if c1p * c2p == 0:
        hp = h1p + h2p
    elif abs(h1p - h2p) <= 180:
        hp = (h1p + h2p) / 2
    else:
        hp = (h1p + h2p + 360) / 2 if h1p + h2p < 360 else (h1p + h2p - 360) / 2
    t = (1 - 0.17 * np.cos(np.radians(hp - 30)) + 0.24 * np.cos(np.radians(2 * hp))
         + 0.32 * np.cos(np.radians(3 * hp + 6)) - 0.20 * np.cos(np.radians(4 * hp - 63)))
    d_theta = 30 * np.exp(-(((hp - 275) / 25) ** 2))
    rc = 2 * np.sqrt(Cp ** 7 / (Cp ** 7 + 25.0 ** 7))
    sl = 1 + 0.015 * (Lp - 50) ** 2 / np.sqrt(20 + (Lp - 50) ** 2)
    sc, sh = 1 + 0.045 * Cp, 1 + 0.015 * Cp * t
    rt = -np.sin(np.radians(2 * d_theta)) * rc
    return float(np.sqrt((dLp / sl) ** 2 + (dCp / sc) ** 2 + (dHp / sh) ** 2 + rt * (dCp / sc) * (dHp / sh)))


def delta_e(a: str, b: str, deficiency: str = "normal") -> float:
    """CIEDE2000 ΔE00 (:func:`ciede2000`) between colours ``a`` and ``b`` (hex) as seen with ``deficiency``.

    About 1 is a just noticeable difference; categories on a map want ten or more.
    """
    return ciede2000(srgb_to_lab(simulate_cvd(a, deficiency)), srgb_to_lab(simulate_cvd(b, deficiency)))


# --- what each colour means on the panel -----------------------------------------------------

PATH_COLOUR = OKABE_ITO["blue"]
"""The drawn path (map line, its vertices' rims, the Pareto plot's cross), in every state."""

SELECTED_COLOUR = OKABE_ITO["black"]
"""The selected frontier route (dashed on the map, the ring of its point in the Pareto plot)."""

REPLANNED_COLOUR = OKABE_ITO["bluish_green"]
"""The replanned route (dotted on the map)."""

OVER_COLOUR = OKABE_ITO["vermillion"]
"""Over the threshold: the halo of a segment over it, its "yes" in the table, the legend's mark."""

AIRPORT_COLOUR = OKABE_ITO["sky_blue"]
"""Outline of airport zones (dashed)."""

TFR_COLOUR = OKABE_ITO["reddish_purple"]
"""Outline of temporary flight restrictions."""

ROAD_COLOUR = "#555555"
"""Roads: a neutral dark grey, so that no hue is spent on them."""

FAMILY_COLOURS = tuple(OKABE_ITO[k] for k in ("orange", "sky_blue", "bluish_green", "reddish_purple", "vermillion",
                                             "yellow"))
"""Route families in the Pareto plot, in the order of their shortest routes (the path's blue and
the selection's black are kept out; a seventh family takes the first colour again)."""

ZONE_COLOURS = {
    "residential": OKABE_ITO["yellow"], "commercial": OKABE_ITO["reddish_purple"], "industrial": OKABE_ITO["black"],
    "education": OKABE_ITO["sky_blue"], "medical": OKABE_ITO["orange"], "green": OKABE_ITO["bluish_green"],
    "water": OKABE_ITO["blue"], "transport": "#555555",
}
"""Fill of each functional-zone class (skyrisk's classes, as the map draws them); the warm
vermillion is kept for risk, orange for the rare medical class only."""

ZONE_OTHER_COLOUR = "#BBBBBB"
"""Fill of a zone of another class."""
