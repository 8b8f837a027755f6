"""Spheres fitted to one link's collision geometry, within a tolerance or with at most a number of spheres.

G is the link's collision geometry: the union of its shapes (:class:`~fabgen.spheres.link_geometry.LinkGeometry`:
boxes, cylinders, spheres, capsules, meshes in any format coal reads), in the link frame. For a tolerance M the
spheres ``B(c_k, r_k)`` are made to satisfy::

    every sample p of G's surface:   min_k (|p - c_k| - r_k) <= 0            (covered)
    every sphere:                    B(c_k, r_k) lies within M of G          (at most M too large)

so the spheres' union lies between G's surface and G grown by M. It is made in four steps:

1. **Surface samples** ``S``: area-weighted random points on every shape, without the points inside another shape
   of the link (not on the union's surface) and without a mesh's faces inside its own overlapping shells
   (:func:`~fabgen.spheres.meshes.boundary_triangles`), thinned to one point per cube of side ``s``
   (``s = M / 2``, coarser when the link's area would need more than :data:`MAX_SAMPLES` points). Every surface
   point lies within about ``sqrt(3) s`` of a sample.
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

A link that only turns about vertical axes (every joint from the root to it revolute about the world's z:
:func:`fabgen.spheres.proposals.mounting_plane`) keeps its points' heights at every pose. Its spheres stay
:data:`MOUNTING_CLEARANCE` above the base's mounting plane z = 0 (where a fixed base stands, and the table
scenario's top lies) when its geometry does: a candidate's radius is also at most its centre's height above the
plane less the clearance. A sphere reaching below the plane would lie inside every table at the base's height, at
every pose.

``per_link = N`` asks instead for the smallest M (bisection, :data:`BISECTION_STEPS` halvings) at which the cover
needs at most N spheres; for N = 1 it is the best single candidate, exactly. The result states what it achieved
on points the fit never saw (:func:`measure`): the farthest point of the spheres from G (``excess``, at most M by
step 2) and the farthest fresh surface point outside every sphere (``uncovered``, 0 for the samples, up to about
``sqrt(3) s`` between them).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .link_geometry import LinkGeometry
from .options import DEFAULT_SEED, MAX_PER_LINK, TOLERANCE_MAX, SpheresError
from .shapes import Shape, fibonacci_sphere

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
#: how far above the base's mounting plane the spheres of a link that only turns about vertical axes stay [m]
#: (more than the spec's rounding of radii and offsets, 0.1 mm each)
MOUNTING_CLEARANCE = 0.001


@dataclass(frozen=True)
class LinkFit:
    """The spheres of one link (link frame) and what the fit achieved.

    Attributes:
        tolerance: the bound M the cover was made for [m] (with ``per_link``, the smallest found).
        excess: how far the spheres reach beyond the geometry at most, on points the fit did not use
            (:func:`measure`) [m] (<= tolerance).
        uncovered: how far a fresh surface point lies outside every sphere at most (:func:`measure`) [m].
        spacing: the surface samples' spacing s [m].
        samples: the number of surface samples covered.
        source: where the geometry came from (see :class:`LinkGeometry`).
        seconds: the fit's time.
        mounted: the spheres were kept above the base's mounting plane
            (:func:`~fabgen.spheres.proposals.mounting_plane`).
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
