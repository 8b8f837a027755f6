"""The workers of a study: trials run in this process or in local worker processes, heartbeats, signals, and
what happens to the trials of a worker that dies or is stopped.

Crashes: every running trial records a heartbeat each ``heartbeat`` seconds; a RUNNING trial whose last
heartbeat is older than ``grace_period`` belongs to a dead worker, and the next worker that checks
(at most once per heartbeat interval, before a trial and while it waits) marks it FAIL, and Optuna's
:class:`~optuna.storages.RetryHeartbeatStaleTrialCallback` enqueues a copy with the same parameters
(``system_attrs["failed_trial"]``, up to :data:`MAX_RETRY` times, so a parameter set that kills its worker
each time cannot stall the study). A worker records itself (``user_attrs["worker"]``) right after the
first heartbeat of its trial; a RUNNING trial without one for the grace period lost its process in between
and is retried the same way. On a journal file the storage knows each running trial's worker process and
decides by its death instead of its heartbeat (:class:`fabgen.tune.storage.FabgenJournalStorage`). A local
worker that dies is noticed at once by the main process, which does the same without waiting for the grace
period; a worker whose main process dies stops as on SIGTERM
(:func:`fabgen.tune.processes.die_with_parent`).

Interruption: SIGINT and SIGTERM of the main process reach every worker (the main process forwards them).
A worker stops at the next safe point (inside the objective, or between two storage operations, never in
the middle of one), marks its running trial FAIL with ``user_attrs["interrupted"]`` (not counted; an
enqueued trial, the manual one or a retry, is enqueued again) and exits; the main process waits
:data:`STOP_TIMEOUT_S` for them, kills the rest and marks their trials the same way. No trial is left
RUNNING and every finished trial stays in the storage; rerunning the command resumes the study.

Local workers (``jobs > 1``) are forked on Linux (spawned elsewhere): a forked worker starts with the
modules the main process has already imported, where a spawned one imports fabgen, MuJoCo and Optuna again
(docs/tuning.md, *Faster trials*, has what that costs). The main process closes its storage
connections before forking (SQLite's and a database driver's connections must not cross a fork) and
reopens them on next use.
"""

from __future__ import annotations

import datetime
import functools
import logging
import math
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import signal
import socket
import sys
import threading
import time
import warnings
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, Callable, Iterator

import optuna
from optuna.exceptions import UpdateFinishedTrialError
from optuna.storages import RDBStorage
from optuna.trial import FrozenTrial, TrialState

from fabgen.tune.accounting import FailureStreakError, check_streak, counted, failure_streak, has_slot
from fabgen.tune.objective import Evaluation, Objective, ObjectiveRecipe, Pruned, trial_constraints
from fabgen.tune.samplers import make_pruner, make_sampler, worker_seed
from fabgen.tune.journal import JournalError, sync_all
from fabgen.tune.search_space import suggest
from fabgen.tune.processes import FORKS, die_with_parent
from fabgen.tune.storage import (PROCESS_ATTR, WORKER_ATTRS, Storage, StudyError, open_storage, server_lost,
                                 server_lost_error)

if TYPE_CHECKING:
    from fabgen.tune.study import StudyConfig

#: Seconds a waiting worker sleeps between two looks at the study.
POLL_S = 0.2
#: Seconds a worker with no trial left to claim first sleeps before it looks whether the trials in flight (another
#: worker's) completed the study; doubled at each look up to :data:`POLL_S` (the study's end is seen within an
#: episode or so, and a long wait asks the storage no more often than ``POLL_S``).
END_POLL_S = 0.01
#: Seconds the workers get after a signal to record their trials before they are killed.
STOP_TIMEOUT_S = 10
#: Exit status of a worker process stopped by :class:`~fabgen.tune.accounting.FailureStreakError`.
EXIT_FAILURE_STREAK = 3
#: How local workers start (module docstring): fork on Linux, spawn elsewhere (fork is unsafe on macOS).
START_METHOD = "fork" if FORKS else "spawn"

_log = logging.getLogger("fabgen.tune")



