"""Bad input through the real command line: exit status 2, one error line naming the field or the path, and
no traceback. Each case runs ``python -m fabgen.cli`` in a subprocess; cases that only vary the value are
checked on the function the command calls, with one command-line case showing the error reaches the user."""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import _build
import pytest
import yaml

from fabgen.robot import available_robots
from fabgen.scenarios.durations import MAX_DURATION
from fabgen.scenarios.scenario import ScenarioError, make_scenario, scenario_from_dict
from fabgen.spec import MAX_OBSTACLES, SPECS_DIR, load_robot_for, load_spec

REPO = Path(__file__).resolve().parents[1]
PANDA = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
NOBODY = 65534


def _fabgen(*args: str, cwd: Path | None = None, user: int | None = None,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``fabgen ARGS`` in a fresh interpreter (as ``user`` through setpriv when given)."""
    cmd = [sys.executable, "-m", "fabgen.cli", *map(str, args)]
    if user is not None:
        cmd = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups", *cmd]
    full_env = {**os.environ, "PYTHONPATH": str(REPO), **(env or {})}
    return subprocess.run(cmd, cwd=cwd or REPO, env=full_env, capture_output=True, text=True, timeout=300)


def _refused(proc: subprocess.CompletedProcess, *needles: str) -> str:
    """Assert a clean refusal: status 2, no traceback, exactly one error line holding every needle."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if ": error: " in line]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def _spec_file(tmp_path: Path, data: dict, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _arm(tmp_path: Path, mutate=None, text: str | None = None) -> Path:
    """A spec whose robot is a copy of the ur5 URDF next to it (``mutate(root)`` edits the XML, or ``text``
    replaces the file)."""
    urdf = tmp_path / "arm.urdf"
    if text is None:
        root = ET.parse(available_robots()["ur5"]).getroot()
        if mutate is not None:
            mutate(root)
        text = ET.tostring(root, encoding="unicode")
    urdf.write_text(text)
    return _spec_file(tmp_path, {"robot": "arm.urdf", "goal": {"link": "tool0"}, "max_obstacles": 1,
                                 "collision_spheres": [{"link": "wrist_3_link", "radius": 0.08}]})


@pytest.fixture(scope="module")
def planner_dir() -> Path:
    """The Panda planner with the ring scenario's 10 obstacle slots (shared with the sim tests)."""
    return _build.build("panda", 10).dir


# --- specs and URDFs: fabgen check --------------------------------------------------------------------


def _no_limit(root):
    joint = root.find("joint[@name='elbow_joint']")
    joint.remove(joint.find("limit"))


# the other malformed URDFs (NaN limits, lower > upper, empty, no links, bad parent, ...) are checked on
# load_robot in test_robot.py; these show the RobotError reaching the user through the spec
@pytest.mark.parametrize("mutate, text, message", [
    (_no_limit, None, "joint 'elbow_joint' (revolute) has no <limit>"),
    (None, available_robots()["ur5"].read_text()[:5000], "not well-formed XML"),
], ids=["revolute-without-limits", "truncated"])
def test_check_refuses_malformed_urdfs(tmp_path, mutate, text, message):
    spec = _arm(tmp_path, mutate, text)
    _refused(_fabgen("check", spec), "fabgen check: error: ", str(spec), f"robot: URDF {tmp_path / 'arm.urdf'}: ",
             message)


def test_valid_urdf_copy_passes_check(tmp_path):
    proc = _fabgen("check", _arm(tmp_path), "--json")
    assert proc.returncode == 0, proc.stderr
    assert '"max_obstacles": 1' in proc.stdout


def _panda(**changes) -> dict:
    d = copy.deepcopy(PANDA)
    for key, change in changes.items():
        d[key] = change(d[key]) if callable(change) else change
    return d


@pytest.mark.parametrize("data, message", [
    (_panda(joints=[]), "joints: the list is empty"),
    (_panda(collision_spheres=lambda s: s[:3] + [{**s[3], "link": "foo"}] + s[4:]),
     "collision_spheres[3].link: unknown link 'foo'; valid links: "),
    (_panda(collision_spheres=lambda s: s + [dict(s[1])]),
     "collision_spheres[8]: duplicate of collision_spheres[1] (same link, radius and offset)"),
    (_panda(self_collision_pairs=lambda p: p + [p[1][::-1]]),
     "self_collision_pairs[2]: [panda_link4, panda_hand] is the reverse of self_collision_pairs[1]"),
], ids=["empty-joints", "sphere-unknown-link", "duplicate-sphere", "reversed-pair"])
def test_check_refuses_bad_spec_fields(tmp_path, data, message):
    """(Duplicate pairs, [a, a] pairs and the max_obstacles bound of a spec: parse_spec in test_spec.py.)"""
    spec = _spec_file(tmp_path, data)
    _refused(_fabgen("check", spec), f"fabgen check: error: {spec}: {message}")


# --- fabgen build: obstacle slots, output folders ------------------------------------------------------


def test_build_refuses_too_many_obstacle_slots(tmp_path):
    _refused(_fabgen("build", "ur5", "--max-obstacles", str(10**12), "--out", tmp_path / "x"),
             f"fabgen build: error: max_obstacles: must be at most {MAX_OBSTACLES} obstacle slots, got 1000000000000")
    assert not (tmp_path / "x").exists()


def test_output_folder_check(tmp_path):
    from fabgen.validation import output_folder

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ValueError, match=f"^--out {blocker}: exists and is not a folder; pass another --out, a folder"):
        output_folder(blocker)
    with pytest.raises(ValueError, match=f"^--out {blocker / 'a' / 'b'}: cannot be created: {blocker} is a file"):
        output_folder(blocker / "a" / "b")
    assert output_folder(tmp_path / "new" / "deep") == tmp_path / "new" / "deep"
    assert not (tmp_path / "new").exists()   # checked, not created
    assert blocker.read_text() == "not a folder"


