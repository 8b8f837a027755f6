"""The simulated depth camera (fabgen/sim/camera.py) and ``observe="camera"``: a capture's points lie on the true
surfaces of the scene and never on the robot, the depth noise grows with the distance squared, captures reach
the policy at the camera's rate and one period late, a field planner reaches the ring's goal from what its
camera sees, and bad configurations are refused naming the field."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

import _build
from fabgen.layout import WorldInputs
from fabgen.scenarios.scenario import ScenarioError, make_scenario
from fabgen.sim.camera import CameraConfig, CameraError, DepthCamera
from fabgen.sim.episode import _robot, _spec_key, run_episode, simulator_for
from fabgen.sim.perception import CloudField, FieldPolicy
from fabgen.sim.policy import PlannerPolicy
from fabgen.spec import load_spec

SPEC = load_spec("panda")


def _sim(name: str = "ring", seed: int = 0, duration: float | None = None, spec=SPEC):
    scenario = make_scenario(name, _robot(spec, _spec_key(spec)), seed, duration, spec=spec)
    sim = simulator_for(spec, scenario)
    sim.reset()
    mujoco.mj_forward(sim.model, sim.data)
    return sim, scenario


def _surface_error(points: np.ndarray, scenario) -> np.ndarray:
    """Each point's distance to the nearest true surface: the scenario's spheres and the floor (z = 0)."""
    spheres = scenario.obstacle_states([0.0])[0]
    spheres = spheres[spheres[:, 3] > 0]
    d = np.abs(np.linalg.norm(points[:, None, :] - spheres[None, :, :3], axis=-1) - spheres[None, :, 3]).min(axis=1)
    return np.minimum(d, np.abs(points[:, 2]))


@pytest.mark.parametrize("mode", ["fixed", "wrist"])
def test_the_points_lie_on_the_world_and_never_on_the_robot(mode):
    sim, scenario = _sim()
    camera = DepthCamera(sim.scene, CameraConfig(mode=mode, depth_noise=0.0, width=160, height=120))
    points = camera.capture(sim.data)
    assert len(points) > 1000
    assert np.percentile(_surface_error(points, scenario), 99) < 2e-3   # the depth buffer's resolution
    # no point on the robot: every one clear of the collision spheres that cover it
    centres = sim.data.site_xpos[sim.scene.sphere_sites]
    assert np.min(np.linalg.norm(points[:, None] - centres[None], axis=-1) - sim.scene.sphere_radii) > 0.0
    sees_spheres = _surface_error(points, scenario) < np.abs(points[:, 2])
    assert sees_spheres.sum() > 50   # the obstacles are in view, not only the floor


def test_the_depth_noise_grows_with_the_distance_squared():
    sim, scenario = _sim()
    exact = DepthCamera(sim.scene, CameraConfig(depth_noise=0.0))
    noisy = DepthCamera(sim.scene, CameraConfig(depth_noise=0.01), seed=3)
    a, b = exact.capture(sim.data), noisy.capture(sim.data)
    assert a.shape == b.shape
    position, _ = exact.pose(sim.data)
    za, zb = np.linalg.norm(a - position, axis=1), np.linalg.norm(b - position, axis=1)
    ratio = (zb - za) / za   # along the ray: relative change = depth error / depth
    z = (a - position) @ exact.pose(sim.data)[1]   # depth along the camera's axis
    err = ratio * z
    for lo, hi in ((0.8, 1.2), (1.6, 2.0)):
        sel = (z > lo) & (z < hi)
        assert sel.sum() > 200
        zc = z[sel].mean()
        assert np.std(err[sel]) == pytest.approx(0.01 * zc ** 2, rel=0.15)
    noisy.reseed(3)
    np.testing.assert_array_equal(noisy.capture(sim.data), b)   # seeded: the same noise again


class _Recorder:
    """A field policy that records what it is given of each step's points (a real planner under it)."""

    def __init__(self, inner: FieldPolicy) -> None:
        self.inner, self.seen = inner, []
        for name in ("spec", "dof", "n_velocity", "goal_size", "max_obstacles", "max_planes", "max_boxes",
                     "sees_points", "slots"):
            setattr(self, name, getattr(inner, name))

    def step(self, q, qdot, goal, world: WorldInputs, params):
        self.seen.append(world.points)
        return self.inner.step(q, qdot, goal, world, params)


def _field_dir():
    return _build.build(_build.spec_file("panda", "panda_field", distance_field=True)).dir


@pytest.mark.parametrize("latency", [0, 1])
def test_captures_arrive_at_the_camera_rate_and_latency(latency):
    policy = _Recorder(FieldPolicy(_field_dir(), CloudField(resolution=0.05)))
    sim, scenario = _sim(duration=1.0, spec=policy.spec)   # 20 control periods of 0.05 s
    sim.run(policy, observe="camera", camera=CameraConfig(rate=10.0, latency=latency, width=64, height=48))
    seen = policy.seen
    assert len(seen) == 20
    clouds = [id(s) for s in seen if s is not None]
    # a capture every other period (10 Hz at 20 Hz), reaching the policy `latency` captures later
    assert sum(s is None for s in seen) == 2 * latency
    assert len(set(clouds)) == 10 - latency
    first = next(i for i, s in enumerate(seen) if s is not None)
    assert first == 2 * latency and seen[first + 1] is seen[first]


def test_observe_camera_needs_a_policy_that_plans_against_points():
    sim, _ = _sim(duration=1.0)
    with pytest.raises(ScenarioError, match="observe camera: PlannerPolicy does not plan against a camera's points"):
        sim.run(PlannerPolicy(_build.build("panda").dir), observe="camera")
    with pytest.raises(ScenarioError, match="camera: given with observe 'state'"):
        sim.run(PlannerPolicy(_build.build("panda").dir), camera=CameraConfig())


def test_a_field_planner_reaches_the_ring_goal_from_what_its_camera_sees():
    build_dir = _field_dir()
    for seed in (0, 2):
        source = CloudField()
        policy = FieldPolicy(build_dir, source)
        scenario = make_scenario("ring", _robot(policy.spec, _spec_key(policy.spec)), seed, 8.0, spec=policy.spec)
        m = run_episode(policy, scenario, observe="camera", camera=CameraConfig(width=120, height=90)).metrics
        assert m.success and m.contact_steps == 0, (seed, m)
        assert source.builds == 119   # a field per delivered capture: 15 Hz over 8 s, one period late


def test_bad_camera_configurations_name_the_field():
    with pytest.raises(CameraError, match="camera: expected one of fixed, wrist, got 'head'"):
        CameraConfig(mode="head")
    with pytest.raises(CameraError, match="camera width: expected an integer >= 8"):
        CameraConfig(width=4)
    with pytest.raises(CameraError, match="camera rate"):
        CameraConfig(rate=0.0)
    with pytest.raises(CameraError, match="camera depth_noise: must be >= 0"):
        CameraConfig(depth_noise=-1.0)
    with pytest.raises(CameraError, match="camera target: must differ from its position"):
        CameraConfig(target=CameraConfig().position)
    with pytest.raises(CameraError, match="more than"):
        dataclasses.replace(CameraConfig(), width=4000, height=4000)