class Signals:
    """SIGINT and SIGTERM as a request to stop.

    The first signal is recorded; it raises :class:`KeyboardInterrupt` at once only inside
    :meth:`interruptible` (the objective, waits), elsewhere at the next :meth:`check`, so that no storage
    operation is cut in the middle. Later signals are ignored (the trials are being recorded)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._raise = False
        self._previous: dict[int, Any] = {}

    def install(self) -> "Signals":
        """Handle the signals in this thread, and unblock them: a worker starts with them blocked, so one sent
        while it started is delivered now (only possible in the main thread; elsewhere a no-op)."""
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
            signal.pthread_sigmask(signal.SIG_UNBLOCK, self.SIGNALS)
        return self

    def restore(self) -> None:
        """Put the previous handlers back."""
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            return
        self.signum = signum
        if self._raise:
            raise KeyboardInterrupt

    def check(self) -> None:
        """Raise :class:`KeyboardInterrupt` if a signal arrived."""
        if self.signum is not None:
            raise KeyboardInterrupt

    @contextmanager
    def interruptible(self) -> Iterator[None]:
        """A block that a signal interrupts at once."""
        self._raise = True
        try:
            self.check()
            yield
        finally:
            self._raise = False

    def sleep(self, seconds: float) -> None:
        """An interruptible sleep."""
        with self.interruptible():
            time.sleep(seconds)

    def exit_status(self) -> int:
        """``128 + signal`` (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + (self.signum or signal.SIGINT)


@contextmanager
def _children_ignore_signals() -> Iterator[None]:
    """Start child processes with SIGINT and SIGTERM blocked and ignored: a signal sent to a worker before it
    installs its handlers stays pending until :meth:`Signals.install` unblocks it, and one sent to this
    process meanwhile stays pending too."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()  # it unblocks the signals itself when it starts
    sigs = set(Signals.SIGNALS)
    signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in sigs}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, sigs)


# --------------------------------------------------------------------------------------------- trials

def worker_id(pid: int | None = None) -> str:
    """``host:pid`` of a worker process (``user_attrs["worker"]`` of its trials)."""
    return f"{socket.gethostname()}:{os.getpid() if pid is None else pid}"


class _Heartbeat:
    """Records a trial's heartbeat now and then every ``interval`` seconds in a thread, while in the block."""

    def __init__(self, storage: Storage, trial_id: int, interval: int) -> None:
        self.storage, self.trial_id, self.interval = storage, trial_id, interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"heartbeat-{trial_id}", daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.storage.record_heartbeat(self.trial_id)
            except UpdateFinishedTrialError:   # it finished as the beat was due (or another worker failed it)
                return
            except Exception as e:
                if server_lost(self.storage, e):   # the run ends on it, in one line (server_lost_error), not here
                    return
                _log.warning("heartbeat of trial id %d not recorded: %s", self.trial_id, e)   # busy: try again

    def __enter__(self) -> "_Heartbeat":
        self.storage.record_heartbeat(self.trial_id)
        self._thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        self._thread.join()

    @contextmanager
    def owned(self) -> Iterator["_Heartbeat"]:
        """A block that ends this (running) heartbeat with it."""
        try:
            yield self
        finally:
            self.__exit__(None, None, None)


def _enqueued(trial: FrozenTrial) -> bool:
    """Whether a trial came from the queue with its parameters (the manual trial, a retry)."""
    return "fixed_params" in trial.system_attrs or "failed_trial" in trial.system_attrs


def _requeue(study: optuna.Study, trial: FrozenTrial) -> None:
    """Enqueue a copy of ``trial`` with its parameters (bookkept as Optuna's retries are)."""
    system_attrs = {**{k: v for k, v in trial.system_attrs.items() if k not in WORKER_ATTRS},
                    "failed_trial": trial.system_attrs.get("failed_trial", trial.number),
                    "retry_history": [*trial.system_attrs.get("retry_history", []), trial.number]}
    study.add_trial(optuna.trial.create_trial(
        state=TrialState.WAITING, params=trial.params, distributions=trial.distributions,
        user_attrs={k: v for k, v in trial.user_attrs.items() if k not in ("worker", "interrupted")},
        system_attrs=system_attrs))


def _abandon(study: optuna.Study, storage: Storage, trial_id: int) -> None:
    """Mark a RUNNING trial FAIL with ``user_attrs["interrupted"]`` (an enqueued one goes back in the queue)."""
    trial = storage.get_trial(trial_id)
    if trial.state != TrialState.RUNNING:
        return
    try:
        storage.set_trial_user_attr(trial_id, "interrupted", True)
        storage.set_trial_state_values(trial_id, TrialState.FAIL)
    except UpdateFinishedTrialError:
        return
    if _enqueued(trial):
        _requeue(study, trial)


def _retry_dead(study: optuna.Study, storage: Storage, trial_id: int) -> None:
    """Mark a RUNNING trial of a dead worker FAIL and let the storage's retry callback enqueue a copy."""
    try:
        if not storage.set_trial_state_values(trial_id, TrialState.FAIL):
            return
    except UpdateFinishedTrialError:
        return
    callback = storage.get_heartbeat_stale_trial_callback()
    if callback is not None:
        callback(study, storage.get_trial(trial_id))


def _running_of(study: optuna.Study, workers: set[str]) -> list[FrozenTrial]:
    """RUNNING trials whose ``user_attrs["worker"]`` is one of ``workers``."""
    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
            if t.user_attrs.get("worker") in workers]


