"""``manifest.json``: everything about a built planner, and the context of every template.

The manifest is written by ``fabgen build`` next to the library and read back by :class:`fabgen.Planner`
and by the CMake files. It holds the robot (joints with limits, links, collision spheres), the input and
output layout with offsets (:func:`fabgen.layout.Layout.to_dict`; ``layout.base`` and ``layout.n_velocity``
say what ``qdot`` and ``qddot`` hold), the base (``base``: its type and, for a mobile base, the reference
point's offset and the velocity and acceleration bounds), the entries of ``qdot`` and ``qddot`` with the
velocity bound of each (``velocities``, what ``<name>_velocity_command`` clips to), the world families (``world``: per family
its input port, count argument, slots, stride, disabled slot and documentation, from which the templates write
the ``<name>_world`` struct and the wrapper's slot handling), every parameter with bounds, type,
distribution and manual value (:func:`fabgen.params.table_rows`), the status codes, the spec hash, the
build id, the fabgen and CasADi versions and the SHA-256 of the library file (``library_sha256``, added
once the library is compiled; the runtime checks it before loading the library, so a damaged file is refused
instead of crashing the process).

:func:`load_manifest` reads it back through :func:`check_manifest`, which checks every key the runtime reads
(type and range; the layout's offsets and sizes are then compared with the library's own by the runtime).

Status codes are defined here, once: the header's macros, the wrapper's ``*_status_string``, the C++
``fabgen::Status`` enum (checked against the header at compile time) and :class:`fabgen.runtime.Status`
all come from :data:`STATUS_CODES`.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import math
import re
from pathlib import Path
from typing import Any, NoReturn

from ..bases import BASE_KINDS, base_type
from ..layout import GOAL_MOTION_SIZE, planner_layout
from ..params import table_for_names
from ..spec import velocity_bounds
from ..world import KINDS, WorldKind, by_port

MANIFEST_NAME = "manifest.json"
#: 2: library_sha256, output_bound and the <name>_layout entry point; 3: the dynamic world (goal motion,
#: 10-value obstacle slots, plane and box slots: layout.max_planes/max_boxes/plane_stride/box_stride/
#: goal_motion_size and the ``world`` families), the <name>_world struct and <name>_world_sizes; 4: the base
#: (``layout.base``, ``layout.n_velocity``, ``base``, ``velocities``) and the entry points <name>_velocity_size,
#: <name>_base_type, <name>_velocity_limits, <name>_velocity_command (and <name>_base_world_velocity of a
#: differential drive)
MANIFEST_VERSION = 4

#: (name, value, description). The C macro is ``<NAME>_<name>``; 0 is success, errors are negative.
STATUS_CODES: tuple[tuple[str, int, str], ...] = (
    ("OK", 0, "success"),
    ("ERR_BAD_ARGUMENT", -1, "bad argument: a NULL pointer, or a count (n_obstacles, n_planes, n_boxes) "
                             "outside [0, its number of slots]"),
    ("ERR_NONFINITE_INPUT", -2, "non-finite input: NaN or infinity in q, qdot, goal, the goal motion, the used "
                                "obstacle, plane or box slots or params"),
    ("ERR_NONFINITE_RESULT", -3, "non-finite result: the planner produced NaN or infinity; qddot is set to 0"),
    ("ERR_CONTACT", -4, "contact: a collision sphere penetrates an obstacle, a plane, a box or another sphere; "
                        "qddot is still filled (finite, leaves evaluated at their distance floor)"),
)

def world_families(layout) -> list[dict[str, Any]]:
    """The world kinds of a layout (:attr:`fabgen.layout.Layout.kinds`, in order), for the templates: input port,
    count argument, one slot in words, compiled slots (and the layout key holding them), doubles per slot, the
    names of a slot's values, the values of a disabled slot and the port's documentation."""
    return [{"port": k.port, "count": k.count, "slot": k.slot, "slots_key": k.spec_field,
             "slots": layout.slots(k.port), "stride": k.stride, "fields": list(k.fields), "unused": list(k.unused),
             "doc": layout.input(k.port).doc}
            for k in layout.kinds]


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
    import casadi   # the generator's version (imported here: reading a manifest does not need CasADi)

    return {"fabgen": fabgen_version(), "casadi": casadi.__version__}


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def base_section(spec) -> dict[str, Any]:
    """The planner's base: ``{"type": "fixed"}``, or for a mobile base its type, model, the reference point's
    distance ahead of the axle [m] (``reference_offset``, 0 for a holonomic base) and the bounds
    ``max_velocity`` and ``max_acceleration`` (``linear`` [m/s, m/s^2], ``angular`` [rad/s, rad/s^2]) of the
    spec's base section."""
    b = spec.base
    if b is None:
        return {"type": "fixed"}
    return {"type": b.kind, "model": b.model, "reference_offset": float(b.reference_offset),
            "max_velocity": {"linear": float(b.max_velocity.linear), "angular": float(b.max_velocity.angular)},
            "max_acceleration": {"linear": float(b.max_acceleration.linear),
                                 "angular": float(b.max_acceleration.angular)}}


