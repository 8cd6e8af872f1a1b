"""Every notebook runs top to bottom without error (nbclient, the same kernel Voila uses)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "dashboard" / "app.ipynb"  # package data: skyrisk app serves it from the installed package
NOTEBOOKS = [*sorted((ROOT / "notebooks").glob("*.ipynb")), APP]
TEACHING = [p for p in NOTEBOOKS if p.name[:2].isdigit()]


class _Node(dict):
    """A notebook's JSON with attribute access, as nbformat's NotebookNode."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


def _node(value):
    if isinstance(value, dict):
        return _Node({k: "".join(v) if k == "source" and isinstance(v, list) else _node(v) for k, v in value.items()})
    return [_node(v) for v in value] if isinstance(value, list) else value


def _read(path: Path) -> _Node:
    """A stored notebook (nbformat 4), its cells' sources joined as ``nbformat.read`` joins them.

    Plain JSON, for the tests that only read: nbformat's import (jsonschema's format checkers) takes
    about 4 s in each test worker that collects this module, the quick tier's included."""
    nb = _node(json.loads(path.read_text(encoding="utf-8")))
    assert nb.nbformat == 4, f"{path.name}: nbformat {nb.nbformat}, not 4"
    return nb


def _execute(path: Path, cwd: Path):
    """The notebook at ``path`` run top to bottom in a python3 kernel in ``cwd`` (nbclient)."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(cwd)}}).execute()
    return nb


def _docs_build_runs(session) -> bool:
    """Whether this run builds the docs site (tests/test_docs.py), which executes the teaching
    notebooks and fails on a cell that raises (tests/test_docs_execution.py): then it runs them once."""
    return any(item.path.name == "test_docs.py" for item in session.items)


# The app's notebook runs in test_app_notebook_shows_nothing_but_the_app (and in Voila in the browser tests).
@pytest.mark.notebook
@pytest.mark.parametrize("path", TEACHING, ids=[p.name for p in TEACHING])
def test_notebook_runs(path, request):
    if _docs_build_runs(request.session):
        pytest.skip("executed by this run's docs build (tests/test_docs.py)")
    nb = _execute(path, path.parent)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors, errors



@pytest.mark.parametrize("path", TEACHING, ids=[p.name for p in TEACHING])
def test_teaching_notebooks_state_their_goal_and_use_the_public_api(path):
    nb = _read(path)
    assert nb.cells[0].cell_type == "markdown" and "Learning goal" in nb.cells[0].source
    lines = [line for c in nb.cells if c.cell_type == "code" for line in c.source.splitlines()]
    imported = [name.strip().split(" as ")[0] for line in lines if line.startswith("from skyrisk") for name in line.split(" import ", 1)[1].split(",")]
    assert imported and not [name for name in imported if name.startswith("_")]


@pytest.mark.parametrize("path", TEACHING, ids=[p.name for p in TEACHING])
def test_every_teaching_notebook_has_exercises_with_hidden_solutions_and_no_stored_outputs(path):
    """A course a workshop participant can follow (issue 25): exercises, each with its answer in a
    code cell tagged ``solution`` and collapsed; no outputs stored (the docs build executes them)."""
    nb = _read(path)
    exercises = [c for c in nb.cells if c.cell_type == "markdown" and "Exercise" in c.source]
    solutions = [c for c in nb.cells if "solution" in c.metadata.get("tags", [])]
    assert exercises and solutions, f"{path.name}: no exercise or no solution"
    assert all(c.cell_type == "code" and c.metadata.get("jupyter", {}).get("source_hidden") for c in solutions)
    stored = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count)]
    assert not stored, f"{path.name}: cells {stored} store outputs"


def test_the_workshop_hides_its_solutions():
    nb = _read(next(p for p in NOTEBOOKS if p.name.startswith("05")))
    solutions = [c for c in nb.cells if "solution" in c.metadata.get("tags", [])]
    assert len(solutions) >= 3 and all(c.metadata["jupyter"]["source_hidden"] for c in solutions)


def test_app_notebook_only_builds_the_app():
    nb = _read(APP)
    code = [c.source.strip() for c in nb.cells if c.cell_type == "code"]
    assert code[0] == "from skyrisk.dashboard.app import Dashboard\n\nDashboard.demo()"
    # then only the preheated kernel's wait for its page (a no-op outside Voila's pool), its result kept
    assert len(code) == 2 and code[1].endswith("from skyrisk.dashboard.preheat import wait_for_visitor\n\n"
                                              "visitor = wait_for_visitor()")


@pytest.mark.notebook
def test_app_notebook_shows_nothing_but_the_app(tmp_path):
    """Issue 24: the last cell's value (the visitor's request, ``{'SCRIPT_NAME': '/', ...}`` in a
    preheated kernel, ``{}`` elsewhere) was shown under the app on every page."""
    nb = _execute(APP, tmp_path)
    code = [c for c in nb.cells if c.cell_type == "code"]
    shown = [o for o in code[0].outputs if o.output_type != "stream"]
    assert len(shown) == 1 and set(shown[0].data) >= {"application/vnd.jupyter.widget-view+json"}, shown
    assert code[1].outputs == []
