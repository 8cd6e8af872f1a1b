"""Timing helpers shared by the benchmark scripts: medians of repeated runs, a plain table."""

from __future__ import annotations

import contextlib
import statistics
import subprocess
import tempfile
import time
from pathlib import Path


def median_seconds(fn, repeat: int = 7, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeat`` runs after ``warmup`` untimed runs [s]."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def table(header: list[str], rows: list[list]) -> str:
    """A GitHub-markdown table, so the output pastes into docs/benchmarks.md as it is."""
    cells = [header] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(header))]
    line = lambda r: "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |"  # noqa: E731
    return "\n".join([line(cells[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(r) for r in cells[1:]])


def fmt_seconds(s: float) -> str:
    if s >= 1.0:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.1f} ms"
    return f"{s * 1e6:.0f} µs"


@contextlib.contextmanager
def revision_on_path(revision: str):
    """A folder to put on ``PYTHONPATH`` so that ``import skyrisk`` imports the package as it was
    at git ``revision``: a temporary ``git worktree`` of it, its ``core/`` linked as ``skyrisk``
    (the installed package is this checkout's; a ``PYTHONPATH`` entry comes first). Yields None
    when git or the revision is missing; the worktree is removed afterwards."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory(prefix=f"skyrisk-{revision}-") as tmp:
        tree = Path(tmp) / "tree"
        try:
            subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(tree), revision], check=True,
                           capture_output=True)
        except (OSError, subprocess.CalledProcessError):
            yield None
            return
        try:
            (Path(tmp) / "path").mkdir()
            (Path(tmp) / "path" / "skyrisk").symlink_to(tree / "core", target_is_directory=True)
            yield Path(tmp) / "path"
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(tree)], capture_output=True,
                           check=False)
