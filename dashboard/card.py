"""The summary card's words: the assessed risk in plain language, and how a route compares.

Functions of the state's values only (no widget), shared by the card
(:class:`skyrisk.dashboard.summary.SummaryView`) and the report (:mod:`skyrisk.dashboard.report`),
so that the report says what the card says. The risk number is the comprehensive model's
expected fatalities per flight hour (:func:`skyrisk.assessment.risk.assess`, as ``skyrisk assess``).
"""

from __future__ import annotations

import html
import math
import re

from . import _format as fmt

__all__ = ["RISK_MEANING", "comparison_text", "one_in", "path_html", "replanned_html", "restricted_text",
           "risk_number", "route_html", "threshold_html"]

RISK_MEANING = ("the deaths this flight is expected to cause, on the ground and in the air, per hour flown "
                "(the comprehensive model, as skyrisk assess)")
"""What "expected fatalities per flight hour" means, in one line."""


def risk_number(value) -> str:
    """A risk in two significant digits, ``4.8e-8`` (``0`` for none, ``–`` for unknown)."""
    if value is None or not math.isfinite(value):
        return "–"
    if value == 0:
        return "0"
    return re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{value:.1e}").replace("e+", "e")


def one_in(value) -> str:
    """``value`` [fatalities per flight hour] in words: "about one fatality in 2 million flight
    hours"; from one per 10 hours up, the rate itself ("about 0.5 fatalities per flight hour")."""
    if value is None or not math.isfinite(value) or value <= 0:
        return "no fatality expected"
    hours = float(f"{1.0 / value:.2g}")  # rounded first, so that 999.6 million reads "1 billion"
    if hours < 10:
        return f"about {value:.2g} fatalities per flight hour"
    for size, word in ((1e12, "trillion"), (1e9, "billion"), (1e6, "million")):
        if hours >= size:
            return f"about one fatality in {hours / size:.2g} {word} flight hours"
    return f"about one fatality in {hours:,.0f} flight hours"


def restricted_text(restricted) -> str:
    """The restricted airspace a plan's impact strip (the path and its impact width on each side)
    reaches into, in words: "reaches into no restricted airspace" for none."""
    if not restricted:
        return "reaches into no restricted airspace"
    items = list(restricted)
    listed = items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]
    return f"reaches into {listed}"


def _change(new: float, old: float, more: str, less: str) -> str:
    """"7 % longer", "about the same", or "" when ``old`` is not a positive finite number."""
    if not (math.isfinite(new) and math.isfinite(old)) or old <= 0:
        return ""
    change = 100.0 * (new / old - 1.0)
    if abs(change) < 0.5:
        return "about the same"
    return f"{abs(change):.0f} % {more if change > 0 else less}"


def _people_text(route: float, path: float) -> str:
    """How the people under the route compare with those under the path, as words after "passes over"."""
    if route <= 0:
        return "nobody" if path <= 0 else "nobody, where the drawn path passes over some"
    if path <= 0:
        return f"{route:,.0f} people, where the drawn path passes over nobody"
    change = _change(route, path, "more", "fewer")
    return "about as many people" if change in ("", "about the same") else f"{change} people"


def comparison_text(k: int, path_exposure: dict, route_exposure: dict, path_risk: dict | None,
                    route_risk: dict | None) -> str:
    """The sentence comparing route ``k`` with the drawn path.

    Lengths [m] and people under the buffer (``people_union``) from the exposures, risks
    [expected fatalities per flight hour] from the :func:`skyrisk.dashboard.route_risk.risk_summary`
    dicts (None: still assessing).
    """
    length = _change(route_exposure["length_m"], path_exposure["length_m"], "longer", "shorter")
    people = _people_text(float(route_exposure["people_union"]), float(path_exposure["people_union"]))
    parts = [f"Route {k} is {length if length not in ('', 'about the same') else 'about as long'}"
             f" and passes over {people}"]
    if path_risk is not None and route_risk is not None:
        parts.append(f"expected fatalities per flight hour {risk_number(path_risk['total_per_fh'])} → "
                     f"{risk_number(route_risk['total_per_fh'])}")
    else:
        parts.append("expected fatalities per flight hour being assessed")
    if route_risk is not None:
        parts.append(f"it {restricted_text(route_risk['restricted'])}")
    return "; ".join(parts) + "."


