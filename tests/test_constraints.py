"""Contact as a constraint (fabgen/tune/objective.py CONSTRAINTS): a trial's contact and penetration are
Optuna constraints, TPE sees them, the best trial and the validation's candidates are feasible ones where any
exists, a tuned set with more contact than the start is never chosen, and the history plot shows them."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import optuna
import pytest
from optuna.study._constrained_optimization import _get_feasible_trials

from fabgen.tune.objective import CONSTRAINTS, episode_constraints
from fabgen.tune.pareto import front, front_summary
from fabgen.tune.plots import history_figure
from fabgen.tune.report import best_trial, feasible, study_summary
from fabgen.tune.selection import START, Selection, ranked_trials
from fabgen.tune.study import StudyConfig, run_study

from tune_fakes import ContactRecipe, QuadraticRecipe


def _metrics(contact_steps: int, min_clearance: float) -> SimpleNamespace:
    return SimpleNamespace(contact_steps=contact_steps, min_clearance=min_clearance)


def test_episode_constraints_add_contacts_and_take_the_deepest_penetration():
    assert list(CONSTRAINTS) == ["contact_steps", "penetration"]
    c = episode_constraints([_metrics(3, 0.02), _metrics(0, -0.015), _metrics(2, math.inf)])
    assert c == {"contact_steps": 5.0, "penetration": pytest.approx(0.015)}
    assert episode_constraints([_metrics(0, 0.01), _metrics(0, math.inf)]) == {"contact_steps": 0.0,
                                                                                "penetration": 0.0}


@pytest.fixture(scope="module")
def contact_study(tmp_path_factory) -> optuna.Study:
    config = StudyConfig(storage=str(tmp_path_factory.mktemp("c") / "c.db"), study_name="c", n_trials=30, seed=2,
                         progress=False)
    return run_study(config, ContactRecipe()).study


def test_trials_carry_their_constraints_and_the_best_is_feasible(contact_study):
    trials = contact_study.get_trials()
    infeasible = [t for t in trials if not feasible(t)]
    assert all(set(t.constraints) == set(CONSTRAINTS) for t in trials)
    assert infeasible and len(_get_feasible_trials(trials)) == len(trials) - len(infeasible)   # Optuna sees them
    lowest = min(trials, key=lambda t: t.value)
    best = best_trial(contact_study)
    assert not feasible(lowest) and feasible(best) and best.value > lowest.value
    assert best.value == min(t.value for t in trials if feasible(t))
    start, ranked = ranked_trials(contact_study, 3)
    assert start.number == 0 and all(feasible(t) for t in ranked)
    summary = study_summary(contact_study)
    assert summary["best"]["feasible"] and summary["infeasible"] == len(infeasible)
    # TPE steers away from the infeasible half once it has seen it: the later trials are mostly feasible
    later = [t for t in trials if t.number >= 15]
    assert sum(feasible(t) for t in later) > len(later) / 2


def test_with_no_feasible_trial_the_best_is_the_lowest_cost(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "q.db"), study_name="q", n_trials=4, seed=0, progress=False)
    study = run_study(config, ContactRecipe(below=2.0)).study   # every trial in contact
    assert not any(feasible(t) for t in study.trials)
    assert best_trial(study).value == min(t.value for t in study.trials)
    assert not study_summary(study)["best"]["feasible"]
    plain = run_study(dataclasses.replace(config, study_name="p"), QuadraticRecipe()).study
    assert all(feasible(t) and t.constraints == {} for t in plain.trials)   # an unconstrained objective


def test_the_history_plot_marks_the_infeasible_trials(contact_study):
    fig = history_figure(contact_study)
    labels = {c.get_label(): len(c.get_offsets()) for c in fig.axes[0].collections}
    n_bad = sum(not feasible(t) for t in contact_study.trials)
    assert labels["infeasible: contact or penetration"] == n_bad
    assert labels["trial cost"] == len(contact_study.trials) - n_bad


@pytest.mark.parametrize("below", [0.5, 2.0], ids=["some feasible", "none feasible"])
def test_the_pareto_front_is_of_the_feasible_trials_where_there_are_any(tmp_path, below):
    config = StudyConfig(storage=str(tmp_path / "m.db"), study_name="m", n_trials=16, seed=1, progress=False,
                         objectives=("dist", "path"))
    study = run_study(config, ContactRecipe(below=below)).study
    pool = [t for t in study.trials if feasible(t)] or study.trials

    def dominated(t):
        return any(all(a <= b for a, b in zip(o.values, t.values)) and o.values != t.values for o in pool)

    assert [t.number for t in front(study)] == sorted(t.number for t in pool if not dominated(t))
    assert any(feasible(t) for t in study.trials) == (below < 1)
    assert all(e["feasible"] == (below < 1) for e in front_summary(study)["front"])   # a fallback front is marked


def _selection(costs: dict[str, list[float]], infeasible: dict[str, int]) -> Selection:
    return Selection(seeds=list(range(len(costs[START]))), costs=costs, tuning_costs={k: None for k in costs},
                     chosen=START, trial=None, vector=np.zeros(1), start_trial=None, infeasible=infeasible)


def test_a_tuned_set_with_more_contact_than_the_start_is_never_eligible():
    s = _selection({START: [1.0, 1.0], "trial 3": [0.5, 0.5], "trial 5": [0.9, 0.9]},
                   {START: 0, "trial 3": 1, "trial 5": 0})
    assert not s.eligible("trial 3") and s.eligible("trial 5")   # lower cost, but an episode in contact
    assert s.best_tuned() == "trial 5"
    s = _selection({START: [1.0], "trial 3": [0.5]}, {START: 2, "trial 3": 1})
    assert s.eligible("trial 3")   # fewer contacts than the start, and lower


def test_select_best_counts_validation_contact_and_never_takes_a_set_with_more(contact_study, monkeypatch):
    """Through select_best, with the validation episodes' results given: the tuned set of lowest validation cost
    touched the world once, the next one did not and is lower than the start: that one is best.yaml."""
    from fabgen.tune import evaluate, selection
    from fabgen.tune.selection import select_best, validation_seeds

    start, ranked = ranked_trials(contact_study, 3)
    first, second = (f"trial {t.number}" for t in ranked[:2])
    plan = {START: (1.0, 0, 0.02), first: (0.5, 3, 0.02), second: (0.8, 0, 0.01)}

    def fake_evaluate_sets(planner_dir, scenario, sets, seeds, *args, **kwargs):
        out = []
        for label, params in sets.items():
            cost, contact, clearance = plan.get(label, (2.0, 0, 0.02))
            episodes = [{"contact_steps": contact if i == 0 else 0, "min_clearance": clearance}
                        for i in range(len(seeds))]   # the contact in the first validation episode
            out.append(evaluate.SetResult(label, params, [cost] * len(seeds), episodes))
        return out

    monkeypatch.setattr(evaluate, "evaluate_sets", fake_evaluate_sets)
    monkeypatch.setattr(selection, "recipe_seeds",
                        lambda recipe, n: ({s: None for s in validation_seeds(n, recipe.seeds())}, []))
    recipe = SimpleNamespace(seeds=lambda: [0], planner_dir="unused", scenario="ring", weights=None, duration=1.0,
                             observe="state", controller="ideal", collision="urdf", route=False)
    s = select_best(contact_study, recipe, episodes=4, candidates=3)
    assert s.infeasible[first] == 1 and s.infeasible[START] == 0 and s.chosen == second
    assert s.as_dict()["sets"][first]["infeasible_episodes"] == 1
