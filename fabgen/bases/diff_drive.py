"""A differential drive: two wheels on an axle that cannot slide sideways.

Coordinates. ``q = (x, y, theta, q_arm)`` (``n`` entries): ``(x, y)`` is the world position of the base's
*reference point* ``P``, a distance ``l`` (the spec's ``base.reference_offset``) ahead of the middle of the drive
axle ``C`` along the heading, ``theta`` the heading (the yaw of the base's x axis), ``q_arm`` the arm's joints.
The actuated velocities are ``u = (v, omega, qdot_arm)`` (``n - 1`` entries): the forward speed of the axle,
the yaw rate and the arm's joint velocities. With ``h(theta) = (cos theta, sin theta)`` the heading and
``n(theta) = (-sin theta, cos theta)`` its normal, the wheels roll without slipping sideways, ``Cdot = v h``,
and ``P = C + l h``, so::

    Pdot = v h + l omega n,   thetadot = omega,   qdot_arm = qdot_arm

    qdot = J_nh(q) u,   J_nh = [[cos theta, -l sin theta, 0],
                                [sin theta,  l cos theta, 0],
                                [0,          1,           0],
                                [0,          0,           I]]          (n x (n - 1))

(the reference's ``NonHolonomicParameterizedFabricPlanner`` has the same map for its ``l_offset``, written for
a base facing ``-y``; here the base faces its x axis). ``J_nh`` depends on ``q`` through ``theta`` only, so
``qddot = J_nh udot + Jdot_nh u`` with the curvature term::

    Jdot_nh u = dJ_nh/dtheta * omega * u = omega (v n - l omega h)
              = (-v omega sin theta - l omega^2 cos theta,  v omega cos theta - l omega^2 sin theta,  0, 0)

Its columns are orthogonal, ``J_nh^T J_nh = diag(1, 1 + l^2, I) >= I``, so ``J_nh`` has full column rank for
every ``q`` and ``l`` (``l = 0`` plans the axle itself, which then cannot move sideways; ``l > 0`` makes ``P``
move in every planar direction, the reason for the offset). The fabric is solved in ``u``
(:mod:`fabgen.fabric.nonholonomic`).

Limits: ``base.max_velocity.linear`` bounds ``|v|``, ``.angular`` ``|omega|``; ``max_acceleration`` their rates.

The simulator. For ``u_base = (v, omega)`` held over a physics step ``h``, the exact motion of ``P`` is the
unicycle's arc: with ``phi = omega h / 2`` and the heading at mid-step ``theta_m = theta + phi``::

    P(t + h) - P(t) = h sinc(phi) (v h(theta_m) + l omega n(theta_m)),   theta(t + h) - theta(t) = omega h

(``sinc(phi) = sin(phi) / phi``; the chord of the axle's arc points along ``h(theta_m)``). MuJoCo's semi-implicit
Euler step moves every slide and hinge by ``h qvel`` of the new velocity, so :func:`base_velocity_command`
commands that chord divided by ``h``: the simulated pose then lies on the exact path of ``qdot = J_nh(q) u``
for ``u`` piecewise constant over the physics steps, with no discretization error (as ``h -> 0`` the command is
``J_nh u`` itself). The velocities ``v`` and ``omega`` are clipped to the base's limits, never the world
velocity's components, which would turn the base sideways.

Slip. The axle's lateral velocity over a step, from the measured ``qvel`` and the heading before the step::

    s = (C(t + h) - C(t)) . n(theta_m) / h = qvel_xy . n(theta_m) - l omega' sinc(phi'),
    C = P - l h(theta),  omega' = qvel_yaw,  phi' = omega' h / 2,  theta_m = theta + phi'

is 0 for a rolling wheel (:func:`lateral_slip`; ``tests/test_mobile_scene.py`` measures it).

The planner's velocity back from the simulated state: ``omega`` is the yaw joint's ``qvel``, and ``v`` the
reference point's velocity along the heading. After a physics step the joints hold the chord velocity above, so
with ``theta_m = theta - phi`` (``theta`` the heading after the step)::

    v = qvel_xy . h(theta_m) / sinc(phi)

recovers the ``v`` that was commanded, exactly (``h(theta_m) . n(theta_m) = 0``); the heading after the step
would be off by about ``l omega phi``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .kind import BaseType


def _symbolic(x: Any) -> bool:
    import casadi as ca

    return isinstance(x, (ca.SX, ca.DM))


def _length(x: Any) -> int:
    return int(x.shape[0]) if _symbolic(x) else len(x)


def _check(q: Any, what: str = "q") -> int:
    n = _length(q)
    if n < 3:
        raise ValueError(f"{what} has {n} entries; a mobile base's configuration starts with x, y, yaw")
    return n


def j_nh(q: Any, offset: float):
    """``J_nh(q)`` (``n x (n - 1)``): ``qdot = J_nh u`` for ``u = (v, omega, qdot_arm)`` and the reference point
    ``offset`` [m] ahead of the axle (module docstring). SX for a CasADi ``q``, numpy otherwise."""
    n = _check(q)
    sym = _symbolic(q)
    if sym:
        import casadi as ca

        c, s = ca.cos(q[2]), ca.sin(q[2])
        J = ca.SX.zeros(n, n - 1)
    else:
        c, s = np.cos(q[2]), np.sin(q[2])
        J = np.zeros((n, n - 1))
    J[0, 0], J[0, 1] = c, -offset * s
    J[1, 0], J[1, 1] = s, offset * c
    J[2, 1] = 1
    for i in range(3, n):
        J[i, i - 1] = 1
    return J


def jdot_nh_u(q: Any, u: Any, offset: float):
    """The curvature term ``Jdot_nh u`` (``n``): ``qddot = J_nh udot + Jdot_nh u`` (module docstring). SX when
    ``q`` or ``u`` is CasADi, numpy otherwise."""
    n = _check(q)
    if _length(u) != n - 1:
        raise ValueError(f"u has {_length(u)} entries for a configuration of {n}; u = (v, omega, qdot_arm) has n - 1")
    sym = _symbolic(q) or _symbolic(u)
    if sym:
        import casadi as ca

        c, s = ca.cos(q[2]), ca.sin(q[2])
        out = ca.SX.zeros(n, 1)
    else:
        c, s = np.cos(q[2]), np.sin(q[2])
        out = np.zeros(n)
    v, w = u[0], u[1]
    out[0] = -v * w * s - offset * w ** 2 * c
    out[1] = v * w * c - offset * w ** 2 * s
    return out


def _sinc(phi: float) -> float:
    """``sin(phi) / phi`` (1 at 0), of a scalar with :mod:`math`: the physics step's hot path, where ``numpy.sinc``
    of a scalar costs many times as much (docs/mobile.md)."""
    return math.sin(phi) / phi if phi != 0.0 else 1.0


def base_velocity_command(yaw: float, v: float, omega: float, offset: float, dt: float) -> np.ndarray:
    """World velocity ``(xdot, ydot, yawdot)`` of the base joints that moves the reference point (``offset`` [m]
    ahead of the axle) along its exact arc for ``(v, omega)`` held over ``dt`` [s], when integrated as
    ``q += dt * command`` (module docstring); ``J_nh u`` in the limit ``dt -> 0``."""
    phi = 0.5 * omega * dt
    heading = yaw + phi
    c, s, k = math.cos(heading), math.sin(heading), _sinc(phi)
    # the first two rows of J_nh(yaw + phi) (v, omega), in scalars: the arithmetic of the episode in C
    return np.array([k * (c * v - offset * s * omega), k * (s * v + offset * c * omega), omega])


def lateral_slip(yaw: float, qvel: np.ndarray, offset: float, dt: float) -> float:
    """Sideways velocity [m/s] of the axle over a physics step of ``dt`` [s] that started at heading ``yaw``, from
    the base joints' velocity ``qvel`` (``xdot, ydot, yawdot``) after it (module docstring); 0 without slip."""
    phi = 0.5 * qvel[2] * dt
    heading = yaw + phi
    # qvel[:2] . (-sin, cos)(heading) - offset omega sinc(phi), in scalars: the arithmetic of the episode in C
    return float(qvel[1] * math.cos(heading) - qvel[0] * math.sin(heading) - offset * qvel[2] * _sinc(phi))


