"""What a study found: the best-vs-manual summary, its table, and the C header snippet of the best values.

Vectors, names and the header's order come from the planner's parameter table (:func:`study_table` of the
study, or the table passed in); a multi-objective study's front is reported by :mod:`fabgen.tune.pareto`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import optuna
from optuna.trial import FrozenTrial, TrialState

from fabgen.codegen.render import c_double
from fabgen.params import ARM_TABLE, ParameterTable
from fabgen.tune.search_space import vector_from_trial_params
from fabgen.tune.accounting import counted, interrupted, objective_failed, study_objectives, study_table, surplus
from fabgen.tune.storage import StudyError

#: metrics shown in the best-vs-manual table, in this order (when the objective reports them)
TABLE_METRICS = ("c_dist", "c_path", "c_clear", "success", "contact_steps", "final_distance")


def finite_complete(study: optuna.Study) -> list[FrozenTrial]:
    """COMPLETE trials with a finite cost (every value finite, in a multi-objective study)."""
    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            if t.values is not None and all(math.isfinite(v) for v in t.values)]


def feasible(trial: FrozenTrial) -> bool:
    """Whether every constraint of ``trial`` holds (:data:`fabgen.tune.objective.CONSTRAINTS`: no contact, no
    penetration); a trial of an unconstrained objective is feasible."""
    return all(v <= 0 for v in trial.constraints.values())


def best_trial(study: optuna.Study) -> FrozenTrial:
    """The feasible trial of lowest cost, or where no trial is feasible the trial of lowest cost (a clear error
    when no trial completed, or for a multi-objective study, which has a front instead)."""
    objectives = study_objectives(study)
    if objectives:
        raise StudyError(f"study {study.study_name!r} is multi-objective ({','.join(objectives)}): it has a Pareto "
                         f"front, not one best trial; choose one with --pick WEIGHTS or --pick-trial N")
    trials = finite_complete(study)
    if not trials:
        raise StudyError(f"study {study.study_name!r} has no completed trial with a finite cost yet; run more "
                           f"trials (failed trials: see `optuna-dashboard` or the summary's 'not_counted')")
    return min(trials, key=lambda t: (not feasible(t), t.value, t.number))


def manual_trial(study: optuna.Study) -> FrozenTrial | None:
    """The enqueued manual-parameters trial, if it completed."""
    for t in finite_complete(study):
        if t.user_attrs.get("source") == "manual":
            return t
    return None


def trial_vector(trial: FrozenTrial, table: ParameterTable = ARM_TABLE) -> np.ndarray:
    """The full runtime parameter vector of a trial of a study over ``table`` (:func:`study_table`)."""
    return vector_from_trial_params(trial.params, table)


def _entry(trial: FrozenTrial, table: ParameterTable) -> dict[str, Any]:
    return {"trial": trial.number, "cost": float(trial.value), "metrics": dict(trial.user_attrs.get("metrics", {})),
            "planner_failed": bool(trial.user_attrs.get("planner_failed", False)),
            "constraints": dict(trial.constraints), "feasible": feasible(trial),
            "params": table.as_dict(trial_vector(trial, table))}


def trial_counts(study: optuna.Study) -> dict[str, Any]:
    """The study's name, stored objective and counts: COMPLETE trials, those that do not count and why, and
    planner failures."""
    trials = study.get_trials(deepcopy=False)
    return {
        "study": study.study_name,
        "objective": study.user_attrs.get("objective"),
        "trials": sum(counted(t) for t in trials),
        "not_counted": {"failed": sum(objective_failed(t) for t in trials),
                        "interrupted": sum(interrupted(t) for t in trials),
                        "surplus": sum(surplus(t) for t in trials),
                        "lost_worker": sum(t.state == TrialState.FAIL and not objective_failed(t)
                                           and not interrupted(t) and not surplus(t) for t in trials)},
        "planner_failures": sum(bool(t.user_attrs.get("planner_failed")) for t in trials),
        "infeasible": sum(t.state == TrialState.COMPLETE and not feasible(t) for t in trials),
    }


def study_summary(study: optuna.Study, best: FrozenTrial | None = None) -> dict[str, Any]:
    """Counts, the best trial (``best``, the one chosen by validation; default the lowest tuning cost) and the
    manual trial of a single-objective study, as plain data."""
    table = study_table(study)
    best = best_trial(study) if best is None else best
    manual = manual_trial(study)
    out = trial_counts(study)
    out.update({"best": _entry(best, table), "manual": None if manual is None else _entry(manual, table)})
    if manual is not None:
        out["improvement"] = float(manual.value - best.value)
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{float(v):.4g}"


def counts_line(summary: dict[str, Any]) -> str:
    """One line: the complete trials and those that do not count."""
    skipped = summary["not_counted"]
    return (f"study {summary['study']}: {summary['trials']} complete trials ({summary['planner_failures']} with "
            f"planner failures, {summary['infeasible']} infeasible: contact or penetration); not counted: {skipped['failed']} failed, {skipped['interrupted']} interrupted, "
            f"{skipped['lost_worker']} lost with their worker (and retried), {skipped['surplus']} given up as "
            "surplus (the total was in flight)")


def summary_table(summary: dict[str, Any], table: ParameterTable = ARM_TABLE) -> str:
    """Plain-text table: cost and metrics of manual vs best, then the tuned parameters of ``table`` (the
    planner's)."""
    best, manual = summary["best"], summary["manual"]
    man_m = manual["metrics"] if manual else {}
    rows = [("cost", manual["cost"] if manual else None, best["cost"])]
    rows += [(k, man_m.get(k), best["metrics"].get(k)) for k in TABLE_METRICS if k in best["metrics"]]
    label = "best (manual)" if best["trial"] is None else f"best (trial {best['trial']})"
    lines = [counts_line(summary), f"{'':22s} {'manual':>12s} {label:>18s}"]
    lines += [f"{name:22s} {_fmt(m):>12s} {_fmt(b):>18s}" for name, m, b in rows]
    lines.append("parameters:")
    man_p = table.as_dict(table.manual_vector())
    lines += [f"  {p.name:20s} {_fmt(man_p[p.name]):>12s} {_fmt(best['params'][p.name]):>18s}"
              for p in table.tuned()]
    return "\n".join(lines)


def header_snippet(planner_name: str, vec: np.ndarray, comment: str, table: ParameterTable = ARM_TABLE) -> str:
    """A C snippet defining ``<NAME>_TUNED_PARAMS``, an initializer of the planner's parameter vector in the
    order of ``table`` (the planner's: the order of ``<NAME>_MANUAL_PARAMS`` in the planner header)."""
    macro = planner_name.upper()
    values = ", ".join(c_double(v) for v in table.vector_from(vec))
    order = ", ".join(table.names)
    return (f"/* {comment}\n"
            f" * Order: {order}.\n"
            f" * Use: double params[{macro}_N_PARAMS] = {macro}_TUNED_PARAMS; */\n"
            f"#ifndef {macro}_TUNED_PARAMS\n"
            f"#define {macro}_TUNED_PARAMS {{ {values} }}\n"
            f"#endif\n")
