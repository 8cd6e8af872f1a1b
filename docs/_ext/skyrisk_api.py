"""``.. skyrisk-api:: PACKAGE``: the names a package re-exports, each documented once where it is defined.

skyrisk's packages re-export their public names lazily (``core/_exports.py``): ``skyrisk.routing`` lists
``{"skyrisk.routing.hull": ("lower_hull",), ...}`` and loads a module on first use. Autodoc reads a
constant's docstring from the source of the module that assigns it, so every name is documented under
its defining module (``skyrisk.routing.hull.lower_hull``), on the page of the most specific package that
re-exports it; the packages above it (``skyrisk``) list it in a table that links there.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

# The public packages, each with a page under docs/api/ (tests/test_docs.py checks the list against the pages).
PACKAGES = (
    "skyrisk", "skyrisk.population", "skyrisk.exposure", "skyrisk.routing", "skyrisk.models", "skyrisk.models.airspace",
    "skyrisk.flightplan", "skyrisk.flightplan.formats", "skyrisk.assessment", "skyrisk.scenarios", "skyrisk.batch",
)


def exports(package: str) -> dict[str, str]:
    """Name → the module it is re-exported from, as ``package``'s ``attach(...)`` call lists it
    (or, for a package with a plain ``__all__``, the package itself)."""
    module = importlib.import_module(package)
    tree = ast.parse(Path(module.__file__).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "attach":
            mapping = ast.literal_eval(node.args[1])
            return {name: home for home, names in mapping.items() for name in names}
    return {name: package for name in module.__all__}


def defining_module(package: str, name: str) -> str:
    """The module whose page documents ``package.name``: follows re-exports down through packages."""
    home = exports(package)[name]
    if home != package and home in PACKAGES:
        return defining_module(home, name)
    return home


def documented_here(package: str) -> dict[str, list[str]]:
    """Module → names documented on ``package``'s page (those not documented on a deeper package's page)."""
    here: dict[str, list[str]] = {}
    for name, home in exports(package).items():
        if home == package or home not in PACKAGES:
            here.setdefault(home, []).append(name)
    return here


def directive_for(obj) -> str:
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    if inspect.isfunction(obj) or inspect.isbuiltin(obj) or (callable(obj) and hasattr(obj, "__wrapped__")):
        return "autofunction"
    return "autodata"


class ApiDirective(SphinxDirective):
    required_arguments = 1
    has_content = False

    def run(self):
        package = self.arguments[0]
        module = importlib.import_module(package)
        lines = []
        names = sorted(exports(package), key=str.lower)
        lines += [f"``import {package}`` re-exports these names:", "", ".. currentmodule:: None", "", ".. autosummary::", ""]
        lines += [f"   ~{defining_module(package, n)}.{n}" for n in names]
        lines.append("")
        for home, here in sorted(documented_here(package).items()):
            lines += [f".. rubric:: {home}", ""]
            if home != package:
                lines += [f"Defined in ``{home}``, re-exported by ``{package}``.", ""]
            for name in here:
                obj = getattr(module, name)
                directive = directive_for(obj)
                lines.append(f".. {directive}:: {home}.{name}")
                if directive == "autoclass":
                    lines.append("   :members:")
                if directive == "autodata":
                    lines.append("   :no-value:")
                lines.append("")
        node = nodes.section()
        node.document = self.state.document
        self.state.nested_parse(StringList(lines, source=f"<skyrisk-api {package}>"), self.content_offset, node)
        return node.children


def setup(app):
    app.add_directive("skyrisk-api", ApiDirective)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
