"""Velocity limits inside the planner: its output never asks a velocity beyond the robot's limits.

A velocity-controlled robot runs the command ``c = qdot + dt * qddot`` for a control period ``dt``
(``<name>_velocity_command``); the limits ``|c_i| <= v_i`` are the URDF's velocity limits of the arm's joints and
the base's ``max_velocity`` (:func:`fabgen.spec.velocity_bounds`, the manifest's ``velocities``). A planner whose
output asks for more leaves it to a clip after it. fabgen's output keeps the limits itself: the last step, after
the speed control, braking and the output cap (:func:`fabgen.fabric.tree.capped`), where the clip acted.

**The bound.** With the horizon ``tau`` = :data:`VELOCITY_HORIZON` (the control period the limits are designed
for), no entry's acceleration may carry its velocity past the limit within one horizon; the fabric's
acceleration is clamped, entry by entry, to::

    lo_i = (-v_i - qdot_i) / tau  <=  qddot_i  <=  (v_i - qdot_i) / tau = hi_i

For any control period ``dt <= tau`` and a measured ``|qdot_i| <= v_i`` the command is then within the limit:
``c_i <= (1 - dt/tau) qdot_i + (dt/tau) v_i <= v_i`` (and with ``dt = tau`` for any ``qdot_i``: ``c_i = v_i`` at
most); a velocity measured beyond the limit (a collision pushing the arm) is brought back at ``1/tau`` per
second. Inside the bounds the output is the capped fabric's acceleration exactly. At ``dt = tau`` the planner's
command is the one a clip of ``qdot + dt a`` to the limits gives: the limits moved into the planner, so that what
it returns is what the robot can run (at any ``dt <= tau``), not a change of the motion. The bounds are brought
within the output cap, so the cap still holds for every entry.

Why a clamp and not a fabric term: the README's conventions (velocity limits inside the planner).

Entries without a limit (a URDF velocity of 0 or none) are not bounded. ``conventions: reference`` has no
velocity limits (the reference implementation's output).
"""

from __future__ import annotations

import casadi as ca

#: the horizon [s] within which an acceleration may not carry a velocity past its limit: the longest control
#: period for which the command stays within the limits (the reference harness's and ``fabgen sim``'s 0.05 s)
VELOCITY_HORIZON = 0.05


def velocity_box(vel: ca.SX, limits: list[float | None]) -> list[tuple[int, ca.SX, ca.SX]]:
    """``(i, lo_i, hi_i)`` of every entry with a limit (module docstring), for the velocity ``vel``."""
    return [(i, (-v - vel[i]) / VELOCITY_HORIZON, (v - vel[i]) / VELOCITY_HORIZON)
            for i, v in enumerate(limits) if v is not None]


def velocity_limited(a: ca.SX, vel: ca.SX, limits: list[float | None],
                     caps: float | list[float] | None = None) -> ca.SX:
    """The acceleration ``a`` at the velocity ``vel`` clamped to the bounds of the velocity limits ``limits`` (one
    per entry, ``None``: no limit; module docstring); ``a`` itself where the bounds hold. With the output caps
    ``caps`` (one number or one per entry) each bound is first brought within ``[-cap_i, cap_i]``: a velocity
    measured so far beyond its limit that the bound lies beyond the cap gets the cap. Comparisons, not
    fmin/fmax, on ``a``: a NaN entry stays NaN (the C wrapper reports it)."""
    out = ca.SX(a)
    for i, lo, hi in velocity_box(vel, limits):
        if caps is not None:
            c = caps if isinstance(caps, (int, float)) else caps[i]
            lo, hi = ca.fmin(ca.fmax(lo, -c), c), ca.fmax(ca.fmin(hi, c), -c)
        out[i] = ca.if_else(a[i] < lo, lo, ca.if_else(a[i] > hi, hi, a[i]))
    return out
