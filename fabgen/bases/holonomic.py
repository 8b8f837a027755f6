"""A holonomic (omnidirectional) base: ``q = (x, y, yaw, q_arm)`` with ``(x, y)`` the base frame's world position
and ``yaw`` its heading; every coordinate is actuated, ``u = qdot`` (the base's world velocity first), and the
fabric is solved in ``q`` as for a fixed arm. The spec's ``base.max_velocity.linear`` bounds ``|xdot|`` and
``|ydot|``, ``.angular`` ``|yawdot|`` (each on its own); ``max_acceleration`` their rates likewise. The simulator
drives the planar joints at the commanded world velocity.
"""

from __future__ import annotations

from typing import Any

from .kind import BaseType


class Holonomic(BaseType):
    name, order = "holonomic", 1

    def velocity_bounds(self, base: Any, joints: list[str]) -> list[tuple[str, float, str]]:
        lin, ang = base.max_velocity.linear, base.max_velocity.angular
        return [(joints[0], lin, "base.max_velocity.linear"), (joints[1], lin, "base.max_velocity.linear"),
                (joints[2], ang, "base.max_velocity.angular")]

    def acceleration_bounds(self, base: Any) -> list[float]:
        a = base.max_acceleration
        return [a.linear, a.linear, a.angular]

    #: the episode in C: the planar joints take the world velocity as it is, and give it back (BaseType's
    #: joint_velocity and measured_velocity); no constraint, no slip
    c_episode = {
        "joint_velocity": "out[0] = u[0];\nout[1] = u[1];\nout[2] = u[2];",
        "measured_velocity": "out[0] = qvel[0];\nout[1] = qvel[1];\nout[2] = qvel[2];",
        "slip": "",
    }

    #: the header's text of this base type (jinja, rendered with the build's manifest; :attr:`BaseType.doc`)
    doc = {
        **BaseType.doc,
        "summary": """\
 * given the joint state of a holonomic base and its arm, a goal (which may move) and the world (sphere
 * obstacles that may move, half-space planes and boxes), it returns joint accelerations (see "Mobile base"
 * below).""",
        "base": """\
Mobile base: a holonomic (omnidirectional) base (the {{ base.model }} base). q = (x, y, yaw, the arm's joints):
x, y [m] the position of the base's frame and yaw [rad] its heading; qdot = (dx/dt, dy/dt, dyaw/dt, the arm's
joint velocities), the base's velocity in the world frame first, and qddot their accelerations.""",
        "limits": """\
Base limits (the spec's base section): max_acceleration caps |d2x/dt2| and |d2y/dt2| at {{ amax.linear | c_double }} m/s^2
and |d2yaw/dt2| at {{ amax.angular | c_double }} rad/s^2 (the output bound below); max_velocity, |dx/dt| and |dy/dt| up to
{{ vmax.linear | c_double }} m/s and |dyaw/dt| up to {{ vmax.angular | c_double }} rad/s, bounds the command of {{ name }}_velocity_command,
which clips to it.""",
        "command": """\
then send (command[0], command[1], command[2]) to the base's controller (world-frame velocities: a controller in
the base's own frame takes (cos(yaw)~dx/dt~+~sin(yaw)~dy/dt, -sin(yaw)~dx/dt~+~cos(yaw)~dy/dt, dyaw/dt)),
command[3..] to the arm's joint velocity controllers, and pass the measured (or the commanded) velocities as
qdot of the next step.""",
        "dof": "/** Degrees of freedom: length of q, qdot and qddot (base x, y, yaw first). */",
        "n_velocity": "/** Length of qdot and qddot ({{ NAME }}_DOF: every coordinate is actuated). */",
        "linear_velocity": "|dx/dt|, |dy/dt|",
        "angular_velocity": "|dyaw/dt|",
        "linear_acceleration": "|d2x/dt2|, |d2y/dt2|",
        "angular_acceleration": "|d2yaw/dt2|",
    }


KIND = Holonomic()
