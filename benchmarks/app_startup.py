"""First-render time of the Voila app in Debian's Chromium, with and without a preheated kernel.

    .venv/bin/python benchmarks/app_startup.py [--loads 5]

For each server configuration: start Voila on a free port, wait until it answers, then load the
page several times in a fresh headless Chromium context and time from navigation to the
population overlay being painted. The first load warms numba's caches and is reported apart.
Target (issue 5): first render ≤ 3 s after the server is up, numba caches warm.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import fmt_seconds, table  # noqa: E402

from skyrisk.dashboard.launch import copy_app_notebook  # noqa: E402
from tests.browser_support import CHROMIUM, CHROMIUM_ARGS, VoilaServer  # noqa: E402

CONFIGS = {
    "plain": [],
    "preheated kernel (make app)": ["--preheat_kernel=True", "--pool_size=1"],
}


def time_loads(url: str, loads: int) -> list[float]:
    from playwright.sync_api import sync_playwright

    out = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        for _ in range(loads):
            context = browser.new_context(viewport={"width": 1400, "height": 1200})
            page = context.new_page()
            t0 = time.perf_counter()
            page.goto(url, timeout=180_000)
            page.wait_for_selector(".leaflet-image-layer", timeout=180_000)
            out.append(time.perf_counter() - t0)
            context.close()
            time.sleep(2.0)  # let a preheated server refill its kernel pool
        browser.close()
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loads", type=int, default=5)
    args = parser.parse_args(argv)
    if not CHROMIUM.exists():
        sys.exit(f"{CHROMIUM} is absent: install Debian's chromium package")
    rows = []
    for name, extra in CONFIGS.items():
        with tempfile.TemporaryDirectory() as tmp:
            # the packaged notebook, copied out of the package's folder (as skyrisk app serves it)
            server = VoilaServer(copy_app_notebook(tmp), Path(tmp) / "voila.log",
                                 env={"SKYRISK_OFFLINE": "1"}, extra_args=extra)
            try:
                up = server.wait_ready()
                time.sleep(5.0 if extra else 0.0)  # the preheated kernel renders the notebook in advance
                times = time_loads(server.url, args.loads + 1)
            finally:
                server.stop()
        rows.append([name, fmt_seconds(up), fmt_seconds(times[0]), fmt_seconds(statistics.median(times[1:])),
                     fmt_seconds(min(times[1:]))])
    print(table(["server", "up after", "first load", f"median of next {args.loads}", "best"], rows))


if __name__ == "__main__":
    main()
