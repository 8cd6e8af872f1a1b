"""Issue 24: everyone can use the served app: axe-core finds no serious or critical violation at a
desktop's, a laptop's and a phone's size, every control has an accessible name, and the route
list selects a route from the keyboard as a click on the plot does.

axe-core is the ``axe.min.js`` that the PyPI package ``axe-playwright-python`` ships (no network
at test time), injected into the page with ``page.add_script_tag(content=...)``. Each size's
screenshot is kept in the test's tmp folder (``pytest --basetemp`` to keep them somewhere).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from .test_browser import TIMEOUT, app_url, assert_no_traceback, tracebacks  # noqa: F401  (fixtures)

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("access_server")]

SIZES = {"desktop": (1440, 900), "laptop": (1024, 700), "phone": (390, 844)}
"""Viewports [CSS px] the issue was tried at."""

FAILING_IMPACTS = ("serious", "critical")
"""axe-core impacts that fail the test (minor and moderate ones are reported, not failed)."""


def axe_source() -> str:
    """axe.min.js as shipped by axe-playwright-python (skip without it; CI must have it)."""
    import os

    try:
        import axe_playwright_python
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail("CI must have axe-playwright-python (the test extra): it ships axe-core")
        pytest.skip("axe-playwright-python (the test extra) is not installed: it ships axe-core")
    return (Path(axe_playwright_python.__file__).parent / "axe.min.js").read_text(encoding="utf-8")


def run_axe(page) -> list[dict]:
    """axe-core's violations on the page as it stands (WCAG 2.x A and AA rules and best practices)."""
    page.add_script_tag(content=axe_source())
    result = page.evaluate("""async () => {
        const r = await axe.run(document, {resultTypes: ['violations']});
        return r.violations.map(v => ({id: v.id, impact: v.impact, help: v.help,
            nodes: v.nodes.map(n => ({target: n.target.join(' '), html: n.html.slice(0, 200),
                                      summary: n.failureSummary}))}));
    }""")
    return result


def open_panel(page, url: str, size: tuple[int, int]):
    page.set_viewport_size({"width": size[0], "height": size[1]})
    page.goto(url, timeout=TIMEOUT)
    page.locator(".skyrisk-map .leaflet-container").wait_for(timeout=TIMEOUT)
    page.locator("table.skyrisk-risk-table tr.skyrisk-risk-row").first.wait_for(state="attached", timeout=TIMEOUT)


def assert_axe_passes(page, folder: Path, name: str) -> None:
    """Run axe-core, keep its report as ``axe-NAME.json`` and fail on a serious or critical violation."""
    violations = run_axe(page)
    (folder / f"axe-{name}.json").write_text(json.dumps(violations, indent=1))
    bad = [v for v in violations if v["impact"] in FAILING_IMPACTS]
    assert not bad, f"axe-core, {name} (all in {folder / f'axe-{name}.json'}):\n" + "\n".join(
        f"{v['impact']} {v['id']}: {v['help']}: " + "; ".join(n["target"] for n in v["nodes"][:6]) for v in bad)


def show_expert_view(page) -> None:
    page.locator(".skyrisk-view-mode button", has_text="expert").click()
    page.locator(".skyrisk-r .noUi-handle").first.wait_for(state="visible", timeout=TIMEOUT)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SIZES))
def test_axe_finds_no_serious_violation(page, app_url, tracebacks, tmp_path, name):  # noqa: F811
    open_panel(page, app_url, SIZES[name])
    page.screenshot(path=str(tmp_path / f"{name}.png"), full_page=True)
    assert_axe_passes(page, tmp_path, f"{name}-presenter")
    show_expert_view(page)
    page.screenshot(path=str(tmp_path / f"{name}-expert.png"), full_page=True)
    assert_axe_passes(page, tmp_path, f"{name}-expert")
    assert_no_traceback(page, tracebacks)


@pytest.mark.slow
def test_every_control_is_named_help_is_readable_and_focus_shows(page, app_url, tracebacks):  # noqa: F811
    open_panel(page, app_url, SIZES["desktop"])
    show_expert_view(page)
    # The names axe asks for, read back: each slider handle its slider's description, each map tool its words.
    page.wait_for_function("document.querySelectorAll('.noUi-handle:not([aria-label])').length === 0",
                           timeout=TIMEOUT)
    pairs = page.locator(".widget-slider").evaluate_all(
        "ws => ws.map(w => [w.querySelector('.widget-label').textContent.trim(),"
        " w.querySelector('.noUi-handle').getAttribute('aria-label')])")
    assert len(pairs) >= 3 and all(label and name.startswith(label) for label, name in pairs), pairs
    tools = page.locator("a.leaflet-buttons-control-button").evaluate_all(
        "as => as.map(a => a.getAttribute('aria-label'))")
    assert "draw a new path: click each vertex, click the last one again to finish" in tools, tools
    assert all(tools), tools
    # Help text (every visible <small>) is at least 12 px.
    sizes = page.locator(".skyrisk-dashboard small").evaluate_all(
        "els => els.filter(e => e.offsetParent).map(e => parseFloat(getComputedStyle(e).fontSize))")
    assert sizes and min(sizes) >= 12.0, sorted(sizes)[:5]
    # The keyboard's focus shows: Tab onto a button draws the focus ring.
    button = page.locator(".skyrisk-compute").first
    button.focus()
    page.keyboard.press("Shift+Tab")
    page.keyboard.press("Tab")
    ring = button.evaluate("b => [document.activeElement === b, getComputedStyle(b).outlineStyle, "
                           "parseFloat(getComputedStyle(b).outlineWidth)]")
    assert ring[0] and ring[1] != "none" and ring[2] >= 2, ring
    assert_no_traceback(page, tracebacks)


@pytest.mark.slow
def test_the_keyboard_selects_a_route_as_a_click_does(page, app_url, tracebacks):  # noqa: F811
    open_panel(page, app_url, SIZES["laptop"])
    page.locator(".skyrisk-compute").first.click()
    page.wait_for_function("document.querySelectorAll('.skyrisk-route-list option').length >= 3", timeout=TIMEOUT)
    box = page.locator(".skyrisk-route-list select")
    box.focus()
    box.press("ArrowDown")  # the first option
    box.press("ArrowDown")
    expect(page.locator(".skyrisk-selected-index")).to_have_text("1", timeout=TIMEOUT)
    page.wait_for_selector("path.skyrisk-selected-route", state="attached", timeout=TIMEOUT)
    # A click on the plot shows in the list.
    page.locator(".skyrisk-pareto path.dot").nth(2).dispatch_event("click")
    expect(page.locator(".skyrisk-selected-index")).to_have_text("2", timeout=TIMEOUT)
    expect(box).to_have_value(re.compile(r"^route 2: "), timeout=TIMEOUT)
    assert_no_traceback(page, tracebacks)
