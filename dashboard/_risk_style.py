"""Colours of segment risk, shared by the map layer and the risk view's legend.

A two-part scale on log10 of ``total_per_fh`` [expected fatalities per flight hour] over a fixed
span around the threshold T, ``[T / 10³, T · 10²]``, so a colour means the same risk whatever
the route: greys from light to dark up to T (acceptable), then warm colours from orange through
vermillion to a dark red-brown above it (over the threshold: the only warm colours of a risk).
Lightness falls with risk in each part, so the order reads with any colour vision; the hue
changes at T. Values outside are clipped, zero risk takes the lowest colour. Categorical colours
(path, routes, zones) are :mod:`skyrisk.dashboard.palette`'s Okabe–Ito colours.
"""

from __future__ import annotations

import math

import numpy as np

from .palette import OVER_COLOUR, REPLANNED_COLOUR, hex_rgb

__all__ = ["RISK_CMAP", "OVER_COLOUR", "REPLANNED_COLOUR", "GEOZONE_COLOURS", "geozone_colour", "risk_span",
           "risk_colours", "risk_legend_html", "geozone_legend_html", "UNDER_STOPS", "OVER_STOPS"]

RISK_CMAP = "greys-then-warm"
"""The name of the segment-risk scale (greys up to the threshold, warm colours above it)."""

UNDER_STOPS = ("#DDDDDD", "#6E6E6E")
"""Colours at T / 10³ and at T (linear in log10 risk between them)."""

OVER_STOPS = ("#E69F00", "#D55E00", "#6B1A00")
"""Colours just over T, at 10 T and at 100 T (Okabe–Ito orange and vermillion, then darker)."""

GEOZONE_COLOURS = {
    "PROHIBITED": "#D55E00",         # vermillion
    "REQ_AUTHORISATION": "#E69F00",  # orange
    "CONDITIONAL": "#56B4E9",        # sky blue
    "NO_RESTRICTION": "#009E73",     # bluish green
    "USPACE": "#CC79A7",             # reddish purple
}
"""Colour of each geozone restriction (:data:`skyrisk.models.airspace.geozones.RESTRICTIONS`): the
Okabe–Ito palette, told apart with each kind of colour blindness."""

_GEOZONE_OTHER = "#999999"

_BELOW, _ABOVE = 3.0, 2.0  # decades shown below and above the threshold


def risk_span(threshold: float) -> tuple[float, float]:
    """(lo, hi) of log10 risk covered by the colour map."""
    t = math.log10(threshold)
    return t - _BELOW, t + _ABOVE


def _hex(rgb) -> str:
    r, g, b = (int(round(255 * c)) for c in rgb[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def _ramp(stops, t: np.ndarray) -> np.ndarray:
    """sRGB of ``t`` in [0, 1] along evenly spaced ``stops`` (hex), linear between them."""
    rgb = np.array([hex_rgb(c) for c in stops])
    x = np.linspace(0.0, 1.0, len(stops))
    return np.column_stack([np.interp(t, x, rgb[:, k]) for k in range(3)])


def risk_colours(values, threshold: float) -> list[str]:
    """Hex colour of each risk value [expected fatalities per flight hour]: grey up to
    ``threshold`` (inclusive, as ``over_threshold`` is ``risk > threshold``), warm above it."""
    lo, hi = risk_span(threshold)
    t = math.log10(threshold)
    v = np.asarray(values, dtype=float).ravel()
    with np.errstate(divide="ignore", invalid="ignore"):
        logs = np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), lo)
    logs = np.nan_to_num(logs, nan=lo)
    over = v > threshold
    under_rgb = _ramp(UNDER_STOPS, np.clip((logs - lo) / (t - lo), 0.0, 1.0))
    over_rgb = _ramp(OVER_STOPS, np.clip((logs - t) / (hi - t), 0.0, 1.0))
    rgb = np.where(over[:, None], over_rgb, under_rgb)
    return [_hex(c) for c in rgb]


