"""The episode runner with stand-in policies: the loop, the low-level control, failures, contacts, reuse."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from fabgen.sim.control import ControlConfig
from fabgen.sim.episode import Simulator, run_episode, simulator_for
from fabgen.sim.metrics import FAILURE_COST
from fabgen.sim.policy import Policy
from fabgen.sim.scenarios import make_scenario
from fabgen.spec import load_robot_for, load_spec

SPEC = load_spec("panda")
ROBOT = load_robot_for(SPEC)
Q_TARGET = np.array([0.3, 0.4, -0.2, -2.0, 0.1, 2.4, 0.5])


class JointPD:
    """A damped PD in joint space toward a fixed configuration (the planner's stand-in)."""

    spec, dof, max_obstacles, goal_size = SPEC, 7, 10, 6

    def __init__(self, target=Q_TARGET, kp=4.0, kd=4.0):
        self.target, self.kp, self.kd = np.asarray(target, float), kp, kd

    def step(self, q, qdot, goal, obstacles, params):
        return 0, self.kp * (self.target - q) - self.kd * qdot


class Failing(JointPD):
    """Returns NaN, or a non-zero status, from step ``at`` on."""

    def __init__(self, at, status=0):
        super().__init__()
        self.at, self.status, self.calls = at, status, 0

    def step(self, q, qdot, goal, obstacles, params):
        self.calls += 1
        if self.calls > self.at:
            return (self.status, np.zeros(7)) if self.status else (0, np.full(7, np.nan))
        return super().step(q, qdot, goal, obstacles, params)


@pytest.fixture(scope="module")
def ring():
    return make_scenario("ring", ROBOT, 0)


@pytest.fixture(scope="module")
def free(ring):
    """The ring scenario without its obstacles (the stand-in does not avoid them)."""
    return replace(ring, name="free", obstacles=())


@pytest.fixture(scope="module")
def sim(free):
    return Simulator(SPEC, free, robot=ROBOT)


def test_stand_in_is_a_policy():
    assert isinstance(JointPD(), Policy)


def test_loop_shapes_and_determinism(sim):
    a = sim.run(JointPD())
    b = sim.run(JointPD())
    assert a.q.shape == (601, 7) and a.qdot.shape == (601, 7) and a.qddot.shape == (600, 7)
    assert a.ee.shape == (601, 3) and a.spheres.shape == (601, len(SPEC.obstacle_spheres()), 3) and a.t[-1] == pytest.approx(30.0)
    assert a.penetration.shape == a.planner_time.shape == (600,)
    np.testing.assert_array_equal(a.q, b.q)  # data is reset between episodes
    np.testing.assert_array_equal(a.q[0], sim.scenario.start)
    assert a.metrics.steps == 600 and not a.metrics.failed
    np.testing.assert_allclose(a.q[-1], Q_TARGET, atol=1e-3)  # the PD converged
    np.testing.assert_allclose(a.distance, np.linalg.norm(a.ee - sim.scenario.goal, axis=1))


def test_velocity_servo_executes_the_planned_acceleration(sim):
    r = sim.run(JointPD())
    dt = r.dt
    v_cmd = r.qdot[:-1] + dt * r.qddot
    np.testing.assert_allclose(r.qdot[1:], v_cmd, atol=5e-3)             # velocity follows within a period
    np.testing.assert_allclose(r.q[1:], r.q[:-1] + dt * v_cmd, atol=2e-3)  # semi-implicit Euler step


def test_velocity_command_is_clipped_to_the_urdf_limits(free):
    fast = JointPD(kp=400.0, kd=0.0)
    r = Simulator(SPEC, replace(free, duration=1.0), robot=ROBOT).run(fast)
    v_max = ROBOT.full_model.velocityLimit[:7]
    assert np.all(np.abs(r.qdot) <= 1.01 * v_max)  # up to the coupling of the other joints' accelerations
    assert np.any(np.abs(r.qdot) > 0.9 * v_max)


@pytest.mark.parametrize("status, match", [(0, "non-finite planner output at step 5"), (-3, "planner status -3 at step 5")])
def test_policy_failure_ends_the_episode_without_raising(sim, status, match):
    r = sim.run(Failing(5, status))
    m = r.metrics
    assert m.failed and m.failure == match and m.cost == FAILURE_COST and not m.success
    assert m.steps == 5 and r.q.shape == (6, 7) and r.qddot.shape == (5, 7) and r.planner_time.shape == (6,)
    assert r.status == status
    assert not sim.run(JointPD()).metrics.failed  # the simulator is fine afterwards


def test_contacts_with_an_obstacle_are_measured(sim, free):
    clear = sim.run(JointPD())
    k = 40  # an obstacle on the stand-in's path, centred on the hand's position at step 40
    blocked = replace(free, name="blocked", obstacles=((*clear.ee[k], 0.05),))
    r = Simulator(SPEC, blocked, robot=ROBOT).run(JointPD())
    m = r.metrics
    assert m.contact_steps > 0 and m.max_penetration > 0 and np.any(r.penetration > 0)
    assert m.min_clearance < 0 and m.c_clear > 1  # the hand's sphere went through it
    assert clear.metrics.contact_steps == 0 and clear.metrics.max_penetration == 0 and clear.metrics.c_clear == 0


def test_mismatched_policy_is_rejected(sim):
    other = JointPD()
    other.dof = 6
    with pytest.raises(ValueError, match="6 joints"):
        sim.run(other)
    ur5 = JointPD()
    ur5.spec = load_spec("ur5")
    with pytest.raises(ValueError, match="different content"):
        sim.run(ur5)


def test_save_npz(sim, tmp_path):
    r = sim.run(JointPD(), {"B_max": 7.0})
    r.save_npz(tmp_path / "ep.npz")
    z = np.load(tmp_path / "ep.npz")
    np.testing.assert_array_equal(z["q"], r.q)
    assert json.loads(str(z["metrics"]))["cost"] == pytest.approx(r.metrics.cost)
    assert json.loads(str(z["scenario"]))["seed"] == 0
    assert dict(zip(z["param_names"], z["params"]))["B_max"] == 7.0


def test_run_episode_reuses_the_simulator(ring):
    a = simulator_for(SPEC, ring)
    assert simulator_for(SPEC, ring) is a
    assert simulator_for(SPEC, ring, ControlConfig(kv=500.0)) is not a
    r1 = run_episode(JointPD(), "ring", seed=0)
    r2 = run_episode(JointPD(), ring)
    np.testing.assert_array_equal(r1.q, r2.q)
    assert simulator_for(SPEC, ring) is a


def test_control_period_must_be_a_multiple_of_the_physics_step():
    with pytest.raises(ValueError, match="multiple"):
        ControlConfig(dt=0.05, timestep=0.003).substeps
    assert ControlConfig(dt=0.05, timestep=0.005).substeps == 10
