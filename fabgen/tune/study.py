"""The Optuna study: seeded TPE over the Table 1 search space, on an RDB storage, with local worker processes.

* Storage: a path is an SQLite file (created on first use, so rerunning the same command resumes the study);
  anything with ``://`` is an Optuna RDB URL (e.g. PostgreSQL, for workers on many machines). SQLite gets a
  30 s lock timeout so that several worker processes can share it; heartbeats mark trials of a killed worker
  as failed.
* ``n_trials`` is the study's *total*: a rerun finishes an interrupted study and a larger number extends it.
  The trials still missing are split exactly between ``jobs`` worker processes (``spawn``), each opening the
  same storage with :func:`optuna.load_study`; a guard callback also stops workers of other machines once
  the total is reached (overshoot at most the trials in flight).
* Trial 0 of a new study is the manual parameter set (``user_attrs["source"] == "manual"``), so "best vs
  manual" is always measured on the same objective. Enqueued trials run in the main process before the
  workers start (SQLite cannot keep two processes from claiming the same waiting trial).
* A trial whose objective raises or returns NaN is recorded as FAIL and the study goes on; a planner failure
  inside an episode is a COMPLETE trial with the episode runner's worst-case cost. Ctrl-C stops every worker
  after its current trial is marked FAIL (``user_attrs["interrupted"]``, not counted towards the total);
  every finished trial stays in the storage.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import sqlite3
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import optuna
from optuna.storages import RDBStorage
from optuna.trial import FrozenTrial, TrialState

from fabgen.params import manual_vector
from fabgen.tune.objective import Objective, ObjectiveRecipe
from fabgen.tune.search_space import suggest, tuned_values

#: Seconds between two heartbeats of a running trial, and after which a silent trial counts as failed.
HEARTBEAT_INTERVAL_S = 30
HEARTBEAT_GRACE_S = 90
#: SQLite lock timeout [s] for concurrent workers.
SQLITE_TIMEOUT_S = 30


class StudyError(RuntimeError):
    """A study that cannot be opened or resumed as asked (the message names the fix)."""


@dataclass(frozen=True)
class StudyConfig:
    """Where and how long to tune.

    Attributes:
        storage: an SQLite file path or an Optuna RDB URL.
        study_name: the study's name in the storage.
        n_trials: total number of finished trials the study should have.
        seed: TPE seed (worker ``i`` of a run derives its own seed from it and the trials already done).
        jobs: worker processes on this machine.
        enqueue_manual: make trial 0 of a new study the manual parameters.
        progress: show a progress bar on stderr.
    """

    storage: str
    study_name: str
    n_trials: int
    seed: int = 0
    jobs: int = 1
    enqueue_manual: bool = True
    progress: bool = True


@dataclass(frozen=True)
class StudyOutcome:
    """What :func:`run_study` did."""

    study: optuna.Study
    new_trials: int
    wall_s: float
    interrupted: bool


def storage_url(storage: str | Path) -> str:
    """An RDB URL from a URL (returned as is) or an SQLite file path (made absolute)."""
    s = str(storage)
    if "://" in s:
        return s
    return f"sqlite:///{Path(s).expanduser().resolve()}"


def open_storage(url: str) -> RDBStorage:
    """The RDB storage at ``url``, with a lock timeout for SQLite and heartbeats for stale trials."""
    engine_kwargs: dict[str, Any] = {}
    if url.startswith("sqlite"):
        path = url.split(":///", 1)[-1]
        if path and path != ":memory:":
            parent = Path(path).parent
            if not parent.is_dir():
                raise StudyError(f"the folder {parent} of the study storage does not exist; create it or pass "
                                 f"another --storage")
            _use_wal(path)
            engine_kwargs["creator"] = lambda: _sqlite_connection(path)
        else:
            engine_kwargs["connect_args"] = {"timeout": SQLITE_TIMEOUT_S}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return RDBStorage(url, engine_kwargs=engine_kwargs, heartbeat_interval=HEARTBEAT_INTERVAL_S,
                              grace_period=HEARTBEAT_GRACE_S)
    except Exception as e:  # sqlalchemy / driver errors: bad URL, missing driver, unreachable server
        raise StudyError(f"cannot open the study storage {url!r}: {e}; pass an SQLite file path or a valid "
                         f"Optuna RDB URL (e.g. postgresql://user:pass@host/db)") from None


def _use_wal(path: str) -> None:
    """Switch an SQLite file to write-ahead logging (persistent in the file): concurrent readers do not block
    the writer and a trial's many small commits cost about half as much. Needs a local file system."""
    con = sqlite3.connect(path, timeout=SQLITE_TIMEOUT_S)
    try:
        con.execute("PRAGMA journal_mode=WAL")
    finally:
        con.close()


