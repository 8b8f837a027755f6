"""Half-spaces (a table top, a wall): the normal ``nx, ny, nz`` (any non-zero length) and the offset ``d`` per
slot, the free side ``n . p >= d``; a zero normal disables a slot.

**Map.** With ``n_hat = n / |n|`` and ``d_hat = d / |n|``, the distance of a collision sphere's surface to the
plane in units of its radius ``r`` (zero at contact, 1 when the gap is one radius)::

    x = (n_hat . p - d_hat) / r - 1,     g = n_hat / r,     c = 0   (the map is affine)

Near and inside contact the leaf is evaluated at ``x = x_floor`` along the same normal.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .kind import MARKER_CUBE, LeafMap, WorldKind, fields_of, num, rotation_to, vec


class Plane(WorldKind):
    name, port, count, slot, order = "plane", "planes", "n_planes", "plane", 1
    spec_field, limit = "max_planes", 100
    stride = 4
    fields = ("nx", "ny", "nz", "d")
    unused = (0.0, 0.0, 0.0, 0.0)
    always_compiled = True
    symbol = "plane"
    cpp_type = "Plane"
    cpp_doc = "A half-space: the free side is n . p >= d (any non-zero length of n; a zero normal disables the slot)."
    support = True
    doc = ("half-spaces, per slot the normal nx, ny, nz (any length) and the offset d [m times |n|] (free side "
           "n . p >= d); a zero normal disables a slot")
    rgba = (0.5, 0.6, 0.7, 0.5)
    c_random_slot = """\
{   /* a tilted table top between z = -0.3 and 0.2, normal of any length; or a wall */
    const double len = uniform(0.5, 2.0);
    if (chance(0.1)) {
        for (i = 0; i < 3; ++i) slot[i] = chance(0.5) ? 0.0 : -0.0;
        slot[3] = any_finite();
    } else if (chance(0.2)) {
        slot[0] = -len;
        slot[1] = uniform(-0.2, 0.2) * len;
        slot[2] = 0.0;
        slot[3] = -uniform(0.9, 1.5) * len;
    } else {
        slot[0] = uniform(-0.3, 0.3) * len;
        slot[1] = uniform(-0.3, 0.3) * len;
        slot[2] = len;
        slot[3] = uniform(-0.3, 0.2) * len;
    }
}"""
    c_disabled_slot = "for (i = 0; i < 3; ++i) slot[i] = chance(0.5) ? 0.0 : -0.0;"
    contact_case = "above the robot: every point below it is inside"
    c_contact_slot = """\
{
    const double len = uniform(0.5, 2.0);   /* free side z >= 10 */
    slot[2] = len;
    slot[3] = 10.0 * len;
    must = 1;
}"""

    def active_mask(self, rows: np.ndarray) -> np.ndarray:
        return np.any(rows[:, :3] != 0, axis=1)

    def leaf_map(self, p, pdot, slot, r, x_floor: float) -> LeafMap:
        import casadi as ca

        n = slot[:3]
        nn = ca.dot(n, n)
        active = nn > 0
        norm = ca.sqrt(ca.if_else(active, nn, 1.0))
        n_hat = n / norm
        x_raw = (ca.dot(n_hat, p) - slot[3] / norm) / r - 1
        g = n_hat / r
        return LeafMap(active, x_raw, ca.fmax(x_raw, x_floor), g, ca.dot(g, pdot), ca.SX(0))

    def segment_parameter(self, a, b, slot):
        """The end with the smaller ``n . p`` (an affine distance is least at an end); ``1/2`` when the segment
        is parallel to the plane (every point is nearest: the leaf's pull is shared by both ends)."""
        import casadi as ca

        da, db = ca.dot(slot[:3], a), ca.dot(slot[:3], b)
        return ca.if_else(da < db, 0.0, ca.if_else(db < da, 1.0, 0.5))

    def smooth_distance(self, p, row):
        import casadi as ca

        n = row[0:3]
        return ca.dot(n, p) / ca.sqrt(ca.sumsqr(n) + 1e-12) - row[3] / ca.sqrt(ca.sumsqr(n) + 1e-12)

    def distance(self, p: np.ndarray, row) -> np.ndarray:
        n, d = np.asarray(row[:3], dtype=float), float(row[3])
        norm = np.linalg.norm(n)
        if norm == 0.0:
            raise ValueError("plane row has a zero normal (a disabled slot): it has no distance")
        return (np.asarray(p, dtype=float) @ n - d) / norm

    def placement(self, row) -> tuple[np.ndarray, np.ndarray]:
        """Position and quaternion of a MuJoCo plane geom (its z axis the unit normal, through the point of the
        plane closest to the origin)."""
        import mujoco

        n, d = np.asarray(row[:3], dtype=float), float(row[3])
        norm = np.linalg.norm(n)
        if not norm > 0:
            raise ValueError(f"plane {list(row)} has a zero normal")
        quat = np.zeros(4)
        mujoco.mju_quatZ2Vec(quat, n / norm)
        return n * d / norm ** 2, quat

    def outline(self, row, i: int, j: int, through: np.ndarray) -> list[np.ndarray]:
        """Its trace ``n_i x + n_j y = d - n_k p_k`` in the view plane through ``through``, 20 m long (none where
        the plane is parallel to the view)."""
        k = 3 - i - j
        n = np.asarray(row[:3], dtype=float)
        d = float(row[3]) - n[k] * float(through[k])
        if abs(n[i]) + abs(n[j]) <= 1e-12:
            return []
        point = d * np.array([n[i], n[j]]) / (n[i] ** 2 + n[j] ** 2)
        along = np.array([-n[j], n[i]]) / np.hypot(n[i], n[j])
        return [np.array([point - 10.0 * along, point + 10.0 * along])]

    def position(self, row) -> np.ndarray:
        return self.placement(row)[0]

    def add_geom(self, parent, name: str, row, *, at_origin: bool = False, **attrs):
        """An infinite plane for contacts, drawn 3 m wide."""
        import mujoco

        pos, quat = self.placement(row)
        return parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.5, 1.5, 0.05],
                               pos=[0.0, 0.0, 0.0] if at_origin else pos, quat=quat, rgba=list(self.rgba), **attrs)

    def parse_entry(self, entry: Any, path: str, error: type[Exception]) -> tuple[float, ...]:
        """``{normal: [nx, ny, nz], offset: d}``."""
        p = fields_of(entry, path, {"normal", "offset"}, {"normal", "offset"}, error)
        n = vec(p["normal"], f"{path}.normal", error)
        if np.linalg.norm(n) < 1e-9:
            raise error(f"{path}.normal: must be a non-zero vector (the free side is normal . p >= offset), got "
                        f"{list(n)}")
        return n + (num(p["offset"], f"{path}.offset", error),)

    def entry(self, row) -> dict[str, Any]:
        return {"normal": [float(v) for v in row[:3]], "offset": float(row[3])}

    marker_type, marker_by_namespace = MARKER_CUBE, True
    #: the side [m] and thickness of the slab that draws a plane
    MARKER_SIDE, MARKER_THICKNESS = 4.0, 0.002

    def from_marker(self, position, rotation, scale) -> tuple[float, ...]:
        """A CUBE marker in the namespace ``plane``: the plane through its centre with its z axis as the normal
        (the free side is the side the z axis points to); the marker's size is only how it is drawn."""
        n = np.asarray(rotation, dtype=float)[:, 2]
        return tuple(float(v) for v in n) + (float(n @ np.asarray(position, dtype=float)),)

    def marker(self, row) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """A slab through the plane's point nearest the origin, its z axis the unit normal."""
        n = np.asarray(row[:3], dtype=float)
        size = float(np.linalg.norm(n))
        return (MARKER_CUBE, n * float(row[3]) / size ** 2, rotation_to(n),
                np.array([self.MARKER_SIDE, self.MARKER_SIDE, self.MARKER_THICKNESS]))


KIND = Plane()
