"""The Panda planner's C API and outputs pinned: a golden file, so that a change of the code generator's
structure (the world-kind and base families) is shown to leave the generated header's API and the planner's
outputs as they were.

``python tests/_golden.py write`` builds the shipped Panda spec and writes ``tests/data/panda_golden.json``
(the header's API: every macro with its value except the build's identity, every declaration of an entry
point, every struct field) and ``tests/data/panda_golden.npz`` (qddot and the diagnostics on
:data:`N_STATES` seeded random states with moving spheres, planes, boxes and a moving goal). Rewrite it only
on purpose, when a change is meant to alter the API or the planner's outputs, and say so in the commit.

The state generator here is frozen (explicit strides of the three original world kinds), independent of the
layout code it checks.
"""

from __future__ import annotations

import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"
N_STATES = 1000
SEED = 20261220
#: macros whose values identify one build, not its API
IDENTITY_MACROS = ("SPEC_HASH", "BUILD_ID", "FABGEN_VERSION", "CASADI_VERSION")


def header_api(text: str) -> dict[str, list[str]]:
    """The API of a generated header: macros (name and value; identity macros by name only), declarations
    of entry points (whitespace collapsed) and struct fields, comments removed."""
    code = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    macros = []
    for m in re.finditer(r"^#define\s+(\w+)(?:[ \t]+(.*))?$", code, flags=re.M):
        name, value = m.group(1), (m.group(2) or "").strip()
        macros.append(name if name.endswith(IDENTITY_MACROS) else f"{name} {value}")
    decls = [" ".join(d.split()) for d in re.findall(r"\w+_API\b[^;{]*;", code)]
    fields = [" ".join(f.split()) for body in re.findall(r"typedef struct \w+ \{(.*?)\}", code, flags=re.S)
              for f in body.split(";") if f.strip()]
    return {"macros": macros, "declarations": decls, "fields": fields}


def states(manifest: dict, n: int = N_STATES, seed: int = SEED) -> list[dict]:
    """Seeded random steps of the Panda: q in its limits, qdot ~ N(0, 0.5), a goal and tool axis, goal motion,
    0..max moving sphere obstacles, planes near +z and yawed boxes (the layout's rows)."""
    rng = np.random.default_rng(seed)
    lay = manifest["layout"]
    lo = np.array([j["lower"] for j in manifest["joints"]])
    hi = np.array([j["upper"] for j in manifest["joints"]])
    out = []
    for _ in range(n):
        k, kp, kb = (int(rng.integers(0, lay[key] + 1)) for key in ("max_obstacles", "max_planes", "max_boxes"))
        axis = rng.normal(size=3)
        obstacles = np.c_[rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.2], (k, 3)), rng.uniform(0.03, 0.15, k),
                          rng.normal(0.0, 0.3, (k, 3)), rng.normal(0.0, 1.0, (k, 3))]
        normal = np.c_[rng.normal(0.0, 0.2, (kp, 2)), np.ones(kp)] * rng.uniform(0.5, 2.0, (kp, 1))
        planes = np.c_[normal, rng.uniform(-0.3, 0.3, kp) * np.linalg.norm(normal, axis=1)]
        boxes = np.c_[rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.0], (kb, 3)), rng.uniform(0.02, 0.15, (kb, 3)),
                      rng.uniform(-np.pi, np.pi, kb)]
        out.append({"q": rng.uniform(lo, hi), "qdot": rng.normal(0.0, 0.5, lay["dof"]),
                    "goal": np.r_[rng.uniform([-0.6, -0.6, 0.1], [0.8, 0.6, 1.0]), axis / np.linalg.norm(axis)],
                    "goal_velocity": rng.normal(0.0, 0.2, 3), "goal_acceleration": rng.normal(0.0, 0.5, 3),
                    "obstacles": obstacles, "planes": planes, "boxes": boxes})
    return out


def outputs(planner, steps: list[dict]) -> np.ndarray:
    """(n, n_velocity + 1 + diagnostics) rows: status, qddot and the diagnostics of each step."""
    rows = []
    for s in steps:
        res = planner.compute_ex(s["q"], s["qdot"], s["goal"], s["obstacles"], goal_velocity=s["goal_velocity"],
                                 goal_acceleration=s["goal_acceleration"], planes=s["planes"], boxes=s["boxes"])
        rows.append(np.r_[res.status, res.qddot, list(res.diagnostics.values())])
    return np.array(rows)


def write() -> None:
    from fabgen import Planner
    from fabgen.codegen import build_planner

    with tempfile.TemporaryDirectory() as tmp:
        res = build_planner("panda", out_dir=Path(tmp) / "panda")
        planner = Planner(res.dir)
        DATA.mkdir(exist_ok=True)
        api = header_api(res.header.read_text())
        (DATA / "panda_golden.json").write_text(json.dumps(api, indent=1) + "\n")
        np.savez_compressed(DATA / "panda_golden.npz", outputs=outputs(planner, states(planner.manifest)))


if __name__ == "__main__":
    if sys.argv[1:] != ["write"]:
        sys.exit("usage: python tests/_golden.py write")
    write()
