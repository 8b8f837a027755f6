"""The episode in C (fabgen.sim.c_runner, fabgen.sim.c_episode) against the Python episode of the same simulator:
the same trajectory and metrics to the bit on every built-in scenario (fixed and mobile bases, moving worlds,
every observation mode, the hardware controller), the same failures (time in contact, a planner status), the same
progress reports, and the runner library's build cache and its refusal of a struct it does not share."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import _build
from fabgen.sim import c_runner
from fabgen.sim.control import ControlConfig
from fabgen.sim.episode import Simulator, run_episode, simulator_for
from fabgen.sim.metrics import FAILURE_COST
from fabgen.sim.policy import PlannerPolicy, TreePolicy
from fabgen.scenarios.scenario import ScenarioError, make_scenario
from fabgen.spec import load_robot_for

#: every array of an EpisodeResult the two engines must give to the bit (planner_time is each one's own clock)
ARRAYS = ("t", "q", "qdot", "qddot", "ee", "spheres", "goal", "obstacles", "distance", "clearance", "penetration",
          "u", "slip", "capsules")


@pytest.fixture(scope="module")
def panda():
    return PlannerPolicy(_build.build("panda", 10).dir)


@pytest.fixture(scope="module")
def ring(panda):
    return make_scenario("ring", load_robot_for(panda.spec), 0, spec=panda.spec)


@pytest.fixture(scope="module")
def boxer():
    return PlannerPolicy(_build.build("boxer_panda").dir)


def _metrics(result) -> dict:
    m = result.metrics.to_dict()
    del m["planner_time_mean"], m["planner_time_max"]
    return m


def assert_same_episode(python, c) -> None:
    assert python.engine == "python" and c.engine == "c"
    for name in ARRAYS:
        a, b = getattr(python, name), getattr(c, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert a.shape == b.shape and np.array_equal(a, b), f"{name} differs"
    assert _metrics(python) == _metrics(c)
    assert python.status == c.status and python.planner_time.shape == c.planner_time.shape
    assert np.all(c.planner_time > 0)


def _both(policy, scenario, seed=0, **kw):
    return (run_episode(policy, scenario, seed=seed, engine="python", **kw),
            run_episode(policy, scenario, seed=seed, engine="c", **kw))


@pytest.mark.parametrize("scenario, seed, options", [
    ("ring", 0, {}),
    ("table", 1, {}),
    ("shelf", 2, {}),
    ("tracking", 0, {}),
    ("dynamic", 0, {}),
    ("dynamic", 1, {"observe": "position"}),
    ("dynamic", 2, {"observe": "static"}),
    ("ring", 3, {"control": ControlConfig(controller="hardware")}),
    ("dynamic", 0, {"control": ControlConfig(controller="hardware"), "observe": "position"}),
], ids=["ring", "table", "shelf", "tracking", "dynamic", "dynamic-position", "dynamic-static", "ring-hardware",
        "dynamic-hardware"])
def test_the_c_episode_of_an_arm_is_the_python_episode_to_the_bit(panda, scenario, seed, options):
    python, c = _both(panda, scenario, seed, **options)
    assert_same_episode(python, c)
    assert python.metrics.steps == c.metrics.steps > 0


@pytest.mark.parametrize("scenario", ["mobile_reach", "mobile_picking"])
def test_the_c_episode_of_a_differential_drive_is_the_python_episode_to_the_bit(boxer, scenario):
    python, c = _both(boxer, scenario, 1)
    assert_same_episode(python, c)
    assert c.u is not None and c.slip is not None and np.ptp(c.q[:, 0]) > 0.1   # the base drove


def test_contacts_and_their_pairs_are_counted_alike(panda, ring):
    """A sphere on the arm's path, under the hardware controller's lag: the contact steps, the deepest penetration
    and the steps per (link, what it touched) agree."""
    sim = simulator_for(panda.spec, ring)
    mid = sim.run(panda, engine="python").ee[sim.steps // 4]
    crossing = replace(ring, name="in the way", obstacles=((*mid, 0.08),))
    s = Simulator(panda.spec, crossing, control=ControlConfig(controller="hardware"), robot=sim.robot)
    python, c = s.run(panda, engine="python"), s.run(panda, engine="c")
    assert_same_episode(python, c)
    assert c.metrics.contact_steps > 0 and c.metrics.contact_pairs and c.metrics.max_penetration > 0


def test_an_episode_in_contact_for_too_long_fails_alike(panda, ring):
    sim = simulator_for(panda.spec, ring)
    ee = sim.run(panda, engine="python").ee[0]
    engulfed = replace(ring, name="engulfed", duration=2.0, obstacles=((*ee, 2.0),))
    s = Simulator(panda.spec, engulfed, robot=sim.robot)
    python, c = s.run(panda, engine="python"), s.run(panda, engine="c")
    assert_same_episode(python, c)
    assert c.metrics.failed and c.metrics.cost == FAILURE_COST and "in contact for" in c.metrics.failure
    assert c.metrics.steps < s.steps


def test_a_planner_status_ends_the_episode_alike(panda, ring):
    """A barrier scale of 1e300 overflows the planner's result some steps in: its status ends the episode there, in
    both."""
    sim = simulator_for(panda.spec, ring)
    params = {"beta_geo_col": 1e300}
    python, c = sim.run(panda, params, engine="python"), sim.run(panda, params, engine="c")
    assert_same_episode(python, c)
    assert c.metrics.failure.startswith("planner status") and 0 < c.metrics.steps < sim.steps


def test_progress_reports_agree_and_a_callbacks_exception_ends_the_episode(panda):
    sim = simulator_for(panda.spec, make_scenario("dynamic", load_robot_for(panda.spec), 3, spec=panda.spec))
    reports = {}
    for engine in ("python", "c"):
        seen = reports[engine] = []
        result = sim.run(panda, engine=engine, progress=lambda k, m: seen.append((k, m.to_dict())),
                         progress_every=70)
        assert result.engine == engine
    for (k_p, m_p), (k_c, m_c) in zip(reports["python"], reports["c"], strict=True):
        del m_p["planner_time_mean"], m_p["planner_time_max"], m_c["planner_time_mean"], m_c["planner_time_max"]
        assert k_p == k_c and m_p == m_c
    assert [k for k, _ in reports["c"]] == list(range(70, sim.steps, 70))

    class Stop(Exception):
        pass

    def stop(k, metrics):
        raise Stop(k)

    with pytest.raises(Stop, match="140"):
        sim.run(panda, engine="c", progress=lambda k, m: stop(k, m) if k == 140 else None, progress_every=70)
    after = sim.run(panda, engine="c")   # the simulator runs its next episode from the start as ever
    assert _metrics(after) == _metrics(sim.run(panda, engine="python"))


def test_auto_runs_a_compiled_planner_in_c_and_other_policies_in_python(panda, ring):
    assert run_episode(panda, ring).engine == "c"
    from fabgen.fabric import build_tree

    tree = TreePolicy(build_tree(panda.spec, max_obstacles=10))
    short = replace(ring, duration=0.5)
    assert run_episode(tree, short).engine == "python"
    with pytest.raises(ScenarioError, match="engine 'c' runs compiled planners"):
        run_episode(tree, short, engine="c")
    with pytest.raises(ScenarioError, match="engine: expected one of auto, c, python"):
        run_episode(panda, ring, engine="fast")


def test_the_runner_has_c_for_the_shipped_mobile_bases_only_where_they_give_it():
    from fabgen.bases import base_type

    assert [b.name for b in c_runner.mobile_bases()] == ["holonomic", "diff_drive"]
    assert all(base_type(name).c_episode for name in c_runner.runner().bases)
    assert not base_type("fixed").c_episode   # not mobile: the runner's plain servo loop


def test_the_runner_is_built_once_per_source_and_refused_with_another_struct(tmp_path):
    first = c_runner.build(tmp_path)
    stamp = first.stat().st_mtime_ns
    assert c_runner.build(tmp_path) == first and first.stat().st_mtime_ns == stamp   # cached: not recompiled
    assert c_runner.Runner(first).path == first
    other = c_runner.build(tmp_path, c_runner.FIELDS + (c_runner.Field("extra", "double", "a field too many"),))
    assert other != first
    with pytest.raises(c_runner.RunnerError, match=r"has a struct of \d+ bytes, fabgen's of \d+; delete"):
        c_runner.Runner(other)


def test_without_a_compiler_auto_runs_python_and_says_so_and_c_is_refused(panda, tmp_path):
    """A machine where the runner cannot be built (no C compiler, an empty cache): ``auto`` runs the Python
    episode with one warning naming why, ``c`` raises the reason. In a fresh interpreter."""
    import json
    import os
    import subprocess
    import sys

    code = f"""
import json, warnings
from fabgen.sim.episode import run_episode
from fabgen.sim.policy import PlannerPolicy
from fabgen.sim.c_runner import RunnerError
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for
policy = PlannerPolicy({str(panda.planner.path)!r})
ring = make_scenario("ring", load_robot_for(policy.spec), 0, 1.0, spec=policy.spec)
with warnings.catch_warnings(record=True) as seen:
    warnings.simplefilter("always")
    first = run_episode(policy, ring)
    second = run_episode(policy, ring)
try:
    run_episode(policy, ring, engine="c")
    refused = None
except RunnerError as e:
    refused = str(e)
print(json.dumps({{"engines": [first.engine, second.engine], "warnings": [str(w.message) for w in seen],
                  "refused": refused}}))
"""
    env = {**os.environ, "CC": str(tmp_path / "no-such-cc"), "FABGEN_CACHE_DIR": str(tmp_path / "cache")}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout.splitlines()[-1])
    assert got["engines"] == ["python", "python"]
    [warning] = [w for w in got["warnings"] if "episodes of compiled planners run in Python" in w]
    assert "needs a C compiler" in warning and "no-such-cc" in warning
    assert got["refused"] is not None and "needs a C compiler" in got["refused"]
