"""Issue 22: the served app's kernels are bounded, without a browser.

* A page nobody opens (a link preview, ``curl``: a plain GET, no websocket) has its kernel shut
  down within a minute (``make app``'s CONNECT_TIMEOUT, 40 s after its page was sent), where it
  used to be held for CULL_IDLE = 600 s; a client that also fetched the page's assets (a
  browser, slow to connect under load) gets 300 s.
* Beyond MAX_KERNELS visitors' kernels, a new visitor gets "the server is full, try again in a
  minute" (HTTP 503, ``Retry-After``) and no kernel.

The server is ``make app`` itself (tests.browser_support.MakeAppServer) with its defaults but
MAX_KERNELS = 2 and a short FILL_DELAY; the unit tests drive skyrisk.dashboard.serve's kernel manager
with stand-in kernels.
"""

from __future__ import annotations

import time
import urllib.error
import urllib.request
from datetime import datetime, timedelta, timezone
from types import SimpleNamespace

import pytest

from .browser_support import MakeAppServer, page_kernel_id, require_make

MAX_KERNELS = 2
CULL_WITHIN = 70  # s: CONNECT_TIMEOUT (40 s) + its check (5 s) + the shutdown, with room for a loaded machine
TIMEOUT = 180  # s: a hang guard for one page (a cold kernel runs the notebook)


# --- the kernel manager alone -------------------------------------------------------------------


def _manager(**traits):
    from skyrisk.dashboard.serve import SkyriskKernelManager

    return SkyriskKernelManager(**traits)


def _kernel(idle_s: float, state: str = "idle"):
    return SimpleNamespace(last_activity=datetime.now(timezone.utc) - timedelta(seconds=idle_s), execution_state=state)


class _Done:
    """A finished pool task of Voila's VoilaKernelManager."""

    def __init__(self, kernel_id):
        self.kernel_id = kernel_id

    def done(self):
        return True

    def cancelled(self):
        return False

    def exception(self):
        return None

    def result(self):
        return {"kernel_id": self.kernel_id}


def test_pooled_kernels_are_not_visitors_and_the_cap_counts_the_rest():
    km = _manager(max_kernels=2)
    km._kernels = {"pooled": _kernel(500), "starting": _kernel(0), "a": _kernel(1)}
    km._pools = {"app.ipynb": [_Done("pooled")]}
    km._preheating.add("starting")
    assert km.visitor_kernel_ids() == ["a"]
    assert not km.is_full()
    km._kernels["b"] = _kernel(1)
    assert km.is_full() and km.visitor_kernels() == 2
    km._kernels.pop("b")
    km._visitor_starts = 1  # one being started, not yet in the map
    assert km.is_full()


def test_only_unconnected_idle_visitors_kernels_are_shut_down():
    km = _manager(connect_timeout=40.0)
    km._kernels = {
        "curl": _kernel(45),  # its page was sent 45 s ago, nobody connected
        "fresh": _kernel(10),  # sent 10 s ago: its browser may still be loading the page
        "rendering": _kernel(100, "busy"),  # still running its notebook for the request
        "browser": _kernel(300),  # a page connected to it once: the idle culler's business
        "pooled": _kernel(900),  # nobody asked for it yet
    }
    km._pools = {"app.ipynb": [_Done("pooled")]}
    km._ever_connected.add("browser")
    assert km.unconnected_kernel_ids() == ["curl"]


def test_a_client_that_fetched_the_page_s_assets_gets_longer_to_connect():
    import time as clock

    km = _manager(connect_timeout=40.0, browser_connect_timeout=300.0)
    km._kernels = {"preview": _kernel(45), "browser": _kernel(45), "slow browser": _kernel(301)}
    asked = clock.monotonic()
    km.page_served("preview", ("10.0.0.1", "Slackbot-LinkExpanding 1.0"), asked)
    for k in ("browser", "slow browser"):
        km.page_served(k, ("10.0.0.2", "Mozilla/5.0"), asked)
    km.asset_fetched(("10.0.0.2", "Mozilla/5.0"))
    assert km.from_browser("browser") and not km.from_browser("preview")
    assert sorted(km.unconnected_kernel_ids()) == ["preview", "slow browser"]
    # an asset fetched before the page was asked for says nothing about this page
    km.page_served("browser", ("10.0.0.2", "Mozilla/5.0"), clock.monotonic() + 1)
    assert not km.from_browser("browser")


def test_a_connection_is_remembered_until_the_kernel_goes():
    km = _manager()
    km._kernel_connections["k"] = 0
    km.notify_connect("k")
    km.notify_disconnect("k")
    assert "k" in km._ever_connected  # a page that connected once is not a link preview
    km._kernels = {}
    km.remove_kernel("k")
    assert "k" not in km._ever_connected


