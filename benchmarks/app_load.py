"""A class opening the app at once: seconds to the map for 5 and 10 simultaneous pages, kernels left, kernel memory.

    .venv/bin/python benchmarks/app_load.py [--pages 1 5 10] [--pool 1] [--fill-delay 10] [--worker 1]
        [--timeout 180] [--linger 60]

Starts ``make app`` itself on a free port (the Makefile's flags: preheated pool of ``--pool``
kernels refilled ``--fill-delay`` s after one is taken, kernel culling), waits until every pooled
kernel has run the notebook (their processes idle), then for each count N opens N pages at once in Debian's headless Chromium, one browser context
(one user) each, and times from navigation to the map (``.skyrisk-map .leaflet-container``)
being visible; the RSS of the pages' kernels (and of the compute worker, with ``--worker 1``,
make app's default) is read once every page shows its map and its path's risk (the first
render's last result). Then it
closes the pages as a user closes tabs (the page's beforeunload handler runs) and counts the
server's kernel processes ``--linger`` seconds later (the preheated ones included). The first
row (1 page) is the first render on a fresh server. Kernel memory is given as RSS (what the
target names; it includes the shared libraries' pages, mapped from the same files by every
kernel) and USS (what the kernel alone holds: what one more page costs the machine).
Targets (issue 12): 5 pages show the map within 20 s on a 2-core machine, 10 within 60 s; a
minute after the pages close at most the preheated kernels remain; a kernel's RSS after its
first render ≤ 250 MiB.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import fmt_seconds, table  # noqa: E402

from tests.browser_support import CHROMIUM, CHROMIUM_ARGS, MakeAppServer  # noqa: E402

MAP = ".skyrisk-map .leaflet-container"
RISK = ".skyrisk-risk-totals tr[data-total='total_per_fh'] td.skyrisk-totals-original"
MIB = 2**20


async def open_pages(browser, url: str, n: int, timeout_s: float):
    """Open ``n`` pages at once; per page the seconds to the map (None: not within the timeout)."""
    contexts = [await browser.new_context(viewport={"width": 1400, "height": 1200}) for _ in range(n)]
    pages = [await c.new_page() for c in contexts]

    async def one(page):
        t0 = time.perf_counter()
        stage = "page"
        try:
            await page.goto(url, timeout=timeout_s * 1000)
            stage = "map"
            await page.locator(MAP).wait_for(timeout=max(1.0, timeout_s - (time.perf_counter() - t0)) * 1000)
            seconds = time.perf_counter() - t0
            stage = "risk"  # the first render is done when the path's risk is shown too
            await page.locator(RISK).filter(has_text="e-").wait_for(
                timeout=max(1.0, timeout_s - (time.perf_counter() - t0)) * 1000)
        except Exception as e:  # noqa: BLE001 - a page that never shows the map counts as not loaded
            print(f"a page did not show the {stage} ({stage} after {time.perf_counter() - t0:.0f} s: "
                  f"{type(e).__name__}); its text: {(await page.inner_text('body'))[:200]!r}", file=sys.stderr)
            return None
        return seconds

    times = await asyncio.gather(*(one(p) for p in pages))
    kernel_ids = []
    for page in pages:
        try:
            m = re.search(r'"kernelId":\s*"([0-9a-f-]{36})"', await page.content())
            kernel_ids.append(m.group(1) if m else None)
        except Exception:  # noqa: BLE001
            kernel_ids.append(None)
    return contexts, pages, list(times), kernel_ids


def worker_memory_mib(server: MakeAppServer) -> tuple[float, float] | None:
    """RSS and USS [MiB] of make app's compute worker (one for every page), or None without one."""
    import psutil

    try:
        children = psutil.Process(server.proc.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return None
    for child in children:
        try:
            if "skyrisk.dashboard.worker" in " ".join(child.cmdline()):
                info = child.memory_full_info()
                return info.rss / MIB, info.uss / MIB
        except psutil.Error:
            pass
    return None


def kernel_memory_mib(server: MakeAppServer, kernel_ids) -> tuple[list[float], list[float]]:
    """RSS and USS [MiB] of the pages' kernels.

    RSS counts the shared libraries' pages that every kernel maps from the same files (numba's LLVM,
    pyarrow, scipy, ...); USS only the memory that the kernel alone holds, which is what each more
    kernel adds to the machine's use.
    """
    rss, uss = [], []
    for proc in server.kernel_processes():
        try:
            cmd = " ".join(proc.cmdline())
            if any(k and f"kernel-{k}.json" in cmd for k in kernel_ids):
                info = proc.memory_full_info()
                rss.append(info.rss / MIB)
                uss.append(info.uss / MIB)
        except Exception:  # noqa: BLE001 - a kernel may end meanwhile
            pass
    return rss, uss


async def run(server: MakeAppServer, counts, timeout_s: float, linger_s: float, pool: int):
    from playwright.async_api import async_playwright

    rows = []
    async with async_playwright() as p:
        browser = await p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        for n in counts:
            contexts, pages, times, kernel_ids = await open_pages(browser, server.url, n, timeout_s)
            rss, uss = kernel_memory_mib(server, kernel_ids)
            worker = worker_memory_mib(server)
            for page in pages:
                await page.close(run_before_unload=True)  # as closing the tab: Voila's shutdown beacon
            await asyncio.sleep(linger_s)
            left = len(server.kernel_processes())
            for c in contexts:
                await c.close()
            ok = [t for t in times if t is not None]
            rows.append([n, fmt_seconds(statistics.median(ok)) if ok else "–", fmt_seconds(max(ok)) if ok else "–",
                         n - len(ok), f"{left} (pool {pool})",
                         f"{statistics.median(rss):.0f} (max {max(rss):.0f})" if rss else "–",
                         f"{statistics.median(uss):.0f} (max {max(uss):.0f})" if uss else "–",
                         "–" if worker is None else f"{worker[0]:.0f} / {worker[1]:.0f}"])
            print(f"{n} pages: {[None if t is None else round(t, 1) for t in times]}, kernels left {left}, "
                  f"RSS MiB {[round(r) for r in rss]}, USS MiB {[round(u) for u in uss]}", file=sys.stderr)
        await browser.close()
    return rows


def wait_pool_warm(server: MakeAppServer, pool: int, timeout_s: float = 900.0) -> float:
    """Seconds until ``pool`` kernel processes exist and all are idle (< 2 % of a core over two
    one-second samples): the preheated kernels have run the notebook. Voila's "pool is filled"
    line comes when the kernels are started, before they have run it."""
    t0 = time.monotonic()
    quiet = 0
    while quiet < 2:
        if time.monotonic() - t0 > timeout_s:
            raise RuntimeError(f"the {pool} pooled kernels did not become idle within {timeout_s:.0f} s")
        procs = server.kernel_processes()
        for proc in procs:
            try:
                proc.cpu_percent(None)
            except Exception:  # noqa: BLE001 - a kernel may end meanwhile
                pass
        time.sleep(1.0)
        busy = 0.0
        for proc in procs:
            try:
                busy = max(busy, proc.cpu_percent(None))
            except Exception:  # noqa: BLE001
                pass
        quiet = quiet + 1 if len(procs) >= pool and busy < 2.0 else 0
    return time.monotonic() - t0


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pages", type=int, nargs="+", default=[1, 5, 10])
    parser.add_argument("--timeout", type=float, default=180.0, help="seconds a page may take to show the map")
    parser.add_argument("--linger", type=float, default=60.0, help="seconds after closing before kernels are counted")
    parser.add_argument("--pool", type=int, default=1, help="make app's POOL")
    parser.add_argument("--fill-delay", type=float, default=10.0, help="make app's FILL_DELAY [s]")
    parser.add_argument("--worker", type=int, choices=(0, 1), default=1,
                        help="make app's WORKER: 1 (default) the numerics in one compute worker, 0 in each kernel")
    parser.add_argument("--log", type=Path, help="keep the server's log there")
    args = parser.parse_args(argv)
    if not CHROMIUM.exists():
        sys.exit(f"{CHROMIUM} is absent: install Debian's chromium package")
    with tempfile.TemporaryDirectory() as tmp:
        server = MakeAppServer(args.log or Path(tmp) / "make-app.log", env={"SKYRISK_OFFLINE": "1"},
                               make_vars={"POOL": args.pool, "FILL_DELAY": args.fill_delay,
                                          "WORKER": args.worker})
        try:
            server.wait_ready()
            server.wait_pool()
            warm = wait_pool_warm(server, args.pool)
            rows = asyncio.run(run(server, args.pages, args.timeout, args.linger, args.pool))
        finally:
            server.stop()
    print(f"make app (POOL={args.pool}, FILL_DELAY={args.fill_delay:g}, WORKER={args.worker}), "
          f"{os.cpu_count()} cores; the pool ran the "
          f"notebook in {warm:.0f} s; pages opened at once, one browser context each")
    print(table(["pages", "median to map", "max to map", f"not loaded in {args.timeout:.0f} s",
                 f"kernels {args.linger:.0f} s after closing", "kernel RSS MiB after first render",
                 "kernel USS MiB (its own)", "worker RSS / USS MiB"], rows))


if __name__ == "__main__":
    main()
