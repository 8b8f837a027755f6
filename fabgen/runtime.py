"""The ctypes runtime: :class:`Planner` loads a folder written by ``fabgen build`` and calls its C library.

>>> planner = Planner("generated/panda")                       # doctest: +SKIP
>>> qddot = planner.compute(q, qdot, goal, obstacles)          # raises PlannerError on a negative status
>>> status, qddot = planner.try_compute(q, qdot, goal)         # never raises on a planner status
>>> res = planner.compute_batch(Q, QD, goal, obstacles)        # many states, the loop runs in C

Loading checks the folder before it trusts it: ``manifest.json`` is checked key by key
(:func:`fabgen.codegen.manifest.check_manifest`), the library file's SHA-256 is compared with the manifest's
*before* ``dlopen`` (a truncated or damaged library would crash the process inside the dynamic loader), and
the loaded library's own spec hash, build id, fabgen and CasADi versions, sizes and packed layout
(``<name>_layout``) are compared with the manifest's. Any failure is a :class:`PlannerLoadError` that names
the file and says to rebuild. Inputs are validated for shape and dtype (real numbers: no booleans, complex
or objects) here; finiteness is checked by the C library (no extra pass over the data) and reported as
:class:`PlannerError` naming the offending input.

Calls are cheap: each thread has a preallocated packed input/output buffer (the layout of
``<name>_compute_packed``), so a step copies the small inputs once and makes one foreign call with two
pointers; the runtime parameters are copied into it only when they change. A Planner may be shared by
threads: ctypes releases the GIL during the call and the C library is reentrant.
"""

from __future__ import annotations

import ctypes
import enum
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .codegen.manifest import STATUS_CODES, ManifestError, file_sha256, load_manifest
from .params import N_PARAMS, vector_from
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


def _param_vector(values: Any, base: np.ndarray | None = None) -> np.ndarray:
    """A full parameter vector from a dict by name (over ``base``, by default the manual values), a vector
    of N_PARAMS real numbers, None (``base``), or the path of a parameter file (a ``str`` or ``os.PathLike``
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
                                  f"writes best.yaml); pass values as a dict by name or a vector of {N_PARAMS} "
                                  "numbers")
        return load_params_file(values)
    if values is None:
        return vector_from(None, base=base)
    if isinstance(values, Mapping):
        return vector_from(values, base=base)   # values by name: real numbers, checked there
    if isinstance(values, (bytes, bytearray, set, frozenset)) or not isinstance(values, (Sequence, np.ndarray)):
        raise TypeError(f"params is {type(values).__name__}; pass a dict by name, a vector of {N_PARAMS} "
                        "numbers or the path of a parameter file")
    arr = values if isinstance(values, np.ndarray) else np.asarray(list(values))
    return vector_from(_real_array(arr, "params"))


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


@dataclass
class BatchResult:
    """Many planner steps (see :meth:`Planner.compute_batch`).

    Attributes:
        status: (n,) int32 status per state.
        qddot: (n, dof) accelerations.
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


