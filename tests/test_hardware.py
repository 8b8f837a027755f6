"""The hardware-proxy controller: each effect present as documented (latency, seeded noise, torque limits,
friction and damping, the PI controller), goals still reached with the manual parameters, bad settings refused,
and the controller part of a study's objective and of the command lines."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

import _build
from fabgen.cli import main as fabgen_main
from fabgen.sim.control import PANDA_HARDWARE, ControlConfig, ControlError, HardwareModel, JointHardware
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import ROBOT_SETUPS, make_scenario
from fabgen.sim.scene import SceneError, build_scene
from fabgen.spec import load_robot_for, load_spec
from fabgen.tune.cli import default_study_name
from fabgen.tune.objective import EpisodeRecipe, Weights
from fabgen.tune.storage import StudyError
from fabgen.tune.study import StudyConfig, run_study

QUIET = HardwareModel(latency=0, q_noise=0.0, qdot_noise=0.0)   # the PI controller and the joints alone


@pytest.fixture(scope="module")
def policy() -> PlannerPolicy:
    return PlannerPolicy(_build.build("panda", 10).dir)


class Scripted:
    """A policy that commands the velocity ``profile(k)`` whatever it measures (``qddot = (v - qdot) / dt``),
    and records what it was given."""

    def __init__(self, inner: PlannerPolicy, profile, dt: float = 0.05) -> None:
        self.spec, self.dof, self.goal_size = inner.spec, inner.dof, inner.goal_size
        self.max_obstacles, self.max_planes, self.max_boxes = inner.max_obstacles, inner.max_planes, inner.max_boxes
        self.profile, self.dt, self.k, self.seen = profile, dt, 0, []

    def step(self, q, qdot, goal, world, params):
        self.seen.append((q.copy(), qdot.copy()))
        qddot = (self.profile(self.k) - qdot) / self.dt
        self.k += 1
        return 0, qddot


def _wave(k: int) -> np.ndarray:
    """0.3 rad/s sine waves on every joint for 2 s, then rest."""
    return 0.3 * np.sin(2 * np.pi * k / 20 + np.arange(7)) * (k < 40)


def _sim(policy, hardware: HardwareModel, scenario: str = "ring", seed: int = 0, duration: float = 4.0):
    robot = load_robot_for(policy.spec)
    control = ControlConfig(controller="hardware", hardware=hardware)
    return Simulator(policy.spec, make_scenario(scenario, robot, seed, duration), control, robot=robot)


def test_latency_shifts_the_response_by_its_periods(policy):
    runs = {}
    for latency in (0, 1, 2):
        sim = _sim(policy, HardwareModel(latency=latency, q_noise=0.0, qdot_noise=0.0))
        runs[latency] = sim.run(Scripted(policy, _wave))
    q0 = runs[0].q
    assert np.abs(q0 - q0[0]).max() > 0.03   # it moves
    for latency in (1, 2):
        q = runs[latency].q
        np.testing.assert_allclose(q[:latency + 1], q0[:1].repeat(latency + 1, 0), atol=1e-9)   # still until then
        np.testing.assert_allclose(q[latency:], q0[:len(q0) - latency], atol=1e-9)


def test_measurement_noise_has_its_sigma_and_its_seed(policy):
    model = HardwareModel(latency=0, q_noise=2e-4, qdot_noise=3e-3, noise_seed=5)
    sim = _sim(policy, model, duration=15.0)

    def errors(sim) -> tuple[np.ndarray, np.ndarray, list]:
        p = Scripted(policy, _wave)
        r = sim.run(p)
        seen_q = np.array([q for q, _ in p.seen])
        seen_qdot = np.array([qd for _, qd in p.seen])
        return seen_q - r.q[:-1], seen_qdot - r.qdot[:-1], p.seen

    e_q, e_qdot, seen = errors(sim)
    assert e_q.shape == (300, 7)
    assert np.std(e_q) == pytest.approx(2e-4, rel=0.06) and abs(np.mean(e_q)) < 2e-5
    assert np.std(e_qdot) == pytest.approx(3e-3, rel=0.06) and abs(np.mean(e_qdot)) < 3e-4
    # the same episode gets the same noise; another scenario seed or noise seed other noise
    np.testing.assert_array_equal(errors(sim)[0], e_q)
    assert not np.allclose(errors(_sim(policy, model, seed=1, duration=15.0))[0], e_q)
    other = HardwareModel(latency=0, q_noise=2e-4, qdot_noise=3e-3, noise_seed=6)
    assert not np.allclose(errors(_sim(policy, other, duration=15.0))[0], e_q)
    # it is numpy.random.default_rng([noise_seed, scenario seed]): q's noise first, then qdot's
    rng = np.random.default_rng([5, 0])
    np.testing.assert_allclose(e_q, 2e-4 * rng.standard_normal((300, 7)), atol=1e-12)


def test_torque_limits_hold_with_gravity_compensation_inside_them():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec, control=ControlConfig(controller="hardware", hardware=QUIET))
    m, d = scene.model, mujoco.MjData(scene.model)
    effort = np.array([87.0] * 4 + [12.0] * 3)
    np.testing.assert_array_equal(m.jnt_actfrcrange[:7, 1], effort)
    assert m.jnt_actgravcomp[:7].all()
    start = np.array(ROBOT_SETUPS["panda"].start)
    d.qpos[:7], d.act[:] = start, start
    mujoco.mj_forward(m, d)
    d.ctrl[:] = np.tile([2.0, -2.0, 2.0, 2.0, 2.5, -2.5, 2.5], 2)   # far more than the motors can follow
    peak = np.zeros(7)
    for _ in range(200):
        mujoco.mj_step(m, d)
        assert np.all(np.abs(d.qfrc_actuator[:7]) <= effort + 1e-9)
        peak = np.maximum(peak, np.abs(d.qfrc_actuator[:7]))
    assert np.all(peak >= effort - 1e-9)   # every joint reached its limit


def test_the_pi_controller_tracks_and_friction_damping_and_armature_are_the_joints():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    start = np.array(ROBOT_SETUPS["panda"].start)
    zero = JointHardware(PANDA_HARDWARE.stiffness, PANDA_HARDWARE.damping_gain, (0.0,) * 7, (0.0,) * 7,
                         PANDA_HARDWARE.armature)
    moved = {}
    for name, model in (("panda", QUIET), ("frictionless", HardwareModel(0, 0.0, 0.0, joints=zero))):
        scene = build_scene(robot, spec, control=ControlConfig(controller="hardware", hardware=model))
        m, d = scene.model, mujoco.MjData(scene.model)
        joints = model.joints or PANDA_HARDWARE
        np.testing.assert_array_equal(m.dof_frictionloss[:7], joints.friction)
        np.testing.assert_array_equal(m.dof_damping[:7], joints.damping)
        np.testing.assert_array_equal(m.dof_armature[:7], joints.armature)
        servo = [m.actuator(f"servo_{j}").id for j in robot.joint_names]
        integral = [m.actuator(f"integral_{j}").id for j in robot.joint_names]
        np.testing.assert_array_equal(-m.actuator_biasprm[servo, 2], joints.damping_gain)       # D
        np.testing.assert_array_equal(m.actuator_gainprm[integral, 0], joints.stiffness)        # K
        d.qpos[:7], d.act[:] = start, start
        v = np.full(7, 0.05)
        d.ctrl[:] = np.tile(v, 2)
        for _ in range(400):   # 2 s at 0.05 rad/s
            mujoco.mj_step(m, d)
        moved[name] = d.qpos[:7] - start
        np.testing.assert_allclose(d.qvel[:7], v, atol=2e-3)   # the integral part removes the friction's lag
    np.testing.assert_allclose(moved["frictionless"], 0.1, atol=2e-3)
    assert np.all(moved["panda"] < moved["frictionless"] - 1e-5)   # friction holds each joint back


def test_hardware_episodes_reach_the_goal_with_the_manual_parameters(policy):
    robot = load_robot_for(policy.spec)
    control = ControlConfig(controller="hardware")
    ideal = [Simulator(policy.spec, make_scenario("ring", robot, s), robot=robot).run(policy) for s in range(10)]
    hard = [Simulator(policy.spec, make_scenario("ring", robot, s), control, robot=robot).run(policy) for s in range(10)]
    assert sum(r.metrics.success for r in hard) >= 8
    assert all(h.metrics.cost != i.metrics.cost for h, i in zip(hard, ideal))   # another controller, other motion


def test_bad_hardware_settings_are_refused():
    with pytest.raises(ControlError, match="controller: expected one of ideal, hardware, got 'real'"):
        ControlConfig(controller="real")
    with pytest.raises(ControlError, match="hardware.latency"):
        HardwareModel(latency=-1)
    with pytest.raises(ControlError, match="hardware.q_noise"):
        HardwareModel(q_noise=float("nan"))
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    short = JointHardware((1.0,) * 6, (1.0,) * 7, (0.0,) * 7, (0.0,) * 7, (0.0,) * 7)
    with pytest.raises(SceneError, match="hardware.joints.stiffness: 7 finite values"):
        build_scene(robot, spec, control=ControlConfig(controller="hardware", hardware=HardwareModel(joints=short)))
    mobile = load_spec("boxer_panda")
    with pytest.raises(SceneError, match="fixed base"):
        build_scene(load_robot_for(mobile), mobile, control=ControlConfig(controller="hardware"))


def test_another_robot_gets_gains_scaled_by_its_effort_limits():
    spec = load_spec("ur5")
    robot = load_robot_for(spec)
    scene = build_scene(robot, spec, control=ControlConfig(controller="hardware"))
    m = scene.model
    effort = m.jnt_actfrcrange[:robot.dof, 1]
    assert np.all(effort > 0)
    integral = [m.actuator(f"integral_{j}").id for j in robot.joint_names]
    np.testing.assert_allclose(m.actuator_gainprm[integral, 0], 7.0 * effort)
    np.testing.assert_allclose(m.dof_frictionloss[:robot.dof], 0.005 * effort)


def test_the_controller_is_part_of_the_objective(policy, tmp_path):
    planner = str(policy.planner.path)
    hardware = EpisodeRecipe(planner, duration=1.0, controller="hardware")
    described = hardware.describe()["controller"]
    assert described["controller"] == "hardware" and described["latency"] == 1 and described["q_noise"] == 1e-4
    assert "controller" not in EpisodeRecipe(planner, duration=1.0).describe()   # earlier studies resume
    config = StudyConfig(storage=str(tmp_path / "c.journal"), study_name="c", n_trials=2, progress=False)
    assert run_study(config, hardware).complete == 2
    with pytest.raises(StudyError, match="created for another objective.*controller"):
        run_study(StudyConfig(storage=str(tmp_path / "c.journal"), study_name="c", n_trials=3, progress=False),
                  EpisodeRecipe(planner, duration=1.0))
    assert default_study_name("panda", "ring", 0, 1, Weights.paper(), controller="hardware") == \
        "panda-ring-s0-k1-chardware"


def test_the_command_lines_take_the_controller(policy, tmp_path, capsys):
    planner = str(policy.planner.path)
    assert fabgen_main(["sim", planner, "--duration", "2", "--controller", "hardware", "--out", str(tmp_path / "s"),
                        "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["controller"] == "hardware"
    assert fabgen_main(["evaluate", planner, "--seeds", "2", "--duration", "1", "--controller", "hardware",
                        "--quiet", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["controller"] == "hardware" and report["files"]["json"].split("/")[-2].startswith(
        "ring-manual-hardware-n2-")
    assert fabgen_main(["tune", planner, "--duration", "1", "--trials", "2", "--controller", "hardware", "--quiet",
                        "--no-plots", "--json", "--out", str(tmp_path / "t")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["study"] == "panda-ring-s0-k1-chardware"
    assert summary["objective"]["controller"]["controller"] == "hardware"
    assert summary["storage"].endswith("studies.journal")
