"""The Optuna study: a seeded sampler over the planner's search space, on a storage, run by workers.

* Search space and objectives: the tuned entries of the planner's parameter table (:attr:`StudyConfig.table`;
  Table 1 for a fixed-base planner, plus the base weights on a mobile base), stored with the study
  (``user_attrs["parameters"]``). A study minimizes the weighted cost with TPE, or, with
  :attr:`StudyConfig.objectives`, two or more objective terms at once (a multi-objective study, its objective
  names in ``user_attrs["objectives"]``, the Pareto front in ``Study.best_trials``) with
  :func:`make_sampler`'s multi-objective sampler. Everything below holds for both kinds.
* Trial 0 of a new study is the manual parameter set (``user_attrs["source"] == "manual"``), so "best vs
  manual" is always measured on the same objective; its warm starts follow (:attr:`StudyConfig.initial`,
  :mod:`fabgen.tune.warm_start`).
* The code (``user_attrs["code"]``): the study records the code that measures its trials
  (:func:`fabgen.sources.code_identity`: fabgen's version, the digest of the planner's stages, the scenarios,
  the episode and the objective, and the tuned planner's build id), one entry per stretch of trials with the trial it starts from. Resuming a
  study with other code is refused (its trials measured another planner, scenario or episode), unless
  :attr:`StudyConfig.resume_anyway`, which adds the new code's entry.
* Pruning (``pruner``: ``"median"``, Optuna's :class:`~optuna.pruners.MedianPruner`, or ``"hyperband"``,
  :class:`~optuna.pruners.HyperbandPruner`): the objective reports intermediate costs as it runs (an episode
  objective every few simulated seconds, :data:`fabgen.tune.objective.REPORT_EVERY_S`) and stops a trial the
  pruner rejects (:class:`fabgen.tune.objective.Pruned`); the trial is PRUNED with its last intermediate cost
  and counts towards ``n_trials``. A single-objective study only (Optuna prunes no multi-objective trial).

The storages are :mod:`fabgen.tune.storage`'s, what counts towards a study's total :mod:`fabgen.tune.accounting`'s,
the samplers :mod:`fabgen.tune.samplers`', and how trials run in this process and in worker processes
(heartbeats, crashes, signals) :mod:`fabgen.tune.workers`'.
"""

from __future__ import annotations

import datetime
import functools
import json
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna
from optuna.exceptions import DuplicatedStudyError

from fabgen.params import ARM_TABLE, ParameterTable
from fabgen.sources import code_identity
from fabgen.tune.accounting import counted, study_objectives, study_table
from fabgen.tune.objective import DIRECTION, Objective, ObjectiveRecipe
from fabgen.tune.samplers import DEFAULT_SAMPLER, make_pruner, make_sampler, worker_seed
from fabgen.tune.search_space import tuned_values
from fabgen.tune.warm_start import WarmStart
from fabgen.tune.storage import (GRACE_INTERVALS, HEARTBEAT_INTERVAL_S, Storage, StudyError, database_errors,
                                 open_storage, retry_concurrent, server_lost, server_lost_error, storage_url)
from fabgen.tune.workers import POLL_S, Signals, progress_bar, run_processes, update_bar, work, worker_id

#: Objective failures in a row that stop a run.
MAX_FAILURE_STREAK = 10
#: Seconds a process that did not create the study waits for its creator to initialize it.
INIT_WAIT_S = 10


