"""Triangle meshes as solids: the generalized winding number (inside or outside), the faces on the solid's
boundary (not inside its own overlapping shells), and a coarser copy of a large mesh for inside tests."""

from __future__ import annotations

import math

import numpy as np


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