class DiffDrive(BaseType):
    name, order = "diff_drive", 2
    reference_point = True
    actuated = ("v", "omega")
    measures_slip = True
    c_world_velocity = """\
{
    const double c = cos(q[2]), sn = sin(q[2]);
    want[0] = u[0] * c - REFERENCE_OFFSET * u[1] * sn;
    want[1] = u[0] * sn + REFERENCE_OFFSET * u[1] * c;
    want[2] = u[1];
}"""
    velocity_doc = ("actuated velocities u = (v [m/s] forward speed of the base, omega [rad/s] its yaw rate, then "
                    "the arm's joint velocities); the base's world velocity is J_nh(q) u")
    acceleration_doc = ("actuated accelerations udot = (vdot [m/s^2], omegadot [rad/s^2], the arm's joint "
                        "accelerations)")

    def velocity_map(self, q, offset: float):
        return j_nh(q, offset)

    def jdot_u(self, q, u, offset: float):
        return jdot_nh_u(q, u, offset)

    def velocity_bounds(self, base: Any, joints: list[str]) -> list[tuple[str, float, str]]:
        v = base.max_velocity
        return [("v", v.linear, "base.max_velocity.linear"), ("omega", v.angular, "base.max_velocity.angular")]

    def acceleration_bounds(self, base: Any) -> list[float]:
        return [base.max_acceleration.linear, base.max_acceleration.angular]

    def joint_velocity(self, yaw: float, u_base: np.ndarray, offset: float, dt: float) -> np.ndarray:
        return base_velocity_command(yaw, u_base[0], u_base[1], offset, dt)

    def measured_velocity(self, yaw_after: float, qvel: np.ndarray, offset: float, dt: float) -> np.ndarray:
        omega = float(qvel[2])
        phi = 0.5 * omega * dt
        heading = yaw_after - phi
        return np.array([(float(qvel[0]) * math.cos(heading) + float(qvel[1]) * math.sin(heading)) / _sinc(phi),
                         omega])

    c_episode = {
        "joint_velocity": """\
const double phi = 0.5 * u[1] * h, heading = yaw + phi;
const double c = cos(heading), s = sin(heading), k = sinc(phi);
out[0] = k * (c * u[0] - offset * s * u[1]);
out[1] = k * (s * u[0] + offset * c * u[1]);
out[2] = u[1];""",
        "measured_velocity": """\
const double phi = 0.5 * qvel[2] * h, heading = yaw - phi;
out[0] = (qvel[0] * cos(heading) + qvel[1] * sin(heading)) / sinc(phi);
out[1] = qvel[2];""",
        "slip": """\
const double phi = 0.5 * qvel[2] * h, heading = yaw + phi;
return qvel[1] * cos(heading) - qvel[0] * sin(heading) - offset * qvel[2] * sinc(phi);""",
    }

    def slip(self, yaw_before: float, qvel: np.ndarray, offset: float, dt: float) -> float | None:
        return lateral_slip(yaw_before, qvel, offset, dt)

    def from_odometry(self, pose: np.ndarray, twist: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
        """The odometry is the axle's: the planned point is ``offset`` ahead of it, ``u = (vx, wz)`` (a lateral
        ``vy`` is slip, which the planner does not model)."""
        x, y, yaw = (float(v) for v in pose)
        return (np.array([x + offset * np.cos(yaw), y + offset * np.sin(yaw), yaw]),
                np.array([float(twist[0]), float(twist[2])]))

    def odometry(self, q_base: np.ndarray, u_base: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
        x, y, yaw = (float(v) for v in q_base)
        return (np.array([x - offset * np.cos(yaw), y - offset * np.sin(yaw), yaw]),
                self.twist(q_base, u_base, offset))

    def twist(self, q_base: np.ndarray, u_base: np.ndarray, offset: float) -> np.ndarray:
        return np.array([float(u_base[0]), 0.0, float(u_base[1])])

    #: the header's text of this base type (jinja, rendered with the build's manifest; :attr:`BaseType.doc`)
    doc = {
        **BaseType.doc,
        "summary": """\
 * given the state of a differential-drive base and its arm, a goal (which may move) and the world (sphere
 * obstacles that may move, half-space planes and boxes), it returns the rates of the actuated velocities (see
 * "Mobile base" below).""",
        "base": """\
Mobile base: a differential drive (the {{ base.model }} base). q = (x, y, yaw, the arm's joints): x, y [m] the
position of the base's reference point P, l = {{ base.reference_offset | c_double }} m ({{ NAME }}_REFERENCE_OFFSET) ahead of the
middle of the drive axle along the heading, and yaw [rad] the heading. The wheels cannot slide sideways, so qdot
holds the actuated velocities u~=~(v,~omega,~qdot_arm), {{ NAME }}_N_VELOCITY = {{ NAME }}_DOF - 1 = {{ lay.n_velocity }}
doubles: v [m/s] the forward speed of the axle, omega [rad/s] the yaw rate, then the arm's joint velocities;
qddot receives their rates udot = (vdot [m/s^2], omegadot [rad/s^2], the arm's joint accelerations). The
coordinates move as dq/dt~=~J_nh(q)~u:

    dx/dt   = v cos(yaw) - l omega sin(yaw)          l = {{ base.reference_offset | c_double }} m
    dy/dt   = v sin(yaw) + l omega cos(yaw)
    dyaw/dt = omega,    d(q_arm)/dt = qdot_arm

({{ name }}_base_world_velocity computes the first three). The planner solves the fabric M~qddot_q~+~f~=~0 of
the coordinates in u: udot is its least-squares solution in M's norm under dq/dt~=~J_nh~u, the solution of the
pulled system (by a Cholesky factorization)

    (J_nh^T M J_nh) udot = -J_nh^T (f + M Jdot_nh u),    Jdot_nh u = omega (v n - l omega h),

with the heading h~=~(cos~yaw,~sin~yaw) and its normal n~=~(-sin~yaw,~cos~yaw).""",
        "limits": """\
Base limits (the spec's base section): max_acceleration caps |vdot|~<=~{{ amax.linear | c_double }}~m/s^2 and
|omegadot|~<=~{{ amax.angular | c_double }}~rad/s^2 (the output bound below); max_velocity, |v|~<=~{{ vmax.linear | c_double }}~m/s and
|omega|~<=~{{ vmax.angular | c_double }}~rad/s, bounds the command of {{ name }}_velocity_command, which clips to it.""",
        "command": """\
then send (command[0], command[1]) = (v, omega) to the base's drive controller (wheel speeds
(v~-~omega~w~/~2)~/~r and (v~+~omega~w~/~2)~/~r for the track width w and the wheel radius r), command[2..] to
the arm's joint velocity controllers, and pass the measured (or the commanded) u as qdot of the next step. A
simulator that moves the base on planar joints takes the base's world velocity from
{{ name }}_base_world_velocity(q,~command,~velocity).""",
        "dof": "/** Coordinates: length of q = (base x, base y, base yaw, the arm's joints). */",
        "n_velocity": """\
/** Actuated velocities of the differential-drive base and the arm: length of qdot, which holds
 * u = (v [m/s], omega [rad/s], the arm's joint velocities), and of qddot, which receives udot (see
 * "Mobile base" at the top). */""",
        "linear_velocity": "|v|",
        "angular_velocity": "|omega|",
        "linear_acceleration": "|vdot|",
        "angular_acceleration": "|omegadot|",
        "qdot_note": ": u = (v, omega, the arm's joint velocities)",
        "qddot_note": ": udot",
        "clip_note": " (a clipped v or omega changes the curvature of the base's path)",
        "command_note": " (u~=~(v,~omega,~the~arm's~joint~velocities) and udot)",
        "world_velocity": """\
The base's velocity in the world frame, the first three rows of J_nh(q)~u:

    velocity = (v cos(yaw) - l omega sin(yaw),  v sin(yaw) + l omega cos(yaw),  omega),   l = {{ base.reference_offset | c_double }} m

the velocity [m/s, m/s, rad/s] of the coordinates x, y, yaw of q (the reference point P and the heading), for a
simulator that moves the base on planar joints or a controller that works in the world frame. q and u are as q and
qdot of {{ name }}_compute ({{ NAME }}_DOF and {{ NAME }}_N_VELOCITY doubles; only yaw~=~q[2], v~=~u[0] and
omega~=~u[1] are read); velocity receives 3 doubles. Held over a step h, this velocity moves P along the tangent
of its arc, off by about h^2~|omega|~sqrt(v^2~+~l^2~omega^2)~/~2 per step; the arc itself, for u held over h,
moves P by h~sinc(omega~h~/~2)~(v,~l~omega) rotated by yaw~+~omega~h~/~2 (sinc(x)~=~sin(x)~/~x).

Returns {{ NAME }}_OK, {{ NAME }}_ERR_BAD_ARGUMENT (a NULL pointer), {{ NAME }}_ERR_NONFINITE_INPUT (NaN/inf in yaw, v or
omega) or {{ NAME }}_ERR_NONFINITE_RESULT (overflow); velocity, if not NULL, is set to 0 on an error.""",
    }


KIND = DiffDrive()