@dataclass(frozen=True)
class StudyConfig:
    """Where and how long to tune.

    Attributes:
        storage: an SQLite file path or an Optuna RDB URL.
        study_name: the study's name in the storage.
        n_trials: total number of COMPLETE trials the study should have.
        seed: sampler seed (worker ``i`` of a run derives its own seed from it and the trials already done).
        jobs: worker processes on this machine.
        enqueue_manual: make trial 0 of a new study the manual parameters.
        initial: the warm starts of a new study (:mod:`fabgen.tune.warm_start`), enqueued after the manual
            trial in order; a resumed study is left as it is.
        progress: show a progress bar on stderr.
        heartbeat: seconds between two heartbeats of a running trial (every process sharing a study should
            use the same value).
        grace_period: seconds without a heartbeat after which a RUNNING trial counts as dead and is retried
            (``None``: ``GRACE_INTERVALS * heartbeat``).
        max_failure_streak: objective failures in a row that stop the run.
        table: the planner's parameter table; its tuned entries are the search space.
        objectives: names of the objective terms (:data:`fabgen.tune.objective.OBJECTIVES`) a
            multi-objective study minimizes, in the order of its values; empty: the weighted cost alone.
        pruner: ``"median"`` or ``"hyperband"`` (:data:`PRUNERS`) to stop trials whose intermediate costs
            are worse than the other trials'; ``None``: every trial runs to the end.
        resume_anyway: resume a study whose trials were measured by other code (module docstring), recording
            where the code changed; else such a study is refused.
        ahead: with one worker (``jobs`` 1), sample each next trial in a thread while the current trial's
            episodes run (:class:`fabgen.tune.workers._Ahead`: the episodes in C leave the interpreter free, so
            the sampling costs no time); the next trial is then sampled with the current one running, as with
            two workers, the same from run to run. Off for episodes that run in Python in real time (the ROS
            backend), which a sampling thread would delay. Several workers (``jobs`` > 1) keep every core busy
            with episodes already and sample in turn (measured: no gain).
        sampler: the sampler's name (:data:`fabgen.tune.samplers.SAMPLERS`); a resumed study may change it (the
            trials are the storage's, the sampler only proposes the next ones).
    """

    storage: str
    study_name: str
    n_trials: int
    seed: int = 0
    jobs: int = 1
    enqueue_manual: bool = True
    initial: tuple[WarmStart, ...] = ()
    progress: bool = True
    heartbeat: int = HEARTBEAT_INTERVAL_S
    grace_period: int | None = None
    max_failure_streak: int = MAX_FAILURE_STREAK
    table: ParameterTable = ARM_TABLE
    objectives: tuple[str, ...] = ()
    pruner: str | None = None
    resume_anyway: bool = False
    ahead: bool = True
    sampler: str = DEFAULT_SAMPLER

    @property
    def grace_s(self) -> int:
        """The grace period in seconds."""
        return GRACE_INTERVALS * self.heartbeat if self.grace_period is None else self.grace_period


@dataclass(frozen=True)
class StudyOutcome:
    """What :func:`run_study` did.

    Attributes:
        study: the study.
        new_trials: finished trials (:func:`counted`) run by this run's workers (other processes on the study
            not included).
        wall_s: wall time of the run.
        complete: finished trials (:func:`counted`) of the study after the run.
        signal: the signal that interrupted the run (SIGINT for a KeyboardInterrupt), ``None`` if it ran to
            the end.
    """

    study: optuna.Study
    new_trials: int
    wall_s: float
    complete: int
    signal: int | None = None

    @property
    def interrupted(self) -> bool:
        """Whether a signal stopped the run before the study had its total."""
        return self.signal is not None


# --------------------------------------------------------------------------------------------- opening


def open_study(config: StudyConfig, recipe: ObjectiveRecipe, storage: Storage) -> optuna.Study:
    """Create the study in ``storage`` or load it; a loaded study must have been created for the same
    objective.

    Only the process that creates the study initializes it (the manual trial, the parameter table and the
    objective names, then the stored objective); a process that finds it created waits up to
    :data:`INIT_WAIT_S` for that to happen."""
    url = storage_url(config.storage)
    described = json.loads(json.dumps(recipe.describe()))  # as stored: tuples become lists
    code = code_identity(getattr(recipe, "planner_dir", None))
    try:
        study, created = _create_or_load(storage, config)
        if created:
            _initialize(study, storage, config, described, code)
            return study
        stored = study.user_attrs.get("objective")
        deadline = time.monotonic() + INIT_WAIT_S
        while stored is None and time.monotonic() < deadline:
            time.sleep(POLL_S)
            stored = study.user_attrs.get("objective")
        if stored is None:  # its creator stopped before initializing it
            _initialize(study, storage, config, described, code)
            return study
    except database_errors() as e:
        raise StudyError(f"cannot open study {config.study_name!r} in {url}: {e}; check that the storage is "
                         f"writable or pass another --storage") from None
    check_study_kind(study, config, url)
    _check_objective(config, stored, described, url)
    _check_code(study, storage, config, url, code)
    return study


def _code_history(study: optuna.Study) -> list[dict[str, Any]]:
    """The study's ``code`` entries (module docstring); none for a study made before fabgen recorded them."""
    history = study.user_attrs.get("code")
    return history if isinstance(history, list) else []


