"""Loading a planner's C library from its build folder, checked before it is trusted.

The order matters: the library file's SHA-256 is compared with the manifest's *before* ``dlopen`` (a truncated
or damaged library would crash the process inside the dynamic loader); once loaded, its entry points are bound
with their ctypes signatures and its own spec hash, build id, fabgen and CasADi versions, sizes, base type,
velocity limits and packed layout (``<name>_layout``) are compared with the manifest's. Any failure is a
:class:`PlannerLoadError` that names the file and says to rebuild.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..codegen.manifest import file_sha256
from .errors import PlannerLoadError

_c_double_p = ctypes.c_void_p


def rebuild_hint(path: Path) -> str:
    """How to replace a build folder that cannot be loaded."""
    return f"rebuild the planner with `fabgen build SPEC --out {path} --force`"


def load_library(path: Path, manifest: Mapping[str, Any], mapped: bool,
                 field: bool = False) -> tuple[ctypes.CDLL, dict[str, Any]]:
    """Check the library file's SHA-256 against the manifest, then load it and bind its entry points:
    ``(library, entry points by short name)``, ``"compute_packed"`` for ``<name>_compute_packed``. ``mapped``:
    whether the planner's velocities are not the joint velocities, ``qdot = J(q) u`` (the base type's
    ``mapped``; the library then exports ``<name>_base_world_velocity``); ``field``: whether it has a distance
    field's slots (it then exports ``<name>_field_samples``). Raises PlannerLoadError naming the file and saying
    to rebuild."""
    lib_path = (path / manifest["files"]["library"]).resolve()
    if not lib_path.is_file():
        raise PlannerLoadError(f"{lib_path} is missing; rebuild the planner with `fabgen build` into "
                               f"{path}")
    # before dlopen: a truncated or corrupted ELF file can kill the process inside the loader
    try:
        digest = file_sha256(lib_path)
    except OSError as e:
        raise PlannerLoadError(f"cannot read {lib_path}: {e}; {rebuild_hint(path)}") from None
    want = manifest["library_sha256"]
    if digest != want:
        raise PlannerLoadError(f"{lib_path} is not the library that {path / 'manifest.json'} describes "
                               f"(SHA-256 {digest[:16]}..., manifest {want[:16]}...): it is damaged, truncated "
                               f"or from another build; {rebuild_hint(path)}")
    try:
        lib = ctypes.CDLL(str(lib_path))
    except OSError as e:
        raise PlannerLoadError(f"cannot load {lib_path}: {e}; {rebuild_hint(path)}") from None
    n = manifest["name"]
    int_p = ctypes.POINTER(ctypes.c_int)
    sigs: dict[str, tuple[Any, list[Any]]] = {
        "compute_packed": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]),
        "compute_batch": (ctypes.c_int, [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                         _c_double_p, _c_double_p, ctypes.c_void_p]),
        "forward_kinematics": (ctypes.c_int, [_c_double_p, _c_double_p]),
        "status_string": (ctypes.c_char_p, [ctypes.c_int]),
        "spec_hash": (ctypes.c_char_p, []),
        "build_id": (ctypes.c_char_p, []),
        "fabgen_version": (ctypes.c_char_p, []),
        "casadi_version": (ctypes.c_char_p, []),
        "sizes": (None, [int_p] * 5),
        "world_sizes": (None, [int_p] * 2),
        "layout": (ctypes.c_int, [int_p, int_p, ctypes.c_int, int_p, int_p, ctypes.c_int]),
        "velocity_size": (ctypes.c_int, []),
        "base_type": (ctypes.c_char_p, []),
        "velocity_limits": (ctypes.c_int, [_c_double_p]),
        "velocity_command": (ctypes.c_int, [_c_double_p, _c_double_p, ctypes.c_double, _c_double_p]),
    }
    if mapped:
        sigs["base_world_velocity"] = (ctypes.c_int, [_c_double_p, _c_double_p, _c_double_p])
    if field:
        sigs["field_samples"] = (ctypes.c_int, [_c_double_p, ctypes.c_void_p, _c_double_p])
    entry: dict[str, Any] = {}
    for short, (restype, argtypes) in sigs.items():
        try:
            fn = getattr(lib, f"{n}_{short}")
        except AttributeError:
            raise PlannerLoadError(f"{lib_path} does not export {n}_{short}: it is not the library of planner "
                                   f"{n!r} described by {path / 'manifest.json'}; "
                                   f"{rebuild_hint(path)}") from None
        fn.restype, fn.argtypes = restype, argtypes
        entry[short] = fn
    # the hot path: no argtypes (80 ns less per call); only PlannerBuffers calls it, always with
    # (c_void_p, c_void_p, c_void_p)
    entry["compute_packed"].argtypes = None
    return lib, entry


def library_layout(manifest: Mapping[str, Any],
                   entry: Mapping[str, Any]) -> dict[str, tuple[tuple[int, int], ...]] | None:
    """``{"inputs": ((offset, size), ...), "outputs": ...}`` as compiled into the library (its entry points
    ``entry``), or None when the library has another number of inputs or outputs than the manifest."""
    lay = manifest["layout"]
    n_in, n_out = len(lay["inputs"]), len(lay["outputs"])
    arrays = [(ctypes.c_int * n)() for n in (n_in, n_in, n_out, n_out)]
    if entry["layout"](arrays[0], arrays[1], n_in, arrays[2], arrays[3], n_out) != 0:
        return None
    return {"inputs": tuple(zip(arrays[0], arrays[1])), "outputs": tuple(zip(arrays[2], arrays[3]))}


def check_library(path: Path, manifest: Mapping[str, Any], entry: Mapping[str, Any], want_sizes: tuple[int, ...],
                  velocity_limits: np.ndarray) -> None:
    """The loaded library's identity, sizes and packed layout (its entry points ``entry``) against the
    manifest's: ``want_sizes`` are the manifest's ``(dof, max_obstacles, goal_size, n_params, n_diagnostics,
    max_planes, max_boxes, n_velocity)``, the order of ``<name>_sizes``, ``<name>_world_sizes`` and
    ``<name>_velocity_size``, ``velocity_limits`` its (n_velocity,) velocity limits. Raises PlannerLoadError
    listing every difference."""
    m = manifest
    n_velocity = want_sizes[-1]
    got = {"spec hash": entry["spec_hash"]().decode(), "build id": entry["build_id"]().decode(),
           "fabgen version": entry["fabgen_version"]().decode(),
           "CasADi version": entry["casadi_version"]().decode()}
    want = {"spec hash": m["spec_hash"], "build id": m["build_id"], "fabgen version": m["versions"]["fabgen"],
            "CasADi version": m["versions"]["casadi"]}
    sizes = [ctypes.c_int() for _ in range(7)]
    entry["sizes"](*sizes[:5])
    entry["world_sizes"](*sizes[5:])
    got["sizes"] = tuple(s.value for s in sizes) + (entry["velocity_size"](),)
    want["sizes"] = tuple(want_sizes)
    got["base type"], want["base type"] = entry["base_type"]().decode(), m["layout"]["base"]
    if got["sizes"][-1] == n_velocity:   # the library's limits can be read into n_velocity doubles
        limits = np.empty(n_velocity)
        entry["velocity_limits"](limits.ctypes.data)
        got["velocity limits"] = limits.tolist()
        want["velocity limits"] = velocity_limits.tolist()
    bad = [f"{k}: library {got[k]!r}, manifest {want[k]!r}" for k in want if got[k] != want[k]]
    lay = m["layout"]
    compiled = library_layout(m, entry)
    if compiled is None:
        bad.append(f"layout: the library does not have {len(lay['inputs'])} inputs and "
                   f"{len(lay['outputs'])} outputs")
    else:
        for kind in ("inputs", "outputs"):
            for i, (port, (offset, size)) in enumerate(zip(lay[kind], compiled[kind])):
                if (port["offset"], port["size"]) != (offset, size):
                    bad.append(f"layout.{kind}[{i}] ({port['name']}): library offset {offset} size {size}, "
                               f"manifest offset {port['offset']} size {port['size']}")
    if bad:
        raise PlannerLoadError(f"the library of {path} does not match its manifest.json ("
                               + "; ".join(bad) + "); the folder mixes files of different builds or the "
                               f"manifest was edited, {rebuild_hint(path)}")
