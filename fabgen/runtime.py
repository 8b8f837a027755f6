"""The ctypes runtime: :class:`Planner` loads a folder written by ``fabgen build`` and calls its C library.

>>> planner = Planner("generated/panda")                       # doctest: +SKIP
>>> qddot = planner.compute(q, qdot, goal, obstacles)          # raises PlannerError on a negative status
>>> qddot = planner.compute(q, qdot, goal, obstacles, goal_velocity=v, planes=planes, boxes=boxes)
>>> status, qddot = planner.try_compute(q, qdot, goal)         # never raises on a planner status
>>> status, qddot = planner.step_world(q, qdot, goal, world)   # a fabgen.layout.WorldInputs (the simulator)
>>> res = planner.compute_batch(Q, QD, goal, obstacles)        # many states, the loop runs in C
>>> command, n_clipped = planner.velocity_command(qdot, qddot, dt)   # qdot + dt qddot, clipped to the limits

The world: obstacles as (k, 10) rows (centre, radius, velocity, acceleration) or (k, 4) rows at rest, planes as
(k, 4) rows (normal, offset), boxes as (k, 7) rows (centre, half extents, yaw), the goal's velocity and
acceleration as (3,) vectors (None: at rest); see :mod:`fabgen.layout`.

A planner on a differential-drive base takes and returns the actuated velocities: ``qdot`` is
``u = (v, omega, qdot_arm)`` and ``qddot`` its rate (:attr:`Planner.n_velocity` entries, ``dof - 1``);
:meth:`Planner.base_world_velocity` gives the base's world velocity ``J_nh(q)[:3] u``. For a velocity-controlled
robot, :meth:`Planner.velocity_command` integrates the output over a control period and clips it to the
limits of :attr:`Planner.velocity_limits` (the base's ``max_velocity``, the arm's velocity limits).

Loading checks the folder before it trusts it: ``manifest.json`` is checked key by key
(:func:`fabgen.codegen.manifest.check_manifest`), the library file's SHA-256 is compared with the manifest's
*before* ``dlopen`` (a truncated or damaged library would crash the process inside the dynamic loader), and
the loaded library's own spec hash, build id, fabgen and CasADi versions, sizes and packed layout
(``<name>_layout``) are compared with the manifest's. Any failure is a :class:`PlannerLoadError` that names
the file and says to rebuild. Inputs are validated for shape and dtype (real numbers: no booleans, complex
or objects) here; finiteness is checked by the C library (no extra pass over the data) and reported as
:class:`PlannerError` naming the offending input.

Calls are cheap: each thread has a preallocated packed input/output buffer (the layout of
``<name>_compute_packed``), so a step copies the small inputs once and makes one foreign call with three
pointers (inputs, the world counts, outputs); the runtime parameters are copied into it only when they change,
and a family or goal motion left out costs a comparison (it is zeroed once, not on every call). A Planner may be
shared by threads: ctypes releases the GIL during the call and the C library is reentrant.
"""

from __future__ import annotations

import ctypes
import enum
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple, Sequence

import numpy as np

from .bases import base_type
from .codegen.manifest import STATUS_CODES, ManifestError, file_sha256, load_manifest
from .layout import OBSTACLE_STATIC_STRIDE, WorldInputs
from .world import KINDS, WorldKind, by_port
from .params import ARM_TABLE, ParameterTable, table_for_names
from .params_file import ParamsFileError, load_params_file

Status = enum.IntEnum("Status", {name.removeprefix("ERR_"): value for name, value, _ in STATUS_CODES})
Status.__doc__ = "Status codes of the generated C API (0: success, negative: error)."

_F64 = np.dtype(np.float64)
_ND = np.ndarray
_c_double_p = ctypes.c_void_p


#: dtype kinds of real numbers: float, signed and unsigned int (not bool, complex, object, strings)
_REAL_KINDS = "fiu"


def _real_array(x: Any, name: str) -> np.ndarray:
    """``x`` as an array of real numbers, or a TypeError naming the argument."""
    a = x if x.__class__ is np.ndarray else np.asarray(x)
    if a.dtype.kind not in _REAL_KINDS:
        raise TypeError(f"{name} has dtype {a.dtype}; pass real numbers (float64 preferred)")
    return a


