"""Offscreen rendering of an episode: the recorded trajectory replayed in the scene, written as an animated GIF.

MuJoCo's offscreen renderer needs an OpenGL backend without a display: EGL (``MUJOCO_GL=egl``, the default
that :mod:`fabgen.sim` sets; Debian/Ubuntu package ``libegl1`` with Mesa's ``libegl-mesa0`` or an NVIDIA
driver) or OSMesa (``MUJOCO_GL=osmesa``, package ``libosmesa6``). ``MUJOCO_GL`` must be set before
``mujoco`` is first imported. Without a backend :func:`render_episode` raises :class:`RenderUnavailable`
with that advice. Each frame replays the recorded ``q`` and the obstacle positions of that step (moving
obstacles are mocap bodies), so it reproduces the episode's state exactly. The spec's collision spheres, the
planner's model of the robot, are drawn on it as translucent blue spheres (the scene's drawn sphere geoms, geom
group :data:`fabgen.sim.scene.SPHERE_GROUP`, which MuJoCo hides by default; ``spheres=False`` leaves them hidden).
The goal is drawn as a green sphere where it is at the frame's step, and its path over the episode as small
green dots (:data:`GOAL_RGBA`; a goal at rest is one dot under the sphere).

The camera (``view``, :data:`VIEWS`):

* ``follow`` (the default): it looks at the centre ``c_k`` of the box around the robot's bodies and the goal at
  frame ``k``, from the fixed view's azimuth and :data:`FOLLOW_ELEVATION`, at the distance ``max(FIXED_VIEW distance, FOLLOW_SCALE * e)``
  with ``e`` the largest diagonal of that box over the episode, so that the whole robot and its goal are in
  every frame (a mobile base from its first frame to its last);
* ``fixed``: the fixed-base arm's workspace (:data:`FIXED_VIEW`), whatever the robot does;
* ``wrist``: from the goal link along its tool axis (the depth camera's wrist placement,
  :class:`fabgen.sim.camera.CameraConfig`), at the :data:`WRIST_LOOKAHEAD` point ahead.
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


#: the render's camera placements (module docstring)
VIEWS = ("follow", "fixed", "wrist")
#: the fixed view: the point looked at [m], the distance [m], azimuth and elevation [deg]
FIXED_VIEW = ((0.35, 0.0, 0.35), 2.3, 215.0, -20.0)
#: the follow view's distance per metre of the robot's largest extent, and its elevation [deg] (from above: what
#: stands between the robot and the goal does not hide it)
FOLLOW_SCALE = 1.4
FOLLOW_ELEVATION = -50.0
#: how far ahead of the wrist view's camera the point it looks at is [m]
WRIST_LOOKAHEAD = 0.5
#: the goal's colour (RGBA), its sphere's radius and its path's dots' [m], and the most dots of the path
GOAL_RGBA = (0.1, 0.85, 0.2, 0.9)
GOAL_RADIUS = 0.05
PATH_RADIUS = 0.008
PATH_DOTS = 60


class ViewCamera:
    """The render's camera of ``view`` (module docstring) for the episode ``result`` in ``scene``:
    :meth:`aim` points it at a frame."""

    def __init__(self, scene: Scene, result: EpisodeResult, view: str = "follow") -> None:
        if view not in VIEWS:
            raise ValueError(f"view: expected one of {', '.join(VIEWS)}, got {view!r}")
        self.scene, self.view = scene, view
        self.camera = mujoco.MjvCamera()
        lookat, distance, azimuth, elevation = FIXED_VIEW
        self.camera.lookat[:] = lookat
        self.camera.distance, self.camera.azimuth, self.camera.elevation = distance, azimuth, elevation
        self._bodies = np.array(sorted(set(scene.link_bodies.values())), dtype=int)
        if view == "follow":
            data = mujoco.MjData(scene.model)
            extent = 0.0
            for q, goal in zip(result.q, result.goal):
                data.qpos[:scene.dof] = q
                mujoco.mj_kinematics(scene.model, data)
                low, high = self._box(data, goal)
                extent = max(extent, float(np.linalg.norm(high - low)))
            self.camera.distance = max(distance, FOLLOW_SCALE * extent)
            self.camera.elevation = FOLLOW_ELEVATION
        elif view == "wrist":
            from .camera import CameraConfig

            self._offset = np.asarray(CameraConfig(mode="wrist").offset, dtype=float)
            self._axis = scene.tool_axis if scene.tool_axis is not None else np.array([0.0, 0.0, 1.0])

    def _box(self, data: mujoco.MjData, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The corners of the box around the robot's bodies now and the goal position ``goal[:3]``."""
        p = np.vstack([data.xpos[self._bodies], np.asarray(goal, dtype=float)[:3]])
        return p.min(axis=0), p.max(axis=0)

    def aim(self, data: mujoco.MjData, goal: np.ndarray) -> mujoco.MjvCamera:
        """The camera for the frame ``data`` (after its kinematics) whose goal is ``goal``."""
        cam = self.camera
        if self.view == "follow":
            cam.lookat[:] = sum(self._box(data, goal)) / 2
        elif self.view == "wrist":
            R = data.xmat[self.scene.goal_body].reshape(3, 3)
            forward = R @ self._axis
            forward = forward / np.linalg.norm(forward)
            cam.lookat[:] = data.xpos[self.scene.goal_body] + R @ self._offset + WRIST_LOOKAHEAD * forward
            cam.distance = WRIST_LOOKAHEAD
            cam.azimuth = np.degrees(np.arctan2(forward[1], forward[0]))
            cam.elevation = np.degrees(np.arcsin(np.clip(forward[2], -1.0, 1.0)))
        return cam


