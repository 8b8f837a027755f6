"""Trial accounting: which trials count towards a study's total, which may run, and when failures stop a run.

What counts: ``n_trials`` is the study's total of finished trials: COMPLETE ones and, with a pruner
(:attr:`StudyConfig.pruner`), PRUNED ones (a pruned trial is a result: its episodes were cut short because
its intermediate costs were worse than the other trials', see *Pruning* below). A trial whose objective raises or
returns a non-finite cost is FAIL (``user_attrs["error"]``) and does not count, so it does not eat the
budget; ``max_failure_streak`` failures in a row (trials of this run, by completion time) stop the run with
a :class:`FailureStreakError`, so an objective that always fails cannot loop for ever. A planner failure
inside an episode is a COMPLETE trial with the episode runner's worst-case cost.

Exact totals with any number of workers, here or on other machines: a worker starts a trial ``T`` only if
``C + A < n_trials``, with ``C`` the COMPLETE trials and ``A`` the RUNNING and WAITING trials numbered
below ``T`` (for a newly sampled ``T``, also every queued trial with parameters: retries and the manual set
run first); otherwise it gives ``T`` up (a queued trial goes back to the queue, a new one is FAIL with
``user_attrs["surplus"]``, not counted) and waits. Trial numbers are assigned in creation order, so every
trial that finally runs counts all the running ones before it: the study never ends with more than
``n_trials`` COMPLETE trials, and workers only stop once it has them.
"""

from __future__ import annotations

import optuna
from optuna.trial import FrozenTrial, TrialState

from fabgen.params import ARM_TABLE, ParameterTable, table_for_names
from fabgen.tune.storage import StudyError


class FailureStreakError(StudyError):
    """The objective failed ``max_failure_streak`` trials in a row."""



def study_table(study: optuna.Study) -> ParameterTable:
    """The parameter table a study was created for (:data:`~fabgen.params.ARM_TABLE` for a study stored
    before studies recorded it)."""
    return table_for_names(study.user_attrs.get("parameters", ARM_TABLE.names))


def study_objectives(study: optuna.Study) -> tuple[str, ...]:
    """The objective names of a multi-objective study, in the order of its values; empty for a study of the
    weighted cost."""
    return tuple(study.user_attrs.get("objectives", ()))


def counted(trial: FrozenTrial) -> bool:
    """Whether a trial counts towards the total: COMPLETE or PRUNED (failed, interrupted and retried trials
    do not)."""
    return trial.state in (TrialState.COMPLETE, TrialState.PRUNED)


def pruned(trial: FrozenTrial) -> bool:
    """Whether the pruner stopped a trial."""
    return trial.state == TrialState.PRUNED


def interrupted(trial: FrozenTrial) -> bool:
    """Whether a trial was stopped by a signal."""
    return trial.state == TrialState.FAIL and bool(trial.user_attrs.get("interrupted", False))


def objective_failed(trial: FrozenTrial) -> bool:
    """Whether a trial failed because its objective raised or returned a non-finite cost."""
    return trial.state == TrialState.FAIL and "error" in trial.user_attrs


def queued(trial: FrozenTrial) -> bool:
    """Whether a WAITING trial carries its parameters (the manual set, a retry of a lost trial)."""
    return trial.state == TrialState.WAITING and "fixed_params" in trial.system_attrs


def surplus(trial: FrozenTrial) -> bool:
    """Whether a trial was given up before it ran because the study's total was already in flight."""
    return trial.state == TrialState.FAIL and bool(trial.user_attrs.get("surplus", False))


def has_slot(trials: list[FrozenTrial], number: float, total: int, *, fixed: bool = True) -> bool:
    """Whether trial ``number`` may run: ``C + A < total`` (C: finished trials, :func:`counted`; A: RUNNING and
    WAITING trials numbered below it and, for a trial without fixed parameters (``fixed=False``), every queued
    trial with parameters: a retry of a lost trial or the manual set runs before new samples, whatever its
    number)."""
    ahead = sum(counted(t)
                or (t.state in (TrialState.RUNNING, TrialState.WAITING) and t.number < number)
                or (not fixed and t.number > number and queued(t)) for t in trials)
    return ahead < total


def failure_streak(trials: list[FrozenTrial], since: int) -> list[FrozenTrial]:
    """The objective failures after the last COMPLETE trial, among trials numbered ``since`` or higher, in
    order of completion."""
    finished = sorted((t for t in trials if t.number >= since and (counted(t) or objective_failed(t))),
                      key=lambda t: (t.datetime_complete is None, t.datetime_complete, t.number))
    streak: list[FrozenTrial] = []
    for t in reversed(finished):
        if counted(t):
            break
        streak.append(t)
    return streak[::-1]


def check_streak(trials: list[FrozenTrial], since: int, limit: int) -> None:
    """Raise :class:`FailureStreakError` when the last ``limit`` finished trials of this run all failed."""
    streak = failure_streak(trials, since)
    if len(streak) >= limit:
        last = streak[-1]
        raise FailureStreakError(
            f"the objective failed {len(streak)} trials in a row (last: trial {last.number}: "
            f"{last.user_attrs['error']}); fix the objective (planner, scenario, options) and rerun the command "
            f"to resume, the finished trials are kept")

