"""The preallocated packed inputs and outputs of one planner (:class:`PlannerBuffers`): the memory that the
foreign call ``<name>_compute_packed(inputs, counts, outputs)`` reads and writes, with named views of it.

The views are slices of two flat float64 vectors laid out as the manifest's ``layout.inputs`` and
``layout.outputs`` (:mod:`fabgen.layout`); the counts are one ``int`` per compiled world kind, in the planner's
order. Views can be written into but never rebound (the C call would go on reading the old array), and a count is
checked when it is set, so that :meth:`PlannerBuffers.step` checks nothing.
"""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING, Any

import numpy as np

from ..layout import OBSTACLE_STATIC_STRIDE
from ..world import KINDS

if TYPE_CHECKING:
    from .planner import Planner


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

    def __init__(self, planner: Planner):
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
