"""What a study found: the best-vs-manual summary, its table, and the C header snippet of the best values."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import optuna
from optuna.trial import FrozenTrial, TrialState

from fabgen.codegen.render import c_double
from fabgen.params import PARAMETERS, as_dict, manual_vector
from fabgen.tune.search_space import vector_from_trial_params
from fabgen.tune.study import StudyError, counted, interrupted, objective_failed, surplus

#: metrics shown in the best-vs-manual table, in this order (when the objective reports them)
TABLE_METRICS = ("c_dist", "c_path", "c_clear", "success", "contact_steps", "final_distance")


def finite_complete(study: optuna.Study) -> list[FrozenTrial]:
    """COMPLETE trials with a finite cost."""
    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            if t.value is not None and math.isfinite(t.value)]


def best_trial(study: optuna.Study) -> FrozenTrial:
    """The trial of lowest cost (a clear error when no trial completed)."""
    trials = finite_complete(study)
    if not trials:
        raise StudyError(f"study {study.study_name!r} has no completed trial with a finite cost yet; run more "
                           f"trials (failed trials: see `optuna-dashboard` or the summary's 'not_counted')")
    return min(trials, key=lambda t: (t.value, t.number))


def manual_trial(study: optuna.Study) -> FrozenTrial | None:
    """The enqueued manual-parameters trial, if it completed."""
    for t in finite_complete(study):
        if t.user_attrs.get("source") == "manual":
            return t
    return None


def trial_vector(trial: FrozenTrial) -> np.ndarray:
    """The full runtime parameter vector of a trial."""
    return vector_from_trial_params(trial.params)


def _entry(trial: FrozenTrial) -> dict[str, Any]:
    return {"trial": trial.number, "cost": float(trial.value), "metrics": dict(trial.user_attrs.get("metrics", {})),
            "planner_failed": bool(trial.user_attrs.get("planner_failed", False)),
            "params": as_dict(trial_vector(trial))}


def study_summary(study: optuna.Study) -> dict[str, Any]:
    """Counts, the best trial and the manual trial of a study, as plain data."""
    trials = study.get_trials(deepcopy=False)
    best = best_trial(study)
    manual = manual_trial(study)
    out: dict[str, Any] = {
        "study": study.study_name,
        "objective": study.user_attrs.get("objective"),
        "trials": sum(counted(t) for t in trials),
        "not_counted": {"failed": sum(objective_failed(t) for t in trials),
                        "interrupted": sum(interrupted(t) for t in trials),
                        "surplus": sum(surplus(t) for t in trials),
                        "lost_worker": sum(t.state == TrialState.FAIL and not objective_failed(t)
                                           and not interrupted(t) and not surplus(t) for t in trials)},
        "planner_failures": sum(bool(t.user_attrs.get("planner_failed")) for t in trials),
        "best": _entry(best),
        "manual": None if manual is None else _entry(manual),
    }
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


def summary_table(summary: dict[str, Any]) -> str:
    """Plain-text table: cost and metrics of manual vs best, then the parameters that differ."""
    best, manual = summary["best"], summary["manual"]
    man_m = manual["metrics"] if manual else {}
    rows = [("cost", manual["cost"] if manual else None, best["cost"])]
    rows += [(k, man_m.get(k), best["metrics"].get(k)) for k in TABLE_METRICS if k in best["metrics"]]
    skipped = summary["not_counted"]
    lines = [f"study {summary['study']}: {summary['trials']} complete trials ({summary['planner_failures']} with "
             f"planner failures); not counted: {skipped['failed']} failed, {skipped['interrupted']} interrupted, "
             f"{skipped['lost_worker']} lost with their worker (and retried), {skipped['surplus']} given up as "
             "surplus (the total was in flight)",
             f"{'':22s} {'manual':>12s} {'best (trial ' + str(best['trial']) + ')':>18s}"]
    lines += [f"{name:22s} {_fmt(m):>12s} {_fmt(b):>18s}" for name, m, b in rows]
    lines.append("parameters:")
    man_p = as_dict(manual_vector())
    lines += [f"  {p.name:20s} {_fmt(man_p[p.name]):>12s} {_fmt(best['params'][p.name]):>18s}"
              for p in PARAMETERS if p.tuned]
    return "\n".join(lines)


def header_snippet(planner_name: str, vec: np.ndarray, comment: str) -> str:
    """A C snippet defining ``<NAME>_TUNED_PARAMS``, an initializer of the planner's parameter vector (the
    order of ``<NAME>_MANUAL_PARAMS`` in the planner header)."""
    macro = planner_name.upper()
    values = ", ".join(c_double(v) for v in vec)
    order = ", ".join(p.name for p in PARAMETERS)
    return (f"/* {comment}\n"
            f" * Order: {order}.\n"
            f" * Use: double params[{macro}_N_PARAMS] = {macro}_TUNED_PARAMS; */\n"
            f"#ifndef {macro}_TUNED_PARAMS\n"
            f"#define {macro}_TUNED_PARAMS {{ {values} }}\n"
            f"#endif\n")
