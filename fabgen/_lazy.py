"""Public names of a package imported when first used (PEP 562 module ``__getattr__``).

A package that re-exports names from heavy modules (the code generator pulls in sympy and CasADi) declares
``{name: submodule}`` and gets a ``__getattr__`` and a ``__dir__``: ``import fabgen`` then imports nothing heavy,
and ``fabgen.Planner`` imports the runtime only. Each name is imported once, then bound in the package.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable


def lazy_exports(package: str, namespace: dict[str, Any],
                 exports: dict[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` whose public names are ``exports`` (name -> submodule, relative
    to the package); ``namespace`` is the package's ``globals()``, where an imported name is bound. The table is
    ``__getattr__.exports``."""

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *exports})

    __getattr__.exports = dict(exports)   # type: ignore[attr-defined]  # the table, for introspection
    return __getattr__, __dir__
