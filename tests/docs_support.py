"""What the docs tests (tests/test_docs.py, tests/test_docs_execution.py) need before they collect."""

from __future__ import annotations

import importlib.util
import os

import pytest

DOCS_DEPENDENCIES = ("sphinx", "myst_nb")


def require_docs_dependencies() -> None:
    """Skip the calling module when Sphinx or myst-nb is not installed; under CI (which builds the
    docs) raise instead.

    They are looked up, not imported: myst_nb imports nbformat, whose jsonschema format checkers take
    about 4 s to import, in every test worker that collects the module (the quick tier runs none of
    its tests).
    """
    missing = [name for name in DOCS_DEPENDENCIES if importlib.util.find_spec(name) is None]
    if not missing:
        return
    names = ", ".join(missing)
    if os.environ.get("CI"):
        raise ImportError(f"{names} not installed: CI builds the docs, install them with pip install -e '.[test,docs]'")
    pytest.skip(f"the docs dependencies are not installed ({names}): pip install -e '.[docs]'", allow_module_level=True)
