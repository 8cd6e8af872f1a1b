"""The docs build is where the teaching notebooks run (tests/test_docs.py): a cell that raises must
fail it. Built here with the site's own configuration (``-c docs``) on a one-page site whose only
notebook raises in its second cell."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from .docs_support import require_docs_dependencies

ROOT = Path(__file__).resolve().parents[1]

pytestmark = [pytest.mark.slow, pytest.mark.notebook]

require_docs_dependencies()


def _site_with_one_notebook(src: Path, cells: list[str]) -> None:
    import nbformat

    src.mkdir()
    (src / "index.md").write_text("# One notebook\n\n```{toctree}\nnotebook\n```\n")
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# A notebook")]
                                  + [nbformat.v4.new_code_cell(c) for c in cells])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, src / "notebook.ipynb")


def _build(tmp_path: Path) -> subprocess.CompletedProcess:
    """sphinx-build -W with docs/conf.py, forcing execution as tests/test_docs.py does."""
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", "-c", str(ROOT / "docs"),
           "-D", "nb_execution_mode=force", "-d", str(tmp_path / "doctrees"), str(tmp_path / "src"),
           str(tmp_path / "html")]
    return subprocess.run(cmd, check=False, cwd=ROOT, capture_output=True, text=True, timeout=900,
                          env={**os.environ, "PYDEVD_DISABLE_FILE_VALIDATION": "1"})


def test_a_cell_that_raises_fails_the_docs_build(tmp_path):
    _site_with_one_notebook(tmp_path / "src", ["1 + 1", "raise RuntimeError('a cell that raises')"])
    run = _build(tmp_path)
    assert run.returncode != 0, "the docs build passed over a notebook cell that raises"
    assert "ExecutionError" in run.stderr and "notebook.ipynb" in run.stderr, run.stderr[-4000:]
    assert not (tmp_path / "html" / "notebook.html").exists()


def test_the_same_notebook_without_the_error_builds(tmp_path):
    """The control: only the raising cell made the build above fail."""
    _site_with_one_notebook(tmp_path / "src", ["1 + 1", "print('a cell that prints')"])
    run = _build(tmp_path)
    assert run.returncode == 0, run.stderr[-4000:]
    assert "a cell that prints" in (tmp_path / "html" / "notebook.html").read_text()
