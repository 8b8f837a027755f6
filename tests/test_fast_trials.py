"""The faster-trial levers change no result: explicit contact pairs find the broadphase's contacts, an episode's
intermediate costs are the metrics of its cut trajectory, parameters written in one transaction and a journal
storage give the studies of per-parameter writes and SQLite, a reader of an SQLite study is not blocked by a
writer, and a pruner stops trials that count towards the total."""

from __future__ import annotations

import sqlite3
import time

import mujoco
import numpy as np
import optuna
import pytest
from optuna.trial import TrialState

import _build
from fabgen.params import manual_vector
from fabgen.sim.control import ControlConfig
from fabgen.sim.episode import Simulator
from fabgen.sim.metrics import episode_metrics
from fabgen.sim.policy import PlannerPolicy
from fabgen.scenarios.scenario import ROBOT_SETUPS, make_scenario
from fabgen.scenarios import Table
from fabgen.sim.scene import build_scene
from fabgen.spec import load_robot_for, load_spec
from fabgen.tune.objective import EpisodeRecipe, REPORT_EVERY_S
from fabgen.tune.report import trial_vector
from fabgen.tune.search_space import random_vector, suggest
from fabgen.tune.storage import HEARTBEAT_ATTR, FabgenJournalStorage, StudyError, open_storage, storage_url
from fabgen.tune.study import StudyConfig, run_study

from tune_fakes import QuadraticRecipe

pytestmark = [pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning"),
              pytest.mark.filterwarnings("ignore:Heartbeat of storage:UserWarning")]   # study.ask() of a lost trial


@pytest.fixture(scope="module")
def policy() -> PlannerPolicy:
    """The compiled Panda planner with the 10 obstacle slots of ring and dynamic."""
    return PlannerPolicy(_build.build("panda", 10).dir)


def _contacts(model: mujoco.MjModel, data: mujoco.MjData) -> list[tuple[frozenset, float]]:
    """The contacts as (unordered geom-name pair, distance), sorted."""
    return sorted(((frozenset((model.geom(int(c.geom1)).name, model.geom(int(c.geom2)).name)), float(c.dist))
                   for c in data.contact[:data.ncon]), key=lambda x: (sorted(x[0]), x[1]))


def test_explicit_pairs_find_the_contacts_of_the_broadphase():
    spec = load_spec("panda")
    robot = load_robot_for(spec)
    rng = np.random.default_rng(11)
    world = {"obstacles": np.array([[0.45, 0.0, 0.45, 0.12], [0.3, 0.25, 0.6, 0.1], [0.0, 0.0, 0.2, 0.15],
                                    [0.5, -0.2, 0.3, 0.1]]),
             "moving": [False, True, False, False], "planes": np.array([[0.0, 0.0, 1.0, 0.05], [1.0, 0.0, 0.0, -0.3]]),
             "boxes": np.array([[0.5, 0.3, 0.4, 0.1, 0.1, 0.2, 0.3]]), "table": Table(top=0.0)}
    scenes = {pairs: build_scene(robot, spec, control=ControlConfig(contact_pairs=pairs), **world)
              for pairs in (True, False)}
    assert scenes[True].model.npair > 0 and scenes[False].model.npair == 0
    np.testing.assert_array_equal(scenes[True].robot_geoms, scenes[False].robot_geoms)
    datas = {k: mujoco.MjData(s.model) for k, s in scenes.items()}
    touching = 0
    for _ in range(300):
        q = robot.random_configuration(rng)
        found = {}
        for k, s in scenes.items():
            d = datas[k]
            d.qpos[:] = q
            mujoco.mj_forward(s.model, d)
            found[k] = _contacts(s.model, d)
        assert [p for p, _ in found[True]] == [p for p, _ in found[False]]
        np.testing.assert_allclose([x for _, x in found[True]], [x for _, x in found[False]], rtol=0, atol=1e-12)
        touching += bool(found[True])
    assert touching > 30   # the configurations touch spheres, planes, the box and the table often enough
    # the robot's base fixed to the world touches neither a static sphere nor a plane through it
    base = build_scene(robot, spec, obstacles=np.array([[0.0, 0.0, 0.05, 0.05]]), planes=np.array([[0, 0, 1.0, 0.05]]))
    d = mujoco.MjData(base.model)
    d.qpos[:] = ROBOT_SETUPS["panda"].start
    mujoco.mj_forward(base.model, d)
    assert d.ncon == 0


