"""The comprehensive risk panel: threshold, per-segment table, plan totals, replanning.

:attr:`AppState.risk_table` (:func:`skyrisk.assessment.risk.assess` of the selected route, else the drawn
path) as an HTML table, one row per segment: length, ground risk to people and to road vehicles'
occupants, air risk near airports and in TFRs, the total [expected fatalities per flight hour]
and whether it is over the threshold. The plan's totals stand beside those of the replanned
route (:attr:`AppState.replan_result`) once "replan" has run. The map layer lives in
:class:`skyrisk.dashboard.map_view.MapView` (views do not talk to each other).

CSS classes for browser tests: the view ``skyrisk-risk-view``; inputs ``skyrisk-threshold``
(a text input: ``1e-7`` is accepted), ``skyrisk-replan-method``; buttons ``skyrisk-replan``,
``skyrisk-adopt-replanned``, ``skyrisk-replan-allow-outside`` ("replan anyway", shown after the
replanning refused a route reaching beyond the population data); the status ``skyrisk-replan-status``;
what the replanning found ``skyrisk-replan-summary`` (over segments ``li[data-segment]``); the totals
``skyrisk-risk-totals`` (a ``<table>`` with columns ``skyrisk-totals-original`` and
``skyrisk-totals-replanned``, rows ``tr[data-total=KEY]``, KEY e.g. ``segments_over_threshold``);
the segment table ``table.skyrisk-risk-table`` (rows ``tr.skyrisk-risk-row``, those over the
threshold also ``skyrisk-risk-over``; cells ``td[data-col=COLUMN]``, COLUMN a
:data:`skyrisk.dashboard.state.RISK_TABLE_COLUMNS` name such as ``total_per_fh``, and ``geozones`` when
geozones are loaded: the zones the segment crosses, each a ``span.skyrisk-segment-geozone`` with
``data-identifier`` and ``data-restriction``); the note
``skyrisk-risk-note`` (why there is no table).
"""

from __future__ import annotations

import html
import math

import ipywidgets as widgets

from . import _format as fmt
from ._guard import Syncing, guarded
from ._risk_style import OVER_COLOUR, geozone_colour, risk_colours
from .replan_summary import replan_summary_html

__all__ = ["RiskView", "MAX_TABLE_ROWS", "REPLAN_METHOD_TOOLTIPS", "risk_table_html", "totals_html"]

REPLAN_METHOD_TOOLTIPS = {
    "pareto": "the shortest route of the Pareto hull whose every segment stays under the threshold (replan_pareto)",
    "obstacles": "circles around the risky runs, then the shortest detour around them (replan_obstacles)",
}
"""What each replanning method does, as its button's tooltip."""

MAX_TABLE_ROWS = 300
"""Most segment rows shown (the CSV download has them all)."""


def _sci(value) -> str:
    if value is None:
        return "–"
    value = float(value)
    if not math.isfinite(value):
        return "–"
    return "0" if value == 0 else f"{value:.3g}"


def _geozones_cell(zones) -> str:
    """The zones a segment crosses: each "identifier (restriction)" in its restriction's colour, or –."""
    if not zones:
        return "–"
    return ", ".join(
        f'<span class="skyrisk-segment-geozone" data-identifier="{html.escape(str(z["identifier"]), quote=True)}" '
        f'data-restriction="{html.escape(str(z["restriction"]))}" title="{html.escape(str(z.get("name") or ""))}">'
        f'<span style="color:{geozone_colour(str(z["restriction"]))};font-weight:600">■</span> '
        f'{html.escape(str(z["identifier"]))} ({html.escape(str(z["restriction"]).replace("_", " ").lower())})</span>'
        for z in zones)


