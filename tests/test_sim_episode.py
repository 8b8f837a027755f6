"""The episode runner with stand-in policies: the loop, the low-level control, failures, contacts, reuse, and the
dynamic world: mocap obstacles following their motion, the world the policy sees (true state or position
estimates), slot checks, moving goals."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from fabgen.layout import WorldInputs
from fabgen.sim.control import ControlConfig
from fabgen.sim.episode import Simulator, position_estimates, run_episode, simulator_for
from fabgen.sim.metrics import CONTACT_FAILURE_FRACTION, FAILURE_COST
from fabgen.scenarios.motions import BackAndForth, Circular, Linear, Smooth
from fabgen.sim.policy import Policy
from fabgen.scenarios.scenario import ScenarioError, make_scenario
from fabgen.spec import load_robot_for, load_spec

SPEC = load_spec("panda")
ROBOT = load_robot_for(SPEC)
Q_TARGET = np.array([0.3, 0.4, -0.2, -2.0, 0.1, 2.4, 0.5])


class JointPD:
    """A damped PD in joint space toward a fixed configuration (the planner's stand-in)."""

    spec, dof, max_obstacles, max_planes, max_boxes, goal_size = SPEC, 7, 10, 1, 4, 6

    def __init__(self, target=Q_TARGET, kp=4.0, kd=4.0):
        self.target, self.kp, self.kd = np.asarray(target, float), kp, kd

    def step(self, q, qdot, goal, world, params):
        return 0, self.kp * (self.target - q) - self.kd * qdot


class Failing(JointPD):
    """Returns NaN, or a non-zero status, from step ``at`` on."""

    def __init__(self, at, status=0):
        super().__init__()
        self.at, self.status, self.calls = at, status, 0

    def step(self, q, qdot, goal, world, params):
        self.calls += 1
        if self.calls > self.at:
            return (self.status, np.zeros(7)) if self.status else (0, np.full(7, np.nan))
        return super().step(q, qdot, goal, world, params)


class Spy(JointPD):
    """Holds the start pose and records, at every step, what it was given and where MuJoCo has the obstacles."""

    def __init__(self, sim):
        super().__init__(target=sim.scenario.start, kp=25.0, kd=10.0)
        self.sim, self.goals, self.worlds, self.mujoco = sim, [], [], []

    def step(self, q, qdot, goal, world, params):
        self.goals.append(goal.copy())
        self.worlds.append(world)
        self.mujoco.append(self.sim.data.geom_xpos[self.sim.scene.obstacle_geoms].copy())
        return super().step(q, qdot, goal, world, params)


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


def test_an_episode_in_contact_for_too_long_fails_by_its_time_in_contact(sim, free):
    """A start inside a 2 m sphere is in contact every physics step: the episode fails with the failure cost at
    the control period whose physics steps pass CONTACT_FAILURE_FRACTION of the episode's, whatever the robot's
    velocities (here the stand-in holds its pose); a brief contact (the sweep below) does not fail."""
    engulfed = replace(free, name="engulfed", duration=2.0, obstacles=((*sim.run(JointPD()).ee[0], 2.0),))
    s = Simulator(SPEC, engulfed, robot=ROBOT)
    hold = JointPD(target=engulfed.start, kp=25.0, kd=10.0)
    r = s.run(hold)
    m = r.metrics
    total = s.steps * s.control.substeps
    limit = int(CONTACT_FAILURE_FRACTION * total)
    k = limit // s.control.substeps + 1   # the first period whose physics steps pass the limit (all in contact)
    assert m.failed and not m.success and m.cost == FAILURE_COST
    assert m.failure == (f"in contact for {k * s.control.substeps} of the episode's {total} physics steps by step "
                         f"{k} (more than {CONTACT_FAILURE_FRACTION:.0%})")
    assert m.steps == k < s.steps and m.contact_steps == k * s.control.substeps
    assert r.q.shape == (k + 1, 7) and r.qddot.shape == (k, 7) and r.planner_time.shape == (k,)
    assert np.all(np.isfinite(r.planner_time)) and np.all(r.planner_time > 0)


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


MOVING = (Linear((0.0, 0.3, 0.0)), Circular((0.5, 0.0, 0.5), (0.0, 0.0, 1.0), 1.2), None,
          BackAndForth((0.0, 0.0, 1.0), 0.1, 1.5))
MOVING_OBSTACLES = ((0.3, -0.6, 0.3, 0.05), (0.7, 0.0, 0.5, 0.05), (0.6, 0.5, 0.2, 0.05), (0.2, 0.5, 0.5, 0.05))
START = np.array([0.4, 0.1, 0.5])


@pytest.fixture(scope="module")
def moving_sim(free):
    sc = replace(free, name="moving", obstacles=MOVING_OBSTACLES, motions=MOVING, duration=3.0)
    return Simulator(SPEC, sc, robot=ROBOT)


def test_mocap_obstacles_follow_their_motion_in_mujoco(moving_sim):
    spy = Spy(moving_sim)
    r = moving_sim.run(spy)
    t = r.t[:-1]
    for i, (o, m) in enumerate(zip(MOVING_OBSTACLES, MOVING)):
        truth = np.tile(o[:3], (len(t), 1)) if m is None else m.state(o[:3], t)[0]
        np.testing.assert_allclose(np.array(spy.mujoco)[:, i], truth, atol=1e-12)   # MuJoCo's geom at t_k
        np.testing.assert_allclose(r.obstacles[:-1, i, :3], truth, atol=1e-12)     # what the clearance used
    end = MOVING[0].state(MOVING_OBSTACLES[0][:3], [3.0])[0][0]
    np.testing.assert_allclose(moving_sim.data.geom_xpos[moving_sim.scene.obstacle_geoms[0]], end, atol=1e-12)
    # the mocap body moves every physics step, not only every control period
    h = moving_sim.control.timestep
    np.testing.assert_allclose(moving_sim.mocap_trajectory[7, 0],
                               MOVING[0].state(MOVING_OBSTACLES[0][:3], [7 * h])[0][0])


def test_the_policy_sees_the_true_state_of_the_world(moving_sim):
    spy = Spy(moving_sim)
    moving_sim.run(spy)
    rows = np.array([w.obstacles for w in spy.worlds])
    t = moving_sim.control.dt * np.arange(len(rows))
    for i, (o, m) in enumerate(zip(MOVING_OBSTACLES, MOVING)):
        p, v, a = (np.tile(o[:3], (len(t), 1)), np.zeros((len(t), 3)), np.zeros((len(t), 3))) if m is None \
            else m.state(o[:3], t)
        np.testing.assert_array_equal(rows[:, i, :3], p)
        np.testing.assert_array_equal(rows[:, i, 3], o[3])
        np.testing.assert_array_equal(rows[:, i, 4:7], v)
        np.testing.assert_array_equal(rows[:, i, 7:10], a)
    assert all(isinstance(w, WorldInputs) for w in spy.worlds)
    np.testing.assert_array_equal(spy.worlds[5].goal_velocity, 0.0)


def test_observe_position_gives_backward_difference_estimates(moving_sim):
    spy = Spy(moving_sim)
    moving_sim.run(spy, observe="position")
    rows = np.array([w.obstacles for w in spy.worlds])
    dt = moving_sim.control.dt
    np.testing.assert_array_equal(rows[0, :, 4:], 0.0)                      # no history at the first step
    np.testing.assert_allclose(rows[1:, :, 4:7], (rows[1:, :, :3] - rows[:-1, :, :3]) / dt, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(rows[1, :, 7:10], 0.0)
    second = (rows[2:, :, :3] - 2 * rows[1:-1, :, :3] + rows[:-2, :, :3]) / dt ** 2
    np.testing.assert_allclose(rows[2:, :, 7:10], second, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rows[1:, 0, 4:7], [[0.0, 0.3, 0.0]] * (len(rows) - 1), atol=1e-12)   # exact: linear
    np.testing.assert_array_equal(rows[:, 2, 4:], 0.0)                      # an obstacle at rest stays at rest
    with pytest.raises(ScenarioError, match="observe: expected one of state, position, static, camera, got 'lidar'"):
        moving_sim.run(spy, observe="lidar")


def test_observe_static_gives_the_true_positions_at_rest(moving_sim):
    """``observe="static"``: each period's true positions with zero velocity and acceleration (the static-world
    planner's view), the goal at rest."""
    truth, static = Spy(moving_sim), Spy(moving_sim)
    moving_sim.run(truth)
    moving_sim.run(static, observe="static")
    a, b = (np.array([w.obstacles for w in spy.worlds]) for spy in (truth, static))
    np.testing.assert_array_equal(b[:, :, :4], a[:, :, :4])
    np.testing.assert_array_equal(b[:, :, 4:], 0.0)
    assert np.abs(a[:, :, 4:]).max() > 0.1      # the true world moves
    assert all(not w.goal_velocity.any() and not w.goal_acceleration.any() for w in static.worlds)


@pytest.mark.parametrize("motion", [MOVING[1], MOVING[3], Smooth(2, (0.1, 0.2, 0.1), 0.3)], ids=lambda m: m.kind)
def test_position_estimates_converge_to_the_truth(motion):
    """Backward differences lag the truth by half a period (velocity) and a period (acceleration): errors O(dt)."""
    errors = []
    for dt in (0.02, 0.01, 0.005):
        t = np.arange(0.0, 4.0 + dt / 2, dt)
        p, v, a = motion.state(START, t)
        v_est, a_est = position_estimates(p, dt)
        late = t >= 1.0
        errors.append((np.abs(v_est - v)[late].max(), np.abs(a_est - a)[late].max()))
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    np.testing.assert_allclose(ratios, 2.0, rtol=0.1)      # halving dt halves both errors
    peak = np.abs(motion.state(START, np.linspace(0, 4, 100))[1]).max()
    assert errors[-1, 0] < 0.02 * peak                     # 2 % of the peak speed at dt = 5 ms


def test_a_moving_obstacle_sweeping_through_the_resting_hand_is_a_contact(free):
    sim = Simulator(SPEC, replace(free, duration=3.0), robot=ROBOT)
    spy = Spy(sim)
    hand = sim.run(spy).ee[0]
    sweep = replace(free, name="sweep", duration=3.0, obstacles=((hand[0], hand[1] - 0.5, hand[2], 0.05),),
                    motions=(Linear((0.0, 0.5, 0.0)),))   # through the hand at t = 1 s
    swept = Simulator(SPEC, sweep, robot=ROBOT)
    r = swept.run(Spy(swept))
    hit = np.flatnonzero(r.penetration > 0) * r.dt
    assert r.metrics.contact_steps > 0 and 0.5 < hit.min() < 1.0 < hit.max() < 1.6
    assert not r.metrics.failed and r.metrics.steps == swept.steps   # a brief contact is no failure
    assert r.metrics.min_clearance < 0 and r.clearance[0] > 0.2 and r.clearance[-1] > 0.5


def test_more_objects_than_the_policys_slots_is_an_error_naming_the_spec_field(free):
    sim = Simulator(SPEC, make_scenario("table", ROBOT, 0), robot=ROBOT)
    few = JointPD()
    few.max_planes = 0
    with pytest.raises(ScenarioError, match=r"scenario table has 1 planes, planner 'panda' has 0 planes slots; "
                                            r"rebuild it with max_planes: 1 \(or more\) in the spec"):
        sim.run(few)
    few.max_planes, few.max_obstacles = 1, 9
    with pytest.raises(ScenarioError, match=r"max_obstacles: 10"):
        sim.run(few)


def test_a_planner_without_obstacle_leaves_gets_an_empty_world():
    blind_spec = replace(SPEC, leaves={**SPEC.leaves, "obstacles": False})
    sim = Simulator(blind_spec, make_scenario("table", ROBOT, 0), robot=ROBOT)
    spy = Spy(sim)
    spy.spec, spy.max_obstacles, spy.max_planes, spy.max_boxes = blind_spec, 0, 0, 0
    r = sim.run(spy)
    assert r.metrics.steps == 600
    w = spy.worlds[0]
    assert w.obstacles.shape == (0, 10) and w.planes.shape == (0, 4) and w.boxes.shape == (0, 7)
    assert np.isfinite(r.metrics.min_clearance)   # the simulation still has the world


def test_a_moving_goal_is_given_each_step_and_tracked():
    sc = replace(make_scenario("tracking", ROBOT, 3), duration=4.0)
    sim = Simulator(SPEC, sc, robot=ROBOT)
    spy = Spy(sim)
    r = sim.run(spy)
    p, v, a = sc.goal_path.state(sc.goal, r.t)
    np.testing.assert_allclose(np.array(spy.goals)[:, :3], p[:-1], atol=1e-15)
    np.testing.assert_allclose(np.array(spy.goals)[:, 3:], np.tile(sc.direction, (len(r.t) - 1, 1)))
    np.testing.assert_allclose(np.array([w.goal_velocity for w in spy.worlds]), v[:-1], atol=1e-15)
    np.testing.assert_allclose(np.array([w.goal_acceleration for w in spy.worlds]), a[:-1], atol=1e-15)
    np.testing.assert_allclose(r.goal, p)
    np.testing.assert_allclose(r.distance, np.linalg.norm(r.ee - p, axis=1))
    assert r.metrics.tracking_lag == pytest.approx(r.distance[40:].mean())
    assert r.metrics.final_distance == pytest.approx(r.distance[-1])