def _gradient(threshold: float) -> str:
    """The scale as CSS gradient stops, with a hard step at the threshold."""
    lo, hi = risk_span(threshold)
    at = 100 * (math.log10(threshold) - lo) / (hi - lo)
    parts = [f"{UNDER_STOPS[0]} 0%", f"{UNDER_STOPS[-1]} {at:.1f}%", f"{OVER_STOPS[0]} {at:.1f}%"]
    parts += [f"{c} {at + (100 - at) * k / (len(OVER_STOPS) - 1):.1f}%" for k, c in enumerate(OVER_STOPS) if k]
    return ", ".join(parts)


def risk_legend_html(threshold: float) -> str:
    """An HTML colour bar of segment risk with decade ticks and the threshold marked.

    Every row stays on one line (``white-space: nowrap``; the box is as wide as its widest row,
    at least 230 px): an absolutely placed tick at the bar's right end has no room of its own and
    would otherwise break after the hyphen of ``1e-5``. The side padding holds half of the end
    ticks, which are centred on the bar's ends.
    """
    lo, hi = risk_span(threshold)
    ticks = []
    for e in range(math.ceil(lo - 1e-9), math.floor(hi + 1e-9) + 1):
        left = 100 * (e - lo) / (hi - lo)
        ticks.append(f'<span style="position:absolute;left:{left:.1f}%;transform:translateX(-50%);'
                     f'white-space:nowrap">1e{e}</span>')
    mark = 100 * (math.log10(threshold) - lo) / (hi - lo)
    return (
        '<div class="skyrisk-risk-legend" style="background:rgba(255,255,255,0.85);padding:4px 18px 2px;'
        'border-radius:4px;font-size:12px;width:max-content;min-width:230px;white-space:nowrap;line-height:1.25">'
        '<div style="text-align:center">risk of each segment, expected fatalities per flight hour</div>'
        f'<div style="position:relative;height:10px;background:linear-gradient(to right, {_gradient(threshold)});'
        'border:1px solid #999">'
        f'<div style="position:absolute;left:{mark:.1f}%;top:-3px;bottom:-3px;width:2px;background:#000"></div>'
        '</div>'
        f'<div style="position:relative;height:15px">{"".join(ticks)}</div>'
        f'<div>grey: under the threshold {threshold:.3g} · warm with a '
        f'<span style="color:{OVER_COLOUR};font-weight:600">halo</span>: over it &nbsp; '
        f'<span style="color:{REPLANNED_COLOUR};font-weight:600">┅</span> replanned</div>'
        '</div>'
    )


def geozone_colour(restriction: str) -> str:
    """Colour of a geozone restriction (:data:`GEOZONE_COLOURS`; grey for another)."""
    return GEOZONE_COLOURS.get(restriction, _GEOZONE_OTHER)


def geozone_legend_html(counts: dict, drawn: int | None = None, total: int | None = None) -> str:
    """A legend of the geozones on the map: one swatch per restriction present, with its count.

    ``counts`` maps restrictions to numbers of zone volumes drawn; ``drawn`` of ``total`` says when
    only part of the file is drawn (the zones over the map). Empty without zones.
    """
    if not counts:
        return ""
    import html

    rows = "".join(
        f'<span class="skyrisk-geozone-key" data-restriction="{html.escape(r)}" style="margin-right:0.8em">'
        f'<span style="display:inline-block;width:0.9em;height:0.9em;background:{geozone_colour(r)};opacity:0.8;'
        f'border:1px solid {geozone_colour(r)};vertical-align:middle;margin-right:0.3em"></span>'
        f"{html.escape(r.replace('_', ' ').lower())} {n:,}</span>" for r, n in counts.items())
    more = (f"<div><small>{drawn:,} of {total:,} zone volumes drawn: those over the map</small></div>"
            if drawn is not None and total is not None and drawn < total else "")
    return ('<div class="skyrisk-geozone-legend" style="background:rgba(255,255,255,0.85);padding:4px 8px;'
            'border-radius:4px;font-size:11px;width:max-content;white-space:nowrap;line-height:1.4">'
            '<div style="text-align:center">U-space geozones (routes avoid the prohibited ones)</div>'
            f"<div>{rows}</div>{more}</div>")
