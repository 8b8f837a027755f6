"""A simulated depth camera: MuJoCo renders depth (and which geom each pixel shows) offscreen, and the pixels
that see the world, not the robot, become a point cloud in the world frame (the planner's base frame; for a
mobile base the frame its x, y and yaw are measured in).

**Placement** (:class:`CameraConfig`): ``fixed``, a camera at ``position`` looking at ``target`` (by default above
and behind a fixed arm's base, as a robot's head camera: it sees the sides of the objects that face the arm;
from in front of the arm the arm meets surfaces hidden behind the objects' visible ones); ``wrist``, a
camera on the spec's goal link, ``offset`` from the link's origin in its frame, looking along the link's tool axis
(its z axis without an orientation goal). Both are MuJoCo free cameras set per capture, so the scene's model is
not changed.

**Pixels to points.** A depth image holds, per pixel, the distance along the camera's forward axis to the nearest
surface (MuJoCo's linearised depth, in metres). With the OpenGL camera of the render (position ``c``: the middle of
the scene's two eye cameras, which a mono render uses; forward
``f``, up ``u``, right ``r = f x u``) and its frustum (half-height ``top`` and half-width at distance ``near``), the
pixel ``(i, j)`` (row ``i`` from the top, column ``j``) at depth ``z`` is::

    p = c + z (f + x r + y u),   x = (2 (j + 0.5) / W - 1) * half_width / near,   y = (1 - 2 (i + 0.5) / H) * top / near

Pixels that show nothing (the far plane) or a robot geom (geom group :data:`~fabgen.sim.scene.ROBOT_GROUP`, from
the segmentation render: a robot filters itself out of its camera, as a real one does by its model) are dropped;
the drawn collision spheres are hidden. The robot still occludes what is behind it.

**Noise** (``depth_noise``): each pixel's depth gets Gaussian noise of standard deviation ``depth_noise * z^2``
(a structured-light or stereo sensor's error grows with the square of the distance; ``depth_noise`` is the
deviation at 1 m), from the camera's own seeded generator.

**Timing**: a capture every ``1 / rate`` seconds of simulated time (15 Hz by default); with ``latency`` periods
of latency a capture reaches the planner that many periods later (one by default), and before the first one
arrives the planner sees no field.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..validation import number
from .scene import ROBOT_GROUP, SPHERE_GROUP, Scene

#: camera placements (module docstring)
CAMERA_MODES = ("fixed", "wrist")
#: the most pixels of one image (1280 x 960: the scene's offscreen buffer)
MAX_PIXELS = 1280 * 960


class CameraError(ValueError):
    """A camera configuration that cannot be used; the message names the field."""


@dataclass(frozen=True)
class CameraConfig:
    """A depth camera (module docstring).

    Attributes:
        mode: ``fixed`` or ``wrist``.
        position, target: a fixed camera's position and the point it looks at [m], world frame.
        offset: a wrist camera's position in the goal link's frame [m].
        width, height: the image's pixels; ``fovy``: vertical field of view [deg].
        rate: captures per second [Hz]; ``latency``: camera periods before a capture reaches the planner.
        depth_noise: the depth's standard deviation at 1 m [m] (it grows with the distance squared).
        near, far: depths [m] outside which a pixel sees nothing.
    """

    mode: str = "fixed"
    position: tuple[float, float, float] = (-0.4, 0.0, 1.6)
    target: tuple[float, float, float] = (0.5, 0.0, 0.3)
    offset: tuple[float, float, float] = (0.0, 0.0, -0.05)
    width: int = 160
    height: int = 120
    fovy: float = 60.0
    rate: float = 15.0
    latency: int = 1
    depth_noise: float = 0.002
    near: float = 0.05
    far: float = 4.0

    def __post_init__(self) -> None:
        if self.mode not in CAMERA_MODES:
            raise CameraError(f"camera: expected one of {', '.join(CAMERA_MODES)}, got {self.mode!r}")
        for name in ("width", "height", "latency"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name == "latency" else 8):
                raise CameraError(f"camera {name}: expected an integer >= {0 if name == 'latency' else 8}, got {v!r}")
        if self.width * self.height > MAX_PIXELS:
            raise CameraError(f"camera: {self.width} x {self.height} pixels, more than {MAX_PIXELS}")
        for name in ("fovy", "rate", "near", "far"):
            number(getattr(self, name), f"camera {name}", positive=True, error=CameraError)
        if not self.fovy < 170:
            raise CameraError(f"camera fovy: must be below 170 degrees, got {self.fovy}")
        if not self.near < self.far:
            raise CameraError(f"camera near ({self.near}) must be below far ({self.far})")
        number(self.depth_noise, "camera depth_noise", error=CameraError)
        if self.depth_noise < 0:
            raise CameraError(f"camera depth_noise: must be >= 0, got {self.depth_noise}")
        if self.mode != "wrist" and np.linalg.norm(np.subtract(self.target, self.position)) < 1e-6:
            raise CameraError("camera target: must differ from its position")


class DepthCamera:
    """The camera of ``config`` in ``scene`` (module docstring): :meth:`capture` renders the scene's current state
    (an ``MjData`` with up-to-date kinematics) into a point cloud. Raises
    :class:`~fabgen.sim.render.RenderUnavailable` where no offscreen OpenGL backend is available."""

    def __init__(self, scene: Scene, config: CameraConfig = CameraConfig(), seed: int = 0) -> None:
        from .render import _renderer

        self.scene, self.config = scene, config
        model = scene.model
        self._depth = _renderer(model, config.width, config.height)
        self._depth.enable_depth_rendering()
        self._segment = _renderer(model, config.width, config.height)
        self._segment.enable_segmentation_rendering()
        self._option = mujoco.MjvOption()
        self._option.geomgroup[SPHERE_GROUP] = 0
        self._robot_geom = np.asarray(model.geom_group) == ROBOT_GROUP
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._rng = np.random.default_rng(seed)
        model.vis.global_.fovy = config.fovy
        model.vis.map.znear = config.near / model.stat.extent
        model.vis.map.zfar = config.far / model.stat.extent
        self._tool_axis = scene.tool_axis if scene.tool_axis is not None else np.array([0.0, 0.0, 1.0])

    def reseed(self, seed: int) -> None:
        """Restart the depth noise's generator from ``seed`` (an episode's noise is its scenario seed's)."""
        self._rng = np.random.default_rng(seed)

    def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The camera's position and unit viewing direction now."""
        c = self.config
        if c.mode == "wrist":
            R = data.xmat[self.scene.goal_body].reshape(3, 3)
            position = data.xpos[self.scene.goal_body] + R @ np.asarray(c.offset, dtype=float)
            forward = R @ self._tool_axis
        else:
            position, forward = np.array(c.position, dtype=float), np.subtract(c.target, c.position)
        return position, forward / np.linalg.norm(forward)

    def _aim(self, data: mujoco.MjData) -> None:
        position, forward = self.pose(data)
        cam = self._camera
        cam.lookat[:] = position + forward
        cam.distance = 1.0
        cam.azimuth = np.degrees(np.arctan2(forward[1], forward[0]))
        cam.elevation = np.degrees(np.arcsin(np.clip(forward[2], -1.0, 1.0)))

    def capture(self, data: mujoco.MjData) -> np.ndarray:
        """``(n, 3)``: the points the camera sees now, world frame, its own robot left out (module docstring)."""
        self._aim(data)
        self._depth.update_scene(data, self._camera, self._option)
        depth = self._depth.render().astype(float)
        self._segment.update_scene(data, self._camera, self._option)
        seg = self._segment.render()
        gl = self._depth.scene.camera[0]
        c = self.config
        shows_geom = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & (seg[..., 0] >= 0)
        keep = shows_geom & (depth > c.near) & (depth < c.far)
        keep[shows_geom] &= ~self._robot_geom[seg[..., 0][shows_geom]]
        rows, cols = np.nonzero(keep)
        z = depth[rows, cols]
        if c.depth_noise > 0:
            z = z + c.depth_noise * z ** 2 * self._rng.standard_normal(z.shape)
        near = gl.frustum_near
        half_w = gl.frustum_top * c.width / c.height   # the vertical field of view, widened by the aspect
        x = (2.0 * (cols + 0.5) / c.width - 1.0) * half_w / near
        y = (1.0 - 2.0 * (rows + 0.5) / c.height) * gl.frustum_top / near
        forward, up = np.asarray(gl.forward, dtype=float), np.asarray(gl.up, dtype=float)
        right = np.cross(forward, up)
        # a mono render is from the middle of the scene's two eye cameras (half the ipd to either side)
        position = 0.5 * (np.asarray(gl.pos, dtype=float) + np.asarray(self._depth.scene.camera[1].pos, dtype=float))
        return position + z[:, None] * (forward + x[:, None] * right + y[:, None] * up)

    def close(self) -> None:
        self._depth.close()
        self._segment.close()
