"""End to end: the app served by a real Voila server, driven in Debian's Chromium by Playwright.

Selectors are listed in dashboard/README.md ("For browser tests").
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from skyrisk.dashboard.launch import copy_app_notebook

from .browser_support import KernelTracebacks, VoilaServer, require_chromium

TIMEOUT = 120_000  # ms: a cold kernel compiles numba kernels on first use
# one server for the module: its tests run on one xdist worker (make test: --dist loadgroup)
pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("app_server")]


@pytest.fixture(scope="module")
def app_url(tmp_path_factory):
    require_chromium()
    # the packaged notebook (dashboard/app.ipynb), copied out of the package's folder as skyrisk app serves it
    server = VoilaServer(copy_app_notebook(tmp_path_factory.mktemp("app")), tmp_path_factory.mktemp("voila") / "voila.log",
                         env={"SKYRISK_OFFLINE": "1", "SKYRISK_VIEW": "expert"})  # every control at hand
    try:
        server.wait_ready()
        yield server.url
    finally:
        server.stop()


@pytest.fixture
def shot(request, pytestconfig):
    """Where a test saves its screenshots: pytest-playwright's output folder for the test."""
    folder = Path(pytestconfig.getoption("--output")) / re.sub(r"[^\w.-]+", "-", request.node.name)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def text_of(page, selector: str) -> str:
    return page.locator(selector).first.inner_text().strip()


def test_draw_path_change_r_compute_and_select_a_route(page, app_url, shot, tracebacks):
    page.set_viewport_size({"width": 1400, "height": 1600})
    page.goto(app_url, timeout=TIMEOUT)
    leaflet = page.locator(".skyrisk-map .leaflet-container")
    leaflet.wait_for(timeout=TIMEOUT)
    assert page.locator(".leaflet-image-layer").count() >= 1  # the population overlay
    # The "starting…" line shows until the panel is live, then hides.
    assert page.locator(".skyrisk-starting").count() == 1
    expect(page.locator(".skyrisk-starting")).to_be_hidden(timeout=TIMEOUT)

    # Draw a new path by clicking on the map.
    page.locator(".skyrisk-clear-path").first.click()
    expect(page.locator(".skyrisk-path-count")).to_have_text(re.compile(r"^0 vert"), timeout=TIMEOUT)
    box = leaflet.bounding_box()
    for k, (fx, fy) in enumerate(((0.35, 0.3), (0.5, 0.55), (0.65, 0.7)), start=1):
        leaflet.click(position={"x": box["width"] * fx, "y": box["height"] * fy})
        expect(page.locator(".skyrisk-path-count")).to_have_text(re.compile(rf"^{k} vert"), timeout=TIMEOUT)
    assert page.locator("path.skyrisk-path").count() >= 1
    union_before = text_of(page, ".skyrisk-exposure-union")
    assert "people" in union_before

    # Move the r slider with the keyboard (PageUp: 5 steps of 0.5 m): the union exposure must change.
    # One key press at a time, each answered before the next: ipywidgets holds a model's later
    # changes back while one is unanswered, so after a burst of presses the kernel may still get
    # the last r after "compute frontier", and drop the frontier it is computing for the earlier r.
    handle = page.locator(".skyrisk-r .noUi-handle").first
    handle.focus()
    union = page.locator(".skyrisk-exposure-union")
    for _ in range(8):
        shown = union.inner_text().strip()
        handle.press("PageUp")
        expect(union).not_to_have_text(shown, timeout=TIMEOUT)
    assert union.inner_text().strip() != union_before
    page.screenshot(path=str(shot / "path.png"), full_page=True)

    # Compute the frontier between the path's start and goal, then click one of its points.
    page.locator(".skyrisk-compute").first.click()
    page.wait_for_function("document.querySelectorAll('.skyrisk-pareto path.dot').length >= 3", timeout=TIMEOUT)
    dots = page.locator(".skyrisk-pareto path.dot")
    dots.nth(1).dispatch_event("click")  # on the dot itself: a click at its centre may hit another (README)
    expect(page.locator(".skyrisk-selected-length")).to_have_text(re.compile(r"\d"), timeout=TIMEOUT)
    assert re.search(r"\d", text_of(page, ".skyrisk-selected-people"))
    # The map's layer for the selected route arrives in its own widget message, maybe later.
    page.wait_for_selector("path.skyrisk-selected-route", state="attached", timeout=TIMEOUT)
    page.screenshot(path=str(shot / "selected.png"), full_page=True)

    assert_no_traceback(page, tracebacks)
    assert page.locator(".skyrisk-message-error").count() == 0


