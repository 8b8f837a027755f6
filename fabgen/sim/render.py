"""Offscreen rendering of an episode: the recorded trajectory replayed in the scene, written as an animated GIF.

MuJoCo's offscreen renderer needs an OpenGL backend without a display: EGL (``MUJOCO_GL=egl``, the default
that :mod:`fabgen.sim` sets; Debian/Ubuntu package ``libegl1`` with Mesa's ``libegl-mesa0`` or an NVIDIA
driver) or OSMesa (``MUJOCO_GL=osmesa``, package ``libosmesa6``). ``MUJOCO_GL`` must be set before
``mujoco`` is first imported. Without a backend :func:`render_episode` raises :class:`RenderUnavailable`
with that advice. Each frame replays the recorded ``q`` and the obstacle positions of that step (moving
obstacles are mocap bodies), so it reproduces the episode's state exactly. The spec's collision spheres, the
planner's model of the robot, are drawn on it as translucent blue spheres (the scene's drawn sphere geoms, geom
group :data:`fabgen.sim.scene.SPHERE_GROUP`, which MuJoCo hides by default; ``spheres=False`` leaves them hidden).
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from .result import EpisodeResult
from .scene import SPHERE_GROUP, Scene


class RenderUnavailable(RuntimeError):
    """No OpenGL backend for offscreen rendering."""


def _renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    from . import GL_ERROR

    if GL_ERROR is not None:
        raise RenderUnavailable(GL_ERROR)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # MuJoCo raises FatalError, RuntimeError, AttributeError, ... per backend
        backend = os.environ.get("MUJOCO_GL", "(unset)")
        raise RenderUnavailable(
            f"offscreen rendering is not available with MUJOCO_GL={backend} ({type(e).__name__}: {e}); install "
            "an EGL driver (apt install libegl1 libegl-mesa0) and set MUJOCO_GL=egl, or OSMesa "
            "(apt install libosmesa6) and set MUJOCO_GL=osmesa, before starting Python") from None


def scene_options(spheres: bool = True) -> mujoco.MjvOption:
    """MuJoCo's default visualization options, with the drawn collision spheres' geom group shown when
    ``spheres``."""
    option = mujoco.MjvOption()
    option.geomgroup[SPHERE_GROUP] = int(spheres)
    return option


def render_episode(scene: Scene, result: EpisodeResult, path: str | Path, *, every: int = 5, width: int = 640,
                   height: int = 480, spheres: bool = True) -> Path:
    """Write the episode as an animated GIF at real-time speed, one frame every ``every`` control steps, with the
    spec's collision spheres drawn when ``spheres``."""
    from PIL import Image

    model = scene.model
    data = mujoco.MjData(model)
    renderer = _renderer(model, width, height)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [0.35, 0.0, 0.35]
    cam.distance, cam.azimuth, cam.elevation = 2.3, 215.0, -20.0
    option = scene_options(spheres)
    frames = []
    moving = np.flatnonzero(scene.obstacle_mocap >= 0)
    for k in range(0, len(result.q), every):
        data.qpos[:scene.dof] = result.q[k]
        data.mocap_pos[scene.obstacle_mocap[moving]] = result.obstacles[k, moving, :3]
        mujoco.mj_kinematics(model, data)
        renderer.update_scene(data, camera=cam, scene_option=option)
        frames.append(Image.fromarray(np.asarray(renderer.render())))
    renderer.close()
    out = Path(path)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 * every * result.dt), loop=0)
    return out
