"""Planners built once per test session (shared by test_codegen, test_runtime and test_cpp_runtime).

Builds go into one temporary folder, removed at exit; each (robot, slots) pair is built once however many test
files ask for it. Few obstacle slots keep the compiler fast; the plane and box slots are the spec's (1 and 4).
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from fabgen.codegen import BuildResult, build_planner
from fabgen.fabric import build_tree
from fabgen.layout import GOAL_MOTION_SIZE
from fabgen.params import PARAMETERS
from fabgen.spec import SPECS_DIR, load_spec

ROBOTS = ("panda", "ur5", "xarm7")
SLOTS = 3

_root: Path | None = None


def root() -> Path:
    """The session's build folder."""
    global _root
    if _root is None:
        _root = Path(tempfile.mkdtemp(prefix="fabgen-test-builds-"))
        atexit.register(shutil.rmtree, _root, ignore_errors=True)
    return _root


@lru_cache(maxsize=None)
def build(robot: str, max_obstacles: int = SLOTS) -> BuildResult:
    """The planner of a shipped spec (or a spec file, :func:`spec_file`), built once per session."""
    return build_planner(robot, out_dir=root() / f"{Path(robot).stem}_{max_obstacles}", max_obstacles=max_obstacles)


@lru_cache(maxsize=None)
def spec_file(shipped: str, name: str, **changes) -> str:
    """A shipped spec with the top-level ``changes`` (``max_capsules=2``) and another name, written once into the
    session's folder: its path (for :func:`build` and :func:`tree`)."""
    data = yaml.safe_load((SPECS_DIR / f"{shipped}.yaml").read_text())
    # hashable changes: a tuple of (key, value) tuples stands for a list of mappings, a tuple value for a list
    data.update(name=name, **{k: [{f: list(x) if isinstance(x, tuple) else x for f, x in m} for m in v]
                              if isinstance(v, tuple) else v for k, v in changes.items()})
    path = root() / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


#: the collision capsules of :func:`robot_capsules_spec` (two Panda links)
ROBOT_CAPSULES = ({"link": "panda_link3", "radius": 0.06, "from": (0, 0, -0.12), "to": (0, 0, 0.08)},
                  {"link": "panda_link5", "radius": 0.05, "from": (0, 0.02, -0.22), "to": (0, 0.07, 0.0)})


def robot_capsules_spec() -> str:
    """The Panda with :data:`ROBOT_CAPSULES` on two links and two capsule slots: its spec file's path."""
    return spec_file("panda", "panda_robot_capsules", max_capsules=2,
                     collision_capsules=tuple(tuple(c.items()) for c in ROBOT_CAPSULES))


@lru_cache(maxsize=None)
def tree(robot: str, max_obstacles: int = SLOTS):
    """The symbolic tree of the same spec (the reference the C output is compared with)."""
    return build_tree(load_spec(robot), max_obstacles=max_obstacles)


def joint_box(manifest: dict) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([-np.pi if j["lower"] is None else j["lower"] for j in manifest["joints"]])
    hi = np.array([np.pi if j["upper"] is None else j["upper"] for j in manifest["joints"]])
    return np.maximum(lo, -np.pi), np.minimum(hi, np.pi)