def path_html(state, route_risk) -> str:
    """The card's paragraph on the drawn path: its expected fatalities per flight hour and per flight."""
    s, risk = state, route_risk.path
    if s.exposure is None:
        return "<p>Draw a path on the map (click to add points) to see its risk.</p>"
    if risk is None:
        waiting = s.risk_busy or route_risk.busy or not s.risk_note
        why = "assessing…" if waiting else f"not assessed: {s.risk_note}"
        return ('<p>Expected fatalities per flight hour of the drawn path: '
                f'<b class="skyrisk-summary-path-risk">{html.escape(why)}</b></p>')
    minutes = 60.0 * risk["flight_hours"]
    outside = (f"<br><small>{fmt.percent(risk['outside_fraction'])} of the ground under it lies outside the "
               "population data and counts nobody: a lower bound</small>" if risk["outside_fraction"] > 0 else "")
    return (
        '<p><span title="' + html.escape(RISK_MEANING, quote=True) + '">Expected fatalities per flight hour</span> '
        'of the drawn path: <b class="skyrisk-summary-path-risk">'
        f'{risk_number(risk["total_per_fh"])}</b> per flight hour<br>'
        f'<small>{one_in(risk["total_per_fh"])}; per flight of {minutes:.0f} min '
        f'<span class="skyrisk-summary-path-flight">{risk_number(risk["total_per_flight"])}</span>; '
        f'it {restricted_text(risk["restricted"])}</small>{outside}</p>')


def route_html(state, route_risk) -> str:
    """The card's paragraph on the selected route: how it compares with the drawn path (or how to get one)."""
    s = state
    k, e = s.selected_route, s.selected_exposure
    if s.frontier is None:
        return ('<p><small>Press <b>compute frontier</b> to find routes from the first point to the last that '
                'pass over fewer people.</small></p>')
    if k is None or e is None or s.exposure is None:
        return "<p><small>Click a point of the plot to compare that route with the drawn path.</small></p>"
    risk = route_risk.of(f"route {k}")
    text = comparison_text(k, s.exposure, e, route_risk.path, risk)
    number = "" if risk is None else (
        f'<br><small>route {k}: <b class="skyrisk-summary-route-risk">{risk_number(risk["total_per_fh"])}'
        f'</b> per flight hour, {one_in(risk["total_per_fh"])}; per flight of '
        f'{60 * risk["flight_hours"]:.0f} min <span class="skyrisk-summary-route-flight">'
        f'{risk_number(risk["total_per_flight"])}</span>; it <span class="skyrisk-summary-restricted">'
        f'{html.escape(restricted_text(risk["restricted"]))}</span></small>')
    return f'<p class="skyrisk-summary-comparison">{html.escape(text)}{number}</p>'


def threshold_html(state) -> str:
    """The card's line on the acceptable risk: how many segments of what is assessed are over it."""
    s = state
    t = s.risk_totals
    if t is None or not s.risk_source:
        return ""
    n, over = int(t["n_segments"]), int(t["segments_over_threshold"])
    what = "the path" if s.risk_source == "path" else s.risk_source
    verdict = (f"every segment of {what} stays under" if over == 0 else
               f"{over} of {fmt.count(n, 'segment')} of {what} {'is' if over == 1 else 'are'} over")
    return (f'<p class="skyrisk-summary-threshold"><small>{verdict} the acceptable risk of '
            f'<span title="the threshold: expected fatalities per flight hour of one segment">'
            f'{risk_number(s.threshold)} per flight hour</span> (warm colours on the map)</small></p>')


def replanned_html(state) -> str:
    """The card's line on the replanned route, or '' before a replanning."""
    s = state
    result = s.replan_result
    if result is None:
        return ""
    t = result.totals
    over = int(t.get("segments_over_threshold", 0))
    base = s.risk_totals["total_per_fh"] if s.risk_totals is not None else None
    return (f'<p class="skyrisk-summary-replanned"><small>Replanned route (dotted green): expected fatalities '
            f'per flight hour {risk_number(base)} → {risk_number(t["total_per_fh"])}; '
            + ("every segment under the acceptable risk" if over == 0 else
               f"{fmt.count(over, 'segment')} still over the acceptable risk")
            + "</small></p>")
