"""The planner's parameter table drives the tuner (a mobile planner is tuned over 21 parameters), and
multi-objective tuning: the objectives, the Pareto front and its files, picking a trial from it, its errors,
resuming, and several workers."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import optuna
import pytest
import yaml
from optuna.trial import TrialState

import _build
from fabgen.params import ARM_TABLE, MOBILE_TABLE, index
from fabgen.params_file import read_params_file
from fabgen.runtime import Planner
from fabgen.sim.episode import Simulator
from fabgen.sim.metrics import W_CLEAR, W_DIST, W_PATH
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for
from fabgen.tune import cli
from fabgen.tune.evaluate import RANDOM_SETS_SEED, parse_param_sets
from fabgen.tune.objective import OBJECTIVES, EpisodeRecipe, Evaluation, ObjectiveError, parse_objectives, planner_table
from fabgen.tune.pareto import parse_pick, pick_weighted
from fabgen.tune.report import feasible
from fabgen.tune.search_space import random_vector, search_space, suggest, tuned_values
from fabgen.tune.accounting import FailureStreakError
from fabgen.tune.samplers import worker_seed
from fabgen.tune.storage import StudyError
from fabgen.tune.study import StudyConfig, run_study
from fabgen.tune.workflow import write_outputs, write_pick

from tune_fakes import QuadraticRecipe

DURATION = 5.0   # 100-step episodes: about 11 ms each, and the manual set reaches the goal at 2.7 s
BASE_WEIGHTS = ("m_base_x", "m_base_y", "m_rot")


@pytest.fixture(scope="module")
def panda() -> str:
    """A compiled Panda planner with the 10 obstacle slots of the ring scenario."""
    return str(_build.build("panda", 10).dir)


@pytest.fixture(scope="module")
def boxer() -> str:
    """A compiled Panda on a differential-drive base (one obstacle slot: only its parameter table is used)."""
    return str(_build.build("boxer_panda", 1).dir)


def _run(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="fabgen")
    cli.add_tune_parser(p.add_subparsers(dest="command"))
    args = p.parse_args(argv)
    return args.func(args)


def _tune(panda: str, tmp_path, *extra: str) -> list[str]:
    return ["tune", panda, "--duration", str(DURATION), "--storage", str(tmp_path / "mo.db"), "--out",
            str(tmp_path / "out"), "--quiet", *extra]


def _non_dominated(values: np.ndarray) -> set[int]:
    """Rows no other row dominates (<= everywhere, < somewhere), by brute force."""
    return {i for i in range(len(values))
            if not any(np.all(values[j] <= values[i]) and np.any(values[j] < values[i]) for j in range(len(values)))}


# ------------------------------------------------------------------------------------ the planner's table

def test_a_mobile_planners_search_space_adds_its_base_weights(boxer):
    table = planner_table(boxer)
    assert table == MOBILE_TABLE == Planner(boxer).table
    space = search_space(table)
    assert len(space) == 21 and list(space)[:18] == list(search_space(ARM_TABLE))
    for name in BASE_WEIGHTS:
        p = table.parameters[table.index(name)]
        assert (space[name].low, space[name].high, space[name].log) == (p.low, p.high, p.log) == (0.01, 10.0, True)


@dataclass(frozen=True)
class TwoTerms:
    """A stand-in objective of the study machinery: the quadratic of ``tune_fakes`` and the base weights' distance
    from 2, as two objective values (and their sum as the cost)."""

    def build(self) -> "TwoTerms":
        return self

    def describe(self) -> dict[str, Any]:
        return {"kind": "two-terms"}

    def __call__(self, params: np.ndarray) -> Evaluation:
        dist = float((np.log(params[index("k_geo_col")]) - np.log(0.1)) ** 2)
        base = [params[MOBILE_TABLE.index(n)] for n in BASE_WEIGHTS] if len(params) == MOBILE_TABLE.n else [2.0]
        path = float(sum((b - 2.0) ** 2 for b in base))
        return Evaluation(dist + path, {"c_dist": dist}, values={"dist": dist, "path": path})


@pytest.mark.parametrize("objectives", [(), ("dist", "path")])
def test_a_study_on_a_mobile_planner_tunes_21_parameters_and_writes_them(boxer, tmp_path, objectives):
    table = planner_table(boxer)
    config = StudyConfig(storage=str(tmp_path / "m.db"), study_name="m", n_trials=6, progress=False, table=table,
                         objectives=objectives)
    study = run_study(config, TwoTerms() if objectives else QuadraticRecipe()).study
    trials = study.get_trials()
    assert study.user_attrs["parameters"] == list(table.names)
    assert trials[0].params == tuned_values(table.manual_vector(), table) and trials[0].params["m_rot"] == 0.5
    for t in trials:
        assert set(t.params) == {p.name for p in table.tuned()} and len(t.params) == 21
        assert all(0.01 <= t.params[n] <= 10 for n in BASE_WEIGHTS)
    assert len({t.params["m_base_x"] for t in trials}) == 6     # sampled, not held at the manual value
    name = Planner(boxer).name
    if objectives:
        trial = min(study.best_trials, key=lambda t: t.number)
        write_pick(study, trial, {"trial": trial.number}, tmp_path / "o", name, "hash", plots=False)
    else:
        trial = min(trials, key=lambda t: t.value)
        write_outputs(study, tmp_path / "o", name, "hash", plots=False)
    vec = table.vector_from({**trial.params})
    np.testing.assert_array_equal(read_params_file(tmp_path / "o" / "best.yaml", table).vector, vec)
    np.testing.assert_array_equal(Planner(boxer, params=tmp_path / "o" / "best.yaml").params, vec)
    header = (tmp_path / "o" / "best_params.h").read_text()
    values = re.search(rf"#define {name.upper()}_TUNED_PARAMS \{{ (.*) \}}", header).group(1)
    np.testing.assert_array_equal([float(v) for v in values.split(",")], vec)
    assert f"Order: {', '.join(table.names)}." in header and len(vec) == 23


def test_a_fixed_base_study_samples_what_plain_optuna_samples(tmp_path):
    """The table plumbing adds nothing to a fixed-base study: the same seed gives the trials a plain seeded
    Optuna TPE study over the Table 1 distributions gives, trial after trial; and with the next trial sampled
    ahead (one worker's default), the trials of a plain study that asks each next trial before it tells the
    current one."""
    config = StudyConfig(storage=str(tmp_path / "f.db"), study_name="f", n_trials=14, seed=5, progress=False,
                         enqueue_manual=False, ahead=False)
    ours = run_study(config, QuadraticRecipe()).study.get_trials()
    objective = QuadraticRecipe().build()

    def plain_study():
        return optuna.create_study(sampler=optuna.samplers.TPESampler(seed=worker_seed(5, 0, 0), constant_liar=True))

    plain = plain_study()
    plain.optimize(lambda trial: objective(suggest(trial)).cost, n_trials=14)
    assert [t.params for t in ours] == [t.params for t in plain.trials]
    assert list(ours[0].params) == list(search_space())
    ahead = run_study(dataclasses.replace(config, storage=str(tmp_path / "a.db"), study_name="a", ahead=True),
                      QuadraticRecipe()).study.get_trials()
    plain = plain_study()
    trial = plain.ask()
    params = suggest(trial)
    for i in range(14):
        if i < 13:
            following = plain.ask()
            following_params = suggest(following)
        plain.tell(trial, objective(params).cost)
        if i < 13:
            trial, params = following, following_params
    assert [t.params for t in ahead] == [t.params for t in plain.trials]
    assert [t.params for t in ahead] != [t.params for t in ours]   # each next trial saw one trial less


def test_evaluate_sets_are_in_the_planners_table(boxer, tmp_path):
    rng = np.random.default_rng([RANDOM_SETS_SEED, 0])
    arm = random_vector(np.random.default_rng([RANDOM_SETS_SEED, 0]), ARM_TABLE)
    mobile = random_vector(rng, MOBILE_TABLE)
    np.testing.assert_array_equal(mobile[:ARM_TABLE.n], arm)   # the shared entries draw what a fixed base draws
    assert all(0.01 <= mobile[MOBILE_TABLE.index(n)] <= 10 for n in BASE_WEIGHTS)
    f = tmp_path / "set.yaml"
    f.write_text(yaml.safe_dump({"params": {"m_rot": 3.0}}))
    sets = parse_param_sets(["manual", "random:1", str(f)], "boxer_panda", "h", table=MOBILE_TABLE)
    np.testing.assert_array_equal(sets.vectors["manual"], MOBILE_TABLE.manual_vector())
    np.testing.assert_array_equal(sets.vectors["random-0"], mobile)
    assert sets.vectors["set"][MOBILE_TABLE.index("m_rot")] == 3.0 and len(sets.vectors["set"]) == 23


# ------------------------------------------------------------------------------------ the objectives

def test_the_objective_values_are_the_episodes_terms(panda):
    """The values a multi-objective study minimizes, recomputed from the episode's trajectory with numpy."""
    ev = EpisodeRecipe(panda, duration=DURATION, objectives=("dist", "time")).build()(ARM_TABLE.manual_vector())
    policy = PlannerPolicy(panda)
    robot = load_robot_for(policy.spec)
    r = Simulator(policy.spec, make_scenario("ring", robot, 0, DURATION), robot=robot).run(policy)
    d, ee, clear = r.distance, r.ee, r.clearance
    inside = np.flatnonzero(d > 0.05)
    assert inside[-1] < len(d) - 1   # the goal is reached and kept
    expected = {"dist": d.mean() / d[0], "path": np.linalg.norm(np.diff(ee, axis=0), axis=1).sum() / d[0],
                "clear": 1 - clear.min() / max(clear[0], 0.01), "time": (inside[-1] + 1) * r.dt / DURATION}
    assert set(ev.values) == set(OBJECTIVES)
    for name, value in expected.items():
        assert ev.values[name] == pytest.approx(value, rel=1e-12), name
    assert ev.cost == pytest.approx(W_DIST * expected["dist"] + W_PATH * expected["path"] + W_CLEAR * expected["clear"])


@pytest.mark.parametrize("text, message", [
    ("dist,speed", "unknown objective 'speed'"), ("dist", "at least two objectives"),
    ("dist,dist", "named twice"), ("", "unknown objective ''")])
def test_bad_objectives_are_named(text, message):
    with pytest.raises(ObjectiveError, match=message):
        parse_objectives(text)


@pytest.mark.parametrize("text, message", [
    ("dist=abc", "'abc' of dist is not a number"), ("speed=1", "unknown objective 'speed'"),
    ("time=1", "does not minimize time"), ("dist=-1", "finite number >= 0"), ("dist=0,path=0", "every weight is 0"),
    ("dist", "bad --pick item 'dist'"), ("dist=1,dist=2", "given twice")])
def test_bad_pick_weights_are_named(text, message):
    with pytest.raises(StudyError, match=message):
        parse_pick(text, ("dist", "path", "clear"))


def test_pick_weights_are_normalized_to_sum_one():
    assert parse_pick("dist=7,path=1,clear=2", ("dist", "path", "clear")) == pytest.approx(
        {"dist": 0.7, "path": 0.1, "clear": 0.2})
    assert parse_pick("clear=3", ("dist", "path", "clear")) == {"dist": 0.0, "path": 0.0, "clear": 1.0}


def test_an_objective_without_the_values_fails_its_trials(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "v.db"), study_name="v", n_trials=3, progress=False,
                         objectives=("dist", "time"), max_failure_streak=3)
    with pytest.raises(FailureStreakError, match="computed no value for dist, time"):
        run_study(config, QuadraticRecipe())