def velocity_entries(spec, robot, layout) -> list[dict[str, Any]]:
    """The entries of ``qdot`` and ``qddot`` (``layout.n_velocity``), in order: index, name, the bound
    ``|command_i| <= limit`` that ``<name>_velocity_command`` clips to and the planner's output keeps
    (None: not bounded) and its source (:func:`fabgen.spec.velocity_bounds`)."""
    return [{"index": i, "name": n, "limit": None if lim is None else float(lim), "source": src}
            for i, (n, lim, src) in enumerate(velocity_bounds(spec, robot))]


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
        "base": base_section(spec),
        "velocities": velocity_entries(spec, robot, layout),
        "world": world_families(layout),
        "parameters": layout.table.rows(),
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


def file_sha256(path: Path) -> str:
    """The SHA-256 (hex) of a file's bytes, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


#: a manifest is a few tens of KiB; anything far larger is not one
MAX_MANIFEST_BYTES = 4 << 20
#: sizes and offsets are C ints in the library
_C_INT_MAX = 2**31 - 1
#: the output names of the layout (they do not depend on the sizes); the inputs are these and the world's ports
_PORTS = planner_layout(1, 0, 3)
OUTPUT_NAMES = tuple(p.name for p in _PORTS.outputs)


def _fail(path: Path, key: str, problem: str) -> NoReturn:
    raise ManifestError(f"{path}: {key} {problem}; the file was not written by this fabgen or was edited, "
                        f"rebuild the planner with `fabgen build SPEC --out {path.parent} --force`")


#: JSON names of the Python types that ``json.loads`` produces
_JSON_TYPES = {dict: "an object", list: "a list", str: "a string", int: "an integer", float: "a number",
               bool: "a boolean", type(None): "null"}


def _field(path: Path, obj: dict[str, Any], key: str, where: str, kind: type) -> Any:
    """``obj[key]``, checked to be of ``kind`` (dict, list, str or int; a boolean is no integer); errors name
    ``where.key``."""
    name = f"{where}.{key}" if where else key
    if key not in obj:
        _fail(path, name, "is missing")
    v = obj[key]
    if not isinstance(v, kind) or (kind is int and isinstance(v, bool)):
        _fail(path, name, f"must be {_JSON_TYPES[kind]}, got {_described(v)}")
    return v


def _described(v: Any) -> str:
    """``a string 'x'``: the JSON type and the (shortened) value."""
    if v is None:
        return "null"
    return f"{_JSON_TYPES.get(type(v), type(v).__name__)} {_short(v)}"


def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


def _int(path: Path, obj: dict[str, Any], key: str, where: str, low: int, high: int = _C_INT_MAX) -> int:
    v = _field(path, obj, key, where, int)
    if not low <= v <= high:
        _fail(path, f"{where}.{key}", f"must be an integer in [{low}, {high}], got {v}")
    return v


def _dicts(path: Path, obj: dict[str, Any], key: str, where: str) -> list[dict[str, Any]]:
    """A list of objects, each with a string ``name``."""
    items = _field(path, obj, key, where, list)
    name = f"{where}.{key}" if where else key
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            _fail(path, f"{name}[{i}]", f"must be an object, got {_described(item)}")
        _field(path, item, "name", f"{name}[{i}]", str)
    return items


def _names(path: Path, items: list[dict[str, Any]], name: str, want: tuple[str, ...]) -> None:
    got = tuple(item["name"] for item in items)
    if got != want:
        _fail(path, name, f"names are {list(got)}, this fabgen's are {list(want)}")


def _ports(path: Path, obj: dict[str, Any], key: str, where: str, want: tuple[str, ...]) -> list[dict[str, Any]]:
    """Ports ``{name, offset, size}`` with the names ``want`` in order (offsets and sizes are compared with
    the library's own layout by the runtime)."""
    ports = _dicts(path, obj, key, where)
    _names(path, ports, f"{where}.{key}", want)
    for i, p in enumerate(ports):
        _int(path, p, "offset", f"{where}.{key}[{i}]", 0)
        _int(path, p, "size", f"{where}.{key}[{i}]", 0)
    return ports


def check_manifest(m: Any, path: Path) -> dict[str, Any]:
    """Check every key that :class:`fabgen.Planner` reads, its type and range; returns ``m``.

    Types and ranges only: whether the sizes and offsets are the library's is checked against the library
    itself when it is loaded (``<name>_sizes``, ``<name>_layout``). Errors name the key
    (``layout.inputs[1].offset``) and say to rebuild.
    """
    if not isinstance(m, dict):
        _fail(path, "the top level", f"must be a JSON object, got {_JSON_TYPES.get(type(m), type(m).__name__)}")
    version = _field(path, m, "manifest_version", "", int)
    if version != MANIFEST_VERSION:
        raise ManifestError(f"{path} has manifest version {version}, this fabgen reads version "
                            f"{MANIFEST_VERSION}; rebuild the planner with `fabgen build SPEC --out {path.parent}`")
    name = _field(path, m, "name", "", str)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        _fail(path, "name", f"must be a C identifier, got {_short(name)}")
    for key in ("spec_hash", "build_id"):
        _field(path, m, key, "", str)
    versions_ = _field(path, m, "versions", "", dict)
    for key in ("fabgen", "casadi"):
        _field(path, versions_, key, "versions", str)
    digest = _field(path, m, "library_sha256", "", str)
    if not re.fullmatch(r"[0-9a-f]{64}", digest):
        _fail(path, "library_sha256", f"must be 64 lowercase hex digits, got {_short(digest)}")
    files = _field(path, m, "files", "", dict)
    library = _field(path, files, "library", "files", str)
    if library in ("", ".", "..") or "/" in library or "\\" in library or "\0" in library:
        _fail(path, "files.library", f"must be a file name in the planner folder, got {_short(library)}")
    lay = _field(path, m, "layout", "", dict)
    dof = _int(path, lay, "dof", "layout", 1)
    _int(path, lay, "goal_size", "layout", 1)
    kinds = _check_world(path, m, lay)
    _int(path, lay, "goal_motion_size", "layout", GOAL_MOTION_SIZE, GOAL_MOTION_SIZE)
    param_names = _field(path, lay, "param_names", "layout", list)
    try:
        table = table_for_names(param_names)
    except ValueError:
        _fail(path, "layout.param_names", f"are {_short(param_names)}, not the parameter table's names of a "
                                          "fixed-base or a mobile planner of this fabgen")
    _int(path, lay, "n_params", "layout", table.n, table.n)
    _ports(path, lay, "inputs", "layout", ("q", "qdot", "goal", "goal_velocity", "goal_acceleration",
                                           *(k.port for k in kinds), "params"))
    outputs = _ports(path, lay, "outputs", "layout", OUTPUT_NAMES)
    _names(path, _dicts(path, m, "parameters", ""), "parameters", table.names)
    joints = _dicts(path, m, "joints", "")
    if len(joints) != dof:
        _fail(path, "joints", f"lists {len(joints)} joints, layout.dof is {dof}")
    _check_base(path, m, lay, dof)
    influence(m, path)
    diagnostics = _ports(path, m, "diagnostics", "", OUTPUT_NAMES[1:])
    for i, (d, o) in enumerate(zip(diagnostics, outputs[1:])):
        if (d["offset"], d["size"]) != (o["offset"], o["size"]):
            _fail(path, f"diagnostics[{i}]", f"(offset {d['offset']}, size {d['size']}) differs from "
                                             f"layout.outputs[{i + 1}] (offset {o['offset']}, size {o['size']})")
    return m


def influence(m: dict[str, Any], path: Path = Path("manifest.json")) -> float | None:
    """The broad phase's influence distance [m] of a planner (``codegen.stages.influence``, the spec's
    ``influence``), or None where every slot acts; ManifestError for anything but a finite number > 0."""
    codegen = m.get("codegen")
    stages = codegen.get("stages") if isinstance(codegen, dict) else None
    if not isinstance(stages, dict) or "influence" not in stages:
        return None
    return _number(path, stages, "influence", "codegen.stages", 0.0, open_low=True)


def _number(path: Path, obj: dict[str, Any], key: str, where: str, low: float, *, open_low: bool = False) -> float:
    """``obj[key]``, a finite JSON number ``>= low`` (``> low`` with ``open_low``); errors name ``where.key``."""
    name = f"{where}.{key}"
    if key not in obj:
        _fail(path, name, "is missing")
    v = obj[key]
    if (not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v)
            or v < low or (open_low and v == low)):
        _fail(path, name, f"must be a finite number {'>' if open_low else '>='} {low:g}, got {_described(v)}")
    return float(v)


