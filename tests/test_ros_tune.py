"""fabgen tune --backend ros over real processes and DDS: the bridge (fabgen ros), a simulated robot that is always
there (fabgen ros-sim --serve) and the tuner, each a process on loopback with its own ROS_DOMAIN_ID. The manual
trial through ROS costs what the same episode costs in process; a robot that dies fails its trials, which are
never counted; the simulation's options are refused."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import optuna
import pytest

import _build
from fabgen.ros.tuning import RESET_TOLERANCE
from _ros import claim_domain, ros_env, start_fabgen as _start, stop as _stop

pytest.importorskip("rclpy", reason="the ROS 2 wheels (pip install 'fabgen[ros]') run these tests")

DURATION = "6"
#: seconds the planner has to bring the robot back before a trial (then the served robot is reset): a trial's
#: random parameters may leave the arm where the manual planner does not settle in any time (it circles the pose)
RETURN_TIMEOUT = 10.0


@pytest.fixture
def robot(tmp_path):
    """The bridge and the served simulated Panda on the ring's world; yields (domain, planner folder, processes)."""
    build = _build.build("panda", 10)
    with claim_domain() as domain:
        yield from _robot(build, domain, tmp_path)


def _robot(build, domain: int, tmp_path):
    bridge = _start(["ros", str(build.dir), "--ros-args", "-p", "command_horizon:=0.05", "-p", "state_timeout:=2.0",
                     "-p", "marker_rate:=0.0"], domain, tmp_path / "bridge.log")
    sim = _start(["ros-sim", str(build.dir), "--scenario", "ring", "--serve"], domain, tmp_path / "sim.log")
    try:
        yield domain, build.dir, bridge, sim
    finally:
        for p in (sim, bridge):
            _stop(p)


def _tune(domain: int, planner_dir, tmp_path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fabgen.cli", "tune", str(planner_dir), "--backend", "ros",
                           "--scenario", "ring", "--duration", DURATION, "--storage", str(tmp_path / "s.journal"),
                           "--out", str(tmp_path / "out"), "--no-plots", "--json", *args], env=ros_env(domain),
                          capture_output=True, text=True, timeout=timeout)


def _trials(tmp_path) -> list[optuna.trial.FrozenTrial]:
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(tmp_path / "s.journal")))
    names = optuna.get_all_study_names(storage)
    return optuna.load_study(study_name=names[0], storage=storage).trials if names else []


def test_tuning_through_ros_costs_what_the_episode_costs(robot, tmp_path):
    from fabgen.scenarios.scenario import make_scenario
    from fabgen.sim.episode import simulator_for
    from fabgen.sim.policy import PlannerPolicy
    from fabgen.spec import load_robot_for

    domain, planner_dir, bridge, sim = robot
    p = _tune(domain, planner_dir, tmp_path, "--trials", "3", "--return-timeout", str(RETURN_TIMEOUT))
    assert p.returncode == 0, p.stderr + (tmp_path / "bridge.log").read_text()
    summary = json.loads(p.stdout)
    assert summary["objective"]["kind"] == "ros" and summary["study"].endswith("-ros")
    assert summary["validation"]["skipped"].startswith("--backend ros")
    trials = _trials(tmp_path)
    assert [t.state for t in trials] == [optuna.trial.TrialState.COMPLETE] * 3, \
        [t.user_attrs.get("error") for t in trials]
    policy = PlannerPolicy(planner_dir)
    scenario = make_scenario("ring", load_robot_for(policy.spec), 0, float(DURATION), spec=policy.spec)
    local = simulator_for(policy.spec, scenario).run(policy).metrics
    manual = trials[0]
    # the manual trial starts at the start configuration, moving as the return's last commands left it (at the
    # start pose: nearly at rest, not exactly), so the episode is the in-process one to a small difference
    assert manual.user_attrs["metrics"]["start_error"] < 1e-9
    assert manual.value == pytest.approx(local.cost, rel=0.02)
    assert manual.user_attrs["metrics"]["success"] == float(local.success)
    for t in trials[1:]:
        m = t.user_attrs["metrics"]
        if m["reset"]:   # the planner did not settle at the start pose in time: the simulated robot was put back
            assert m["start_error"] <= RESET_TOLERANCE and m["return_s"] >= RETURN_TIMEOUT
        else:   # back at the start pose by the planner: the goal link is; the joints may drift (the arm's null space)
            assert m["start_error"] > 0 and m["return_s"] < RETURN_TIMEOUT


def test_a_robot_that_dies_fails_its_trials_and_none_is_counted(robot, tmp_path):
    domain, planner_dir, bridge, sim = robot
    tuner = subprocess.Popen([sys.executable, "-m", "fabgen.cli", "tune", str(planner_dir), "--backend", "ros",
                              "--scenario", "ring", "--duration", DURATION, "--storage", str(tmp_path / "s.journal"),
                              "--out", str(tmp_path / "out"), "--no-plots", "--json", "--trials", "40",
                              "--robot-timeout", "3"], env=ros_env(domain), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:   # the first trial done: the robot answers
            if (tmp_path / "s.journal").exists() and any(t.state == optuna.trial.TrialState.COMPLETE
                                                         for t in _trials(tmp_path)):
                break
            time.sleep(0.5)
        sim.kill()   # the robot dies mid-study
        out, err = tuner.communicate(timeout=240)
    finally:
        if tuner.poll() is None:
            tuner.kill()
    trials = _trials(tmp_path)
    complete = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    failed = [t for t in trials if t.state == optuna.trial.TrialState.FAIL]
    assert 1 <= len(complete) < 40 and failed, (out, err)
    assert all("RobotError" in t.user_attrs["error"] for t in failed), [t.user_attrs.get("error") for t in failed]
    assert any("robot is lost" in t.user_attrs["error"] for t in failed)
    assert tuner.returncode != 0   # the run stops on the failure streak: nothing failed is counted as done


def test_a_simulated_robot_the_planner_cannot_bring_back_in_time_is_reset(robot, tmp_path):
    domain, planner_dir, bridge, sim = robot
    p = _tune(domain, planner_dir, tmp_path, "--trials", "2", "--return-timeout", "0.01")
    assert p.returncode == 0, p.stderr
    manual, second = _trials(tmp_path)
    assert manual.user_attrs["metrics"]["reset"] == 0.0   # already at the start: nothing to bring back
    assert second.user_attrs["metrics"]["reset"] == 1.0   # 10 ms are too few: put back at the start, at rest
    assert second.user_attrs["metrics"]["start_error"] <= 1e-3


@pytest.mark.parametrize("option", [["--jobs", "2"], ["--episodes", "3"], ["--controller", "hardware"],
                                    ["--pruner", "median"], ["--robot-timeout", "0"], ["--return-timeout", "-1"]])
def test_the_simulations_options_are_refused_with_the_reason(option, tmp_path):
    build = _build.build("panda", 10)
    p = subprocess.run([sys.executable, "-m", "fabgen.cli", "tune", str(build.dir), "--backend", "ros",
                        "--storage", str(tmp_path / "s.journal"), "--out", str(tmp_path / "out"), *option],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert option[0] in p.stderr, p.stderr
