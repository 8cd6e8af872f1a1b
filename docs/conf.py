"""Sphinx configuration of skyrisk's documentation site (``make docs``).

The site reads offline: MathJax is copied from the ``jupyter-server-mathjax`` package into the
build, and no widget embed script is loaded from a CDN. The tutorials are the notebooks in
``notebooks/`` (``docs/tutorials`` links there), executed at build time; a notebook that raises
fails the build.
"""

from __future__ import annotations

import json
import re
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))

project = "skyrisk"
author = "the skyrisk authors"
copyright = "the skyrisk authors, BSD-3-Clause"
release = version = "0.1.0"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_copybutton",
    "skyrisk_api",
    "skyrisk_cli",
]

# A docstring's References may list works its text does not cite (skyrisk.models.airspace): not an error.
suppress_warnings = ["ref.citation"]
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
# Options (--to), quotes in code-like text and the README's hyphens stay as written.
smartquotes = False
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}

# MyST: the README's text moved as it is; {math} roles and blocks render the equations.
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3

# Notebooks: executed once per change of their code (jupyter-cache under the build directory).
nb_execution_mode = "cache"
nb_execution_timeout = 900
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
# Only the workshop's solutions are folded (_solutions_folded below).
nb_code_prompt_show = "Show the solution"
nb_code_prompt_hide = "Hide the solution"
# The widgets' embed script and require.js would come from a CDN: none (the notebooks show
# matplotlib figures; a widget output renders as its text fallback).
nb_ipywidgets_js = {}

# API reference: numpydoc sections; class members listed by autodoc, not by numpydoc's autosummary.
autosummary_generate = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"
autodoc_preserve_defaults = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks = set()

# MathJax 2 from the site itself (copied in at build-finished below).
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full"

html_theme = "pydata_sphinx_theme"
html_title = "skyrisk"
html_static_path = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_sidebars = {"index": []}


def _mathjax_source() -> Path:
    import jupyter_server_mathjax

    return Path(jupyter_server_mathjax.__file__).parent / "static"


def _copy_mathjax(app, exception):
    if exception is None and app.builder.format == "html":
        target = Path(app.outdir) / "_static" / "mathjax"
        if not (target / "MathJax.js").exists():
            shutil.copytree(_mathjax_source(), target, dirs_exist_ok=True)


_ABSOLUTE = re.compile(r"(?<![`|\\\w])\|([^|`\n]*?[^|`\s\\])\|(?![`|\w])")
_CITED = re.compile(r"\[(\d+)\]_")
_BARE_CITATION = re.compile(r"(?<![.\w`])\[(\d+)\](?![_\w(])")


def _docstring_as_rst(app, what, name, obj, options, lines):
    """Plain-text notation in docstrings read as reStructuredText: |x| (an absolute value, not a
    substitution), a markdown table (shown as a literal block), [n]_ citing a reference that the
    docstring does not define (plain text), and [n] citing one it does (a link)."""
    defined = {m.group(1) for line in lines for m in re.finditer(r"^\s*\.\. \[(\d+)\]", line)}
    out = []
    in_table = False
    for line in lines:
        if line.lstrip().startswith("|") and line.rstrip().endswith("|") and line.count("|") > 2:
            if not in_table:
                out += ["::", ""]
                in_table = True
            out.append("    " + line)
            continue
        if in_table:
            out.append("")
            in_table = False
        if not line.lstrip().startswith(".. ["):
            line = _ABSOLUTE.sub(r"\\|\1\\|", line)
            line = _CITED.sub(lambda m: m.group(0) if m.group(1) in defined else f"[{m.group(1)}]", line)
            line = _BARE_CITATION.sub(lambda m: f"[{m.group(1)}]_" if m.group(1) in defined else m.group(0), line)
        out.append(line)
    lines[:] = out


def _solutions_folded(app, docname, source):
    """A notebook's cells tagged ``solution`` (their source hidden in JupyterLab) fold on the site
    too, source and output, behind a "show" toggle (myst-nb's ``hide-cell`` tag)."""
    if not docname.startswith("tutorials/") or '"solution"' not in source[0]:
        return
    nb = json.loads(source[0])
    for cell in nb["cells"]:
        tags = cell.get("metadata", {}).get("tags", [])
        if "solution" in tags and "hide-cell" not in tags:
            tags.append("hide-cell")
    source[0] = json.dumps(nb)


def setup(app):
    app.connect("source-read", _solutions_folded)
    app.connect("autodoc-process-docstring", _docstring_as_rst, priority=400)
    _mathjax_source()  # fails early, with the package's name, when the docs dependencies are missing
    app.connect("build-finished", _copy_mathjax)