def _check_base(path: Path, m: dict[str, Any], lay: dict[str, Any], dof: int) -> None:
    """``layout.base`` (a base type, :data:`fabgen.bases.BASE_KINDS`), ``layout.n_velocity`` (the type's for
    ``dof``: ``dof``, or ``dof - 1`` for a differential drive), ``base`` (its type the layout's; a mobile base's reference offset and positive velocity
    bounds) and ``velocities`` (``n_velocity`` entries, each limit null or positive). The sizes of ``qdot`` and
    ``qddot`` and ``n_velocity`` are compared with the library's own when it is loaded."""
    kind = _field(path, lay, "base", "layout", str)
    if kind not in BASE_KINDS:
        _fail(path, "layout.base", f"must be one of {', '.join(map(repr, BASE_KINDS))}, got {_short(kind)}")
    bt = base_type(kind)
    want = bt.n_velocity(dof)
    n_velocity = _field(path, lay, "n_velocity", "layout", int)
    if n_velocity != want:
        rule = (f"dof - {dof - want}: u = ({', '.join(bt.actuated)}, the arm's joints)" if bt.mapped else
                "dof: the joint velocities")
        _fail(path, "layout.n_velocity", f"is {n_velocity}, a {kind} planner with layout.dof {dof} has {want} ({rule})")
    base = _field(path, m, "base", "", dict)
    if _field(path, base, "type", "base", str) != kind:
        _fail(path, "base.type", f"is {_short(base['type'])}, layout.base is {kind!r}")
    if bt.mobile:
        _number(path, base, "reference_offset", "base", 0.0)
        bounds = _field(path, base, "max_velocity", "base", dict)
        for key in ("linear", "angular"):
            _number(path, bounds, key, "base.max_velocity", 0.0, open_low=True)
    velocities = _dicts(path, m, "velocities", "")
    if len(velocities) != n_velocity:
        _fail(path, "velocities", f"lists {len(velocities)} entries, layout.n_velocity is {n_velocity}")
    for i, entry in enumerate(velocities):
        if "limit" not in entry:
            _fail(path, f"velocities[{i}].limit", "is missing")
        if entry["limit"] is not None:
            _number(path, entry, "limit", f"velocities[{i}]", 0.0, open_low=True)


