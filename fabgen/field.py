"""Signed distance fields on a voxel grid: what a planner with ``distance_field: true`` plans against
(:mod:`fabgen.world.field`), built from a point cloud, from meshes or from the world kinds' primitives.

A :class:`DistanceField` holds distances [m] at the points ``origin + resolution * (i, j, k)`` of a
``(nx, ny, nz)`` grid (C order, ``k`` fastest: the layout ``<name>_field_grid`` of the generated C reads), float32
or float64. Between the samples the field is trilinear (:meth:`DistanceField.interpolate`, the generated C's
``<name>_field_samples`` evaluates the same interpolation at each collision sphere's centre).

**Building** (:meth:`DistanceField.from_points`, :meth:`~DistanceField.from_mesh`, :meth:`~DistanceField.from_world`):

* *points* (a depth camera's cloud): each point marks its nearest sample; the field is every sample's distance to
  the nearest marked sample, by the ``edt`` package's exact Euclidean distance transform (multi-threaded; SciPy's
  ``distance_transform_edt`` gives the same values, slower: ``benchmarks/bench_field.py`` times both). A cloud is a surface
  seen from outside: the field is >= 0 (unsigned), and within ``resolution * sqrt(3) / 2`` of the distance to
  the nearest point of the cloud (a point is at most that far from its sample);
* *meshes*: their surface sampled as points no farther apart than half a voxel, as above, then the samples
  enclosed by the surface (SciPy's ``binary_fill_holes``; a closed mesh) negated: inside a closed mesh the field
  is minus the distance to the nearest sample outside it;
* *primitives*: the exact signed distance of each world kind (:meth:`fabgen.world.WorldKind.distance`), the
  smallest over the slots, at every sample.

Between the samples the trilinear field of an exact distance is a weighted mean of its values at the cell's corners,
each at most a cell's diagonal away: it is within ``resolution * sqrt(3)`` of the distance anywhere (a distance is
1-Lipschitz), and far closer where the distance is smooth (tests/test_field_grid.py measures it for spheres).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .world import SCENE_KINDS, by_port, smallest_distance
from .world.field import MAX_GRID_DIM

#: the most samples a grid may hold (512^3: 1 GiB of float64)
MAX_VOXELS = 512 ** 3
#: the most points :meth:`DistanceField.from_points` takes in one call
MAX_POINTS = 10_000_000


class FieldError(ValueError):
    """A distance field (or what it is built from) that cannot be used; the message names the problem and the
    fix."""


def _grid_shape(dims: Any) -> tuple[int, int, int]:
    try:
        shape = tuple(int(d) for d in dims)
    except (TypeError, ValueError):
        raise FieldError(f"dims {dims!r}: expected three integers") from None
    if len(shape) != 3 or any(d != v for d, v in zip(shape, dims)):
        raise FieldError(f"dims {dims!r}: expected three integers")
    if any(d < 2 or d > MAX_GRID_DIM for d in shape):
        raise FieldError(f"dims {shape}: every axis needs 2 .. {MAX_GRID_DIM} samples")
    if int(np.prod(shape)) > MAX_VOXELS:
        raise FieldError(f"dims {shape}: {int(np.prod(shape))} samples, more than {MAX_VOXELS}; take a coarser "
                         "resolution or a smaller box")
    return shape  # type: ignore[return-value]


def _origin(origin: Any) -> np.ndarray:
    o = np.asarray(origin, dtype=float)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise FieldError(f"origin {origin!r}: expected three finite numbers [m]")
    return o


def _resolution(resolution: Any) -> float:
    try:
        h = float(resolution)
    except (TypeError, ValueError):
        raise FieldError(f"resolution {resolution!r}: expected a number [m]") from None
    if not np.isfinite(h) or h <= 0:
        raise FieldError(f"resolution {resolution!r}: must be a finite number > 0 [m]")
    return h


@dataclass(frozen=True, eq=False)
class DistanceField:
    """Distances [m] on a grid (module docstring): ``values[i, j, k]`` at ``origin + resolution * (i, j, k)``.

    ``values`` is kept as given when it is a C-contiguous float32 or float64 array (no copy), else converted to
    float64. FieldError names what is wrong: a resolution that is not a finite number > 0, a non-finite origin,
    dims outside 2 .. :data:`~fabgen.world.field.MAX_GRID_DIM` per axis or above :data:`MAX_VOXELS` in all, a
    value that is not finite (its index).
    """

    origin: np.ndarray
    resolution: float
    values: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _origin(self.origin))
        object.__setattr__(self, "resolution", _resolution(self.resolution))
        v = self.values
        if not isinstance(v, np.ndarray) or v.dtype not in (np.float32, np.float64) or not v.flags.c_contiguous:
            try:
                v = np.ascontiguousarray(v, dtype=float)
            except (TypeError, ValueError):
                raise FieldError("values: expected an (nx, ny, nz) array of numbers [m]") from None
        if v.ndim != 3:
            raise FieldError(f"values has shape {v.shape}: expected (nx, ny, nz)")
        _grid_shape(v.shape)
        bad = ~np.isfinite(v)
        if bad.any():
            raise FieldError(f"values{tuple(int(i) for i in np.argwhere(bad)[0])} is {v[bad][0]}: every distance "
                             "must be finite (mark unknown space far, e.g. with the grid's largest distance)")
        object.__setattr__(self, "values", v)

    @property
    def dims(self) -> tuple[int, int, int]:
        return self.values.shape  # type: ignore[return-value]

    @property
    def upper(self) -> np.ndarray:
        """The position [m] of the last sample, ``origin + resolution * (dims - 1)``: the grid's box is
        ``[origin, upper]``."""
        return self.origin + self.resolution * (np.array(self.dims) - 1)

    @staticmethod
    def box(lower: Any, upper: Any, resolution: float) -> tuple[np.ndarray, tuple[int, int, int]]:
        """``(origin, dims)`` of the grid of spacing ``resolution`` that covers the box ``[lower, upper]``."""
        lo, hi, h = _origin(lower), _origin(upper), _resolution(resolution)
        if np.any(hi <= lo):
            raise FieldError(f"the box [{lo.tolist()}, {hi.tolist()}] is empty: every upper must exceed its lower")
        dims = tuple(int(n) for n in np.ceil((hi - lo) / h - 1e-9).astype(int) + 1)
        return lo, _grid_shape(dims)

    def sample_points(self) -> np.ndarray:
        """``(nx, ny, nz, 3)``: the position of every sample."""
        return _sample_points(self.origin, self.dims, self.resolution)

    # ---- evaluation ----------------------------------------------------------------------------------------
    def interpolate(self, points: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The trilinear field at ``points`` (..., 3): ``(distance (...), gradient (..., 3), inside (...))``,
        ``inside`` False (distance and gradient 0) for a point outside the grid's box, where the field is
        unknown; the gradient is the derivative of the interpolation (what ``<name>_field_samples`` writes)."""
        p = np.asarray(points, dtype=float)
        shape = p.shape[:-1]
        p = p.reshape(-1, 3)
        dims = np.array(self.dims)
        u = (p - self.origin) / self.resolution
        inside = np.all((u >= 0) & (u <= dims - 1), axis=1)
        i0 = np.clip(np.floor(np.nan_to_num(u)).astype(np.int64), 0, dims - 2)
        t = np.where(inside[:, None], u - i0, 0.0)
        value, grad = np.zeros(len(p)), np.zeros((len(p), 3))
        v = self.values
        for a in (0, 1):
            for b in (0, 1):
                for c in (0, 1):
                    s = v[i0[:, 0] + a, i0[:, 1] + b, i0[:, 2] + c].astype(float)
                    w = [t[:, 0] if a else 1 - t[:, 0], t[:, 1] if b else 1 - t[:, 1], t[:, 2] if c else 1 - t[:, 2]]
                    value += s * w[0] * w[1] * w[2]
                    grad[:, 0] += s * (1.0 if a else -1.0) * w[1] * w[2]
                    grad[:, 1] += s * w[0] * (1.0 if b else -1.0) * w[2]
                    grad[:, 2] += s * w[0] * w[1] * (1.0 if c else -1.0)
        value[~inside], grad[~inside] = 0.0, 0.0
        return value.reshape(shape), (grad / self.resolution).reshape(*shape, 3), inside.reshape(shape)

    # ---- building ------------------------------------------------------------------------------------------
    @classmethod
    def from_points(cls, points: Any, origin: Any, dims: Any, resolution: float,
                    dtype: type = np.float32) -> "DistanceField":
        """The unsigned distance to a point cloud (module docstring): ``points`` (n, 3) [m] in the grid's frame
        (points farther than half a voxel outside the grid's box are dropped; none left is a FieldError, as is
        a non-finite point), on the grid ``origin``, ``dims``, ``resolution``."""
        origin, shape, h = _origin(origin), _grid_shape(dims), _resolution(resolution)
        marked = _marked(_points(points), origin, shape, h, "points")
        return cls(origin, h, distance_transform(~marked, h).astype(dtype, copy=False))

    @classmethod
    def from_mesh(cls, vertices: Any, faces: Any, origin: Any, dims: Any, resolution: float,
                  dtype: type = np.float32) -> "DistanceField":
        """The signed distance of a closed triangle mesh (module docstring): ``vertices`` (n, 3) [m], ``faces``
        (m, 3) vertex indices, on the grid ``origin``, ``dims``, ``resolution``; negative inside. Several meshes:
        concatenate them (offsetting the faces' indices)."""
        from scipy import ndimage

        origin, shape, h = _origin(origin), _grid_shape(dims), _resolution(resolution)
        marked = _marked(surface_points(vertices, faces, 0.5 * h), origin, shape, h, "the mesh's surface")
        d = distance_transform(~marked, h).astype(float)
        solid = ndimage.binary_fill_holes(marked)
        enclosed = solid & ~marked
        if enclosed.any():   # inside: minus the distance to the nearest sample outside the solid
            d[enclosed] = -distance_transform(solid, h)[enclosed]
        return cls(origin, h, d.astype(dtype))

    @classmethod
    def from_world(cls, world: Mapping[str, Any], origin: Any, dims: Any, resolution: float,
                   dtype: type = np.float64) -> "DistanceField":
        """The exact signed distance of primitives: ``world`` maps a world kind's port (``obstacles``,
        ``planes``, ``boxes``, ``capsules``) to its rows (the slots in use; rows at rest), on the grid; the
        smallest distance over every slot (a sphere's moving rows are taken where they are). A point far from
        every slot (or an empty world) is a FieldError: the field would be empty."""
        origin, shape, h = _origin(origin), _grid_shape(dims), _resolution(resolution)
        p = _sample_points(origin, shape, h)
        for port in world:
            if by_port(port) not in SCENE_KINDS:
                raise FieldError(f"world: {port} has no geometry to build a field from")
        d = smallest_distance(p, world)
        if not np.all(np.isfinite(d)):
            raise FieldError("world: no slot in use; a field needs at least one obstacle")
        return cls(origin, h, d.astype(dtype))


