"""Replan benchmark: the dashboard's "replan" button on the default scenario, both methods (issue 12).

    .venv/bin/python benchmarks/replan.py [--repeat 3] [--baseline [REV]] [--hull] [--no-patience] [--profile]

What it times is what pressing "replan" does: :class:`skyrisk.dashboard.state.AppState` on
:func:`skyrisk.scenarios.registry.default_scenario` (the path is the scenario's start → goal straight line,
its vehicle, altitude 50 m, the threshold :data:`skyrisk.assessment.risk.DEFAULT_THRESHOLD_PER_FH`, σ the
scenario's), ``replan_method`` set, then :meth:`AppState.replan` and :meth:`AppState.wait_replan`
— the background job calls :func:`skyrisk.assessment.obstacles.replan_obstacles` or
:func:`skyrisk.assessment.pareto_replan.replan_pareto` with the scenario's layers exactly as the dashboard does.

Rows:

* ``obstacles`` and ``pareto`` through the dashboard. ``pareto`` is timed *cold* (the
  replanning's raster and G_σ cache cleared before each press: the first press of a session)
  and *warm* (pressed again with the same inputs: the cache hit).
* ``obstacles (patience off)`` with ``--no-patience``: the obstacle method without its patience
  rule (:class:`skyrisk.assessment.obstacles.ObstacleStrategy` ``(patience=None)`` through
  :func:`skyrisk.assessment.replan_driver.replan`), once: up to ``max_iterations`` (10), as before
  the rule; the ``obstacles`` row stops after 2 iterations that improve neither the largest
  segment risk nor the risk over the threshold, with the best plan.
* ``pareto (hull)`` with ``--hull``: the whole lower hull walked in increasing length
  (``search="hull"``), once (it re-assesses up to every hull route).
* ``… (before)`` with ``--baseline [REV]``: the same calls on ``core/replan.py`` of git revision
  REV (default :data:`BASELINE_REV`, the commit before the budget search; ``git show
  REV:core/replan.py``, loaded beside the working one), once each.

Columns: converged, segments over the threshold before → after (of how many), the iterations,
the replanned length, the wall time and the process's CPU time (medians of ``--repeat``, with their range;
CPU time is less disturbed by other work on a shared machine), and then, from one cProfile run of each
method, where the time goes (cumulative seconds of the main stages; under the profiler, so
somewhat inflated). The machine is shared: compare rows of one run, not runs.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib.util
import os
import pstats
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import table  # noqa: E402

import skyrisk.assessment as replan_module  # noqa: E402
import skyrisk.assessment.pareto_replan as pareto_replan  # noqa: E402
from skyrisk.dashboard.ops import risk_layers  # noqa: E402
from skyrisk.dashboard.state import AppState  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

STAGES = (
    ("risk raster", "raster.py", "risk_raster"),
    ("vehicle raster", "pareto_replan.py", "vehicle_raster"),
    ("G_σ build", "graph.py", "build_graph"),
    ("G_σ no-fly", "graph.py", "with_no_fly"),
    ("hull", "pareto.py", "lower_hull"),
    ("searches", "pareto_replan.py", "_budget_path"),
    ("shortest", "pareto.py", "shortest_route"),
    ("smoothing", "smoothing.py", "smooth_route"),
    ("assess", "risk.py", "assess"),
)


BASELINE_REV = "e0a6ddc^"
"""The core/replan.py before the budget search (the commit before it): the "before" rows."""


def head_module(rev: str = BASELINE_REV):
    """core/replan.py at git revision ``rev`` as module ``skyrisk._replan_head`` (None outside git)."""
    try:
        text = subprocess.run(["git", "show", f"{rev}:core/replan.py"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    text = re.sub(r"\b(from|import) core\b", r"\1 skyrisk", text)  # the package's name before the rename
    path = Path(tempfile.mkdtemp()) / "_replan_head.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("skyrisk._replan_head", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["skyrisk._replan_head"] = module
    try:
        spec.loader.exec_module(module)
    except ImportError:  # revisions before core's subpackages import the flat modules of their time
        return None
    return module


def clear_cache():
    for name in ("_RASTERS", "_GRAPHS"):
        cache = getattr(pareto_replan, name, None)
        if cache is not None:
            cache.clear()


def press(state: AppState, method: str):
    """Press "replan" with ``method``; (wall seconds, result or None, message, CPU seconds)."""
    state.replan_method = method
    t, c = time.perf_counter(), time.process_time()
    thread = state.replan()
    if thread is None:
        raise RuntimeError(f"replan did not start: {state.message}")
    state.wait_replan()
    return time.perf_counter() - t, state.replan_result, state.message, time.process_time() - c


def direct(module, state: AppState, method: str, **extra):
    """The dashboard's call, made directly on ``module`` (skyrisk.assessment or its baseline version)."""
    plan, _ = state.risk_plan()
    sc = state.scenario
    fn = module.replan_obstacles if method == "obstacles" else module.replan_pareto
    t, c = time.perf_counter(), time.process_time()
    try:
        result = fn(plan, state.vehicle, state.threshold, sc.grid, **risk_layers(sc, state.zones_preset),
                    wind_speed=state.wind_speed, wind_from=state.wind_from, altitude=state.altitude,
                    speed=state.cruise_speed(), sigma=state.sigma,
                    assess_options={"critical_area_model": state.critical_area_model}, **extra)
        return time.perf_counter() - t, result, "", time.process_time() - c
    except Exception as exc:  # noqa: BLE001 — reported in the table
        return time.perf_counter() - t, None, f"{type(exc).__name__}: {exc}", time.process_time() - c


