"""Distance fields on a grid (fabgen/field.py) and the generated C's sampler of them: the trilinear field against
SciPy's interpolator and finite differences, fields built from spheres, clouds and a box mesh against the
analytic distance, the C library's samples against the numpy field, and clear errors for bad fields."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

import _build
from fabgen.field import DistanceField, FieldError
from fabgen.runtime import Planner, PlannerError, Status
from fabgen.runtime.planner import _FieldGrid

H = 0.02
LOWER, UPPER = [-0.6, -0.6, -0.1], [0.9, 0.6, 1.2]
SPHERES = np.array([[0.5, 0.0, 0.4, 0.1], [0.3, -0.3, 0.8, 0.15], [0.6, 0.35, 0.2, 0.12]])


def _sphere_distance(p: np.ndarray) -> np.ndarray:
    return np.min(np.linalg.norm(p[..., None, :] - SPHERES[:, :3], axis=-1) - SPHERES[:, 3], axis=-1)


def _world_field(dtype=np.float64) -> DistanceField:
    origin, dims = DistanceField.box(LOWER, UPPER, H)
    return DistanceField.from_world({"obstacles": SPHERES}, origin, dims, H, dtype=dtype)


def _planner():
    path = _build.spec_file("panda", "panda_field", distance_field=True)
    return Planner(_build.build(path).dir), _build.tree(path)


def test_the_grid_covers_its_box_and_holds_the_exact_distance_at_its_samples():
    f = _world_field()
    assert np.all(f.origin == LOWER) and np.all(f.upper >= np.array(UPPER) - 1e-12)
    assert np.all(f.upper - np.array(UPPER) < H)
    np.testing.assert_allclose(f.values, _sphere_distance(f.sample_points()), atol=1e-15)


def test_interpolation_is_scipys_and_its_gradient_the_finite_differences():
    f = _world_field()
    axes = [f.origin[a] + H * np.arange(n) for a, n in enumerate(f.dims)]
    scipy_field = RegularGridInterpolator(axes, f.values, method="linear")
    rng = np.random.default_rng(3)
    p = rng.uniform(np.array(LOWER) + 0.05, np.array(UPPER) - 0.05, (500, 3))
    d, g, inside = f.interpolate(p)
    assert inside.all()
    np.testing.assert_allclose(d, scipy_field(p), atol=1e-13)
    e = 1e-7   # inside a cell the interpolation is smooth: central differences there
    for a in range(3):
        step = np.zeros(3)
        step[a] = e
        fd = (f.interpolate(p + step)[0] - f.interpolate(p - step)[0]) / (2 * e)
        cell = np.abs(((p[:, a] - f.origin[a]) / H) % 1 - 0.5) < 0.5 - 1e-4
        np.testing.assert_allclose(g[cell, a], fd[cell], atol=1e-6)
    d, g, inside = f.interpolate(np.array([[0.0, 0.0, 1.5], [-0.7, 0.0, 0.5]]))
    assert not inside.any() and np.all(d == 0) and np.all(g == 0)


def test_the_trilinear_field_of_spheres_is_within_its_bound_of_the_distance():
    """Within resolution * sqrt(3) anywhere (the bound of fabgen/field.py); near the spheres' surfaces, where the
    planner acts, within a small fraction of a voxel (measured here: the stated figure)."""
    f = _world_field()
    rng = np.random.default_rng(4)
    p = rng.uniform(np.array(LOWER) + 0.05, np.array(UPPER) - 0.05, (20000, 3))
    exact = _sphere_distance(p)
    err = np.abs(f.interpolate(p)[0] - exact)
    assert err.max() <= H * np.sqrt(3)
    near = np.abs(exact) < 0.1
    assert near.sum() > 1000 and err[near].max() <= 0.25 * H


def test_a_cloud_field_is_within_half_a_voxel_diagonal_of_the_distance_to_the_cloud():
    rng = np.random.default_rng(5)
    u = rng.normal(size=(60000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    cloud = np.concatenate([s[:3] + s[3] * u[i::3] for i, s in enumerate(SPHERES)])
    origin, dims = DistanceField.box(LOWER, UPPER, H)
    f = DistanceField.from_points(np.r_[cloud, [[5.0, 5.0, 5.0]]], origin, dims, H)   # a point outside: dropped
    assert f.values.dtype == np.float32 and f.values.min() == 0
    exact = np.abs(_sphere_distance(f.sample_points()))   # the surface seen from outside: unsigned
    assert np.abs(f.values - exact).max() <= H * np.sqrt(3) / 2 + 1e-6
    with pytest.raises(FieldError, match="none of the 1 points of points lies in the grid's box"):
        DistanceField.from_points([[5.0, 5.0, 5.0]], origin, dims, H)
    with pytest.raises(FieldError, match=r"points\[1\] is not finite; drop the invalid returns"):
        DistanceField.from_points([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]], origin, dims, H)


def _box_mesh(centre, half) -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    faces = []
    for axis in range(3):
        for side in (-1, 1):
            quad = [i for i, c in enumerate(corners) if c[axis] == side]
            a, b, c, d = quad
            faces += [[a, b, d], [a, d, c]]
    return centre + half * corners, np.array(faces)


def test_a_closed_mesh_field_is_signed_and_within_a_voxel_diagonal_of_the_box_distance():
    centre, half = np.array([0.3, 0.0, 0.5]), np.array([0.15, 0.1, 0.2])
    vertices, faces = _box_mesh(centre, half)
    origin, dims = DistanceField.box(LOWER, UPPER, H)
    f = DistanceField.from_mesh(vertices, faces, origin, dims, H)
    p = f.sample_points()
    b = np.abs(p - centre) - half
    exact = np.linalg.norm(np.maximum(b, 0), axis=-1) + np.minimum(b.max(axis=-1), 0)
    assert np.abs(f.values - exact).max() <= H * np.sqrt(3)
    assert np.all(f.values[exact < -2 * H] < 0) and np.all(f.values[exact > 2 * H] > 0)
    with pytest.raises(FieldError, match="faces has shape"):
        DistanceField.from_mesh(vertices, faces + 100, origin, dims, H)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_c_samples_are_the_numpy_field_at_the_sphere_centres(dtype):
    planner, tree = _planner()
    f = _world_field(dtype)
    rng = np.random.default_rng(6)
    lo, hi = _build.joint_box(planner.manifest)
    seen_outside = 0
    for _ in range(30):
        q = rng.uniform(lo, hi)
        samples = planner.field_samples(q, f)
        points = np.asarray(tree.stages.kinematics(q, np.zeros(7))[0])
        centres = np.array([points[:3, k] for k, _ in tree.stages.obstacle_spheres])
        d, g, inside = f.interpolate(centres)
        np.testing.assert_array_equal(samples[:, 11], inside.astype(float))
        seen_outside += int((~inside).sum())
        assert np.all(samples[~inside] == 0)
        np.testing.assert_allclose(samples[inside, 0], d[inside], atol=1e-12)
        np.testing.assert_allclose(samples[inside, 1:4], g[inside], atol=1e-9)
        assert np.all(samples[:, 4] == 0)   # a grid has no rate
        for s in np.flatnonzero(inside):    # the Hessian: central differences of the gradient over one voxel
            c = centres[s]
            u = (c - f.origin) / H
            if np.any(u < 1) or np.any(u > np.array(f.dims) - 2):
                continue
            Hm = np.array([(f.interpolate(c + H * e)[1] - f.interpolate(c - H * e)[1]) / (2 * H)
                           for e in np.eye(3)]).T
            Hm = 0.5 * (Hm + Hm.T)
            np.testing.assert_allclose(samples[s, [5, 6, 7, 8, 9, 10]], Hm[[0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]],
                                       atol=1e-6)
    assert seen_outside > 0


def test_exact_spheres_give_samples_near_the_analytic_distance_gradient_and_hessian():
    planner, tree = _planner()
    f = _world_field()
    q = np.array([0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0])
    s = planner.field_samples(q, f)
    points = np.asarray(tree.stages.kinematics(q, np.zeros(7))[0])
    centres = np.array([points[:3, k] for k, _ in tree.stages.obstacle_spheres])
    assert np.all(s[:, 11] == 1)
    np.testing.assert_allclose(s[:, 0], _sphere_distance(centres), atol=0.25 * H)
    nearest = SPHERES[np.argmin(np.linalg.norm(centres[:, None, :3] - SPHERES[:, :3], axis=-1)
                                - SPHERES[:, 3], axis=1)]
    u = centres - nearest[:, :3]
    r = np.linalg.norm(u, axis=1)
    np.testing.assert_allclose(s[:, 1:4], u / r[:, None], atol=0.05)
    H_exact = (np.eye(3) - np.einsum("ni,nj->nij", u / r[:, None], u / r[:, None])) / r[:, None, None]
    np.testing.assert_allclose(s[:, [5, 8, 10]], H_exact[:, [0, 1, 2], [0, 1, 2]], atol=0.15)


def test_bad_fields_are_refused_with_the_problem_named():
    v = np.zeros((4, 4, 4))
    with pytest.raises(FieldError, match="resolution 0.0: must be a finite number > 0"):
        DistanceField([0, 0, 0], 0.0, v)
    with pytest.raises(FieldError, match=r"values\(1, 2, 3\) is nan: every distance must be finite"):
        bad = v.copy()
        bad[1, 2, 3] = np.nan
        DistanceField([0, 0, 0], 0.1, bad)
    with pytest.raises(FieldError, match=r"dims \(1, 4, 4\): every axis needs 2 .. 4096 samples"):
        DistanceField([0, 0, 0], 0.1, np.zeros((1, 4, 4)))
    with pytest.raises(FieldError, match=r"values has shape \(4, 4\): expected \(nx, ny, nz\)"):
        DistanceField([0, 0, 0], 0.1, np.zeros((4, 4)))
    with pytest.raises(FieldError, match="origin .*: expected three finite numbers"):
        DistanceField([0, np.inf, 0], 0.1, v)
    with pytest.raises(FieldError, match=r"dims \(1024, 1024, 1024\): 1073741824 samples, more than"):
        DistanceField.box([0, 0, 0], [1, 1, 1], 1 / 1023)
    with pytest.raises(FieldError, match="world: no slot in use"):
        DistanceField.from_world({"obstacles": np.zeros((0, 4))}, [0, 0, 0], (4, 4, 4), 0.1)


def test_the_c_sampler_refuses_a_bad_grid_without_reading_it():
    """The library's own checks (a caller from C has no DistanceField): a zero resolution, too few samples, no
    values and a NaN read are statuses with every slot unused, never a crash."""
    planner, _ = _planner()
    q = np.array([0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0])
    values = np.full((8, 8, 8), np.nan)
    out = np.full((7, 12), 5.0)

    def call(resolution, dims, data, origin=(-1.0, -1.0, -1.0)):
        g = _FieldGrid()
        g.origin[:], g.resolution, g.dims[:] = origin, resolution, dims
        g.values = data
        return planner._c_field_samples(q.ctypes.data, ctypes.byref(g), out.ctypes.data)

    assert call(0.0, (8, 8, 8), values.ctypes.data) == Status.BAD_ARGUMENT and np.all(out == 0)
    assert call(0.3, (1, 8, 8), values.ctypes.data) == Status.BAD_ARGUMENT
    assert call(0.3, (8, 8, 8), None) == Status.BAD_ARGUMENT
    assert call(0.3, (8, 8, 8), values.ctypes.data, (np.nan, 0.0, 0.0)) == Status.BAD_ARGUMENT
    out[:] = 5.0
    assert call(0.3, (8, 8, 8), values.ctypes.data) == Status.NONFINITE_INPUT and np.all(out == 0)
    values[:] = 1.0
    assert call(0.3, (8, 8, 8), values.ctypes.data) == Status.OK
    np.testing.assert_allclose(out[:, 0], 1.0, rtol=1e-15)
    with pytest.raises(PlannerError, match="field_samples"):
        planner.field_samples(np.full(7, np.nan), _world_field())
    plain = Planner(_build.build("panda").dir)
    with pytest.raises(ValueError, match="has no distance field; rebuild it with distance_field: true"):
        plain.field_samples(q, _world_field())
