"""The code base's shape: import contracts, the public API's re-exports, no private imports.

The layers (README "Where things live") are import-linter contracts in pyproject.toml; this runs
them on the project, and on a copy of it with one wrong arrow added, which they must reject.
"""

from __future__ import annotations

import ast
import importlib
import os
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import skyrisk

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
# the numerical packages (skyrisk.dashboard, the widget panel, is checked by the contracts only)
SUBPACKAGES = sorted(m.name for m in pkgutil.iter_modules(skyrisk.__path__) if m.ispkg and m.name != "dashboard")


def _installed_layout(tmp_path: Path) -> Path:
    """The package as a wheel installs it: core/ as skyrisk/, dashboard/ as skyrisk/dashboard/."""
    site = tmp_path / "site"
    shutil.copytree(ROOT / "core", site / "skyrisk", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "dashboard", site / "skyrisk" / "dashboard", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", site)
    return site


def _lint(site: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(site))
    return subprocess.run([str(LINT_IMPORTS), "--config", str(site / "pyproject.toml"), "--no-cache"],
                          cwd=site, env=env, capture_output=True, text=True)


def test_import_contracts_are_kept(tmp_path):
    run = _lint(_installed_layout(tmp_path))
    assert run.returncode == 0, run.stdout + run.stderr
    assert "BROKEN" not in run.stdout and run.stdout.count("KEPT") >= 3


@pytest.mark.parametrize("module, wrong", [
    ("core/population/grid.py", "import skyrisk.scenarios.registry"),  # a lower layer importing a higher one
    ("core/models/impact.py", "import skyrisk.routing.graph"),  # independent siblings
    ("core/exposure/efr.py", "import ipywidgets"),  # a widget library in core
    ("core/assessment/risk.py", "import skyrisk.dashboard.state"),  # the numerics on the panel
    ("core/cli.py", "from skyrisk.dashboard import Dashboard"),  # even the top layer of core
])
def test_a_wrong_arrow_breaks_a_contract(tmp_path, module, wrong):
    site = _installed_layout(tmp_path)
    folder, _, rest = module.partition("/")
    path = site / "skyrisk" / ("dashboard/" if folder == "dashboard" else "") / rest
    path.write_text(path.read_text() + f"\n{wrong}  # the wrong arrow\n")
    run = _lint(site)
    assert run.returncode != 0 and "BROKEN" in run.stdout, run.stdout


def test_the_issue_s_names_come_from_skyrisk():
    from skyrisk import assess, build_graph, exact_frontier, get_scenario, load, lower_hull, path_exposure

    for f in (load, path_exposure, build_graph, lower_hull, exact_frontier, assess, get_scenario):
        assert callable(f) and not isinstance(f, type(skyrisk)), f


@pytest.mark.parametrize("package", ["skyrisk", *(f"skyrisk.{p}" for p in SUBPACKAGES)])
def test_every_export_resolves_to_the_object_its_module_defines(package):
    pkg = importlib.import_module(package)
    assert pkg.__all__, package
    for name in pkg.__all__:
        value = getattr(pkg, name)
        assert not isinstance(value, type(skyrisk)), f"{package}.{name} is a module, not the name it should export"
        assert name in dir(pkg)


@pytest.mark.parametrize("package", SUBPACKAGES)
def test_each_module_s_public_names_are_exported_by_its_package(package):
    pkg = importlib.import_module(f"skyrisk.{package}")
    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name.startswith("_") or info.ispkg:
            continue
        module = importlib.import_module(f"skyrisk.{package}.{info.name}")
        missing = set(getattr(module, "__all__", ())) - set(pkg.__all__)
        assert not missing, f"skyrisk.{package} does not re-export {sorted(missing)} of {module.__name__}"
        assert info.name not in pkg.__all__, f"skyrisk.{package} exports a name equal to its module {info.name}"


def _sources():
    for folder in ("core", "dashboard"):
        yield from sorted((ROOT / folder).rglob("*.py"))


def test_no_private_name_is_imported_from_another_module():
    offences = []
    for path in _sources():
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "skyrisk":
                offences += [f"{path.relative_to(ROOT)}: from {node.module} import {a.name}"
                             for a in node.names if a.name.startswith("_")]
    assert not offences, "\n".join(offences)


OLD_NAMES = re.compile(r"(?<![\w./-])(?:(?:from|import) (?:core|dashboard)\b|-m (?:core|dashboard)\.)")


def test_nothing_imports_the_folders_by_their_old_package_names():
    """core/ and dashboard/ install as skyrisk and skyrisk.dashboard; their folder names import nothing."""
    files = subprocess.run(["git", "ls-files", "*.py", "*.ipynb", "*.md", "Makefile"], cwd=ROOT,
                           capture_output=True, text=True).stdout.split()
    if not files:
        pytest.skip("not a git checkout")
    offences = [f"{name}:{i}: {line.strip()}" for name in files
                for i, line in enumerate((ROOT / name).read_text(encoding="utf-8").splitlines(), 1)
                if OLD_NAMES.search(line) and "OLD_NAMES" not in line and "before the rename" not in line]
    assert not offences, "\n".join(offences[:20])


def test_the_wheel_lists_every_package_of_the_two_folders():
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = set()
    for folder, name in (("core", "skyrisk"), ("dashboard", "skyrisk.dashboard")):
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder).parts
            found.add(".".join((name, *rel)))
    assert listed == found, f"pyproject.toml lists {sorted(listed - found)} too many, misses {sorted(found - listed)}"


def test_the_widget_free_contract_covers_every_module_of_core():
    """The forbidden contract lists its sources by name: a new module of core/ must join it."""
    import tomllib

    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    sources = next(set(c["source_modules"]) for c in contracts if c["type"] == "forbidden")
    children = {f"skyrisk.{m.name}" for m in pkgutil.iter_modules([str(ROOT / "core")])}
    assert sources == children, f"not in the contract: {sorted(children - sources)}; gone: {sorted(sources - children)}"
