"""Mobile bases: the base types, one strategy module each (:mod:`.fixed`, :mod:`.holonomic`,
:mod:`.diff_drive`; the contract in :mod:`.kind`), and the shipped base descriptions (:mod:`.description`).

Every module of this package that defines ``KIND`` (a :class:`~.kind.BaseType`) is a base type, found here in
the order of its ``order``; :func:`base_type` looks one up by the spec's ``base.type``. The layout, the tree, the
manifest, the runtime and the simulator ask the strategy; none compares base-type names. :func:`register` adds a
base type defined elsewhere (a test's).

This package imports numpy only: CasADi is imported by the strategies' symbolic paths.
"""

from __future__ import annotations

import importlib
import pkgutil

from .description import (BASE_JOINTS, BASES_DIR, BaseDescription, BaseError, BaseSpec, PlanarLimits,
                          available_bases, load_base, parse_description, parse_limits, parse_mount,
                          parse_reference_offset)
from .kind import BaseType

__all__ = ["BASES_DIR", "BASE_JOINTS", "BASE_KINDS", "BaseDescription", "BaseError", "BaseSpec", "BaseType",
           "PlanarLimits", "available_bases", "base_type", "load_base", "parse_description", "parse_limits",
           "parse_mount", "parse_reference_offset", "register", "unregister"]

_TYPES: dict[str, BaseType] = {}


def register(kind: BaseType) -> BaseType:
    """Add a base type (by its ``name``; ValueError for a name taken by another type); returns it."""
    if kind.name in _TYPES and _TYPES[kind.name] is not kind:
        raise ValueError(f"a base type named {kind.name!r} exists already")
    _TYPES[kind.name] = kind
    BASE_KINDS[:] = [k.name for k in sorted(_TYPES.values(), key=lambda k: k.order)]
    return kind


def unregister(kind: BaseType) -> None:
    """Remove a base type added by :func:`register` (a test's, when it is done with it)."""
    if _TYPES.get(kind.name) is kind:
        del _TYPES[kind.name]
        BASE_KINDS[:] = [k.name for k in sorted(_TYPES.values(), key=lambda k: k.order)]


#: names of the base types (the spec's ``base.type``), in order; ``fixed`` is the arm alone
BASE_KINDS: list[str] = []

for _info in pkgutil.iter_modules(__path__):
    if _info.name not in ("kind", "description"):
        _kind = getattr(importlib.import_module(f"{__name__}.{_info.name}"), "KIND", None)
        if isinstance(_kind, BaseType):
            register(_kind)


def base_type(name: str) -> BaseType:
    """The base type named ``name`` (the spec's ``base.type``, the manifest's ``layout.base``); KeyError names
    the types there are."""
    try:
        return _TYPES[name]
    except KeyError:
        raise KeyError(f"no base type is named {name!r}; the types are {', '.join(BASE_KINDS)}") from None