def _sqlite_connection(path: str) -> sqlite3.Connection:
    """A connection with the lock timeout and ``synchronous=NORMAL``: in WAL mode a commit then skips its
    fsync (checkpoints still sync), which halves the storage's cost per trial; a committed trial survives a
    crash or Ctrl-C of the process, only not a power loss of the machine."""
    con = sqlite3.connect(path, timeout=SQLITE_TIMEOUT_S, check_same_thread=False)
    con.execute("PRAGMA synchronous=NORMAL")
    return con


def make_sampler(seed: int) -> optuna.samplers.TPESampler:
    """Optuna's TPE sampler (defaults as in the paper), seeded; constant liar for parallel workers."""
    return optuna.samplers.TPESampler(seed=seed, constant_liar=True)


def worker_seed(seed: int, trials_done: int, worker: int) -> int:
    """Deterministic seed of worker ``worker`` when the study already has ``trials_done`` trials (a resumed
    study does not replay the random start-up draws of its first run)."""
    return int(np.random.SeedSequence([seed, trials_done, worker]).generate_state(1)[0])


def counted(trial: FrozenTrial) -> bool:
    """Whether a trial counts towards the total: finished, and not failed by an interruption."""
    if trial.state == TrialState.COMPLETE or trial.state == TrialState.PRUNED:
        return True
    return trial.state == TrialState.FAIL and not trial.user_attrs.get("interrupted", False)


def n_counted(study: optuna.Study) -> int:
    """Trials of ``study`` that count towards the total."""
    return sum(counted(t) for t in study.get_trials(deepcopy=False))


def open_study(config: StudyConfig, recipe: ObjectiveRecipe) -> optuna.Study:
    """Create the study or load it; a loaded study must have been created for the same objective."""
    url = storage_url(config.storage)
    storage = open_storage(url)
    described = json.loads(json.dumps(recipe.describe()))  # as stored: tuples become lists
    study = optuna.create_study(storage=storage, study_name=config.study_name, direction="minimize",
                                sampler=make_sampler(config.seed), load_if_exists=True)
    stored = study.user_attrs.get("objective")
    if stored is None:
        study.set_user_attr("objective", described)
        if config.enqueue_manual and not study.get_trials(deepcopy=False):
            study.enqueue_trial(tuned_values(manual_vector()), user_attrs={"source": "manual"})
    elif stored != described:
        diff = {k: (stored.get(k), described.get(k)) for k in sorted(set(stored) | set(described))
                if stored.get(k) != described.get(k)}
        raise StudyError(f"study {config.study_name!r} in {url} was created for another objective "
                         f"(stored vs asked: {diff}); pass the same options to resume it, or another --study "
                         f"or --storage for a new one")
    return study


def optuna_objective(objective: Objective) -> Callable[[optuna.Trial], float]:
    """Wrap an :class:`Objective` for ``study.optimize``: metrics go to ``user_attrs["metrics"]``."""

    def run(trial: optuna.Trial) -> float:
        params = suggest(trial)
        try:
            ev = objective(params)
        except KeyboardInterrupt:
            trial.set_user_attr("interrupted", True)
            raise
        trial.set_user_attr("metrics", {k: float(v) if math.isfinite(float(v)) else None
                                        for k, v in ev.metrics.items()})
        trial.set_user_attr("planner_failed", bool(ev.failed))
        return float(ev.cost)  # NaN: Optuna records the trial as FAIL

    return run


class _StopAtTotal:
    """Callback: stop this worker once the study has ``total`` counted trials (guards other machines)."""

    def __init__(self, total: int) -> None:
        self.total = total

    def __call__(self, study: optuna.Study, trial: FrozenTrial) -> None:
        if n_counted(study) >= self.total:
            study.stop()


