"""End to end, issue 24: the presenter's view a city official opens (the default), in Chromium.

At 1440×900 and 1024×700 the map and the Pareto plot stand side by side; at 390×844 the map
comes first. The summary card states the comprehensive model's expected fatalities of the path
and, once a route is selected, how it compares; the legend names every layer; hovering a
segment shows its risk row; "replan" in the card replans; the expert switch shows every control.
Screenshots of each size are kept in pytest-playwright's output folder.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from skyrisk.dashboard.launch import copy_app_notebook

from .browser_support import KernelTracebacks, VoilaServer, require_chromium

TIMEOUT = 120_000  # ms

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("presenter_server")]

SIZES = ((1440, 900), (1024, 700), (390, 844))

PANE_OF = """(selector) => { let e = document.querySelector(selector);
  while (e && !(e.classList.contains('leaflet-pane') && !e.classList.contains('leaflet-map-pane'))) e = e.parentElement;
  return e ? e.className : null; }"""
"""The Leaflet pane (its class) of the first element matching a selector."""


@pytest.fixture(scope="module")
def presenter_url(tmp_path_factory):
    require_chromium()
    server = VoilaServer(copy_app_notebook(tmp_path_factory.mktemp("app")),
                         tmp_path_factory.mktemp("voila") / "voila.log", env={"SKYRISK_OFFLINE": "1", "SKYRISK_VIEW": ""})
    try:
        server.wait_ready()
        yield server.url
    finally:
        server.stop()


@pytest.fixture
def shot(request, pytestconfig):
    folder = Path(pytestconfig.getoption("--output")) / re.sub(r"[^\w.-]+", "-", request.node.name)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _box(page, selector: str) -> dict:
    box = page.locator(selector).first.bounding_box()
    assert box is not None, f"{selector} is not shown"
    return box


def _risk(page, selector: str) -> float:
    return float(page.locator(selector).first.inner_text().strip())


def test_presenter_walk_through_at_three_sizes(page, presenter_url, shot):
    tracebacks = KernelTracebacks(page)
    page.set_viewport_size({"width": 1440, "height": 900})
    page.goto(presenter_url, timeout=TIMEOUT)
    page.locator(".skyrisk-map .leaflet-container").wait_for(timeout=TIMEOUT)
    expect(page.locator(".skyrisk-dashboard.skyrisk-mode-presenter")).to_have_count(1)
    expect(page.locator(".skyrisk-summary-path-risk")).to_have_text(re.compile(r"^\d\.\de-\d+$"), timeout=TIMEOUT)
    path_risk = _risk(page, ".skyrisk-summary-path-risk")
    assert 1e-9 < path_risk < 1e-5  # expected fatalities per flight hour, not the paper's 0.35
    # Few controls up front, the rest folded.
    assert page.locator(".skyrisk-topbar .skyrisk-scenario select").is_visible()
    assert page.locator(".skyrisk-topbar .skyrisk-vehicle select").is_visible()
    assert page.locator(".skyrisk-compute").is_visible() and page.locator(".skyrisk-presenter-replan").is_visible()
    assert not page.locator(".skyrisk-r").first.is_visible() and not page.locator(".skyrisk-threshold").first.is_visible()
    # The legend names every layer; a segment tells its risk.
    for layer in ("zones", "airports", "tfrs", "roads", "path", "selected", "replanned", "risk"):
        assert page.locator(f'.skyrisk-legend-item[data-layer="{layer}"]').first.is_visible(), layer
    page.locator("path.skyrisk-risk-segment").first.wait_for(state="attached", timeout=TIMEOUT)
    page.locator("path.skyrisk-risk-segment").first.dispatch_event("mouseover")
    expect(page.locator('.skyrisk-inspect [data-kind="segment"]')).to_contain_text("expected fatalities per flight hour",
                                                                                  timeout=TIMEOUT)
    # Draw: a click beside the straight path puts a vertex into it; the card's number follows.
    expect(page.locator("path.skyrisk-path-vertex")).to_have_count(2, timeout=TIMEOUT)
    box = _box(page, ".skyrisk-map .leaflet-container")
    before = page.locator(".skyrisk-summary-text p").first.inner_text().strip()
    page.mouse.click(box["x"] + 0.62 * box["width"], box["y"] + 0.3 * box["height"])
    expect(page.locator("path.skyrisk-path-vertex")).to_have_count(3, timeout=TIMEOUT)
    page.wait_for_function("(before) => { const e = document.querySelector('.skyrisk-summary-path-risk');"
                           " const p = document.querySelector('.skyrisk-summary-text p');"
                           " return e && /^\\d\\.\\de-\\d+$/.test(e.innerText.trim()) && p.innerText.trim() !== before; }",
                           arg=before, timeout=TIMEOUT)
    path_risk = _risk(page, ".skyrisk-summary-path-risk")
    # Compute, select a route, read the summary.
    page.locator(".skyrisk-compute").click()
    page.wait_for_function("document.querySelectorAll('.skyrisk-pareto path.dot').length >= 3", timeout=TIMEOUT)
    page.locator(".skyrisk-pareto path.dot").nth(2).dispatch_event("click")
    comparison = page.locator(".skyrisk-summary-comparison")
    expect(comparison).to_contain_text(re.compile(r"^Route 2 is .* people; expected fatalities per flight hour "
                                                  r"\d\.\de-\d+ → \d\.\de-\d+; it reaches into"), timeout=TIMEOUT)
    expect(page.locator(".skyrisk-summary-route-risk")).to_have_text(re.compile(r"^\d\.\de-\d+$"), timeout=TIMEOUT)
    page.wait_for_selector("path.skyrisk-selected-route", state="attached", timeout=TIMEOUT)
    # Each size: map and plot side by side from 1024 px, the map first on a phone.
    for width, height in SIZES:
        page.set_viewport_size({"width": width, "height": height})
        page.wait_for_timeout(800)
        page.screenshot(path=str(shot / f"presenter-{width}x{height}.png"))
        m, p = _box(page, ".skyrisk-map-view"), _box(page, ".skyrisk-pareto-view")
        if width >= 1024:
            assert p["x"] >= m["x"] + 0.8 * m["width"] and abs(p["y"] - m["y"]) < 80, (width, m, p)
            assert m["x"] + m["width"] <= width and p["x"] + p["width"] <= width + 1
        else:
            leaflet = _box(page, ".skyrisk-map")  # on the first screen (under the notebook's title and the message)
            assert p["y"] >= m["y"] + m["height"] - 1 and leaflet["y"] < 0.3 * height, (width, m, p, leaflet)
        # The message's dismiss button stays whole on the page, and the plot's toolbar off its title.
        dismiss = _box(page, ".skyrisk-message-dismiss")
        assert dismiss["width"] >= 24 and dismiss["x"] + dismiss["width"] <= width, (width, dismiss)
        page.hover(".skyrisk-pareto")  # bqplot shows its toolbar while the pointer is over the plot
        title, tools = _box(page, ".skyrisk-pareto text.mainheading"), _box(page, ".skyrisk-pareto .toolbar_div")
        assert tools["y"] + tools["height"] <= title["y"] + 1 or tools["x"] >= title["x"] + title["width"], (
            width, title, tools)
        if width == 1440:  # the first screen shows the map's legend and the whole card
            page.evaluate("window.scrollTo(0, 0)")
            legend, card = _box(page, ".skyrisk-map-legend"), _box(page, ".skyrisk-summary")
            assert legend["y"] + 20 < height and card["y"] + card["height"] < height, (legend, card)
    page.set_viewport_size({"width": 1440, "height": 900})
    # Replan from the card.
    page.locator(".skyrisk-presenter-replan").click()
    expect(page.locator(".skyrisk-summary-replanned")).to_contain_text("Replanned route", timeout=TIMEOUT)
    page.screenshot(path=str(shot / "presenter-replanned-1440x900.png"))
    # Download the report: one page with route 2's numbers, as the card shows them.
    route_risk = page.locator(".skyrisk-summary-route-risk").first.inner_text().strip()
    with page.expect_download(timeout=TIMEOUT) as download:
        page.locator(".skyrisk-report").click()
    saved = shot / download.value.suggested_filename
    download.value.save_as(saved)
    assert re.fullmatch(r"skyrisk-report-synthetic-city-\d{8}-\d{4}\.html", saved.name)
    report = saved.read_text(encoding="utf-8")
    assert "Expected fatalities of route 2" in report and report.count("<img ") == 2 and "<script" not in report
    total = re.search(r"<tr><th>total</th><td class=\"num\">([^<]+)</td>", report)
    assert total and total.group(1) == route_risk, (total, route_risk)
    expect(page.locator(".skyrisk-report-status")).to_contain_text("saved skyrisk-report-", timeout=TIMEOUT)
    report_page = page.context.new_page()
    report_page.goto(saved.resolve().as_uri())
    report_page.screenshot(path=str(shot / "report.png"), full_page=True)
    report_page.close()
    # No message on the way that a non-expert cannot act on.
    words = page.inner_text(".skyrisk-message-view")
    for jargon in ("allow_outside", "--", "EPSG", "label", "Traceback", "σ"):
        assert jargon not in words, (jargon, words)
    # The expert switch shows every control; back to the presenter's.
    page.locator(".skyrisk-view-mode button", has_text="expert").click()
    expect(page.locator(".skyrisk-r").first).to_be_visible(timeout=TIMEOUT)
    expect(page.locator(".skyrisk-exposure-efr").first).to_be_visible()
    page.locator(".skyrisk-view-mode button", has_text="presenter").click()
    # The r slider is folded back under "advanced" (which the demo's replan, short of the threshold
    # everywhere, opened to show which segments stay over).
    expect(page.locator(".skyrisk-main .skyrisk-r")).to_have_count(0, timeout=TIMEOUT)
    expect(page.locator(".skyrisk-advanced .skyrisk-r").first).to_be_attached()
    # The switches did not redraw the map: the risk bands still lie in their pane under the path and route.
    assert page.evaluate(PANE_OF, "path.skyrisk-risk-segment") == "leaflet-pane leaflet-skyriskRisk-pane"
    assert page.evaluate(PANE_OF, "path.skyrisk-selected-route") == "leaflet-pane leaflet-overlay-pane"
    assert "Traceback" not in page.inner_text("body")
    assert not tracebacks.found, tracebacks.report()


RECTS = """(selector) => Array.from(document.querySelectorAll(selector)).map(e => {
  const r = e.getBoundingClientRect(); return {x: r.x, y: r.y, width: r.width, height: r.height}; })"""


def _overlap(a: dict, b: dict) -> bool:
    return (a["x"] < b["x"] + b["width"] and b["x"] < a["x"] + a["width"]
            and a["y"] < b["y"] + b["height"] and b["y"] < a["y"] + a["height"])


@pytest.mark.parametrize("width, height", SIZES)
def test_the_map_opens_on_the_whole_city_clear_of_its_buttons(page, presenter_url, shot, width, height):
    # Opened at this size (not resized after): the grid fills the map inside its margins, and no
    # vertex of the path sits under the zoom, draw or layer buttons (on a phone the start did).
    page.set_viewport_size({"width": width, "height": height})
    page.goto(presenter_url, timeout=TIMEOUT)
    page.locator("path.skyrisk-path-vertex").first.wait_for(state="attached", timeout=TIMEOUT)
    page.wait_for_function("""() => { const m = document.querySelector('.skyrisk-map .leaflet-container');
        const g = document.querySelector('.skyrisk-map .leaflet-image-layer');
        return m && g && g.getBoundingClientRect().x - m.getBoundingClientRect().x > 44; }""", timeout=TIMEOUT)
    page.wait_for_timeout(500)
    page.locator(".skyrisk-map").first.screenshot(path=str(shot / f"map-opened-{width}x{height}.png"))
    leaflet, grid = _box(page, ".skyrisk-map .leaflet-container"), _box(page, ".skyrisk-map .leaflet-image-layer")
    assert leaflet["x"] <= grid["x"] and grid["x"] + grid["width"] <= leaflet["x"] + leaflet["width"], (leaflet, grid)
    assert leaflet["y"] <= grid["y"] and grid["y"] + grid["height"] <= leaflet["y"] + leaflet["height"], (leaflet, grid)
    assert grid["width"] > 0.7 * (leaflet["width"] - 64) or grid["height"] > 0.7 * (leaflet["height"] - 20), (
        leaflet, grid)  # as large as fits, not a stamp in the middle
    buttons = page.evaluate(RECTS, ".skyrisk-map .leaflet-control-zoom, .skyrisk-map .leaflet-pm-toolbar, "
                                   ".skyrisk-map .leaflet-control-layers")
    vertices = page.evaluate(RECTS, "path.skyrisk-path-vertex")
    assert len(buttons) >= 4 and len(vertices) == 2
    assert not [(v, b) for v in vertices for b in buttons if _overlap(v, b)], (vertices, buttons)
