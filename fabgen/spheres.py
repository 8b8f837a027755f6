"""Collision spheres fitted to a robot's links, and a planner spec around them (``fabgen spheres``).

From a robot (a name or a URDF), :func:`fit_robot` proposes the goal link and the actuated joints, fits spheres to
each link's collision geometry, proposes self-collision pairs, and :func:`spec_yaml` writes a complete,
commented spec that :func:`fabgen.spec.load_spec` accepts.

The fit of one link
-------------------
G is the link's collision geometry: the union of its URDF ``<collision>`` shapes (boxes, cylinders, spheres,
capsules, meshes in any format coal reads), in the link frame. For a tolerance M the spheres ``B(c_k, r_k)`` are
made to satisfy::

    every sample p of G's surface:   min_k (|p - c_k| - r_k) <= 0            (covered)
    every sphere:                    B(c_k, r_k) lies within M of G          (at most M too large)

so the spheres' union lies between G's surface and G grown by M. It is made in four steps:

1. **Surface samples** ``S``: area-weighted random points on every shape, without the points inside another shape
   of the link (not on the union's surface) and without a mesh's faces inside its own overlapping shells
   (:func:`boundary_triangles`), thinned to one point per cube of side ``s`` (``s = M / 2``, coarser when the
   link's area would need more than :data:`MAX_SAMPLES` points). Every surface point lies within about
   ``sqrt(3) s`` of a sample.
2. **Candidates**: every sample (depth 0), the nodes of a grid inside G (at most :data:`GRID_POINTS` nodes in
   the link's bounding box) and points on each shape's principal axis, each with its depth ``d(c)``, the
   distance from c to G's surface (closed forms for the primitives; coal's point-to-mesh distance to a mesh's
   boundary faces; inside a mesh by its generalized winding number). The candidate sphere ``B(c, d(c) + M)`` lies
   within M of G, since ``B(c, d(c))`` lies inside G.
3. **Greedy set cover**: take the candidate sphere that covers the most samples not yet covered (ties: the
   deeper centre) until every sample is covered (each sample's own sphere covers it, so this ends). The greedy
   cover has at most ``H(n) <= 1 + ln n`` times as many spheres as the fewest candidate spheres that cover ``S``.
4. **Merge and tighten**: two spheres that one candidate can replace are replaced (:func:`_merge`); spheres that
   cover only samples that others cover are dropped, and each radius shrinks to its farthest sample (each sample
   counted for the sphere it lies deepest in) plus :data:`MARGIN` ``s``, never above ``d(c) + M``.

A link that only turns about vertical axes (the first link of most arms: every joint from the root to it revolute
about the world's z; :func:`mounting_plane`) keeps its points' heights at every pose. Its spheres stay
:data:`MOUNTING_CLEARANCE` above the base's mounting plane z = 0 (where a fixed base stands, and the table
scenario's top lies) when its geometry does: a candidate's radius is also at most its centre's height above the
plane less the clearance. Otherwise a sphere that reaches below the plane (the UR5 shoulder's, up to M beyond a
housing 3 cm above the base's bottom) lies inside every table at the base's height, at every pose.

``per_link = N`` asks instead for the smallest M (bisection, :data:`BISECTION_STEPS` halvings) at which the cover
needs at most N spheres; for N = 1 it is the best single candidate, exactly. The result states what it achieved,
measured on points the fit never saw (:func:`measure`): the farthest point of the spheres from G (``excess``, at
most M by step 2) and the farthest fresh surface point outside every sphere (``uncovered``, 0 for the samples,
up to about ``sqrt(3) s`` between them).

Geometry that cannot be read (a mesh file that is missing, or in a format coal cannot read) falls back to the
link's ``<visual>`` shapes, then to the box with the link's mass and inertia, each with a warning naming the link.

Self-collision pairs and the goal
---------------------------------
Two links are adjacent when they move together (the same joint of the reduced model carries them: a hand and its
locked fingers, the links fixed to the world) or one joint connects them. A pair of links that are not adjacent is
proposed when their spheres overlap in at least :data:`PAIR_MIN_FRACTION` of :data:`PAIR_SAMPLES` configurations
drawn uniformly within the joint limits, and are farther apart at the neutral (mid-range) pose than the two links'
tolerances together: they can approach each other, and not by the spheres' margins alone (:func:`propose_pairs`).

The goal link of an arm (:func:`fabgen.robot.describe_robot`: one chain from a fixed base) is its best tool frame:
the link its last joint moves or a link fixed to it, the first by :data:`fabgen.robot.TOOL_NAMES` (tcp, tool,
flange, end effector, hand, gripper), then the deeper; a gripper's or fingers' joints (:func:`fabgen.robot.gripper_joints`)
are not part of the chain. Of another robot it is the deepest link (most joints from the root) named like a tool
frame, else the deepest link, never one of a gripper or fingers. The joints from the root to the goal link are
actuated and every other movable joint (the gripper's among them) is locked at 0 (clipped into its limits).
"""

from __future__ import annotations

import math
import os
import re
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import coal
import numpy as np
import pinocchio as pin

from .robot import (TOOL_NAMES, Robot, _read_urdf_xml, describe_robot, gripper_links, load_robot,
                    package_dirs_for, resolve_urdf, tool_rank)


class SpheresError(ValueError):
    """Bad input of the sphere fit; the message names the option and the valid values."""


#: bounds of the tolerance M [m]
TOLERANCE_MIN, TOLERANCE_MAX = 0.005, 0.2
#: the tolerance when neither tolerance nor per_link is given [m]
DEFAULT_TOLERANCE = 0.04
#: the most spheres on one link (per_link's upper bound; a tolerance that needs more is an error)
MAX_PER_LINK = 32
#: the most surface samples of a link before the sample spacing grows (the cover's cost is samples x candidates)
MAX_SAMPLES = 2500
#: the most grid nodes (inside the link's bounding box) tried as interior centres
GRID_POINTS = 3000
#: the radius' margin beyond its farthest sample, in sample spacings
MARGIN = 0.5
#: the greedy cover may take this many times the allowed spheres before the merge step brings them down
GREEDY_SLACK = 3
#: halvings of the tolerance interval when per_link is given
BISECTION_STEPS = 12
#: configurations sampled for the self-collision pairs
PAIR_SAMPLES = 1000
#: a pair is proposed when its spheres overlap in at least this fraction of the sampled configurations
PAIR_MIN_FRACTION = 0.01
#: the seed of every random draw (surface samples, fresh samples, configurations) unless one is given
DEFAULT_SEED = 0
#: how far above the base's mounting plane the spheres of a link that only turns about vertical axes stay [m]
#: (more than the spec's rounding of radii and offsets, 0.1 mm each)
MOUNTING_CLEARANCE = 0.001
#: the goal frame's offset from the last actuated joint above which it gives the tool axis [m]
TOOL_AXIS_MIN_OFFSET = 0.01
#: an axis within this angle of a coordinate axis of the goal frame is written as that axis [rad]
TOOL_AXIS_SNAP = math.radians(2.0)


