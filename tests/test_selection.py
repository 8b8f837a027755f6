"""The validation that chooses ``best.yaml`` (fabgen/tune/selection.py): its seeds are never tuning or test seeds,
its costs are the episodes' (simulated here independently), the choice is the lowest validation mean with the
starting set kept on a tie or when every tuned set is worse, and ``fabgen tune`` writes what it chose."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import optuna
import pytest
import yaml
from optuna.trial import create_trial

import _build
from fabgen.params import ARM_TABLE
from fabgen.sim.episode import Simulator
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for
from fabgen.tune.objective import TEST_SEED_OFFSET, EpisodeRecipe, ObjectiveError, Weights, episode_cost
from fabgen.tune.report import trial_vector
from fabgen.tune.search_space import random_vector, search_space, tuned_values
from fabgen.tune.selection import START, VALIDATION_SEED_OFFSET, select_best, validation_seeds

ROOT = Path(__file__).resolve().parents[1]
DURATION = 2.0
EPISODES = 3


@pytest.fixture(scope="module")
def planner() -> Path:
    return _build.build("panda", 10).dir


def _study(vectors: dict[str, np.ndarray], tuning_costs: dict[str, float]) -> optuna.Study:
    """An in-memory study whose trials are ``vectors`` with the given tuning costs (``manual`` as the enqueued
    manual trial)."""
    study = optuna.create_study()
    space = search_space(ARM_TABLE)
    for label, vec in vectors.items():
        params = tuned_values(vec, ARM_TABLE)
        study.add_trial(create_trial(params=params, distributions=space, value=tuning_costs[label],
                                     user_attrs={"source": "manual"} if label == "manual" else {}))
    return study


def _episode_costs(planner: Path, vec: np.ndarray, seeds: list[int]) -> list[float]:
    """The costs of ``vec`` on ``seeds``, simulated here (not through the validation's code path)."""
    policy = PlannerPolicy(planner)
    robot = load_robot_for(policy.spec)
    return [episode_cost(Simulator(policy.spec, make_scenario("ring", robot, s, DURATION, spec=policy.spec),
                                   robot=robot).run(policy, vec).metrics, Weights.paper()) for s in seeds]


def test_validation_seeds_are_neither_tuning_nor_test_seeds():
    seeds = validation_seeds(10, [0, 1, 2])
    assert seeds == list(range(VALIDATION_SEED_OFFSET, VALIDATION_SEED_OFFSET + 10))
    assert all(s >= TEST_SEED_OFFSET + 1_000_000 for s in seeds)   # beyond a million test seeds
    clash = [VALIDATION_SEED_OFFSET + 1, VALIDATION_SEED_OFFSET + 3]   # a --seed that reaches the validation's
    seeds = validation_seeds(5, clash)
    assert len(seeds) == 5 and not set(seeds) & set(clash) and seeds[0] == VALIDATION_SEED_OFFSET
    with pytest.raises(Exception, match="--validation-episodes must be at least 1"):
        validation_seeds(0, [0])


def test_a_seed_without_a_feasible_draw_is_passed_over_and_too_many_stop_the_validation(monkeypatch):
    """A goal region most of which the Panda cannot reach, one draw per seed: the validation's seeds are the
    first ones whose scenario draws, each skipped seed is one the generator refuses, and a region out of reach
    altogether ends the validation with a message naming the way out."""
    from dataclasses import replace

    from fabgen.scenarios.setups import ScenarioError
    from fabgen.spec import SetupSpec, load_spec
    from fabgen.tune import selection

    spec = load_spec("panda")
    robot = load_robot_for(spec)
    monkeypatch.setattr("fabgen.scenarios.arm.MAX_DRAWS", 1)
    wide = replace(spec, setup=SetupSpec(ring_goal=((0.45, -0.1, 0.5), (1.3, 0.1, 0.6))))
    drawn, skipped = selection.drawable_seeds("ring", robot, wide, 2, [0], DURATION)
    seeds = list(drawn)
    assert len(seeds) == 2 and skipped and seeds[0] >= VALIDATION_SEED_OFFSET
    assert sorted(seeds + skipped) == list(range(VALIDATION_SEED_OFFSET, max(seeds) + 1))
    for s in seeds:
        assert make_scenario("ring", robot, s, DURATION, spec=wide) == drawn[s]
    for s in skipped:
        with pytest.raises(ScenarioError, match=f"seed {s}: none of 1 draws is feasible"):
            make_scenario("ring", robot, s, DURATION, spec=wide)
    far = replace(spec, setup=SetupSpec(ring_goal=((1.6, -0.1, 0.6), (1.7, 0.1, 0.7))))
    monkeypatch.setattr(selection, "MAX_SKIPPED_SEEDS", 1)
    with pytest.raises(ObjectiveError, match=r"found 0 of 1 scenario seeds .*\(2 passed over.*--validation-episodes 0"):
        selection.drawable_seeds("ring", robot, far, 1, [0], DURATION)
    with pytest.raises(ObjectiveError, match="--validation-episodes must be at least 1"):
        selection.drawable_seeds("ring", robot, wide, 0, [0], DURATION)


def test_the_choice_is_the_lowest_validation_mean_and_never_worse_than_the_start(planner):
    """Tuned sets with tuning costs that flatter them (0.0, as a lucky fixed scene would): the validation
    re-runs them and the start on fresh seeds, its costs are the episodes simulated here, and the choice is the
    set of lowest validation mean (the start when no tuned set is lower)."""
    rng = np.random.default_rng(3)
    vectors = {"manual": ARM_TABLE.manual_vector(), **{f"r{i}": random_vector(rng, ARM_TABLE) for i in range(3)}}
    study = _study(vectors, {"manual": 1.0, "r0": 0.0, "r1": 0.1, "r2": 0.2})
    recipe = EpisodeRecipe(str(planner), "ring", seed=0, episodes=1, duration=DURATION)
    sel = select_best(study, recipe, episodes=EPISODES, candidates=2)
    assert sel.seeds == validation_seeds(EPISODES, [0])
    assert list(sel.costs) == [START, "trial 1", "trial 2"]   # the start, then the 2 lowest tuning costs
    assert sel.tuning_costs == {START: 1.0, "trial 1": 0.0, "trial 2": 0.1}
    for label, vec in ((START, vectors["manual"]), ("trial 1", vectors["r0"]), ("trial 2", vectors["r1"])):
        np.testing.assert_allclose(sel.costs[label], _episode_costs(planner, vec, sel.seeds), rtol=1e-12)
    means = {label: np.mean(c) for label, c in sel.costs.items()}
    tuned_best = min(["trial 1", "trial 2"], key=means.__getitem__)
    expected = tuned_best if means[tuned_best] < means[START] else START
    assert sel.chosen == expected and sel.mean(sel.chosen) <= sel.mean(START)
    assert sel.trial.number == (0 if expected == START else int(expected.split()[1]))
    np.testing.assert_array_equal(sel.vector, trial_vector(sel.trial, ARM_TABLE))
    d = np.array(sel.costs[tuned_best]) - np.array(sel.costs[START])
    p = sel.paired(tuned_best)
    assert p["mean"] == pytest.approx(d.mean()) and p["se"] == pytest.approx(d.std(ddof=1) / np.sqrt(EPISODES))
    assert p["lower_on"] == int((d < 0).sum()) and p["n"] == EPISODES


def test_the_validation_in_forked_processes_is_the_validation_in_one(planner):
    """``jobs=2`` runs the validation episodes in two forked processes, each on its part of the seeds: every cost,
    the infeasible counts and the choice are those of one process, to the bit, the episodes in the seeds'
    order, and each reported to the caller."""
    rng = np.random.default_rng(5)
    vectors = {"manual": ARM_TABLE.manual_vector(), **{f"r{i}": random_vector(rng, ARM_TABLE) for i in range(2)}}
    study = _study(vectors, {"manual": 1.0, "r0": 0.3, "r1": 0.2})
    recipe = EpisodeRecipe(str(planner), "dynamic", seed=0, episodes=1, duration=DURATION)
    reported = []
    one = select_best(study, recipe, episodes=EPISODES, candidates=2)
    two = select_best(study, recipe, episodes=EPISODES, candidates=2, jobs=2, on_episode=lambda: reported.append(1))
    assert one.costs == two.costs and one.infeasible == two.infeasible and one.chosen == two.chosen
    assert len(reported) == 3 * EPISODES

    import os

    from fabgen.tune import evaluate

    seeds = [4, 5, 6, 7, 8]
    sets = {"a": vectors["manual"], "b": vectors["r0"]}
    alone = evaluate.evaluate_sets(planner, "ring", sets, seeds, Weights.paper(), DURATION)
    original = evaluate._episode

    def where(*a):   # the process that ran each episode comes back with it
        return {**original(*a), "pid": os.getpid()}

    evaluate._episode = where
    try:
        split = evaluate.evaluate_sets(planner, "ring", sets, seeds, Weights.paper(), DURATION, jobs=2)
    finally:
        evaluate._episode = original
    pids = {e.pop("pid") for r in split for e in r.episodes}
    assert len(pids) == 2 and os.getpid() not in pids   # two parts, each in a child
    assert [r.episodes for r in alone] == [r.episodes for r in split]
    assert [e["seed"] for r in split for e in r.episodes] == seeds * 2


def test_the_start_is_kept_when_no_tuned_set_is_lower(planner):
    """A tuned set no better than the start on the validation episodes (the start itself, under another
    trial number: a tie) is not taken."""
    manual = ARM_TABLE.manual_vector()
    study = _study({"manual": manual, "copy": manual}, {"manual": 0.5, "copy": 0.1})
    sel = select_best(study, EpisodeRecipe(str(planner), "ring", duration=DURATION), episodes=2, candidates=1)
    assert sel.costs[START] == sel.costs["trial 1"] and sel.chosen == START and sel.is_start
    assert sel.trial.number == 0 and sel.paired()["mean"] == 0.0
    assert any("best.yaml is the starting set (trial 0)" in line for line in sel.lines())


def _tune(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fabgen.cli", "tune", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_fabgen_tune_writes_the_validated_choice(planner, tmp_path):
    p = _tune(planner, "--trials", "6", "--duration", DURATION, "--validation-episodes", "3", "--no-plots",
              "--storage", tmp_path / "s.journal", "--out", tmp_path / "out")
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    v = summary["validation"]
    assert v["seeds"] == validation_seeds(3, [0]) and len(v["sets"]) == 4   # the start and 3 candidates
    means = {label: s["validation_mean"] for label, s in v["sets"].items()}
    assert means[v["chosen"]] == min(means.values()) or v["is_start"]
    assert means[v["chosen"]] <= means[START]
    best = yaml.safe_load((tmp_path / "out" / "best.yaml").read_text())
    assert best["meta"]["trial"] == v["trial"] == summary["best"]["trial"]
    assert best["meta"]["validation"]["chosen"] == v["chosen"]
    assert "validation on 3 episodes" in p.stdout and " - start = " in p.stdout


@pytest.mark.parametrize("extra, why", [
    (["--validation-episodes", "0"], "not validated: --validation-episodes 0"),
    (["--scenario", str(ROOT / "fabgen" / "scenarios" / "crossing.yaml")], "is one fixed scenario"),
])
def test_what_is_not_validated_says_why(planner, tmp_path, extra, why):
    p = _tune(planner, "--trials", "3", "--duration", DURATION, "--no-plots", *extra,
              "--storage", tmp_path / "s.journal", "--out", tmp_path / "out")
    assert p.returncode == 0, p.stderr
    assert why in p.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert why.removeprefix("not validated: ") in summary["validation"]["skipped"]


@pytest.mark.parametrize("extra, message", [
    (["--validation-episodes", "-1"], "--validation-episodes must be at least 0"),
    (["--validation-candidates", "0"], "--validation-candidates must be at least 1"),
])
def test_bad_validation_options_are_refused(planner, tmp_path, extra, message):
    p = _tune(planner, "--trials", "1", *extra, "--storage", tmp_path / "s.journal", "--out", tmp_path / "out")
    assert p.returncode == 2 and message in p.stderr and "Traceback" not in p.stderr, p.stderr
