"""The paper's experiments in one reproducible command (``fabgen experiments``), written as ``results.md``.

1. Importance of tuning: the Panda tuned on ``ring`` against the manual parameters and random sets, on ring
   test episodes.
2. Transfer across robots: the Panda's ring-tuned parameters on the UR5 and the xArm7 (our stand-in for the
   paper's iiwa, which example-robot-data lacks) against parameters tuned on each robot.
3. Transfer across scenarios: the ring-tuned parameters on ``table`` against parameters tuned on ``table``.

Every study tunes on the fixed scenario of ``seed`` (as in the paper) with the manual parameters as trial 0;
every comparison runs on the same held-out test episodes (seeds ``TEST_SEED_OFFSET + i``). Studies live in
one SQLite file under the build folder, so a rerun with the same options reuses them. ``results.md`` and its
figures go to the output folder (``fabgen experiments`` defaults it to the build folder; the repository's
``docs/results.md`` is regenerated on purpose with ``--out docs``). A ``progress`` callback gets one line
before and after each of the :data:`N_STUDIES` studies and :data:`N_EVALUATIONS` evaluations.
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from fabgen.codegen.build import build_planner
from fabgen.params import manual_vector, tuned_parameters
from fabgen.sim.control import ControlConfig
from fabgen.sim.scenarios import ScenarioError, check_duration
from fabgen.tune.evaluate import RANDOM_SETS_SEED, SetResult, evaluate_sets, test_seeds
from fabgen.tune.objective import TEST_SEED_OFFSET, EpisodeRecipe, ObjectiveError, Weights
from fabgen.tune.plots import plot_boxes, plot_history, plot_importances
from fabgen.tune.report import best_trial, trial_vector
from fabgen.tune.search_space import random_vector
from fabgen.tune.study import StudyConfig, run_study

#: robots of the transfer experiment (the paper: UR5 and iiwa; we use xArm7 for the iiwa)
TRANSFER_ROBOTS = ("ur5", "xarm7")
#: obstacle slots of the experiment planners (ring and table both have 10 spheres)
MAX_OBSTACLES = 10
#: studies and evaluations of one run: the Panda on ring and table, each transfer robot on ring
N_STUDIES = N_EVALUATIONS = 2 + len(TRANSFER_ROBOTS)


@dataclass(frozen=True)
class ExperimentConfig:
    """Sizes of the experiments (defaults: the paper's 60 trials, 7 random sets)."""

    trials: int = 60
    test_seeds: int = 20
    random_sets: int = 7
    duration: float = 30.0
    jobs: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        """Refuse bad sizes before any planner is built."""
        for name in ("trials", "test_seeds", "jobs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ObjectiveError(f"--{name.replace('_', '-')} must be an integer >= 1, got {value!r}")
        if isinstance(self.random_sets, bool) or not isinstance(self.random_sets, int) or self.random_sets < 0:
            raise ObjectiveError(f"--random-sets must be an integer >= 0, got {self.random_sets!r}")
        try:
            check_duration(self.duration)
        except ScenarioError as e:
            raise ObjectiveError(f"--{e}") from None


DEFAULTS = ExperimentConfig()


class _Runner:
    """Builds planners and runs studies on one storage, remembering what it did for the report."""

    def __init__(self, config: ExperimentConfig, out: Path, build_dir: Path,
                 progress: Callable[[str], None] | None) -> None:
        self.config, self.out, self.build_dir = config, out, build_dir.resolve()
        self.progress = progress or (lambda line: None)
        self.n_evaluations = 0
        self.figure_names = ["history"]   # the study figures of Panda / ring that were drawn
        self.figures = out / "figures"
        self.figures.mkdir(parents=True, exist_ok=True)
        self.build_dir.mkdir(parents=True, exist_ok=True)
        self.storage = str(self.build_dir / "experiments.db")
        self.planners: dict[str, Path] = {}
        self.studies: list[dict[str, Any]] = []
        self.weights = Weights.paper()
        self.seeds = test_seeds(config.test_seeds)

    def planner(self, robot: str) -> Path:
        if robot not in self.planners:
            self.progress(f"planner {robot}: building (or reusing) {self.build_dir / robot}")
            self.planners[robot] = build_planner(robot, out_dir=self.build_dir / robot, max_obstacles=MAX_OBSTACLES).dir
        return self.planners[robot]

    def tune(self, robot: str, scenario: str) -> tuple[np.ndarray, Any]:
        c = self.config
        recipe = EpisodeRecipe(str(self.planner(robot)), scenario, c.seed, 1, self.weights, c.duration)
        name = f"{robot}-{scenario}-s{c.seed}-n{c.trials}-d{c.duration:g}"
        self.progress(f"study {len(self.studies) + 1}/{N_STUDIES} {name}: tuning {c.trials} trials ...")
        outcome = run_study(StudyConfig(self.storage, name, c.trials, c.seed, c.jobs, progress=False), recipe)
        best = best_trial(outcome.study)
        self.progress(f"study {len(self.studies) + 1}/{N_STUDIES} {name}: {outcome.complete} trials "
                      f"({outcome.new_trials} new) in {outcome.wall_s:.1f} s, best cost {best.value:.4f}")
        manual = [t for t in outcome.study.get_trials() if t.user_attrs.get("source") == "manual"]
        self.studies.append({"study": name, "robot": robot, "scenario": scenario, "trials": outcome.complete,
                             "best_trial": best.number, "best_cost": float(best.value),
                             "manual_cost": float(manual[0].value) if manual and manual[0].value is not None else None,
                             "wall_s": round(outcome.wall_s, 1)})
        return trial_vector(best), outcome.study

    def evaluate(self, robot: str, scenario: str, sets: dict[str, np.ndarray]) -> list[SetResult]:
        self.n_evaluations += 1
        what = f"evaluation {self.n_evaluations}/{N_EVALUATIONS} {robot} on {scenario}"
        self.progress(f"{what}: {len(sets)} sets x {len(self.seeds)} test episodes ...")
        t0 = time.perf_counter()
        results = evaluate_sets(self.planner(robot), scenario, sets, self.seeds, self.weights, self.config.duration)
        best = min(results, key=lambda r: float(np.mean(r.costs)))
        self.progress(f"{what}: done in {time.perf_counter() - t0:.1f} s, lowest mean cost {best.label} "
                      f"{np.mean(best.costs):.4f}")
        return results


def _md_table(results: list[SetResult], prefix: str = "") -> list[str]:
    lines = ["| parameter set | cost (mean ± sd) | median | c_dist | c_path | c_clear | success | contact | failed |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        s = r.stats()

        def pm(k: str) -> str:
            return "-" if s[k]["mean"] is None else f"{s[k]['mean']:.3f} ± {s[k]['std']:.3f}"

        lines.append(f"| {prefix}{r.label} | {pm('cost')} | {s['cost']['median']:.3f} | {pm('c_dist')} | "
                     f"{pm('c_path')} | {pm('c_clear')} | {s['success_rate']:.0%} | {s['contact_rate']:.0%} | "
                     f"{s['failure_rate']:.0%} |")
    return lines


def run_all(config: ExperimentConfig, out: Path, build_dir: Path,
            progress: Callable[[str], None] | None = None) -> Path:
    """Run the three experiments and write ``out/results.md`` with figures under ``out/figures``;
    ``progress`` gets a line before and after each study and evaluation."""
    t0 = time.perf_counter()
    run = _Runner(config, out, build_dir, progress)
    ring_best, ring_study = run.tune("panda", "ring")
    plot_history(ring_study, run.figures / "history_panda_ring.png")
    try:
        plot_importances(ring_study, run.figures / "importances_panda_ring.png")
        run.figure_names.append("importances")
    except ValueError as e:   # too few trials (--trials 1)
        run.progress(f"no importance figure: {e}")

    sets = {"manual": manual_vector()}
    sets.update({f"random-{i}": random_vector(np.random.default_rng([RANDOM_SETS_SEED, i]))
                 for i in range(config.random_sets)})
    sets["autotuned"] = ring_best
    exp1 = run.evaluate("panda", "ring", sets)
    plot_boxes({r.label: r.costs for r in exp1}, run.figures / "importance_of_tuning.png",
               f"Panda, ring: {len(run.seeds)} test episodes")

    cross: dict[str, list[SetResult]] = {}
    for robot in TRANSFER_ROBOTS:
        own, _ = run.tune(robot, "ring")
        cross[f"{robot}, ring"] = run.evaluate(robot, "ring", {"manual": manual_vector(), "panda-ring-tuned": ring_best,
                                                                f"{robot}-tuned": own})
    table_best, _ = run.tune("panda", "table")
    cross["panda, table"] = run.evaluate("panda", "table", {"manual": manual_vector(), "ring-tuned": ring_best,
                                                             "table-tuned": table_best})
    plot_boxes({f"{case}: {r.label}": r.costs for case, rs in cross.items() for r in rs if r.label != "manual"},
               run.figures / "cross_evaluation.png", "transferred (panda / ring) vs tuned on the target")

    wall = time.perf_counter() - t0
    path = out / "results.md"
    path.write_text(_markdown(run, exp1, cross, wall))
    return path


def _markdown(run: _Runner, exp1: list[SetResult], cross: dict[str, list[SetResult]], wall: float) -> str:
    c = run.config
    dt = ControlConfig().dt
    steps = round(c.duration / dt)
    w = Weights.paper()
    label = "the paper's sizes" if (c.trials, c.random_sets) == (60, 7) else \
        f"REDUCED run: {c.trials} trials per study, {c.random_sets} random sets, {c.test_seeds} test episodes"
    lines = [
        "# Results: autotuning the compiled fabric planners",
        "",
        f"Generated by `fabgen experiments --trials {c.trials} --test-seeds {c.test_seeds} --random-sets "
        f"{c.random_sets} --duration {c.duration:g} --jobs {c.jobs} --seed {c.seed}` ({label}); total run time "
        f"{wall:.0f} s on {os.cpu_count()} CPUs ({platform.machine()}, Python {platform.python_version()}).",
        "",
        f"Setup: Optuna TPE (seeded, manual parameters enqueued as trial 0) over the {len(tuned_parameters())} "
        f"parameters of Table 1; objective: the weighted cost {w.dist:g} c_dist + {w.path:g} c_path + {w.clear:g} "
        f"c_clear (see `fabgen/sim/metrics.py` for the terms) of one {c.duration:g} s episode ({steps} control "
        f"steps at {dt:g} s) of the fixed tuning scenario of "
        f"seed {c.seed}. Evaluation: {c.test_seeds} randomized test episodes, scenario seeds "
        f"{TEST_SEED_OFFSET}..{TEST_SEED_OFFSET + c.test_seeds - 1} (never used for tuning). Random parameter "
        f"sets: `numpy.random.default_rng([{RANDOM_SETS_SEED}, i])`, uniform / log-uniform as in Table 1. "
        "The iiwa of the paper is replaced by the xArm7 (example-robot-data has no iiwa).",
        "",
        "## Studies",
        "",
        "| study | robot | scenario | trials | manual cost (trial 0) | best cost | best trial | wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in run.studies:
        man = "-" if s["manual_cost"] is None else f"{s['manual_cost']:.4f}"
        lines.append(f"| {s['study']} | {s['robot']} | {s['scenario']} | {s['trials']} | {man} | {s['best_cost']:.4f} | "
                     f"{s['best_trial']} | {s['wall_s']} |")
    lines += ["", " ".join(f"![{f}](figures/{f}_panda_ring.png)" for f in run.figure_names), "",
              "## 1. Importance of tuning (Panda, ring)", ""]
    lines += _md_table(exp1)
    lines += ["", "![importance of tuning](figures/importance_of_tuning.png)", "",
              "## 2-3. Transfer across robots and scenarios", "",
              "Parameters tuned on the Panda in `ring`, used without retuning, against parameters tuned on the target.",
              ""]
    for case, results in cross.items():
        lines += [f"### {case}", ""] + _md_table(results) + [""]
    lines += ["![cross evaluation](figures/cross_evaluation.png)", "",
              "Reproduce: `fabgen experiments` (options above); the studies are in "
              f"`{Path(run.storage).name}` under the build folder (`optuna-dashboard sqlite:///...`).", ""]
    return "\n".join(lines)