def test_a_visitor_kernel_beyond_the_cap_is_refused_by_start_kernel_too():
    import asyncio

    from skyrisk.dashboard.serve import ServerFull

    km = _manager(max_kernels=1)
    km._kernels = {"a": _kernel(1)}
    km.connect_timeout = 0.0  # no checker: there is no loop to run it on here
    # A thread and a loop of its own: after the browser tests Playwright's loop may be running in this one.
    from concurrent.futures import ThreadPoolExecutor

    def start():
        return asyncio.run(km.start_kernel(kernel_name="python3", env={"VOILA_PREHEAT": "False"}))

    with ThreadPoolExecutor(1) as pool, pytest.raises(ServerFull) as info:
        pool.submit(start).result()
    assert info.value.status_code == 503 and info.value.kernels == 1


def test_the_full_page_says_so_and_retries():
    from skyrisk.dashboard.serve import FULL_PAGE, RETRY_AFTER

    page = FULL_PAGE.format(kernels=8, retry=RETRY_AFTER)
    assert "The server is full, try again in a minute" in page
    assert f'http-equiv="refresh" content="{RETRY_AFTER}"' in page and RETRY_AFTER == 60


# --- make app, served ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    require_make()
    app = MakeAppServer(tmp_path_factory.mktemp("make-app") / "make-app.log", env={"SKYRISK_OFFLINE": "1"},
                        make_vars={"MAX_KERNELS": MAX_KERNELS, "FILL_DELAY": 2})
    try:
        app.wait_ready()
        app.wait_pool()
        yield app
    finally:
        app.stop()


def _get(url: str, agent: str = "Slackbot-LinkExpanding 1.0"):
    """(status, html, headers) of a plain GET: no browser, so nobody connects to the kernel."""
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers={"User-Agent": agent}), timeout=TIMEOUT) as r:
            return r.status, r.read().decode("utf-8", "replace"), r.headers
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode("utf-8", "replace"), e.headers


def _wait_until(predicate, deadline: float, what: str, server) -> None:
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}; server log:\n{server.log()}")
        time.sleep(0.5)


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.xdist_group("make_app_capped")  # the module's one server: one xdist worker
def test_plain_gets_hold_no_kernel_past_a_minute_and_the_cap_answers_full(server):
    pooled = len(server.kernel_processes())
    held = []
    for agent in ("Slackbot-LinkExpanding 1.0", "Mozilla/5.0 (a browser)"):
        status, html, _ = _get(server.url, agent)
        assert status == 200, html[-2000:]
        held.append((page_kernel_id(html), time.monotonic()))
    # The second client then fetches a script of its page, as a browser does before it connects.
    script = urllib.request.Request(server.url + "voila/static/voila.js", headers={"User-Agent": agent})
    with urllib.request.urlopen(script, timeout=30) as r:
        assert r.status == 200
    assert all(server.kernel_alive(k) for k, _ in held)

    # The cap: one more visitor gets the friendly page, and no kernel.
    before = len(server.kernel_processes())
    status, html, headers = _get(server.url)
    assert status == 503, html[-2000:]
    assert "The server is full, try again in a minute" in html and '"kernelId"' not in html
    assert headers["Retry-After"] == "60"
    assert len(server.kernel_processes()) <= before
    assert "Server full (2 visitors' kernels)" in server.full_log()

    # Nobody connected: the page's kernel goes within a minute of its page, not after CULL_IDLE.
    (preview, sent), (browser, _) = held
    _wait_until(lambda: not server.kernel_alive(preview), sent + CULL_WITHIN,
                f"the kernel {preview} of a page nobody opened is still there {CULL_WITHIN} s after its page", server)
    assert f"Culling kernel {preview}: no page connected to it within 40 s" in server.full_log()
    # ... but a client that fetched the page's assets is a browser, whose scripts may be slow to connect
    assert server.kernel_alive(browser) and f"Culling kernel {browser}" not in server.full_log()
    _wait_until(lambda: len(server.kernel_processes()) <= pooled + 1, time.monotonic() + 60,
                "more kernels than the pool and the browser's remain", server)

    # A seat is free again.
    status, html, _ = _get(server.url)
    assert status == 200 and page_kernel_id(html)


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.xdist_group("make_app_capped")  # the module's one server: one xdist worker
def test_a_page_open_in_a_browser_keeps_its_kernel_past_the_connect_timeout(server, page):
    from .browser_support import require_chromium

    require_chromium()
    page.goto(server.url, timeout=TIMEOUT * 1000)
    page.locator(".skyrisk-map .leaflet-container").wait_for(timeout=TIMEOUT * 1000)
    kernel_id = page_kernel_id(page)
    time.sleep(CULL_WITHIN)  # past CONNECT_TIMEOUT and its checks: a connected page is the idle culler's business
    assert server.kernel_alive(kernel_id), server.log()
    assert f"Culling kernel {kernel_id}" not in server.full_log()
    page.close(run_before_unload=True)
    _wait_until(lambda: not server.kernel_alive(kernel_id), time.monotonic() + 60,
                "the closed page's kernel is still there", server)
