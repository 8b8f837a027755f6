"""The compiled planner, :class:`Planner`: a build folder loaded (:mod:`fabgen.runtime.loading`) and its C
library called through ctypes: one step, many steps, a velocity command, the base's world velocity and the
forward kinematics.

Calls are cheap: each thread has a preallocated packed input/output buffer (:class:`PlannerBuffers`, the layout
of ``<name>_compute_packed``), so a step copies the small inputs once and makes one foreign call with three
pointers (inputs, the world counts, outputs); the runtime parameters are copied into it only when they change,
and a family or goal motion left out costs a comparison (it is zeroed once, not on every call). Arguments that
are float64 arrays of the right shape take that fast path; anything else is converted and checked by
:mod:`fabgen.runtime.arguments`. A Planner may be shared by threads: ctypes releases the GIL during the call
and the C library is reentrant.
"""

from __future__ import annotations

import ctypes
import os
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

import numpy as np

from ..bases import base_type
from ..codegen.manifest import ManifestError, load_manifest
from ..codegen.manifest import influence as manifest_influence
from ..layout import OBSTACLE_STATIC_STRIDE, WorldInputs
from ..params import ParameterTable, table_for_names
from ..world import KINDS, WorldKind, by_port
from .arguments import batch_rows, param_vector, per_state, real_array, vector, world_rows
from .buffers import PlannerBuffers
from .errors import PlannerError, PlannerLoadError, Status
from .loading import check_library, load_library
from .results import BatchResult, StepResult, VelocityCommand

if TYPE_CHECKING:
    from ..field import DistanceField


class _FieldGrid(ctypes.Structure):
    """The generated C's ``<name>_field_grid``."""

    _fields_ = [("origin", ctypes.c_double * 3), ("resolution", ctypes.c_double), ("dims", ctypes.c_int * 3),
                ("values", ctypes.c_void_p), ("values_f32", ctypes.c_void_p)]

