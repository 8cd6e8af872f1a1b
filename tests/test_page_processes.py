"""Issue 24: a closed page leaves no process behind, in the server or in the compute worker.

Each kernel of ``make app`` holds one connection to the compute worker (its quick calls), whose
child lives as long as the connection: so the child lives as long as the kernel. A page that
closes sends Voila a beacon to shut its kernel down, but a phone that drops the page, a killed
browser or a beacon lost with the tab send nothing, and the kernel (with its child) stayed until
the idle culler (CULL_IDLE = 600 s, checked every 60 s: six visits left six children, 7 to 12
minutes old). :class:`skyrisk.dashboard.serve.SkyriskKernelManager` now shuts a visitor's kernel
down ``disconnect_timeout`` (30 s) after its last page websocket closed, unless a page
reconnects. The unit tests drive the kernel manager with stand-in kernels; the slow one serves
``make app`` and closes pages in Chromium without their beacon.
"""

from __future__ import annotations

import asyncio
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from .browser_support import MakeAppServer, page_kernel_id, require_chromium, require_make

TIMEOUT = 180  # s: a hang guard for one page (a cold kernel runs the notebook)
GONE_WITHIN = 90  # s: disconnect_timeout (30 s) + its check (5 s) + the kernel's shutdown, on a loaded machine


def _manager(**traits):
    from skyrisk.dashboard.serve import SkyriskKernelManager

    km = SkyriskKernelManager(**traits)
    km._kernels = {}
    return km


def _visitor(km, kernel_id: str) -> None:
    km._kernels[kernel_id] = object()
    km._kernel_connections[kernel_id] = 0


def test_a_kernel_whose_page_has_gone_is_shut_down_after_the_timeout_only():
    km = _manager(disconnect_timeout=30.0)
    for k in ("closed", "open", "reloaded", "two tabs", "never connected"):
        _visitor(km, k)
    for k in ("closed", "open", "reloaded", "two tabs"):
        km.notify_connect(k)
    km.notify_connect("two tabs")
    for k in ("closed", "reloaded", "two tabs"):
        km.notify_disconnect(k)
    km.notify_connect("reloaded")  # a reload (or a network blip) reconnects within the timeout
    closed_at = km._disconnected["closed"]
    assert km.disconnected_kernel_ids(now=closed_at + 29.0) == []
    assert km.disconnected_kernel_ids(now=closed_at + 30.0) == ["closed"]  # one of two tabs is still open
    km.notify_disconnect("two tabs")
    assert sorted(km.disconnected_kernel_ids(now=time.monotonic() + 30.0)) == ["closed", "two tabs"]
    km.remove_kernel("closed")  # shut down otherwise (the beacon, the culler): forgotten
    km._kernels.pop("closed", None)
    assert km.disconnected_kernel_ids(now=time.monotonic() + 30.0) == ["two tabs"]


def test_the_check_shuts_down_the_gone_pages_kernels_and_zero_disables_it():
    km = _manager(disconnect_timeout=30.0, connect_timeout=0.0)
    down = []

    async def shutdown_kernel(kernel_id, *args, **kwargs):
        down.append(kernel_id)
        km._kernels.pop(kernel_id, None)

    km.shutdown_kernel = shutdown_kernel
    for k in ("gone", "open"):
        _visitor(km, k)
        km.notify_connect(k)
    km.notify_disconnect("gone")
    km._disconnected["gone"] -= 31.0  # closed 31 s ago
    # A loop of its own, in a thread: after the browser tests Playwright's loop may run in this one.
    with ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, km.check_pages()).result()
        assert down == ["gone"] and "gone" not in km._disconnected
        off = _manager(disconnect_timeout=0.0, connect_timeout=0.0)
        off.shutdown_kernel = shutdown_kernel
        _visitor(off, "gone")
        off.notify_connect("gone")
        off.notify_disconnect("gone")
        off._disconnected["gone"] -= 3600.0
        pool.submit(asyncio.run, off.check_pages()).result()
    assert down == ["gone"]


# --- make app, served ---------------------------------------------------------------------------


def _worker(server):
    import psutil

    for p in psutil.Process(server.proc.pid).children(recursive=True):
        try:
            if "skyrisk.dashboard.worker" in " ".join(p.cmdline()):
                return p
        except psutil.Error:
            pass
    raise AssertionError(f"make app runs no compute worker:\n{server.log()}")


def _children(worker) -> set[int]:
    import psutil

    try:
        return {c.pid for c in worker.children()}
    except psutil.NoSuchProcess:
        return set()


@pytest.mark.slow
def test_pages_closed_without_their_beacon_leave_no_kernel_and_no_worker_child(tmp_path, browser):
    # pytest-playwright's browser (Debian's Chromium, tests/conftest.py): a sync_playwright() of our
    # own fails in a test worker where pytest-playwright's event loop already runs.
    require_make()
    require_chromium()
    server = MakeAppServer(tmp_path / "make-app.log", env={"SKYRISK_OFFLINE": "1"}, make_vars={"FILL_DELAY": 2})
    try:
        server.wait_ready()
        server.wait_pool()
        worker = _worker(server)
        visits = []
        context = browser.new_context()
        try:
            for _ in range(3):
                page = context.new_page()
                page.goto(server.url, timeout=TIMEOUT * 1000)
                page.locator("table.skyrisk-risk-table tr.skyrisk-risk-row").first.wait_for(
                    state="attached", timeout=TIMEOUT * 1000)
                visits.append((page_kernel_id(page), _children(worker)))
                # As a phone or a killed browser: no beforeunload, so no shutdown beacon.
                page.close(run_before_unload=False)
        finally:
            context.close()
        assert all(children for _, children in visits), "a page's kernel had no child in the worker"

        def left() -> tuple[list, int]:
            # The pooled kernel (waiting for the next visitor) keeps its own child: one per kernel.
            return ([k for k, _ in visits if server.kernel_alive(k)],
                    len(_children(worker)) - len(server.kernel_processes()))

        deadline = time.monotonic() + GONE_WITHIN
        while (state := left())[0] or state[1] > 0:
            if time.monotonic() > deadline:
                raise AssertionError(f"{GONE_WITHIN} s after their pages closed: kernels {state[0]} and "
                                     f"{state[1]} worker children more than kernels remain\n"
                                     f"{server.full_log()[-3000:]}")
            time.sleep(1.0)
        assert "its page has gone" in server.full_log()
    finally:
        server.stop()
