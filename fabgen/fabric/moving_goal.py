"""A moving goal: what the planner does with the goal's velocity and acceleration.

The dynamic attractor (:mod:`fabgen.fabric.leaves.attractor`) acts on the error ``x = p - g(t)`` relative to the
goal and its pullback carries the goal's acceleration (``Jdot qdot - gddot``); the speed control damps the
velocity relative to a reference velocity ``qdot_ref`` that moves the goal points with the goal. Two more uses of
the goal's motion keep the planner on a curved path, where the rest of the tree would otherwise make it lag:

**The reference velocity** (:func:`reference_velocity`), with ``J`` the stacked Jacobians of the sub-goals (the end
effector's position, and the tool axis: the tip Jacobian divided by the lever length, whose target is at rest) and
``v`` their target velocities (the goal's, and zero)::

    qdot_ref = J^T (J J^T + lambda^2 I)^-1 v + s_v N v_null,     lambda = REFERENCE_DAMPING

The first term is the damped least-squares velocity of the task (bounded near singular configurations,
``J qdot_ref = v`` up to ``lambda^2 / sigma^2`` elsewhere). The second keeps a redundant arm's posture while it
follows the goal: a least-squares velocity repeated along a closed path does not bring the joints back (the
self-motion drifts lap after lap, into the joint limits, where the arm stops following), so the reference's
self-motion (``N = I - J^T (J J^T + lambda_N^2 I)^-1 J``, ``lambda_N`` = :data:`NULL_DAMPING`: eigenvalues
``lambda_N^2 / (sigma^2 + lambda_N^2)``, so it moves the sub-goals by no more than that share near a
singularity) moves the joints towards the middle of their ranges::

    v_null = -K_POSTURE * grad H,   H = sum_i ((q_i - mid_i) / (range_i / 2))^2    over the joints with limits,

its self-motion ``N v_null`` scaled down to at most :data:`POSTURE_SPEED` in norm. ``s_v = min(1, |gdot| /
GOAL_SPEED_ON)`` turns it on with the goal's motion: a goal at rest has ``qdot_ref = 0`` exactly (the static
planner, bit for bit).

**The reference acceleration** (:func:`reference_acceleration`): the acceleration that carries the sub-goals
with the goal, ``J qddot_ref = a - Jdot qdot`` (``a`` the goal's acceleration, and zero for the tool axis), in
the same damped least squares and scaled by ``s_v s_r``, ``s_r = exp(-(|x| / R_TRACK)^2)`` (only on the goal's
path: far from it, where the arm is still on its way, it is 0). The base inertia's rest acceleration becomes
``qddot_ref``: the forced fabric's forcing gains ``-M_b qddot_ref`` (``M_b`` the root's base metric,
:func:`fabgen.fabric.tree.base_metric`), so that the base inertia resists the acceleration relative to the goal's
path instead of the goal's own. Without it, the base inertia takes a share of the goal's acceleration, which the
attractor can only supply from an error: a steady lag (docs/scenarios.md measures the circle scenario). The
leaves' metrics keep resisting any acceleration, the goal's included: an obstacle or a joint limit the goal's
path runs into is resisted as before (the rest acceleration of every leaf's metric was tried: as good on the
circles, but it shifts an obstacle leaf's resistance onto the goal's path, which may run into the obstacle).
With only the attractor active, the hand's acceleration is the goal's exactly at ``x = 0``, ``xdot = 0``
(tests/test_moving_goal.py).

A planner on a mobile base gets the reference velocity's first term only (in ``u`` for a differential drive,
:mod:`fabgen.fabric.nonholonomic`; why: the README's conventions, the moving goal); ``conventions: reference``
gets none of this (the reference's own reference velocity).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .linalg import cholesky_solve

#: damping of the least-squares reference velocity and acceleration: (J J^T + REFERENCE_DAMPING^2 I) is solved
REFERENCE_DAMPING = 3e-3
#: damping of the self-motion's projection (smaller: it is bounded by 1 for any damping)
NULL_DAMPING = 1e-4
#: the goal speed [m/s] from which the posture term and the reference acceleration act fully
GOAL_SPEED_ON = 0.05
#: the gain of the posture term [1/s] and its largest joint speed [rad/s]
K_POSTURE = 20.0
POSTURE_SPEED = 1.0
#: the goal distance [m] within which the reference acceleration acts (its Gaussian's width)
R_TRACK = 0.03


def _dls(JJt: ca.SX, damping: float = REFERENCE_DAMPING) -> ca.SX:
    """``J J^T + damping^2 I`` of ``JJt = J J^T`` (formed once per Jacobian: CasADi does not merge a product
    built twice)."""
    return JJt + damping ** 2 * ca.SX.eye(JJt.shape[0])


def goal_motion_scale(goal_velocity: ca.SX) -> ca.SX:
    """``s_v = min(1, |gdot| / GOAL_SPEED_ON)``: 0 for a goal at rest, 1 once it moves at ``GOAL_SPEED_ON``."""
    return ca.fmin(ca.norm_2(goal_velocity) / GOAL_SPEED_ON, 1.0)


def posture_velocity(q: ca.SX, q_min: np.ndarray, q_max: np.ndarray, limited: np.ndarray) -> ca.SX:
    """``v_null = -K_POSTURE grad H`` (module docstring); 0 for the coordinates without limits."""
    grad = ca.SX.zeros(q.shape[0])
    for i in np.flatnonzero(limited):
        half = 0.5 * (q_max[i] - q_min[i])
        grad[i] = 2.0 * (q[i] - 0.5 * (q_min[i] + q_max[i])) / (half * half)
    return -K_POSTURE * grad


def reference_velocity(jacobians: list[ca.SX], velocities: list[ca.SX], posture: ca.SX | None = None,
                       scale: ca.SX | None = None) -> ca.SX:
    """``qdot_ref`` (module docstring): the damped least-squares velocity of the sub-goals' target
    ``velocities``, plus ``scale`` times the self-motion of ``posture`` (:func:`posture_velocity`) where given,
    at most :data:`POSTURE_SPEED` in norm."""
    J = ca.vertcat(*jacobians)
    JJt = J @ J.T
    ref = J.T @ cholesky_solve(_dls(JJt), ca.vertcat(*velocities), REFERENCE_DAMPING ** 2)
    if posture is None:
        return ref
    null = posture - J.T @ cholesky_solve(_dls(JJt, NULL_DAMPING), J @ posture, NULL_DAMPING ** 2)
    null = null * ca.fmin(1.0, POSTURE_SPEED / ca.fmax(ca.norm_2(null), 1e-12))
    return ref + ca.if_else(scale > 0, scale * null, ca.SX.zeros(null.shape[0]))


def reference_acceleration(jacobians: list[ca.SX], targets: list[ca.SX], scale: ca.SX) -> ca.SX:
    """``qddot_ref`` (module docstring): ``scale`` times the damped least-squares acceleration with
    ``J qddot_ref = targets`` (each ``a - Jdot qdot``), exactly 0 where ``scale`` is."""
    J = ca.vertcat(*jacobians)
    acc = J.T @ cholesky_solve(_dls(J @ J.T), ca.vertcat(*targets), REFERENCE_DAMPING ** 2)
    return ca.if_else(scale > 0, scale * acc, ca.SX.zeros(acc.shape[0]))
