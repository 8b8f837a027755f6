"""The episode render (fabgen.sim.render): a camera that keeps the robot in frame (a mobile base from its first
frame to its last), and the goal and its path drawn. Checked on MuJoCo's segmentation render of the same camera
(which geom each pixel shows) and on the GIF's pixels."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from PIL import Image

from fabgen.scenarios.scenario import make_scenario
from fabgen.sim.episode import Simulator
from fabgen.sim.render import VIEWS, ViewCamera, _renderer, goal_path, render_episode, scene_options
from fabgen.spec import load_robot_for, load_spec

#: frames of the synthetic drive, and how far the base drives [m] (mobile_reach's goals are 3 to 3.9 m away)
FRAMES = 40
DRIVE = 3.6


@pytest.fixture(scope="module")
def mobile():
    """The Boxer+Panda's scene and a drive of its base DRIVE m along +x with the arm still, as an episode's
    recorded trajectory (what the render reads of it)."""
    spec = load_spec("boxer_panda")
    robot = load_robot_for(spec)
    scenario = replace(make_scenario("mobile_reach", robot, 0), duration=2.0)
    scene = Simulator(spec, scenario, robot=robot).scene
    q = np.tile(np.asarray(scenario.start, dtype=float), (FRAMES, 1))
    q[:, 0] = np.linspace(0.0, DRIVE, FRAMES)
    goal = np.tile(np.r_[DRIVE + 0.5, 0.0, 0.8], (FRAMES, 1))
    result = SimpleNamespace(q=q, goal=goal, dt=0.05,
                             obstacles=np.zeros((FRAMES, len(scene.obstacle_mocap), 4)))
    return scene, result


def _shows_base(scene, camera: mujoco.MjvCamera, data: mujoco.MjData) -> int:
    """How many pixels of a 160 x 120 segmentation render from ``camera`` show the base body's geoms."""
    renderer = _renderer(scene.model, 160, 120)
    renderer.enable_segmentation_rendering()
    renderer.update_scene(data, camera=camera, scene_option=scene_options(False))
    seg = renderer.render()
    renderer.close()
    geoms = seg[..., 0][seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)]
    base = scene.link_bodies["boxer_base_link"]
    return int(np.sum(scene.model.geom_bodyid[geoms[geoms >= 0]] == base))


def test_the_follow_view_keeps_the_mobile_base_in_every_frame_and_the_fixed_one_loses_it(mobile):
    scene, result = mobile
    data = mujoco.MjData(scene.model)
    cameras = {view: ViewCamera(scene, result, view) for view in ("follow", "fixed")}
    seen = {view: [] for view in cameras}
    for k in (0, FRAMES // 2, FRAMES - 1):
        data.qpos[:scene.dof] = result.q[k]
        mujoco.mj_kinematics(scene.model, data)
        for view, camera in cameras.items():
            seen[view].append(_shows_base(scene, camera.aim(data, result.goal[k]), data))
    assert all(n > 50 for n in seen["follow"]), seen
    assert seen["fixed"][0] > 50 and seen["fixed"][-1] == 0, seen   # the fixed camera stays on the start


def test_the_goal_and_its_path_are_drawn(mobile, tmp_path):
    scene, result = mobile
    moving = replace_goal(result, np.linspace([3.0, -0.5, 0.8], [3.0, 0.5, 0.8], FRAMES))
    assert len(goal_path(result)) == 1 and len(goal_path(moving)) == FRAMES   # a goal at rest: one dot
    counts = {}
    for name, r in (("still", result), ("moving", moving)):
        gif = render_episode(scene, r, tmp_path / f"{name}.gif", every=FRAMES - 1, width=320, height=240,
                             spheres=False, view="follow")
        with Image.open(gif) as im:
            counts[name] = []
            for frame in range(im.n_frames):   # the first and the last frame
                im.seek(frame)
                r, g, b = np.moveaxis(np.asarray(im.convert("RGB")).astype(int), -1, 0)
                counts[name].append(int(np.sum((g > r + 40) & (g > b + 40))))   # green: the goal's hue (shaded)
    assert min(counts["still"]) > 5, counts   # the goal, in both frames
    assert all(m > s for m, s in zip(counts["moving"], counts["still"])), counts   # its path adds its dots


def replace_goal(result, goal: np.ndarray):
    return SimpleNamespace(**{**vars(result), "goal": goal})


def test_an_unknown_view_names_the_choices(mobile):
    scene, result = mobile
    with pytest.raises(ValueError, match="view: expected one of follow, fixed, wrist"):
        ViewCamera(scene, result, "orbit")
    from fabgen.sim import cli

    assert cli.VIEWS == VIEWS   # the parser's copy (it imports no MuJoCo)