def risk_table_html(table, threshold: float, max_rows: int = MAX_TABLE_ROWS, geozones=None) -> str:
    """The segment table as HTML (``table.skyrisk-risk-table``).

    ``geozones``: per segment, the zones it crosses (``AppState.risk_geozones``); None (no zones
    loaded) leaves the column out.
    """
    if geozones is not None and len(geozones) != len(table):
        geozones = None  # not this table's (cannot happen: published together)
    head = ("<tr><th>segment</th><th>length</th><th>ground people</th><th>ground vehicles</th>"
            "<th>air</th><th>TFR</th><th>total</th><th>over</th>"
            + ("<th>geozones</th>" if geozones is not None else "") + "</tr>")
    rows = []
    n = len(table)
    sub = table.iloc[:max_rows]
    colours = risk_colours(sub["total_per_fh"].to_numpy(dtype=float), threshold)
    for k, ((_, row), colour) in enumerate(zip(sub.iterrows(), colours)):
        over = bool(row["over_threshold"])
        cls = "skyrisk-risk-row" + (" skyrisk-risk-over" if over else "")
        flag = f'<b style="color:{OVER_COLOUR}">yes</b>' if over else "no"
        rows.append(
            f'<tr class="{cls}" data-segment="{int(row["segment"])}">'
            f'<td data-col="segment">{int(row["segment"])}</td>'
            f'<td data-col="length_m">{fmt.length(float(row["length_m"]))}</td>'
            f'<td data-col="ground_people_per_fh">{_sci(row["ground_people_per_fh"])}</td>'
            f'<td data-col="ground_vehicles_per_fh">{_sci(row["ground_vehicles_per_fh"])}</td>'
            f'<td data-col="air_aircraft_per_fh">{_sci(row["air_aircraft_per_fh"])}</td>'
            f'<td data-col="air_tfr_per_fh">{_sci(row["air_tfr_per_fh"])}</td>'
            f'<td data-col="total_per_fh"><span style="display:inline-block;width:0.8em;height:0.8em;'
            f'background:{colour};margin-right:0.3em"></span>{_sci(row["total_per_fh"])}</td>'
            f'<td data-col="over_threshold">{flag}</td>'
            + (f'<td data-col="geozones" style="text-align:left">{_geozones_cell(geozones[k])}</td>'
               if geozones is not None else "") + "</tr>")
    more = (f'<div class="skyrisk-risk-more"><small>first {max_rows:,} of {fmt.count(n, "segment")} shown; '
            "the CSV download has all</small></div>" if n > max_rows else "")
    # A scrolling region the keyboard can reach (tabindex) and a screen reader can name (role, label).
    return ('<div tabindex="0" role="region" aria-label="segment risk table" '
            'style="max-height:320px;max-width:100%;overflow:auto"><table class="skyrisk-risk-table" '
            'style="border-collapse:collapse;font-size:12px;text-align:right">'
            f'<caption style="text-align:left"><small>expected fatalities per flight hour of each segment; '
            f"threshold {threshold:.3g}</small></caption>"
            f"<thead>{head}</thead><tbody>{''.join(rows)}</tbody></table></div>{more}")


_TOTAL_ROWS = (  # (data-total key, label, cell text)
    ("length_m", "length", lambda t: fmt.length(t["length_m"])),
    ("n_segments", "segments", lambda t: f"{t['n_segments']:,}"),
    ("segments_over_threshold", "segments over threshold", lambda t: f"{t['segments_over_threshold']:,}"),
    ("total_per_flight", "total per flight", lambda t: _sci(t["total_per_flight"])),
    ("total_per_fh", "total per flight hour", lambda t: _sci(t["total_per_fh"])),
    ("max_segment_per_fh", "largest segment per flight hour", lambda t: _sci(t.get("max_segment_per_fh"))),
    ("ground_people_per_fh", "ground people per flight hour", lambda t: _sci(t["ground_people_per_fh"])),
    ("ground_vehicles_per_fh", "ground vehicles per flight hour", lambda t: _sci(t["ground_vehicles_per_fh"])),
    ("air_aircraft_per_fh", "air per flight hour", lambda t: _sci(t["air_aircraft_per_fh"])),
    ("air_tfr_per_fh", "TFR per flight hour", lambda t: _sci(t["air_tfr_per_fh"])),
)


def totals_html(original: dict | None, replanned: dict | None, source: str = "path",
                replan_note: str = "") -> str:
    """The plan's totals, and the replanned route's beside them (``table`` in ``skyrisk-risk-totals``)."""
    if original is None:
        return ""
    cols = [("skyrisk-totals-original", f"{source}", original)]
    if replanned is not None:
        cols.append(("skyrisk-totals-replanned", "replanned", replanned))
    head = "<tr><th></th>" + "".join(f'<th class="{c}">{html.escape(name)}</th>' for c, name, _ in cols) + "</tr>"
    body = []
    for key, label, get in _TOTAL_ROWS:
        body.append(f"<tr data-total='{key}'><th style='text-align:left;font-weight:normal'>{label}</th>"
                    + "".join(f'<td class="{c}">{get(t)}</td>' for c, _, t in cols) + "</tr>")
    note = f"<div><small>{html.escape(replan_note)}</small></div>" if replan_note else ""
    return ('<table style="border-collapse:collapse;font-size:12px;text-align:right">'
            f"<thead>{head}</thead><tbody>{''.join(body)}</tbody></table>{note}")


