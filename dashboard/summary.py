"""The summary card: the assessed risk in plain words, and how the selected route compares.

One number a person can read: the comprehensive model's expected fatalities per flight hour
(and per flight) of the drawn path, the same number ``skyrisk assess`` prints
(:func:`skyrisk.assessment.risk.assess`: people on the ground, road vehicles' occupants,
aircraft near airports and in TFRs), with its unit and what it means ("about one fatality in
2.0 million hours of such flights"). With a route selected, one sentence compares it with the
path: "Route 3 is 7 % longer and passes over 60 % fewer people; expected fatalities per flight
hour 1.2e-7 → 4.8e-8; it reaches into no restricted airspace." The paper's EFR (Sedov et al., Eq. 1–2)
is not here: it is an order-of-magnitude bound, shown in the expert view only.

CSS classes for browser tests: the card ``skyrisk-summary``; the path's number
``skyrisk-summary-path-risk`` (and ``-path-flight``: per flight), the comparison
``skyrisk-summary-comparison``, the selected route's number ``skyrisk-summary-route-risk``, the
restricted airspace ``skyrisk-summary-restricted``, the threshold line ``skyrisk-summary-threshold``,
the replanned line ``skyrisk-summary-replanned``; the route's per-flight number
``skyrisk-summary-route-flight``; the button ``skyrisk-presenter-replan`` and its status
``skyrisk-presenter-replan-status``; "download report" ``skyrisk-report``, its status
``skyrisk-report-status`` and the link in it ``skyrisk-report-link`` (the report:
:mod:`skyrisk.dashboard.report`, saved at once by :class:`skyrisk.dashboard.download.FileDownload`).
"""

from __future__ import annotations

import html

import ipywidgets as widgets

from ._guard import guarded
from .card import path_html, replanned_html, route_html, threshold_html
from .download import FileDownload
from .exports import data_url
from .route_risk import RouteRisk

__all__ = ["SummaryView"]


class SummaryView:
    """A card with the path's risk in plain words, the selected route against it, "replan" and
    "download report".

    Parameters
    ----------
    state : skyrisk.dashboard.state.AppState
    route_risk : skyrisk.dashboard.route_risk.RouteRisk, optional
        Made for ``state`` when not given.

    Attributes
    ----------
    widget : ipywidgets.VBox
    html : ipywidgets.HTML
        The card's text.
    replan_button : ipywidgets.Button
    replan_status : ipywidgets.HTML
    report_button : ipywidgets.Button
        "download report": :meth:`report` saved by ``download``.
    report_status : ipywidgets.HTML
    download : skyrisk.dashboard.download.FileDownload
    route_risk : RouteRisk
    """

    def __init__(self, state, route_risk: RouteRisk | None = None):
        self.state = state
        self.route_risk = RouteRisk(state) if route_risk is None else route_risk
        self.html = widgets.HTML()
        self.html.add_class("skyrisk-summary-text")
        self.replan_button = widgets.Button(description="replan", icon="random", button_style="primary",
                                            tooltip="find a route whose every segment stays under the acceptable "
                                                    "risk (runs in the background)")
        self.replan_button.add_class("skyrisk-presenter-replan")
        self.replan_status = widgets.HTML()
        self.replan_status.add_class("skyrisk-presenter-replan-status")
        self.replan_button.on_click(guarded(state, lambda _: state.replan()))
        bar = widgets.HBox([self.replan_button, self.replan_status],
                           layout=widgets.Layout(flex_flow="row wrap", align_items="center", grid_gap="8px"))
        bar.add_class("skyrisk-presenter-only")
        self.report_button = widgets.Button(description="download report", icon="download",
                                            tooltip="save one HTML page with the map, the routes, the numbers, the "
                                                    "assumptions and the data sources, to keep or send")
        self.report_button.add_class("skyrisk-report")
        self.report_status = widgets.HTML()
        self.report_status.add_class("skyrisk-report-status")
        self.download = FileDownload()
        self.report_button.on_click(guarded(state, self._on_report))
        report_bar = widgets.HBox([self.report_button, self.report_status, self.download],
                                  layout=widgets.Layout(flex_flow="row wrap", align_items="center", grid_gap="8px"))
        self.widget = widgets.VBox([self.html, bar, report_bar])
        self.widget.add_class("skyrisk-summary")
        state.observe(guarded(state, self._refresh),
                      ["exposure", "selected_route", "selected_exposure", "risk_totals", "risk_busy", "risk_note",
                       "threshold", "replan_result", "frontier"])
        state.observe(guarded(state, self._on_busy), ["replan_busy", "replan_message", "risk_table"])
        self.route_risk.observe(guarded(state, self._refresh), ["path", "routes", "note", "busy"])
        self._refresh()
        self._on_busy()

    def _refresh(self, change=None):
        note = self.route_risk.note
        s, risk = self.state, self.route_risk
        self.html.value = (path_html(s, risk) + route_html(s, risk) + threshold_html(s) + replanned_html(s)
                           + (f"<p><small>{html.escape(note)}</small></p>" if note else ""))

    def report(self) -> tuple[str, str]:
        """(file name, HTML) of the report of what the panel shows now
        (:func:`skyrisk.dashboard.report.report_html`), once a running assessment is done."""
        import datetime as dt

        from .report import report_filename, report_html

        self.state.wait_risk(60.0)
        self.route_risk.wait(60.0)
        when = dt.datetime.now(dt.timezone.utc)
        return report_filename(self.state, when), report_html(self.state, self.route_risk, when=when)

    def _on_report(self, _=None):
        from .report import REPORT_MIME

        self.report_status.value = "<small>⏳ making the report…</small>"
        try:
            name, text = self.report()
        except BaseException:
            self.report_status.value = ""
            raise
        self.download.save(name, text, REPORT_MIME)
        size = len(text.encode("utf-8")) / 1024
        self.report_status.value = (
            f'<small>saved {html.escape(name)} ({size:,.0f} kB) · <a class="skyrisk-report-link" '
            f'download="{html.escape(name, quote=True)}" href="{data_url(text, REPORT_MIME)}">save it again</a>'
            "</small>")

    def _on_busy(self, change=None):
        s = self.state
        self.replan_button.disabled = s.replan_busy or s.risk_table is None
        self.replan_status.value = (f"<small>⏳ {html.escape(s.replan_message or 'replanning…')}</small>"
                                    if s.replan_busy else "")
