"""The files of a ``fabgen tune`` and a ``fabgen evaluate`` run.

A tune output folder holds ``best.yaml`` (the best parameters, for ``fabgen sim --params`` and
``Planner(dir, params=path)``), ``best_params.h`` (a C initializer for controllers),
``summary.json``, ``history.png`` and ``importances.png``. An evaluate folder holds ``evaluate.json`` and
``boxplot.png``. Folders are created and checked before the work (:func:`prepare_folder`); a folder or file
that cannot be written is an :class:`OutputError` that names it.
"""

from __future__ import annotations

import json
import os
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import optuna

from fabgen.tune.evaluate import evaluate_sets, finite_or_none, parse_param_sets, test_seeds
from fabgen.tune.objective import Weights, asdict_weights
from fabgen.params_file import save_params_file
from fabgen.tune.plots import plot_boxes, plot_history, plot_importances
from fabgen.tune.report import best_trial, header_snippet, study_summary, trial_vector


class OutputError(RuntimeError):
    """An output folder or file that cannot be written (the message names the path and the fix)."""


def prepare_folder(folder: Path, option: str) -> Path:
    """Create ``folder`` (and its parents) and check that it is writable; :class:`OutputError` names the path
    and the option ``option`` that sets it otherwise."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{option} {folder}: a file of that name exists where a folder is needed (or in its "
                          f"path); pass another {option}") from None
    except OSError as e:
        raise OutputError(f"{option} {folder}: cannot create the folder ({e.strerror}); pass another "
                          f"{option}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {folder}: the folder is not writable; fix its permissions or pass another "
                          f"{option}")
    return folder


@contextmanager
def _writing(out: Path) -> Iterator[None]:
    """Turn an OSError while writing into ``out`` into an :class:`OutputError` naming the file."""
    try:
        yield
    except OSError as e:
        raise OutputError(f"cannot write {e.filename or out}: {e.strerror or e}; pass another --out") from None


def write_outputs(study: optuna.Study, out: Path, planner_name: str, *, plots: bool = True) -> dict[str, Any]:
    """Write the tune outputs of ``study`` into ``out``; returns the summary with ``files``."""
    with _writing(out):
        return _write_outputs(study, prepare_folder(out, "--out"), planner_name, plots)


def _write_outputs(study: optuna.Study, out: Path, planner_name: str, plots: bool) -> dict[str, Any]:
    summary = study_summary(study)
    best = best_trial(study)
    vec = trial_vector(best)
    meta = {"study": study.study_name, "trial": best.number, "cost": float(best.value),
            "objective": summary["objective"], "manual_cost": summary["manual"]["cost"] if summary["manual"] else None}
    files: dict[str, str] = {"params": str(save_params_file(out / "best.yaml", vec, meta))}
    comment = (f"Parameters tuned by `fabgen tune` for planner {planner_name}: study {study.study_name}, trial "
               f"{best.number}, cost {best.value:.6g}"
               + (f" (manual parameters: {summary['manual']['cost']:.6g})." if summary["manual"] else "."))
    header = out / "best_params.h"
    header.write_text(header_snippet(planner_name, vec, comment))
    files["header"] = str(header)
    if plots:
        files["history"] = str(plot_history(study, out / "history.png"))
        try:
            files["importances"] = str(plot_importances(study, out / "importances.png"))
        except ValueError as e:
            warnings.warn(f"no importance plot: {e}", stacklevel=2)
    summary["files"] = files
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    files["summary"] = str(out / "summary.json")
    return summary


def evaluate_and_plot(planner_dir: Path, scenario: str, param_sets: list[str], n_seeds: int, seed_offset: int,
                      weights: Weights, duration: float | None, out: Path, title: str | None = None) -> dict[str, Any]:
    """Run ``fabgen evaluate`` and write its JSON and box plot into ``out``; returns the report."""
    sets = parse_param_sets(param_sets)
    seeds = test_seeds(n_seeds, seed_offset)
    results = evaluate_sets(planner_dir, scenario, sets, seeds, weights, duration)
    with _writing(out):
        prepare_folder(out, "--out")
        return _write_evaluation(planner_dir, scenario, n_seeds, seeds, weights, duration, results, out, title)


def _write_evaluation(planner_dir: Path, scenario: str, n_seeds: int, seeds: list[int], weights: Weights,
                      duration: float | None, results: list[Any], out: Path, title: str | None) -> dict[str, Any]:
    box = plot_boxes({r.label: r.costs for r in results}, out / "boxplot.png",
                     title or f"{Path(planner_dir).name} on {scenario}: {n_seeds} test episodes")
    report = {"planner_dir": str(planner_dir), "scenario": scenario, "seeds": seeds,
              "weights": asdict_weights(weights), "duration": duration,
              "sets": [r.stats() for r in results],
              "episodes": {r.label: [{k: finite_or_none(v) for k, v in e.items()} for e in r.episodes]
                           for r in results},
              "files": {"boxplot": str(box), "json": str(out / "evaluate.json")}}
    (out / "evaluate.json").write_text(json.dumps(report, indent=2))
    return report
