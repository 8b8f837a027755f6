"""Signed distances of points to the world's obstacle kinds, in numpy (no symbolic code).

The simulator's clearance metric uses these, and the tests check the planner's symbolic leaf maps against them
(and both against MuJoCo's own distances). Every function takes points ``p`` of shape (..., 3) and one row of the
runtime layout (:mod:`fabgen.layout`) and returns the signed distance of each point to the obstacle's surface
(negative inside):

* sphere row ``(x, y, z, r, ...)``: ``|p - o| - r``;
* plane row ``(nx, ny, nz, d)``: ``(n . p - d) / |n|`` (the free side is ``n . p >= d``);
* box row ``(x, y, z, hx, hy, hz, yaw)``: in the box frame ``b = Rz(yaw)^T (p - c)``, outside the distance of
  ``b`` to its clamp into ``[-h, h]``, inside minus the distance to the nearest face, ``-min_i (h_i - |b_i|)``.
"""

from __future__ import annotations

import numpy as np


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation about z by ``yaw``: the box's axes in the base frame (columns)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def sphere_distance(p: np.ndarray, row) -> np.ndarray:
    o, r = np.asarray(row[:3], dtype=float), float(row[3])
    return np.linalg.norm(np.asarray(p, dtype=float) - o, axis=-1) - r


def plane_distance(p: np.ndarray, row) -> np.ndarray:
    n, d = np.asarray(row[:3], dtype=float), float(row[3])
    norm = np.linalg.norm(n)
    if norm == 0.0:
        raise ValueError("plane row has a zero normal (a disabled slot): it has no distance")
    return (np.asarray(p, dtype=float) @ n - d) / norm


def box_distance(p: np.ndarray, row) -> np.ndarray:
    c, h, yaw = np.asarray(row[:3], dtype=float), np.asarray(row[3:6], dtype=float), float(row[6])
    if np.any(h <= 0):
        raise ValueError("box row has a half extent <= 0 (a disabled slot): it has no distance")
    b = (np.asarray(p, dtype=float) - c) @ yaw_matrix(yaw)      # rows: R^T (p - c)
    outside = np.linalg.norm(b - np.clip(b, -h, h), axis=-1)
    inside = -np.min(h - np.abs(b), axis=-1)
    return np.where(np.all(np.abs(b) <= h, axis=-1), inside, outside)
