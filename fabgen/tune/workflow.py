"""The files of a ``fabgen tune`` and a ``fabgen evaluate`` run.

A tune output folder holds ``best.yaml`` (the best parameters, for ``fabgen sim --params`` and
``Planner(dir, params=path)``), ``best_params.h`` (a C initializer for controllers),
``summary.json``, ``history.png`` and ``importances.png``. That of a multi-objective study holds its Pareto
front instead (``pareto.json``, ``pareto.csv``, ``pareto.png``, ``summary.json``), and ``best.yaml`` and
``best_params.h`` once a trial is picked from it (:func:`write_pick`, which marks it in ``pareto.png``). An evaluate folder holds ``evaluate.json`` and
``boxplot.png``; by default each evaluation gets its own folder, named by what it evaluated
(:func:`evaluation_name`). Folders are created and checked before the work (:func:`prepare_folder`); a folder or file
that cannot be written is an :class:`OutputError` that names it.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import re
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

import optuna

from fabgen.tune.evaluate import ParamSets, evaluate_sets, finite_or_none
from fabgen.tune.objective import Weights, asdict_weights, scenario_sha256
from fabgen.params_file import save_params_file
from fabgen.tune.pareto import front_summary, values_of, write_front_csv
from fabgen.tune.processes import FORKS, ForkedCall
from fabgen.tune.report import best_trial, header_snippet, study_summary, trial_vector
from fabgen.tune.accounting import pruned, study_objectives, study_table
from fabgen.tune.selection import START, Selection
from fabgen.validation import output_folder


class OutputError(RuntimeError):
    """An output folder or file that cannot be written (the message names the path and the fix)."""


def prepare_folder(folder: Path, option: str) -> Path:
    """Check ``folder`` as :func:`fabgen.validation.output_folder` does, then create it (and its parents);
    :class:`OutputError` names the path and the option ``option`` that sets it otherwise."""
    output_folder(folder, option, error=OutputError)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"{option} {folder}: cannot create the folder ({e.strerror}); pass another "
                          f"{option}") from None
    return folder


@contextmanager
def _writing(out: Path) -> Iterator[None]:
    """Turn an OSError while writing into ``out`` into an :class:`OutputError` naming the file."""
    try:
        yield
    except OSError as e:
        raise OutputError(f"cannot write {e.filename or out}: {e.strerror or e}; pass another --out") from None


def _render_plots(study: optuna.Study, out: Path) -> tuple[dict[str, str], list[str]]:
    """``history.png`` and ``importances.png`` of a single-objective study in ``out``: the files, and the
    warnings of a plot that could not be drawn."""
    from fabgen.tune.plots import plot_history, plot_importances   # matplotlib, only for the plots

    files, notes = {"history": str(plot_history(study, out / "history.png"))}, []
    try:
        files["importances"] = str(plot_importances(study, out / "importances.png"))
    except ValueError as e:
        notes.append(f"no importance plot: {e}")
    return files, notes


def _plots_when_told(told: Any, go: Any) -> tuple[dict[str, str], list[str]]:
    """In the helper of :class:`BackgroundPlots`: import Matplotlib now, then wait for the finished study's name,
    directions, trials and folder on ``told`` and draw its plots (:func:`_render_plots`) from an in-memory copy of
    it (the same figures: they are made of the trials alone). ``go``: the sending end, which the fork left open
    here too."""
    go.close()
    importlib.import_module("fabgen.tune.plots")   # Matplotlib's import, while the parent starts up
    name, directions, trials, out = told.recv()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name=name, directions=directions)
    study.add_trials(trials)
    return _render_plots(study, out)


class BackgroundPlots:
    """The plots of a finished single-objective study (:func:`_render_plots`) drawn by a helper forked when this
    is made (:class:`~fabgen.tune.processes.ForkedCall`). ``fabgen tune`` makes it before it builds its objective,
    so that the helper's import of Matplotlib runs while this process starts up, on a core the start-up leaves
    free. :meth:`draw` sends the helper the finished study's trials, which it draws while this process validates
    (no wait where a core is free); :func:`write_outputs` takes the result (:meth:`result`). Where fabgen does
    not fork (:data:`fabgen.tune.processes.FORKS`), or the helper fails, the plots are drawn in this process then.
    :meth:`stop` ends a helper that is not told to draw."""

    def __init__(self) -> None:
        self.study: optuna.Study | None = None
        self.out: Path | None = None
        self._call: ForkedCall | None = None
        self._go: Any = None
        if FORKS:
            import multiprocessing as mp

            told, self._go = mp.get_context("fork").Pipe(duplex=False)
            self._call = ForkedCall(_plots_when_told, told, self._go)
            told.close()

    def draw(self, study: optuna.Study, out: Path) -> "BackgroundPlots":
        """Have ``study``'s plots drawn into ``out`` (by the helper, else by :meth:`result`). The trials go
        through a pipe: where they are more than its buffer, this waits until the helper reads them, at most the
        rest of its import of Matplotlib."""
        self.study, self.out = study, out
        if self._go is not None:
            try:
                self._go.send((study.study_name, study.directions, study.get_trials(deepcopy=False), out))
            except Exception:   # the helper is gone (a Ctrl-C ends it) or the trials do not pickle: drawn here
                self.stop()
        return self

    def result(self) -> tuple[dict[str, str], list[str]]:
        """The plots' files and warnings, once drawn (after :meth:`draw`)."""
        if self.study is None or self.out is None:
            raise RuntimeError("BackgroundPlots.result before draw: there is no study to draw")
        if self._call is not None:
            try:
                return self._call.result()
            except Exception:   # drawn here instead, raising what that meets
                pass
            finally:
                self.stop()
        return _render_plots(self.study, self.out)

    def stop(self) -> None:
        """End the helper (where it still runs)."""
        if self._call is not None:
            self._call.stop()
            self._call = None
        if self._go is not None:
            self._go.close()
            self._go = None


