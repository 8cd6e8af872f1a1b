"""Colours of segment risk, shared by the map layer and the risk view's legend.

A sequential colour map (``viridis``) on log10 of ``total_per_fh`` [expected fatalities per
flight hour] over a fixed span around the threshold, ``[T / 10³, T · 10²]``, so a colour means the
same risk whatever the route; values outside are clipped, zero risk takes the lowest colour.
"""

from __future__ import annotations

import math

import numpy as np

from ._colormaps import COLORMAPS

__all__ = ["RISK_CMAP", "OVER_COLOUR", "REPLANNED_COLOUR", "GEOZONE_COLOURS", "geozone_colour", "risk_span",
           "risk_colours", "risk_legend_html", "geozone_legend_html"]

RISK_CMAP = "viridis"
OVER_COLOUR = "#d62728"
"""Outline of segments over the threshold."""
REPLANNED_COLOUR = "#ff7f0e"
"""The replanned route."""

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


def _hex(rgba) -> str:
    r, g, b = (int(round(255 * c)) for c in rgba[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def risk_colours(values, threshold: float) -> list[str]:
    """Hex colour of each risk value [expected fatalities per flight hour]."""
    lo, hi = risk_span(threshold)
    v = np.asarray(values, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        logs = np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), lo)
    frac = np.clip((np.nan_to_num(logs, nan=lo) - lo) / (hi - lo), 0.0, 1.0)
    cmap = COLORMAPS[RISK_CMAP]
    return [_hex(c) for c in cmap(frac)]


def risk_legend_html(threshold: float) -> str:
    """An HTML colour bar of segment risk with decade ticks and the threshold marked.

    Every row stays on one line (``white-space: nowrap``; the box is as wide as its widest row,
    at least 230 px): an absolutely placed tick at the bar's right end has no room of its own and
    would otherwise break after the hyphen of ``1e-5``. The side padding holds half of the end
    ticks, which are centred on the bar's ends.
    """
    lo, hi = risk_span(threshold)
    cmap = COLORMAPS[RISK_CMAP]
    stops = ", ".join(f"{_hex(c)} {100 * k / 15:.1f}%" for k, c in enumerate(cmap(np.linspace(0.0, 1.0, 16))))
    ticks = []
    for e in range(math.ceil(lo - 1e-9), math.floor(hi + 1e-9) + 1):
        left = 100 * (e - lo) / (hi - lo)
        ticks.append(f'<span style="position:absolute;left:{left:.1f}%;transform:translateX(-50%);'
                     f'white-space:nowrap">1e{e}</span>')
    mark = 100 * (math.log10(threshold) - lo) / (hi - lo)
    return (
        '<div class="skyrisk-risk-legend" style="background:rgba(255,255,255,0.85);padding:4px 18px 2px;'
        'border-radius:4px;font-size:11px;width:max-content;min-width:230px;white-space:nowrap;line-height:1.2">'
        '<div style="text-align:center">segment risk, fatalities per flight hour</div>'
        f'<div style="position:relative;height:10px;background:linear-gradient(to right, {stops});border:1px solid #999">'
        f'<div style="position:absolute;left:{mark:.1f}%;top:-3px;bottom:-3px;width:2px;background:{OVER_COLOUR}"></div>'
        '</div>'
        f'<div style="position:relative;height:14px">{"".join(ticks)}</div>'
        f'<div><span style="color:{OVER_COLOUR};font-weight:600">▬</span> over the threshold '
        f'{threshold:.3g} &nbsp; <span style="color:{REPLANNED_COLOUR};font-weight:600">┅</span> replanned</div>'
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