def _fail_stale(study: optuna.Study, storage: Storage, grace_s: float) -> None:
    """Fail (and retry) the RUNNING trials of dead workers: those the storage finds stale (a heartbeat older
    than the grace period; on a journal, a worker known to be dead), and those started more than the grace
    period ago that never recorded a worker (a worker sets ``user_attrs["worker"]`` right after its first
    heartbeat, which on a journal also records its process, so such a trial lost its process in between and
    has no heartbeat that could go stale)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)
    now = datetime.datetime.now()
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if "worker" not in t.user_attrs and PROCESS_ATTR not in t.system_attrs and t.datetime_start is not None \
                and (now - t.datetime_start).total_seconds() > grace_s:
            _retry_dead(study, storage, t._trial_id)


def _fail(study: optuna.Study, storage: Storage, trial: optuna.Trial, error: str) -> None:
    """Record an objective failure (``user_attrs["error"]``) as a FAIL trial."""
    _log.warning("trial %d failed: %s", trial.number, error)
    try:
        storage.set_trial_user_attr(trial._trial_id, "error", error[:500])
    except UpdateFinishedTrialError:
        return
    study.tell(trial, state=TrialState.FAIL, skip_if_finished=True)


def trial_values(ev: Evaluation, objectives: tuple[str, ...]) -> float | list[float]:
    """What a trial tells Optuna: the weighted cost (no ``objectives``), or the values of ``objectives`` in
    order; ``ValueError`` for an objective the evaluation did not compute."""
    if not objectives:
        return float(ev.cost)
    missing = [name for name in objectives if name not in ev.values]
    if missing:
        raise ValueError(f"the objective computed no value for {', '.join(missing)} (it gave "
                         f"{', '.join(ev.values) or 'only the weighted cost'})")
    return [float(ev.values[name]) for name in objectives]


def _run_trial(study: optuna.Study, storage: Storage, trial: optuna.Trial, objective: Objective,
               config: StudyConfig, signals: Signals, params: Any = None,
               ahead: "_Ahead | None" = None, beat: "_Heartbeat | None" = None) -> None:
    """Sample (unless ``params`` were sampled already), evaluate and record one trial: COMPLETE with its cost
    (or objective values), PRUNED when the pruner stops it, FAIL on an objective error or a non-finite value,
    FAIL ``interrupted`` on a signal (then KeyboardInterrupt is raised again). ``ahead`` (:class:`_Ahead`)
    starts once this trial's parameters are in the storage and is joined before its result is: the next
    trial is sampled while this one runs, always with this one running. ``beat``: the trial's heartbeat, already
    running (a trial claimed ahead), stopped here when it ends; else one starts here."""
    with _Heartbeat(storage, trial._trial_id, config.heartbeat) if beat is None else beat.owned():
        try:
            if params is None:
                with storage.batched_writes():
                    storage.set_trial_user_attr(trial._trial_id, "worker", worker_id())
                    params = suggest(trial, config.table)
            if ahead is not None:
                ahead.start()
            with signals.interruptible():
                try:
                    if config.pruner is None:
                        ev = objective(params)
                    else:
                        ev = objective(params, report=functools.partial(_report, trial))
                finally:
                    if ahead is not None:
                        ahead.join()
            with storage.batched_writes():   # one journal append
                storage.set_trial_user_attr(trial._trial_id, "metrics", {
                    k: float(v) if math.isfinite(float(v)) else None for k, v in ev.metrics.items()})
                storage.set_trial_user_attr(trial._trial_id, "planner_failed", bool(ev.failed))
                for name, value in trial_constraints(ev, config.objectives).items():   # TPE ranks infeasible last
                    trial.set_constraint(name, value)
            told = trial_values(ev, config.objectives)
        except Pruned:   # its intermediate costs are stored; Optuna records the last one as its value
            study.tell(trial, state=TrialState.PRUNED, skip_if_finished=True)
            return
        except KeyboardInterrupt:
            _abandon(study, storage, trial._trial_id)
            raise
        except UpdateFinishedTrialError:  # another worker took it for dead and retries it
            _log.warning("trial %d was failed by another worker while it ran (no heartbeat for the grace "
                         "period); a copy of it is retried", trial.number)
            return
        except Exception as e:
            if server_lost(storage, e):   # nothing can be recorded: the run ends, the resume retries the trial
                raise
            _fail(study, storage, trial, f"{type(e).__name__}: {e}")
            return
        if isinstance(told, float) and not math.isfinite(told):
            _fail(study, storage, trial, f"the objective returned the cost {told}")
        elif isinstance(told, list) and not all(math.isfinite(v) for v in told):
            _fail(study, storage, trial, f"the objective returned the values "
                                         f"{dict(zip(config.objectives, told))}")
        else:
            study.tell(trial, told, skip_if_finished=True)


def _report(trial: optuna.Trial, step: int, value: float) -> bool:
    """Record the intermediate cost ``value`` of ``trial`` at ``step``; whether the pruner stops the trial."""
    trial.report(value, step)
    return trial.should_prune()


def _slot_left(trials: list[FrozenTrial], config: StudyConfig) -> bool:
    """Whether the study has room for one more trial of this worker, after the queued ones (:func:`has_slot`)."""
    waiting = [t.number for t in trials if t.state == TrialState.WAITING]
    return has_slot(trials, min(waiting, default=math.inf), config.n_trials)


def _claim(study: optuna.Study, storage: Storage, config: StudyConfig) -> optuna.Trial | None:
    """Ask the study for a trial that may run (:func:`has_slot`); None when another worker was first: a queued
    trial then goes back to the queue with its parameters, a new one is given up (FAIL, ``user_attrs["surplus"]``,
    not counted; an empty WAITING trial would be popped before a later retry and run new samples in its
    place)."""
    trial = study.ask()
    fixed = "fixed_params" in storage.get_trial_system_attrs(trial._trial_id)
    if has_slot(study.get_trials(deepcopy=False), trial.number, config.n_trials, fixed=fixed):
        return trial
    if fixed:
        storage.set_trial_state_values(trial._trial_id, TrialState.WAITING)
    else:
        storage.set_trial_user_attr(trial._trial_id, "surplus", True)
        storage.set_trial_state_values(trial._trial_id, TrialState.FAIL)
    return None


class _Ahead:
    """The next trial of a worker, claimed (:func:`_claim`) and sampled in a thread while the current trial's
    episodes run: they run in C without the interpreter's lock (:mod:`fabgen.sim.c_episode`), so the
    sampling's cost is hidden behind them. The thread starts once the current trial's parameters are stored
    and is joined before its result is (:func:`_run_trial`), so the next trial is always sampled with the
    current one running, as the constant liar sees a second worker's trial: the study is the same from run
    to run. Nothing is claimed when no slot would be left for it."""

    def __init__(self, study: optuna.Study, storage: Storage, config: StudyConfig) -> None:
        self.study, self.storage, self.config = study, storage, config
        self.claimed: tuple[optuna.Trial, Any] | None = None
        self.error: BaseException | None = None
        #: the claimed trial's heartbeat until its own run takes it (:meth:`handover`): a worker that dies
        #: before running it leaves a trial that is retried like any of a dead worker
        self._beat: _Heartbeat | None = None
        self._thread = threading.Thread(target=self._run, name="next-trial", daemon=True)

    def _run(self) -> None:
        try:
            if not _slot_left(self.study.get_trials(deepcopy=False), self.config):
                return
            trial = _claim(self.study, self.storage, self.config)
            if trial is None:
                return
            self.claimed = (trial, None)
            self._beat = _Heartbeat(self.storage, trial._trial_id, self.config.heartbeat).__enter__()
            with self.storage.batched_writes():
                self.storage.set_trial_user_attr(trial._trial_id, "worker", worker_id())
                self.claimed = (trial, suggest(trial, self.config.table))
        except BaseException as e:   # raised again by the worker, after the current trial is recorded
            self.error = e

    def start(self) -> None:
        self._thread.start()

    def join(self) -> None:
        if self._thread.ident is not None:
            self._thread.join()

    def handover(self) -> "_Heartbeat | None":
        """The claimed trial's running heartbeat, for its run to stop when it ends (none is left here)."""
        beat, self._beat = self._beat, None
        return beat

    def release(self) -> None:
        """Stop the claimed trial's heartbeat (it is abandoned)."""
        beat = self.handover()
        if beat is not None:
            beat.__exit__(None, None, None)


