"""The runtime input/output layout of a planner, defined once.

The symbolic tree, the generated C, the manifest and the ctypes wrapper all take their argument order,
sizes and documentation from :func:`planner_layout`. Obstacles are a flat array of ``4 * max_obstacles``
doubles, slot-major: ``x, y, z, radius`` per slot; a slot with radius <= 0 contributes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

from .params import N_PARAMS, PARAM_NAMES

#: values per obstacle slot: centre x, y, z [m] and radius [m]
OBSTACLE_STRIDE = 4


@dataclass(frozen=True)
class Port:
    name: str
    size: int
    doc: str


@dataclass(frozen=True)
class Layout:
    dof: int
    max_obstacles: int
    goal_size: int
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]

    @property
    def n_params(self) -> int:
        return N_PARAMS

    def input(self, name: str) -> Port:
        return next(p for p in self.inputs if p.name == name)

    def output(self, name: str) -> Port:
        return next(p for p in self.outputs if p.name == name)

    def to_dict(self) -> dict:
        def ports(ps):
            out, off = [], 0
            for p in ps:
                out.append({"name": p.name, "size": p.size, "offset": off, "doc": p.doc})
                off += p.size
            return out
        return {"dof": self.dof, "max_obstacles": self.max_obstacles, "goal_size": self.goal_size,
                "obstacle_stride": OBSTACLE_STRIDE, "n_params": N_PARAMS, "param_names": list(PARAM_NAMES),
                "inputs": ports(self.inputs), "outputs": ports(self.outputs)}


def planner_layout(dof: int, max_obstacles: int, goal_size: int) -> Layout:
    """Inputs and outputs of the planner function, in argument order."""
    goal_doc = ("goal position x, y, z [m] in the robot base frame" if goal_size == 3 else
                "goal position x, y, z [m] in the robot base frame, then the desired direction of the tool "
                "axis (any non-zero length; the planner normalizes it)")
    inputs = (
        Port("q", dof, "joint positions [rad or m], actuated joints in manifest order"),
        Port("qdot", dof, "joint velocities"),
        Port("goal", goal_size, goal_doc),
        Port("obstacles", OBSTACLE_STRIDE * max_obstacles,
             "sphere obstacles, x, y, z, radius per slot; radius <= 0 disables a slot"),
        Port("params", N_PARAMS, "runtime parameter vector, order of the parameter table"),
    )
    outputs = (
        Port("qddot", dof, "joint accelerations of the planner"),
        Port("contact", 1, "1 if a collision sphere penetrates an obstacle or another sphere, else 0"),
        Port("min_distance", 1, "smallest leaf distance x over obstacle and self-collision leaves "
                                "(x = |p - o| / (r_o + r_i) - 1; 1e6 with none)"),
        Port("alpha_ex", 1, "speed-control energization coefficient (reference sign convention)"),
        Port("alpha_le", 1, "energization coefficient of the system Lagrangian"),
        Port("beta", 1, "damping coefficient"),
    )
    return Layout(dof, max_obstacles, goal_size, inputs, outputs)
