"""Episodes of a mobile manipulator: the compiled boxer_panda planner (differential drive) and its holonomic variant
drive the simulated Boxer and Panda through mobile_reach and mobile_picking; the base follows qdot = J_nh(q) u
without slipping; a fixed-base episode is the plain servo loop, bit for bit."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from _base_motion import base_pose_after

from fabgen.codegen import build_planner
from fabgen.fabric import build_tree
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy, TreePolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for, load_spec

SEEDS = range(10)


def _policy(spec, folder) -> PlannerPolicy:
    return PlannerPolicy(build_planner(spec, out_dir=folder).dir, spec=spec)


@pytest.fixture(scope="module")
def diff_drive(tmp_path_factory):
    spec = load_spec("boxer_panda")
    return _policy(spec, tmp_path_factory.mktemp("boxer_panda")), load_robot_for(spec)


def _episodes(policy, robot, kind: str):
    return [Simulator(policy.spec, make_scenario(kind, robot, seed), robot=robot).run(policy) for seed in SEEDS]


@pytest.fixture(scope="module")
def reach(diff_drive):
    return _episodes(*diff_drive, "mobile_reach")


def _clean(result) -> bool:
    """Reached the goal (the metrics' success) without any MuJoCo contact."""
    return result.metrics.success and result.metrics.contact_steps == 0


def test_mobile_reach_8_of_10_seeds_reach_the_goal_without_contact(reach):
    clean = [_clean(r) for r in reach]
    assert sum(clean) >= 8, [(r.scenario.seed, r.metrics.final_distance, r.metrics.contact_steps) for r in reach]
    for r in reach:
        assert r.u.shape == (len(r.t), 9) and r.qddot.shape == (len(r.t) - 1, 9) and r.q.shape[1] == 10
        assert r.param_names[-3:] == ("m_base_x", "m_base_y", "m_rot") and len(r.params) == 23
        # the clearance leaves the floor out for the base's spheres (they keep 1 cm above it): at the start every
        # sphere is at least 10 cm from every obstacle
        assert r.clearance[0] > 0.1
        start_distance = np.linalg.norm(r.base_pose[0, :2] - np.array(r.scenario.goal[:2]))
        assert 2.9 < start_distance < 4.0
        if _clean(r):   # the base drove most of the way: the arm alone reaches less than 0.86 m
            assert np.linalg.norm(r.base_pose[-1, :2] - r.base_pose[0, :2]) > start_distance - 1.0


def test_the_diff_drive_does_not_slip(reach):
    """The axle's lateral velocity, measured after every physics step, stays at the integrator's precision in every
    episode without contact (a contact pushes the base through its servo, at most 1e-7 m/s measured)."""
    for r in reach:
        assert r.slip.shape == (len(r.t) - 1,) and np.all(r.slip >= 0.0)
        assert r.metrics.max_slip == pytest.approx(r.slip.max())
        if r.metrics.contact_steps == 0:
            assert r.metrics.max_slip < 1e-8


def test_j_nh_u_of_the_planners_state_reproduces_the_simulated_base_motion(reach, diff_drive):
    """Per control period: the velocity the planner sees next, u_{k+1} = (v, omega), is the command u_k + dt udot_k
    (clipped to the base's limits), and integrating J_nh(q) u from the pose q_k over dt lands on q_{k+1}."""
    policy, _ = diff_drive
    base = policy.spec.base
    limit = np.array([base.max_velocity.linear, base.max_velocity.angular])
    for r in [r for r in reach if r.metrics.contact_steps == 0][:3]:
        command = np.clip(r.u[:-1, :2] + r.dt * r.qddot[:, :2], -limit, limit)
        np.testing.assert_allclose(r.u[1:, :2], command, atol=1e-9, rtol=0)
        np.testing.assert_array_equal(r.u[:, 2:], r.qdot[:, 3:])   # the arm's entries: its joint velocities
        predicted = np.array([base_pose_after(r.q[k, :3], r.u[k + 1, :2], base.reference_offset, r.dt, 20)
                              for k in range(len(r.t) - 1)])
        assert np.abs(predicted - r.q[1:, :3]).max() < 1e-9
        moved = np.abs(np.diff(r.q[:, :3], axis=0)).max()
        assert moved > 0.01   # it drove: up to 1 m/s and 1 rad/s, 5 cm and 0.05 rad a period


def test_mobile_picking_tracks_the_moving_product(diff_drive):
    picking = _episodes(*diff_drive, "mobile_picking")
    assert sum(_clean(r) for r in picking) >= 8, [(r.scenario.seed, r.metrics.final_distance) for r in picking]
    for r in picking:
        assert np.ptp(r.goal[:, :2], axis=0).max() > 0.2   # the product travelled 0.4-1 m
    # following the product over the last 5 s: within the tolerance, mostly within a millimetre or two (measured:
    # median 0.07 mm, one seed 4.5 cm behind with the arm stretched)
    lag = [r.distance[-round(5.0 / r.dt):].max() for r in picking if _clean(r)]
    assert np.median(lag) < 0.005 and max(lag) <= picking[0].metrics.tolerance


def test_a_holonomic_base_also_reaches(tmp_path):
    spec = load_spec("boxer_panda_holonomic")
    policy = _policy(spec, tmp_path / "holonomic")
    robot = load_robot_for(spec)
    assert policy.n_velocity == 10
    for seed in (0, 1, 2):
        r = Simulator(spec, make_scenario("mobile_reach", robot, seed), robot=robot).run(policy)
        assert _clean(r), (seed, r.metrics.final_distance, r.metrics.contact_steps)
        assert r.slip is None and r.metrics.max_slip is None
        np.testing.assert_array_equal(r.u, r.qdot)   # the planner's velocity is the joints'
        assert np.linalg.norm(r.base_pose[-1, :2]) > 2.0


def test_tree_and_compiled_planner_drive_the_same_mobile_episode(diff_drive):
    policy, robot = diff_drive
    tree = TreePolicy(build_tree(policy.spec))
    assert tree.n_velocity == policy.n_velocity == 9
    sc = replace(make_scenario("mobile_reach", robot, 1), duration=2.0)
    sim = Simulator(policy.spec, sc, robot=robot)
    a, b = sim.run(policy), sim.run(tree)
    assert a.metrics.steps == b.metrics.steps == 40 and np.linalg.norm(a.q[-1, :2]) > 0.5
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)
    np.testing.assert_allclose(a.u, b.u, atol=1e-8)