def work(study: optuna.Study, storage: Storage, objective: Objective, config: StudyConfig, since: int,
          signals: Signals, on_trial: Callable[[optuna.Study], None] | None = None, ahead: bool = False) -> None:
    """One worker: run trials until the study has ``config.n_trials`` finished trials (:func:`counted`);
    ``ahead``: sample each next trial while the current one runs (:class:`_Ahead`).

    Trials of dead workers are looked for at most once per heartbeat interval: a trial counts as dead only
    after the grace period of several intervals, so looking more often finds nothing sooner.

    Raises KeyboardInterrupt on a signal (its trial, and a next one claimed ahead, recorded as interrupted) and
    FailureStreakError. Nothing is claimed ahead during a streak of failures, so a streak that ends the run
    leaves only the failed trials (but with ``max_failure_streak`` 1, the trial claimed while the failing one
    ran, recorded as interrupted)."""
    looked = -math.inf
    idle = END_POLL_S   # the next sleep of a worker with nothing left to claim
    previous: _Ahead | None = None   # what claimed the next trial ahead (its params None: unsampled)
    with warnings.catch_warnings():  # heartbeats are recorded by _run_trial, not by Study.optimize
        warnings.filterwarnings("ignore", message="Heartbeat of storage", category=UserWarning)
        # --sampler cmaes ignores the constraints by design (fabgen.tune.objective.SAMPLERS); said once, in the docs
        warnings.filterwarnings("ignore", message="Constraints have been set, but CmaEsSampler", category=UserWarning)
        try:
            while True:
                signals.check()
                if time.monotonic() - looked >= config.heartbeat:
                    _fail_stale(study, storage, config.grace_s)
                    looked = time.monotonic()
                trials = study.get_trials(deepcopy=False)
                if previous is None or previous.claimed is None:
                    if sum(counted(t) for t in trials) >= config.n_trials:
                        return
                    check_streak(trials, since, config.max_failure_streak)
                    if not _slot_left(trials, config):
                        signals.sleep(idle)  # the trials in flight may complete the study
                        idle = min(2 * idle, POLL_S)
                        continue
                    idle = END_POLL_S
                    trial = _claim(study, storage, config)
                    if trial is None:
                        signals.sleep(POLL_S)
                        continue
                    params, beat = None, None
                else:
                    check_streak(trials, since, config.max_failure_streak)
                    trial, params = previous.claimed
                    beat = previous.handover()   # the trial's run ends its heartbeat
                    previous = None
                # in a streak of failures the next trial waits for this one: the streak may end the run
                next_trial = _Ahead(study, storage, config) if ahead and not failure_streak(trials, since) else None
                try:
                    _run_trial(study, storage, trial, objective, config, signals, params, next_trial, beat)
                finally:
                    if next_trial is not None:   # what it claimed is this worker's, whatever happened
                        next_trial.join()
                        previous = next_trial
                if next_trial is not None and next_trial.error is not None:
                    error = next_trial.error
                    if not isinstance(error, Exception) or server_lost(storage, error):
                        raise error
                    # as a sampling error inside the trial's own run: that trial fails, the run goes on
                    if previous is not None and previous.claimed is not None:
                        previous.release()
                        _fail(study, storage, previous.claimed[0], f"{type(error).__name__}: {error}")
                    previous = None
                if on_trial is not None:
                    on_trial(study)
        except BaseException:
            if previous is not None:   # a trial claimed ahead never ran: recorded as interrupted (requeued)
                previous.release()
                if previous.claimed is not None:
                    _abandon(study, storage, previous.claimed[0]._trial_id)
            raise