def _check_world(path: Path, m: dict[str, Any], lay: dict[str, Any]) -> tuple[WorldKind, ...]:
    """``world``: one entry per compiled world kind (:mod:`fabgen.world`), in layout order, every
    ``always_compiled`` kind among them; each entry's count and slot names are the kind's, its slots and stride
    the layout's (``layout.<spec field>``, ``layout.<slot>_stride``) and its disabled slot ``stride`` finite
    numbers (the templates compile them into the wrapper). Returns the kinds."""
    world = _field(path, m, "world", "", list)
    ports = []
    for i, fam in enumerate(world):
        if not isinstance(fam, dict):
            _fail(path, f"world[{i}]", f"must be an object, got {_described(fam)}")
        ports.append(_field(path, fam, "port", f"world[{i}]", str))
    known = [k.port for k in KINDS]
    order = [known.index(p) for p in ports if p in known]
    required = [k.port for k in KINDS if k.always_compiled]
    if len(order) != len(ports) or order != sorted(set(order)) or not set(required) <= set(ports):
        _fail(path, "world", f"ports are {_short(ports)}; this fabgen's kinds are {known} (in this order, "
                             f"{', '.join(required)} always)")
    kinds = tuple(by_port(p) for p in ports)
    for i, (fam, kind) in enumerate(zip(world, kinds)):
        where = f"world[{i}]"
        for key, want_name in (("count", kind.count), ("slot", kind.slot)):
            if _field(path, fam, key, where, str) != want_name:
                _fail(path, f"{where}.{key}", f"must be {want_name!r}, got {_short(fam[key])}")
        attr = kind.spec_field
        _int(path, lay, attr, "layout", 0)
        _int(path, lay, f"{kind.slot}_stride", "layout", kind.stride, kind.stride)
        slots = _int(path, fam, "slots", where, 0)
        if slots != lay[attr]:
            _fail(path, f"{where}.slots", f"is {slots}, layout.{attr} is {lay[attr]}")
        _int(path, fam, "stride", where, kind.stride, kind.stride)
        unused = _field(path, fam, "unused", where, list)
        if len(unused) != kind.stride or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                 and math.isfinite(v) for v in unused):
            _fail(path, f"{where}.unused", f"must be {kind.stride} finite numbers, got {_short(unused)}")
    return kinds


