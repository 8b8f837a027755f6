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

The modules, each importing only modules listed before it (buffers names the Planner for type checking only):

* :mod:`~fabgen.runtime.errors`: :class:`Status` (the C API's status codes), :class:`PlannerError`,
  :class:`PlannerLoadError`;
* :mod:`~fabgen.runtime.results`: :class:`StepResult`, :class:`BatchResult`, :class:`VelocityCommand`;
* :mod:`~fabgen.runtime.arguments`: the conversion and checks of the calls' arguments (the slow path);
* :mod:`~fabgen.runtime.buffers`: :class:`PlannerBuffers`, the packed inputs and outputs of the foreign call;
* :mod:`~fabgen.runtime.loading`: the library file checked, loaded, bound and compared with the manifest;
* :mod:`~fabgen.runtime.planner`: :class:`Planner`, the calls (and why they are cheap).
"""

from .buffers import PlannerBuffers
from .errors import PlannerError, PlannerLoadError, Status
from .planner import Planner
from .results import BatchResult, StepResult, VelocityCommand

__all__ = ["Planner", "PlannerBuffers", "PlannerError", "PlannerLoadError", "Status", "StepResult", "BatchResult",
           "VelocityCommand"]
