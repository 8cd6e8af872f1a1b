"""Scenario build benchmark: how long each embedded scenario takes to build, and to fetch cached.

    .venv/bin/python benchmarks/scenario_load.py [--repeat N]

Prints one markdown table. "build" is the median wall time of ``get_scenario(name)`` with the
scenario caches cleared before each run (imports and numba compilation are warmed by one
untimed build first); "cached" is the median of fetching it again from the cache. SCB scenarios
are listed as unavailable when their grid file is absent from ../shared/data. Target on the
2-core reference machine: the synthetic city (the dashboard's default scenario) builds in ≤ 1 s.
This used to be a wall-clock assertion in tests/test_scenario.py; timing belongs here, where a
busy machine makes a slow number, not a failed test.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, median_seconds, table  # noqa: E402

import skyrisk.scenarios.registry as sc  # noqa: E402

TARGETS = {"synthetic-city": 1.0}
"""Build-time targets [s] by scenario name."""


def _clear_caches() -> None:
    """Forget every cached scenario (the lru_caches of skyrisk.scenarios.registry and of its builders)."""
    import skyrisk.scenarios.helsinki

    for module in (sc, skyrisk.scenarios.helsinki):
        for value in vars(module).values():
            if callable(getattr(value, "cache_clear", None)):
                value.cache_clear()


def _build(name: str):
    _clear_caches()
    return sc.get_scenario(name)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed builds per scenario (default 3)")
    args = parser.parse_args(argv)

    rows = []
    for name in sc.SCENARIOS:
        try:
            built = _build(name)  # warms imports, numba caches and files read by the builder
        except ValueError as exc:
            rows.append([name, "—", "—", "—", "—", f"unavailable: {str(exc)[:60]}"])
            continue
        build = median_seconds(lambda: _build(name), repeat=args.repeat, warmup=0)
        sc.get_scenario(name)
        cached = median_seconds(lambda: sc.get_scenario(name), repeat=101, warmup=1)
        target = TARGETS.get(name)
        verdict = "—" if target is None else f"≤ {fmt_seconds(target)}: {'met' if build <= target else 'NOT met'}"
        shape = "×".join(map(str, built.grid.shape))
        rows.append([name, f"{shape} of {built.grid.cell_size:g} m", fmt_seconds(build), fmt_seconds(cached),
                     verdict, ""])
    print(table(["scenario", "grid", f"build (median of {args.repeat})", "cached", "target", "note"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