class RiskView:
    """Threshold, replanning and the comprehensive risk of the assessed route.

    Attributes
    ----------
    widget : ipywidgets.VBox
    threshold : ipywidgets.Text
    method : ipywidgets.ToggleButtons
    replan_button, adopt_button : ipywidgets.Button
    status, totals, table, note : ipywidgets.HTML
    """

    def __init__(self, state):
        self.state = state
        self._sync = Syncing()
        self.threshold = widgets.Text(description="threshold [/h]", continuous_update=False,
                                      tooltip="acceptable risk of a segment, expected fatalities per flight hour",
                                      style={"description_width": "8em"}, layout=widgets.Layout(width="16em"))
        self.threshold.add_class("skyrisk-threshold")
        options = [("Pareto", "pareto"), ("obstacles", "obstacles")]
        self.method = widgets.ToggleButtons(options=options, tooltips=[REPLAN_METHOD_TOOLTIPS[v] for _, v in options],
                                            description="replan by", style={"button_width": "6.5em"})
        self.method.add_class("skyrisk-replan-method")
        self.replan_button = widgets.Button(description="replan", icon="random", button_style="primary",
                                            tooltip="replan the segments over the threshold (background)")
        self.replan_button.add_class("skyrisk-replan")
        self.adopt_button = widgets.Button(description="use replanned", icon="check",
                                           tooltip="make the replanned route the drawn path")
        self.adopt_button.add_class("skyrisk-adopt-replanned")
        self.status = widgets.HTML()
        self.status.add_class("skyrisk-replan-status")
        self.outside_button = widgets.Button(description="replan anyway", icon="question-circle",
                                             tooltip="replan counting the part outside the population data as "
                                                     "unknown: nobody is counted there, so its risks are lower bounds",
                                             layout=widgets.Layout(display="none"))
        self.outside_button.add_class("skyrisk-replan-allow-outside")
        self.summary = widgets.HTML()
        self.summary.add_class("skyrisk-replan-summary")
        self.note = widgets.HTML()
        self.note.add_class("skyrisk-risk-note")
        self.totals = widgets.HTML()
        self.totals.add_class("skyrisk-risk-totals")
        self.table = widgets.HTML(layout=widgets.Layout(max_width="100%"))
        self.table.add_class("skyrisk-risk-table-view")
        title = widgets.HTML('<div style="font-weight:600;border-bottom:1px solid #ccc">comprehensive risk '
                             "(ground people, road vehicles, air, TFR)</div>")
        bar = widgets.HBox([self.threshold, self.method, self.replan_button, self.outside_button, self.adopt_button,
                            self.status],
                           layout=widgets.Layout(flex_flow="row wrap", align_items="center", grid_gap="8px"))
        body = widgets.HBox([self.totals, self.table],  # the table scrolls itself: the box does not
                            layout=widgets.Layout(flex_flow="row wrap", align_items="flex-start", grid_gap="16px",
                                                  overflow="visible", max_width="100%"))
        self.widget = widgets.VBox([title, bar, self.summary, self.note, body], layout=widgets.Layout(width="100%"))
        self.widget.add_class("skyrisk-risk-view")

        self.threshold.observe(guarded(state, self._write_threshold, on_error=self._refresh_inputs), "value")
        self.method.observe(guarded(state, self._write_method, on_error=self._refresh_inputs), "value")
        self.replan_button.on_click(guarded(state, lambda _: state.replan()))
        self.adopt_button.on_click(guarded(state, lambda _: state.adopt_replanned()))
        self.outside_button.on_click(guarded(state, lambda _: state.replan(allow_outside=True)))
        state.observe(guarded(state, self._refresh_inputs), ["threshold", "replan_method"])
        state.observe(guarded(state, self._on_risk),
                      ["risk_table", "risk_totals", "risk_note", "risk_busy", "replan_result", "risk_source",
                       "risk_geozones"])
        state.observe(guarded(state, self._on_busy), ["replan_busy", "replan_message", "risk_table", "replan_result",
                                                      "replan_outside_offer"])
        self._refresh_inputs()
        self._on_risk()
        self._on_busy()

    # --- widget → state ------------------------------------------------------------------
    def _write_threshold(self, change):
        if self._sync.active:
            return
        text = str(change["new"]).strip()
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"threshold must be a number of expected fatalities per flight hour, "
                             f"e.g. 1e-7; got {text!r}") from None
        self.state.threshold = value

    def _write_method(self, change):
        if not self._sync.active:
            self.state.replan_method = change["new"]

    # --- state → widgets -----------------------------------------------------------------
    def _refresh_inputs(self, change=None):
        with self._sync.hold():
            self.threshold.value = f"{self.state.threshold:.6g}"
            self.method.value = self.state.replan_method

    def _on_risk(self, change=None):
        s = self.state
        table, totals = s.risk_table, s.risk_totals
        note = s.risk_note or ("assessing…" if s.risk_busy else "")
        self.note.value = f"<small>{html.escape(note)}</small>" if note else ""
        if table is None or totals is None:
            self.totals.value = ""
            self.table.value = ""
            return
        result = s.replan_result
        replanned = None
        note = ""
        if result is not None:
            replanned = dict(result.totals)
            note = f"replanned ({result.method}): {result.reason}"
        self.totals.value = totals_html(totals, replanned, s.risk_source, note)
        self.table.value = risk_table_html(table, s.threshold,
                                           geozones=s.risk_geozones if s.geozones is not None else None)

    def _on_busy(self, change=None):
        s = self.state
        nothing = s.risk_table is None
        self.replan_button.disabled = s.replan_busy or nothing
        self.method.disabled = s.replan_busy
        self.adopt_button.disabled = s.replan_busy or s.replan_result is None
        self.outside_button.layout.display = "" if s.replan_outside_offer and not s.replan_busy else "none"
        self.summary.value = "" if s.replan_busy else replan_summary_html(s.replan_result)
        if s.replan_busy:
            self.status.value = f"<small>⏳ {html.escape(s.replan_message or 'replanning…')}</small>"
        else:
            self.status.value = ""