@pytest.mark.parametrize("scenario, seed, params", [("ring", 0, None), ("dynamic", 0, 4)])
def test_explicit_pairs_leave_episodes_bit_for_bit(policy, scenario, seed, params):
    robot = load_robot_for(policy.spec)
    sc = make_scenario(scenario, robot, seed, 10.0)
    vec = manual_vector() if params is None else random_vector(np.random.default_rng([7, params]))
    runs = {pairs: Simulator(policy.spec, sc, ControlConfig(contact_pairs=pairs), robot=robot).run(policy, vec)
            for pairs in (True, False)}
    a, b = runs[True], runs[False]
    for name in ("q", "qdot", "qddot", "ee", "clearance", "penetration"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.metrics.cost == b.metrics.cost and a.metrics.contact_steps == b.metrics.contact_steps
    assert (a.metrics.contact_steps > 0) == (params is not None)   # the moving spheres are hit


def test_progress_reports_the_metrics_of_the_cut_episode_and_changes_nothing(policy):
    robot = load_robot_for(policy.spec)
    sim = Simulator(policy.spec, make_scenario("ring", robot, 2, 12.0), robot=robot)
    plain = sim.run(policy)
    seen = []
    reported = sim.run(policy, progress=lambda k, m: seen.append((k, m)), progress_every=50)
    assert [k for k, _ in seen] == [50, 100, 150, 200]
    np.testing.assert_array_equal(plain.q, reported.q)
    np.testing.assert_array_equal(plain.clearance, reported.clearance)
    assert plain.metrics.cost == reported.metrics.cost
    for k, m in seen:   # an independent computation on the recorded trajectory cut at step k
        ref = episode_metrics(plain.ee[:k + 1], plain.goal[0], plain.clearance[:k + 1], dt=plain.dt,
                              planner_times=plain.planner_time[:k])
        assert m.steps == k and m.cost == pytest.approx(ref.cost, rel=1e-14)
        assert (m.c_dist, m.c_path, m.c_clear) == pytest.approx((ref.c_dist, ref.c_path, ref.c_clear), rel=1e-14)
    with pytest.raises(Exception, match="progress_every"):
        sim.run(policy, progress=lambda k, m: None)


def _params(storage: str, n: int = 8) -> list[dict]:
    config = StudyConfig(storage=storage, study_name="p", n_trials=n, seed=4, progress=False, enqueue_manual=False)
    return [t.params for t in run_study(config, QuadraticRecipe()).study.get_trials()]


def test_batched_writes_and_the_journal_give_the_same_study(tmp_path, monkeypatch):
    batched = _params(str(tmp_path / "b.db"))
    journal = _params(str(tmp_path / "j.journal"))
    from fabgen.tune import storage

    monkeypatch.setattr(storage.FabgenStorage, "_batchable", False)   # one transaction per parameter
    monkeypatch.setattr(storage.FabgenJournalStorage, "_batchable", False)   # one append per parameter
    single = _params(str(tmp_path / "s.db"))
    journal_single = _params(str(tmp_path / "s.journal"))
    assert len(batched) == 8 and all(len(p) == 18 for p in batched)
    assert batched == single == journal == journal_single


def test_a_journals_batched_writes_are_one_append_and_refused_as_one_by_one(tmp_path):
    """A trial's parameters reach the journal in one write; a parameter the journal refuses (its trial has
    finished meanwhile) raises at the batch's end as it would alone."""
    from fabgen.tune.search_space import suggest

    path = tmp_path / "b.journal"
    store = open_storage(storage_url(path))
    study = optuna.create_study(storage=store, study_name="b")
    trial = study.ask()
    appends = []
    backend = store._backend
    original = backend.append_logs
    backend.append_logs = lambda logs: (appends.append(len(logs)), original(logs))[1]
    with store.batched_writes():
        store.set_trial_user_attr(trial._trial_id, "worker", "here")
        params = suggest(trial)
        trial.set_constraint("contact", 0.0)
    assert appends == [20] and len(trial.params) == 18 and len(params) == 20   # the tuned ones, and two fixed
    stored = optuna.load_study(study_name="b", storage=open_storage(storage_url(path))).trials[0]
    assert stored.user_attrs == {"worker": "here"} and stored.system_attrs["constraints:contact"] == 0.0
    assert optuna.load_study(study_name="b", storage=open_storage(storage_url(path))).trials[0].params == \
        trial.params
    other = study.ask()
    study.tell(other, 1.0)
    with pytest.raises(Exception, match="finished"):
        with store.batched_writes():
            store.set_trial_param(other._trial_id, "x", 0.5, optuna.distributions.FloatDistribution(0, 1))
            store.set_trial_user_attr(other._trial_id, "late", 1)
            store.set_trial_system_attr(other._trial_id, "later", 2)
    # the whole batch was replayed there: nothing of it is left to raise at a later read
    assert len(study.get_trials()) == 2 and store.get_trial(other._trial_id).user_attrs == {}


def test_a_reader_is_not_blocked_by_a_writer(tmp_path, monkeypatch):
    db = tmp_path / "r.db"
    _params(str(db), 2)
    from fabgen.tune import storage as storage_module

    # no lock timeout: a read that waited for the writer's lock would raise "database is locked" at once,
    # which tells a blocked reader from a slow machine without timing anything
    monkeypatch.setattr(storage_module, "SQLITE_TIMEOUT_S", 0)
    storage = open_storage(storage_url(db))
    study = optuna.load_study(study_name="p", storage=storage)
    writer = sqlite3.connect(db, timeout=1)
    writer.isolation_level = None
    writer.execute("BEGIN IMMEDIATE")   # another process holds the write lock
    try:
        assert len(storage.get_all_trials(study._study_id)) == 2
        assert storage.get_trial_system_attrs(study.trials[0]._trial_id) is not None
        with pytest.raises(Exception) as raised:   # the lock timeout of zero does bite a writer
            storage.set_trial_system_attr(study.trials[0]._trial_id, "probe", 1)
        causes, error = [], raised.value
        while error is not None:
            causes.append(str(error))
            error = error.__cause__ or error.__context__
        assert any("database is locked" in c for c in causes), causes
    finally:
        writer.execute("ROLLBACK")
        writer.close()


def test_the_journal_records_heartbeats_and_retries_a_stale_trial(tmp_path):
    path = tmp_path / "h.journal"
    config = StudyConfig(storage=str(path), study_name="h", n_trials=3, seed=0, progress=False, enqueue_manual=False,
                         heartbeat=1)
    run_study(config, QuadraticRecipe())
    storage = open_storage(storage_url(path), heartbeat=1)
    assert isinstance(storage, FabgenJournalStorage)
    study = optuna.load_study(study_name="h", storage=storage)
    assert all(HEARTBEAT_ATTR in t.system_attrs for t in study.trials)   # each trial beat while it ran
    lost = study.ask()   # a worker that took a trial and died: its last heartbeat is 4 s old
    suggest(lost)
    stale = time.time() - 4.0
    storage.set_trial_system_attr(lost._trial_id, HEARTBEAT_ATTR, stale)
    storage.set_trial_user_attr(lost._trial_id, "worker", "elsewhere:1")
    assert storage._get_stale_trial_ids(study._study_id) == [lost._trial_id]
    outcome = run_study(StudyConfig(storage=str(path), study_name="h", n_trials=5, seed=1, progress=False,
                                    heartbeat=1), QuadraticRecipe())
    trials = outcome.study.get_trials()
    assert trials[lost.number].state == TrialState.FAIL
    retry = [t for t in trials if t.system_attrs.get("failed_trial") == lost.number]
    assert len(retry) == 1 and retry[0].params == lost.params and retry[0].state == TrialState.COMPLETE
    assert retry[0].system_attrs[HEARTBEAT_ATTR] > stale + 3.0   # its own heartbeat, not the lost trial's
    assert sum(t.state == TrialState.COMPLETE for t in trials) == 5


def test_two_workers_share_a_journal_study_exactly(tmp_path):
    config = StudyConfig(storage=str(tmp_path / "w.journal"), study_name="w", n_trials=12, seed=3, jobs=2,
                         progress=False)
    outcome = run_study(config, QuadraticRecipe())
    trials = outcome.study.get_trials()
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert outcome.new_trials == 12 and len(complete) == 12
    assert all(t.user_attrs.get("surplus") for t in trials if t not in complete)
    assert len({t.user_attrs["worker"] for t in complete}) == 2   # both workers ran trials
    assert sorted(t.number for t in trials) == list(range(len(trials)))


def test_a_pruner_stops_trials_that_count_towards_the_total(policy, tmp_path):
    recipe = EpisodeRecipe(str(policy.planner.path), "ring", duration=3 * REPORT_EVERY_S)
    config = StudyConfig(storage=str(tmp_path / "m.journal"), study_name="m", n_trials=16, seed=0, progress=False,
                         pruner="median")
    study = run_study(config, recipe).study
    trials = study.get_trials()
    states = [t.state for t in trials]
    assert states.count(TrialState.COMPLETE) + states.count(TrialState.PRUNED) == 16
    assert states.count(TrialState.PRUNED) >= 1
    objective = recipe.build()
    for t in trials:
        if t.state == TrialState.COMPLETE:   # a completed trial reported the costs of its cut episode
            assert sorted(t.intermediate_values) == [0, 1]
        if t.state == TrialState.PRUNED:   # stopped at a report, which reproduces
            step = max(t.intermediate_values)
            seen = []
            objective(trial_vector(t), report=lambda j, v: seen.append(v) or False)
            assert seen[step] == pytest.approx(t.intermediate_values[step], rel=1e-12)
    with pytest.raises(StudyError, match="--pruner must be one of median, hyperband"):
        run_study(StudyConfig(storage=str(tmp_path / "x.db"), study_name="x", n_trials=1, pruner="sometimes"), recipe)
    with pytest.raises(StudyError, match="single-objective trials only"):
        run_study(StudyConfig(storage=str(tmp_path / "y.db"), study_name="y", n_trials=1, pruner="median",
                              objectives=("dist", "path")), recipe)
