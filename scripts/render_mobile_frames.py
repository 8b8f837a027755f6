"""Frames of one mobile episode for the docs: the Boxer+Panda on ``mobile_blocked`` (seed 3, a wall across its
way) following its route (:mod:`fabgen.sim.route`), rendered with the follow view (the whole robot and the goal
in every frame) at four times, side by side, into ``docs/figures/mobile_blocked_frames.png``.

    python scripts/render_mobile_frames.py [--planner DIR] [--out PATH]

Builds boxer_panda into a temporary folder unless ``--planner`` names a build. Needs an offscreen GL backend
(``MUJOCO_GL=egl``; fabgen.sim sets it).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

importlib.import_module("fabgen.sim")   # the GL backend, before MuJoCo is imported
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from fabgen.codegen import build_planner  # noqa: E402
from fabgen.scenarios.scenario import make_scenario  # noqa: E402
from fabgen.sim.episode import Simulator  # noqa: E402
from fabgen.sim.policy import PlannerPolicy  # noqa: E402
from fabgen.sim.render import episode_frames  # noqa: E402
from fabgen.sim.route import RoutePolicy  # noqa: E402
from fabgen.spec import load_robot_for  # noqa: E402

SEED = 3
FRAMES = 4


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--planner", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "mobile_blocked_frames.png")
    args = ap.parse_args()
    folder = args.planner or build_planner("boxer_panda", out_dir=Path(tempfile.mkdtemp()) / "boxer_panda").dir
    policy = PlannerPolicy(folder)
    robot = load_robot_for(policy.spec)
    sim = Simulator(policy.spec, make_scenario("mobile_blocked", robot, SEED), robot=robot)
    result = sim.run(RoutePolicy(policy))
    end = len(result.q) - 1 if result.metrics.time_to_goal is None else \
        min(len(result.q) - 1, int(round(result.metrics.time_to_goal / result.dt)) + 20)
    steps = np.linspace(0, end, FRAMES).round().astype(int)
    frames = episode_frames(sim.scene, result, steps, width=400, height=300, spheres=False)
    strip = Image.fromarray(np.concatenate(frames, axis=1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    strip.save(args.out)
    print(f"steps {steps.tolist()} of {len(result.q) - 1}; success {result.metrics.success}; wrote {args.out}")


if __name__ == "__main__":
    main()