# --- what a user does next: the risk view, replanning, flight-plan upload ---------------------

NUMBER = re.compile(r"^-?(\d{1,3}(,\d{3})*|\d+)?(\.\d+)?(e[-+]?\d+)?")


def number(text: str) -> float:
    """The number a cell starts with: ``4,315 m`` → 4315, ``12.35 km`` → 12350, ``3.96e-07`` → 3.96e-7."""
    text = text.strip()
    m = NUMBER.match(text)
    if not m or not m.group(0) or m.group(0) in "-.":
        raise AssertionError(f"expected a number, got {text!r}")
    value = float(m.group(0).replace(",", ""))
    return value * 1000 if text.endswith(" km") else value


@pytest.fixture
def tracebacks(page):
    """Python tracebacks the kernel sends the page (Voila shows them nowhere); attached before goto."""
    return KernelTracebacks(page)


def open_app(page, url: str):
    """Load the app and wait until the default path's risk table is there (start-up is done)."""
    page.set_viewport_size({"width": 1400, "height": 1600})
    page.goto(url, timeout=TIMEOUT)
    leaflet = page.locator(".skyrisk-map .leaflet-container")
    leaflet.wait_for(timeout=TIMEOUT)
    page.locator("table.skyrisk-risk-table tr.skyrisk-risk-row").first.wait_for(state="attached", timeout=TIMEOUT)
    return leaflet


def assert_no_traceback(page, tracebacks: KernelTracebacks) -> None:
    assert "Traceback" not in page.inner_text("body")
    assert not tracebacks.found, f"the kernel sent tracebacks:\n{tracebacks.report()}"


def message(page, level: str | None = None):
    """The message line's text locator (of ``level`` "info" / "error" if given)."""
    box = ".skyrisk-message" + (f".skyrisk-message-{level}" if level else "")
    return page.locator(f"{box} .skyrisk-message-text")


def total_cell(page, key: str, column: str = "original"):
    return page.locator(f".skyrisk-risk-totals tr[data-total='{key}'] td.skyrisk-totals-{column}")


def segment_totals(page) -> dict[int, float]:
    """Segment → total risk per flight hour, as the table shows them."""
    rows = page.locator("table.skyrisk-risk-table tr.skyrisk-risk-row")
    pairs = rows.evaluate_all(
        "rows => rows.map(r => [r.dataset.segment, r.querySelector('td[data-col=total_per_fh]').innerText])")
    return {int(k): number(v) for k, v in pairs}


def over_segments(page) -> list[int]:
    return [int(s) for s in page.locator("table.skyrisk-risk-table tr.skyrisk-risk-over").evaluate_all(
        "rows => rows.map(r => r.dataset.segment)")]


def wait_number(page, selector: str, target: float, tol: float) -> None:
    """Wait until ``selector``'s text reads as a number within ``tol`` of ``target`` (as :func:`number`)."""
    page.wait_for_function(
        """([sel, target, tol]) => {
            const e = document.querySelector(sel);
            if (!e) return false;
            const t = e.innerText.trim(), m = t.match(/^-?[\\d,]*\\.?\\d+(e[-+]?\\d+)?/);
            if (!m) return false;
            const v = parseFloat(m[0].replace(/,/g, '')) * (t.endsWith(' km') ? 1000 : 1);
            return Math.abs(v - target) <= tol;
        }""", arg=[selector, target, tol], timeout=TIMEOUT)


