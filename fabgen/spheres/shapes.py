"""The collision shapes of a link (boxes, cylinders, capsules, spheres, meshes) in the link frame: their area,
bounding corners, principal axis, surface samples, signed distance, inside test and depth."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import coal
import numpy as np

from .meshes import boundary_triangles, coarse_mesh, winding_number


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