# --- shapes ---------------------------------------------------------------------------------------------------
def _unit_vectors(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly evenly spread unit vectors (the Fibonacci lattice on the sphere)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    rho = np.sqrt(1.0 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def winding_number(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Generalized winding number of a triangle mesh at each point: the solid angle the triangles subtend,
    ``sum_t Omega_t / (4 pi)``, with ``tan(Omega / 2) = a . (b x c) / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)``
    (Van Oosterom and Strackee) for the corners a, b, c relative to the point. About 1 inside a closed mesh
    (-1 for inward-facing triangles), 0 outside, and a graceful fraction near holes of an open one. Single
    precision (enough to tell inside from outside), in blocks that stay in cache."""
    A, B, C = (vertices[triangles[:, k]].astype(np.float32) for k in range(3))
    out = np.empty(len(points))
    chunk = max(1, 65536 // max(1, len(triangles)))
    for i in range(0, len(points), chunk):
        p = points[i:i + chunk].astype(np.float32)
        ax, ay, az = (A[None, :, k] - p[:, None, k] for k in range(3))
        bx, by, bz = (B[None, :, k] - p[:, None, k] for k in range(3))
        cx, cy, cz = (C[None, :, k] - p[:, None, k] for k in range(3))
        det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
        la = np.sqrt(ax * ax + ay * ay + az * az)
        lb = np.sqrt(bx * bx + by * by + bz * bz)
        lc = np.sqrt(cx * cx + cy * cy + cz * cz)
        den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la
               + (cx * ax + cy * ay + cz * az) * lb)
        out[i:i + chunk] = np.arctan2(det, den).sum(axis=1) / (2 * math.pi)
    return out


@dataclass
class Shape:
    """One collision shape of a link, placed in the link frame (``p_link = rotation @ p_shape + translation``).

    ``kind`` and ``size`` (in the shape frame): ``box`` (half extents), ``cylinder`` (radius, half length along
    z), ``capsule`` (radius, half length of its axis segment along z), ``sphere`` (radius), ``mesh`` (no size:
    ``vertices`` and ``triangles``, scaled).
    """

    kind: str
    rotation: np.ndarray
    translation: np.ndarray
    size: tuple[float, ...] = ()
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None
    bvh: object | None = field(default=None, repr=False)
    #: per triangle of a mesh: on the solid's boundary (False: a face inside the solid, where shells overlap)
    boundary: np.ndarray | None = None
    #: the boundary triangles for distances from inside (the depth of a centre)
    boundary_bvh: object | None = field(default=None, repr=False)
    #: the mesh for inside tests (winding numbers): the mesh itself, or a coarser copy of a large one
    coarse: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    #: how far the coarse mesh's surface may be from the mesh's [m] (0: the mesh itself)
    coarse_error: float = 0.0

    def _local(self, p: np.ndarray) -> np.ndarray:
        return (p - self.translation) @ self.rotation

    def _link(self, p: np.ndarray) -> np.ndarray:
        return p @ self.rotation.T + self.translation

    def _triangle_areas(self) -> np.ndarray:
        V, T = self.vertices, self.triangles
        return 0.5 * np.linalg.norm(np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]), axis=1)

    @property
    def area(self) -> float:
        """Surface area [m^2]."""
        if self.kind == "box":
            x, y, z = self.size
            return 8.0 * (x * y + y * z + z * x)
        if self.kind == "sphere":
            return 4.0 * math.pi * self.size[0] ** 2
        if self.kind == "cylinder":
            r, h = self.size
            return 2.0 * math.pi * r * (2.0 * h) + 2.0 * math.pi * r * r
        if self.kind == "capsule":
            r, h = self.size
            return 2.0 * math.pi * r * (2.0 * h) + 4.0 * math.pi * r * r
        return float(self._triangle_areas()[self.boundary].sum())

    def corners(self) -> np.ndarray:
        """Points in the link frame whose bounding box contains the shape."""
        if self.kind == "mesh":
            return self._link(self.vertices)
        if self.kind == "box":
            half = np.array(self.size)
        elif self.kind == "sphere":
            half = np.full(3, self.size[0])
        else:
            r, h = self.size
            half = np.array([r, r, h + (r if self.kind == "capsule" else 0.0)])
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return self._link(signs * half)

    def axis_points(self, n: int) -> np.ndarray:
        """``n`` points on the shape's principal axis (link frame), candidate centres of spheres along it: a
        sphere's centre; the axis of a cylinder or capsule; the longest centre line of a box; a mesh's first
        principal axis through the centroid of its vertices, across their extent."""
        if self.kind == "sphere":
            return self._link(np.zeros((1, 3)))
        if self.kind == "mesh":
            centre = self.vertices.mean(axis=0)
            _, _, vt = np.linalg.svd(self.vertices - centre, full_matrices=False)
            extent = (self.vertices - centre) @ vt[0]
            s = np.linspace(extent.min(), extent.max(), n)
            return self._link(centre + s[:, None] * vt[0])
        if self.kind == "box":
            k = int(np.argmax(self.size))
            line = np.zeros((n, 3))
            line[:, k] = np.linspace(-self.size[k], self.size[k], n + 2)[1:-1]
            return self._link(line)
        line = np.zeros((n, 3))
        line[:, 2] = np.linspace(-self.size[1], self.size[1], n)
        return self._link(line)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` points uniformly distributed over the surface (by area; a mesh's boundary triangles), in the link
        frame."""
        if self.kind == "sphere":
            return self._link(self.size[0] * _unit_vectors(rng, n))
        if self.kind == "box":
            h = np.array(self.size)
            face_area = np.array([h[1] * h[2], h[0] * h[2], h[0] * h[1]] * 2)
            face = rng.choice(6, size=n, p=face_area / face_area.sum())
            p = rng.uniform(-1.0, 1.0, size=(n, 3)) * h
            axis = face % 3
            p[np.arange(n), axis] = np.where(face < 3, 1.0, -1.0) * h[axis]
            return self._link(p)
        if self.kind in ("cylinder", "capsule"):
            r, h = self.size
            side = 2.0 * math.pi * r * 2.0 * h
            ends = (2.0 if self.kind == "cylinder" else 4.0) * math.pi * r * r
            on_side = rng.uniform(size=n) < side / (side + ends)
            p = np.empty((n, 3))
            k = int(on_side.sum())
            phi = rng.uniform(0, 2 * math.pi, size=k)
            p[on_side] = np.column_stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(-h, h, size=k)])
            m = n - k
            if self.kind == "cylinder":   # the two discs, uniform by area
                rho, phi = r * np.sqrt(rng.uniform(size=m)), rng.uniform(0, 2 * math.pi, size=m)
                z = np.where(rng.uniform(size=m) < 0.5, h, -h)
                p[~on_side] = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
            else:                         # the two half spheres
                u = r * _unit_vectors(rng, m)
                u[:, 2] += np.where(u[:, 2] >= 0, h, -h)
                p[~on_side] = u
            return self._link(p)
        areas = np.where(self.boundary, self._triangle_areas(), 0.0)
        t = rng.choice(len(areas), size=n, p=areas / areas.sum())
        r1, r2 = np.sqrt(rng.uniform(size=n)), rng.uniform(size=n)
        V, T = self.vertices, self.triangles[t]
        p = ((1 - r1)[:, None] * V[T[:, 0]] + (r1 * (1 - r2))[:, None] * V[T[:, 1]]
             + (r1 * r2)[:, None] * V[T[:, 2]])
        return self._link(p)

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Distance of each link-frame point to the surface, negative inside."""
        q = self._local(np.atleast_2d(p))
        if self.kind == "sphere":
            return np.linalg.norm(q, axis=1) - self.size[0]
        if self.kind == "box":
            d = np.abs(q) - np.array(self.size)
            return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)
        if self.kind == "cylinder":
            r, h = self.size
            d = np.column_stack([np.linalg.norm(q[:, :2], axis=1) - r, np.abs(q[:, 2]) - h])
            return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)
        if self.kind == "capsule":
            r, h = self.size
            q = q.copy()
            q[:, 2] -= np.clip(q[:, 2], -h, h)
            return np.linalg.norm(q, axis=1) - r
        inside = self.inside(p)
        return np.where(inside, -1.0, 1.0) * self._mesh_distance(q)

    def inside(self, p: np.ndarray) -> np.ndarray:
        """Whether each link-frame point lies inside the shape (a mesh: |winding number| > 1/2 of its coarse
        copy, so wrong only within :attr:`coarse_error` of the surface)."""
        if self.kind != "mesh":
            return self.signed_distance(p) < 0.0
        q = self._local(np.atleast_2d(p))
        V, T = self.coarse
        lo, hi = V.min(axis=0) - self.coarse_error, V.max(axis=0) + self.coarse_error
        box = np.all((q >= lo) & (q <= hi), axis=1)
        out = np.zeros(len(q), dtype=bool)
        if box.any():
            out[box] = np.abs(winding_number(q[box], V, T)) > 0.5
        return out

    def depth(self, p: np.ndarray) -> np.ndarray:
        """Distance of link-frame points inside the shape to its boundary (a mesh: to its boundary triangles)."""
        if self.kind != "mesh":
            return -self.signed_distance(p)
        return self._mesh_distance(self._local(np.atleast_2d(p)), self.boundary_bvh)

    def _mesh_distance(self, q: np.ndarray, bvh=None) -> np.ndarray:
        """Unsigned distance of shape-frame points to the mesh's triangles (coal), or to those of ``bvh``."""
        bvh = self.bvh if bvh is None else bvh
        point = coal.Sphere(1e-9)
        request, identity = coal.DistanceRequest(), coal.Transform3s()
        out = np.empty(len(q))
        for i, x in enumerate(q):
            result = coal.DistanceResult()
            out[i] = max(0.0, coal.distance(bvh, identity, point, coal.Transform3s(np.eye(3), x), request,
                                            result)) + 1e-9
        return out