def set_threshold(page, value: str) -> None:
    """Type a threshold and press Enter, then wait for the table's caption to show it."""
    box = page.locator(".skyrisk-threshold input")
    box.fill(value)
    box.press("Enter")
    shown = f"{float(value):.3g}"
    expect(page.locator("table.skyrisk-risk-table caption")).to_contain_text(f"threshold {shown}", timeout=TIMEOUT)


def expected_over(totals: dict[int, float], threshold: float) -> list[int]:
    """Segments over ``threshold``; none of the shown (3-digit) values may be near it."""
    near = [k for k, v in totals.items() if v > 0 and abs(v / threshold - 1) < 0.01]
    assert not near, f"segments {near} are too close to the threshold {threshold:g} to say"
    return sorted(k for k, v in totals.items() if v > threshold)


def test_risk_table_of_a_selected_route_and_the_threshold(page, app_url, shot, tracebacks):
    open_app(page, app_url)
    # The default path (start → goal) is assessed at start; compute its frontier and pick route 1.
    # The click goes to the dot element itself: near the straight path's cross the shortest routes'
    # dots overlap it and each other, and a click at a point hits whichever lies on top.
    page.locator(".skyrisk-compute").first.click()
    page.wait_for_function("document.querySelectorAll('.skyrisk-pareto path.dot').length >= 3", timeout=TIMEOUT)
    page.locator(".skyrisk-pareto path.dot").nth(1).dispatch_event("click")
    expect(page.locator(".skyrisk-selected-index")).to_have_text("1", timeout=TIMEOUT)
    route = "route 1"
    expect(page.locator(".skyrisk-risk-totals th.skyrisk-totals-original")).to_have_text(route, timeout=TIMEOUT)
    page.wait_for_selector("path.skyrisk-selected-route", state="attached", timeout=TIMEOUT)

    # The table: one row per segment of the route, numbers in its cells, totals beside it.
    rows = page.locator("table.skyrisk-risk-table tr.skyrisk-risk-row")
    n = int(number(total_cell(page, "n_segments").inner_text()))
    assert n >= 2
    expect(rows).to_have_count(min(n, 300), timeout=TIMEOUT)  # the table is a widget message of its own
    for k in sorted({0, rows.count() // 2, rows.count() - 1}):
        row = rows.nth(k)
        assert row.get_attribute("data-segment") == str(k)
        assert number(row.locator("td[data-col=length_m]").inner_text()) > 0
        for col in ("ground_people_per_fh", "ground_vehicles_per_fh", "air_aircraft_per_fh", "total_per_fh"):
            assert number(row.locator(f"td[data-col={col}]").inner_text()) >= 0
    route_length = number(text_of(page, ".skyrisk-selected-length"))
    assert number(total_cell(page, "length_m").inner_text()) == pytest.approx(route_length, rel=0.01, abs=1)
    assert number(total_cell(page, "total_per_fh").inner_text()) > 0
    totals = segment_totals(page)
    assert number(total_cell(page, "max_segment_per_fh").inner_text()) == pytest.approx(max(totals.values()), rel=1e-2)
    default = float(page.locator(".skyrisk-threshold input").input_value())
    assert over_segments(page) == expected_over(totals, default)
    assert int(number(total_cell(page, "segments_over_threshold").inner_text())) == len(over_segments(page))

    # A threshold in the widest gap between the segments' risks marks exactly those above it.
    values = sorted(v for v in set(totals.values()) if v > 0)
    assert len(values) >= 2, f"{route}'s segments all carry the same risk: {totals}"
    lo, hi = max(zip(values, values[1:]), key=lambda p: p[1] / p[0])
    threshold = f"{(lo * hi) ** 0.5:.3g}"
    want = expected_over(totals, float(threshold))
    assert 0 < len(want) < len(totals)
    set_threshold(page, threshold)
    expect(total_cell(page, "segments_over_threshold")).to_have_text(f"{len(want):,}", timeout=TIMEOUT)
    assert over_segments(page) == want
    if n <= 300:  # the map marks the same segments (its layers arrive in their own messages)
        expect(page.locator("path.skyrisk-risk-over")).to_have_count(len(want), timeout=TIMEOUT)
        expect(page.locator("path.skyrisk-risk-segment-over")).to_have_count(len(want), timeout=TIMEOUT)
        expect(page.locator("path.skyrisk-risk-segment")).to_have_count(n, timeout=TIMEOUT)
    page.screenshot(path=str(shot / "threshold.png"), full_page=True)

    # Above every segment: none is marked, in the table or on the map.
    set_threshold(page, f"{10 * max(totals.values()):.3g}")
    expect(total_cell(page, "segments_over_threshold")).to_have_text("0", timeout=TIMEOUT)
    expect(page.locator("table.skyrisk-risk-table tr.skyrisk-risk-over")).to_have_count(0, timeout=TIMEOUT)
    expect(page.locator("path.skyrisk-risk-over")).to_have_count(0, timeout=TIMEOUT)
    page.screenshot(path=str(shot / "final.png"), full_page=True)
    assert_no_traceback(page, tracebacks)
    assert page.locator(".skyrisk-message-error").count() == 0


# The default path of the synthetic city over its threshold 3e-7 per flight hour: the obstacle
# method replans it in about a second (the default 1e-7 takes ~3 s and does not converge).
REPLAN_THRESHOLD = "3e-7"


def test_replan_the_path_and_use_the_replanned_route(page, app_url, shot, tracebacks):
    open_app(page, app_url)
    set_threshold(page, REPLAN_THRESHOLD)
    over = over_segments(page)
    assert over, "the default path must have a segment over the threshold to replan"
    expect(page.locator(".skyrisk-risk-totals th.skyrisk-totals-original")).to_have_text("path", timeout=TIMEOUT)
    expect(page.locator(".skyrisk-replan-method button.mod-active")).to_have_text("Pareto", timeout=TIMEOUT)
    expect(page.locator(".skyrisk-adopt-replanned")).to_be_disabled()

    page.locator(".skyrisk-replan").click()
    expect(message(page)).to_contain_text("replanned the path (pareto)", timeout=TIMEOUT)
    text = message(page).inner_text()
    # Converged or not, a finding in plain words (info), never an error or a traceback; what stays
    # over and why is listed under the replan button.
    converged = "every segment is now under the threshold" in text
    assert converged or "no route keeps every segment under the threshold" in text, text
    expect(message(page, "info")).to_be_visible()
    expect(page.locator(".skyrisk-replan-summary")).to_contain_text(
        "Every segment is under the threshold" if converged else "cannot be met everywhere", timeout=TIMEOUT)
    page.wait_for_selector("path.skyrisk-replanned-route", state="attached", timeout=TIMEOUT)
    expect(page.locator(".skyrisk-replan-status")).to_have_text("", timeout=TIMEOUT)
    expect(page.locator(".skyrisk-risk-totals th.skyrisk-totals-replanned")).to_have_text("replanned", timeout=TIMEOUT)
    replanned_n = int(number(total_cell(page, "n_segments", "replanned").inner_text()))
    assert replanned_n >= 2
    assert number(total_cell(page, "length_m", "replanned").inner_text()) > 0
    assert number(total_cell(page, "max_segment_per_fh", "replanned").inner_text()) >= 0
    if converged:
        assert total_cell(page, "segments_over_threshold", "replanned").inner_text().strip() == "0"
    page.screenshot(path=str(shot / "replanned.png"), full_page=True)

    # "use replanned" makes it the path: its vertices, and its own assessment.
    page.locator(".skyrisk-adopt-replanned").click()
    expect(message(page, "info")).to_contain_text("is now the path", timeout=TIMEOUT)
    expect(page.locator(".skyrisk-path-count")).to_have_text(f"{replanned_n + 1} vertices", timeout=TIMEOUT)
    expect(page.locator("path.skyrisk-replanned-route")).to_have_count(0, timeout=TIMEOUT)
    expect(total_cell(page, "n_segments")).to_have_text(f"{replanned_n:,}", timeout=TIMEOUT)
    page.screenshot(path=str(shot / "final.png"), full_page=True)
    assert_no_traceback(page, tracebacks)


def plan_lonlat(fractions) -> tuple[list[list[float]], float]:
    """Points at fractions of the default scenario's grid, as lon/lat, and the polyline's length [m]."""
    import numpy as np
    from pyproj import Transformer

    from skyrisk.scenarios import default_scenario

    grid = default_scenario().grid
    xmin, ymin, xmax, ymax = grid.bounds
    xy = np.array([[xmin + fx * (xmax - xmin), ymax - fy * (ymax - ymin)] for fx, fy in fractions])
    lon, lat = Transformer.from_crs(grid.crs, 4326, always_xy=True).transform(xy[:, 0], xy[:, 1])
    return np.column_stack([lon, lat]).tolist(), float(np.hypot(*np.diff(xy, axis=0).T).sum())


def upload(page, file: Path) -> None:
    """Choose ``file`` in the upload widget's file dialog (ipywidgets keeps its input off the DOM)."""
    with page.expect_file_chooser(timeout=TIMEOUT) as chooser:
        page.locator(".skyrisk-upload").click()
    chooser.value.set_files(str(file))


def test_upload_a_flight_plan_and_broken_files(page, app_url, shot, tracebacks, tmp_path):
    open_app(page, app_url)
    expect(page.locator(".skyrisk-path-count")).to_have_text("2 vertices", timeout=TIMEOUT)
    union_before = text_of(page, ".skyrisk-exposure-union")
    efr_before = text_of(page, ".skyrisk-exposure-efr")
    path_before = page.locator("path.skyrisk-path").first.get_attribute("d")

    lonlat, length = plan_lonlat([(0.2, 0.2), (0.5, 0.7), (0.8, 0.4)])
    plan = tmp_path / "plan.geojson"
    plan.write_text(json.dumps({"type": "Feature", "properties": {"name": "browser test"},
                                "geometry": {"type": "LineString", "coordinates": lonlat}}))
    upload(page, plan)
    expect(message(page, "info")).to_contain_text("loaded flight plan 'plan.geojson': 3 points", timeout=TIMEOUT)
    expect(page.locator(".skyrisk-path-count")).to_have_text("3 vertices", timeout=TIMEOUT)
    expect(page.locator("path.skyrisk-path-vertex")).to_have_count(3, timeout=TIMEOUT)
    # Each readout is a widget of its own, updated by its own message: wait for each.
    wait_number(page, ".skyrisk-exposure-length", length, 0.002 * length)
    for selector, before in ((".skyrisk-exposure-union", union_before), (".skyrisk-exposure-efr", efr_before)):
        page.wait_for_function(
            f"document.querySelector({selector!r}).innerText.trim() !== {before!r}", timeout=TIMEOUT)
        assert number(text_of(page, selector)) > 0
    page.wait_for_function(
        f"(() => {{ const p = document.querySelector('path.skyrisk-path');"
        f" return p && p.getAttribute('d') !== {path_before!r}; }})()", timeout=TIMEOUT)
    expect(total_cell(page, "n_segments")).to_have_text("2", timeout=TIMEOUT)  # assessed anew
    page.screenshot(path=str(shot / "uploaded.png"), full_page=True)

    # Broken files: a clear error message each, the path unchanged, no traceback.
    broken = {"broken.geojson": '{"type": "LineString", "coordinates": [[24.9, 60.1], ',
              "point.geojson": json.dumps({"type": "Point", "coordinates": lonlat[0]}),
              "empty.geojson": ""}
    for name, content in broken.items():
        (tmp_path / name).write_text(content)
        upload(page, tmp_path / name)
        expect(message(page, "error")).to_contain_text(f"could not read flight plan '{name}'", timeout=TIMEOUT)
        expect(page.locator(".skyrisk-path-count")).to_have_text("3 vertices")
    assert number(text_of(page, ".skyrisk-exposure-length")) == pytest.approx(length, rel=0.002)
    page.screenshot(path=str(shot / "final.png"), full_page=True)
    assert_no_traceback(page, tracebacks)
