"""Checks of user-written YAML data (planner specs, scenarios), shared by their parsers.

Each check takes the ``path`` of the value in the document (``collision_spheres[1].radius``) and the
exception class of the caller, and raises it with a message that starts with the path.
"""

from __future__ import annotations

import math
from typing import Any


def mapping(d: Any, path: str, allowed: set[str], required: set[str] = frozenset(), *,
            error: type[Exception] = ValueError) -> dict:
    """``d`` as a dict with only ``allowed`` keys and every ``required`` one."""
    if not isinstance(d, dict):
        raise error(f"{path}: expected a mapping, got {type(d).__name__}")
    unknown = set(d) - allowed
    if unknown:
        raise error(f"{path}: unknown key(s) {', '.join(sorted(map(str, unknown)))}; allowed: "
                    f"{', '.join(sorted(allowed))}")
    missing = required - set(d)
    if missing:
        raise error(f"{path}: missing required key(s) {', '.join(sorted(missing))}")
    return d


def number(v: Any, path: str, *, positive: bool = False, error: type[Exception] = ValueError) -> float:
    """A finite number (``> 0`` with ``positive``); bools are not numbers here."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise error(f"{path}: expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise error(f"{path}: expected a finite number, got {v}")
    if positive and v <= 0:
        raise error(f"{path}: must be > 0, got {v}")
    return v


def vector(v: Any, path: str, n: int = 3, *, error: type[Exception] = ValueError) -> tuple[float, ...]:
    """A list of ``n`` finite numbers."""
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise error(f"{path}: expected a list of {n} numbers, got {v!r}")
    return tuple(number(x, f"{path}[{i}]", error=error) for i, x in enumerate(v))
