"""The fixed base: the arm alone, bolted to the world. ``q`` holds the arm's joints, ``u = qdot`` the joint
velocities; there are no base coordinates, limits or simulator commands (a spec without a ``base`` section, or
with ``base: {type: fixed}``)."""

from __future__ import annotations

from .kind import BaseType


class Fixed(BaseType):
    name, order = "fixed", 0
    mobile = False
    q_doc = "joint positions [rad or m], actuated joints in manifest order"
    velocity_doc = "joint velocities"

    #: the header's text of this base type (jinja, rendered with the build's manifest; :attr:`BaseType.doc`)
    doc = {
        **BaseType.doc,
        "summary": """\
 * given the joint state, a goal (which may move) and the world (sphere obstacles that may move, half-space
 * planes and boxes), it returns joint accelerations.""",
        "dof": "/** Degrees of freedom: length of q, qdot and qddot. */",
        "n_velocity": "/** Length of qdot and qddot ({{ NAME }}_DOF: every coordinate is actuated). */",
    }


KIND = Fixed()
