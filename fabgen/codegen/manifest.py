"""``manifest.json``: everything about a built planner, and the context of every template.

The manifest is written by ``fabgen build`` next to the library and read back by :class:`fabgen.Planner`
and by the CMake files. It holds the robot (joints with limits, links, collision spheres), the input and
output layout with offsets (:func:`fabgen.layout.Layout.to_dict`), every parameter with bounds, type,
distribution and manual value (:func:`fabgen.params.table_rows`), the status codes, the spec hash, the
build id and the fabgen and CasADi versions.

Status codes are defined here, once: the header's macros, the wrapper's ``*_status_string``, the C++
``fabgen::Status`` enum (checked against the header at compile time) and :class:`fabgen.runtime.Status`
all come from :data:`STATUS_CODES`.
"""

from __future__ import annotations

import importlib.metadata
import json
import math
from pathlib import Path
from typing import Any

import casadi as ca

from ..layout import OBSTACLE_STRIDE
from ..params import table_rows

MANIFEST_NAME = "manifest.json"
MANIFEST_VERSION = 1

#: (name, value, description). The C macro is ``<NAME>_<name>``; 0 is success, errors are negative.
STATUS_CODES: tuple[tuple[str, int, str], ...] = (
    ("OK", 0, "success"),
    ("ERR_BAD_ARGUMENT", -1, "bad argument: a NULL pointer, or n_obstacles outside [0, max_obstacles]"),
    ("ERR_NONFINITE_INPUT", -2, "non-finite input: NaN or infinity in q, qdot, goal, the used obstacle slots "
                                "or params"),
    ("ERR_NONFINITE_RESULT", -3, "non-finite result: the planner produced NaN or infinity; qddot is set to 0"),
    ("ERR_CONTACT", -4, "contact: a collision sphere penetrates an obstacle or another sphere; qddot is "
                        "still filled (finite, leaves evaluated at their distance floor)"),
)


class ManifestError(ValueError):
    """A missing, unreadable or inconsistent manifest."""


def fabgen_version() -> str:
    """The fabgen version: ``fabgen.__version__``, else the installed distribution's, else ``0+unknown``."""
    import fabgen

    version = getattr(fabgen, "__version__", None)
    if version:
        return str(version)
    try:  # pragma: no cover - fabgen/__init__.py defines __version__
        return importlib.metadata.version("fabgen")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        return "0+unknown"


def versions() -> dict[str, str]:
    return {"fabgen": fabgen_version(), "casadi": ca.__version__}


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def make_manifest(*, name: str, spec, tree, generated, spec_hash: str, build_id: str,
                  build: dict[str, Any]) -> dict[str, Any]:
    """The manifest dict of a build (JSON-serializable; also the template context)."""
    robot, layout = tree.robot, tree.layout
    # continuous joints have no limits (None: -inf/inf in the header and traits)
    joints = [{"index": i, "name": j, "lower": _finite_or_none(lo) if lim else None,
               "upper": _finite_or_none(hi) if lim else None}
              for i, (j, lo, hi, lim) in enumerate(zip(robot.joint_names, robot.q_min, robot.q_max, robot.limited))]
    spheres = [{"index": i, "link": s.link, "radius": s.radius, "offset": list(s.offset),
                "obstacles": s.obstacles} for i, s in enumerate(spec.collision_spheres)]
    goal = {"link": spec.goal.link, "size": spec.goal.size,
            "orientation": (None if spec.goal.orientation is None else
                            {"axis": list(spec.goal.orientation.axis), "length": spec.goal.orientation.length})}
    lay = layout.to_dict()
    diagnostics = [p for p in lay["outputs"] if p["name"] != "qddot"]
    return {
        "manifest_version": MANIFEST_VERSION,
        "name": name,
        "spec_hash": spec_hash,
        "build_id": build_id,
        "versions": versions(),
        "robot": {"name": robot.name, "urdf": str(robot.urdf), "dof": robot.dof},
        "joints": joints,
        "links": list(robot.link_names),
        "collision_spheres": spheres,
        "self_collision_pairs": [list(p) for p in spec.self_collision_pairs],
        "leaves": dict(spec.leaves),
        "goal": goal,
        "layout": lay,
        "obstacle_stride": OBSTACLE_STRIDE,
        "parameters": table_rows(),
        "diagnostics": diagnostics,
        "status_codes": [{"name": n, "value": v, "doc": d} for n, v, d in STATUS_CODES],
        "codegen": generated.to_dict(),
        "output_bound": tree.output_bound,
        "files": {"header": f"{name}.h", "wrapper": f"{name}.c", "tree_source": f"{name}_tree.c",
                  "tree_header": f"{name}_tree.h", "traits": f"{name}_traits.hpp", "library": f"lib{name}.so",
                  "spec": "spec.yaml", "cmake": "CMakeLists.txt", "cmake_config": f"{name}Config.cmake"},
        "build": build,
    }


def write_manifest(manifest: dict[str, Any], out_dir: Path) -> Path:
    path = out_dir / MANIFEST_NAME
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=False) + "\n")
    tmp.replace(path)
    return path


REQUIRED_KEYS = ("manifest_version", "name", "spec_hash", "build_id", "versions", "layout", "parameters",
                 "files", "joints")


def load_manifest(planner_dir: str | Path) -> dict[str, Any]:
    """Read and check ``manifest.json`` of a build folder; errors say what is wrong and how to fix it."""
    d = Path(planner_dir)
    path = d / MANIFEST_NAME
    if not d.is_dir():
        raise ManifestError(f"planner folder {str(d)!r} does not exist; build one with `fabgen build SPEC --out "
                            f"{d}`")
    if not path.is_file():
        raise ManifestError(f"{path} is missing: {d} is not a complete fabgen build (an interrupted build?); "
                            f"rebuild it with `fabgen build SPEC --out {d}`")
    try:
        m = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ManifestError(f"{path} is not valid JSON ({e}); rebuild the planner") from None
    missing = [k for k in REQUIRED_KEYS if k not in m]
    if missing:
        raise ManifestError(f"{path} lacks {', '.join(missing)}; it was not written by this fabgen, rebuild it")
    if m["manifest_version"] != MANIFEST_VERSION:
        raise ManifestError(f"{path} has manifest version {m['manifest_version']}, this fabgen reads version "
                            f"{MANIFEST_VERSION}; rebuild the planner")
    return m