class PlannerBuffers:
    """Preallocated packed inputs and outputs of one planner, for the cheapest calls from Python.

    Write the inputs in place (``buf.q[:] = ...``, ``buf.obstacles[:k] = rows``, ``buf.n_obstacles = k``),
    call :meth:`step`, read ``buf.qddot`` and ``buf.diagnostics`` (views that the next step overwrites). One
    foreign call with two pointers, nothing copied or checked in :meth:`step`: ``n_obstacles`` is checked
    when it is set (an integer in [0, max_obstacles]) and the C library checks finiteness. Not to be shared
    between threads (each thread makes its own with :meth:`Planner.buffers`; :meth:`Planner.compute` does
    that internally).

    ``params`` holds the planner's parameters and follows :meth:`Planner.set_params`; values written into it
    directly hold until the next ``set_params``.
    """

    __slots__ = ("planner", "_inp", "_out", "_q", "_qdot", "_goal", "_obstacles", "_params", "_qddot",
                 "_diagnostics", "_n_obstacles", "_inp_ptr", "_out_ptr", "_params_version", "_obstacle_rows")

    #: the packed input and output vectors, and views of them by name: written and read in place, never
    #: rebound (``buf.q = x`` would leave the C call reading the old array; it raises AttributeError)
    inp = _View("_inp", "the packed input vector (the layout of <name>_compute_packed)")
    out = _View("_out", "the packed output vector: qddot, then the diagnostics")
    q = _View("_q", "joint positions (a view of inp)")
    qdot = _View("_qdot", "joint velocities (a view of inp)")
    goal = _View("_goal", "the goal (a view of inp)")
    obstacles = _View("_obstacles", "(max_obstacles, 4) rows of x, y, z, radius; the first n_obstacles are used")
    params = _View("_params", "the runtime parameters (a view of inp)")
    qddot = _View("_qddot", "joint accelerations of the last step (a view of out)")
    diagnostics = _View("_diagnostics", "diagnostics of the last step (a view of out)")

    def __init__(self, planner: "Planner"):
        self.planner = planner
        self._inp = np.zeros(planner._n_in)
        self._out = np.zeros(planner._n_out)
        views = {name: self._inp[off:off + size] for name, (off, size) in planner._offsets.items()}
        self._q, self._qdot, self._goal, self._params = views["q"], views["qdot"], views["goal"], views["params"]
        self._obstacles = views["obstacles"].reshape(planner.max_obstacles, planner.obstacle_stride)
        self._obstacle_rows = [self._obstacles[:k] for k in range(planner.max_obstacles + 1)]
        self._qddot = self._out[:planner.dof]
        self._diagnostics = self._out[planner.dof:]
        self._n_obstacles = 0
        self._inp_ptr = ctypes.c_void_p(self._inp.ctypes.data)
        self._out_ptr = ctypes.c_void_p(self._out.ctypes.data)
        self._params_version = -1
        self.sync_params()

    @property
    def n_obstacles(self) -> int:
        """The obstacle slots :meth:`step` uses (the first rows of :attr:`obstacles`)."""
        return self._n_obstacles

    @n_obstacles.setter
    def n_obstacles(self, k: int) -> None:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise TypeError(f"n_obstacles must be an integer, got {type(k).__name__} {k!r}")
        if not 0 <= k <= self.planner.max_obstacles:
            raise ValueError(f"n_obstacles = {k} is outside [0, {self.planner.max_obstacles}], the obstacle slots "
                             f"of planner {self.planner.name}")
        self._n_obstacles = int(k)

    def sync_params(self) -> None:
        """Copy the planner's parameters in (done by :meth:`step` after a ``set_params``)."""
        self._params[:] = self.planner._params
        self._params_version = self.planner._params_version

    def step(self) -> int:
        """Run the planner on the buffers; returns the status (qddot is filled for 0 and CONTACT)."""
        if self._params_version != self.planner._params_version:
            self.sync_params()
        return self.planner._c_compute_packed(self._inp_ptr, self._n_obstacles, self._out_ptr)

    def diagnostics_dict(self) -> dict[str, float]:
        return dict(zip(self.planner.diagnostic_names, self.diagnostics.tolist()))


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
        self.max_obstacles: int = lay["max_obstacles"]
        self.goal_size: int = lay["goal_size"]
        self.n_params: int = lay["n_params"]
        self.obstacle_stride: int = lay["obstacle_stride"]
        self.param_names: tuple[str, ...] = tuple(p["name"] for p in m["parameters"])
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
        #: the (k, 4) obstacle shapes of the fast path, k = 0 .. max_obstacles
        self._obstacle_shapes = frozenset((k, self.obstacle_stride) for k in range(self.max_obstacles + 1))
        self._params = _param_vector(params)
        self._params_version = 0
        self._local = threading.local()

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
            "compute_packed": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]),
            "compute_batch": (ctypes.c_int, [ctypes.c_int, _c_double_p, ctypes.c_ssize_t, _c_double_p,
                                             ctypes.c_ssize_t, _c_double_p, ctypes.c_ssize_t, _c_double_p,
                                             ctypes.c_int, ctypes.c_ssize_t, _c_double_p, ctypes.c_ssize_t,
                                             _c_double_p, _c_double_p, _c_double_p]),
            "forward_kinematics": (ctypes.c_int, [_c_double_p, _c_double_p]),
            "status_string": (ctypes.c_char_p, [ctypes.c_int]),
            "spec_hash": (ctypes.c_char_p, []),
            "build_id": (ctypes.c_char_p, []),
            "fabgen_version": (ctypes.c_char_p, []),
            "casadi_version": (ctypes.c_char_p, []),
            "sizes": (None, [int_p] * 5),
            "layout": (ctypes.c_int, [int_p, int_p, ctypes.c_int, int_p, int_p, ctypes.c_int]),
        }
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
        # (c_void_p, int, c_void_p)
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
        sizes = [ctypes.c_int() for _ in range(5)]
        self._c_sizes(*sizes)
        got["sizes"] = tuple(s.value for s in sizes)
        want["sizes"] = (self.dof, self.max_obstacles, self.goal_size, self.n_params, self.n_diagnostics)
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
        vec = _param_vector(values)
        self._params[:] = vec
        self._params_version += 1

    def default_params(self) -> np.ndarray:
        return vector_from(None)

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

    def _put_obstacles(self, buf: PlannerBuffers, obstacles: Any) -> int:
        a = _real_array(obstacles, "obstacles")
        s = self.obstacle_stride
        if a.ndim == 2 and a.shape[1] == s:
            k = a.shape[0]
        elif a.ndim == 1 and a.shape[0] % s == 0:
            k = a.shape[0] // s
            a = a.reshape(k, s)
        else:
            raise ValueError(f"obstacles has shape {a.shape}; pass (k, {s}) rows of x, y, z, radius with "
                             f"k <= {self.max_obstacles}, or a flat array of {s}*k values")
        if k > self.max_obstacles:
            raise ValueError(f"{k} obstacles given but planner {self.name} has {self.max_obstacles} slots; "
                             f"drop the farthest ones or rebuild with a larger max_obstacles")
        if k:
            buf.obstacles[:k] = a
        return k

    def _call(self, q, qdot, goal, obstacles, params) -> tuple[int, PlannerBuffers]:
        """Copy one step's arguments into this thread's buffers (shapes and dtypes checked) and run the C
        planner on them: ``(status, buffers)``. The hot path of every single-step call."""
        try:
            buf = self._local.buffers
        except AttributeError:
            buf = self._thread_buffers()
        # fast path: float64 ndarrays of the right shape; anything else goes through _bad_shape
        shape_q = self._shape_q
        if q.__class__ is not _ND or q.shape != shape_q or q.dtype is not _F64:
            q = self._bad_shape(q, "q", self.dof)
        if qdot.__class__ is not _ND or qdot.shape != shape_q or qdot.dtype is not _F64:
            qdot = self._bad_shape(qdot, "qdot", self.dof)
        if goal.__class__ is not _ND or goal.shape != self._shape_goal or goal.dtype is not _F64:
            goal = self._bad_shape(goal, "goal", self.goal_size)
        buf._q[...] = q
        buf._qdot[...] = qdot
        buf._goal[...] = goal
        # the counts below are in range by construction: set the slot, not the checking property
        if obstacles is None:
            buf._n_obstacles = 0
        elif obstacles.__class__ is _ND and obstacles.shape in self._obstacle_shapes and obstacles.dtype is _F64:
            k = buf._n_obstacles = obstacles.shape[0]
            buf._obstacle_rows[k][...] = obstacles
        else:
            buf._n_obstacles = self._put_obstacles(buf, obstacles)
        if params is None:
            if buf._params_version != self._params_version:
                buf.sync_params()
        else:
            if params.__class__ is _ND and params.shape == self._shape_params and params.dtype is _F64:
                buf._params[...] = params
            elif params.__class__ is _ND and params.shape == self._shape_params:
                buf.params[...] = _real_array(params, "params")  # finiteness: checked and reported by C
            else:
                buf.params[...] = _param_vector(params, base=self._params)
            buf._params_version = -1
        return self._c_compute_packed(buf._inp_ptr, buf._n_obstacles, buf._out_ptr), buf

    def _out(self, out: Any) -> np.ndarray:
        """``out`` checked to receive qddot: a contiguous float64 array of shape (dof,)."""
        if out.__class__ is _ND and out.dtype is _F64 and out.shape == self._shape_q and out.flags.c_contiguous:
            return out
        if not isinstance(out, np.ndarray):
            raise TypeError(f"out is {type(out).__name__}; pass a float64 array of shape ({self.dof},), e.g. "
                            f"np.empty({self.dof})")
        if out.dtype != _F64:
            raise TypeError(f"out has dtype {out.dtype}; pass a float64 array (qddot would be converted)")
        if out.shape != self._shape_q:
            raise ValueError(f"out has shape {out.shape}, expected ({self.dof},)")
        if not out.flags.c_contiguous:
            raise ValueError("out is not contiguous (a strided view); pass a contiguous float64 array, e.g. "
                             f"np.empty({self.dof})")
        return out

    def _detail(self, status: int, buf: PlannerBuffers) -> str:
        if status == Status.NONFINITE_INPUT:
            parts = {"q": buf.q, "qdot": buf.qdot, "goal": buf.goal, "obstacles": buf.obstacles[:buf.n_obstacles],
                     "params": buf.params}
            bad = [f"{k} at {np.argwhere(~np.isfinite(v)).tolist()}" for k, v in parts.items()
                   if not np.all(np.isfinite(v))]
            return "non-finite values in " + ", ".join(bad)
        if status == Status.CONTACT:
            return "use try_compute() or compute_ex() to get the (finite) qddot anyway"
        return ""

    # ---- calls ---------------------------------------------------------------------------------------
    def try_compute(self, q, qdot, goal, obstacles=None, params=None, *,
                    out: np.ndarray | None = None) -> tuple[int, np.ndarray]:
        """One step without raising on a planner status: ``(status, qddot)``.

        ``qddot`` is filled for status 0 and for :attr:`Status.CONTACT`, zero otherwise. ``out`` (a contiguous
        float64 array of shape (dof,); anything else raises TypeError or ValueError) receives qddot instead of
        a new array. Shape and dtype errors still raise.
        """
        if out is not None:
            out = self._out(out)
        status, buf = self._call(q, qdot, goal, obstacles, params)
        if out is None:
            return status, buf._qddot.copy()
        out[...] = buf._qddot
        return status, out

    def compute(self, q, qdot, goal, obstacles=None, params=None, *, out: np.ndarray | None = None) -> np.ndarray:
        """Joint accelerations for the state (q, qdot), the goal and obstacles ((k, 4) rows of x, y, z, radius,
        k <= max_obstacles, or None). ``params``: a vector, a dict by name applied over the planner's params,
        or the path of a parameter file (read on every call: use :meth:`set_params` in a loop), for this call
        only [the planner's params]. ``out``: as in :meth:`try_compute`.

        Raises:
            PlannerError: on any negative status (contact included; see :meth:`try_compute`).
            ValueError, TypeError: bad shapes or dtypes (booleans, complex numbers and objects are refused).
        """
        if out is not None:
            out = self._out(out)
        status, buf = self._call(q, qdot, goal, obstacles, params)
        if status:
            raise PlannerError(status, self.status_string(status), self._detail(status, buf))
        if out is None:
            return buf._qddot.copy()
        out[...] = buf._qddot
        return out

    __call__ = compute

    def compute_ex(self, q, qdot, goal, obstacles=None, params=None) -> StepResult:
        """One step with its diagnostics (contact, min_distance, alpha_ex, alpha_le, beta); never raises on
        a planner status (check ``.status``)."""
        status, buf = self._call(q, qdot, goal, obstacles, params)
        return StepResult(status, buf.qddot.copy(), buf.diagnostics_dict())

    def compute_batch(self, q, qdot, goal, obstacles=None, params=None) -> BatchResult:
        """Many steps in one C call.

        Args:
            q, qdot: (n, dof).
            goal: (goal_size,) shared or (n, goal_size).
            obstacles: None, (k, 4) (or flat (4k,)) shared by all states, or (n, k, 4) per state.
            params: None (the planner's), a dict, a vector (n_params,) or a parameter file shared, or
                (n, n_params) per state.

        Returns a :class:`BatchResult`; per-state statuses never raise.
        """
        qa = np.ascontiguousarray(_real_array(q, "q"), dtype=float)
        if qa.ndim != 2 or qa.shape[1] != self.dof:
            raise ValueError(f"q has shape {qa.shape}, expected (n, {self.dof})")
        n = qa.shape[0]
        qd = np.ascontiguousarray(_real_array(qdot, "qdot"), dtype=float)
        if qd.shape != qa.shape:
            raise ValueError(f"qdot has shape {qd.shape}, expected {qa.shape} like q")
        g, g_stride = self._per_state(goal, "goal", n, self.goal_size)
        if obstacles is None:
            o, k, o_stride = None, 0, 0
        else:
            s = self.obstacle_stride
            o = np.ascontiguousarray(_real_array(obstacles, "obstacles"), dtype=float)
            if o.ndim == 2 and o.shape[1] == s or o.ndim == 1 and o.shape[0] % s == 0:
                k, o_stride = o.size // s, 0
            elif o.ndim == 3 and o.shape[0] == n and o.shape[2] == s:
                k, o_stride = o.shape[1], o.shape[1] * s
            else:
                raise ValueError(f"obstacles has shape {o.shape}; pass (k, {s}) rows shared by all states or "
                                 f"(n, k, {s}) per state, k <= {self.max_obstacles}")
            if k > self.max_obstacles:
                raise ValueError(f"{k} obstacles per state but planner {self.name} has {self.max_obstacles} slots")
        if params is None:
            p, p_stride = self._params.copy(), 0
        elif isinstance(params, (Mapping, str, os.PathLike, bytes, bytearray)):
            p, p_stride = _param_vector(params, base=self._params), 0
        else:
            pa = _real_array(params, "params")
            if pa.ndim == 1:
                p, p_stride = _param_vector(pa), 0
            else:
                p, p_stride = self._per_state(pa, "params", n, self.n_params)
        qddot = np.empty((n, self.dof))
        diag = np.empty((n, self.n_diagnostics))
        status = np.empty(n, dtype=np.intc)
        rc = self._c_compute_batch(n, qa.ctypes.data, self.dof, qd.ctypes.data, self.dof, g.ctypes.data, g_stride,
                                   None if o is None else o.ctypes.data, k, o_stride, p.ctypes.data, p_stride,
                                   qddot.ctypes.data, diag.ctypes.data, status.ctypes.data)
        if rc == Status.BAD_ARGUMENT:  # pragma: no cover - shapes are checked above
            raise PlannerError(rc, self.status_string(rc), "compute_batch arguments")
        return BatchResult(status, qddot, diag, self.diagnostic_names)

    def _per_state(self, x: Any, name: str, n: int, size: int) -> tuple[np.ndarray, int]:
        a = np.ascontiguousarray(_real_array(x, name), dtype=float)
        if a.shape == (size,):
            return a, 0
        if a.shape == (n, size):
            return a, size
        raise ValueError(f"{name} has shape {a.shape}, expected ({size},) shared or ({n}, {size}) per state")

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
        return (f"Planner({str(self.path)!r}: {self.name}, dof={self.dof}, max_obstacles={self.max_obstacles}, "
                f"goal_size={self.goal_size})")


__all__ = ["Planner", "PlannerError", "PlannerLoadError", "Status", "StepResult", "BatchResult"]