def _param_vector(values: Any, base: np.ndarray | None = None, table: ParameterTable = ARM_TABLE) -> np.ndarray:
    """A full parameter vector of ``table`` (the planner's) from a dict by name (over ``base``, by default the
    manual values), a vector of ``table.n`` real numbers, None (``base``), or the path of a parameter file (a ``str`` or ``os.PathLike``
    is always a path, never a vector: ``"0.1,0.2"`` is refused).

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
    return table.vector_from(_real_array(arr, "params"))


class PlannerError(RuntimeError):
    """A planner call returned a negative status.

    Attributes:
        status: the status code (a :class:`Status` value when known).
        status_string: the library's description of the status.
    """

    def __init__(self, status: int, status_string: str, detail: str = ""):
        self.status = Status(status) if status in Status._value2member_map_ else status
        self.status_string = status_string
        name = self.status.name if isinstance(self.status, Status) else "UNKNOWN"
        super().__init__(f"planner status {int(status)} ({name}): {status_string}" + (f"; {detail}" if detail else ""))


class PlannerLoadError(RuntimeError):
    """A planner folder that cannot be loaded: missing files, or a library that does not match its manifest."""


@dataclass
class StepResult:
    """One planner step with its diagnostics (see :meth:`Planner.compute_ex`)."""

    status: int
    qddot: np.ndarray
    diagnostics: dict[str, float]

    @property
    def ok(self) -> bool:
        return self.status == 0

    def __getattr__(self, name: str) -> float:
        try:
            return self.__dict__["diagnostics"][name]
        except KeyError:
            raise AttributeError(name) from None


class VelocityCommand(NamedTuple):
    """The command of :meth:`Planner.velocity_command`: ``command, n_clipped = planner.velocity_command(...)``.

    Attributes:
        command: (n_velocity,) ``qdot + dt * qddot``, each entry clipped to ``[-limit_i, limit_i]``.
        n_clipped: how many entries were clipped (0: ``command`` is exactly ``qdot + dt * qddot``).
    """

    command: np.ndarray
    n_clipped: int

    @property
    def clipped(self) -> bool:
        return self.n_clipped > 0


@dataclass
class BatchResult:
    """Many planner steps (see :meth:`Planner.compute_batch`).

    Attributes:
        status: (n,) int32 status per state.
        qddot: (n, n_velocity) accelerations.
        diagnostics: (n, n_diagnostics), columns named by :attr:`diagnostic_names`.
    """

    status: np.ndarray
    qddot: np.ndarray
    diagnostics: np.ndarray
    diagnostic_names: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return bool(np.all(self.status == 0))

    def diagnostic(self, name: str) -> np.ndarray:
        return self.diagnostics[:, self.diagnostic_names.index(name)]


class _View:
    """A named view of a :class:`PlannerBuffers` array: read it and write into it, never rebind it."""

    def __init__(self, slot: str, doc: str):
        self.slot, self.__doc__ = slot, doc

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        return self if obj is None else getattr(obj, self.slot)

    def __set__(self, obj: Any, value: Any) -> None:
        raise AttributeError(f"PlannerBuffers.{self.name} is a view into the buffers the C call reads and writes; "
                             f"write into it (buf.{self.name}[...] = values) instead of replacing it")


class _Count:
    """The count of a world kind in :class:`PlannerBuffers` (``n_obstacles``, ``n_planes``, ``n_boxes``, ...):
    the slots :meth:`PlannerBuffers.step` uses, the first rows of the kind's view; checked when set."""

    def __init__(self, port: str):
        self.port = port
        self.__doc__ = f"The {port} slots step() uses (the first rows of {port})."

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        i = obj.planner._kind_index.get(self.port)
        return 0 if i is None else int(obj._counts[i])

    def __set__(self, obj: Any, k: Any) -> None:
        obj._set_count(self.port, k)


class PlannerBuffers:
    """Preallocated packed inputs and outputs of one planner, for the cheapest calls from Python.

    Write the inputs in place (``buf.q[:] = ...``, ``buf.goal_velocity[:] = v``, ``buf.obstacles[:k] = rows``,
    ``buf.n_obstacles = k``, the same for ``planes`` and ``boxes``), call :meth:`step`, read ``buf.qddot`` and
    ``buf.diagnostics`` (views that the next step overwrites). One foreign call with three pointers
    (``<name>_compute_packed(inputs, counts, outputs)``), nothing copied or checked in :meth:`step`: the counts
    are checked when they are set (integers in [0, slots]) and the C library checks finiteness. Slots beyond a
    count are not read (the library disables them). Not to be shared between threads (each thread makes its
    own with :meth:`Planner.buffers`; :meth:`Planner.compute` does that internally).

    ``params`` holds the planner's parameters and follows :meth:`Planner.set_params`; values written into it
    directly hold until the next ``set_params``.
    """

    __slots__ = ("planner", "_inp", "_out", "_q", "_qdot", "_goal", "_goal_velocity", "_goal_acceleration",
                 *(f"_{k.port}" for k in KINDS), "_params", "_qddot", "_diagnostics", "_counts", "_n_obstacles",
                 "_inp_ptr", "_counts_ptr", "_out_ptr", "_params_version", "_rows", "_static_rows", "_moving_rows",
                 "_extras")

    #: the packed input and output vectors, and views of them by name: written and read in place, never
    #: rebound (``buf.q = x`` would leave the C call reading the old array; it raises AttributeError)
    inp = _View("_inp", "the packed input vector (the layout of <name>_compute_packed)")
    out = _View("_out", "the packed output vector: qddot, then the diagnostics")
    q = _View("_q", "joint positions (a view of inp)")
    qdot = _View("_qdot", "joint velocities (a view of inp)")
    goal = _View("_goal", "the goal (a view of inp)")
    goal_velocity = _View("_goal_velocity", "velocity of the goal position, (3,) (a view of inp)")
    goal_acceleration = _View("_goal_acceleration", "acceleration of the goal position, (3,) (a view of inp)")
    # per world kind: a view ``(slots, stride)`` of its rows and its count (set after the class, from the kinds)
    params = _View("_params", "the runtime parameters (a view of inp)")
    qddot = _View("_qddot", "joint accelerations of the last step (a view of out)")
    diagnostics = _View("_diagnostics", "diagnostics of the last step (a view of out)")

    def __init__(self, planner: "Planner"):
        self.planner = planner
        self._inp = np.zeros(planner._n_in)
        self._out = np.zeros(planner._n_out)
        views = {name: self._inp[off:off + size] for name, (off, size) in planner._offsets.items()}
        self._q, self._qdot, self._goal, self._params = views["q"], views["qdot"], views["goal"], views["params"]
        self._goal_velocity, self._goal_acceleration = views["goal_velocity"], views["goal_acceleration"]
        for kind in KINDS:
            if kind.port in planner._kind_index:
                rows = views[kind.port].reshape(planner.slots(kind.port), kind.stride)
                rows[:] = kind.unused   # a slot beyond its count is never read; disabled all the same
            else:
                rows = np.zeros((0, kind.stride))
            setattr(self, f"_{kind.port}", rows)
        #: the fast path of Planner._call: per compiled kind (in the planner's order), by the shape of the rows
        #: given, (k, stride) (and (k, 4) for obstacles at rest), the view of the first k rows and k,
        #: k = 0 .. slots
        self._rows = tuple({(k, kind.stride): (getattr(self, f"_{kind.port}")[:k], k)
                            for k in range(planner.slots(kind.port) + 1)} for kind in planner.kinds)
        self._static_rows = {(k, OBSTACLE_STATIC_STRIDE): (self._obstacles[:k, :OBSTACLE_STATIC_STRIDE], k)
                             for k in range(planner.max_obstacles + 1)}
        #: rows of obstacles whose velocity and acceleration may be non-zero, and whether a goal motion, planes
        #: or boxes may be set: Planner._call clears them (once) for a call with obstacles at rest or without
        #: those inputs
        self._moving_rows = 0
        self._extras = False
        self._qddot = self._out[:planner.n_velocity]
        self._diagnostics = self._out[planner.n_velocity:]
        self._counts = np.zeros(len(planner.kinds), dtype=np.intc)
        self._n_obstacles = 0   # counts[0], mirrored for the fast path of obstacles
        self._inp_ptr = ctypes.c_void_p(self._inp.ctypes.data)
        self._counts_ptr = ctypes.c_void_p(self._counts.ctypes.data)
        self._out_ptr = ctypes.c_void_p(self._out.ctypes.data)
        self._params_version = -1
        self.sync_params()

    def _set_count(self, port: str, k: Any) -> None:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise TypeError(f"n_{port} must be an integer, got {type(k).__name__} {k!r}")
        slots = self.planner.slots(port)
        if not 0 <= k <= slots:
            raise ValueError(f"n_{port} = {k} is outside [0, {slots}], the {port} slots of planner "
                             f"{self.planner.name}")
        if port == "obstacles":
            self._n_obstacles = int(k)
        if port in self.planner._kind_index:
            self._counts[self.planner._kind_index[port]] = k

    def sync_params(self) -> None:
        """Copy the planner's parameters in (done by :meth:`step` after a ``set_params``)."""
        self._params[:] = self.planner._params
        self._params_version = self.planner._params_version

    def step(self) -> int:
        """Run the planner on the buffers; returns the status (qddot is filled for 0 and CONTACT)."""
        if self._params_version != self.planner._params_version:
            self.sync_params()
        return self.planner._c_compute_packed(self._inp_ptr, self._counts_ptr, self._out_ptr)

    def diagnostics_dict(self) -> dict[str, float]:
        return dict(zip(self.planner.diagnostic_names, self.diagnostics.tolist()))


