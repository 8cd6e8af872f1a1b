"""Issue 24's report: "download report" writes one self-contained HTML page with the map, the
Pareto plot, the assessed plan's totals and per-segment table, the assumptions and the data
sources; its numbers are those :func:`skyrisk.assessment.assess` gives for the same plan."""

from __future__ import annotations

import base64
import datetime as dt
import html
import io
import re
from html.parser import HTMLParser

import numpy as np
import pytest
from PIL import Image

from skyrisk.assessment import Layers, RiskModel, assess, assessment_totals
from skyrisk.dashboard.app import Dashboard
from skyrisk.dashboard.card import risk_number
from skyrisk.dashboard.palette import PATH_COLOUR, SELECTED_COLOUR, hex_rgb
from skyrisk.dashboard.report import SEGMENT_COLUMNS, report_filename, report_html, sources
from skyrisk.datasets import DATASETS
from skyrisk.flightplan import FlightPlan
from skyrisk.scenarios import Scenario

TIMEOUT = 120


class _Page(HTMLParser):
    """Every start tag with its attributes, the text of each table cell, the images' sources."""

    def __init__(self):
        super().__init__()
        self.tags, self.cells, self.rows, self._row, self._cell = [], [], [], None, None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag == "tr":
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None


def _parse(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    return page


def _table_rows(text: str, cls: str) -> list[list[str]]:
    part = re.search(rf'<table class="{cls}">.*?</table>', text, re.S)
    assert part, cls
    return _parse(part.group(0)).rows


def _images(page: _Page) -> list[Image.Image]:
    out = []
    for tag, attrs in page.tags:
        if tag == "img":
            assert attrs["src"].startswith("data:image/png;base64,")
            out.append(Image.open(io.BytesIO(base64.b64decode(attrs["src"].split(",", 1)[1]))).convert("RGB"))
            assert attrs.get("alt"), "every image has words for a screen reader"
    return out


def _share_of(image: Image.Image, colour: str, tol: int = 12) -> float:
    """Fraction of the image's pixels within ``tol`` per channel of ``colour``."""
    px = np.asarray(image, dtype=int)
    return float(np.all(np.abs(px - (255 * hex_rgb(colour)).round().astype(int)) <= tol, axis=-1).mean())


def _direct_table(state, vertices):
    """skyrisk.assessment.assess called here on ``vertices`` [m], as skyrisk assess does."""
    s, sc = state, state.scenario
    plan = FlightPlan.from_vertices(np.asarray(vertices, dtype=float), s.grid.crs, s.altitude, s.cruise_speed(),
                                    vehicle=s.vehicle)
    layers = {k: getattr(sc, k, None) for k in ("roads", "airports", "tfrs")}
    zones = sc.zones_for(s.zones_preset) if getattr(sc, "zones", None) is not None else None
    return assess(plan, s.vehicle, Layers(s.grid, zones=zones, **layers),
                  model=RiskModel(zones_preset=s.zones_preset, critical_area_model=s.critical_area_model),
                  wind_speed=s.wind_speed, wind_from=s.wind_from, threshold=s.threshold, allow_outside=True)


@pytest.fixture(scope="module")
def demo_with_route() -> Dashboard:
    d = Dashboard.demo(offline=True, mode="presenter")
    s = d.state
    assert s.wait_risk(TIMEOUT)
    s.compute_frontier().join(TIMEOUT)
    assert s.frontier is not None and len(s.frontier.routes) > 3, s.message
    s.selected_route = 2
    assert s.wait_risk(TIMEOUT) and d.summary_view.route_risk.wait(TIMEOUT)
    return d


def test_the_report_is_one_page_that_needs_nothing_else(demo_with_route):
    d = demo_with_route
    text = report_html(d.state, d.summary_view.route_risk)
    page = _parse(text)
    tags = {tag for tag, _ in page.tags}
    assert text.startswith("<!doctype html>") and ("html", {"lang": "en"}) in page.tags
    assert not tags & {"script", "iframe", "link", "object", "embed"}, tags
    for tag, attrs in page.tags:
        for key in ("src", "href"):
            assert key not in attrs or attrs[key].startswith("data:"), (tag, attrs)
    assert "Traceback" not in text
    assert len(_images(page)) == 2  # the map and the Pareto plot


def test_the_report_s_numbers_are_what_assess_gives_for_the_selected_route(demo_with_route):
    d = demo_with_route
    s = d.state
    text = report_html(s, d.summary_view.route_risk)
    direct = _direct_table(s, s.frontier.routes[2].vertices)
    totals = assessment_totals(direct)
    rows = _table_rows(text, "skyrisk-report-totals")
    assert rows[0] == ["expected fatalities", "per flight hour", "per flight"]
    assert rows[-1] == ["total", risk_number(totals["total_per_fh"]), risk_number(totals["total_per_flight"])]
    by_name = {r[0]: r[1:] for r in rows[1:]}
    assert by_name["people on the ground"] == [risk_number(totals["ground_people_per_fh"]),
                                                risk_number(totals["ground_people_per_flight"])]
    assert by_name["aircraft near airports"] == [risk_number(totals["air_aircraft_per_fh"]),
                                                  risk_number(totals["air_aircraft_per_flight"])]
    segments = _table_rows(text, "skyrisk-report-segments")
    assert segments[0] == [title for _, title, _ in SEGMENT_COLUMNS]
    assert len(segments) - 1 == len(direct) == len(s.risk_table)
    col = {name: k for k, (name, _, _) in enumerate(SEGMENT_COLUMNS)}
    for row, (_, seg) in zip(segments[1:], direct.iterrows()):
        assert row[col["segment"]] == str(int(seg["segment"]))
        assert row[col["total_per_fh"]] == risk_number(seg["total_per_fh"])
        assert row[col["ground_vehicles_per_fh"]] == risk_number(seg["ground_vehicles_per_fh"])
        assert float(row[col["length_m"]].replace(",", "")) == pytest.approx(seg["length_m"], abs=0.5)
        assert row[col["over_threshold"]] == ("yes" if seg["over_threshold"] else "no")
    # Over-threshold rows are shaded, the others not.
    over = re.findall(r'<tr( class="over")?><td class="num">(\d+)</td>', text.split("skyrisk-report-segments")[1])
    assert [bool(shade) for shade, _ in over] == [bool(v) for v in direct["over_threshold"]]


def test_the_report_says_what_the_card_says(demo_with_route):
    d = demo_with_route
    text = report_html(d.state, d.summary_view.route_risk)
    card = d.summary_view.html.value
    for cls in ("skyrisk-summary-path-risk", "skyrisk-summary-route-risk", "skyrisk-summary-comparison",
                "skyrisk-summary-threshold"):
        found = re.search(rf'<(\w+) class="{cls}">(.*?)</\1>', card, re.S)
        assert found, cls
        assert found.group(0) in text, cls


def test_the_map_shows_the_path_the_route_and_the_segments_over_the_threshold(demo_with_route):
    d = demo_with_route
    s = d.state
    assert s.risk_totals["segments_over_threshold"] > 0  # the demo's route 2 has some over
    maps = _images(_parse(report_html(s, d.summary_view.route_risk)))[0]
    assert _share_of(maps, PATH_COLOUR) > 1e-4
    assert _share_of(maps, SELECTED_COLOUR, tol=30) > 1e-4
    # Under the threshold everywhere: no warm colour left on the map's risk areas.
    s.threshold = 1.0
    calm = _images(_parse(report_html(s, d.summary_view.route_risk)))[0]
    s.threshold = 1e-7
    hot = _images(_parse(report_html(s, d.summary_view.route_risk)))[0]
    warm = "#D55E00"  # the scale's colour at ten times the threshold, drawn at alpha 0.55
    assert _share_of(hot, warm, tol=60) > _share_of(calm, warm, tol=60) + 1e-4


def test_assumptions_and_sources(demo_with_route):
    d = demo_with_route
    s = d.state
    text = html.unescape(report_html(s, d.summary_view.route_risk))
    from skyrisk.models.vehicles import get_vehicle

    v = get_vehicle(s.vehicle)
    assert f"{v.mass:g} kg" in text and f"cruise {v.cruise_speed:g} m/s" in text
    assert f"{s.altitude:g} m above ground" in text
    assert f"preset {s.zones_preset}" in text and s.critical_area_model in text
    assert f"r = {s.r:g} m" in text and "buffer bound" in text
    assert s.scenario.description in text
    assert "The grid is built by skyrisk's code" in text


def test_a_registry_grid_is_named_with_its_url_and_licence(small_city):
    name = "norrkoping_scb_100m.geojson"
    sc = small_city
    scenario = Scenario(sc.name, sc.description, sc.grid, sc.start, sc.goal, sc.r, sc.sigma,
                        source=f"/somewhere/{name}")

    class _State:
        pass

    state = _State()
    state.scenario = scenario
    text = "\n".join(sources(state))
    assert DATASETS[name].url in text and DATASETS[name].licence in text


def test_before_any_route_and_the_file_name(small_city):
    d = Dashboard(small_city, offline=True)
    s = d.state
    assert s.wait_risk(TIMEOUT)
    text = report_html(s, d.summary_view.route_risk)
    assert "No routes computed" in text and len(_images(_parse(text))) == 1
    assert "Per segment of the drawn path" in text
    when = dt.datetime(2026, 12, 22, 9, 5, tzinfo=dt.timezone.utc)
    assert report_filename(s, when) == "skyrisk-report-small-city-20261222-0905.html"


def test_the_button_saves_the_report_and_offers_a_link(small_city, monkeypatch):
    d = Dashboard(small_city, offline=True)
    v = d.summary_view
    assert d.state.wait_risk(TIMEOUT)
    v.report_button.click()
    assert v.download.nonce == 1 and re.fullmatch(r"skyrisk-report-small-city-\d{8}-\d{4}\.html", v.download.filename)
    saved = base64.b64decode(v.download.payload).decode("utf-8")
    assert saved.startswith("<!doctype html>") and "Flight risk report: small-city" in saved
    assert v.download.mime == "text/html"
    link = re.search(r'<a class="skyrisk-report-link" download="([^"]+)" href="data:text/html;base64,([^"]+)"',
                     v.report_status.value)
    assert link and link.group(1) == v.download.filename
    assert base64.b64decode(link.group(2)).decode("utf-8") == saved
    # A failure is a message, not a traceback, and the status does not claim a saved file.
    import skyrisk.dashboard.report as report

    def broken(*args, **kwargs):
        raise ValueError("the map could not be drawn")

    monkeypatch.setattr(report, "report_html", broken)
    v.report_button.click()
    assert d.state.message_level == "error" and "the map could not be drawn" in d.state.message
    assert v.download.nonce == 1 and "saved" not in v.report_status.value
