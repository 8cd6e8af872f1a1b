"""The served app frees its kernels: a closed page's at once, one nobody opened after the idle timeout.

The server is ``make app`` itself (tests.browser_support.MakeAppServer), so it has the Makefile's
flags: the preheated pool, the xsrf setting the page's shutdown request needs, the kernel culler.
Only the culler's times are shortened here (CULL_IDLE / CULL_INTERVAL), to keep the test short.
Every wait below is a hang guard, never a speed requirement.
"""

from __future__ import annotations

import time
import urllib.request

import pytest

from .browser_support import MakeAppServer, page_kernel_id, require_chromium, require_make

TIMEOUT = 120_000  # ms: a cold kernel compiles numba kernels on first use
# one make app for the module: its tests run on one xdist worker (make test: --dist loadgroup)
pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("make_app")]
CULL_IDLE = 30  # s; make app's default is 600
CULL_INTERVAL = 3  # s; make app's default is 60
POOL = 1


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    require_chromium()
    require_make()
    app = MakeAppServer(tmp_path_factory.mktemp("make-app") / "make-app.log", env={"SKYRISK_OFFLINE": "1"},
                        make_vars={"POOL": POOL, "CULL_IDLE": CULL_IDLE, "CULL_INTERVAL": CULL_INTERVAL})
    try:
        app.wait_ready()
        app.wait_pool()
        yield app
    finally:
        app.stop()


def wait_until(predicate, timeout: float, what: str, server: MakeAppServer) -> None:
    t0 = time.monotonic()
    while not predicate():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"{what} within {timeout:.0f} s (hang guard); server log:\n{server.log()}")
        time.sleep(0.5)


def test_closing_the_page_shuts_its_kernel_down(server, page):
    # First in the module: the pooled kernel has just run the notebook, so the culler cannot take
    # it between the page's request and its first widget message (docs/howto/serve-a-class.md).
    page.goto(server.url, timeout=TIMEOUT)
    page.locator(".skyrisk-map .leaflet-container").wait_for(timeout=TIMEOUT)
    kernel_id = page_kernel_id(page)
    assert server.kernel_alive(kernel_id)
    # The page's risk came from make app's compute worker: its kernel maps no numba (LLVM) and no GDAL.
    page.locator(".skyrisk-risk-totals tr[data-total='total_per_fh'] td.skyrisk-totals-original").filter(
        has_text="e-").wait_for(state="attached", timeout=TIMEOUT)  # folded under "advanced" in the presenter's view
    kernel = next(p for p in server.kernel_processes() if f"kernel-{kernel_id}.json" in " ".join(p.cmdline()))
    libraries = {m.path for m in kernel.memory_maps()}
    assert not [p for p in libraries if "llvmlite" in p or "rasterio" in p or "libgdal" in p], sorted(libraries)

    page.close(run_before_unload=True)  # as a browser closing the tab: Voila's beforeunload beacon
    wait_until(lambda: not server.kernel_alive(kernel_id), 60, "the closed page's kernel is still there", server)

    log = server.full_log()
    assert "'_xsrf' argument missing" not in log
    assert f"Kernel shutdown: {kernel_id}" in log
    # The page's request shut it down, not the idle culler.
    assert not any("Culling" in line and kernel_id in line for line in log.splitlines()), log[-4000:]
    # The pool refills: at most the preheated kernels remain (none is the page's).
    wait_until(lambda: len(server.kernel_processes()) <= POOL, 60, "more kernels than the pool remain", server)


def test_a_plain_get_leaves_no_kernel_for_ever(server):
    with urllib.request.urlopen(server.url, timeout=TIMEOUT / 1000) as r:  # no browser: nobody connects
        html = r.read().decode("utf-8", "replace")
    kernel_id = page_kernel_id(html)
    assert server.kernel_alive(kernel_id)

    wait_until(lambda: not server.kernel_alive(kernel_id), CULL_IDLE + CULL_INTERVAL + 60,
               "the kernel of a page nobody opened is still there", server)
    assert any("Culling" in line and kernel_id in line for line in server.full_log().splitlines())
    wait_until(lambda: len(server.kernel_processes()) <= POOL, 60, "more kernels than the pool remain", server)
