"""Planners built once per test session (shared by test_codegen, test_runtime and test_cpp_runtime).

Builds go into one temporary folder, removed at exit; each (robot, slots) pair is built once however many test
files ask for it. Few obstacle slots keep the compiler fast.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from fabgen.codegen import BuildResult, build_planner
from fabgen.fabric import build_tree
from fabgen.params import PARAMETERS
from fabgen.spec import load_spec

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
    """The planner of a shipped spec, built once per session."""
    return build_planner(robot, out_dir=root() / f"{robot}_{max_obstacles}", max_obstacles=max_obstacles)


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


def random_states(manifest: dict, n: int, seed: int) -> dict[str, np.ndarray]:
    """Seeded random planner inputs: q in the joint limits, qdot ~ N(0, 0.5), goals in the workspace,
    per-state obstacle counts 0..max (padded with disabled all-zero slots), parameters inside their bounds."""
    rng = np.random.default_rng(seed)
    lay = manifest["layout"]
    dof, m, gs = lay["dof"], lay["max_obstacles"], lay["goal_size"]
    lo, hi = joint_box(manifest)
    goal = np.empty((n, gs))
    goal[:, :3] = rng.uniform([-0.6, -0.6, 0.1], [0.8, 0.6, 1.0], (n, 3))
    if gs == 6:
        axis = rng.normal(size=(n, 3))
        goal[:, 3:] = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    k = rng.integers(0, m + 1, n)
    obstacles = np.zeros((n, m, 4))
    for i in range(n):
        obstacles[i, :k[i], :3] = rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.2], (k[i], 3))
        obstacles[i, :k[i], 3] = rng.uniform(0.03, 0.15, k[i])
    return {"q": rng.uniform(lo, hi, (n, dof)), "qdot": rng.normal(0.0, 0.5, (n, dof)), "goal": goal,
            "obstacles": obstacles, "n_obstacles": k, "params": random_params(rng, n)}


def evaluate_tree(tree, states: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The CasADi Function of the tree on every state (obstacles padded to all slots): {output: (n, size)}."""
    n = states["q"].shape[0]
    f = tree.function.map(n)
    args = [states["q"].T, states["qdot"].T, states["goal"].T, states["obstacles"].reshape(n, -1).T,
            states["params"].T]
    outs = f(*args)
    names = [tree.function.name_out(i) for i in range(tree.function.n_out())]
    return {name: np.array(o).T for name, o in zip(names, outs)}