# ------------------------------------------------------------------------------------ the front, end to end

def test_tune_stores_the_front_and_picks_from_it(panda, tmp_path, capsys):
    base = _tune(panda, tmp_path, "--objectives", "dist,path,clear")
    assert _run(base + ["--trials", "6", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["study"] == "panda-ring-s0-k1-mdist_path_clear" and first["objectives"] == ["dist", "path", "clear"]
    assert _run(base + ["--trials", "10", "--json"]) == 0   # resumed and extended
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 10 and summary["new_trials"] == 4
    study = optuna.load_study(study_name=summary["study"], storage=f"sqlite:///{tmp_path / 'mo.db'}")
    trials = study.get_trials()
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 10 and len(study.directions) == 3
    values = np.array([t.values for t in trials])
    # the front is of the feasible trials (no contact, no penetration, the goal reached), of all where none is
    reached = [t.constraints["missed_goal"] == 1.0 - t.user_attrs["metrics"]["success"] for t in trials]
    assert all(reached)
    pool = [i for i, t in enumerate(trials) if feasible(t)] or list(range(len(trials)))
    front = sorted(pool[j] for j in _non_dominated(values[pool]))
    out = tmp_path / "out"
    stored = json.loads((out / "pareto.json").read_text())
    assert [e["trial"] for e in stored["front"]] == front == [e["trial"] for e in summary["front"]]
    assert stored["manual"]["trial"] == 0 and stored["manual"]["params"] == ARM_TABLE.as_dict(ARM_TABLE.manual_vector())
    with open(out / "pareto.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["trial"]) for r in rows] == front
    for r in rows:
        np.testing.assert_array_equal([float(r[n]) for n in ("dist", "path", "clear")], values[int(r["trial"])])
    assert (out / "pareto.png").stat().st_size > 0 and not (out / "best.yaml").exists()

    # --pick: the least paper-weighted cost of the feasible trials, which is on the front
    paper = values @ np.array([W_DIST, W_PATH, W_CLEAR])
    assert _run(base + ["--pick", "dist=0.7,path=0.1,clear=0.2", "--json"]) == 0
    picked = json.loads(capsys.readouterr().out)["pick"]
    best = min(pool, key=lambda i: paper[i])
    assert picked["trial"] == best and picked["score"] == pytest.approx(paper[best], rel=1e-12)
    metrics = trials[picked["trial"]].user_attrs["metrics"]
    assert picked["score"] == pytest.approx(W_DIST * metrics["c_dist"] + W_PATH * metrics["c_path"]
                                            + W_CLEAR * metrics["c_clear"], rel=1e-12)   # the paper's cost
    pf = read_params_file(out / "best.yaml")
    np.testing.assert_array_equal(pf.vector, ARM_TABLE.vector_from(trials[picked["trial"]].params))
    assert pf.planner == "panda" and pf.spec_hash == Planner(panda).spec_hash
    meta = yaml.safe_load((out / "best.yaml").read_text())["meta"]
    assert meta["trial"] == picked["trial"] and meta["objectives"] == ["dist", "path", "clear"]
    header = (out / "best_params.h").read_text()
    values_h = re.search(r"#define PANDA_TUNED_PARAMS \{ (.*) \}", header).group(1)
    np.testing.assert_array_equal([float(v) for v in values_h.split(",")], pf.vector)
    # unnormalized weights pick the same trial with the same score; the pick runs no trial
    assert _run(base + ["--pick", "dist=7,path=1,clear=2", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["pick"]["trial"] == picked["trial"] and again["pick"]["score"] == pytest.approx(picked["score"])
    assert again["trials"] == 10
    # weighting one objective alone picks its minimum
    assert _run(base + ["--pick", "path=1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pick"]["trial"] == min(pool, key=lambda i: values[i, 1])

    # --pick-trial: a front trial is written; others are refused with the front listed
    last = front[-1]
    assert _run(base + ["--pick-trial", str(last)]) == 0
    assert f"picked trial {last} " in capsys.readouterr().out
    assert read_params_file(out / "best.yaml").vector.tolist() == ARM_TABLE.vector_from(trials[last].params).tolist()
    worst = trials[int(np.argmax(values[:, 0]))]   # a trial that every other one dominates
    study.add_trial(optuna.trial.create_trial(params=worst.params, distributions=worst.distributions,
                                              values=list(values.max(axis=0) + 1)))
    assert _run(base + ["--pick-trial", "10"]) == 2
    assert "trial 10 is not on the Pareto front" in capsys.readouterr().err
    assert _run(base + ["--pick-trial", "99"]) == 2
    assert "has no trial 99" in capsys.readouterr().err
    failed = study.ask()   # a trial that is not COMPLETE
    study.tell(failed, state=TrialState.FAIL)
    assert _run(base + ["--pick-trial", str(failed.number)]) == 2
    assert f"trial {failed.number} is FAIL, not COMPLETE" in capsys.readouterr().err

    # the same study as single-objective: refused, naming the fix
    assert _run(_tune(panda, tmp_path, "--study", summary["study"], "--trials", "11")) == 2
    assert "is multi-objective (dist,path,clear), not single-objective" in capsys.readouterr().err


def test_time_to_goal_is_an_objective(panda, tmp_path, capsys):
    assert _run(_tune(panda, tmp_path, "--objectives", "dist,time", "--trials", "5", "--json", "--no-plots")) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["manual"]["values"]["time"] == pytest.approx(2.7 / DURATION)
    assert all(0 <= e["values"]["time"] <= 1 for e in summary["front"])


@pytest.mark.parametrize("argv, message", [
    (["--objectives", "dist,speed"], "unknown objective 'speed'"),
    (["--objectives", "dist,path", "--weights", "dist=1"], "leave out --weights"),
    (["--pick", "dist=1"], "no study storage"),
])
def test_tune_errors_name_the_problem(panda, tmp_path, argv, message, capsys):
    assert _run(_tune(panda, tmp_path, *argv)) == 2
    assert message in capsys.readouterr().err


def test_pick_on_a_single_objective_study_is_refused(panda, tmp_path, capsys):
    assert _run(_tune(panda, tmp_path, "--trials", "2", "--no-plots")) == 0
    capsys.readouterr()
    assert _run(_tune(panda, tmp_path, "--pick", "dist=1")) == 2
    err = capsys.readouterr().err
    assert "is single-objective" in err and "--objectives" in err
    assert _run(_tune(panda, tmp_path, "--objectives", "dist,path", "--pick", "dist=1")) == 2
    assert "there is no study 'panda-ring-s0-k1-mdist_path'" in capsys.readouterr().err
    # a single-objective study resumed as a multi-objective one: refused
    resume = ["--objectives", "dist,path", "--study", "panda-ring-s0-k1", "--trials", "3"]
    assert _run(_tune(panda, tmp_path, *resume)) == 2
    assert "is single-objective (the weighted cost), not multi-objective (dist,path)" in capsys.readouterr().err


def test_two_workers_complete_a_multi_objective_study_exactly(panda, tmp_path):
    recipe = EpisodeRecipe(panda, duration=DURATION, objectives=("dist", "path", "clear"))
    config = StudyConfig(storage=str(tmp_path / "j.db"), study_name="j", n_trials=12, seed=2, jobs=2, progress=False,
                         objectives=recipe.objectives)
    outcome = run_study(config, recipe)
    everything = outcome.study.get_trials()
    assert outcome.new_trials == 12 and sorted(t.number for t in everything) == list(range(len(everything)))
    trials = [t for t in everything if t.state == TrialState.COMPLETE]
    # a worker that sampled a trial once the total was in flight gives it up (FAIL, surplus, not counted)
    assert len(trials) == 12 and all(t.user_attrs.get("surplus") for t in everything if t not in trials)
    assert all(len(t.values) == 3 for t in trials)
    assert len({tuple(sorted(t.params.items())) for t in trials}) == 12
    weights = parse_pick("dist=0.7,path=0.1,clear=0.2", recipe.objectives)
    best = pick_weighted(outcome.study, weights)
    paper = [W_DIST * t.values[0] + W_PATH * t.values[1] + W_CLEAR * t.values[2] for t in trials]
    assert best.number == trials[int(np.argmin(paper))].number and math.isfinite(min(paper))


def test_the_front_figure_shows_the_front_the_manual_the_pick_and_marks(tmp_path):
    """The (dist, path) panel of the figure: red points are exactly the non-dominated trials, grey the others,
    the cross the manual trial, the star the picked one, a diamond each mark."""
    from fabgen.tune.plots import pareto_figure

    config = StudyConfig(storage=str(tmp_path / "p.db"), study_name="p", n_trials=12, progress=False,
                         table=MOBILE_TABLE, objectives=("dist", "path"))
    study = run_study(config, TwoTerms()).study
    values = np.array([t.values for t in study.get_trials()])
    front = sorted(_non_dominated(values))
    picked = study.get_trials()[front[-1]]
    fig = pareto_figure(study, ("dist", "path"), picked, "my pick", {"elsewhere": {"dist": 0.5, "path": 0.25}})
    ax = fig.axes[0]
    by_label = {c.get_label(): np.asarray(c.get_offsets()) for c in ax.collections}
    np.testing.assert_array_equal(np.sort(by_label["Pareto front"], axis=0), np.sort(values[front], axis=0))
    rest = sorted(set(range(12)) - set(front))
    np.testing.assert_array_equal(np.sort(by_label["trial"], axis=0), np.sort(values[rest], axis=0))
    np.testing.assert_array_equal(by_label["manual"], values[[0]])
    np.testing.assert_array_equal(by_label["my pick"], values[[front[-1]]])
    np.testing.assert_array_equal(by_label["elsewhere"], [[0.5, 0.25]])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["trial", "Pareto front", "my pick", "manual",
                                                                   "elsewhere"]
    assert ax.get_xlabel() == "dist (c_dist)" and "of 12 trials" in fig.get_suptitle()