def _last_code(history: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The code of a study's last stretch of trials (its ``code`` entry without ``from_trial``), or None."""
    return {k: v for k, v in history[-1].items() if k != "from_trial"} if history else None


def _code_words(code: dict[str, Any]) -> str:
    """``fabgen V, sources DIGEST`` (and the planner's build where it is recorded), digests shortened."""
    build = f", planner build {str(code['planner_build'])[:12]}" if code.get("planner_build") else ""
    return f"fabgen {code.get('fabgen')}, sources {str(code.get('sources'))[:12]}{build}"


def _check_code(study: optuna.Study, storage: Storage, config: StudyConfig, url: str, now: dict[str, str]) -> None:
    """Refuse to resume a study whose last trials were measured by other code than ``now`` (or by unrecorded
    code), naming both and the fix; with ``config.resume_anyway`` record ``now`` from the next trial on (read and
    written under the storage's lock: processes resuming together record it once)."""
    last = _last_code(_code_history(study))
    if last == now:
        return
    if not config.resume_anyway:
        was = _code_words(last) if last else "code this fabgen did not record"
        raise StudyError(f"study {config.study_name!r} in {url} was measured by other code ({was}; this is "
                         f"{_code_words(now)}): its trials ran another planner, scenario or episode code. Tune in a "
                         f"new --study or --storage, or pass --resume-anyway to add trials measured by this code "
                         f"(the study records where it changed)")
    with storage.exclusive():
        history = _code_history(study)   # again, under the lock: another process may have recorded it
        if _last_code(history) == now:
            return
        if not history and study.trials:   # the trials so far were measured by code nobody recorded
            history = [{"fabgen": None, "sources": None, "from_trial": 0}]
        entries = [*history, {**now, "from_trial": len(study.get_trials(deepcopy=False))}]
        retry_concurrent(lambda: study.set_user_attr("code", entries))


def _check_objective(config: StudyConfig, stored: dict[str, Any], described: dict[str, Any], url: str) -> None:
    """Refuse a study whose stored objective is not the one asked for, naming what differs."""
    if stored != described:
        diff = {k: (stored.get(k), described.get(k)) for k in sorted(set(stored) | set(described))
                if stored.get(k) != described.get(k)}
        raise StudyError(f"study {config.study_name!r} in {url} was created for another objective "
                         f"(stored vs asked: {diff}); pass the same options to resume it, or another --study "
                         f"or --storage for a new one")


def load_existing_study(config: StudyConfig, recipe: ObjectiveRecipe) -> optuna.Study:
    """The stored study ``config`` names, without running or creating anything (``fabgen tune --pick``); a
    :class:`StudyError` when there is none, or when it is of another kind, table or objective."""
    url = storage_url(config.storage)
    if "://" not in str(config.storage) and not Path(config.storage).expanduser().is_file():
        raise StudyError(f"there is no study storage {config.storage}; tune first (the same command without "
                         f"--pick or --pick-trial), or pass the --storage of the study")
    storage = open_storage(url, config.heartbeat, config.grace_period)
    try:
        study = optuna.load_study(study_name=config.study_name, storage=storage)
    except KeyError:
        names = sorted(s.study_name for s in optuna.get_all_study_summaries(storage))
        raise StudyError(f"there is no study {config.study_name!r} in {url} (it holds: {', '.join(names) or 'none'});"
                         f" tune it first (the same command without --pick or --pick-trial), or name it with "
                         f"--study") from None
    if config.objectives or study_objectives(study):
        check_study_kind(study, config, url)
    _check_objective(config, study.user_attrs.get("objective", {}),
                     json.loads(json.dumps(recipe.describe())), url)
    return study


def _initialize(study: optuna.Study, storage: Storage, config: StudyConfig, described: dict[str, Any],
                code: dict[str, str]) -> None:
    """Set up a new study: the manual trial (with ``config.enqueue_manual``) and the warm starts
    (``config.initial``) into a study that has no trial yet (checked and enqueued in one step on a journal, so
    processes that initialize a study together enqueue them once), the parameter table, the objective names and,
    last (other processes wait for it), the stored objective."""
    if config.enqueue_manual or config.initial:
        with storage.exclusive():
            if not study.get_trials(deepcopy=False):
                if config.enqueue_manual:
                    study.enqueue_trial(tuned_values(config.table.manual_vector(), config.table),
                                        user_attrs={"source": "manual"})
                for start in config.initial:   # a set equal to one enqueued before (the manual set) runs once
                    study.enqueue_trial(tuned_values(start.vector, config.table), skip_if_exists=True,
                                        user_attrs={"source": "warm start", "warm_start": start.label})
    study.set_user_attr("parameters", list(config.table.names))
    if config.objectives:
        study.set_user_attr("objectives", list(config.objectives))
    study.set_user_attr("code", [{**code, "from_trial": 0}])
    study.set_user_attr("objective", described)


def check_study_kind(study: optuna.Study, config: StudyConfig, url: str) -> None:
    """Refuse a stored study of other objectives (single- vs multi-objective, other objective names) or
    another parameter table than ``config`` asks for; the message names the fix."""
    stored = study_objectives(study)
    if stored != tuple(config.objectives):
        def kind(names: tuple[str, ...]) -> str:
            return f"multi-objective ({','.join(names)})" if names else "single-objective (the weighted cost)"

        raise StudyError(f"study {config.study_name!r} in {url} is {kind(stored)}, not {kind(tuple(config.objectives))}"
                         f"; pass {'--objectives ' + ','.join(stored) if stored else 'no --objectives'} to resume it, "
                         f"or another --study or --storage for a new one")
    table = study_table(study)
    if table != config.table:
        raise StudyError(f"study {config.study_name!r} in {url} tunes the {table.n} parameters of another planner's "
                         f"table, not the {config.table.n} of this one; tune this planner in another --study or "
                         f"--storage")


def _create_or_load(storage: Storage, config: StudyConfig) -> tuple[optuna.Study, bool]:
    """The study and whether this call created it (retried while another process creates it)."""
    sampler = make_sampler(config.seed, max(1, len(config.objectives)), config.sampler)
    directions = [DIRECTION] * max(1, len(config.objectives))

    def create_or_load() -> tuple[optuna.Study, bool]:
        try:
            return optuna.create_study(storage=storage, study_name=config.study_name, directions=directions,
                                       sampler=sampler), True
        except DuplicatedStudyError:
            return optuna.load_study(study_name=config.study_name, storage=storage, sampler=sampler), False

    return retry_concurrent(create_or_load)


# --------------------------------------------------------------------------------------------- the run

def run_study(config: StudyConfig, recipe: ObjectiveRecipe, objective: Objective | None = None) -> StudyOutcome:
    """Open (or resume) the study and run it up to ``config.n_trials`` COMPLETE trials; ``objective``: the
    recipe's objective where the caller has built it already (one worker runs it, forked workers inherit it,
    instead of building their own).

    SIGINT and SIGTERM (in the main thread) stop the run cleanly: the outcome names the signal."""
    for name, value in (("--trials", config.n_trials), ("--jobs", config.jobs), ("--heartbeat", config.heartbeat),
                        ("max_failure_streak", config.max_failure_streak)):
        if value < 1:
            raise StudyError(f"{name} must be at least 1, got {value}")
    if config.grace_s <= config.heartbeat:
        raise StudyError(f"the grace period ({config.grace_s} s) must be longer than the heartbeat interval "
                         f"({config.heartbeat} s)")
    make_pruner(config.pruner)   # an unknown name fails here
    make_sampler(config.seed, max(1, len(config.objectives)), config.sampler)   # so does a sampler's
    planner_dir = getattr(recipe, "planner_dir", None)
    if planner_dir is not None:
        from fabgen.tune.objective import planner_table

        table = planner_table(planner_dir)
        if table != config.table:   # e.g. a mobile planner tuned with the fixed-base default
            raise StudyError(f"the planner in {planner_dir} has {table.n} parameters ({', '.join(table.names[-3:])} "
                             f"last), the study config {config.table.n}: pass StudyConfig(table=planner_table(dir))")
    if config.pruner is not None and config.objectives:
        raise StudyError(f"--pruner {config.pruner}: Optuna prunes single-objective trials only; leave out --pruner "
                         f"for a multi-objective study (--objectives)")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    url = storage_url(config.storage)
    signals = Signals().install()
    try:
        storage = open_storage(url, config.heartbeat, config.grace_period)
        study = open_study(config, recipe, storage)
        trials = study.get_trials(deepcopy=False)
        since, start = len(trials), sum(counted(t) for t in trials)
        t0, began = time.perf_counter(), datetime.datetime.now()
        bar = progress_bar(config, start)
        workers = {worker_id()}
        try:
            signals.check()
            if start >= config.n_trials:
                pass  # nothing to add (a smaller --trials than the study has is not an error)
            elif config.jobs == 1:
                study = optuna.load_study(study_name=config.study_name, storage=storage,
                                          sampler=make_sampler(worker_seed(config.seed, since, 0),
                                                               max(1, len(config.objectives)), config.sampler),
                                          pruner=make_pruner(config.pruner))
                built_here = objective is None
                if built_here:
                    with signals.interruptible():
                        objective = recipe.build()
                try:
                    work(study, storage, objective, config, since, signals,
                         on_trial=None if bar is None else functools.partial(update_bar, bar), ahead=config.ahead)
                finally:   # an objective that holds a resource (the ROS backend's node and context) frees it now
                    close = getattr(objective, "close", None) if built_here else None
                    if close is not None:
                        close()
            else:
                run_processes(url, config, recipe, since, study, storage, signals, bar, workers, objective)
        except KeyboardInterrupt:
            signals.signum = signals.signum or signal.SIGINT
        except database_errors() as e:
            if server_lost(storage, e):
                raise server_lost_error(url, e) from None
            raise StudyError(f"the study storage {url} failed: {e}; the finished trials are kept, rerun the "
                             f"command to resume") from None
        finally:
            if bar is not None:
                update_bar(bar, study)
                bar.close()
        trials = study.get_trials(deepcopy=False)
        new = sum(counted(t) and t.user_attrs.get("worker") in workers and t.datetime_complete >= began
                  for t in trials)
        return StudyOutcome(study=study, new_trials=new, wall_s=time.perf_counter() - t0,
                            complete=sum(counted(t) for t in trials), signal=signals.signum)
    finally:
        signals.restore()