for _kind in KINDS:
    _view = _View(f"_{_kind.port}", f"(slots, {_kind.stride}) rows of {', '.join(_kind.fields)}; the first "
                                    f"{_kind.count} are used (no rows where the planner has no {_kind.port} slots)")
    _view.__set_name__(PlannerBuffers, _kind.port)
    setattr(PlannerBuffers, _kind.port, _view)
    setattr(PlannerBuffers, _kind.count, _Count(_kind.port))


def _as_path(path_or_build: Any) -> Path:
    return Path(getattr(path_or_build, "dir", path_or_build))


class Planner:
    """A compiled planner, loaded from its build folder.

    Args:
        path: the folder written by ``fabgen build`` (or a :class:`fabgen.codegen.BuildResult`).
        params: initial runtime parameters (a dict by name, a full vector, a parameter file such as the
            ``best.yaml`` of ``fabgen tune``, or None for the manual values).

    Raises:
        PlannerLoadError: missing manifest or library, or a library that does not match the manifest.

    Threads: every call may run concurrently with others (each thread gets its own buffers). ``set_params``
    is not synchronized with calls running in other threads; they see the new values from their next call.
    """

    def __init__(self, path: str | Path | Any,
                 params: Mapping[str, float] | Iterable[float] | str | os.PathLike | None = None):
        self.path = _as_path(path)
        try:
            self.manifest: dict[str, Any] = load_manifest(self.path)
        except ManifestError as e:
            raise PlannerLoadError(str(e)) from None
        m = self.manifest
        self.name: str = m["name"]
        lay = m["layout"]
        self.dof: int = lay["dof"]
        #: entries of qdot and qddot: dof, or dof - 1 for a differential drive (u = (v, omega, qdot_arm))
        self.n_velocity: int = lay["n_velocity"]
        #: the base type's name ("fixed", "holonomic", "diff_drive", ...; :func:`fabgen.bases.base_type`)
        self.base: str = lay["base"]
        self._base_type = base_type(self.base)
        #: the names of the entries of qdot and qddot (a differential drive's "v", "omega", then the arm's joints)
        self.velocity_names: tuple[str, ...] = tuple(v["name"] for v in m["velocities"])
        #: (n_velocity,) the bounds velocity_command clips to (inf: not clipped)
        self.velocity_limits: np.ndarray = np.array([np.inf if v["limit"] is None else v["limit"]
                                                     for v in m["velocities"]])
        self.velocity_limits.flags.writeable = False
        #: the world kinds compiled into the planner, in layout order (:mod:`fabgen.world`)
        self.kinds: tuple[WorldKind, ...] = tuple(by_port(f["port"]) for f in m["world"])
        self._kind_index = {k.port: i for i, k in enumerate(self.kinds)}
        self._extra_kinds = tuple((i, k.port) for i, k in enumerate(self.kinds) if k.port != "obstacles")
        self._absent_ports = tuple(k.port for k in KINDS if k.port not in self._kind_index)
        #: slots by port of every compiled kind (:meth:`slots` for any kind)
        self.world_slots: dict[str, int] = {k.port: lay[k.spec_field] for k in self.kinds}
        self.max_obstacles: int = lay["max_obstacles"]
        self.max_planes: int = lay["max_planes"]
        self.max_boxes: int = lay["max_boxes"]
        self.goal_size: int = lay["goal_size"]
        self.goal_motion_size: int = lay["goal_motion_size"]
        self.n_params: int = lay["n_params"]
        self.obstacle_stride: int = lay["obstacle_stride"]
        self.plane_stride: int = lay["plane_stride"]
        self.box_stride: int = lay["box_stride"]
        self.param_names: tuple[str, ...] = tuple(p["name"] for p in m["parameters"])
        #: the planner's parameter table (the manifest's names are one of fabgen's tables, checked on load)
        self.table: ParameterTable = table_for_names(self.param_names)
        self.joint_names: tuple[str, ...] = tuple(j["name"] for j in m["joints"])
        self.diagnostic_names: tuple[str, ...] = tuple(d["name"] for d in m["diagnostics"])
        self.n_diagnostics = sum(d["size"] for d in m["diagnostics"])
        self.spec_hash: str = m["spec_hash"]
        self._lib = self._load_library()
        self._check_library()
        # sized by the manifest: only now that the library has confirmed its sizes and layout
        self._offsets = {p["name"]: (p["offset"], p["size"]) for p in lay["inputs"]}
        self._n_in = sum(p["size"] for p in lay["inputs"])
        self._n_out = sum(p["size"] for p in lay["outputs"])
        self._shape_q, self._shape_goal, self._shape_params = (self.dof,), (self.goal_size,), (self.n_params,)
        self._shape_u = (self.n_velocity,)
        self._shape_motion = (self.goal_motion_size,)
        self._params = _param_vector(params, table=self.table)
        self._params_version = 0
        self._local = threading.local()

    def slots(self, port: str) -> int:
        """Compiled slots of a world kind by its port (0 for a kind the planner does not have)."""
        return self.world_slots.get(by_port(port).port, 0)

    # ---- loading -------------------------------------------------------------------------------------
    def _rebuild_hint(self) -> str:
        return f"rebuild the planner with `fabgen build SPEC --out {self.path} --force`"

    def _load_library(self) -> ctypes.CDLL:
        """Check the library file's SHA-256 against the manifest, then load it and bind its entry points."""
        lib_path = (self.path / self.manifest["files"]["library"]).resolve()
        if not lib_path.is_file():
            raise PlannerLoadError(f"{lib_path} is missing; rebuild the planner with `fabgen build` into "
                                   f"{self.path}")
        # before dlopen: a truncated or corrupted ELF file can kill the process inside the loader
        try:
            digest = file_sha256(lib_path)
        except OSError as e:
            raise PlannerLoadError(f"cannot read {lib_path}: {e}; {self._rebuild_hint()}") from None
        want = self.manifest["library_sha256"]
        if digest != want:
            raise PlannerLoadError(f"{lib_path} is not the library that {self.path / 'manifest.json'} describes "
                                   f"(SHA-256 {digest[:16]}..., manifest {want[:16]}...): it is damaged, truncated "
                                   f"or from another build; {self._rebuild_hint()}")
        try:
            lib = ctypes.CDLL(str(lib_path))
        except OSError as e:
            raise PlannerLoadError(f"cannot load {lib_path}: {e}; {self._rebuild_hint()}") from None
        n = self.name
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
        if self._base_type.mapped:
            sigs["base_world_velocity"] = (ctypes.c_int, [_c_double_p, _c_double_p, _c_double_p])
        for short, (restype, argtypes) in sigs.items():
            try:
                fn = getattr(lib, f"{n}_{short}")
            except AttributeError:
                raise PlannerLoadError(f"{lib_path} does not export {n}_{short}: it is not the library of planner "
                                       f"{n!r} described by {self.path / 'manifest.json'}; "
                                       f"{self._rebuild_hint()}") from None
            fn.restype, fn.argtypes = restype, argtypes
            setattr(self, f"_c_{short}", fn)
        # the hot path: no argtypes (80 ns less per call); only PlannerBuffers calls it, always with
        # (c_void_p, c_void_p, c_void_p)
        self._c_compute_packed.argtypes = None
        return lib

    def _library_layout(self) -> dict[str, tuple[tuple[int, int], ...]] | None:
        """``{"inputs": ((offset, size), ...), "outputs": ...}`` as compiled into the library, or None when the
        library has another number of inputs or outputs than the manifest."""
        lay = self.manifest["layout"]
        n_in, n_out = len(lay["inputs"]), len(lay["outputs"])
        arrays = [(ctypes.c_int * n)() for n in (n_in, n_in, n_out, n_out)]
        if self._c_layout(arrays[0], arrays[1], n_in, arrays[2], arrays[3], n_out) != 0:
            return None
        return {"inputs": tuple(zip(arrays[0], arrays[1])), "outputs": tuple(zip(arrays[2], arrays[3]))}

    def _check_library(self) -> None:
        """The loaded library's identity, sizes and packed layout against the manifest's."""
        m = self.manifest
        got = {"spec hash": self._c_spec_hash().decode(), "build id": self._c_build_id().decode(),
               "fabgen version": self._c_fabgen_version().decode(),
               "CasADi version": self._c_casadi_version().decode()}
        want = {"spec hash": m["spec_hash"], "build id": m["build_id"], "fabgen version": m["versions"]["fabgen"],
                "CasADi version": m["versions"]["casadi"]}
        sizes = [ctypes.c_int() for _ in range(7)]
        self._c_sizes(*sizes[:5])
        self._c_world_sizes(*sizes[5:])
        got["sizes"] = tuple(s.value for s in sizes) + (self._c_velocity_size(),)
        want["sizes"] = (self.dof, self.max_obstacles, self.goal_size, self.n_params, self.n_diagnostics,
                         self.max_planes, self.max_boxes, self.n_velocity)
        got["base type"], want["base type"] = self._c_base_type().decode(), self.base
        if got["sizes"][-1] == self.n_velocity:   # the library's limits can be read into n_velocity doubles
            limits = np.empty(self.n_velocity)
            self._c_velocity_limits(limits.ctypes.data)
            got["velocity limits"] = limits.tolist()
            want["velocity limits"] = self.velocity_limits.tolist()
        bad = [f"{k}: library {got[k]!r}, manifest {want[k]!r}" for k in want if got[k] != want[k]]
        lay = m["layout"]
        compiled = self._library_layout()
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
            raise PlannerLoadError(f"the library of {self.path} does not match its manifest.json ("
                                   + "; ".join(bad) + "); the folder mixes files of different builds or the "
                                   f"manifest was edited, {self._rebuild_hint()}")

    # ---- parameters ----------------------------------------------------------------------------------
    @property
    def params(self) -> np.ndarray:
        """The current runtime parameter vector (a copy)."""
        return self._params.copy()

    @params.setter
    def params(self, values: Mapping[str, float] | Iterable[float] | str | os.PathLike | None) -> None:
        self.set_params(values)

    def set_params(self, values: Mapping[str, float] | Iterable[float] | str | os.PathLike | None) -> None:
        """Set the runtime parameters: a dict by name (missing names get their manual value), a full vector in
        table order, a parameter file (``best.yaml`` of ``fabgen tune``; a string is always a path) or None
        (the manual values). An unknown name raises KeyError listing the valid ones; values that are not real
        numbers raise TypeError."""
        vec = _param_vector(values, table=self.table)
        self._params[:] = vec
        self._params_version += 1

    def default_params(self) -> np.ndarray:
        """The manual parameter vector of this planner's table."""
        return self.table.manual_vector()

    def status_string(self, status: int) -> str:
        return self._c_status_string(int(status)).decode()

    # ---- argument handling ---------------------------------------------------------------------------
    def buffers(self) -> PlannerBuffers:
        """New preallocated buffers for the fastest stepping loop (see :class:`PlannerBuffers`)."""
        return PlannerBuffers(self)

    def _thread_buffers(self) -> PlannerBuffers:
        try:
            return self._local.buffers
        except AttributeError:
            b = self._local.buffers = PlannerBuffers(self)
            return b

    def _bad_shape(self, x: Any, name: str, size: int) -> np.ndarray:
        """The slow path of argument checks: convert, check dtype and shape, or raise."""
        a = _real_array(x, name)
        if a.shape != (size,):
            raise ValueError(f"{name} has shape {a.shape}, expected ({size},)")
        return a

    def _rows(self, x: Any, port: str, stride: int, slots: int) -> np.ndarray:
        """The slow path of world arguments: ``(k, stride)`` rows from rows, a flat array of ``stride * k``
        values or lists; a kind with rows at rest (obstacles (k, 4), capsules (k, 7)) takes those too (zero
        motion), never flat (ambiguous between the two). Raises ValueError naming the argument, its shape and
        the fix."""
        a = _real_array(x, port)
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
            raise ValueError(f"{rows.shape[0]} {port} given but planner {self.name} has {slots} {port} slots; drop "
                             f"the farthest ones or rebuild with a larger {kind.spec_field} in the spec")
        if rows.shape[1] != stride:
            rows = np.hstack([rows, np.zeros((rows.shape[0], stride - rows.shape[1]))])
        return rows

    def _put_world(self, buf: PlannerBuffers, family: int, x: Any) -> int:
        """Write the rows of the planner's world kind ``family`` (an index of :attr:`kinds`) into ``buf``: its
        count. The fast path takes float64 ndarrays of the kind's row shape (``_call`` takes (k, 4) obstacles
        at rest itself)."""
        if x is None:
            return 0
        views = buf._rows[family]
        rows = views.get(x.shape) if x.__class__ is _ND and x.dtype is _F64 else None
        if rows is None:
            kind = self.kinds[family]
            x = self._rows(x, kind.port, kind.stride, self.world_slots[kind.port])
            rows = views[x.shape]
        view, k = rows
        if k:
            view[...] = x
            if family == 0 and k > buf._moving_rows:
                buf._moving_rows = k
        return k

    def _world_arguments(self, world: dict[str, Any]) -> dict[str, Any]:
        """The world kinds' keyword arguments of a call (``planes=``, ``boxes=``, ``capsules=``, ...) checked:
        TypeError for a name that is no kind, ValueError for rows of a kind the planner has no slots for."""
        for port, x in world.items():
            if port not in self._kind_index:
                if port == "obstacles" or port not in {k.port for k in KINDS}:
                    others = ", ".join(k.port for k in KINDS if k.port != "obstacles")
                    raise TypeError(f"unexpected argument {port}=; the world kinds' arguments are {others}")
                if x is not None and np.size(x):
                    raise ValueError(f"{port} given but planner {self.name} has no {port} slots; rebuild it with "
                                     f"{by_port(port).spec_field} in the spec")
        return world

    def _put_extras(self, buf: PlannerBuffers, goal_velocity: Any, goal_acceleration: Any,
                    world: Mapping[str, Any] | None) -> None:
        """The goal motion and the world kinds other than obstacles (``world`` by port) into ``buf`` (None: zero
        motion, no rows), and ``buf._extras``: whether any of them is set, so that the next call without them
        clears them once."""
        shape = self._shape_motion
        if goal_velocity is None:
            buf._goal_velocity[...] = 0.0
        elif goal_velocity.__class__ is _ND and goal_velocity.shape == shape and goal_velocity.dtype is _F64:
            buf._goal_velocity[...] = goal_velocity
        else:
            buf._goal_velocity[...] = self._bad_shape(goal_velocity, "goal_velocity", self.goal_motion_size)
        if goal_acceleration is None:
            buf._goal_acceleration[...] = 0.0
        elif (goal_acceleration.__class__ is _ND and goal_acceleration.shape == shape
              and goal_acceleration.dtype is _F64):
            buf._goal_acceleration[...] = goal_acceleration
        else:
            buf._goal_acceleration[...] = self._bad_shape(goal_acceleration, "goal_acceleration",
                                                          self.goal_motion_size)
        counts = buf._counts
        for i, port in self._extra_kinds:
            x = None if world is None else world.get(port)
            k = 0 if x is None else self._put_world(buf, i, x)
            if k != counts[i]:
                counts[i] = k
        buf._extras = not (goal_velocity is None and goal_acceleration is None and not world)

    def _call(self, q, qdot, goal, obstacles, params, goal_velocity=None, goal_acceleration=None,
              world: Mapping[str, Any] | None = None) -> tuple[int, PlannerBuffers]:
        """Copy one step's arguments into this thread's buffers (shapes and dtypes checked) and run the C
        planner on them: ``(status, buffers)``. ``world``: the rows of the other world kinds by port (already
        checked, :meth:`_world_arguments`). The hot path of every single-step call."""
        try:
            buf = self._local.buffers
        except AttributeError:
            buf = self._thread_buffers()
        # fast path: float64 ndarrays of the right shape; anything else goes through _bad_shape
        shape_q = self._shape_q
        if q.__class__ is not _ND or q.shape != shape_q or q.dtype is not _F64:
            q = self._bad_shape(q, "q", self.dof)
        if qdot.__class__ is not _ND or qdot.shape != self._shape_u or qdot.dtype is not _F64:
            qdot = self._bad_shape(qdot, "qdot", self.n_velocity)
        if goal.__class__ is not _ND or goal.shape != self._shape_goal or goal.dtype is not _F64:
            goal = self._bad_shape(goal, "goal", self.goal_size)
        buf._q[...] = q
        buf._qdot[...] = qdot
        buf._goal[...] = goal
        if obstacles is None:
            k = 0
        elif obstacles.__class__ is _ND and obstacles.dtype is _F64 and \
                (rows := buf._static_rows.get(obstacles.shape)) is not None:
            # obstacles at rest, inline: the most common call
            view, k = rows
            view[...] = obstacles
            if buf._moving_rows:
                buf._obstacles[:buf._moving_rows, OBSTACLE_STATIC_STRIDE:] = 0.0
                buf._moving_rows = 0
        else:
            k = self._put_world(buf, 0, obstacles)
        # the counts are in range by construction: set the slots, not the checking properties
        if k != buf._n_obstacles:
            buf._n_obstacles = buf._counts[0] = k
        if goal_velocity is not None or goal_acceleration is not None or world:
            self._put_extras(buf, goal_velocity, goal_acceleration, world)
        elif buf._extras:
            self._put_extras(buf, None, None, None)
        if params is None:
            if buf._params_version != self._params_version:
                buf.sync_params()
        else:
            if params.__class__ is _ND and params.shape == self._shape_params and params.dtype is _F64:
                buf._params[...] = params
            elif params.__class__ is _ND and params.shape == self._shape_params:
                buf.params[...] = _real_array(params, "params")  # finiteness: checked and reported by C
            else:
                buf.params[...] = _param_vector(params, base=self._params, table=self.table)
            buf._params_version = -1
        return self._c_compute_packed(buf._inp_ptr, buf._counts_ptr, buf._out_ptr), buf

    def _out(self, out: Any) -> np.ndarray:
        """``out`` checked to receive qddot: a contiguous float64 array of shape (n_velocity,)."""
        if out.__class__ is _ND and out.dtype is _F64 and out.shape == self._shape_u and out.flags.c_contiguous:
            return out
        if not isinstance(out, np.ndarray):
            raise TypeError(f"out is {type(out).__name__}; pass a float64 array of shape ({self.n_velocity},), e.g. "
                            f"np.empty({self.n_velocity})")
        if out.dtype != _F64:
            raise TypeError(f"out has dtype {out.dtype}; pass a float64 array (qddot would be converted)")
        if out.shape != self._shape_u:
            raise ValueError(f"out has shape {out.shape}, expected ({self.n_velocity},)")
        if not out.flags.c_contiguous:
            raise ValueError("out is not contiguous (a strided view); pass a contiguous float64 array, e.g. "
                             f"np.empty({self.n_velocity})")
        return out

    def _detail(self, status: int, buf: PlannerBuffers) -> str:
        if status == Status.NONFINITE_INPUT:
            parts = {"q": buf.q, "qdot": buf.qdot, "goal": buf.goal, "goal_velocity": buf.goal_velocity,
                     "goal_acceleration": buf.goal_acceleration,
                     **{k.port: getattr(buf, k.port)[:buf._counts[i]] for i, k in enumerate(self.kinds)},
                     "params": buf.params}
            bad = [f"{k} at {np.argwhere(~np.isfinite(v)).tolist()}" for k, v in parts.items()
                   if not np.all(np.isfinite(v))]
            return "non-finite values in " + ", ".join(bad)
        if status == Status.CONTACT:
            return "use try_compute() or compute_ex() to get the (finite) qddot anyway"
        return ""

    # ---- calls ---------------------------------------------------------------------------------------
    def try_compute(self, q, qdot, goal, obstacles=None, params=None, *, goal_velocity=None, goal_acceleration=None,
                    out: np.ndarray | None = None, **world: Any) -> tuple[int, np.ndarray]:
        """One step without raising on a planner status: ``(status, qddot)``; the arguments of :meth:`compute`.

        ``qddot`` is filled for status 0 and for :attr:`Status.CONTACT`, zero otherwise. ``out`` (a contiguous
        float64 array of shape (dof,); anything else raises TypeError or ValueError) receives qddot instead of
        a new array. Shape and dtype errors still raise.
        """
        if out is not None:
            out = self._out(out)
        status, buf = self._call(q, qdot, goal, obstacles, params, goal_velocity, goal_acceleration,
                                 self._world_arguments(world) if world else None)
        if out is None:
            return status, buf._qddot.copy()
        out[...] = buf._qddot
        return status, out

    def compute(self, q, qdot, goal, obstacles=None, params=None, *, goal_velocity=None, goal_acceleration=None,
                out: np.ndarray | None = None, **world: Any) -> np.ndarray:
        """Joint accelerations for the state (q, qdot), the goal and the world.

        Args:
            q, qdot: (dof,). goal: (goal_size,).
            obstacles: (k, 10) rows of x, y, z, radius, velocity vx, vy, vz, acceleration ax, ay, az, or (k, 4)
                rows of x, y, z, radius (obstacles at rest); k <= max_obstacles; None: no obstacle. A flat array is
                refused (4 or 10 values per obstacle would be ambiguous).
            params: a vector, a dict by name applied over the planner's params, or the path of a parameter file
                (read on every call: use :meth:`set_params` in a loop), for this call only [the planner's].
            goal_velocity, goal_acceleration: (3,) of the goal position; None is zero (a goal at rest).
            out: as in :meth:`try_compute`.
            world: the rows of the other world kinds by port (:mod:`fabgen.world`), None or absent: none, e.g.
                ``planes``: (k, 4) rows of nx, ny, nz, d (free side n . p >= d), k <= max_planes;
                ``boxes``: (k, 7) rows of centre x, y, z, half extents hx, hy, hz, yaw, k <= max_boxes;
                ``capsules``: (k, 13) rows of end points, radius, velocity, acceleration or (k, 7) at rest.

        Raises:
            PlannerError: on any negative status (contact included; see :meth:`try_compute`).
            ValueError, TypeError: bad shapes or dtypes (booleans, complex numbers and objects are refused), an
                argument that is no world kind, rows of a kind the planner has no slots for.
        """
        if out is not None:
            out = self._out(out)
        status, buf = self._call(q, qdot, goal, obstacles, params, goal_velocity, goal_acceleration,
                                 self._world_arguments(world) if world else None)
        if status:
            raise PlannerError(status, self.status_string(status), self._detail(status, buf))
        if out is None:
            return buf._qddot.copy()
        out[...] = buf._qddot
        return out

    __call__ = compute

    def compute_ex(self, q, qdot, goal, obstacles=None, params=None, *, goal_velocity=None, goal_acceleration=None,
                   **world: Any) -> StepResult:
        """One step with its diagnostics (contact, min_distance, alpha_ex, alpha_le, beta); the arguments of
        :meth:`compute`; never raises on a planner status (check ``.status``)."""
        status, buf = self._call(q, qdot, goal, obstacles, params, goal_velocity, goal_acceleration,
                                 self._world_arguments(world) if world else None)
        return StepResult(status, buf.qddot.copy(), buf.diagnostics_dict())

    def step_world(self, q, qdot, goal, world: WorldInputs, params=None,
                   out: np.ndarray | None = None) -> tuple[int, np.ndarray]:
        """One step on a :class:`fabgen.layout.WorldInputs` (the simulator's call): ``(status, qddot)`` as
        :meth:`try_compute` with the world's goal motion and the rows of every world kind; never raises on a
        planner status (ValueError for rows of a kind the planner has no slots for). ``params`` and ``out`` as
        in :meth:`compute`."""
        if not isinstance(world, WorldInputs):
            raise TypeError(f"world is {type(world).__name__}; pass a fabgen.layout.WorldInputs (rows per world "
                            "family and the goal motion)")
        if out is not None:
            out = self._out(out)
        rows = world._rows
        for port in self._absent_ports:
            if len(rows[port]):
                self._world_arguments({port: rows[port]})
        status, buf = self._call(q, qdot, goal, rows["obstacles"], params, world.goal_velocity,
                                 world.goal_acceleration, rows)
        if out is None:
            return status, buf._qddot.copy()
        out[...] = buf._qddot
        return status, out

    def compute_batch(self, q, qdot, goal, obstacles=None, params=None, *, goal_velocity=None,
                      goal_acceleration=None, **world: Any) -> BatchResult:
        """Many steps in one C call.

        Args:
            q, qdot: (n, dof).
            goal: (goal_size,) shared or (n, goal_size).
            obstacles and the other world kinds by port (``planes``, ``boxes``, ...): None, rows shared by all
                states (the forms of :meth:`compute`), or (n, k, stride) per state (obstacles also (n, k, 4) at
                rest); every state uses k slots (pad a state that has fewer with disabled rows: radius 0, a zero
                normal, a zero half extent).
            goal_velocity, goal_acceleration: None (zero), (3,) shared or (n, 3) per state.
            params: None (the planner's), a dict, a vector (n_params,) or a parameter file shared, or
                (n, n_params) per state.

        Returns a :class:`BatchResult`; per-state statuses never raise.
        """
        qa = np.ascontiguousarray(_real_array(q, "q"), dtype=float)
        if qa.ndim != 2 or qa.shape[1] != self.dof:
            raise ValueError(f"q has shape {qa.shape}, expected (n, {self.dof})")
        n = qa.shape[0]
        qd = np.ascontiguousarray(_real_array(qdot, "qdot"), dtype=float)
        if qd.shape != (n, self.n_velocity):
            raise ValueError(f"qdot has shape {qd.shape}, expected {(n, self.n_velocity)}")
        ports: dict[str, tuple[np.ndarray | None, int]] = {"q": (qa, self.dof), "qdot": (qd, self.n_velocity),
                                                           "goal": self._per_state(goal, "goal", n, self.goal_size)}
        for name, x in (("goal_velocity", goal_velocity), ("goal_acceleration", goal_acceleration)):
            ports[name] = (None, 0) if x is None else self._per_state(x, name, n, self.goal_motion_size)
        counts = []
        world = self._world_arguments(world)
        for kind in self.kinds:
            x = obstacles if kind.port == "obstacles" else world.get(kind.port)
            arr, k, st = self._batch_rows(x, kind.port, kind.stride, self.world_slots[kind.port], n)
            ports[kind.port] = (arr, st)
            counts.append(k)
        if params is None:
            ports["params"] = (self._params.copy(), 0)
        elif isinstance(params, (Mapping, str, os.PathLike, bytes, bytearray)):
            ports["params"] = (_param_vector(params, base=self._params, table=self.table), 0)
        else:
            pa = _real_array(params, "params")
            ports["params"] = ((_param_vector(pa, table=self.table), 0) if pa.ndim == 1 else
                               self._per_state(pa, "params", n, self.n_params))
        names = tuple(self._offsets)
        inputs = (ctypes.c_void_p * len(names))(*(None if ports[k][0] is None else ports[k][0].ctypes.data
                                                  for k in names))
        strides = (ctypes.c_ssize_t * len(names))(*(ports[k][1] for k in names))
        c_counts = (ctypes.c_int * len(counts))(*counts)
        qddot = np.empty((n, self.n_velocity))
        diag = np.empty((n, self.n_diagnostics))
        status = np.empty(n, dtype=np.intc)
        rc = self._c_compute_batch(n, inputs, strides, c_counts, qddot.ctypes.data, diag.ctypes.data,
                                   status.ctypes.data)
        if rc == Status.BAD_ARGUMENT:  # pragma: no cover - shapes are checked above
            raise PlannerError(rc, self.status_string(rc), "compute_batch arguments")
        return BatchResult(status, qddot, diag, self.diagnostic_names)

    def _batch_rows(self, x: Any, port: str, stride: int, slots: int, n: int) -> tuple[np.ndarray | None, int, int]:
        """A world family of :meth:`compute_batch`: ``(contiguous array or None, k, per-state stride in doubles)``
        from None, shared rows or (n, k, stride) per state (obstacles also (n, k, 4) at rest)."""
        if x is None:
            return None, 0, 0
        a = _real_array(x, port)
        kind = by_port(port)
        static = kind.static_stride is not None and a.shape[-1:] == (kind.static_stride,)
        if a.ndim == 3 and a.shape[0] == n and (a.shape[2] == stride or static):
            k = a.shape[1]
            if k > slots:
                raise ValueError(f"{k} {port} per state but planner {self.name} has {slots} {port} slots; rebuild "
                                 f"with a larger {kind.spec_field} in the spec")
            if static:
                a = np.concatenate([a, np.zeros((n, k, stride - kind.static_stride))], axis=2)
            return np.ascontiguousarray(a, dtype=float), k, k * stride
        if a.ndim == 3:
            widths = f"{stride} (or {kind.static_stride})" if kind.static_stride else str(stride)
            raise ValueError(f"{port} has shape {a.shape}; pass (k, {widths}) rows shared by all states or "
                             f"({n}, k, {widths}) per state, k <= {slots}")
        rows = np.ascontiguousarray(self._rows(a, port, stride, slots), dtype=float)
        return rows, rows.shape[0], 0

    def _per_state(self, x: Any, name: str, n: int, size: int) -> tuple[np.ndarray, int]:
        a = np.ascontiguousarray(_real_array(x, name), dtype=float)
        if a.shape == (size,):
            return a, 0
        if a.shape == (n, size):
            return a, size
        raise ValueError(f"{name} has shape {a.shape}, expected ({size},) shared or ({n}, {size}) per state")

    def velocity_command(self, qdot, qddot, dt: float) -> VelocityCommand:
        """The command of a velocity-controlled robot for the next control period of ``dt`` seconds:
        ``qdot + dt * qddot`` (for a differential drive ``u + dt udot``), each entry clipped to
        ``[-limit_i, limit_i]`` of :attr:`velocity_limits` (the base's ``max_velocity``, the arm's velocity
        limits; the library's ``<name>_velocity_command``).

        Args:
            qdot, qddot: (n_velocity,) the state's velocities and the planner's output.
            dt: the control period [s], a finite number > 0.

        Returns a :class:`VelocityCommand` ``(command, n_clipped)``.

        Raises:
            ValueError: ``dt`` not a finite number > 0, or a wrong shape. TypeError: not real numbers.
            PlannerError: NaN or infinity in ``qdot`` or ``qddot`` (``NONFINITE_INPUT``), or an overflow in an
                entry without a limit (``NONFINITE_RESULT``).
        """
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise TypeError(f"dt is {type(dt).__name__} {dt!r}; pass the control period in seconds, a number > 0")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r}: the control period must be a finite number of seconds > 0")
        u = np.ascontiguousarray(self._bad_shape(qdot, "qdot", self.n_velocity), dtype=float)
        a = np.ascontiguousarray(self._bad_shape(qddot, "qddot", self.n_velocity), dtype=float)
        command = np.empty(self.n_velocity)
        status = self._c_velocity_command(u.ctypes.data, a.ctypes.data, float(dt), command.ctypes.data)
        if status < 0:
            bad = [f"{k} at {np.flatnonzero(~np.isfinite(v)).tolist()}" for k, v in (("qdot", u), ("qddot", a))
                   if not np.all(np.isfinite(v))]
            raise PlannerError(status, self.status_string(status),
                               "velocity_command: " + ("non-finite values in " + ", ".join(bad) if bad else
                                                       "qdot + dt * qddot overflowed in an entry without a limit"))
        return VelocityCommand(command, int(status))

    def base_world_velocity(self, q, qdot) -> np.ndarray:
        """The base's velocity in the world frame, ``(xdot, ydot, yawdot)`` of the coordinates ``q[:3]``: for a
        differential drive ``J_nh(q)[:3] u = (v cos(yaw) - l omega sin(yaw), v sin(yaw) + l omega cos(yaw),
        omega)`` with ``u = qdot`` (the library's ``<name>_base_world_velocity``); for a holonomic base
        ``qdot[:3]``, already its world velocity. ValueError for a fixed base, which has none."""
        if not self._base_type.mobile:
            raise ValueError(f"planner {self.name} has a fixed base: it has no base velocity (base_world_velocity "
                             "is for planners on a mobile base)")
        qa = np.ascontiguousarray(self._bad_shape(q, "q", self.dof), dtype=float)
        u = np.ascontiguousarray(self._bad_shape(qdot, "qdot", self.n_velocity), dtype=float)
        if not self._base_type.mapped:   # u is the joints' velocity: the base's world velocity first
            return u[:3].copy()
        out = np.empty(3)
        status = self._c_base_world_velocity(qa.ctypes.data, u.ctypes.data, out.ctypes.data)
        if status:
            raise PlannerError(status, self.status_string(status), "base_world_velocity (yaw = q[2], v = qdot[0], "
                                                                   "omega = qdot[1])")
        return out

    def forward_kinematics(self, q) -> np.ndarray:
        """The goal vector at which ``q`` has zero attractor error (end-effector position, then the tool axis
        direction when the planner has an orientation goal)."""
        qa = np.ascontiguousarray(_real_array(q, "q"), dtype=float)
        if qa.shape != (self.dof,):
            raise ValueError(f"q has shape {qa.shape}, expected ({self.dof},)")
        goal = np.empty(self.goal_size)
        status = self._c_forward_kinematics(qa.ctypes.data, goal.ctypes.data)
        if status:
            raise PlannerError(status, self.status_string(status), "forward_kinematics")
        return goal

    def __repr__(self) -> str:
        slots = ", ".join(f"{k.spec_field}={self.world_slots[k.port]}" for k in self.kinds)
        return f"Planner({str(self.path)!r}: {self.name}, dof={self.dof}, {slots}, goal_size={self.goal_size})"


__all__ = ["Planner", "PlannerError", "PlannerLoadError", "Status", "StepResult", "BatchResult", "VelocityCommand"]
