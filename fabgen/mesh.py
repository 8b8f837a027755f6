"""Convex triangle meshes of objects a planner is never given as primitives (a scenario's props: a cone, a
prism, a rock), their exact signed distance, and the box that covers them.

A :class:`Prop` is a shape by name with its size, placed at a position with a yaw about z; its mesh
(:meth:`Prop.mesh`) is generated from those numbers, so a scenario stores the numbers, not the triangles:

* ``cone``: ``(radius, height, sides)``, a pyramid of ``sides`` sides on a regular polygon of circumradius
  ``radius``, its base at the position, its apex ``height`` above;
* ``prism``: ``(radius, height, sides)``, a regular ``sides``-gon of circumradius ``radius`` extruded ``height``
  upward from the position;
* ``rock``: ``(radius, seed)``, the convex hull of 24 points drawn (seeded) on a sphere of ``radius`` about the
  position, squashed to 60 % of its height (SciPy's ``ConvexHull``).

**Distance** (:func:`convex_distance`): outside a closed convex mesh the exact distance of a point is its distance
to the nearest triangle (the classic point-triangle distance, by the region of the triangle's plane the point's
projection falls in); inside, minus the distance to the nearest face plane. MuJoCo collides a mesh as its
convex hull, so for these convex meshes the simulator's contacts and this distance describe the same solid
(tests/test_mesh.py compares it with MuJoCo's ``mj_geomDistance``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: the shapes of a prop and the numbers of its size (module docstring)
SHAPES = {"cone": ("radius", "height", "sides"), "prism": ("radius", "height", "sides"), "rock": ("radius", "seed")}
#: the most sides of a cone's or a prism's polygon
MAX_SIDES = 64


class MeshError(ValueError):
    """A prop that cannot be made; the message names the field."""


@dataclass(frozen=True)
class Prop:
    """A convex object of the simulation (module docstring): ``shape``, ``size`` (the shape's numbers),
    ``position`` [m] and ``yaw`` [rad] about z."""

    shape: str
    size: tuple[float, ...]
    position: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise MeshError(f"shape: expected one of {', '.join(SHAPES)}, got {self.shape!r}")
        names = SHAPES[self.shape]
        if len(self.size) != len(names):
            raise MeshError(f"size of a {self.shape}: expected {len(names)} numbers ({', '.join(names)}), got "
                            f"{list(self.size)}")
        values = dict(zip(names, self.size))
        for name in ("radius", "height"):
            if name in values and not (np.isfinite(values[name]) and values[name] > 0):
                raise MeshError(f"{self.shape} {name}: must be a finite number > 0 [m], got {values[name]}")
        if "sides" in values and (values["sides"] != int(values["sides"]) or not 3 <= values["sides"] <= MAX_SIDES):
            raise MeshError(f"{self.shape} sides: an integer in 3 .. {MAX_SIDES}, got {values['sides']}")
        if len(self.position) != 3 or not np.all(np.isfinite(self.position)) or not np.isfinite(self.yaw):
            raise MeshError(f"a prop's position (3 numbers) and yaw must be finite, got {self.position}, {self.yaw}")

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """``(vertices (n, 3) [m] in the world frame, faces (m, 3) vertex indices, outward by the right-hand
        rule)``."""
        v, f = _local_mesh(self.shape, tuple(float(x) for x in self.size))
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return v @ R.T + np.asarray(self.position, dtype=float), f

    def cover(self) -> tuple[float, ...]:
        """The box row ``(x, y, z, hx, hy, hz, yaw)`` (the box kind's, :mod:`fabgen.world.box`) that holds the
        prop: its vertices' extent in its own yawed frame."""
        v, _ = _local_mesh(self.shape, tuple(float(x) for x in self.size))
        lo, hi = v.min(axis=0), v.max(axis=0)
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        centre = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ (0.5 * (lo + hi)) + self.position
        return tuple(float(x) for x in centre) + tuple(float(x) for x in 0.5 * (hi - lo)) + (float(self.yaw),)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """The exact signed distance of ``points`` (..., 3) from the prop's surface (:func:`convex_distance`)."""
        return convex_distance(points, *self.mesh())

    def to_dict(self) -> dict:
        return {"shape": self.shape, "size": list(self.size), "position": list(self.position), "yaw": self.yaw}


@lru_cache(maxsize=256)
def _local_mesh(shape: str, size: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    if shape in ("cone", "prism"):
        radius, height, sides = size[0], size[1], int(size[2])
        a = 2 * np.pi * np.arange(sides) / sides
        ring = np.c_[radius * np.cos(a), radius * np.sin(a), np.zeros(sides)]
        top = ring + [0.0, 0.0, height] if shape == "prism" else np.array([[0.0, 0.0, height]])
        vertices = np.vstack([ring, top])
    else:
        rng = np.random.default_rng(int(size[1]))
        u = rng.normal(size=(24, 3))
        vertices = size[0] * u / np.linalg.norm(u, axis=1, keepdims=True) * [1.0, 1.0, 0.6]
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices)
    faces = hull.simplices.copy()
    # outward by the right-hand rule: flip the faces whose normal points to the centroid
    centroid = vertices[hull.vertices].mean(axis=0)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), centroid - a) > 0
    faces[inward] = faces[inward][:, ::-1]
    vertices.flags.writeable = False
    faces.flags.writeable = False
    return vertices, faces


