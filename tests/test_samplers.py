"""The samplers of ``fabgen tune --sampler`` (fabgen/tune/samplers.py): each runs a seeded study and repeats it
from the same seed; the ones that cannot serve a study say why; a multi-objective study's front holds only trials
that reach the goal."""

from __future__ import annotations

import importlib.util

import optuna
import pytest

from fabgen.tune.objective import DEFAULT_SAMPLER, GOAL_CONSTRAINT, SAMPLERS
from fabgen.tune.pareto import front
from fabgen.tune.report import feasible
from fabgen.tune.samplers import SamplerError, make_sampler
from fabgen.tune.study import StudyConfig, run_study
from tune_fakes import GoalRecipe, QuadraticRecipe

pytestmark = pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")

#: the samplers every installation has (``gp`` needs PyTorch, which fabgen does not require)
INSTALLED = [name for name in SAMPLERS if name != "gp"]


def _params(tmp_path, name: str, seed: int, label: str) -> list[dict]:
    config = StudyConfig(storage=str(tmp_path / f"{label}.journal"), study_name="s", n_trials=14, seed=seed,
                         progress=False, sampler=name)
    trials = sorted(run_study(config, QuadraticRecipe()).study.get_trials(), key=lambda t: t.number)
    assert len(trials) == 14 and all(t.state == optuna.trial.TrialState.COMPLETE for t in trials)
    assert trials[0].user_attrs.get("source") == "manual"
    return [t.params for t in trials]


@pytest.mark.parametrize("name", INSTALLED)
def test_each_sampler_runs_a_seeded_study_and_repeats_it(name, tmp_path):
    """Trial 0 is the manual set; the sampled trials are the same from the same seed and differ from another
    seed's."""
    first, again, other = (_params(tmp_path, name, seed, label) for seed, label in ((3, "a"), (3, "b"), (4, "c")))
    assert first == again
    assert first[0] == other[0] and first[1:] != other[1:]


def test_the_names_are_the_samplers_they_say():
    made = {name: make_sampler(0, 1, name) for name in INSTALLED}
    assert isinstance(made["tpe"], optuna.samplers.TPESampler) and made["tpe"]._multivariate is True
    assert isinstance(made["tpe-independent"], optuna.samplers.TPESampler)
    assert made["tpe-independent"]._multivariate is False
    assert isinstance(made["cmaes"], optuna.samplers.CmaEsSampler)
    assert isinstance(made["random"], optuna.samplers.RandomSampler)
    assert DEFAULT_SAMPLER in SAMPLERS


def test_a_sampler_that_cannot_serve_the_study_says_why():
    with pytest.raises(SamplerError, match="--sampler must be one of tpe, tpe-independent, cmaes, gp, random"):
        make_sampler(0, 1, "anneal")
    with pytest.raises(SamplerError, match="--sampler cmaes optimizes one objective"):
        make_sampler(0, 2, "cmaes")
    if importlib.util.find_spec("torch") is None:
        with pytest.raises(SamplerError, match="--sampler gp needs PyTorch"):
            make_sampler(0, 1, "gp")
    else:
        assert isinstance(make_sampler(0, 1, "gp"), optuna.samplers.GPSampler)


def test_a_multi_objective_front_holds_only_trials_that_reach_the_goal(tmp_path):
    """Without the goal constraint the lowest ``path`` (a trial that barely moves) would be on the front; with it
    every front trial reaches the goal, and each trial records the share of its episodes that missed it."""
    config = StudyConfig(storage=str(tmp_path / "mo.journal"), study_name="mo", n_trials=30, seed=1,
                         progress=False, objectives=("dist", "path"))
    study = run_study(config, GoalRecipe()).study
    trials = [t for t in study.get_trials() if t.state == optuna.trial.TrialState.COMPLETE]
    missed = [t for t in trials if t.params["k_geo_col"] < 0.1]
    reached = [t for t in trials if t.params["k_geo_col"] >= 0.1]
    assert missed and reached
    assert all(t.constraints[GOAL_CONSTRAINT[0]] == 1.0 and not feasible(t) for t in missed)
    assert all(t.constraints[GOAL_CONSTRAINT[0]] == 0.0 for t in reached)
    on_front = front(study)
    assert on_front and all(t.params["k_geo_col"] >= 0.1 for t in on_front)
    # the lowest path of all is a trial that missed the goal: the constraint is what kept it off
    assert min(trials, key=lambda t: t.values[1]) in missed


def test_a_single_objective_study_records_no_goal_constraint(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "so.journal"), study_name="so", n_trials=4, seed=1, progress=False)
    study = run_study(config, GoalRecipe()).study
    assert all(GOAL_CONSTRAINT[0] not in t.constraints for t in study.get_trials())


def test_fabgen_tune_takes_the_sampler_and_reports_it(tmp_path, capsys):
    """``--sampler cmaes`` on a built planner: its trials run (the manual one first), the summary names the sampler,
    and best.yaml is written."""
    import json

    import _build
    from fabgen.cli import main

    panda_build = _build.build("panda", 10)   # the ring's 10 obstacles

    assert main(["tune", str(panda_build.dir), "--sampler", "cmaes", "--trials", "4", "--duration", "1",
                 "--validation-episodes", "2", "--no-warm-start", "--quiet", "--no-plots", "--json",
                 "--storage", str(tmp_path / "s.journal"), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sampler"] == "cmaes" and summary["new_trials"] == 4
    assert (tmp_path / "out" / "best.yaml").is_file()
    with pytest.raises(SystemExit):   # argparse: not a choice
        main(["tune", str(panda_build.dir), "--sampler", "anneal"])
    assert "invalid choice: 'anneal'" in capsys.readouterr().err