def _add_sphere(scene: mujoco.MjvScene, centre: np.ndarray, radius: float) -> None:
    """Append a drawn sphere (no collision: a visual of the render only) to ``scene``, while it has room."""
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], int(mujoco.mjtGeom.mjGEOM_SPHERE), np.full(3, radius),
                        np.asarray(centre, dtype=float), np.eye(3).ravel(), np.asarray(GOAL_RGBA, dtype=np.float32))
    scene.ngeom += 1


def goal_path(result: EpisodeResult) -> np.ndarray:
    """At most :data:`PATH_DOTS` goal positions spread over the episode (one for a goal at rest)."""
    goal = np.asarray(result.goal, dtype=float)[:, :3]
    if np.allclose(goal, goal[0]):
        return goal[:1]
    return goal[np.unique(np.linspace(0, len(goal) - 1, PATH_DOTS).round().astype(int))]


def episode_frames(scene: Scene, result: EpisodeResult, steps, *, width: int = 640, height: int = 480,
                   spheres: bool = True, view: str = "follow") -> list[np.ndarray]:
    """The frames (height, width, 3) uint8 of the episode at the control ``steps``, as :func:`render_episode`
    draws them."""
    model = scene.model
    camera = ViewCamera(scene, result, view)
    data = mujoco.MjData(model)
    renderer = _renderer(model, width, height)
    option = scene_options(spheres)
    dots = goal_path(result)
    frames = []
    moving = np.flatnonzero(scene.obstacle_mocap >= 0)
    for k in steps:
        data.qpos[:scene.dof] = result.q[k]
        data.mocap_pos[scene.obstacle_mocap[moving]] = result.obstacles[k, moving, :3]
        mujoco.mj_kinematics(model, data)
        renderer.update_scene(data, camera=camera.aim(data, result.goal[k]), scene_option=option)
        _add_sphere(renderer.scene, result.goal[k, :3], GOAL_RADIUS)
        for dot in dots:
            _add_sphere(renderer.scene, dot, PATH_RADIUS)
        frames.append(np.asarray(renderer.render()).copy())
    renderer.close()
    return frames


def render_episode(scene: Scene, result: EpisodeResult, path: str | Path, *, every: int = 5, width: int = 640,
                   height: int = 480, spheres: bool = True, view: str = "follow") -> Path:
    """Write the episode as an animated GIF at real-time speed, one frame every ``every`` control steps, with the
    spec's collision spheres drawn when ``spheres``, the goal and its path drawn, from the camera ``view``
    (module docstring)."""
    from PIL import Image

    frames = [Image.fromarray(f) for f in episode_frames(scene, result, range(0, len(result.q), every), width=width,
                                                          height=height, spheres=spheres, view=view)]
    out = Path(path)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 * every * result.dt), loop=0)
    return out