def test_a_policy_of_other_velocities_or_another_spec_is_refused(diff_drive):
    policy, robot = diff_drive

    class JointVelocities:   # a stand-in planning in the 10 joint velocities
        spec, dof, max_obstacles, max_planes, max_boxes, goal_size, n_velocity = policy.spec, 10, 10, 1, 2, 6, 10

        def step(self, q, qdot, goal, world, params):
            return 0, np.zeros(10)

    sim = Simulator(policy.spec, replace(make_scenario("mobile_reach", robot, 0), duration=0.5), robot=robot)
    with pytest.raises(ValueError, match=r"policy takes 10 velocities, the scene's robot 9 \(a differential drive's "
                                         r"planner takes u = \(v, omega, qdot_arm\)\)"):
        sim.run(JointVelocities())
    with pytest.raises(ValueError, match="is not the spec planner 'boxer_panda' was built from"):
        PlannerPolicy(policy.planner, spec=load_spec("boxer_panda_holonomic"))


class _PD:
    """A joint-space PD toward a configuration (the planner's stand-in on a fixed base)."""

    def __init__(self, spec, target):
        self.spec, self.dof, self.max_obstacles, self.max_planes, self.max_boxes, self.goal_size = spec, 7, 10, 1, 4, 6
        self.target = np.asarray(target, dtype=float)

    def step(self, q, qdot, goal, world, params):
        return 0, 4.0 * (self.target - q) - 4.0 * qdot


def test_fixed_base_episode_is_the_plain_servo_loop_bit_for_bit():
    """The episode of a fixed-base arm is the loop ctrl = qdot + dt qddot, substeps x mj_step, written out here."""
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    sc = replace(make_scenario("ring", robot, 0), obstacles=(), duration=1.5)
    sim = Simulator(spec, sc, robot=robot)
    policy = _PD(spec, [0.3, 0.4, -0.2, -2.0, 0.1, 2.4, 0.5])
    r = sim.run(policy)
    assert r.u is None and r.slip is None and r.base_pose is None and r.metrics.max_slip is None
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = sc.start
    mujoco.mj_forward(m, d)
    dt, substeps = sim.control.dt, sim.control.substeps
    for k in range(sim.steps):
        assert np.array_equal(r.q[k], d.qpos) and np.array_equal(r.qdot[k], d.qvel)
        _, qddot = policy.step(d.qpos.copy(), d.qvel.copy(), None, None, None)
        assert np.array_equal(r.qddot[k], qddot)
        d.ctrl[:] = d.qvel + dt * qddot
        for _ in range(substeps):
            mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        assert np.array_equal(r.ee[k + 1], d.xpos[sim.scene.goal_body])
    assert np.array_equal(r.q[-1], d.qpos)


def test_a_mobile_episode_saves_its_base_and_plots_its_path(reach, tmp_path):
    from fabgen.sim.plot import plot_episode

    r = reach[0]
    r.save_npz(tmp_path / "episode.npz")
    with np.load(tmp_path / "episode.npz") as f:
        np.testing.assert_array_equal(f["u"], r.u)
        np.testing.assert_array_equal(f["slip"], r.slip)
        assert list(f["param_names"]) == list(r.param_names) and f["params"].shape == (23,)
    assert plot_episode(r, tmp_path / "episode.png").stat().st_size > 10_000
