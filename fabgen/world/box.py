"""Boxes (cuboids: shelf boards, crates): centre ``x, y, z`` [m], half extents ``hx, hy, hz`` [m] along the box's
own axes and the yaw [rad] of those axes about the base z axis per slot; a half extent <= 0 disables a slot.

A slot ``(c, h, yaw)`` is the box ``|b_i| <= h_i`` in its frame ``b = R^T (p - c)``, ``R = Rz(yaw)``.

**Map**: the signed distance ``s(p)`` of the sphere centre to the box surface in units of the collision sphere's
radius ``r`` (zero at contact), ``x = s(p) / r - 1``.

* **Outside** (some ``|b_i| > h_i``): ``v = b - clamp(b, -h, h)``, ``s = |v|``, ``u = v / |v|``. Faces, edges and
  corners are one formula, the distance to the nearest point of the box, continuously differentiable outside::

      g = R u / r,     c = (|D bdot|^2 - (u . bdot)^2) / (r s),     bdot = R^T pdot

  with ``D`` the projection onto the axes outside the extent (``d^2 s / db^2 = D (I - u u^T) D / s``). In front of a
  face ``c = 0``; near an edge or a corner it is the curvature of the distance to a line or a point (it jumps
  where the nearest feature changes: the distance is C^1 there, what the fabric needs).
* **Inside**: ``s = -min_i (h_i - |b_i|)``, the depth below the nearest face ``k``, ``g = sign(b_k) R e_k / r``,
  ``c = 0`` (at a tie the first axis wins): the leaf at its floor pushes out through the nearest face.

Near and inside contact (``x < x_floor``) the leaf is evaluated at ``x_floor`` with ``s`` in the curvature at its
floor value ``(1 + x_floor) r``.
"""

from __future__ import annotations

from typing import Any

from itertools import product

import numpy as np

from .kind import (MARKER_CUBE, LeafMap, WorldKind, fields_of, finite_scale, num, rotation_about_z, vec,
                   yaw_matrix)
from .segment import segment_parameters


#: the box's edges as pairs of corners (corners indexed by their sign bits)
_BOX_EDGES = [(a, b) for a, b in product(range(8), repeat=2) if a < b and bin(a ^ b).count("1") == 1]


def box_frame(box):
    """CasADi ``R = Rz(yaw)`` of a box slot: the box's axes (columns) in the base frame."""
    import casadi as ca

    c, s = ca.cos(box[6]), ca.sin(box[6])
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def box_signed_distance(p, box):
    """CasADi ``(s, grad_b, outside_axes, b)``: the signed distance of ``p`` to the box surface, its gradient in
    the box frame (unit length), the 0/1 projection ``D`` onto the axes outside the extent, ``b = R^T (p - c)``."""
    import casadi as ca

    R = box_frame(box)
    b = R.T @ (p - box[:3])
    h = box[3:6]
    v = b - ca.fmin(ca.fmax(b, -h), h)
    vv = ca.dot(v, v)
    outside = vv > 0
    d_out = ca.sqrt(vv)
    u = v / ca.if_else(outside, d_out, 1.0)                     # unit length whenever outside (vv > 0)
    depth = h - ca.fabs(b)                                     # >= 0 on every axis inside
    first = ca.logic_and(depth[0] <= depth[1], depth[0] <= depth[2])
    second = ca.logic_and(ca.logic_not(first), depth[1] <= depth[2])
    third = ca.logic_not(ca.logic_or(first, second))
    face = ca.vertcat(first, second, third) * ca.if_else(b >= 0, 1, -1)     # sign(b_k) e_k, per axis
    s = ca.if_else(outside, d_out, -ca.mmin(depth))
    grad = ca.if_else(outside, u, face)
    D = ca.fabs(b) > h
    return s, grad, D, b


def _local_signed_distance(b, h):
    """CasADi: the signed distance of ``b`` (in the box frame) to the box ``|b_i| <= h_i``."""
    import casadi as ca

    v = b - ca.fmin(ca.fmax(b, -h), h)
    vv = ca.dot(v, v)
    return ca.if_else(vv > 0, ca.sqrt(ca.if_else(vv > 0, vv, 1.0)), -ca.mmin(h - ca.fabs(b)))


def box_edges(h) -> list[tuple[Any, Any]]:
    """The 12 edges ``(start, end)`` of the box ``|b_i| <= h_i`` in its frame: along each axis, at the four sign
    combinations of the other two."""
    import casadi as ca

    edges = []
    for axis in range(3):
        u, w = [i for i in range(3) if i != axis]
        for su in (-1.0, 1.0):
            for sw in (-1.0, 1.0):
                start, end = [None] * 3, [None] * 3
                start[axis], end[axis] = -h[axis], h[axis]
                start[u] = end[u] = su * h[u]
                start[w] = end[w] = sw * h[w]
                edges.append((ca.vertcat(*start), ca.vertcat(*end)))
    return edges