#: distance off a face at which its two sides are probed [m]
_PROBE = 1e-3
#: meshes with more triangles keep every face as boundary (classifying costs triangles^2)
_CLASSIFY_MAX = 3000


def _both_sides_inside(points: np.ndarray, normals: np.ndarray, V: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Whether the points of faces with these normals have the solid on both sides (|winding number| > 1/2 at
    ``p +- _PROBE n``): faces inside the solid, where closed shells of one mesh overlap."""
    n = len(points)
    w = winding_number(np.concatenate([points + _PROBE * normals, points - _PROBE * normals]), V, T)
    return (np.abs(w[:n]) > 0.5) & (np.abs(w[n:]) > 0.5)


def boundary_triangles(V: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Per triangle: whether it lies on the boundary of the solid the mesh encloses. A collision mesh may be made
    of overlapping closed shells (the UR arms' are); their faces inside the other shells are not on the surface.
    A triangle is inside when its centroid and three points between the centroid and its corners all have the
    solid on both sides; a check of 256 centroids first skips meshes without such faces, and meshes of more than
    :data:`_CLASSIFY_MAX` triangles keep every face (conservative: depths are then measured to every face)."""
    A, B, C = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    normal = np.cross(B - A, C - A)
    length = np.linalg.norm(normal, axis=1)
    good = length > 1e-14
    normal[good] /= length[good, None]
    centroid = (A + B + C) / 3.0
    probe = np.random.default_rng(0).choice(np.flatnonzero(good), size=min(256, int(good.sum())), replace=False)
    if len(T) > _CLASSIFY_MAX or not _both_sides_inside(centroid[probe], normal[probe], V, T).any():
        return np.ones(len(T), dtype=bool)
    inside = good.copy()
    for corner in (None, A, B, C):
        points = centroid if corner is None else centroid + 0.6 * (corner - centroid)
        inside[inside] = _both_sides_inside(points[inside], normal[inside], V, T)
    return ~inside


#: meshes with more triangles are tested for inside points on a coarser copy (vertex clustering)
COARSE_TRIANGLES = 2000


def coarse_mesh(V: np.ndarray, T: np.ndarray, most: int = COARSE_TRIANGLES) -> tuple[np.ndarray, np.ndarray, float]:
    """A copy of a mesh with at most ``most`` triangles by vertex clustering (the vertices in each cube of a grid
    merge into their mean; triangles that collapse go), and how far its vertices moved at most (the cube's
    diagonal); the mesh itself when it is small enough."""
    if len(T) <= most:
        return V, T, 0.0
    lo = V.min(axis=0)
    cell = float((V.max(axis=0) - lo).max()) / 128.0
    while True:
        _, cluster, count = np.unique(np.floor((V - lo) / cell).astype(np.int64), axis=0, return_inverse=True,
                                      return_counts=True)
        cluster = cluster.ravel()
        merged = np.zeros((len(count), 3))
        np.add.at(merged, cluster, V)
        merged /= count[:, None]
        faces = cluster[T]
        faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
        if len(faces) <= most:
            return merged, faces, cell * math.sqrt(3.0)
        cell *= 1.4


def mesh_shape(bvh, rotation: np.ndarray, translation: np.ndarray) -> Shape:
    """A :class:`Shape` of a loaded coal mesh (its vertices already scaled), its boundary triangles classified."""
    V = np.array(bvh.vertices(), dtype=float)
    T = np.array([[bvh.tri_indices(i)[k] for k in range(3)] for i in range(bvh.num_tris)], dtype=np.int64)
    T = T.reshape(-1, 3)
    boundary = boundary_triangles(V, T)
    outer = bvh
    if not boundary.all():
        outer = coal.BVHModelOBBRSS()
        outer.beginModel(int(boundary.sum()), len(V))
        outer.addVertices(V)
        outer.addTriangles(T[boundary])
        outer.endModel()
    Vc, Tc, error = coarse_mesh(V, T)
    return Shape("mesh", rotation, translation, vertices=V, triangles=T, bvh=bvh, boundary=boundary,
                 boundary_bvh=outer, coarse=(Vc, Tc), coarse_error=error)


# --- reading a link's geometry from the URDF ----------------------------------------------------------------------
class _Unreadable(Exception):
    """A URDF geometry element that cannot be turned into a :class:`Shape` (the message says why)."""


@dataclass
class LinkGeometry:
    """The shapes of one link and where they came from: ``collision``, ``visual`` (the collision geometry
    could not be read) or ``inertia box`` (neither could)."""

    link: str
    shapes: list[Shape]
    source: str


def _floats(raw: str | None, n: int, what: str, default: Sequence[float], *, uniform: bool = False) -> list[float]:
    """The ``n`` finite numbers of an attribute (``default`` when absent; ``uniform``: one number stands for all)."""
    if raw is None:
        return list(default)
    try:
        values = [float(v) for v in raw.split()]
    except ValueError:
        values = []
    if uniform and len(values) == 1:
        values *= n
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise _Unreadable(f"{what}=\"{raw}\" is not {n} finite numbers")
    return values


def mesh_file(filename: str, urdf: Path) -> Path:
    """The file of a URDF mesh ``filename``: ``package://`` paths under the folders of
    :func:`fabgen.robot.package_dirs_for`, ``file://`` and absolute paths as they are, others relative to the
    URDF's folder."""
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        dirs = package_dirs_for(urdf)
        for d in dirs:
            if (Path(d) / rest).is_file():
                return Path(d) / rest
        raise _Unreadable(f"mesh {filename} is in none of {', '.join(dirs)}")
    p = Path(filename[len("file://"):] if filename.startswith("file://") else filename)
    p = p if p.is_absolute() else urdf.parent / p
    if not p.is_file():
        raise _Unreadable(f"mesh file {p} does not exist")
    return p


def _shape(element: ET.Element, urdf: Path) -> Shape:
    """The :class:`Shape` of a ``<collision>`` or ``<visual>`` element."""
    origin = element.find("origin")
    xyz = _floats(None if origin is None else origin.get("xyz"), 3, "xyz", (0, 0, 0))
    rpy = _floats(None if origin is None else origin.get("rpy"), 3, "rpy", (0, 0, 0))
    R, t = pin.rpy.rpyToMatrix(*rpy), np.array(xyz)
    geometry = element.find("geometry")
    g = None if geometry is None else next(iter(geometry), None)
    if g is None:
        raise _Unreadable("no <geometry> shape")

    def positive(key: str) -> float:
        v = _floats(g.get(key), 1, key, ())[0] if g.get(key) is not None else None
        if v is None or not v > 0:
            raise _Unreadable(f"<{g.tag}> needs a positive {key}, got {g.get(key)!r}")
        return v

    if g.tag == "box":
        size = _floats(g.get("size"), 3, "size", ())
        if min(size) <= 0:
            raise _Unreadable(f"<box size=\"{g.get('size')}\"> needs three positive sides")
        return Shape("box", R, t, tuple(0.5 * s for s in size))
    if g.tag == "sphere":
        return Shape("sphere", R, t, (positive("radius"),))
    if g.tag in ("cylinder", "capsule"):
        return Shape(g.tag, R, t, (positive("radius"), 0.5 * positive("length")))
    if g.tag == "mesh":
        path = mesh_file(g.get("filename") or "", urdf)
        scale = _floats(g.get("scale"), 3, "scale", (1, 1, 1), uniform=True)
        try:
            bvh = coal.MeshLoader().load(str(path), np.array(scale, dtype=float))
        except Exception as e:   # coal's loader raises several kinds of errors for a file it cannot read
            raise _Unreadable(f"mesh file {path} cannot be read ({str(e).strip() or type(e).__name__})") from None
        if bvh.num_tris == 0:
            raise _Unreadable(f"mesh file {path} has no triangles")
        shape = mesh_shape(bvh, R, t)
        if not shape.area > 0:
            raise _Unreadable(f"mesh file {path} has no area (its triangles are degenerate)")
        return shape
    raise _Unreadable(f"geometry <{g.tag}> is not a box, cylinder, sphere, capsule or mesh")


def _inertia_box(link: ET.Element) -> Shape | None:
    """The uniform box with the link's mass and inertia (sides from the principal moments: for a box of sides
    a, b, c, ``I_1 = m (b^2 + c^2) / 12``, so ``a^2 = 6 (I_2 + I_3 - I_1) / m``), or ``None`` without them."""
    mass, inertia = link.find("inertial/mass"), link.find("inertial/inertia")
    if mass is None or inertia is None:
        return None
    try:
        m = float(mass.get("value", "0"))
        i = {k: float(inertia.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    except ValueError:
        return None
    if not m > 0:
        return None
    I = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])
    moments, axes = np.linalg.eigh(I)
    sides2 = 6.0 * (moments.sum() - 2.0 * moments) / m
    if not np.all(np.isfinite(sides2)) or sides2.max() <= 0:
        return None
    half = 0.5 * np.sqrt(np.maximum(sides2, (0.01 * math.sqrt(sides2.max())) ** 2))
    origin = link.find("inertial/origin")
    xyz = _floats(None if origin is None else origin.get("xyz"), 3, "xyz", (0, 0, 0))
    rpy = _floats(None if origin is None else origin.get("rpy"), 3, "rpy", (0, 0, 0))
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1
    return Shape("box", pin.rpy.rpyToMatrix(*rpy) @ axes, np.array(xyz), tuple(half))


def read_link_geometry(urdf: Path, links: Sequence[str], required: Sequence[str] = (),
                       warn: Callable[[str], None] = lambda message: None) -> dict[str, LinkGeometry]:
    """The collision geometry of ``links`` (link frame), with the fallbacks of the module docstring.

    A link without ``<collision>`` elements is left out, unless it is ``required`` (then its visual shapes or its
    inertia box are used, with a warning). Each fallback is reported through ``warn`` with the link's name.
    """
    root = _read_urdf_xml(urdf)
    elements = {el.get("name"): el for el in root.findall("link")}
    out: dict[str, LinkGeometry] = {}
    for link in links:
        el = elements.get(link)
        if el is None:
            continue
        collisions = el.findall("collision")
        if not collisions and link not in required:
            continue
        shapes, problems = [], []
        for c in collisions:
            try:
                shapes.append(_shape(c, urdf))
            except _Unreadable as e:
                problems.append(str(e))
        if shapes and not problems:
            out[link] = LinkGeometry(link, shapes, "collision")
            continue
        why = "; ".join(problems) if problems else "it has no <collision> element"
        visual, visual_problems = [], []
        for v in el.findall("visual"):
            try:
                visual.append(_shape(v, urdf))
            except _Unreadable as e:
                visual_problems.append(str(e))
        if visual and not visual_problems:
            warn(f"link {link}: its collision geometry cannot be used ({why}); its visual geometry is fitted instead")
            out[link] = LinkGeometry(link, visual, "visual")
        elif shapes:
            warn(f"link {link}: part of its collision geometry cannot be used ({why}); the rest is fitted")
            out[link] = LinkGeometry(link, shapes, "part of collision")
        else:
            box = _inertia_box(el)
            if box is None:
                warn(f"link {link}: neither its collision nor its visual geometry can be used ({why}) and it has no "
                     "mass and inertia to size a box: no spheres; place them by hand")
                continue
            warn(f"link {link}: neither its collision nor its visual geometry can be used ({why}); the box with its "
                 f"mass and inertia ({' x '.join(f'{2 * h:.3f}' for h in box.size)} m) is fitted instead")
            out[link] = LinkGeometry(link, [box], "inertia box")
    return out


# --- fitting ------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LinkFit:
    """The spheres of one link (link frame) and what the fit achieved.

    Attributes:
        tolerance: the bound M the cover was made for [m] (with ``per_link``, the smallest found).
        excess: measured: how far the spheres reach beyond the geometry at most [m] (<= tolerance).
        uncovered: measured: how far a fresh surface point lies outside every sphere at most [m].
        spacing: the surface samples' spacing s [m].
        samples: the number of surface samples covered.
        source: where the geometry came from (see :class:`LinkGeometry`).
        seconds: the fit's time.
        mounted: the spheres were kept above the base's mounting plane (:func:`mounting_plane`).
    """

    link: str
    centres: np.ndarray
    radii: np.ndarray
    tolerance: float
    excess: float
    uncovered: float
    spacing: float
    samples: int
    source: str
    seconds: float
    mounted: bool = False


def _thin(points: np.ndarray, spacing: float) -> np.ndarray:
    """One point per occupied cube of side ``spacing`` (the first of the random order in each)."""
    keys = np.floor(points / spacing).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[np.sort(first)]


def _strictly_inside(shape: Shape, p: np.ndarray) -> np.ndarray:
    """Inside ``shape`` and not on its surface (a point where two primitives touch stays on the surface)."""
    return shape.inside(p) if shape.kind == "mesh" else shape.signed_distance(p) < -1e-7


def surface_points(shapes: Sequence[Shape], rng: np.random.Generator, n: int) -> np.ndarray:
    """About ``n`` random points on the surface of the union of ``shapes`` (by area; points inside another shape
    are dropped)."""
    areas = np.array([s.area for s in shapes])
    counts = np.maximum(8, np.round(n * areas / areas.sum()).astype(int))
    out = []
    for i, (shape, k) in enumerate(zip(shapes, counts)):
        p = shape.sample(rng, int(k))
        for j, other in enumerate(shapes):
            if j != i and len(p):
                p = p[~_strictly_inside(other, p)]
        out.append(p)
    return np.concatenate(out)


def _union_sdf(shapes: Sequence[Shape], p: np.ndarray) -> np.ndarray:
    return np.min([s.signed_distance(p) for s in shapes], axis=0)


def _interior(shapes: Sequence[Shape], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes of a grid (at most about ``n`` in the bounding box) and points on each shape's principal axis
    (:meth:`Shape.axis_points`, four per grid spacing) inside the union, and their depths (the largest
    distance to the surface of a shape that contains them, a lower bound of the distance to the union's; nodes
    closer to a coarsened mesh's surface than its error are left out, as its inside test may be wrong there)."""
    corners = np.concatenate([s.corners() for s in shapes])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    h = max(float(np.prod(np.maximum(hi - lo, 1e-6)) / n) ** (1 / 3), 1e-4)
    axes = [np.arange(a + 0.5 * h, b, h) if b - a > h else np.array([0.5 * (a + b)]) for a, b in zip(lo, hi)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    along = max(2, int(np.ceil(float((hi - lo).max()) / h)) * 4)
    grid = np.concatenate([grid, *(s.axis_points(along) for s in shapes)])
    depth = np.zeros(len(grid))
    for s in shapes:
        inside = s.inside(grid)
        if inside.any():
            d = s.depth(grid[inside])
            depth[inside] = np.maximum(depth[inside], np.where(d > s.coarse_error, d, 0.0))
    keep = depth > 0
    return grid[keep], depth[keep]


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a_i - b_j| as float32, (len(a), len(b))."""
    a32, b32 = a.astype(np.float32), b.astype(np.float32)
    d2 = (a32 * a32).sum(1)[:, None] + (b32 * b32).sum(1)[None, :] - 2.0 * a32 @ b32.T
    return np.sqrt(np.maximum(d2, 0.0))


def _greedy(cover: np.ndarray, depth: np.ndarray, cap: int) -> list[int] | None:
    """Greedy set cover of the columns of ``cover`` by its rows (ties: the deeper row); ``None`` past ``cap``."""
    gains = cover.sum(axis=1).astype(np.int64)
    tie = 0.5 * depth / (depth.max() + 1e-12)
    uncovered = np.ones(cover.shape[1], dtype=bool)
    chosen: list[int] = []
    while uncovered.any():
        if len(chosen) >= cap:
            return None
        k = int(np.argmax(gains + tie))
        newly = cover[k] & uncovered
        uncovered &= ~newly
        gains -= cover[:, newly].sum(axis=1)
        chosen.append(k)
    return chosen


def _merge(chosen: list[int], cover: np.ndarray, centres: np.ndarray, reach: np.ndarray) -> list[int]:
    """Local search after the greedy cover: while two chosen spheres can be replaced by one candidate that covers
    every sample only those two cover, replace them (the candidate covering the most samples). Only spheres whose
    centres are at most twice the largest candidate radius (``reach``) apart are tried."""
    chosen = list(chosen)
    far = 2.0 * float(reach.max())
    counts = cover.sum(axis=1)
    merged = True
    while merged and len(chosen) > 1:
        merged = False
        C = cover[chosen]
        times = C.sum(axis=0)
        for i in range(len(chosen)):
            for j in range(i + 1, len(chosen)):
                if np.linalg.norm(centres[chosen[i]] - centres[chosen[j]]) > far:
                    continue
                only = (C[i] | C[j]) & (times - C[i] - C[j] == 0)
                able = cover[:, only].all(axis=1)
                if able.any():
                    k = int(np.argmax(np.where(able, counts, -1)))
                    chosen = [c for n, c in enumerate(chosen) if n not in (i, j)] + [k]
                    merged = True
                    break
            if merged:
                break
    return chosen


def _tighten(chosen: list[int], D: np.ndarray, R: np.ndarray, margin: float) -> tuple[list[int], np.ndarray]:
    """Drop the chosen spheres that cover nothing alone (the last chosen first); shrink each radius to its
    farthest sample (each sample counted for the sphere it lies deepest in) plus ``margin``, at most ``R``."""
    kept = list(chosen)
    cover = D[kept] <= R[kept, None]
    for i in range(len(kept) - 1, -1, -1):
        others = np.delete(cover, i, axis=0)
        if len(kept) > 1 and others.any(axis=0).all():
            kept.pop(i)
            cover = others
    slack = np.where(cover, R[kept, None] - D[kept], -np.inf)
    owner = np.argmax(slack, axis=0)
    radii = np.array([min(R[k], float(D[k, owner == i].max()) + margin) for i, k in enumerate(kept)])
    return kept, radii


def measure(shapes: Sequence[Shape], centres: np.ndarray, radii: np.ndarray, rng: np.random.Generator,
            n_surface: int = 6000) -> tuple[float, float]:
    """(excess, uncovered) of spheres on a link's shapes, from points the fit did not use: the largest distance
    to the geometry of points of the spheres (their surfaces, half-radius shells and centres), and the largest
    distance outside every sphere of fresh random surface points."""
    fresh = surface_points(shapes, rng, n_surface)
    gap = (_distances(fresh, centres) - radii[None, :].astype(np.float32)).min(axis=1)
    u = fibonacci_sphere(96)
    points = np.concatenate([c + np.concatenate([r * u, 0.5 * r * u[::3], [[0.0, 0.0, 0.0]]])
                             for c, r in zip(centres, radii)])
    return max(0.0, float(_union_sdf(shapes, points).max())), max(0.0, float(gap.max()))


def fit_link(geometry: LinkGeometry, *, tolerance: float | None = None, per_link: int | None = None,
             rng: np.random.Generator | None = None, mounting: tuple[np.ndarray, float] | None = None) -> LinkFit:
    """Spheres covering one link's geometry (see the module docstring): within ``tolerance`` with the fewest
    the greedy cover finds, or with at most ``per_link`` spheres and the smallest tolerance found.

    ``mounting = (n, h)``: a half-space ``n . p >= h`` of the link frame (unit ``n``) that the spheres stay in, at
    least :data:`MOUNTING_CLEARANCE` inside, when the geometry's samples lie that far inside: a candidate's radius is
    at most ``n . c - h - MOUNTING_CLEARANCE`` besides ``d(c) + M`` (each sample's own sphere still covers it, so the
    cover ends)."""
    start = time.perf_counter()
    rng = rng or np.random.default_rng(DEFAULT_SEED)
    shapes = geometry.shapes
    area = sum(s.area for s in shapes)
    floor = math.sqrt(2.0 * area / MAX_SAMPLES)
    spacing = max(0.5 * tolerance, floor) if tolerance is not None else min(max(floor, 0.0025), 0.02)
    dense = surface_points(shapes, rng, int(min(60000, max(4000, 16 * area / spacing ** 2))))
    samples = _thin(dense, spacing)
    inner, inner_depth = _interior(shapes, GRID_POINTS)
    candidates = np.concatenate([samples, inner])
    depth = np.concatenate([np.zeros(len(samples)), inner_depth])
    D = _distances(candidates, samples)
    ceiling = None
    if mounting is not None and float((dense @ mounting[0]).min()) >= mounting[1] + MOUNTING_CLEARANCE:
        ceiling = np.maximum(candidates @ mounting[0] - mounting[1] - MOUNTING_CLEARANCE, 0.0)

    def reach(M: float) -> np.ndarray:
        """Each candidate's largest radius at tolerance M."""
        return depth + M if ceiling is None else np.minimum(depth + M, ceiling)

    def cover(M: float, cap: int) -> list[int] | None:
        """The greedy cover at tolerance M after the merge step, or ``None`` with more than ``cap`` spheres."""
        within = D <= reach(M)[:, None]
        chosen = _greedy(within, depth, GREEDY_SLACK * cap)
        if chosen is not None:
            chosen = _merge(chosen, within, candidates, reach(M))
        return chosen if chosen is not None and len(chosen) <= cap else None

    if tolerance is not None:
        M, chosen = tolerance, cover(tolerance, MAX_PER_LINK)
        if chosen is None:
            raise SpheresError(f"link {geometry.link}: more than {MAX_PER_LINK} spheres are needed for a tolerance of "
                               f"{tolerance:g} m; raise --tolerance, or give --per-link N (at most {MAX_PER_LINK})")
    else:
        far = D.max(axis=1)
        single = far - depth                # the tolerance at which each candidate alone covers every sample
        if ceiling is not None:             # ... if the mounting plane lets it reach so far
            single = np.where(ceiling >= far, single, np.inf)
        best = int(np.argmin(single))
        if np.isfinite(single[best]):
            M, chosen = max(float(single[best]), 0.0), [best]
        else:                               # no single sphere above the plane: the cover at the largest tolerance
            M, chosen = TOLERANCE_MAX, cover(TOLERANCE_MAX, per_link)
            if chosen is None:
                raise SpheresError(f"link {geometry.link}: {per_link} sphere(s) above the base's mounting plane cannot "
                                   f"cover it within {TOLERANCE_MAX:g} m; give a larger --per-link")
        lo, hi = 0.0, M
        for _ in range(BISECTION_STEPS if per_link > 1 else 0):
            mid = 0.5 * (lo + hi)
            c = cover(mid, per_link)
            if c is None:
                lo = mid
            else:
                hi, M, chosen = mid, mid, c
    kept, radii = _tighten(chosen, D, reach(M), MARGIN * spacing)
    centres = candidates[kept]
    excess, uncovered = measure(shapes, centres, radii, rng)
    return LinkFit(geometry.link, centres, radii, M, excess, uncovered, spacing, len(samples), geometry.source,
                   time.perf_counter() - start, ceiling is not None)


# --- pairs, goal, joints -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PairProposal:
    """Two links' sphere distance over the sampled configurations (negative: the spheres overlap) [m]."""

    links: tuple[str, str]
    closest: float
    overlap_fraction: float
    neutral: float


def _carrier(robot: Robot, link: str) -> int:
    return int(robot.model.frames[robot.frame_id(link)].parentJoint)


def adjacent(robot: Robot, a: str, b: str) -> bool:
    """Whether links ``a`` and ``b`` move together (one joint of the reduced model carries both) or one joint
    connects them."""
    ja, jb = _carrier(robot, a), _carrier(robot, b)
    return ja == jb or int(robot.model.parents[ja]) == jb or int(robot.model.parents[jb]) == ja


def sphere_distances(robot: Robot, fits: dict[str, LinkFit], pairs: Sequence[tuple[str, str]],
                     configurations: np.ndarray) -> np.ndarray:
    """``(len(configurations), len(pairs))``: per configuration and pair, the smallest distance between a sphere
    of one link and a sphere of the other (``|c_i - c_j| - r_i - r_j``, Pinocchio's forward kinematics)."""
    model, data = robot.model, robot.model.createData()
    links = list(dict.fromkeys(x for p in pairs for x in p))
    ids = {link: robot.frame_id(link) for link in links}
    out = np.empty((len(configurations), len(pairs)))
    for n, q in enumerate(configurations):
        pin.forwardKinematics(model, data, robot.pinocchio_q(q))
        world = {}
        for link in links:
            M = pin.updateFramePlacement(model, data, ids[link])
            world[link] = fits[link].centres @ M.rotation.T + M.translation
        for k, (a, b) in enumerate(pairs):
            d = np.linalg.norm(world[a][:, None, :] - world[b][None, :, :], axis=2)
            out[n, k] = (d - fits[a].radii[:, None] - fits[b].radii[None, :]).min()
    return out


def propose_pairs(robot: Robot, fits: dict[str, LinkFit], rng: np.random.Generator,
                  samples: int = PAIR_SAMPLES) -> tuple[list[PairProposal], dict[str, list[PairProposal]]]:
    """Self-collision pairs (see the module docstring): the proposed ones, and the others by reason
    (``adjacent``, ``apart``: never overlap in the samples, ``rare``: in fewer than :data:`PAIR_MIN_FRACTION` of
    them, ``neutral``: closer at the neutral pose than the two links' tolerances together).

    The spheres of a link reach up to its tolerance beyond it, so two links' spheres closer than the sum of their
    tolerances may be that close by their margins alone: such a pair (a compact wrist's links two joints apart)
    would hold the joints between them at rest, and is not proposed."""
    links = list(fits)
    candidates = [(a, b) for i, a in enumerate(links) for b in links[i + 1:]]
    rejected: dict[str, list[PairProposal]] = {"adjacent": [], "apart": [], "rare": [], "neutral": []}
    rejected["adjacent"] = [PairProposal(p, math.nan, math.nan, math.nan) for p in candidates if adjacent(robot, *p)]
    candidates = [p for p in candidates if not adjacent(robot, *p)]
    if not candidates:
        return [], rejected
    Q = np.array([robot.random_configuration(rng) for _ in range(samples)])
    d = sphere_distances(robot, fits, candidates, Q)
    d0 = sphere_distances(robot, fits, candidates, robot.neutral()[None, :])[0]
    proposed = []
    for k, (a, b) in enumerate(candidates):
        deeper = (b, a) if _depth(robot, b) > _depth(robot, a) else (a, b)
        p = PairProposal(deeper, float(d[:, k].min()), float((d[:, k] < 0).mean()), float(d0[k]))
        if d0[k] < fits[a].tolerance + fits[b].tolerance:
            rejected["neutral"].append(p)
        elif p.closest >= 0:
            rejected["apart"].append(p)
        elif p.overlap_fraction < PAIR_MIN_FRACTION:
            rejected["rare"].append(p)
        else:
            proposed.append(p)
    return proposed, rejected


def _depth(robot: Robot, link: str) -> int:
    """The number of joints between the root and ``link``."""
    j, n = _carrier(robot, link), 0
    while j > 0:
        n, j = n + 1, int(robot.model.parents[j])
    return n


def _frame_depth(robot: Robot, link: str) -> int:
    f, n = robot.frame_id(link), 0
    while f > 0:
        n, f = n + 1, int(robot.model.frames[f].parentFrame)
    return n


def propose_goal(robot: Robot) -> tuple[str, str]:
    """(goal link, why) of a robot with every movable joint (see the module docstring): an arm's best tool frame
    (:func:`fabgen.robot.describe_robot`: its chain's last link or a link fixed to it, by
    :data:`~fabgen.robot.TOOL_NAMES`), else the deepest link named like a tool frame, else the deepest link; never a
    link of the gripper or fingers (:func:`fabgen.robot.gripper_links`), whose joints are locked."""
    summary = describe_robot(robot.urdf)
    grip = f"; gripper joint{'s' if len(summary.gripper_joints) > 1 else ''} {', '.join(summary.gripper_joints)} " \
           "locked" if summary.gripper_joints else ""
    if summary.group == "arm":
        link = summary.tool_frames[0]
        rank = tool_rank(link)
        what = f"{TOOL_NAMES[rank][0]} by its name" if rank < len(TOOL_NAMES) else "no link is named like a tool frame"
        return link, f"{what}, at the end of the arm's chain of {len(summary.arm_joints)} joints{grip}"
    skip = gripper_links(robot.urdf)
    links = [link for link in robot.link_names if link not in skip] or robot.link_names
    for what, pattern in TOOL_NAMES:
        named = [link for link in links if re.search(pattern, link.lower())]
        if named:
            link = max(named, key=lambda x: (_depth(robot, x), _frame_depth(robot, x)))
            return link, f"{what} by its name, {_depth(robot, link)} joints from the root{grip}"
    link = max(links, key=lambda x: (_depth(robot, x), _frame_depth(robot, x)))
    return link, (f"no link is named like a tool frame: the last link of the longest chain ({_depth(robot, link)} "
                  f"joints){grip}")


def chain_joints(robot: Robot, link: str) -> list[str]:
    """The joints from the root to ``link``, root first."""
    j, out = _carrier(robot, link), []
    while j > 0:
        out.append(robot.model.names[j])
        j = int(robot.model.parents[j])
    return out[::-1]


def mounting_plane(robot: Robot, link: str) -> tuple[np.ndarray, float] | None:
    """The base's mounting plane ``z = 0`` (the world's, where a fixed base stands and the table scenario's top
    lies) as a half-space ``n . p >= h`` of ``link``'s frame, for a link that only turns about vertical axes
    (every joint from the root to it revolute about the world's z at the neutral pose, so about z at every pose:
    the link's points keep their heights): ``n = R^T e_z``, ``h = -p_z``. ``None`` for any other link, and for the
    links fixed to the world (their spheres avoid no obstacle)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(robot.neutral()))
    j = _carrier(robot, link)
    if j == 0 or robot.base is not None:
        return None
    while j > 0:
        step = robot._steps[j - 1]
        axis = data.oMi[j].rotation @ step.axis
        if step.kind != "revolute" or abs(abs(float(axis[2])) - 1.0) > 1e-9:
            return None
        j = int(robot.model.parents[j])
    M = data.oMf[robot.frame_id(link)]
    return M.rotation.T @ np.array([0.0, 0.0, 1.0]), -float(M.translation[2])


def propose_tool_axis(robot: Robot, goal: str) -> tuple[tuple[float, float, float], str]:
    """(tool axis in the goal link's frame, why) of a robot reduced to the chain to ``goal``: the direction from
    the last actuated joint's origin to the goal frame's origin, ``a = R_g^T (p_g - p_j) / |p_g - p_j|`` at the
    neutral pose (constant along the chain's last link), when that offset is at least
    :data:`TOOL_AXIS_MIN_OFFSET` (the tool points away from the wrist: the Panda's TCP, the UR's tool0, the
    Kinova's end effector along x); else the last joint's axis ``R_g^T R_j s`` (a roll joint at the flange: the
    xArm7's link_eef). An axis within :data:`TOOL_AXIS_SNAP` of a coordinate axis is that axis exactly."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(robot.neutral()))
    G = data.oMf[robot.frame_id(goal)]
    last = robot.model.njoints - 1
    J = data.oMi[last]
    offset = G.rotation.T @ (G.translation - J.translation)
    joint = robot.joint_names[-1]
    if np.linalg.norm(offset) >= TOOL_AXIS_MIN_OFFSET:
        axis, why = offset / np.linalg.norm(offset), (f"from joint {joint} to the goal frame, "
                                                      f"{np.linalg.norm(offset):.3f} m")
    else:
        axis = G.rotation.T @ J.rotation @ robot._steps[-1].axis
        why = f"the axis of joint {joint} (the goal frame is {np.linalg.norm(offset) * 1e3:.0f} mm from it)"
    k = int(np.argmax(np.abs(axis)))
    if math.acos(min(1.0, abs(float(axis[k])))) <= TOOL_AXIS_SNAP:
        axis = np.where(np.arange(3) == k, np.sign(axis[k]), 0.0)
    return tuple(float(round(x, 4)) + 0.0 for x in axis), why


# --- the whole robot ----------------------------------------------------------------------------------------------
@dataclass
class SphereFit:
    """The result of :func:`fit_robot`: what :func:`spec_yaml` writes and ``fabgen spheres`` prints."""

    source: str
    robot: Robot
    goal: str
    goal_reason: str
    joints: list[str]
    locked: dict[str, float]
    fits: dict[str, LinkFit]
    world_fixed: list[str]
    pairs: list[PairProposal]
    rejected: dict[str, list[PairProposal]]
    tolerance: float | None
    per_link: int | None
    seconds: float
    tool_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    tool_axis_reason: str = ""
    warnings: list[str] = field(default_factory=list)

    def spheres(self, link: str) -> list[tuple[float, tuple[float, float, float]]]:
        """(radius, offset) of the link's spheres as the spec writes them: offsets rounded to 0.1 mm, radii
        rounded up to 0.1 mm plus the rounding of the offset (so the written spheres contain the fitted ones)."""
        fit = self.fits[link]
        out = []
        for c, r in zip(fit.centres, fit.radii):
            offset = tuple(float(round(x, 4)) + 0.0 for x in c)
            shift = float(np.linalg.norm(np.array(offset) - c))
            out.append((math.ceil((r + shift) * 1e4 - 1e-9) / 1e4, offset))
        return list(dict.fromkeys(out))

    @property
    def kept_links(self) -> list[str]:
        """Links whose spheres the spec carries: every moving link, and the world-fixed ones in a pair."""
        paired = {x for p in self.pairs for x in p.links}
        return [link for link in self.fits if link not in self.world_fixed or link in paired]

    @property
    def sphere_count(self) -> int:
        return sum(len(self.spheres(link)) for link in self.kept_links)


def check_options(tolerance: float | None, per_link: int | None) -> None:
    """Refuse a tolerance outside [:data:`TOLERANCE_MIN`, :data:`TOLERANCE_MAX`], a ``per_link`` outside
    [1, :data:`MAX_PER_LINK`], and both at once."""
    if tolerance is not None and per_link is not None:
        raise SpheresError("--tolerance and --per-link: give one of them (a tolerance, or a number of spheres per "
                           "link)")
    if tolerance is not None and (isinstance(tolerance, bool) or not isinstance(tolerance, (int, float))
                                  or not TOLERANCE_MIN <= tolerance <= TOLERANCE_MAX):
        raise SpheresError(f"--tolerance: must be a number of metres in [{TOLERANCE_MIN:g}, {TOLERANCE_MAX:g}], got "
                           f"{tolerance!r}")
    if per_link is not None and (isinstance(per_link, bool) or not isinstance(per_link, int)
                                 or not 1 <= per_link <= MAX_PER_LINK):
        raise SpheresError(f"--per-link: must be a whole number of spheres in [1, {MAX_PER_LINK}], got {per_link!r}")


def fit_robot(source: str, *, tolerance: float | None = None, per_link: int | None = None,
              links: Sequence[str] | None = None, goal: str | None = None, seed: int = DEFAULT_SEED,
              pair_samples: int = PAIR_SAMPLES) -> SphereFit:
    """Fit spheres to a robot's links and propose its goal, joints and self-collision pairs.

    Args:
        source: a robot name or URDF path (as a spec's ``robot``).
        tolerance: the bound M [m] (default :data:`DEFAULT_TOLERANCE` unless ``per_link`` is given).
        per_link: at most this many spheres per link, with the smallest tolerance found.
        links: the links to fit (default: every link with collision geometry); a named link without collision
            geometry is fitted to its visual geometry or inertia box, with a warning.
        goal: the goal link (default: :func:`propose_goal`).
        seed: the seed of the random draws (the result is the same for the same seed).

    Raises:
        SpheresError: bad options, unknown links (the message lists the valid ones), a tolerance that needs more
            than :data:`MAX_PER_LINK` spheres on a link, or a robot with nothing to fit.
        RobotError: the robot cannot be loaded.
    """
    start = time.perf_counter()
    check_options(tolerance, per_link)
    if tolerance is None and per_link is None:
        tolerance = DEFAULT_TOLERANCE
    full = load_robot(source)
    if goal is None:
        goal, why = propose_goal(full)
    else:
        if goal not in full.link_names:
            raise SpheresError(f"--goal: unknown link {goal!r}; valid links: {', '.join(full.link_names)}")
        why = "given"
    joints = chain_joints(full, goal)
    if not joints:
        raise SpheresError(f"--goal: link {goal!r} is fixed to the robot's root: no joint moves it; name a link "
                           "behind a movable joint")
    locked = {}
    for name in full.joint_names:
        if name not in joints:
            i = full.joint_names.index(name)
            lo, hi = full.q_min[i], full.q_max[i]
            locked[name] = float(np.clip(0.0, lo, hi)) if full.limited[i] else 0.0
    robot = load_robot(source, joints, locked)
    if links is not None:
        links = list(links)
        unknown = [x for x in links if x not in robot.link_names]
        if unknown:
            raise SpheresError(f"--links: unknown link(s) {', '.join(map(repr, unknown))}; valid links: "
                               f"{', '.join(robot.link_names)}")
        if len(set(links)) != len(links):
            raise SpheresError(f"--links: {', '.join(sorted({x for x in links if links.count(x) > 1}))} listed more "
                               "than once; list each link once")
    warnings: list[str] = []
    geometry = read_link_geometry(robot.urdf, links or robot.link_names, required=links or (), warn=warnings.append)
    if not geometry:
        raise SpheresError(f"robot {robot.name}: none of the links {', '.join(links or robot.link_names)} has geometry "
                           "to fit; give --links with links that have <collision>, <visual> or <inertial> elements")
    fits = {}
    for i, (link, g) in enumerate(geometry.items()):
        fits[link] = fit_link(g, tolerance=tolerance, per_link=per_link, rng=np.random.default_rng([seed, i]),
                              mounting=mounting_plane(robot, link))
    world_fixed = [link for link in fits if _carrier(robot, link) == 0]
    if len(world_fixed) == len(fits):
        raise SpheresError(f"robot {robot.name}: every fitted link ({', '.join(fits)}) is fixed to the world, so no "
                           "sphere can avoid obstacles; fit links behind the joints (--links)")
    pairs, rejected = propose_pairs(robot, fits, np.random.default_rng([seed, len(geometry)]), pair_samples)
    axis, axis_why = propose_tool_axis(robot, goal)
    return SphereFit(source=str(source), robot=robot, goal=goal, goal_reason=why, joints=joints, locked=locked,
                     fits=fits, world_fixed=world_fixed, pairs=pairs, rejected=rejected, tolerance=tolerance,
                     per_link=per_link, seconds=time.perf_counter() - start, tool_axis=axis,
                     tool_axis_reason=axis_why, warnings=warnings)


# --- output --------------------------------------------------------------------------------------------------------
def _number(x: float) -> str:
    return f"{x:.4f}".rstrip("0").rstrip(".") if x != 0 else "0"


def pair_reason(p: PairProposal, samples: int) -> str:
    return (f"spheres overlap in {100 * p.overlap_fraction:.1f} % of {samples} sampled configurations (closest "
            f"{p.closest:+.3f} m), {p.neutral:.3f} m apart at the neutral pose")


def spec_yaml(result: SphereFit, out: Path, pair_samples: int = PAIR_SAMPLES) -> str:
    """The spec text of a fit (comments say what was fitted and what to review); ``out`` is where it will be
    written (a URDF path in ``robot`` is made relative to its folder)."""
    robot = result.source
    if robot.endswith(".urdf") or os.sep in robot or "/" in robot:
        robot = os.path.relpath(resolve_urdf(robot), out.resolve().parent)
    name = re.sub(r"\W", "_", Path(result.robot.name).stem)
    name = name if re.match(r"[A-Za-z_]", name) else f"robot_{name}"
    how = (f"--tolerance {result.tolerance:g}" if result.per_link is None else f"--per-link {result.per_link}")
    lines = [
        f"# Planner spec of {result.robot.name}, made by `fabgen spheres {result.source} {how}`.",
        "# Collision spheres: every sampled surface point of a link's collision geometry lies inside one of the",
        "# link's spheres, and no sphere reaches farther beyond the geometry than the tolerance stated per link",
        "# (docs/spheres.md). Review before use: the goal link and its tool axis, the self-collision pairs, and",
        "# the start pose and goal regions of the scenarios you run.",
        f"name: {name}",
        f"robot: {robot}",
        f"joints: [{', '.join(result.joints)}]",
    ]
    if result.locked:
        lines.append("# movable joints off the chain to the goal link, held still")
        lines.append("locked: {" + ", ".join(f"{k}: {_number(v)}" for k, v in result.locked.items()) + "}")
    lines.append("collision_spheres:")
    for link in result.kept_links:
        fit = result.fits[link]
        spheres = result.spheres(link)
        radii = [r for r, _ in spheres]
        fixed = link in result.world_fixed
        lines.append(f"  # {link}: {len(spheres)} sphere{'s' if len(spheres) != 1 else ''}, radius {min(radii):.3f}-"
                     f"{max(radii):.3f} m, at most {fit.excess:.3f} m beyond its {fit.source} geometry"
                     + ("; fixed to the world: self-collision only" if fixed else "")
                     + ("; above the base's mounting plane z = 0" if fit.mounted else ""))
        for r, offset in spheres:
            lines.append(f"  - {{link: {link}, radius: {_number(r)}, offset: [{', '.join(_number(x) for x in offset)}]"
                         + (", obstacles: false}" if fixed else "}"))
    if result.pairs:
        lines.append("self_collision_pairs:")
        for p in result.pairs:
            lines.append(f"  # {pair_reason(p, pair_samples)}")
            lines.append(f"  - [{p.links[0]}, {p.links[1]}]")
    else:
        lines.append("self_collision_pairs: []   # no two non-adjacent links approach each other in the samples")
    lines += [
        "max_obstacles: 10",
        "# the table top (a plane) and a shelf (four boxes) of the table and shelf scenarios",
        "max_planes: 1",
        "max_boxes: 4",
        "goal:",
        f"  link: {result.goal}   # {result.goal_reason}",
        f"  orientation: {{axis: [{', '.join(_number(x) for x in result.tool_axis)}], length: 0.1}}   # the tool axis "
        f"in the goal link's frame, {result.tool_axis_reason}: review it",
        "leaves: {joint_limits: true, obstacles: true, self_collision: true}",
    ]
    return "\n".join(lines) + "\n"


def table(result: SphereFit) -> list[str]:
    """The per-link table and the pair reasons that ``fabgen spheres`` prints."""
    rows = [f"{'link':28s} {'spheres':>7s} {'radius [m]':>13s} {'tolerance':>9s} {'excess':>7s} {'uncovered':>9s} "
            f"{'samples':>7s} {'time [s]':>8s}  geometry"]
    for link, fit in result.fits.items():
        kept = link in result.kept_links
        rows.append(f"{link:28s} {len(fit.radii) if kept else 0:7d} {fit.radii.min():6.3f}-{fit.radii.max():6.3f} "
                    f"{fit.tolerance:9.3f} {fit.excess:7.3f} {fit.uncovered:9.3f} {fit.samples:7d} {fit.seconds:8.2f}  "
                    f"{fit.source}" + ("" if kept else " (fixed to the world, in no pair: not written)"))
    rows.append(f"{result.sphere_count} spheres on {len(result.kept_links)} links in {result.seconds:.1f} s "
                "(excess: farthest point of a sphere beyond the geometry; uncovered: farthest fresh surface point "
                "outside every sphere)")
    n = sum(len(v) for v in result.rejected.values()) + len(result.pairs)
    rows.append(f"self-collision pairs: {len(result.pairs)} of {n} link pairs")
    for p in result.pairs:
        rows.append(f"  {p.links[0]} - {p.links[1]}: {pair_reason(p, PAIR_SAMPLES)}")
    neutral = ", ".join(f"{a}-{b}" for a, b in (p.links for p in result.rejected["neutral"]))
    rows.append(f"  not proposed: {len(result.rejected['adjacent'])} adjacent (move together or one joint apart), "
                f"{len(result.rejected['apart'])} never overlap in the samples, {len(result.rejected['rare'])} in "
                f"fewer than {100 * PAIR_MIN_FRACTION:g} % of them, {len(result.rejected['neutral'])} "
                "within their tolerances at the neutral pose" + (f" ({neutral})" if neutral else ""))
    rows.append(f"goal link: {result.goal} ({result.goal_reason}); actuated: {', '.join(result.joints)}"
                + (f"; locked: {', '.join(result.locked)}" if result.locked else ""))
    rows.append(f"tool axis: [{', '.join(_number(x) for x in result.tool_axis)}] in the goal link's frame "
                f"({result.tool_axis_reason})")
    return rows

