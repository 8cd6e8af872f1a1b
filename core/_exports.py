"""Lazy re-exports for ``skyrisk`` and its subpackages (PEP 562).

A package's public names are listed once, by the module that defines them, and load on first use:
``import skyrisk`` and ``import skyrisk.routing`` stay cheap (the command line's and the dashboard
kernel's start-up time), and importing one name imports only the modules it needs. Names never
equal a submodule's name, so ``from skyrisk.models import descent`` cannot mean two things.
"""

from __future__ import annotations

import importlib


def attach(package: str, exports: dict[str, tuple[str, ...]]):
    """``(__getattr__, __dir__, __all__)`` for ``package`` re-exporting ``exports``.

    ``exports`` maps a module's dotted name (absolute) to the names it defines.
    """
    home = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name: str):
        module = home.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(importlib.import_module(package), name, value)
        return value

    def __dir__():
        return sorted(set(vars(importlib.import_module(package))) | set(home))

    return __getattr__, __dir__, sorted(home)
