"""A signed distance field sampled at each collision sphere: one slot per collision sphere that checks obstacles
(slot ``i`` belongs to sphere ``i``, in spec order), holding the field's distance ``d`` [m] of the sphere's centre
from the nearest surface (negative inside), its gradient ``grad d`` (3) [1], its rate ``dd/dt`` [m/s] (the field's
own change at a fixed point: a moving surface), its Hessian ``d^2 d / dp^2`` (6: xx, xy, xz, yy, yz, zz) [1/m] and
an ``observed`` flag: a slot whose flag is <= 0 is unused (the field is unknown there: outside the grid,
unobserved space), which is what a mapper's query answers (voxblox, nvblox, FIESTA: distance, gradient and
whether the point was observed). A planner with ``distance_field: true`` in its spec has this port; a user with
their own mapper fills it per step, or the generated library's ``<name>_field_samples`` fills it from a voxel grid
(:mod:`fabgen.field`).

**Map** (the leaf of a box or plane, on a sampled distance; :meth:`Field.leaf_map`). For a collision sphere of
radius ``r`` at ``p`` with velocity ``pdot``::

    x = d / r - 1,     g = grad d / r,     xdot = (grad d . pdot + dd/dt) / r,     c = pdot^T H pdot / r

the affine map at the sample (its value, gradient and rate are the field's at ``p``) with the curvature of the
field's Hessian ``H`` (zero is allowed: a mapper that gives no Hessian leaves out the curvature term, as the box
leaf's is zero in front of a face). The field's own motion enters ``xdot`` through ``dd/dt``; its energy terms
are those of a moving obstacle's leaf at rest where it is (``xdot_s = g . pdot``, :mod:`fabgen.fabric.leaves.
distance`). With the exact signed distance of a box and its Hessian, the map is the box kind's (:mod:`.box`), so a
field planner on exact samples of a box world is the box planner (tested); against a sphere obstacle it is the
box-style map, ``x`` in units of the collision sphere's radius ``r`` rather than the sphere kind's ``r_o + r``.

The gradient is taken as sampled, not normalized: an interpolated field's gradient is shorter than 1 near a
medial axis, where its pull is weaker, as the field is.

The kind is per sphere (:attr:`~.kind.WorldKind.per_sphere`): it has no geometry of its own, so the simulator's
scene, plots, metrics, scenario files and ROS markers do not take it (its geometric methods say so).
"""

from __future__ import annotations

from typing import Any, NoReturn

import numpy as np

from .kind import LeafMap, WorldKind

#: the most slots (collision spheres) the kind compiles
MAX_FIELD_SAMPLES = 1000
#: the most samples along one axis of a grid that ``<name>_field_samples`` reads (:mod:`fabgen.field`)
MAX_GRID_DIM = 4096


def hessian(slot):
    """CasADi (3, 3): the symmetric Hessian of a slot's six values ``xx, xy, xz, yy, yz, zz``."""
    import casadi as ca

    h = slot[5:11]
    return ca.vertcat(ca.horzcat(h[0], h[1], h[2]), ca.horzcat(h[1], h[3], h[4]), ca.horzcat(h[2], h[4], h[5]))


class Field(WorldKind):
    name, port, count, slot, order = "field", "field", "n_field", "sample", 4
    spec_field, limit = "distance_field", MAX_FIELD_SAMPLES
    stride = 12
    fields = ("distance", "grad_x", "grad_y", "grad_z", "rate", "hxx", "hxy", "hxz", "hyy", "hyz", "hzz", "observed")
    unused = (0.0,) * 12
    per_sphere = True
    max_grid_dim = MAX_GRID_DIM
    symbol = "sample"
    cpp_type = "FieldSample"
    cpp_doc = ("A distance field sampled at one collision sphere's centre: distance [m], gradient, rate [m/s], the "
               "Hessian's xx, xy, xz, yy, yz, zz [1/m] and observed (<= 0: the slot is unused).")
    doc = ("a distance field sampled at each collision sphere that checks obstacles (slot i: sphere i), per slot "
           "distance [m], grad_x, grad_y, grad_z, rate [m/s], hxx, hxy, hxz, hyy, hyz, hzz [1/m], observed; "
           "observed <= 0 disables a slot")
    rgba = (0.5, 0.5, 0.5, 1.0)
    c_random_slot = """\
slot[0] = uniform(-0.2, 1.0);
for (i = 1; i < 4; ++i) slot[i] = uniform(-1.0, 1.0);
slot[4] = chance(0.5) ? 0.0 : uniform(-0.5, 0.5);
for (i = 5; i < 11; ++i) slot[i] = chance(0.5) ? 0.0 : uniform(-5.0, 5.0);
slot[11] = chance(0.1) ? k_disabled_size[below(N_DISABLED)] : 1.0;"""
    c_disabled_slot = "slot[11] = k_disabled_size[below(N_DISABLED)];"
    contact_case = "a sample of distance 0 at its sphere"
    c_contact_slot = """\
slot[0] = 0.0;
slot[3] = 1.0;
slot[11] = 1.0;
must = 1;"""

    def active_mask(self, rows: np.ndarray) -> np.ndarray:
        return rows[:, 11] > 0

    def slots_of(self, value: Any, path: str, obstacle_spheres: int, error: type[Exception]) -> int:
        """``distance_field: true`` (or the number of collision spheres that check obstacles, the spec's dict):
        one slot per such sphere; false: none."""
        if isinstance(value, bool):
            return obstacle_spheres if value else 0
        if isinstance(value, int) and value == obstacle_spheres:
            return value
        raise error(f"{path}: expected true or false (one field sample per collision sphere with obstacles: true, "
                    f"{obstacle_spheres} here), got {value!r}")

    def leaf_map(self, p, pdot, slot, r, x_floor: float) -> LeafMap:
        import casadi as ca

        d, grad, rate = slot[0], slot[1:4], slot[4]
        x_raw = d / r - 1
        g = grad / r
        curvature = ca.dot(pdot, hessian(slot) @ pdot) / r
        return LeafMap(slot[11] > 0, x_raw, ca.fmax(x_raw, x_floor), g, (ca.dot(grad, pdot) + rate) / r, curvature,
                       ca.SX.zeros(3), None)

    # ---- what a geometric kind has and a sampled field has not ---------------------------------------------
    def _no_geometry(self, what: str) -> NoReturn:
        raise TypeError(f"{what}: a field slot is a sample at a collision sphere, not an obstacle with a shape; "
                        "build the field from the world (fabgen.field) and use the world's own kinds for this")

    def segment_parameter(self, a, b, slot):
        self._no_geometry("segment_parameter")

    def smooth_distance(self, p, row):
        self._no_geometry("smooth_distance")

    def distance(self, p: np.ndarray, row) -> np.ndarray:
        self._no_geometry("distance")

    def add_geom(self, parent, name: str, row, *, at_origin: bool = False, **attrs):
        self._no_geometry("add_geom")

    def outline(self, row, i: int, j: int, through: np.ndarray) -> list[np.ndarray]:
        self._no_geometry("outline")

    def parse_entry(self, entry: Any, path: str, error: type[Exception]) -> tuple[float, ...]:
        raise error(f"{path}: a scenario file has no field samples; describe the world's obstacles, from which "
                    "the field is built")

    def entry(self, row) -> dict[str, Any]:
        self._no_geometry("entry")


KIND = Field()