def write_outputs(study: optuna.Study, out: Path, planner_name: str, spec_hash: str, *,
                  plots: bool | BackgroundPlots = True, selection: Selection | None = None,
                  not_validated: str | None = None) -> dict[str, Any]:
    """Write the tune outputs of ``study`` into ``out`` (those of its front for a multi-objective study);
    returns the summary with ``files``. ``best.yaml`` records the planner's name and spec hash, so that using
    it on another planner can be told; it is ``selection``'s chosen set (:mod:`fabgen.tune.selection`), or
    without one the trial of lowest tuning cost (``not_validated`` says why, in the summary). ``plots``: draw
    the plots, or the :class:`BackgroundPlots` drawing them."""
    with _writing(out):
        folder = prepare_folder(out, "--out")
        if study_objectives(study):
            return _write_front(study, folder, plots)
        return _write_outputs(study, folder, planner_name, spec_hash, plots, selection, not_validated)


def _write_params(out: Path, planner_name: str, study: optuna.Study, vec: Any, meta: dict[str, Any],
                  comment: str) -> dict[str, str]:
    """``best.yaml`` and ``best_params.h`` of ``vec`` in the study's parameter table."""
    table = study_table(study)
    files = {"params": str(save_params_file(out / "best.yaml", vec, meta, table))}
    header = out / "best_params.h"
    header.write_text(header_snippet(planner_name, vec, comment, table))
    files["header"] = str(header)
    return files


def _write_outputs(study: optuna.Study, out: Path, planner_name: str, spec_hash: str,
                   plots: bool | BackgroundPlots, selection: Selection | None,
                   not_validated: str | None) -> dict[str, Any]:
    best = best_trial(study) if selection is None or selection.trial is None else selection.trial
    summary = study_summary(study, best)
    summary["pruned"] = sum(pruned(t) for t in study.get_trials(deepcopy=False))   # among the counted trials
    vec = trial_vector(best, study_table(study)) if selection is None else selection.vector
    meta = {"planner": planner_name, "spec_hash": spec_hash, "study": study.study_name, "trial": best.number,
            "cost": float(best.value), "objective": summary["objective"],
            "manual_cost": summary["manual"]["cost"] if summary["manual"] else None}
    what = f"trial {best.number}, cost {best.value:.6g}"
    if not_validated is not None:
        summary["validation"] = {"skipped": not_validated}
    if selection is not None:
        summary["validation"] = selection.as_dict()
        meta["validation"] = {"seeds": selection.seeds, "chosen": selection.chosen,
                              "cost": selection.mean(selection.chosen), "start_cost": selection.mean(START)}
        if selection.trial is None:   # the manual parameters, which the study has no trial of
            meta["trial"], meta["cost"] = None, None
            what = "the manual parameters"
            summary["best"] = {"trial": None, "cost": None, "metrics": {}, "planner_failed": False,
                               "params": study_table(study).as_dict(selection.vector)}
            summary.pop("improvement", None)
        what += (f", validation cost {selection.mean(selection.chosen):.6g} on {len(selection.seeds)} episodes"
                 + (" (no tuned set beat the starting set there: this is the starting set)" if selection.is_start
                    else f" (starting set: {selection.mean(START):.6g})"))
    comment = (f"Parameters tuned by `fabgen tune` for planner {planner_name}: study {study.study_name}, {what}"
               + (f" (manual parameters: {summary['manual']['cost']:.6g})." if summary["manual"] else "."))
    files = _write_params(out, planner_name, study, vec, meta, comment)
    if plots:
        drawn, notes = plots.result() if isinstance(plots, BackgroundPlots) else _render_plots(study, out)
        files.update(drawn)
        for note in notes:
            warnings.warn(note, stacklevel=2)
    summary["files"] = files
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    files["summary"] = str(out / "summary.json")
    return summary