def _worker_main(url: str, config: StudyConfig, recipe: ObjectiveRecipe, since: int, seed: int,
                 parent: int, objective: Objective | None = None) -> None:
    """Entry point of a worker process of process ``parent``; it stops as on SIGTERM when its parent dies
    (:func:`fabgen.tune.processes.die_with_parent`). ``objective``: the recipe's objective, built by the parent
    before it forked this worker (its scenes compiled once for every worker), else built here. Exits with
    128 + signal after a signal, EXIT_FAILURE_STREAK after a failure streak, 1 after another error (one line on
    stderr); its journal appends are on disk when it exits (:func:`fabgen.tune.journal.sync_all`)."""
    die_with_parent(parent)   # a SIGTERM for a parent already dead stays pending until the handler is in
    signals = Signals().install()
    storage: Storage | None = None
    try:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        storage = open_storage(url, config.heartbeat, config.grace_period)
        study = optuna.load_study(study_name=config.study_name, storage=storage,
                                  sampler=make_sampler(seed, max(1, len(config.objectives)), config.sampler),
                                  pruner=make_pruner(config.pruner))
        if objective is None:
            with signals.interruptible():
                objective = recipe.build()
        work(study, storage, objective, config, since, signals)
    except KeyboardInterrupt:
        sys.exit(signals.exit_status())
    except FailureStreakError:
        sys.exit(EXIT_FAILURE_STREAK)
    except Exception as e:
        if server_lost(storage, e):
            _log.error("fabgen tune worker %s: %s", worker_id(), server_lost_error(url, e))
        else:
            _log.error("fabgen tune worker %s: %s: %s", worker_id(), type(e).__name__, e)
        sys.exit(1)
    finally:   # a worker process leaves by os._exit (multiprocessing): no atexit syncs its journal appends
        try:
            sync_all()
        except JournalError as e:   # said in one line; the worker's own exit status stands
            _log.error("fabgen tune worker %s: %s", worker_id(), e)



