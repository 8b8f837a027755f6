"""The conversion and checks of a planner call's arguments (the slow path: :class:`Planner` takes float64 arrays
of the right shape without them): real numbers only (no booleans, complex numbers or objects), shapes checked,
world rows in the forms :meth:`Planner.compute` and :meth:`Planner.compute_batch` accept, parameters from a dict,
a vector or a parameter file. Every error names the argument, what was given and what to pass.
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Sequence

import numpy as np

from ..params import ARM_TABLE, ParameterTable
from ..params_file import ParamsFileError, load_params_file
from ..world import by_port

#: dtype kinds of real numbers: float, signed and unsigned int (not bool, complex, object, strings)
REAL_KINDS = "fiu"


def real_array(x: Any, name: str) -> np.ndarray:
    """``x`` as an array of real numbers, or a TypeError naming the argument."""
    a = x if x.__class__ is np.ndarray else np.asarray(x)
    if a.dtype.kind not in REAL_KINDS:
        raise TypeError(f"{name} has dtype {a.dtype}; pass real numbers (float64 preferred)")
    return a


def param_vector(values: Any, base: np.ndarray | None = None, table: ParameterTable = ARM_TABLE) -> np.ndarray:
    """A full parameter vector of ``table`` (the planner's) from a dict by name (over ``base``, by default the
    manual values), a vector of ``table.n`` real numbers, None (``base``), or the path of a parameter file (a
    ``str`` or ``os.PathLike`` is always a path, never a vector: ``"0.1,0.2"`` is refused).

    Raises ParamsFileError (a ValueError) for a path that is not a readable parameter file, TypeError for
    values that are not real numbers, KeyError for an unknown name, ValueError for a wrong length or a
    non-finite value.
    """
    if isinstance(values, (str, os.PathLike)):
        if not os.path.isfile(values):
            text = repr(os.fspath(values))
            text = text if len(text) <= 80 else text[:77] + "..."
            raise ParamsFileError(f"params={text} is not an existing parameter file: a string is "
                                  "read as the path of a YAML/JSON file of 'params: {name: value}' (fabgen tune "
                                  f"writes best.yaml); pass values as a dict by name or a vector of {table.n} "
                                  "numbers")
        return load_params_file(values, table)
    if values is None:
        return table.vector_from(None, base=base)
    if isinstance(values, Mapping):
        return table.vector_from(values, base=base)   # values by name: real numbers, checked there
    if isinstance(values, (bytes, bytearray, set, frozenset)) or not isinstance(values, (Sequence, np.ndarray)):
        raise TypeError(f"params is {type(values).__name__}; pass a dict by name, a vector of {table.n} "
                        "numbers or the path of a parameter file")
    arr = values if isinstance(values, np.ndarray) else np.asarray(list(values))
    return table.vector_from(real_array(arr, "params"))


def vector(x: Any, name: str, size: int) -> np.ndarray:
    """The slow path of a ``(size,)`` argument's checks: ``x`` converted, its dtype and shape checked, or raise."""
    a = real_array(x, name)
    if a.shape != (size,):
        raise ValueError(f"{name} has shape {a.shape}, expected ({size},)")
    return a


def world_rows(x: Any, port: str, stride: int, slots: int, planner: str) -> np.ndarray:
    """The slow path of world arguments: ``(k, stride)`` rows from rows, a flat array of ``stride * k``
    values or lists; a kind with rows at rest (obstacles (k, 4), capsules (k, 7)) takes those too (zero
    motion), never flat (ambiguous between the two); ``planner`` is the planner's name, for the errors. Raises
    ValueError naming the argument, its shape and the fix."""
    a = real_array(x, port)
    kind = by_port(port)
    static = kind.static_stride
    if a.ndim == 2 and (a.shape[1] == stride or static and a.shape[1] == static):
        rows = a
    elif static and a.ndim == 1 and a.size:
        # a flat array would be ambiguous: a slot holds the values at rest or the values with motion
        raise ValueError(f"{port} has shape {a.shape}: a flat {kind.slot} array is ambiguous ({static} values per "
                         f"slot at rest, or {stride} with velocity and acceleration); pass rows, "
                         f"(k, {stride}) or (k, {static}), e.g. {port}.reshape(-1, {static})")
    elif a.ndim == 1 and a.shape[0] % stride == 0:
        rows = a.reshape(-1, stride)
    else:
        rest = f" (or (k, {static}) rows of {port} at rest)" if static else ""
        raise ValueError(f"{port} has shape {a.shape}; pass (k, {stride}) rows{rest} with k <= {slots}, or a "
                         f"flat array of {stride}*k values")
    if rows.shape[0] > slots:
        raise ValueError(f"{rows.shape[0]} {port} given but planner {planner} has {slots} {port} slots; drop "
                         f"the farthest ones or rebuild with a larger {kind.spec_field} in the spec")
    if rows.shape[1] != stride:
        rows = np.hstack([rows, np.zeros((rows.shape[0], stride - rows.shape[1]))])
    return rows


def batch_rows(x: Any, port: str, stride: int, slots: int, n: int,
               planner: str) -> tuple[np.ndarray | None, int, int]:
    """A world family of :meth:`Planner.compute_batch`: ``(contiguous array or None, k, per-state stride in
    doubles)`` from None, shared rows or (n, k, stride) per state (obstacles also (n, k, 4) at rest); ``planner``
    is the planner's name, for the errors."""
    if x is None:
        return None, 0, 0
    a = real_array(x, port)
    kind = by_port(port)
    static = kind.static_stride is not None and a.shape[-1:] == (kind.static_stride,)
    if a.ndim == 3 and a.shape[0] == n and (a.shape[2] == stride or static):
        k = a.shape[1]
        if k > slots:
            raise ValueError(f"{k} {port} per state but planner {planner} has {slots} {port} slots; rebuild "
                             f"with a larger {kind.spec_field} in the spec")
        if static:
            a = np.concatenate([a, np.zeros((n, k, stride - kind.static_stride))], axis=2)
        return np.ascontiguousarray(a, dtype=float), k, k * stride
    if a.ndim == 3:
        widths = f"{stride} (or {kind.static_stride})" if kind.static_stride else str(stride)
        raise ValueError(f"{port} has shape {a.shape}; pass (k, {widths}) rows shared by all states or "
                         f"({n}, k, {widths}) per state, k <= {slots}")
    rows = np.ascontiguousarray(world_rows(a, port, stride, slots, planner), dtype=float)
    return rows, rows.shape[0], 0


def per_state(x: Any, name: str, n: int, size: int) -> tuple[np.ndarray, int]:
    """An input of :meth:`Planner.compute_batch` shared by all ``n`` states, ``(size,)``, or given per state,
    ``(n, size)``: ``(contiguous array, per-state stride in doubles)`` (0: shared)."""
    a = np.ascontiguousarray(real_array(x, name), dtype=float)
    if a.shape == (size,):
        return a, 0
    if a.shape == (n, size):
        return a, size
    raise ValueError(f"{name} has shape {a.shape}, expected ({size},) shared or ({n}, {size}) per state")