def load_manifest(planner_dir: str | Path) -> dict[str, Any]:
    """Read and check ``manifest.json`` of a build folder (:func:`check_manifest`); errors say what is wrong
    and how to fix it."""
    d = Path(planner_dir)
    path = d / MANIFEST_NAME
    if not d.is_dir():
        raise ManifestError(f"planner folder {str(d)!r} does not exist; build one with `fabgen build SPEC --out "
                            f"{d}`")
    if not path.is_file():
        raise ManifestError(f"{path} is missing: {d} is not a complete fabgen build (an interrupted build?); "
                            f"rebuild it with `fabgen build SPEC --out {d}`")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_MANIFEST_BYTES + 1)
    except OSError as e:
        raise ManifestError(f"cannot read {path}: {e}") from None
    if len(raw) > MAX_MANIFEST_BYTES:
        raise ManifestError(f"{path} is larger than {MAX_MANIFEST_BYTES >> 20} MiB, it is not a fabgen manifest; "
                            f"rebuild the planner with `fabgen build SPEC --out {d} --force`")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ManifestError(f"{path} is not UTF-8 text (byte {raw[e.start]:#04x} at offset {e.start}); rebuild "
                            f"the planner with `fabgen build SPEC --out {d} --force`") from None
    try:
        m = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as e:
        raise ManifestError(f"{path} is not valid JSON ({e}); rebuild the planner with `fabgen build SPEC --out "
                            f"{d} --force`") from None
    return check_manifest(m, path)