def run_processes(url: str, config: StudyConfig, recipe: ObjectiveRecipe, since: int, study: optuna.Study,
                   storage: Storage, signals: Signals, bar: Any, workers: set[str],
                   objective: Objective | None = None) -> None:
    """Run ``config.jobs`` worker processes (:data:`START_METHOD`; their ids go into ``workers``) until they end;
    raises KeyboardInterrupt after a signal (once every worker is gone and no trial of theirs is RUNNING) and
    StudyError when they end short of the total. ``objective``: the recipe's objective built here, which forked
    workers inherit (spawned ones build their own)."""
    ctx = mp.get_context(START_METHOD)
    inherited = objective if START_METHOD == "fork" else None
    procs = [ctx.Process(target=_worker_main, name=f"fabgen-tune-{i}",
                         args=(url, config, recipe, since, worker_seed(config.seed, since, i), os.getpid(), inherited))
             for i in range(config.jobs)]
    if START_METHOD == "fork" and isinstance(storage, RDBStorage):   # no database connection may cross the fork
        storage.engine.dispose()   # (reopened on next use)
    with _children_ignore_signals():
        for p in procs:
            p.start()
    ids = {p.name: worker_id(p.pid) for p in procs}
    workers.update(ids.values())
    dead: dict[str, int] = {}
    while signals.signum is None and any(p.is_alive() for p in procs):
        for p in procs:
            if p.exitcode not in (None, 0) and p.name not in dead:  # retry its trial now
                dead[p.name] = p.exitcode
                for t in _running_of(study, {ids[p.name]}):
                    _retry_dead(study, storage, t._trial_id)
        if bar is not None:
            update_bar(bar, study)
        # back as soon as a worker ends (the study's end is seen at once), else after POLL_S
        mp_connection.wait([p.sentinel for p in procs if p.is_alive()], timeout=POLL_S)
    if signals.signum is not None:
        _stop_workers(procs, signals.signum)
        for t in _running_of(study, set(ids.values())):
            _abandon(study, storage, t._trial_id)
        raise KeyboardInterrupt
    for p in procs:
        p.join()
    codes = {p.name: p.exitcode for p in procs}
    for t in _running_of(study, set(ids.values())):  # a worker that died after the last check
        _retry_dead(study, storage, t._trial_id)
    trials = study.get_trials(deepcopy=False)
    if sum(counted(t) for t in trials) >= config.n_trials:
        for name, code in codes.items():
            if code != 0:
                _log.warning("worker %s (%s) %s; the other workers completed the study", name, ids[name],
                             _describe_exit(code))
        return
    stopped = [code - 128 for code in codes.values() if code - 128 in Signals.SIGNALS]
    if stopped:  # a signal to the workers only
        signals.signum = stopped[0]
        raise KeyboardInterrupt
    check_streak(trials, since, config.max_failure_streak)
    failed = ", ".join(f"{name} {_describe_exit(code)}" for name, code in codes.items() if code != 0)
    raise StudyError(f"the study has {sum(counted(t) for t in trials)} of {config.n_trials} trials but its "
                     f"workers ended ({failed or 'all exited'}); the finished trials are kept and the trials of "
                     f"dead workers are queued again, rerun the command to resume")