def random_params(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, N_PARAMS) parameter vectors drawn inside the bounds (log, int and uniform as in the table)."""
    cols = []
    for p in PARAMETERS:
        if p.kind == "int":
            cols.append(rng.integers(int(p.low), int(p.high) + 1, n).astype(float))
        elif p.log:
            cols.append(np.exp(rng.uniform(np.log(p.low), np.log(p.high), n)))
        else:
            cols.append(rng.uniform(p.low, p.high, n))
    return np.stack(cols, axis=1)


def _disabled(n: int, slots: int, unused: tuple[float, ...]) -> np.ndarray:
    """(n, slots, stride) disabled slots (the values the C wrapper writes beyond a count)."""
    return np.tile(np.asarray(unused, dtype=float), (n, slots, 1))


def random_states(manifest: dict, n: int, seed: int, world: bool = True) -> dict[str, np.ndarray]:
    """Seeded random planner inputs: q in the joint limits, qdot ~ N(0, 0.5), goals in the workspace, parameters
    inside their bounds, and per-state counts 0..max of each world family (the other slots disabled as the C
    wrapper disables them, so that every slot can be passed): moving sphere obstacles (velocity ~ N(0, 0.3),
    acceleration ~ N(0, 1)), planes with a normal near +z (a tilted table top between z = -0.3 and 0.3),
    yawed boxes in the workspace, and the goal's velocity ~ N(0, 0.2) and acceleration ~ N(0, 0.5).
    ``world=False``: static spheres only (obstacles at rest, no plane, box or goal motion)."""
    rng = np.random.default_rng(seed)
    lay = manifest["layout"]
    dof, gs = lay["dof"], lay["goal_size"]
    lo, hi = joint_box(manifest)
    goal = np.empty((n, gs))
    goal[:, :3] = rng.uniform([-0.6, -0.6, 0.1], [0.8, 0.6, 1.0], (n, 3))
    if gs == 6:
        axis = rng.normal(size=(n, 3))
        goal[:, 3:] = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    out = {"q": rng.uniform(lo, hi, (n, dof)), "qdot": rng.normal(0.0, 0.5, (n, dof)), "goal": goal,
           "goal_velocity": np.zeros((n, GOAL_MOTION_SIZE)), "goal_acceleration": np.zeros((n, GOAL_MOTION_SIZE))}
    for fam in manifest["world"]:
        port, slots = fam["port"], fam["slots"]
        m = slots if world or port == "obstacles" else 0
        out[port] = _disabled(n, slots, tuple(fam["unused"]))
        out[f"n_{port}"] = rng.integers(0, m + 1, n)
    for i in range(n):
        k = out["n_obstacles"][i]
        out["obstacles"][i, :k, :3] = rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.2], (k, 3))
        out["obstacles"][i, :k, 3] = rng.uniform(0.03, 0.15, k)
        out["obstacles"][i, :k, 4:] = (np.c_[rng.normal(0.0, 0.3, (k, 3)), rng.normal(0.0, 1.0, (k, 3))] if world
                                       else 0.0)
        k = out["n_planes"][i]
        normal = np.c_[rng.normal(0.0, 0.2, (k, 2)), np.ones(k)] * rng.uniform(0.5, 2.0, (k, 1))
        out["planes"][i, :k, :3] = normal
        out["planes"][i, :k, 3] = rng.uniform(-0.3, 0.3, k) * np.linalg.norm(normal, axis=1)
        k = out["n_boxes"][i]
        out["boxes"][i, :k, :3] = rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.0], (k, 3))
        out["boxes"][i, :k, 3:6] = rng.uniform(0.02, 0.15, (k, 3))
        out["boxes"][i, :k, 6] = rng.uniform(-np.pi, np.pi, k)
        if "capsules" in out:   # end points in the workspace up to 0.5 m apart, moving as the spheres
            k = out["n_capsules"][i]
            a = rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.2], (k, 3))
            out["capsules"][i, :k, :6] = np.c_[a, a + rng.uniform(-0.5, 0.5, (k, 3))]
            out["capsules"][i, :k, 6] = rng.uniform(0.03, 0.15, k)
            out["capsules"][i, :k, 7:] = (np.c_[rng.normal(0.0, 0.3, (k, 3)), rng.normal(0.0, 1.0, (k, 3))] if world
                                          else 0.0)
        if "field" in out:   # samples of a field: distances near contact and beyond, gradients near unit length
            k = out["n_field"][i]
            grad = rng.normal(size=(k, 3))
            grad *= rng.uniform(0.5, 1.0, (k, 1)) / np.linalg.norm(grad, axis=1, keepdims=True)
            hess = rng.normal(0.0, 3.0, (k, 6))
            out["field"][i, :k] = np.c_[rng.uniform(-0.05, 0.6, k), grad, rng.normal(0.0, 0.3, k) if world
                                        else np.zeros(k), hess, np.ones(k)]
    if world:
        out["goal_velocity"] = rng.normal(0.0, 0.2, (n, GOAL_MOTION_SIZE))
        out["goal_acceleration"] = rng.normal(0.0, 0.5, (n, GOAL_MOTION_SIZE))
    out["params"] = random_params(rng, n)
    return out


#: the inputs of the tree Function of a planner without optional world kinds, in layout order
INPUTS = ("q", "qdot", "goal", "goal_velocity", "goal_acceleration", "obstacles", "planes", "boxes", "params")


def evaluate_tree(tree, states: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The CasADi Function of the tree on every state (every slot passed): {output: (n, size)}."""
    n = states["q"].shape[0]
    f = tree.function.map(n)
    args = [np.asarray(states[p.name]).reshape(n, -1).T for p in tree.layout.inputs]
    outs = f(*args)
    names = [tree.function.name_out(i) for i in range(tree.function.n_out())]
    return {name: np.array(o).T for name, o in zip(names, outs)}
