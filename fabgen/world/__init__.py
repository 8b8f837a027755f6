"""The world kinds, one module each (:mod:`.sphere`, :mod:`.plane`, :mod:`.box`, :mod:`.capsule`, :mod:`.field`),
and their registry.

Every module of this package that defines ``KIND`` (a :class:`~.kind.WorldKind`) is a world kind: found here, in
the order of its ``order``, and from here looped over by the layout, the spec, the leaves, the manifest and the
templates, the runtime, the simulator's scene and metrics, scenario files and the goal-pose search. None of those
names a kind; adding one is adding its module (and its tests).

This package imports numpy only: CasADi and MuJoCo are imported by the methods that need them.
"""

from __future__ import annotations

import importlib
import pkgutil

from typing import Any, Mapping

import numpy as np

from .kind import LeafMap, WorldKind

__all__ = ["KINDS", "LeafMap", "SCENE_KINDS", "WorldKind", "by_port", "compiled_kinds", "smallest_distance"]


def _discover() -> tuple[WorldKind, ...]:
    kinds = []
    for info in pkgutil.iter_modules(__path__):
        if info.name == "kind":
            continue
        kind = getattr(importlib.import_module(f"{__name__}.{info.name}"), "KIND", None)
        if isinstance(kind, WorldKind):
            kinds.append(kind)
    kinds.sort(key=lambda k: k.order)
    ports = [k.port for k in kinds]
    assert len(set(ports)) == len(ports), f"two world kinds share a port: {ports}"
    return tuple(kinds)


#: every world kind, in layout order
KINDS: tuple[WorldKind, ...] = _discover()
#: the kinds with a geometry of their own (every kind but the per-sphere ones, :attr:`WorldKind.per_sphere`): what
#: a scene, a plot, the metrics, a scenario file and ROS markers hold
SCENE_KINDS: tuple[WorldKind, ...] = tuple(k for k in KINDS if not k.per_sphere)
_BY_PORT = {k.port: k for k in KINDS}


def by_port(port: str) -> WorldKind:
    """The kind of an input port (``obstacles``, ``planes``, ...); KeyError names the ports there are."""
    try:
        return _BY_PORT[port]
    except KeyError:
        raise KeyError(f"no world kind has the port {port!r}; the kinds are {', '.join(_BY_PORT)}") from None


def compiled_kinds(slots: dict[str, int]) -> tuple[WorldKind, ...]:
    """The kinds of a layout whose slot counts by port are ``slots``: every ``always_compiled`` kind, and any
    other kind with at least one slot."""
    return tuple(k for k in KINDS if k.always_compiled or slots.get(k.port, 0) > 0)


def smallest_distance(points: np.ndarray, world: Mapping[str, Any]) -> np.ndarray:
    """numpy: the smallest signed distance of ``points`` (..., 3) from every slot in use of ``world`` (a scene
    kind's port -> its rows; :meth:`WorldKind.distance`, each slot where it is now); ``inf`` where there is
    none."""
    d = np.full(np.shape(points)[:-1], np.inf)
    for port, rows in world.items():
        kind = by_port(port)
        r = kind.rows(rows)
        for row in r[kind.in_use(r)]:
            d = np.minimum(d, kind.distance(points, row))
    return d