def _face_crossings(a, e, h) -> list[Any]:
    """``t in [0, 1]`` where two of the six face distances ``f_k(t) = s_k (a_i + t e_i) - h_i`` (``s_k = +-1``) of
    the segment ``a + t e`` (box frame) are equal, one per pair of faces (0 where they are parallel)."""
    import casadi as ca

    faces = [(i, sgn) for i in range(3) for sgn in (1.0, -1.0)]
    out = []
    for k, (i, si) in enumerate(faces):
        for j, sj in faces[k + 1:]:
            slope = si * e[i] - sj * e[j]
            ok = ca.fabs(slope) > 1e-12
            t = ((sj * a[j] - h[j]) - (si * a[i] - h[i])) / ca.if_else(ok, slope, 1.0)
            out.append(ca.if_else(ok, ca.fmin(ca.fmax(t, 0.0), 1.0), 0.0))
    return out


class Box(WorldKind):
    name, port, count, slot, order = "box", "boxes", "n_boxes", "box", 2
    spec_field, limit = "max_boxes", 100
    stride = 7
    fields = ("x", "y", "z", "hx", "hy", "hz", "yaw")
    unused = (0.0, 0.0, -1000.0, 0.0, 0.0, 0.0, 0.0)
    always_compiled = True
    symbol = "box"
    cpp_type = "Box"
    cpp_doc = ("A box: centre [m], half extents [m] along its own axes (one <= 0 disables the slot), and the yaw [rad] "
               "of those axes about the base z axis.")
    doc = ("boxes, per slot the centre x, y, z [m], half extents hx, hy, hz [m] and yaw [rad] about the base z "
           "axis; a half extent <= 0 disables a slot")
    rgba = (0.55, 0.4, 0.25, 1.0)
    c_random_slot = """\
slot[0] = uniform(-0.8, 0.8);
slot[1] = uniform(-0.8, 0.8);
slot[2] = uniform(0.0, 1.0);
for (i = 3; i < 6; ++i) slot[i] = uniform(0.02, 0.2);
if (chance(0.1)) slot[3 + below(3)] = k_disabled_size[below(N_DISABLED)];
slot[6] = uniform(-3.5, 3.5);"""
    c_disabled_slot = """\
slot[3 + below(3)] = k_disabled_size[below(N_DISABLED)];
if (chance(0.3)) slot[3 + below(3)] = k_disabled_size[below(N_DISABLED)];"""
    contact_case = "of half extents 3 m around the base, any yaw"
    c_contact_slot = """\
for (i = 0; i < 3; ++i) slot[i] = (i < 2 ? base[i] : 0.0) + uniform(-0.1, 0.1);
for (i = 3; i < 6; ++i) slot[i] = 3.0;
slot[6] = uniform(-3.5, 3.5);
must = 1;"""

    c_bound = """\
centre[0] = slot[0];
centre[1] = slot[1];
centre[2] = slot[2];
reach = sqrt(slot[3] * slot[3] + slot[4] * slot[4] + slot[5] * slot[5]);"""

    def active_mask(self, rows: np.ndarray) -> np.ndarray:
        return np.all(rows[:, 3:6] > 0, axis=1)

    def bound(self, slot):
        """The ball about the centre through the corners (any yaw): reach ``|(hx, hy, hz)|``."""
        return slot[0:3], (slot[3] * slot[3] + slot[4] * slot[4] + slot[5] * slot[5]) ** 0.5

    def leaf_map(self, p, pdot, slot, r, x_floor: float) -> LeafMap:
        import casadi as ca

        active = ca.logic_and(ca.logic_and(slot[3] > 0, slot[4] > 0), slot[5] > 0)
        R = box_frame(slot)
        s, grad, D, _ = box_signed_distance(p, slot)
        bdot = R.T @ pdot
        x_raw = s / r - 1
        s_leaf = ca.fmax(s, (1 + x_floor) * r)                 # the distance at the floor, for the curvature
        Dbdot = D * bdot
        curv = (ca.dot(Dbdot, Dbdot) - ca.dot(grad, bdot) ** 2) / (r * s_leaf)
        curv = ca.if_else(s > 0, curv, 0)                      # inside: the nearest face's plane, affine
        g = R @ grad / r
        return LeafMap(active, x_raw, ca.fmax(x_raw, x_floor), g, ca.dot(g, pdot), curv)

    def segment_parameter(self, a, b, slot):
        """The candidate of least signed distance among the ends, the points nearest each of the 12 edges
        (:func:`.segment.segment_parameters`) and the points where two face planes are equally far
        (:func:`_face_crossings`). Outside the box the nearest pair is an end against the box or an inner point
        against an edge (an inner point nearest a face interior makes the segment parallel to that face, and an
        end is as near); through the box the signed distance is ``max_k f_k`` of the six affine face distances
        ``f_k = +-b_i - h_i``, least at an end or where two of them cross. Either way the candidates hold the
        nearest point: the distance is exact."""
        import casadi as ca

        R = box_frame(slot)
        h = slot[3:6]
        la, lb = R.T @ (a - slot[:3]), R.T @ (b - slot[:3])
        candidates = [ca.SX(0.0), ca.SX(1.0)]
        candidates += [segment_parameters(la, lb, e0, e1)[0] for e0, e1 in box_edges(h)]
        candidates += _face_crossings(la, lb - la, h)
        best_t = candidates[0]
        best = _local_signed_distance(la, h)
        for t in candidates[1:]:
            d = _local_signed_distance(la + t * (lb - la), h)
            nearer = d < best
            best_t, best = ca.if_else(nearer, t, best_t), ca.if_else(nearer, d, best)
        return best_t

    def smooth_distance(self, p, row):
        """``|max(d, 0)| + min(max_i d_i, 0)`` with ``d = |R^T (p - c)| - h``; the norm is
        ``sqrt(|.|^2 + 1e-12) - 1e-6``, smooth at the surface, within 1e-6 m."""
        import casadi as ca

        c, h = row[0:3], row[3:6]
        cy, sy = ca.cos(row[6]), ca.sin(row[6])
        dx, dy, dz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
        local = (cy * dx + sy * dy, -sy * dx + cy * dy, dz)
        d = [ca.fmax(local[i], -local[i]) - h[i] for i in range(3)]
        outside = ca.sqrt(ca.fmax(d[0], 0) ** 2 + ca.fmax(d[1], 0) ** 2 + ca.fmax(d[2], 0) ** 2 + 1e-12) - 1e-6
        return outside + ca.fmin(ca.fmax(ca.fmax(d[0], d[1]), d[2]), 0)

    def distance(self, p: np.ndarray, row) -> np.ndarray:
        c, h, yaw = np.asarray(row[:3], dtype=float), np.asarray(row[3:6], dtype=float), float(row[6])
        if np.any(h <= 0):
            raise ValueError("box row has a half extent <= 0 (a disabled slot): it has no distance")
        b = (np.asarray(p, dtype=float) - c) @ yaw_matrix(yaw)      # rows: R^T (p - c)
        outside = np.linalg.norm(b - np.clip(b, -h, h), axis=-1)
        inside = -np.min(h - np.abs(b), axis=-1)
        return np.where(np.all(np.abs(b) <= h, axis=-1), inside, outside)

    def outline(self, row, i: int, j: int, through: np.ndarray) -> list[np.ndarray]:
        """Its 12 edges, projected."""
        c, h, R = np.asarray(row[:3], dtype=float), np.asarray(row[3:6], dtype=float), yaw_matrix(float(row[6]))
        corners = c + (np.array(list(product((-1, 1), repeat=3))) * h) @ R.T
        return [corners[[a, b]][:, [i, j]] for a, b in _BOX_EDGES]

    def add_geom(self, parent, name: str, row, *, at_origin: bool = False, **attrs):
        import mujoco

        x, y, z, hx, hy, hz, yaw = (float(v) for v in row[:7])
        return parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz],
                               pos=[0.0, 0.0, 0.0] if at_origin else [x, y, z],
                               quat=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)], rgba=list(self.rgba), **attrs)

    def parse_entry(self, entry: Any, path: str, error: type[Exception]) -> tuple[float, ...]:
        """``{center: [x, y, z], half_extents: [hx, hy, hz], yaw: psi}`` (yaw [0])."""
        b = fields_of(entry, path, {"center", "half_extents", "yaw"}, {"center", "half_extents"}, error)
        half = vec(b["half_extents"], f"{path}.half_extents", error)
        if min(half) <= 0:
            raise error(f"{path}.half_extents: every half extent must be > 0, got {list(half)}")
        return vec(b["center"], f"{path}.center", error) + half + (num(b.get("yaw", 0.0), f"{path}.yaw", error),)

    def entry(self, row) -> dict[str, Any]:
        return {"center": [float(v) for v in row[:3]], "half_extents": [float(v) for v in row[3:6]],
                "yaw": float(row[6])}

    marker_type = MARKER_CUBE
    #: a CUBE marker whose z axis is within this angle [rad] of the vertical is read as turned about z only
    UPRIGHT_TOLERANCE = 1e-6

    def from_marker(self, position, rotation, scale) -> tuple[float, ...]:
        """A CUBE marker: the same box where its pose turns about the vertical only (a box slot has a yaw);
        a tilted one is covered by its bounding box in the world's axes, ``h_i = sum_j |R_ij| s_j / 2``."""
        R, h = np.asarray(rotation, dtype=float), 0.5 * finite_scale(scale)
        c = tuple(float(v) for v in position)
        if np.arccos(np.clip(R[2, 2], -1.0, 1.0)) <= self.UPRIGHT_TOLERANCE:
            return c + tuple(float(v) for v in h) + (float(np.arctan2(R[1, 0], R[0, 0])),)
        return c + tuple(float(v) for v in np.abs(R) @ h) + (0.0,)

    def marker(self, row) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        r = np.asarray(row, dtype=float)
        return MARKER_CUBE, r[:3], rotation_about_z(float(r[6])), 2.0 * r[3:6]


KIND = Box()
