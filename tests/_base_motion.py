"""The planar base's motion under a held command, integrated independently of the simulator (shared by
test_mobile_scene and test_mobile_episodes)."""

from __future__ import annotations

import numpy as np

from fabgen.bases.diff_drive import j_nh


def base_pose_after(q_base, u_base, offset: float, h: float, steps: int) -> np.ndarray:
    """The base pose ``(x, y, yaw)`` after ``h`` under ``qdot = J_nh(q) u_base`` (``u_base = (v, omega)`` held),
    by RK4 in ``steps`` steps."""
    def rate(q):
        return j_nh(q, offset) @ u_base

    q, dt = np.array(q_base, dtype=float), h / steps
    for _ in range(steps):
        k1 = rate(q)
        k2 = rate(q + 0.5 * dt * k1)
        k3 = rate(q + 0.5 * dt * k2)
        k4 = rate(q + dt * k3)
        q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q