def _describe_exit(code: int) -> str:
    """``exited with status N`` or ``was killed by SIGNAME``."""
    if code < 0:
        return f"was killed by {signal.Signals(-code).name}"
    return f"exited with status {code}"


def _stop_workers(procs: list[Any], signum: int) -> None:
    """Forward ``signum`` to the live workers (one still starting keeps it pending until it can handle it)
    and kill those still alive after STOP_TIMEOUT_S."""
    for p in procs:
        if p.is_alive():
            try:
                os.kill(p.pid, signum)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + STOP_TIMEOUT_S
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join()


def progress_bar(config: StudyConfig, done: int) -> Any:
    """A tqdm bar over the study total, or None."""
    if not config.progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=config.n_trials, initial=min(done, config.n_trials), desc=f"tune {config.study_name}",
                unit="trial", dynamic_ncols=True)


def update_bar(bar: Any, study: optuna.Study) -> None:
    """Move the bar to the study's COMPLETE trials and show the best cost so far (the size of the Pareto
    front of a multi-objective study)."""
    trials = study.get_trials(deepcopy=False)
    n = sum(counted(t) for t in trials)
    if len(study.directions) > 1:
        if n:
            bar.set_postfix(front=len(study.best_trials), refresh=False)
    else:
        values = [t.value for t in trials if t.state == TrialState.COMPLETE and t.value is not None
                  and math.isfinite(t.value)]
        if values:
            bar.set_postfix(best=f"{min(values):.4g}", refresh=False)
    bar.update(min(n, bar.total) - bar.n)

