"""Speed control: the paper's damping of the forced root fabric, with all Table 1 parameters.

With the execution energy ``L_ex = qdot^T qdot`` (``M_ex = 2 I``, ``f_ex = 0``) and the reference
implementation's sign convention (an energization coefficient ``alpha`` enters as ``- alpha qdot``)::

    alpha_ex0   = alpha of the root geometry       (h   = M^-1 f)     weighted by L_ex
    alpha_expsi = alpha of the forced geometry     (h_f = M_f^-1 f_f) weighted by L_ex
    alpha_le    = alpha of the root geometry weighted by its own summed Lagrangian (M, f_le), computed by the tree
                  from the leaves' energy terms (a moving obstacle's leaf with its static share only, see
                  :mod:`fabgen.fabric.leaves.distance`)
    s_eta  = 0.5 (tanh(-0.5 L_ex (1 - ex_factor) - 0.5) + 1)
    a_ex   = s_eta alpha_ex0 + (1 - s_eta) alpha_expsi
    s_beta = 0.5 (tanh(-alpha_b (|x_goal| - r_shift)) + 1)
    beta   = s_beta B_max + B_min + max(0, alpha_le - a_ex)
    qddot  = -h_f - (a_ex + beta) (qdot - qdot_ref)

with ``qdot_ref`` the joint velocity that moves the end effector with a moving goal (zero for a goal at rest,
the paper's planner exactly); i.e., for a goal at rest, the paper's
``qddot = -h_2 - M^-1 dpsi + alpha_ex qdot - beta qdot`` with its sign convention
for ``alpha_ex``. The ``max`` term adds damping whenever the speed regulation would inject more energy
than the unforced fabric conserves, which keeps the system convergent.

Behaviour worth knowing when tuning: ``-h_f - alpha_ex0 qdot`` lets the attractor change the execution
energy freely, ``-h_f - alpha_expsi qdot`` holds it constant. With ``ex_factor >= 1`` (Table 1's range)
``s_eta`` grows with ``L_ex`` from 0.27 at rest towards 1, so the regulation is strongest when the robot is
slow: near a goal the attractor's push along the motion is mostly cancelled and the final approach can
creep (docs/tuning.md, "The final approach"). Larger ``ex_factor`` makes ``s_eta`` rise sooner and the approach
faster, which is what tuning finds.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..params import index
from .algebra import energization_alpha


@dataclass
class SpeedControl:
    qddot: ca.SX
    alpha_ex0: ca.SX
    alpha_expsi: ca.SX
    alpha_ex: ca.SX
    alpha_le: ca.SX
    beta: ca.SX


def speed_control(qdot: ca.SX, h: ca.SX, h_f: ca.SX, alpha_le: ca.SX, goal_error: ca.SX,
                  params: ca.SX, qdot_ref: ca.SX | None = None,
                  actuated: tuple[ca.SX, ca.SX] | None = None) -> SpeedControl:
    """Damped, speed-controlled acceleration of the forced root fabric (see the module docstring); the damping
    acts on ``qdot - qdot_ref`` (the velocity relative to a moving goal's,
    :func:`fabgen.fabric.tree.reference_velocity`).

    ``actuated = (u, udot_f)``: the fabric is solved in actuated velocities ``u`` with ``qdot = J u`` (a
    differential drive, :mod:`fabgen.fabric.nonholonomic`), ``udot_f`` the forced fabric's solution in ``u``;
    the coefficients are those of the fabric in ``q`` (``qdot``, ``h``, ``h_f``) and the result is
    ``udot = udot_f - (a_ex + beta) (u - u_ref)``, ``qdot_ref`` then being ``u_ref``.
    """
    n = qdot.shape[0]
    p = {name: params[index(name)] for name in ("alpha_b", "B_min", "B_max", "r_shift", "ex_factor")}
    M_ex, f_ex = 2 * ca.SX.eye(n), ca.SX.zeros(n, 1)
    L_ex = ca.dot(qdot, qdot)
    alpha_ex0 = energization_alpha(qdot, M_ex, f_ex, M_ex @ h)
    alpha_expsi = energization_alpha(qdot, M_ex, f_ex, M_ex @ h_f)
    s_eta = 0.5 * (ca.tanh(-0.5 * L_ex * (1 - p["ex_factor"]) - 0.5) + 1)
    a_ex = s_eta * alpha_ex0 + (1 - s_eta) * alpha_expsi
    s_beta = 0.5 * (ca.tanh(-p["alpha_b"] * (goal_error - p["r_shift"])) + 1)
    beta = s_beta * p["B_max"] + p["B_min"] + ca.fmax(0, alpha_le - a_ex)
    vel, acc_f = (qdot, -h_f) if actuated is None else actuated
    qdot_rel = vel if qdot_ref is None else vel - qdot_ref
    qddot = acc_f - (a_ex + beta) * qdot_rel
    return SpeedControl(qddot, alpha_ex0, alpha_expsi, a_ex, alpha_le, beta)