def _optimize(url: str, study_name: str, recipe: ObjectiveRecipe, n_trials: int, total: int, seed: int,
              on_trial: Callable[[optuna.Study, FrozenTrial], None] | None = None) -> None:
    """One worker: load the study, build the objective, run up to ``n_trials`` trials."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=study_name, storage=open_storage(url), sampler=make_sampler(seed))
    callbacks: list[Callable[[optuna.Study, FrozenTrial], None]] = [_StopAtTotal(total)]
    if on_trial is not None:
        callbacks.append(on_trial)
    study.optimize(optuna_objective(recipe.build()), n_trials=n_trials, catch=(Exception,), callbacks=callbacks,
                   gc_after_trial=False)


def _worker_main(url: str, study_name: str, recipe: ObjectiveRecipe, n_trials: int, total: int,
                 seed: int) -> None:
    """Entry point of a worker process; Ctrl-C ends it quietly (its trial is already recorded)."""
    try:
        _optimize(url, study_name, recipe, n_trials, total, seed)
    except KeyboardInterrupt:
        pass


def split_trials(remaining: int, jobs: int) -> list[int]:
    """``remaining`` trials split as evenly as possible over ``jobs`` workers (workers with 0 are dropped)."""
    shares = [remaining // jobs + (1 if i < remaining % jobs else 0) for i in range(jobs)]
    return [s for s in shares if s > 0]


def run_study(config: StudyConfig, recipe: ObjectiveRecipe) -> StudyOutcome:
    """Open (or resume) the study and run it up to ``config.n_trials`` counted trials."""
    if config.n_trials < 1:
        raise StudyError(f"--trials must be at least 1, got {config.n_trials}")
    if config.jobs < 1:
        raise StudyError(f"--jobs must be at least 1, got {config.jobs}")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = open_study(config, recipe)
    url = storage_url(config.storage)
    done = start = n_counted(study)
    shares = split_trials(max(0, config.n_trials - done), config.jobs)
    t0 = time.perf_counter()
    bar = _progress_bar(config, done)
    tick = None if bar is None else (lambda s, t: _update_bar(bar, s))
    interrupted = False
    try:
        waiting = len(study.get_trials(deepcopy=False, states=(TrialState.WAITING,)))
        if len(shares) > 1 and waiting:
            # enqueued trials (the manual one) run here first: SQLite cannot stop two processes from
            # claiming the same waiting trial
            _optimize(url, config.study_name, recipe, min(waiting, sum(shares)), config.n_trials,
                      worker_seed(config.seed, done, 0), on_trial=tick)
            done = n_counted(study)
            shares = split_trials(max(0, config.n_trials - done), config.jobs)
        if len(shares) == 1:
            _optimize(url, config.study_name, recipe, shares[0], config.n_trials,
                      worker_seed(config.seed, done, 0), on_trial=tick)
        elif shares:
            interrupted = _run_processes(url, config, recipe, shares, done, study, bar)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            _update_bar(bar, study)
            bar.close()
    return StudyOutcome(study=study, new_trials=n_counted(study) - start, wall_s=time.perf_counter() - t0,
                        interrupted=interrupted)


def _run_processes(url: str, config: StudyConfig, recipe: ObjectiveRecipe, shares: list[int], done: int,
                   study: optuna.Study, bar: Any) -> bool:
    """Run one spawned worker process per share; returns whether Ctrl-C stopped them."""
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_worker_main, name=f"fabgen-tune-{i}",
                         args=(url, config.study_name, recipe, n, config.n_trials, worker_seed(config.seed, done, i)))
             for i, n in enumerate(shares)]
    for p in procs:
        p.start()
    interrupted = False
    try:
        while any(p.is_alive() for p in procs):
            if bar is not None:
                _update_bar(bar, study)
            time.sleep(0.5)
    except KeyboardInterrupt:
        interrupted = True  # the workers got the same SIGINT; let them record their trials
        deadline = time.monotonic() + 30
        for p in procs:
            p.join(max(0.0, deadline - time.monotonic()))
        for p in procs:
            if p.is_alive():
                p.terminate()
    for p in procs:
        p.join()
    failed = [p.name for p in procs if p.exitcode not in (0, None) and not interrupted]
    if failed:
        raise StudyError(f"worker processes {failed} exited with an error (see their output above); the "
                         f"finished trials are kept, rerun the command to resume")
    return interrupted


def _progress_bar(config: StudyConfig, done: int) -> Any:
    """A tqdm bar over the study total, or None."""
    if not config.progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=config.n_trials, initial=min(done, config.n_trials), desc=f"tune {config.study_name}",
                unit="trial", dynamic_ncols=True)


def _update_bar(bar: Any, study: optuna.Study) -> None:
    """Move the bar to the study's counted trials and show the best cost so far."""
    trials = study.get_trials(deepcopy=False)
    n = sum(counted(t) for t in trials)
    values = [t.value for t in trials if t.state == TrialState.COMPLETE and t.value is not None
              and math.isfinite(t.value)]
    if values:
        bar.set_postfix(best=f"{min(values):.4g}", refresh=False)
    bar.update(min(n, bar.total) - bar.n)
