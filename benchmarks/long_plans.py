"""Long plans benchmark (issue 23): ``assess`` on recorded-track-sized plans, beside the code before.

    .venv/bin/python benchmarks/long_plans.py

A wiggly plan of 1,000 / 5,000 / 20,000 / 100,000 segments of a few metres (three sweeps across
the synthetic city with 5 m of noise on every vertex, 60 m above ground, 10 m/s) over all its
layers: people grid, functional zones, roads, an airport and a TFR. Each size is assessed in a
child process, warm (the kernels loaded and compiled by one assessment of a small plan first),
by this tree's code and by the baseline commit :data:`BASELINE` (the one-segment-at-a-time
code), checked out with ``git worktree add`` into a temporary folder and imported from there
(``PYTHONPATH``), the two interleaved, median of :data:`REPEAT` runs each; the worktree is
removed at the end. The baseline is run once where one run would take more than
:data:`CAP_SECONDS` (its time per segment is flat, so once is enough), and not at all where it
would exceed the cap several times over (the cell then says ``not run``). The baseline's model
is older (the mitred joints and the time weights came later), so its numbers differ; the numbers
are checked instead against :data:`PREVIOUS`, the last commit of the one-segment-at-a-time code
with today's model: on the sizes up to :data:`CHECK_UP_TO`, every segment's ``total_per_flight``
must agree to 1e-12 relative (``tests/test_long_plans.py`` checks every column).

Then the wall time of a whole ``skyrisk assess`` process on a 20,000-segment plan file (the
import, the scenario, reading the plan, the assessment and the printed table). Target on the
2-core reference machine: ≤ 5 s, with the cost per segment flat from 1,000 to 100,000.
``SKYRISK_BENCH_SIZES=1000,5000`` shortens the table.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, table

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "969f786"
"""The commit whose timing the issue quotes (the one-segment-at-a-time code, an older model)."""
PREVIOUS = "7c8ffa4"
"""The last commit before the batched assessment, with today's model: the numbers to keep."""
CHECK_UP_TO = 5000
SIZES = [int(n) for n in os.environ.get("SKYRISK_BENCH_SIZES", "1000,5000,20000,100000").split(",")]
REPEAT = 3
CAP_SECONDS = 60.0
"""Longest expected baseline run repeated REPEAT times; longer ones run once."""
SKIP_SECONDS = 600.0
"""Expected baseline runs longer than this are not run."""

CHILD = r'''
import json, sys, time
import numpy as np
from skyrisk.scenarios.registry import get_scenario
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.assessment.risk import assess

def plan_of(s, n):
    x0, y0, x1, y1 = s.grid.bounds
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, n + 1)
    xy = np.column_stack([x0 + 300 + (x1 - x0 - 600) * (0.5 + 0.45 * np.sin(6.28 * 3 * t)),
                          y0 + 300 + (y1 - y0 - 600) * t]) + rng.normal(0, 5, (n + 1, 2))
    return FlightPlan.from_vertices(xy, s.grid.crs, 60.0, 10.0)

s = get_scenario("synthetic-city")
try:
    from skyrisk.assessment.model import RiskModel  # noqa: F401  (the scenario-first interface)
    run = lambda plan: assess(plan, s.vehicle, s)
except ImportError:  # the baseline: layers as keywords
    run = lambda plan: assess(plan, s.vehicle, **s.assess_layers())
run(plan_of(s, 50))  # load and compile the kernels
plan = plan_of(s, int(sys.argv[1]))
t = time.perf_counter()
tab = run(plan)
print(json.dumps({"seconds": time.perf_counter() - t, "total": float(tab["total_per_flight"].sum()),
                  "per_flight": tab["total_per_flight"].tolist() if len(sys.argv) > 2 else None}))
'''


