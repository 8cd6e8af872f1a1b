"""A wheel that works: built from the sources, installed into a fresh virtual environment outside
the checkout, and run from a temporary folder, without the network.

The wheel is built with ``pip wheel --no-deps --no-build-isolation`` (the build backend comes from
.venv) from a copy of the sources, so the checkout gets no ``build/`` folder. It is installed with
``--no-deps --no-index`` into a venv in a temporary folder whose only way to the dependencies is
a ``.pth`` line naming .venv's site-packages: a ``.pth`` file inside a folder named that way is not
run, so the checkout's editable install (an import hook in .venv) is not visible there, and the
commands run the wheel's code. Voila's page templates and the widgets' front ends are found through
``JUPYTER_PATH`` (.venv's share/jupyter), as for any environment whose packages live elsewhere.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import sysconfig
import time
import urllib.error
import urllib.request
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"
SOURCES = ("core", "dashboard", "pyproject.toml", "README.md")
PAGE_GUARD_S = 900  # a hang guard for the first page (kernel start, numba on a cold cache), not a speed check


def _run(cmd, **kwargs) -> subprocess.CompletedProcess:
    run = subprocess.run(cmd, check=False, capture_output=True, text=True, **kwargs)
    assert run.returncode == 0, f"{cmd} exited {run.returncode}:\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    return run


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.pyc"))
        else:
            shutil.copy(ROOT / name, src / name)
    out = tmp_path_factory.mktemp("dist")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "--quiet",
          "--wheel-dir", str(out), str(src)], cwd=out)
    (path,) = out.glob("skyrisk-*.whl")
    return path


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> dict:
    """A fresh venv with the wheel installed; ``python``, ``bin``, ``env`` (for commands), ``cwd``."""
    home = tmp_path_factory.mktemp("venv")
    assert ROOT not in home.parents
    _run([sys.executable, "-m", "venv", "--without-pip", str(home)])
    python = home / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "--quiet",
          str(wheel)])
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (site / "skyrisk_test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    cwd = tmp_path_factory.mktemp("cwd")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "SKYRISK_DATA_DIR", "VIRTUAL_ENV")}
    env.update(PATH=f"{home / 'bin'}{os.pathsep}{env.get('PATH', '')}", XDG_CACHE_HOME=str(cwd / "cache"),
               JUPYTER_PATH=str(Path(sys.prefix) / "share" / "jupyter"), NUMBA_CACHE_DIR=str(cwd / "numba"),
               SKYRISK_OFFLINE="1")
    return {"python": python, "bin": home / "bin", "env": env, "cwd": cwd}


def skyrisk(venv, *args, env=None) -> subprocess.CompletedProcess:
    return _run([str(venv["bin"] / "skyrisk"), *args], cwd=venv["cwd"], env=env or venv["env"])


def test_the_wheel_holds_one_package_and_the_app_notebook(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops == {"skyrisk"}, tops
    assert not [n for n in names if n.startswith(("core/", "dashboard/"))]
    assert {"skyrisk/dashboard/app.ipynb", "skyrisk/datasets.py", "skyrisk/dashboard/launch.py",
            "skyrisk/cli.py"} <= set(names)


def test_the_venv_runs_the_wheel_not_the_checkout(venv):
    code = ("import importlib.util, json, skyrisk, skyrisk.dashboard; "
            "print(json.dumps([skyrisk.__file__, skyrisk.dashboard.__file__, "
            "importlib.util.find_spec('core') is None, importlib.util.find_spec('dashboard') is None]))")
    pkg, dash, no_core, no_dashboard = json.loads(_run([str(venv["python"]), "-c", code], cwd=venv["cwd"],
                                                       env=venv["env"]).stdout)
    home = venv["python"].parent.parent
    assert Path(pkg).is_relative_to(home) and Path(dash).is_relative_to(home)
    assert no_core and no_dashboard


def test_scenarios_lists_without_data_and_downloads_nothing(venv):
    run = skyrisk(venv, "scenarios", "--json")
    rows = {r["name"]: r for r in json.loads(run.stdout)["scenarios"]}
    assert rows["synthetic-city"]["available"] and not rows["norrkoping"]["available"]
    assert "SKYRISK_DATA_DIR" in rows["norrkoping"]["description"]
    assert not (venv["cwd"] / "cache" / "skyrisk").exists()
    assert "synthetic-city" in skyrisk(venv, "scenarios").stdout


def test_pareto_on_the_synthetic_city(venv):
    obj = json.loads(skyrisk(venv, "pareto", "--scenario", "synthetic-city", "--json").stdout)
    assert obj["routes"] and all(r["length_m"] > 0 for r in obj["routes"])


def test_norrkoping_through_skyrisk_data_dir(venv):
    if not (SHARED_DATA / "norrkoping_scb_100m.geojson").is_file():
        pytest.skip(f"the real data folder {SHARED_DATA} (with norrkoping_scb_100m.geojson) is absent")
    env = venv["env"] | {"SKYRISK_DATA_DIR": str(SHARED_DATA)}
    rows = {r["name"]: r for r in json.loads(skyrisk(venv, "scenarios", "--json", env=env).stdout)["scenarios"]}
    assert rows["norrkoping"]["available"] and rows["norrkoping"]["persons"] == pytest.approx(117_180)
    assert rows["norrkoping"]["has_airports"]
    listed = json.loads(skyrisk(venv, "data", "list", "--json", env=env).stdout)
    assert listed["data_dir"] == str(SHARED_DATA) and all(r["present"] for r in listed["data_sets"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _children() -> dict[int, list[int]]:
    """Parent pid → its children's pids, from /proc."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    return children


def _descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (kernels run in sessions of their own, so a process group is not enough)."""
    children = _children()
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _stop(proc: subprocess.Popen) -> None:
    below = _descendants(proc.pid)
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    for pid in below | _descendants(proc.pid):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_skyrisk_app_serves_its_page(venv, tmp_path):
    port = _free_port()
    log = tmp_path / "app.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([str(venv["bin"] / "skyrisk"), "app", "--port", str(port), "--pool", "1"],
                                cwd=venv["cwd"], env=venv["env"], stdout=out, stderr=subprocess.STDOUT)
    try:
        status, body, t0 = None, "", time.monotonic()
        while status != 200:
            assert proc.poll() is None, f"skyrisk app exited with {proc.returncode}:\n{log.read_text()[-4000:]}"
            assert time.monotonic() - t0 < PAGE_GUARD_S, f"no page (hang guard):\n{log.read_text()[-4000:]}"
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=300) as response:
                    status, body = response.status, response.read().decode("utf-8", "replace")
            except (urllib.error.URLError, OSError):
                time.sleep(1.0)
        # the shared compute worker, a child of the launcher (it forks a child of its own per request)
        workers = [p for p in _children().get(proc.pid, [])
                   if b"skyrisk.dashboard.worker" in Path(f"/proc/{p}/cmdline").read_bytes()]
    finally:
        _stop(proc)
    text = log.read_text()
    assert text.startswith(f"skyrisk dashboard: http://127.0.0.1:{port}/"), text[:500]
    assert "skyrisk-starting" in body  # the app notebook's page, from the package
    assert "SCRIPT_NAME" not in body  # issue 24: the last cell shows nothing
    assert len(workers) == 1  # as make app starts it
    assert f"{ROOT}/core" not in text and f"{ROOT}/dashboard" not in text  # nothing of the checkout's sources
