"""The Pareto front of a multi-objective study, and picking one parameter set from it.

A multi-objective study (``fabgen tune --objectives dist,path,clear``) minimizes the objective terms ``f_i``
of :data:`fabgen.tune.objective.OBJECTIVES` together. A trial ``a`` dominates ``b`` when ``f_i(a) <= f_i(b)``
for every objective and ``<`` for one; the front is the set of COMPLETE trials no other trial dominates
(Optuna's ``Study.best_trials``).

Picking (``--pick dist=0.7,path=0.1,clear=0.2``) takes the front trial of least weighted score

    S(t) = sum_i w_i f_i(t) / sum_i w_i

with the weights ``w_i >= 0`` normalized to sum 1, as the paper's weighted objective's weights 0.7 + 0.1 + 0.2
do. The terms are the paper's own normalized ones (distances over the initial goal distance, clearance over the
initial clearance, ``c_time`` over the episode's length), so the paper's weights give exactly the paper's
weighted cost, ``S = 0.7 c_dist + 0.1 c_path + 0.2 c_clear``: the pick is the trial a single-objective study
of that cost would rank first among these trials. With weights ``>= 0`` the least ``S`` of all trials is
reached on the front (a trial that dominates another has a score no higher), so nothing is lost by picking
from the front alone. An objective of the study left out of ``--pick`` has weight 0.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import FrozenTrial, TrialState

from fabgen.params import ParameterTable
from fabgen.tune.objective import OBJECTIVES
from fabgen.tune.report import feasible, trial_counts, trial_vector
from fabgen.tune.accounting import study_objectives, study_table
from fabgen.tune.storage import StudyError


def multi_objectives(study: optuna.Study) -> tuple[str, ...]:
    """The objective names of ``study``; a :class:`StudyError` for a single-objective study, which has one best
    trial and nothing to pick from."""
    objectives = study_objectives(study)
    if not objectives:
        raise StudyError(f"study {study.study_name!r} is single-objective (the weighted cost): its best trial is "
                         f"already in best.yaml; --pick and --pick-trial choose from the Pareto front of a study "
                         f"tuned with --objectives (e.g. --objectives dist,path,clear)")
    return objectives


def front(study: optuna.Study) -> list[FrozenTrial]:
    """The Pareto front, by trial number: the feasible COMPLETE trials no other feasible one dominates (Optuna's
    front of a constrained study, :data:`fabgen.tune.objective.CONSTRAINTS`), or where no trial is feasible the
    front of all COMPLETE trials."""
    from optuna.study._multi_objective import _get_pareto_front_trials_by_trials

    multi_objectives(study)
    trials = study.best_trials or _get_pareto_front_trials_by_trials(study.get_trials(deepcopy=False), study.directions)
    return sorted(trials, key=lambda t: t.number)


def values_of(trial: FrozenTrial, objectives: tuple[str, ...]) -> dict[str, float]:
    """A trial's objective values by name."""
    return {name: float(v) for name, v in zip(objectives, trial.values)}


def parse_pick(text: str, objectives: tuple[str, ...]) -> dict[str, float]:
    """``"dist=0.7,path=0.1,clear=0.2"`` -> the weights of ``objectives`` (the study's), normalized to sum 1;
    objectives not named get 0. Errors name the bad item: a name that is no objective or not one of the
    study's, a value that is not a finite number >= 0, a name given twice, weights that are all 0."""
    weights = {name: 0.0 for name in objectives}
    seen: set[str] = set()
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep:
            raise StudyError(f"bad --pick item {item!r}; write NAME=WEIGHT items, e.g. --pick "
                             f"{','.join(f'{n}=1' for n in objectives)}")
        if key not in OBJECTIVES:
            raise StudyError(f"--pick {item}: unknown objective {key!r}; the objectives are {', '.join(OBJECTIVES)}")
        if key not in objectives:
            raise StudyError(f"--pick {item}: the study does not minimize {key}; its objectives are "
                             f"{', '.join(objectives)}")
        if key in seen:
            raise StudyError(f"--pick: {key} is given twice; give each weight once")
        seen.add(key)
        try:
            w = float(value)
        except ValueError:
            raise StudyError(f"--pick {item}: the weight {value.strip()!r} of {key} is not a number; give a number "
                             f">= 0, e.g. {key}=0.5") from None
        if not math.isfinite(w) or w < 0:
            raise StudyError(f"--pick {item}: a weight must be a finite number >= 0, got {value.strip()}")
        weights[key] = w
    total = sum(weights.values())
    if total <= 0:
        raise StudyError(f"--pick {text}: every weight is 0; give at least one objective a positive weight")
    return {name: w / total for name, w in weights.items()}