def _write_front(study: optuna.Study, out: Path, plots: bool, pick: dict[str, Any] | None = None,
                 picked: optuna.trial.FrozenTrial | None = None, files: dict[str, str] | None = None) -> dict[str, Any]:
    """``pareto.json``, ``pareto.csv``, ``pareto.png`` (the picked trial marked) and ``summary.json`` (with
    ``pick``) of a multi-objective study."""
    summary = front_summary(study)
    files = dict(files or {})
    (out / "pareto.json").write_text(json.dumps({k: summary[k] for k in ("study", "objectives", "directions",
                                                                          "front", "manual")}, indent=2))
    files["front"] = str(out / "pareto.json")
    files["front_csv"] = str(write_front_csv(summary, out / "pareto.csv"))
    if plots and summary["trials"]:
        from fabgen.tune.plots import plot_pareto

        label = None if pick is None else pick["label"]
        files["pareto"] = str(plot_pareto(study, tuple(summary["objectives"]), out / "pareto.png", picked, label))
    if pick is not None:
        summary["pick"] = pick
    summary["files"] = files
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    files["summary"] = str(out / "summary.json")
    return summary


def write_pick(study: optuna.Study, trial: optuna.trial.FrozenTrial, how: dict[str, Any], out: Path,
               planner_name: str, spec_hash: str, *, plots: bool = True) -> dict[str, Any]:
    """Write the trial picked from a multi-objective study's front as ``best.yaml`` and ``best_params.h``,
    with the front's files (``pareto.png`` marks the pick); ``how`` is ``{"weights": {...}, "score": S}`` or
    ``{"trial": N}`` (what ``--pick`` / ``--pick-trial`` asked). ``best.yaml``'s meta records the planner's
    name and spec hash, the trial, its objective values and how it was picked."""
    objectives = study_objectives(study)
    values = values_of(trial, objectives)
    if "weights" in how:
        weights = ",".join(f"{k}={w:.3g}" for k, w in how["weights"].items() if w > 0)
        label, by = f"pick {weights}", f"the weights {weights} (weighted score {how['score']:.6g})."
    else:
        label, by = f"pick: trial {trial.number}", "its number."
    pick = {"trial": trial.number, "values": values, "label": label, **how}
    meta = {"planner": planner_name, "spec_hash": spec_hash, "study": study.study_name, "trial": trial.number,
            "objectives": list(objectives), "values": values, "pick": how,
            "objective": study.user_attrs.get("objective")}
    shown = ", ".join(f"{k} {v:.6g}" for k, v in values.items())
    comment = (f"Parameters tuned by `fabgen tune` for planner {planner_name}: multi-objective study "
               f"{study.study_name}, trial {trial.number} of its Pareto front ({shown}), picked by {by}")
    with _writing(out):
        folder = prepare_folder(out, "--out")
        files = _write_params(folder, planner_name, study, trial_vector(trial, study_table(study)), meta, comment)
        return _write_front(study, folder, plots, pick, trial, files)