def convex_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The exact signed distance of ``points`` (..., 3) from the surface of the closed convex mesh
    (``vertices``, ``faces`` outward): the distance to the nearest triangle outside, minus the distance to the
    nearest face plane inside (module docstring)."""
    p = np.asarray(points, dtype=float)
    shape = p.shape[:-1]
    p = p.reshape(-1, 3)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    normal = np.cross(b - a, c - a)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    plane = np.einsum("pfk,fk->pf", p[:, None, :] - a[None], normal)   # signed distance to each face's plane
    inside = np.all(plane <= 0, axis=1)
    out = np.empty(len(p))
    out[inside] = plane[inside].max(axis=1)
    if (~inside).any():
        out[~inside] = np.sqrt(_point_triangle_sq(p[~inside], a, b, c).min(axis=1))
    return out.reshape(shape)


def _point_triangle_sq(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(P, F): the squared distance of each point to each triangle (Ericson, Real-Time Collision Detection,
    5.1.5: the Voronoi region of the nearest feature; the regions are set from the last of Ericson's tests to the
    first, so that the first that holds wins)."""
    p = p[:, None, :]
    ab, ac = (b - a)[None], (c - a)[None]
    ap = p - a[None]
    d1, d2 = np.einsum("pfk,pfk->pf", ab, ap), np.einsum("pfk,pfk->pf", ac, ap)
    bp = p - b[None]
    d3, d4 = np.einsum("pfk,pfk->pf", ab, bp), np.einsum("pfk,pfk->pf", ac, bp)
    cp = p - c[None]
    d5, d6 = np.einsum("pfk,pfk->pf", ab, cp), np.einsum("pfk,pfk->pf", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v, w = vb / denom, vc / denom                                    # inside the face
        t_ab, t_ac = d1 / (d1 - d3), d2 / (d2 - d6)                      # on the edges ab, ac
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))                       # on the edge bc
    nearest = a[None] + v[..., None] * ab + w[..., None] * ac
    on = lambda mask, q: np.where(mask[..., None], q, nearest)          # noqa: E731
    nearest = on((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b[None] + t_bc[..., None] * (c - b)[None])
    nearest = on((vb <= 0) & (d2 >= 0) & (d6 <= 0), a[None] + t_ac[..., None] * ac)
    nearest = on((d6 >= 0) & (d5 <= d6), np.broadcast_to(c[None], nearest.shape))
    nearest = on((vc <= 0) & (d1 >= 0) & (d3 <= 0), a[None] + t_ab[..., None] * ab)
    nearest = on((d3 >= 0) & (d4 <= d3), np.broadcast_to(b[None], nearest.shape))
    nearest = on((d1 <= 0) & (d2 <= 0), np.broadcast_to(a[None], nearest.shape))
    diff = p - nearest
    return np.einsum("pfk,pfk->pf", diff, diff)