def test_build_refuses_an_output_path_under_a_file(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    _refused(_fabgen("build", "ur5", "--out", blocker / "sub"),
             f"fabgen build: error: --out {blocker / 'sub'}: cannot be created: {blocker} is a file")


def test_build_reports_an_output_file_it_cannot_write(tmp_path):
    out = tmp_path / "planner"
    (out / "manifest.json").mkdir(parents=True)   # a folder where the build writes a file
    _refused(_fabgen("build", "ur5", "--max-obstacles", "1", "--out", out),
             "fabgen build: error: ", str(out / "manifest.json"), "pass a writable folder as --out")


def _unprivileged() -> tuple[int | None, str]:
    """Who can run the read-only case: ourselves when not root, else ``nobody`` through setpriv."""
    if os.geteuid() != 0:
        return None, ""
    if shutil.which("setpriv") is None:
        return None, "running as root, which writes into read-only folders, and setpriv is not installed"
    probe = subprocess.run(["setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups", sys.executable,
                            "-c", "import fabgen.cli"], cwd="/", env={**os.environ, "PYTHONPATH": str(REPO)},
                           capture_output=True)
    if probe.returncode != 0:
        return None, "running as root, and user nobody cannot read this checkout to drop privileges"
    return NOBODY, ""


def test_build_refuses_a_read_only_output_folder():
    user, why_not = _unprivileged()
    if why_not:
        pytest.skip(why_not)
    base = Path(tempfile.mkdtemp(prefix="fabgen-ro-"))   # outside pytest's root-only tmp folder
    try:
        readonly, home = base / "readonly", base / "home"
        readonly.mkdir()
        home.mkdir()
        base.chmod(0o755)
        readonly.chmod(0o555)
        home.chmod(0o777)
        env = {"HOME": str(home), "MPLCONFIGDIR": str(home)}
        _refused(_fabgen("build", "ur5", "--out", readonly / "ur5", cwd=base, user=user, env=env),
                 f"--out {readonly / 'ur5'}: no permission to write (its parent {readonly} is not writable)")
        assert list(readonly.iterdir()) == []
    finally:
        shutil.rmtree(base)


# --- durations and tolerances: the scenario refuses them, sim, tune and evaluate report it ------------


@pytest.mark.parametrize("duration", [-1.0, 0.0, float("inf"), float("nan"), MAX_DURATION + 1, 1e12, True, "30"])
def test_scenario_durations_are_bounded(duration):
    robot = load_robot_for(load_spec("ur5"))
    with pytest.raises(ScenarioError, match=r"^duration: must be > 0 and at most 3600 \(the episode length"):
        make_scenario("ring", robot, 0, duration)
    with pytest.raises(ScenarioError, match=r"^duration: must be > 0 and at most 3600"):
        scenario_from_dict({"goal": {"position": [0.5, 0, 0.5]}, "duration": duration}, robot)
    assert make_scenario("ring", robot, 0, MAX_DURATION).duration == MAX_DURATION


@pytest.mark.parametrize("tolerance", [-0.01, 0.0, float("inf"), float("nan")])
def test_episode_tolerance_must_be_positive_and_finite(planner_dir, tolerance):
    from fabgen.sim.episode import simulator_for
    from fabgen.sim.policy import PlannerPolicy

    policy = PlannerPolicy(planner_dir)
    sim = simulator_for(policy.spec, make_scenario("ring", load_robot_for(policy.spec), 0, 0.1))
    with pytest.raises(ScenarioError, match=r"^tolerance: (must be > 0|expected a finite number)"):
        sim.run(policy, tolerance=tolerance)
    assert sim.run(policy, tolerance=0.05).metrics.steps == 2


@pytest.mark.parametrize("option, value, message", [
    ("--duration", "nan", "duration: must be > 0 and at most 3600 (the episode length in seconds), got nan"),
    ("--tolerance", "-0.01", "tolerance: must be > 0, got -0.01"),
])
def test_sim_refuses_bad_duration_and_tolerance(planner_dir, tmp_path, option, value, message):
    _refused(_fabgen("sim", planner_dir, option, value, "--out", tmp_path), f"fabgen sim: error: {message}")
    assert list(tmp_path.glob("*.npz")) == []


def test_sim_refuses_a_scenario_file_with_a_huge_duration(planner_dir, tmp_path):
    scenario = tmp_path / "long.yaml"
    scenario.write_text("goal: {position: [0.5, 0.0, 0.5], direction: [1, 0, 0]}\nduration: 1.0e+9\n")
    _refused(_fabgen("sim", planner_dir, "--scenario", scenario, "--out", tmp_path),
             f"fabgen sim: error: {scenario}: duration: must be > 0 and at most 3600", "got 1000000000.0")


@pytest.mark.parametrize("command", ["tune", "evaluate"])
def test_tune_and_evaluate_report_the_same_duration_error(planner_dir, tmp_path, command):
    _refused(_fabgen(command, planner_dir, "--duration", "0", "--out", tmp_path / "o"),
             f"fabgen {command}: error: duration: must be > 0 and at most 3600", "got 0.0")


def test_sim_refuses_unwritable_outputs(planner_dir, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    _refused(_fabgen("sim", planner_dir, "--out", blocker), f"fabgen sim: error: --out {blocker}: exists and is "
                                                            "not a folder")
    # a folder where the trajectory file goes: the episode runs, writing its file fails
    (tmp_path / "out" / "panda_ring_s0.npz").mkdir(parents=True)
    _refused(_fabgen("sim", planner_dir, "--duration", "0.5", "--out", tmp_path / "out"),
             "fabgen sim: error: ", str(tmp_path / "out" / "panda_ring_s0.npz"), "pass a writable folder as --out")


def test_experiments_refuse_bad_sizes_before_building(tmp_path):
    build_dir = tmp_path / "builds"
    _refused(_fabgen("experiments", "--duration", "-1", "--out", tmp_path / "o", "--build-dir", build_dir),
             "fabgen experiments: error: --duration: must be > 0 and at most 3600", "got -1.0")
    _refused(_fabgen("experiments", "--trials", "0", "--out", tmp_path / "o", "--build-dir", build_dir),
             "fabgen experiments: error: --trials must be an integer >= 1, got 0")
    assert not build_dir.exists()