def _child(code_root: Path, n: int, script: Path, rows: bool = False) -> dict:
    """One timed assessment by the code at ``code_root``: this checkout's through its editable
    install, a revision from before the package was named skyrisk (its ``core/`` was the package
    ``core``) from ``PYTHONPATH`` with the child's imports spelled ``core``."""
    env = dict(os.environ)
    if "package-dir" not in (code_root / "pyproject.toml").read_text():
        env["PYTHONPATH"] = str(code_root)
        script = script.with_name("child_core.py")
        script.write_text(CHILD.replace("from skyrisk.", "from core."))  # the package's name before the rename
    out = subprocess.run([sys.executable, str(script), str(n), *(["rows"] if rows else [])], env=env,
                         cwd=script.parent, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _whole_process(n: int, folder: Path) -> float:
    """Wall time [s] of ``skyrisk assess`` on an n-segment plan file, median of REPEAT."""
    script = folder / "write_plan.py"
    script.write_text(CHILD.split("s = get_scenario")[0] + (
        "s = get_scenario('synthetic-city')\n"
        f"plan_of(s, {n}).write({str(folder / 'plan.geojson')!r})\n"))
    subprocess.run([sys.executable, str(script)], cwd=folder, check=True)
    skyrisk = Path(sys.executable).with_name("skyrisk")
    times = []
    for _ in range(REPEAT):
        t = time.perf_counter()
        subprocess.run([str(skyrisk), "assess", "--plan", str(folder / "plan.geojson"), "--scenario",
                        "synthetic-city", "--max-points", str(n + 1)], cwd=folder, check=True,
                       stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="skyrisk-long-plans-") as tmp:
        folder = Path(tmp)
        base, previous = folder / "base", folder / "previous"
        for where, commit in ((base, BASELINE), (previous, PREVIOUS)):
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), commit], check=True,
                           capture_output=True)
        try:
            script = folder / "child.py"
            script.write_text(CHILD)
            rows, per_segment = [], None
            for n in SIZES:
                ours, theirs = [], []
                expected = None if per_segment is None else per_segment * n
                runs = 0 if expected is not None and expected > SKIP_SECONDS else (
                    1 if expected is not None and expected > CAP_SECONDS else REPEAT)
                for k in range(REPEAT):  # interleaved
                    ours.append(_child(ROOT, n, script))
                    if k < runs:
                        theirs.append(_child(base, n, script))
                now = statistics.median(r["seconds"] for r in ours)
                same = ""
                if n <= CHECK_UP_TO:
                    a = np.array(_child(ROOT, n, script, rows=True)["per_flight"])
                    b = np.array(_child(previous, n, script, rows=True)["per_flight"])
                    worst = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))
                    if worst > 1e-12:
                        raise SystemExit(f"{n} segments: total_per_flight differs from {PREVIOUS} by {worst:.1e}")
                    same = f"{worst:.0e}"
                if theirs:
                    then = statistics.median(r["seconds"] for r in theirs)
                    per_segment = then / n
                    cell, speedup = fmt_seconds(then) + ("" if len(theirs) == REPEAT else " (1 run)"), f"{then / now:.0f}×"
                else:
                    cell, speedup = "not run", ""
                rows.append([f"{n:,}", fmt_seconds(now), f"{now / n * 1e6:.0f} µs", cell, speedup, same])
                print(f"{n:,} segments: {fmt_seconds(now)} here, {cell} at {BASELINE}", file=sys.stderr)
            print(f"assess, warm, synthetic city with every layer (median of {REPEAT}, this tree vs {BASELINE})\n")
            print(table(["segments", "this code", "per segment", f"baseline {BASELINE}", "speed-up",
                         f"max rel. diff. vs {PREVIOUS}"], rows))
        finally:
            for where in (base, previous):
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(where)], check=True,
                               capture_output=True)
        n = 20_000
        whole = _whole_process(n, folder)
        print(f"\nwhole `skyrisk assess` process, {n:,}-segment plan file: {fmt_seconds(whole)} "
              f"(median of {REPEAT}; target ≤ 5 s)")


if __name__ == "__main__":
    main()