_F64 = np.dtype(np.float64)
_ND = np.ndarray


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
        #: the broad phase's influence distance [m] (the spec's ``influence``), or None: every slot acts
        self.influence: float | None = manifest_influence(m, self.path)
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
        #: the port of the planner's distance-field samples (:mod:`fabgen.world.field`), or None
        self.field_port: str | None = next((k.port for k in self.kinds if k.per_sphere), None)
        self._lib, entry = load_library(self.path, m, self._base_type.mapped, self.field_port is not None)
        for short, fn in entry.items():
            setattr(self, f"_c_{short}", fn)
        check_library(self.path, m, entry, (self.dof, self.max_obstacles, self.goal_size, self.n_params,
                                            self.n_diagnostics, self.max_planes, self.max_boxes, self.n_velocity),
                      self.velocity_limits)
        # sized by the manifest: only now that the library has confirmed its sizes and layout
        self._offsets = {p["name"]: (p["offset"], p["size"]) for p in lay["inputs"]}
        self._n_in = sum(p["size"] for p in lay["inputs"])
        self._n_out = sum(p["size"] for p in lay["outputs"])
        self._shape_q, self._shape_goal, self._shape_params = (self.dof,), (self.goal_size,), (self.n_params,)
        self._shape_u = (self.n_velocity,)
        self._shape_motion = (self.goal_motion_size,)
        self._params = param_vector(params, table=self.table)
        self._params_version = 0
        self._local = threading.local()

    def slots(self, port: str) -> int:
        """Compiled slots of a world kind by its port (0 for a kind the planner does not have)."""
        return self.world_slots.get(by_port(port).port, 0)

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
        vec = param_vector(values, table=self.table)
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
            x = world_rows(x, kind.port, kind.stride, self.world_slots[kind.port], self.name)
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
            buf._goal_velocity[...] = vector(goal_velocity, "goal_velocity", self.goal_motion_size)
        if goal_acceleration is None:
            buf._goal_acceleration[...] = 0.0
        elif (goal_acceleration.__class__ is _ND and goal_acceleration.shape == shape
              and goal_acceleration.dtype is _F64):
            buf._goal_acceleration[...] = goal_acceleration
        else:
            buf._goal_acceleration[...] = vector(goal_acceleration, "goal_acceleration", self.goal_motion_size)
        counts = buf._counts
        for i, port in self._extra_kinds:
            x = None if world is None else world.get(port)
            k = 0 if x is None else self._put_world(buf, i, x)
            if k != counts[i]:
                counts[i] = k
        buf._extras = not (goal_velocity is None and goal_acceleration is None and not world)

    def _call(self, q, qdot, goal, obstacles, params, goal_velocity=None, goal_acceleration=None,
              world: Mapping[str, Any] | None = None) -> tuple[int, PlannerBuffers]:
        """Copy one step's arguments into this thread's buffers (:meth:`_pack`) and run the C planner on them:
        ``(status, buffers)``. The hot path of every single-step call."""
        try:
            buf = self._local.buffers
        except AttributeError:
            buf = self._thread_buffers()
        self._pack(buf, q, qdot, goal, obstacles, params, goal_velocity, goal_acceleration, world)
        return self._c_compute_packed(buf._inp_ptr, buf._counts_ptr, buf._out_ptr), buf

    def _pack(self, buf: PlannerBuffers, q, qdot, goal, obstacles, params, goal_velocity=None,
              goal_acceleration=None, world: Mapping[str, Any] | None = None) -> None:
        """Copy one step's arguments into ``buf`` (shapes and dtypes checked). ``world``: the rows of the other
        world kinds by port (already checked, :meth:`_world_arguments`)."""
        # fast path: float64 ndarrays of the right shape; anything else goes through arguments.vector
        shape_q = self._shape_q
        if q.__class__ is not _ND or q.shape != shape_q or q.dtype is not _F64:
            q = vector(q, "q", self.dof)
        if qdot.__class__ is not _ND or qdot.shape != self._shape_u or qdot.dtype is not _F64:
            qdot = vector(qdot, "qdot", self.n_velocity)
        if goal.__class__ is not _ND or goal.shape != self._shape_goal or goal.dtype is not _F64:
            goal = vector(goal, "goal", self.goal_size)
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
                buf.params[...] = real_array(params, "params")  # finiteness: checked and reported by C
            else:
                buf.params[...] = param_vector(params, base=self._params, table=self.table)
            buf._params_version = -1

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

    def pack_steps(self, goals: np.ndarray, worlds: Sequence[WorldInputs]) -> tuple[np.ndarray, np.ndarray]:
        """The packed inputs of a sequence of steps whose state and parameters a caller fills in itself (the
        simulator's episode in C, :mod:`fabgen.sim.c_runner`): ``(rows, counts)``, ``rows`` (n, inputs) the
        vectors :meth:`step_world` would pass to ``<name>_compute_packed`` for ``goals[i]`` and ``worlds[i]``,
        packed in order as a loop of those calls packs them, with ``q``, ``qdot`` zero and the manual
        parameters; ``counts`` the world kinds' row counts, the same for every step (ValueError when they
        differ, and as :meth:`step_world` for rows it refuses)."""
        buf = PlannerBuffers(self)
        rows = np.empty((len(worlds), self._n_in))
        counts = None
        q, qdot, params = np.zeros(self.dof), np.zeros(self.n_velocity), self.default_params()
        for i, (goal, world) in enumerate(zip(goals, worlds, strict=True)):
            world_rows = world._rows
            for port in self._absent_ports:
                if len(world_rows[port]):
                    self._world_arguments({port: world_rows[port]})
            self._pack(buf, q, qdot, np.ascontiguousarray(goal, dtype=float), world_rows["obstacles"], params,
                       world.goal_velocity, world.goal_acceleration, world_rows)
            rows[i] = buf._inp
            if counts is None:
                counts = buf._counts.copy()
            elif not np.array_equal(counts, buf._counts):
                raise ValueError(f"step {i} has {buf._counts.tolist()} rows of the world kinds, step 0 "
                                 f"{counts.tolist()}: a packed episode keeps its counts")
        return rows, np.zeros(len(self.kinds), dtype=np.intc) if counts is None else counts

    def input_offset(self, port: str) -> int:
        """Where input ``port`` (``q``, ``qdot``, ``params``, a world kind's port, ...) starts in the packed
        input vector."""
        return self._offsets[port][0]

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
        qa = np.ascontiguousarray(real_array(q, "q"), dtype=float)
        if qa.ndim != 2 or qa.shape[1] != self.dof:
            raise ValueError(f"q has shape {qa.shape}, expected (n, {self.dof})")
        n = qa.shape[0]
        qd = np.ascontiguousarray(real_array(qdot, "qdot"), dtype=float)
        if qd.shape != (n, self.n_velocity):
            raise ValueError(f"qdot has shape {qd.shape}, expected {(n, self.n_velocity)}")
        ports: dict[str, tuple[np.ndarray | None, int]] = {"q": (qa, self.dof), "qdot": (qd, self.n_velocity),
                                                           "goal": per_state(goal, "goal", n, self.goal_size)}
        for name, x in (("goal_velocity", goal_velocity), ("goal_acceleration", goal_acceleration)):
            ports[name] = (None, 0) if x is None else per_state(x, name, n, self.goal_motion_size)
        counts = []
        world = self._world_arguments(world)
        for kind in self.kinds:
            x = obstacles if kind.port == "obstacles" else world.get(kind.port)
            arr, k, st = batch_rows(x, kind.port, kind.stride, self.world_slots[kind.port], n, self.name)
            ports[kind.port] = (arr, st)
            counts.append(k)
        if params is None:
            ports["params"] = (self._params.copy(), 0)
        elif isinstance(params, (Mapping, str, os.PathLike, bytes, bytearray)):
            ports["params"] = (param_vector(params, base=self._params, table=self.table), 0)
        else:
            pa = real_array(params, "params")
            ports["params"] = ((param_vector(pa, table=self.table), 0) if pa.ndim == 1 else
                               per_state(pa, "params", n, self.n_params))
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
        u = np.ascontiguousarray(vector(qdot, "qdot", self.n_velocity), dtype=float)
        a = np.ascontiguousarray(vector(qddot, "qddot", self.n_velocity), dtype=float)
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
        qa = np.ascontiguousarray(vector(q, "q", self.dof), dtype=float)
        u = np.ascontiguousarray(vector(qdot, "qdot", self.n_velocity), dtype=float)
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
        qa = np.ascontiguousarray(real_array(q, "q"), dtype=float)
        if qa.shape != (self.dof,):
            raise ValueError(f"q has shape {qa.shape}, expected ({self.dof},)")
        goal = np.empty(self.goal_size)
        status = self._c_forward_kinematics(qa.ctypes.data, goal.ctypes.data)
        if status:
            raise PlannerError(status, self.status_string(status), "forward_kinematics")
        return goal

    def field_samples(self, q, field: "DistanceField") -> np.ndarray:
        """The distance field's slots at configuration ``q``, ``(slots, stride)`` rows for :meth:`compute`'s
        ``field=`` (the library's ``<name>_field_samples``): per collision sphere that checks obstacles, the
        grid's trilinear distance at its centre, gradient, rate 0, Hessian and observed (0 outside the grid's
        box). ``field`` is a :class:`fabgen.field.DistanceField` (checked when it was made: finite values, a
        resolution > 0, 2 .. 4096 samples per axis). ValueError for a planner without ``distance_field``."""
        if self.field_port is None:
            raise ValueError(f"planner {self.name} has no distance field; rebuild it with distance_field: true in "
                             "the spec")
        qa = np.ascontiguousarray(vector(q, "q", self.dof), dtype=float)
        kind = by_port(self.field_port)
        grid = _FieldGrid()
        grid.origin[:] = [float(v) for v in field.origin]
        grid.resolution = float(field.resolution)
        grid.dims[:] = [int(n) for n in field.values.shape]
        values = field.values
        if values.dtype == np.float64:
            grid.values = values.ctypes.data
        else:
            grid.values_f32 = values.ctypes.data
        out = np.empty((self.world_slots[self.field_port], kind.stride))
        status = self._c_field_samples(qa.ctypes.data, ctypes.byref(grid), out.ctypes.data)
        if status:
            raise PlannerError(status, self.status_string(status), "field_samples")
        return out

    def __repr__(self) -> str:
        slots = ", ".join(f"{k.spec_field}={self.world_slots[k.port]}" for k in self.kinds)
        return f"Planner({str(self.path)!r}: {self.name}, dof={self.dof}, {slots}, goal_size={self.goal_size})"