def weighted_score(values: dict[str, float], weights: dict[str, float]) -> float:
    """``S = sum_i w_i f_i`` over the weighted objectives (``weights`` as :func:`parse_pick` returns them)."""
    return float(sum(w * values[name] for name, w in weights.items()))


def pick_weighted(study: optuna.Study, weights: dict[str, float]) -> FrozenTrial:
    """The front trial of least :func:`weighted_score` (the lowest trial number among equal scores)."""
    objectives = multi_objectives(study)
    trials = front(study)
    if not trials:
        raise StudyError(f"study {study.study_name!r} has no completed trial yet; run the study first")
    return min(trials, key=lambda t: (weighted_score(values_of(t, objectives), weights), t.number))


def pick_trial(study: optuna.Study, number: int) -> FrozenTrial:
    """Trial ``number``, which must be COMPLETE and on the front (a dominated trial is worse than another one
    in every objective, so picking it is a mistake)."""
    trials = {t.number: t for t in study.get_trials(deepcopy=False)}
    numbers = [t.number for t in front(study)]
    if number not in trials:
        raise StudyError(f"--pick-trial {number}: study {study.study_name!r} has no trial {number} (its trials are "
                         f"0..{len(trials) - 1}); pick one of the front: {numbers}")
    trial = trials[number]
    if trial.state != TrialState.COMPLETE:
        raise StudyError(f"--pick-trial {number}: trial {number} is {trial.state.name}, not COMPLETE; pick one of "
                         f"the front: {numbers}")
    if number not in numbers:
        raise StudyError(f"--pick-trial {number}: trial {number} is not on the Pareto front (another trial is at "
                         f"least as good in every objective); pick one of the front: {numbers}")
    return trial


def front_entry(trial: FrozenTrial, objectives: tuple[str, ...], table: ParameterTable) -> dict[str, Any]:
    """One trial as plain data: number, objective values, metrics, parameters."""
    return {"trial": trial.number, "values": values_of(trial, objectives),
            "metrics": dict(trial.user_attrs.get("metrics", {})),
            "planner_failed": bool(trial.user_attrs.get("planner_failed", False)),
            "feasible": feasible(trial), "source": trial.user_attrs.get("source"),
            "params": table.as_dict(trial_vector(trial, table))}


def front_summary(study: optuna.Study) -> dict[str, Any]:
    """Counts, the objectives, the front and the manual trial of a multi-objective study, as plain data."""
    objectives = multi_objectives(study)
    table = study_table(study)
    trials = front(study)
    manual = next((t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
                   if t.user_attrs.get("source") == "manual"), None)
    out = trial_counts(study)
    out.update({"objectives": list(objectives), "directions": ["minimize"] * len(objectives),
                "front": [front_entry(t, objectives, table) for t in trials],
                "manual": None if manual is None else front_entry(manual, objectives, table),
                "manual_on_front": manual is not None and manual.number in {t.number for t in trials}})
    return out


def write_front_csv(summary: dict[str, Any], path: Path) -> Path:
    """The front as CSV: one row per trial, its objective values, whether its planner failed, its tuned
    parameters."""
    objectives = summary["objectives"]
    names = list(summary["front"][0]["params"]) if summary["front"] else []
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["trial", *objectives, "planner_failed", *names])
        for e in summary["front"]:
            writer.writerow([e["trial"], *(repr(e["values"][n]) for n in objectives), int(e["planner_failed"]),
                             *(e["params"][n] for n in names)])
    return path


def front_table(summary: dict[str, Any], picked: int | None = None) -> str:
    """Plain-text table of the front: one row per trial and its objective values; the manual trial is marked,
    or listed first when it is not on the front."""
    objectives = summary["objectives"]
    rows = [f"{'trial':>8s} " + " ".join(f"{n:>10s}" for n in objectives)]
    manual = summary["manual"]
    if manual is not None and not summary["manual_on_front"]:
        rows.append(f"{'manual':>8s} " + " ".join(f"{manual['values'][n]:>10.4g}" for n in objectives)
                    + "  (manual parameters, not on the front)")
    for e in summary["front"]:
        marks = [m for m, on in (("manual", e["source"] == "manual"), ("picked", e["trial"] == picked)) if on]
        rows.append(f"{e['trial']:>8d} " + " ".join(f"{e['values'][n]:>10.4g}" for n in objectives)
                    + (f"  <- {', '.join(marks)}" if marks else ""))
    return "\n".join(rows)
