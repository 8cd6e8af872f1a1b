"""Shared fixtures: the real data folder beside the project, seeded generators."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

PROJECT = Path(__file__).resolve().parents[1]
SHARED_DATA = PROJECT.parent / "shared" / "data"

# The data registry (skyrisk.datasets) reads ../shared/data, and never downloads into it: tests need
# no network. Set before any test (and the kernels and commands they start) looks for a data file.
if not os.environ.get("SKYRISK_DATA_DIR") and SHARED_DATA.is_dir():
    os.environ["SKYRISK_DATA_DIR"] = str(SHARED_DATA)


# The quick tier (``pytest --fast``, ``make test-fast``): the same tests less the slow, browser and
# notebook ones, with the first FAST_SEEDS seeds of each seeded parametrization and at most
# FAST_EXAMPLES hypothesis examples per test. ``make test`` runs them all, every seed and example.
FAST_SEEDS = 3
FAST_EXAMPLES = 25
FAST_SKIPS = ("slow", "browser", "notebook")


def pytest_addoption(parser):
    parser.addoption("--fast", action="store_true", default=False,
                     help=f"the quick tier: no test marked {', '.join(FAST_SKIPS)}; the first {FAST_SEEDS} seeds "
                          f"of each seeded test and at most {FAST_EXAMPLES} hypothesis examples per test")


def pytest_configure(config):
    config.addinivalue_line("markers", "small_oracle: small oracle cases, also run with NUMBA_DISABLE_JIT=1")
    if config.getoption("fast"):
        from hypothesis import settings

        settings.register_profile("fast", max_examples=FAST_EXAMPLES)
        settings.load_profile("fast")


def pytest_itemcollected(item):
    """A test that drives Chromium (pytest-playwright's ``page``) is a browser test, marked or not."""
    if "page" in getattr(item, "fixturenames", ()) and not item.get_closest_marker("browser"):
        item.add_marker(pytest.mark.browser)


def _fewer_examples(function, most: int) -> None:
    """Cap a hypothesis test's examples at ``most``, keeping its other settings (its own
    ``@settings(max_examples=...)`` outranks any profile, so the cap is set on the test itself)."""
    own = getattr(function, "_hypothesis_internal_use_settings", None)
    if own is not None and own.max_examples > most:
        from hypothesis import settings

        function._hypothesis_internal_use_settings = settings(own, max_examples=most)


def _seed(item):
    """The ``seed`` parameter of a parametrized test, or None."""
    callspec = getattr(item, "callspec", None)
    return callspec.params.get("seed") if callspec else None


@pytest.hookimpl(trylast=True)  # after -m and -k have deselected theirs
def pytest_collection_modifyitems(config, items):
    if not config.getoption("fast"):
        return
    seeds: dict[tuple, set[int]] = {}  # each seeded test function's seeds
    for item in items:
        if isinstance(seed := _seed(item), int):
            seeds.setdefault((item.path, item.originalname), set()).add(seed)
    first = {key: set(sorted(values)[:FAST_SEEDS]) for key, values in seeds.items()}
    kept, dropped = [], []
    for item in items:
        seed = _seed(item)
        if any(item.get_closest_marker(m) for m in FAST_SKIPS) or (
                isinstance(seed, int) and seed not in first[(item.path, item.originalname)]):
            dropped.append(item)
            continue
        if getattr(getattr(item, "obj", None), "is_hypothesis_test", False):
            _fewer_examples(item.obj, FAST_EXAMPLES)
        kept.append(item)
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = kept


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data, or skip with the reason when it is absent (a fresh clone elsewhere)."""
    if not SHARED_DATA.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI must have the real data beside the project, but {SHARED_DATA} is missing")
        pytest.skip(f"real data folder {SHARED_DATA} is absent (it sits beside the project in CI)")
    return SHARED_DATA


def random_grid(rng: np.random.Generator, max_cells: int = 12):
    """A small random grid: shape, origin, cell size and counts (some zero, some large)."""
    from skyrisk.population import PopulationGrid

    nrows, ncols = rng.integers(1, max_cells + 1, 2)
    d = float(rng.choice([1.0, 7.0, 13.0, 100.0]))
    x0 = float(rng.choice([0.0, rng.uniform(-1e3, 1e3), 565_000.0]))
    y0 = float(rng.choice([0.0, rng.uniform(-1e3, 1e3), 6_496_000.0]))
    people = rng.gamma(0.6, 20.0, (nrows, ncols)) * (rng.random((nrows, ncols)) > 0.2)
    return PopulationGrid(people, x0, y0, d, None)


def random_path(rng: np.random.Generator, grid, max_vertices: int = 8) -> np.ndarray:
    """Vertices mixing the hard cases: cell corners, grid-line runs, tiny and long segments."""
    xmin, ymin, xmax, ymax = grid.bounds
    d = grid.cell_size
    n = int(rng.integers(2, max_vertices + 1))
    pts = []
    for k in range(n):
        kind = rng.integers(0, 5)
        if kind == 0 or not pts:  # anywhere, including a little outside the grid
            p = [rng.uniform(xmin - 2 * d, xmax + 2 * d), rng.uniform(ymin - 2 * d, ymax + 2 * d)]
        elif kind == 1:  # exactly on a cell corner
            p = [xmin + d * rng.integers(0, grid.shape[1] + 1), ymax - d * rng.integers(0, grid.shape[0] + 1)]
        elif kind == 2:  # along a grid line from the previous vertex
            q = pts[-1]
            p = [q[0] + d * rng.integers(-4, 5), q[1]] if rng.random() < 0.5 else [q[0], q[1] + d * rng.integers(-4, 5)]
        elif kind == 3:  # very short
            q = pts[-1]
            p = [q[0] + rng.normal(0, 1e-6 * d), q[1] + rng.normal(0, 1e-6 * d)]
        else:  # very long, far beyond the grid
            q = pts[-1]
            ang = rng.uniform(0, 2 * np.pi)
            p = [q[0] + 30 * d * np.cos(ang), q[1] + 30 * d * np.sin(ang)]
        pts.append(p)
    return np.array(pts, dtype=float)


def random_r(rng: np.random.Generator, cell_size: float) -> float:
    """Impact half-widths from well below to well above the cell size."""
    return float(cell_size * rng.choice([0.05, 0.3, 0.5, 1.0, 1.7, 4.0]) * rng.uniform(0.8, 1.2))


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    """pytest-playwright launches Debian's Chromium headless, never a downloaded browser."""
    from .browser_support import CHROMIUM, CHROMIUM_ARGS

    return {**browser_type_launch_args, "executable_path": str(CHROMIUM), "headless": True, "args": CHROMIUM_ARGS}


@pytest.fixture(scope="module")
def small_city():
    """The dashboard tests' city: 50×50 cells of 13 m cut from the synthetic city (mapped, its hull
    takes ~0.1 s), with start and goal 20 m inside opposite corners, r = 40 m and σ = 3 cells."""
    from skyrisk.scenarios import Scenario, synthetic_city

    grid = synthetic_city(seed=0)
    xmin, ymin, _, _ = grid.bounds
    sub = grid.crop(xmin + 1300, ymin + 1300, xmin + 1950, ymin + 1950)
    b = sub.bounds
    return Scenario("small-city", "a 50×50 crop of the synthetic city", sub, (b[0] + 20, b[3] - 20),
                    (b[2] - 20, b[1] + 20), 40.0, 3 * sub.cell_size)
