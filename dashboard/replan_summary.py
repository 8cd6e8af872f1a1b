"""What a replanning found, in words a non-expert can act on.

:func:`replan_summary_text` is the one line of the panel's message; :func:`replan_summary_html`
the block beside the replan button (``.skyrisk-replan-summary``): whether every segment is now
under the threshold, the best plan found (the dotted green route on the map), which segments
stay over, what dominates their risk and why no replanning moves them, and the replanner's own
account (:attr:`skyrisk.assessment.replan_result.ReplanResult.reason`) folded under "details".
Plain data in, text out: this module imports no numerical library.
"""

from __future__ import annotations

import html

from . import _format as fmt

__all__ = [
    "OUTSIDE_OFFER",
    "RISK_PARTS",
    "is_outside_refusal",
    "over_segments",
    "replan_summary_html",
    "replan_summary_text",
]

RISK_PARTS = {
    "ground_people_per_fh": "people on the ground",
    "ground_vehicles_per_fh": "people in road vehicles",
    "air_aircraft_per_fh": "other aircraft near an airport",
    "air_tfr_per_fh": "a flight restriction (TFR)",
}
"""The risk table's components [expected fatalities per flight hour], named for a reader."""

OUTSIDE_OFFER = ("part of this route lies outside the population data, where nobody is counted, so the "
                 "replanning refused it; press “replan anyway” to count that part as unknown (nobody: the "
                 "risks are then lower bounds), or move the path inside the data")
"""What the panel says when the replanning refuses a route reaching beyond the data."""


def is_outside_refusal(text: str) -> bool:
    """Whether an error text is :func:`skyrisk.assessment.risk.assess` refusing a plan beyond its data."""
    return "outside the population data" in text and "allow_outside" in text


def over_segments(table) -> list[dict]:
    """The segments of ``table`` over the threshold: ``segment``, ``total_per_fh`` and ``part``
    (the :data:`RISK_PARTS` name of the largest component), in segment order."""
    out = []
    if table is None or not len(table):
        return out
    over = table[table["over_threshold"].to_numpy(dtype=bool)]
    for _, row in over.iterrows():
        part = max(RISK_PARTS, key=lambda c: float(row[c]) if c in row else 0.0)
        out.append({"segment": int(row["segment"]), "total_per_fh": float(row["total_per_fh"]),
                    "part": RISK_PARTS[part]})
    return out


def _why(segment: int, n: int) -> str:
    if n == 1:
        return "it joins the take-off to the landing, which no replanning moves"
    if segment == 0:
        return "it starts at the take-off, which no replanning moves"
    if segment == n - 1:
        return "it ends at the landing, which no replanning moves"
    return "no detour around it stays under the threshold"


def replan_summary_text(result, source: str = "path", seconds: float | None = None) -> str:
    """One line: converged or not, in plain words, with the best plan's length and what stays over.

    It starts "replanned the path (pareto) in 1.2 s: " (``source``, the method, ``seconds`` if given).
    """
    t = result.totals
    n_over, n = int(t["segments_over_threshold"]), int(t["n_segments"])
    threshold = float(result.details.get("threshold_per_fh", float("nan")))
    length = fmt.length(float(t["length_m"]))
    took = "" if seconds is None else f" in {seconds:.1f} s"
    head = f"replanned the {source} ({result.method}){took}: "
    if result.converged:
        return (f"{head}every segment is now under the threshold ({threshold:.3g} expected fatalities per "
                f"flight hour); the new route (dotted green on the map) is {length} long")
    return (f"{head}no route keeps every segment under the threshold ({threshold:.3g} per flight hour); the "
            f"best plan found is on the map (dotted green), {length} long, with {n_over} of {fmt.count(n, 'segment')} "
            "still over: the list under the replan button says which and why; try a higher threshold or other "
            "ends of the path")


def replan_summary_html(result) -> str:
    """The block beside the replan button (``div.skyrisk-replan-summary``)."""
    if result is None:
        return ""
    t = result.totals
    n = int(t["n_segments"])
    over = over_segments(result.table)
    head = ('<b>Every segment is under the threshold.</b>' if result.converged else
            '<b>The threshold cannot be met everywhere.</b> The best plan found is shown (dotted green on the map).')
    items = "".join(
        f'<li data-segment="{o["segment"]}">segment {o["segment"]}: {o["total_per_fh"]:.3g} per flight hour, '
        f"mostly {html.escape(o['part'])}; {html.escape(_why(o['segment'], n))}</li>" for o in over[:12])
    more = f"<li>… and {len(over) - 12} more (the table lists them)</li>" if len(over) > 12 else ""
    stays = (f'<div>Still over the threshold:</div><ul class="skyrisk-replan-over">{items}{more}</ul>'
             if over else "")
    return (f'<div class="skyrisk-replan-summary-text" style="font-size:13px;max-width:48em">{head} '
            f"{fmt.length(float(t['length_m']))}, {fmt.count(n, 'segment')}.{stays}"
            f'<details><summary>details</summary><small>{html.escape(result.reason)}</small></details></div>')