def evaluation_name(scenario: str, items: list[str], sets: ParamSets, seeds: list[int] | None, weights: Weights,
                    duration: float | None, controller: str = "ideal", collision: str = "urdf",
                    route: bool = False) -> str:
    """The folder name of an evaluation: ``SCENARIO-SETS-nN-HASH`` (``fixed`` for the one episode of a
    scenario file), e.g. ``ring-manual+random7+panda-ring-s0-k1-n20-1a2b3c4d``.

    The readable part is the scenario and the ``--params`` items (a file by its label), cut at 60
    characters; ``HASH`` (8 hex digits of a SHA-256) covers everything the results depend on: the scenario
    (a file's content), every parameter vector, the seeds, weights, duration, the low-level controller
    (``-hardware`` after the sets for the hardware proxy), the robot's collision geometry (``-spheres`` for the
    spec's spheres) and the way around (``-route``). The same evaluation gets the same folder; any other one a
    folder of its own.
    """
    scen = Path(scenario).stem if scenario.endswith((".yaml", ".yml")) else scenario
    files = iter(sets.tuned_for)   # the labels of the files, in command-line order
    tags = [item.replace(":", "") if item == "manual" or item.startswith("random:") else next(files)
            for item in items]
    readable = re.sub(r"[^A-Za-z0-9_.+-]+", "_", f"{scen}-{'+'.join(tags)}")[:60]
    key = {"scenario": scenario, "scenario_sha256": scenario_sha256(scenario), "seeds": seeds,
           "weights": asdict_weights(weights), "duration": duration,
           "sets": {k: [float(x) for x in v] for k, v in sets.vectors.items()}}
    if controller != "ideal":   # the ideal servo keeps the names of earlier evaluations
        key["controller"] = controller
        readable += f"-{controller}"
    if collision != "urdf":   # the URDF's geometry keeps the names of earlier evaluations
        key["collision"] = collision
        readable += f"-{collision}"
    if route:   # reactive episodes keep the names of earlier evaluations
        key["route"] = True
        readable += "-route"
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:8]
    return f"{readable}-{'fixed' if seeds is None else f'n{len(seeds)}'}-{digest}"


def evaluate_and_plot(planner_dir: Path, scenario: str, sets: ParamSets, seeds: list[int] | None, weights: Weights,
                      duration: float | None, out: Path, title: str | None = None,
                      on_episode: Callable[[], None] | None = None, controller: str = "ideal",
                      collision: str = "urdf", route: bool = False) -> dict[str, Any]:
    """Run ``fabgen evaluate`` (``seeds`` ``None``: the one episode of a fixed scenario file; ``controller`` the
    low-level controller, ``collision`` the robot's collision geometry, ``route`` the way around) and write its
    JSON and box plot into ``out``; returns the report."""
    results = evaluate_sets(planner_dir, scenario, sets.vectors, seeds, weights, duration, on_episode,
                            controller=controller, collision=collision, route=route)
    with _writing(out):
        prepare_folder(out, "--out")
        return _write_evaluation(planner_dir, scenario, sets, seeds, weights, duration, results, out, title,
                                 controller, collision)


def _write_evaluation(planner_dir: Path, scenario: str, sets: ParamSets, seeds: list[int] | None, weights: Weights,
                      duration: float | None, results: list[Any], out: Path, title: str | None,
                      controller: str, collision: str) -> dict[str, Any]:
    from fabgen.tune.plots import plot_boxes

    what = "the fixed scenario (1 episode)" if seeds is None else f"{len(seeds)} test episodes"
    box = plot_boxes({r.label: r.costs for r in results}, out / "boxplot.png",
                     title or f"{Path(planner_dir).name} on {Path(scenario).name} ({controller} controller): {what}")
    report = {"planner_dir": str(planner_dir), "scenario": scenario, "fixed_scenario": seeds is None,
              "scenario_sha256": scenario_sha256(scenario), "seeds": seeds, "controller": controller,
              "collision": collision,
              "weights": asdict_weights(weights), "duration": duration,
              "tuned_for": sets.tuned_for, "notes": sets.notes,
              "sets": [r.stats() for r in results],
              "episodes": {r.label: [{k: finite_or_none(v) for k, v in e.items()} for e in r.episodes]
                           for r in results},
              "files": {"boxplot": str(box), "json": str(out / "evaluate.json")}}
    (out / "evaluate.json").write_text(json.dumps(report, indent=2))
    return report
