"""What a policy observes of the moving world (:meth:`fabgen.sim.episode.Simulator.run`'s ``observe``): the modes,
and the velocity and acceleration a camera's positions give.

* ``"state"`` (default): the true position, velocity and acceleration of every obstacle and of the goal;
* ``"position"``: positions only; velocity and acceleration are :func:`position_estimates` of them;
* ``"static"``: positions only, with zero velocity and acceleration (a static-world planner re-planning);
* ``"camera"``: what a depth camera sees (:mod:`fabgen.sim.camera`): its point cloud, for a policy that plans
  against it (:class:`fabgen.sim.perception.FieldPolicy` with a :class:`~fabgen.sim.perception.CloudField`); the
  goal's motion as in ``"state"``.
"""

from __future__ import annotations

import numpy as np

#: what the policy observes of the moving world (module docstring)
OBSERVE_MODES = ("state", "position", "static", "camera")


def position_estimates(positions: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration estimates from positions sampled every ``dt`` (axis 0 is time), as from a
    camera: ``v_k = (p_k - p_{k-1}) / dt`` and ``a_k = (p_k - 2 p_{k-1} + p_{k-2}) / dt^2``, zero where the
    history is too short (``v_0 = 0``, ``a_0 = a_1 = 0``).

    Both are backward differences: exact for a constant velocity from the second (third) sample on; otherwise
    they estimate the value half a period (a period) earlier, an error of ``O(dt)``.
    """
    p = np.asarray(positions, dtype=float)
    v, a = np.zeros_like(p), np.zeros_like(p)
    v[1:] = (p[1:] - p[:-1]) / dt
    a[2:] = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / dt ** 2
    return v, a