def without_patience(state: AppState):
    """The dashboard's obstacle replanning without the patience rule, through the driver."""
    from skyrisk.assessment import Layers, RiskModel
    from skyrisk.assessment.obstacles import ObstacleStrategy
    from skyrisk.assessment.replan_driver import replan
    from skyrisk.assessment.replanning import ReplanConditions

    plan, _ = state.risk_plan()
    sc = state.scenario
    layers = Layers(sc.grid, **risk_layers(sc, state.zones_preset))
    conditions = ReplanConditions(wind_speed=state.wind_speed, wind_from=state.wind_from, altitude=state.altitude,
                                  speed=state.cruise_speed(), sigma=state.sigma)
    t, c = time.perf_counter(), time.process_time()
    result = replan(plan, state.vehicle, layers, method=ObstacleStrategy(patience=None), threshold=state.threshold,
                    model=RiskModel(critical_area_model=state.critical_area_model), conditions=conditions)
    return time.perf_counter() - t, result, "", time.process_time() - c


def profile(fn) -> dict:
    """Cumulative seconds of each of STAGES in one cProfile run of ``fn()``, and the total."""
    prof = cProfile.Profile()
    t = time.perf_counter()
    prof.enable()
    try:
        fn()
    finally:
        prof.disable()
    total = time.perf_counter() - t
    stats = pstats.Stats(prof).stats
    out = {}
    for label, filename, func in STAGES:
        # Only the outermost calls: cumulative time of the function as called from elsewhere.
        cum = 0.0
        for (path, _, name), (_, _, _, ct, callers) in stats.items():
            if name == func and path.endswith(filename):
                cum += sum(v[3] for (cp, _, cn), v in callers.items() if not (cn == func and cp.endswith(filename)))
        out[label] = cum
    out["total"] = total
    return out


def row(label, seconds, cpu, result, message, before):
    if result is None:
        return [label, "error", f"{before} → –", "–", "–", seconds, cpu, message[:90]]
    t = result.totals
    return [label, "yes" if result.converged else "no", f"{before} → {t['segments_over_threshold']} of {t['n_segments']}",
            str(result.iterations), f"{t['length_m'] / 1000:.2f} km", seconds, cpu, result.reason[:90]]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="presses per method for the median (default 3)")
    ap.add_argument("--baseline", nargs="?", const=BASELINE_REV, default=None, metavar="REV",
                    help=f"also run core/replan.py of git revision REV (default {BASELINE_REV}, before the budget "
                         "search) once each")
    ap.add_argument("--hull", action="store_true", help="also run replan_pareto(search='hull') once")
    ap.add_argument("--profile", action="store_true", help="also print the cProfile breakdown per method")
    ap.add_argument("--no-patience", action="store_true",
                    help="also run the obstacle method without its patience rule once")
    args = ap.parse_args(argv)

    t = time.perf_counter()
    state = AppState()
    state.wait_risk(120)
    print(f"dashboard state: {time.perf_counter() - t:.2f} s; scenario {state.scenario.name}, vehicle "
          f"{state.vehicle}, altitude {state.altitude:g} m, σ {state.sigma:g} m, threshold {state.threshold:g} "
          f"per flight hour, path {len(state.path)} vertices")
    original = state.risk_table
    before = f"{int(original['over_threshold'].sum())} of {len(original)}"

    rows = []
    fmt = lambda xs: f"{statistics.median(xs):.2f} s" + (f" ({min(xs):.2f}–{max(xs):.2f})" if len(xs) > 1 else "")  # noqa: E731
    timings = {}
    for method, cold in (("obstacles", False), ("pareto", True), ("pareto", False)):
        label = method if method == "obstacles" else f"pareto ({'cold' if cold else 'warm'})"
        secs, cpus = [], []
        result = message = None
        if method == "pareto" and not cold:
            press(state, "pareto")  # warm the cache
        for _ in range(args.repeat):
            if cold:
                clear_cache()
            s, result, message, c = press(state, method)
            secs.append(s)
            cpus.append(c)
        timings[label] = secs
        rows.append(row(label, fmt(secs), fmt(cpus), result, message, before))
    if args.no_patience:
        s, result, message, c = without_patience(state)
        rows.append(row("obstacles (patience off)", fmt([s]), fmt([c]), result, message, before))
    if args.hull:
        clear_cache()
        s, result, message, c = direct(replan_module, state, "pareto", search="hull")
        rows.append(row("pareto (hull)", fmt([s]), fmt([c]), result, message, before))
    if args.baseline:
        head = head_module(args.baseline)
        if head is None:
            print("(baseline skipped: no such git revision, or one from before core's subpackages)")
        else:
            for method in ("obstacles", "pareto"):
                s, result, message, c = direct(head, state, method)
                rows.append(row(f"{method} (before)", fmt([s]), fmt([c]), result, message, before))
    print()
    print(table(["method", "converged", "segments over", "iterations", "length", "wall s (median, range)", "CPU s",
                 "reason"], rows))

    if args.profile:
        prof_rows = []
        cases = [("obstacles", lambda: direct(replan_module, state, "obstacles")),
                 ("pareto (cold)", lambda: (clear_cache(), direct(replan_module, state, "pareto"))),
                 ("pareto (warm)", lambda: direct(replan_module, state, "pareto"))]
        if args.hull:
            cases.append(("pareto (hull)", lambda: (clear_cache(), direct(replan_module, state, "pareto",
                                                                          search="hull"))))
        for label, fn in cases:
            p = profile(fn)
            prof_rows.append([label, f"{p['total']:.2f}"] + [f"{p[k]:.2f}" for k, _, _ in STAGES])
        print()
        print("Where the time goes (cProfile, cumulative seconds; stages nest: smoothing and the searches")
        print("are inside no other stage, assess includes every re-assessment and the initial one):")
        print(table(["method", "total"] + [k for k, _, _ in STAGES], prof_rows))


if __name__ == "__main__":
    main()
