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
            leaflet = _box(page, ".skyrisk-map")  # on the first screen (under the notebook's intro and the message)
            assert p["y"] >= m["y"] + m["height"] - 1 and leaflet["y"] < 0.6 * height, (width, m, p, leaflet)
    page.set_viewport_size({"width": 1440, "height": 900})
    # Replan from the card.
    page.locator(".skyrisk-presenter-replan").click()
    expect(page.locator(".skyrisk-summary-replanned")).to_contain_text("Replanned route", timeout=TIMEOUT)
    page.screenshot(path=str(shot / "presenter-replanned-1440x900.png"))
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
