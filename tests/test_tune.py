"""fabgen tune / evaluate: search space, resumable studies, parallel workers, failures, output files."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import signal

import numpy as np
import optuna
import pytest
from optuna.distributions import FloatDistribution, IntDistribution
from optuna.trial import TrialState

from fabgen.codegen.build import build_planner
from fabgen.params import PARAM_NAMES, manual_vector
from fabgen.runtime import Planner
from fabgen.sim.metrics import FAILURE_COST
from fabgen.tune import cli
from fabgen.tune.objective import EpisodeRecipe, ObjectiveError, Weights
from fabgen.codegen.manifest import load_manifest
from fabgen.params_file import load_params_file, read_params_file
from fabgen.tune.report import study_summary
from fabgen.tune.search_space import search_space, tuned_values, vector_from_trial_params
from fabgen.tune.accounting import FailureStreakError
from fabgen.tune.storage import StudyError
from fabgen.tune.study import StudyConfig, run_study

from tune_fakes import InterruptRecipe, NanPlannerRecipe, QuadraticRecipe

# Table 1 of the paper: name, low, high, int, log
TABLE_1 = [("m_base", 0, 1, False, False), ("k_geo_col", 0.01, 1, False, True), ("k_geo_limit", 0.01, 1, False, True),
           ("k_geo_self", 0.01, 1, False, True), ("k_fin_col", 0.01, 1, False, True),
           ("k_fin_limit", 0.01, 1, False, True), ("k_fin_self", 0.01, 1, False, True),
           ("beta_geo_col", 1, 5, True, False), ("beta_geo_limit", 1, 5, True, False),
           ("beta_geo_self", 1, 5, True, False), ("beta_fin_col", 1, 5, True, False),
           ("beta_fin_limit", 1, 5, True, False), ("beta_fin_self", 1, 5, True, False),
           ("alpha_b", 0, 1, False, False), ("B_min", 0, 1, False, False), ("B_max", 5, 20, False, False),
           ("r_shift", 0.01, 0.1, False, False), ("ex_factor", 1, 30, False, False)]

SHORT = 1.0  # episode length [s] of the tests (20 control steps)


@pytest.fixture(scope="module")
def planner_dir(tmp_path_factory) -> str:
    """A compiled Panda planner with the 10 obstacle slots of the ring scenario."""
    return str(build_planner("panda", out_dir=tmp_path_factory.mktemp("planner") / "panda", max_obstacles=10).dir)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fabgen")
    sub = p.add_subparsers(dest="command")
    cli.add_tune_parser(sub)
    cli.add_evaluate_parser(sub)
    return p


def _run(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    return args.func(args)


def test_search_space_is_table_1():
    space = search_space()
    assert list(space) == [row[0] for row in TABLE_1]
    for name, low, high, is_int, log in TABLE_1:
        d = space[name]
        assert isinstance(d, IntDistribution if is_int else FloatDistribution), name
        assert (d.low, d.high, d.log) == (low, high, log), name
        assert d.step in (None, 1), name


def test_manual_values_are_inside_the_space():
    vec = vector_from_trial_params({n: v for n, v in zip(PARAM_NAMES, manual_vector()) if n in search_space()})
    np.testing.assert_array_equal(vec, manual_vector())


def test_short_run_resumes_on_its_sqlite_file(planner_dir, tmp_path, capsys):
    db = tmp_path / "s.db"
    base = ["tune", planner_dir, "--duration", str(SHORT), "--storage", str(db), "--out", str(tmp_path / "o"),
            "--json", "--no-plots"]
    assert _run(base + ["--trials", "5"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["trials"] == 5 and first["new_trials"] == 5 and first["manual"]["trial"] == 0
    assert _run(base + ["--trials", "8"]) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["trials"] == 8 and second["new_trials"] == 3
    study = optuna.load_study(study_name=second["study"], storage=f"sqlite:///{db}")
    assert sorted(t.number for t in study.trials) == list(range(8))
    assert all(t.state == TrialState.COMPLETE for t in study.trials)
    assert second["best"]["cost"] == min(t.value for t in study.trials)


def test_a_study_of_other_code_is_refused_in_one_line_and_resumed_with_resume_anyway(planner_dir, tmp_path, capsys):
    db = tmp_path / "s.db"
    base = ["tune", planner_dir, "--duration", str(SHORT), "--storage", str(db), "--out", str(tmp_path / "o"),
            "--json", "--no-plots"]
    assert _run(base + ["--trials", "2"]) == 0
    name = json.loads(capsys.readouterr().out)["study"]
    study = optuna.load_study(study_name=name, storage=f"sqlite:///{db}")
    (code,) = study.user_attrs["code"]   # with the tuned planner's build: its templates and flags count too
    assert code["planner_build"] == load_manifest(planner_dir)["build_id"]
    study.set_user_attr("code", [{"fabgen": "0.0.9", "sources": "0" * 64, "from_trial": 0}])
    assert _run(base + ["--trials", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "measured by other code (fabgen 0.0.9" in err and "--resume-anyway" in err
    assert _run(base + ["--trials", "3", "--resume-anyway"]) == 0
    assert json.loads(capsys.readouterr().out)["new_trials"] == 1
    assert [c["from_trial"] for c in optuna.load_study(study_name=name, storage=f"sqlite:///{db}")
            .user_attrs["code"]] == [0, 2]


def test_two_workers_lose_no_trial(planner_dir, tmp_path):
    recipe = EpisodeRecipe(planner_dir, duration=SHORT)
    config = StudyConfig(storage=str(tmp_path / "p.db"), study_name="p", n_trials=10, seed=3, jobs=2, progress=False)
    outcome = run_study(config, recipe)
    trials = outcome.study.get_trials()
    assert outcome.new_trials == 10 and not outcome.interrupted
    assert sorted(t.number for t in trials) == list(range(len(trials)))
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    # a worker that sampled a trial once the total was in flight gives it up (FAIL, surplus, not counted)
    assert len(complete) == 10 and all(t.user_attrs.get("surplus") for t in trials if t not in complete)
    assert len({tuple(sorted(t.params.items())) for t in complete}) == 10  # workers sample different points


def test_nan_planner_trial_is_recorded_and_study_goes_on(planner_dir, tmp_path):
    config = StudyConfig(storage=str(tmp_path / "n.db"), study_name="n", n_trials=12, seed=0, progress=False)
    outcome = run_study(config, NanPlannerRecipe(planner_dir, band=(0.0, 0.5)))
    trials = outcome.study.get_trials()
    assert len(trials) == 12 and all(t.state == TrialState.COMPLETE for t in trials)
    failed = [t for t in trials if t.user_attrs["planner_failed"]]
    assert failed and all(t.value == FAILURE_COST for t in failed)
    assert any(not t.user_attrs["planner_failed"] and t.value < FAILURE_COST for t in trials)


def test_failed_trials_do_not_count_towards_the_total(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "f.db"), study_name="f", n_trials=15, seed=1, progress=False)
    outcome = run_study(config, QuadraticRecipe(nan_band=(0.5, 0.75), raise_band=(0.75, 1.0)))
    trials = outcome.study.get_trials()
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    failed = [t for t in trials if t.state == TrialState.FAIL]
    assert len(complete) == 15 == outcome.new_trials and len(trials) == 15 + len(failed)
    assert all(not 0.5 <= t.params["m_base"] <= 1.0 for t in complete)
    assert failed and all(0.5 <= t.params["m_base"] <= 1.0 for t in failed)
    errors = {t.user_attrs["error"] for t in failed}
    assert {"RuntimeError: injected objective error", "the objective returned the cost nan"} >= errors
    assert any(e.startswith("RuntimeError") for e in errors) and any("nan" in e for e in errors)
    summary = study_summary(outcome.study)
    assert summary["trials"] == 15 and summary["not_counted"] == {"failed": len(failed), "interrupted": 0,
                                                                  "lost_worker": 0, "surplus": 0}


def test_an_objective_that_always_fails_stops_after_a_streak(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "a.db"), study_name="a", n_trials=5, progress=False,
                         enqueue_manual=False, max_failure_streak=4)
    with pytest.raises(FailureStreakError, match=r"failed 4 trials in a row .*injected objective error"):
        run_study(config, QuadraticRecipe(raise_band=(0.0, 1.0)))
    study = optuna.load_study(study_name="a", storage=f"sqlite:///{tmp_path / 'a.db'}")
    assert [t.state for t in study.trials] == [TrialState.FAIL] * 4


def test_ctrl_c_keeps_finished_trials_and_resumes(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "i.db"), study_name="i", n_trials=6, seed=0, progress=False)
    first = run_study(config, InterruptRecipe(at=3))
    assert first.interrupted and first.signal == signal.SIGINT and first.new_trials == 2 == first.complete
    trials = first.study.get_trials()
    # the interrupted trial, and the next one, sampled while it ran (one worker samples ahead)
    assert [t.state for t in trials] == [TrialState.COMPLETE, TrialState.COMPLETE, TrialState.FAIL, TrialState.FAIL]
    assert trials[2].user_attrs["interrupted"] and trials[3].user_attrs["interrupted"]
    assert not trials[0].user_attrs.get("interrupted")
    second = run_study(config, InterruptRecipe(at=99))
    assert not second.interrupted and second.new_trials == 4 and second.complete == 6
    assert study_summary(second.study)["not_counted"] == {"failed": 0, "interrupted": 2, "lost_worker": 0,
                                                          "surplus": 0}
    assert sum(t.state == TrialState.COMPLETE for t in second.study.get_trials()) == 6


def test_an_interrupted_manual_trial_is_queued_again(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "q.db"), study_name="q", n_trials=3, seed=0, progress=False)
    first = run_study(config, InterruptRecipe(at=1))
    assert first.interrupted and first.new_trials == 0
    manual = tuned_values(manual_vector())
    [stopped, ahead, queued] = first.study.get_trials()   # ahead: sampled while the manual trial ran
    assert stopped.state == TrialState.FAIL and stopped.user_attrs == {"source": "manual", "interrupted": True,
                                                                       "worker": stopped.user_attrs["worker"]}
    assert ahead.state == TrialState.FAIL and ahead.user_attrs["interrupted"] and "fixed_params" not in \
        ahead.system_attrs
    assert queued.state == TrialState.WAITING and queued.system_attrs["fixed_params"] == manual
    assert queued.system_attrs["failed_trial"] == stopped.number
    second = run_study(config, InterruptRecipe(at=99))
    runs = [t for t in second.study.get_trials() if t.state == TrialState.COMPLETE]
    assert len(runs) == 3 and runs[0].number == queued.number and runs[0].params == manual
    assert runs[0].user_attrs["source"] == "manual"


def test_ctrl_c_before_any_trial_completes_exits_cleanly(planner_dir, tmp_path, monkeypatch, capsys):
    import fabgen.tune.objective as objective

    monkeypatch.setattr(objective, "EpisodeRecipe", lambda *a, **k: InterruptRecipe(at=1))
    rc = _run(["tune", planner_dir, "--storage", str(tmp_path / "c.db"), "--trials", "3", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 130 and "interrupted by SIGINT: 0 of 3 trials complete" in err and "rerun the same command" in err


def test_sampler_seed_is_separate_from_the_scenario_seed(planner_dir, tmp_path, capsys):
    db = tmp_path / "m.db"
    base = ["tune", planner_dir, "--duration", str(SHORT), "--storage", str(db), "--study", "shared",
            "--no-manual", "--no-plots", "--json"]
    assert _run(base + ["--trials", "2"]) == 0
    capsys.readouterr()
    assert _run(base + ["--trials", "4", "--sampler-seed", "9"]) == 0   # a second machine's worker
    trials = optuna.load_study(study_name="shared", storage=f"sqlite:///{db}").trials
    assert len(trials) == 4 and len({tuple(sorted(t.params.items())) for t in trials}) == 4


def test_resuming_with_another_objective_is_refused(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "r.db"), study_name="r", n_trials=2, progress=False)
    run_study(config, QuadraticRecipe())
    with pytest.raises(StudyError, match="another objective"):
        run_study(config, QuadraticRecipe(nan_band=(0.0, 0.1)))


def test_best_parameters_file_and_header_round_trip(planner_dir, tmp_path, capsys):
    out = tmp_path / "o"
    assert _run(["tune", planner_dir, "--trials", "4", "--duration", str(SHORT), "--storage", str(tmp_path / "b.db"),
                 "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    vec = load_params_file(out / "best.yaml")
    manifest = load_manifest(planner_dir)
    tuned = read_params_file(out / "best.yaml")   # it names the planner it was tuned for
    assert (tuned.planner, tuned.spec_hash) == (manifest["name"], manifest["spec_hash"])
    assert summary["best"]["params"] == dict(zip(PARAM_NAMES, [int(v) if float(v).is_integer() and n.startswith("beta")
                                                                else v for n, v in zip(PARAM_NAMES, vec)]))
    planner = Planner(planner_dir, params=vec)
    np.testing.assert_array_equal(planner.params, vec)
    np.testing.assert_array_equal(Planner(planner_dir, params=out / "best.yaml").params, vec)   # by path
    planner.set_params(None)
    planner.set_params(str(out / "best.yaml"))
    np.testing.assert_array_equal(planner.params, vec)
    header = (out / "best_params.h").read_text()
    values = re.search(r"#define PANDA_TUNED_PARAMS \{ (.*) \}", header).group(1)
    np.testing.assert_array_equal(np.array([float(v) for v in values.split(",")]), vec)
    assert (out / "history.png").stat().st_size > 0 and (out / "importances.png").stat().st_size > 0


def test_evaluate_compares_sets_on_test_seeds(planner_dir, tmp_path, capsys):
    assert _run(["evaluate", planner_dir, "--params", "manual", "random:2", "--seeds", "2", "--duration", str(SHORT),
                 "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [s["label"] for s in report["sets"]] == ["manual", "random-0", "random-1"]
    assert report["seeds"] == [1_000_000, 1_000_001]
    assert all(s["episodes"] == 2 and s["cost"]["mean"] is not None for s in report["sets"])
    assert (tmp_path / "boxplot.png").stat().st_size > 0


@pytest.mark.parametrize("argv, message", [
    (["tune", "/nonexistent/planner"], "does not exist"),
    (["tune", "{planner}", "--weights", "dist=0.7,speed=1"], "bad --weights"),
    (["tune", "{planner}", "--scenario", "nowhere"], "unknown scenario"),
    (["tune", "{planner}", "--heartbeat", "0", "--duration", "1"], "--heartbeat must be at least 1, got 0"),
    (["tune", "{planner}", "--trials", "0", "--duration", "1"], "--trials must be at least 1, got 0"),
    (["evaluate", "{planner}", "--params", "random:x"], "random:N"),
    (["evaluate", "{planner}", "--params", "missing.yaml"], "does not exist"),
])
def test_errors_name_the_problem(planner_dir, argv, message, capsys):
    assert _run([a.format(planner=planner_dir) for a in argv]) == 2
    assert message in capsys.readouterr().err


def test_a_study_on_a_scenario_file_is_keyed_on_its_content(planner_dir, tmp_path, capsys):
    scenario = tmp_path / "shelf.yaml"
    scenario.write_text("goal: {position: [0.5, 0.1, 0.5], direction: [1, 0, 0]}\n"
                        "obstacles: [{position: [0.5, -0.3, 0.5], radius: 0.05}]\n")
    base = ["tune", planner_dir, "--scenario", str(scenario), "--duration", "0.5", "--storage",
            str(tmp_path / "k.db"), "--no-plots", "--json"]
    assert _run(base + ["--trials", "1", "--out", str(tmp_path / "o1")]) == 0
    first = json.loads(capsys.readouterr().out)
    scenario.write_text(scenario.read_text().replace("0.05}", "0.07}"))   # edited in place
    assert _run(base + ["--trials", "2", "--out", str(tmp_path / "o2")]) == 0
    second = json.loads(capsys.readouterr().out)
    assert first["study"] != second["study"] and second["new_trials"] == 2   # a new study, not a resumed one
    assert first["study"].startswith("panda-shelf-") and second["study"].startswith("panda-shelf-")
    assert first["objective"]["scenario_sha256"] != second["objective"]["scenario_sha256"]
    # the same study name asked for the edited file: refused, not mixed
    assert _run(base + ["--trials", "2", "--study", first["study"], "--out", str(tmp_path / "o3")]) == 2
    assert "another objective" in capsys.readouterr().err
    assert _run(base + ["--trials", "2", "--episodes", "3"]) == 2
    assert "--episodes 3: scenario file" in capsys.readouterr().err


def test_weights_parse():
    assert Weights.parse("clear=0.5") == Weights(0.7, 0.1, 0.5)
    with pytest.raises(ObjectiveError):
        Weights.parse("dist=-1")


def test_a_trial_orphaned_before_its_first_heartbeat_is_retried(tmp_path):
    # a process that created a trial and died before its first heartbeat leaves a RUNNING trial without a worker
    config = StudyConfig(storage=str(tmp_path / "o.db"), study_name="o", n_trials=4, progress=False,
                         enqueue_manual=False, heartbeat=1)
    run_study(dataclasses.replace(config, n_trials=1), QuadraticRecipe())
    orphan = optuna.load_study(study_name="o", storage=f"sqlite:///{tmp_path / 'o.db'}").ask()
    outcome = run_study(config, QuadraticRecipe())   # waits out the grace period (3 s), then retries it
    trials = outcome.study.get_trials()
    assert [t.state for t in trials].count(TrialState.COMPLETE) == 4 == outcome.complete
    assert trials[orphan.number].state == TrialState.FAIL and TrialState.RUNNING not in [t.state for t in trials]
    [retry] = [t for t in trials if t.system_attrs.get("failed_trial") == orphan.number]
    assert retry.state == TrialState.COMPLETE


def test_a_queued_retry_runs_before_new_samples():
    """A trial with queued parameters (a retry of a lost trial, the manual set) takes the last slot even when a
    newer sample was asked for first: the new trial has no slot (and is given up as surplus), the queued one
    then has it. Without that, the study completes on new samples and the retry stays WAITING."""
    from optuna.trial import create_trial

    from fabgen.tune.accounting import has_slot, queued

    study = optuna.create_study()
    for v in (1.0, 2.0):
        study.add_trial(create_trial(value=v))
    new = study.ask()                      # number 2, no fixed parameters
    study.enqueue_trial({"x": 1.0})        # number 3: the retry, queued with its parameters
    trials = study.get_trials(deepcopy=False)
    retry = trials[3]
    assert queued(retry) and not queued(trials[2])
    assert not has_slot(trials, new.number, 3, fixed=False)
    assert has_slot(trials, new.number, 3, fixed=True)   # number order alone would let the new sample run
    study.tell(new, state=TrialState.FAIL)               # given up as surplus
    assert has_slot(study.get_trials(deepcopy=False), retry.number, 3, fixed=True)


def test_a_study_config_whose_table_is_not_the_planners_is_refused(tmp_path):
    """A mobile planner (23 parameters) tuned with the fixed-base table (StudyConfig's default) is refused before
    any trial, with the fix named; with the planner's table it runs."""
    import _build

    from fabgen.tune.objective import planner_table
    from fabgen.tune.storage import StudyError
    from fabgen.tune.study import StudyConfig, run_study

    planner = str(_build.build("boxer_panda").dir)
    recipe = EpisodeRecipe(planner, "mobile_reach", seed=0, duration=0.5)
    with pytest.raises(StudyError, match=r"has 23 parameters .* pass StudyConfig\(table=planner_table\(dir\)\)"):
        run_study(StudyConfig(str(tmp_path / "s.db"), "mobile", 1, 0, 1, progress=False), recipe)
    outcome = run_study(StudyConfig(str(tmp_path / "s.db"), "mobile", 2, 0, 1, progress=False,
                                    table=planner_table(planner)), recipe)
    assert outcome.complete == 2
    assert {"m_base_x", "m_base_y", "m_rot"} <= set(outcome.study.trials[1].params)


def test_plots_drawn_in_a_forked_process_are_those_drawn_here(tmp_path):
    """``fabgen tune`` forks its plot helper before the study and has it draw the finished study's plots while
    it validates: the same files, byte for byte, as drawn in this process; drawn here where the helper cannot
    give them or is gone; a helper never told to draw is ended."""
    from fabgen.tune import workflow

    early = workflow.BackgroundPlots()   # before the study, as the command makes it
    config = StudyConfig(storage=str(tmp_path / "p.journal"), study_name="p", n_trials=12, seed=2, progress=False)
    study = run_study(config, QuadraticRecipe()).study
    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    here, notes = workflow._render_plots(study, tmp_path / "here")
    early.draw(study, tmp_path / "there")
    there, there_notes = early._call.result()   # the helper's own result: it drew them
    early.stop()
    assert set(here) == set(there) == {"history", "importances"} and notes == there_notes == []
    for name in here:
        assert open(here[name], "rb").read() == open(there[name], "rb").read()
    broken = workflow.BackgroundPlots().draw(study, tmp_path / "missing")   # the helper cannot write there
    with pytest.raises(FileNotFoundError):
        broken.result()   # ... and this process, drawing them itself, raises what it met
    gone = workflow.BackgroundPlots()
    os.kill(gone._call._process.pid, signal.SIGINT)   # a Ctrl-C ends the helper at once ...
    gone._call._process.join(10)
    (tmp_path / "after").mkdir()
    drawn, _ = gone.draw(study, tmp_path / "after").result()   # ... and the plots are drawn here
    assert open(drawn["history"], "rb").read() == open(here["history"], "rb").read()
    idle = workflow.BackgroundPlots()
    process = idle._call._process
    idle.stop()
    assert not process.is_alive()


def test_one_worker_samples_each_next_trial_while_the_current_one_runs(tmp_path):
    """With ``ahead`` (the default of one worker) each trial is asked while the one before runs and the study is
    the same from run to run; it has its total and nothing left over. Without it each trial starts after the
    one before ended."""
    config = StudyConfig(storage=str(tmp_path / "a.journal"), study_name="a", n_trials=15, seed=3, progress=False)
    trials = sorted(run_study(config, QuadraticRecipe()).study.get_trials(), key=lambda t: t.number)
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 15
    assert all(b.datetime_start <= a.datetime_complete for a, b in zip(trials, trials[1:]))
    again = run_study(dataclasses.replace(config, storage=str(tmp_path / "b.journal")), QuadraticRecipe()).study
    assert [t.params for t in sorted(again.get_trials(), key=lambda t: t.number)] == [t.params for t in trials]
    plain = run_study(dataclasses.replace(config, storage=str(tmp_path / "c.journal"), ahead=False),
                      QuadraticRecipe()).study
    plain_trials = sorted(plain.get_trials(), key=lambda t: t.number)
    assert [t.state for t in plain_trials] == [TrialState.COMPLETE] * 15
    assert all(b.datetime_start >= a.datetime_complete for a, b in zip(plain_trials, plain_trials[1:]))


def test_the_protocol_fills_in_what_the_command_line_leaves_out():
    """``--protocol measured`` (the default) and ``paper`` give --episodes, --trials and --validation-episodes
    where they are not given; K is 1 on a scenario file and with the ROS backend; given values stay."""
    from fabgen.cli import _parser
    from fabgen.tune.cli import _protocol_defaults
    from fabgen.tune.objective import TUNING_PROTOCOLS
    from fabgen.tune.selection import VALIDATION_EPISODES

    def resolved(*argv: str, fixed: bool = False) -> tuple:
        args = _parser().parse_args(["tune", "planner", *argv])
        _protocol_defaults(args, fixed)
        return args.episodes, args.trials, args.validation_episodes

    k, n = TUNING_PROTOCOLS["measured"]
    assert resolved() == (k, n, VALIDATION_EPISODES)
    assert resolved("--protocol", "paper") == (1, 60, 0)
    assert resolved(fixed=True) == (1, n, VALIDATION_EPISODES)
    assert resolved("--backend", "ros") == (1, n, VALIDATION_EPISODES)
    assert resolved("--protocol", "paper", "--trials", "7", "--episodes", "3", "--validation-episodes", "4") == (3, 7, 4)