def _sample_points(origin: np.ndarray, shape: tuple[int, int, int], h: float) -> np.ndarray:
    axes = [origin[a] + h * np.arange(n) for a, n in enumerate(shape)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def _points(points: Any) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise FieldError(f"points has shape {p.shape}: expected (n, 3) positions [m]")
    if len(p) > MAX_POINTS:
        raise FieldError(f"{len(p)} points, more than {MAX_POINTS}; downsample the cloud")
    if not np.all(np.isfinite(p)):
        raise FieldError(f"points[{int(np.argwhere(~np.isfinite(p))[0, 0])}] is not finite; drop the invalid "
                         "returns of the sensor first")
    return p


def _marked(points: np.ndarray, origin: np.ndarray, shape: tuple[int, int, int], h: float,
            what: str) -> np.ndarray:
    """The voxels (nearest samples) holding at least one of ``points``; FieldError where none does."""
    i, j, k = (np.floor(c).astype(np.intp) for c in ((points - origin) * (1.0 / h) + 0.5).T)
    keep = (i >= 0) & (i < shape[0]) & (j >= 0) & (j < shape[1]) & (k >= 0) & (k < shape[2])
    if not keep.any():
        raise FieldError(f"none of the {len(points)} points of {what} lies in the grid's box [{origin.tolist()}, "
                         f"{(origin + h * (np.array(shape) - 1)).tolist()}]")
    marked = np.zeros(shape[0] * shape[1] * shape[2], dtype=bool)
    marked[(i[keep] * shape[1] + j[keep]) * shape[2] + k[keep]] = True   # C order: k fastest
    return marked.reshape(shape)


def distance_transform(free: np.ndarray, h: float) -> np.ndarray:
    """float32: every sample's Euclidean distance [m] to the nearest sample where ``free`` is False (0 there), on
    the grid of spacing ``h``: the ``edt`` package's exact transform, on every core."""
    import edt

    # as uint8 labels: the package's bool path is about twice as slow
    return edt.edt(np.ascontiguousarray(free).view(np.uint8), anisotropy=(h, h, h), black_border=False,
                   parallel=os.cpu_count() or 1)


def surface_points(vertices: Any, faces: Any, spacing: float) -> np.ndarray:
    """Points on a triangle mesh's surface no farther than ``spacing`` from each other along each triangle's
    edges (a barycentric grid per triangle), the vertices among them."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)):
        raise FieldError(f"vertices has shape {v.shape}: expected (n, 3) finite positions [m]")
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer) or f.size == 0 or \
            f.min() < 0 or f.max() >= len(v):
        raise FieldError(f"faces has shape {f.shape}: expected (m, 3) indices into the {len(v)} vertices")
    out = [v]
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    longest = np.max(np.stack([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                               np.linalg.norm(a - c, axis=1)]), axis=0)
    steps = np.maximum(1, np.ceil(longest / spacing)).astype(int)
    for n in np.unique(steps):
        sel = steps == n
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        wa, wb = (i[keep] / n)[None, :, None], (j[keep] / n)[None, :, None]
        pts = a[sel][:, None] * (1 - wa - wb) + b[sel][:, None] * wa + c[sel][:, None] * wb
        out.append(pts.reshape(-1, 3))
    pts = np.concatenate(out)
    if len(pts) > MAX_POINTS:
        raise FieldError(f"the mesh's surface at this resolution is {len(pts)} points, more than {MAX_POINTS}; "
                         "take a coarser resolution")
    return pts
