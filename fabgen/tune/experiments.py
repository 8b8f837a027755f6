"""The paper's experiments in one reproducible command (``fabgen experiments``), written as ``results.md``.

1. Importance of tuning: the Panda tuned on ``ring`` against the manual parameters and random sets, on ring
   test episodes.
2. Transfer across robots: the Panda's ring-tuned parameters on the UR5 and the KUKA iiwa 7 (the paper's robots;
   the iiwa is fabgen's own model, ``fabgen/robots/iiwa7``) and the xArm7 against parameters tuned on each robot.
3. Transfer across scenarios: the ring-tuned parameters on ``table`` against parameters tuned on ``table``.
4. Tuning protocols: the Panda on ring and table, tuned by the paper's protocol (one fixed scenario) and by
   the robust protocol (the mean cost over K seeded scenarios), each with several tuning seeds.
5. The dynamic world: the Panda on ``dynamic`` (spheres crossing its path) with the dynamic leaves given the
   obstacles' true velocity and acceleration, given finite-difference estimates (a camera), and given positions
   only (the static-world planner: a moving leaf at zero velocity is the static leaf), for the manual and the
   dynamic-tuned parameters.
6. Tuned vs manual on ``dynamic`` and ``shelf`` (and the ring-tuned parameters transferred to them).
7. The Pareto front of the Panda on ``ring``: a multi-objective study of the three terms of the weighted cost,
   the trial the paper's weights pick from its front and the best trial of experiment 1's weighted study, both
   marked, and both evaluated on the held-out test episodes.
8. Mobile manipulation: the Panda on the differential-drive Boxer (``boxer_panda``) tuned on ``mobile_reach``
   with half the arms' trials (the paper's N = 30 against 60), manual vs tuned on the held-out episodes of
   ``mobile_reach`` and ``mobile_picking`` (the goal moving along the shelf).
9. Sim-to-real on a hardware proxy: the Panda on ``ring`` tuned by the paper's protocol on the ideal velocity
   servo (experiment 4's studies) and on the hardware proxy (``--controller hardware``: torque limits, a PI
   controller, latency, measurement noise, friction; :mod:`fabgen.sim.control`) from each tuning seed, the
   manual and every tuned set evaluated on the same held-out episodes with each controller (the paper: tuned
   on the robot vs tuned in simulation).

The sizes, protocols, robots and scenarios are :mod:`.experiment_plan`'s; the page is rendered by
:mod:`.results_page`.

Every study has the manual parameters as trial 0; every comparison runs on the same held-out test episodes
(seeds ``TEST_SEED_OFFSET + i``). Studies live in one SQLite file under the build folder, so a rerun with the
same options reuses them; a study shared by two experiments runs once. ``results.md`` and its figures go to
the output folder (``fabgen experiments`` defaults it to the build folder; the repository's
``docs/results.md`` is regenerated on purpose with ``--out docs``). A ``progress`` callback gets one line
before and after each study and evaluation (``study i/N``, ``evaluation i/M``).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from fabgen.codegen.build import build_planner
from fabgen.params import MOBILE_TABLE, manual_vector
from fabgen.scenarios.names import PAPER_MOBILE_SCENARIOS
from fabgen.sim.control import CONTROLLERS
from fabgen.tune.accounting import study_table
from fabgen.tune.evaluate import RANDOM_SETS_SEED, SetResult, evaluate_sets, test_seeds
from fabgen.tune.experiment_plan import (MAX_OBSTACLES, MOBILE_ROBOT, MOBILE_TUNE_SCENARIO, OBSERVATIONS,
                                         PARETO_OBJECTIVES, PROTOCOL_SCENARIOS, PROTOCOLS, TRANSFER_ROBOTS,
                                         WORLD_SCENARIOS, ExperimentConfig, Protocol, mobile_duration, mobile_trials,
                                         planned_studies, protocol, study_name)
from fabgen.tune.objective import EpisodeRecipe, Weights, asdict_weights, planner_table
from fabgen.tune.pareto import front, parse_pick, pick_weighted
from fabgen.tune.plots import plot_boxes, plot_history, plot_importances, plot_pareto
from fabgen.tune.report import best_trial, trial_vector
from fabgen.tune.results_page import (ParetoOutcome, ProtocolComparison, hardware_section, mobile_section, page,
                                      pareto_section, protocol_section, world_section)
from fabgen.tune.search_space import random_vector
from fabgen.tune.study import StudyConfig, run_study


class _Runner:
    """Builds planners and runs studies on one storage, remembering what it did for the report."""

    def __init__(self, config: ExperimentConfig, out: Path, build_dir: Path,
                 progress: Callable[[str], None] | None) -> None:
        self.config, self.out, self.build_dir = config, out, build_dir.resolve()
        self.progress = progress or (lambda line: None)
        # and the multi-objective study of experiment 7 and the hardware studies of experiment 9
        self.n_studies = len(planned_studies(config)) + 1 + config.tuning_seeds
        self.n_evaluations = 0
        self.n_started = 0   # studies started by this run (the multi-objective one included)
        self.n_planned_evaluations = (3 + len(TRANSFER_ROBOTS) + len(PROTOCOL_SCENARIOS) + len(OBSERVATIONS)
                                      + len(WORLD_SCENARIOS) + len(PAPER_MOBILE_SCENARIOS) + len(CONTROLLERS))
        self.done: dict[str, tuple[np.ndarray, Any]] = {}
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

    def tune(self, robot: str, scenario: str, proto: Protocol, trials: int | None = None,
             duration: float | None = None, controller: str = "ideal") -> tuple[np.ndarray, Any]:
        """The best parameter vector and the study of ``robot`` on ``scenario`` under ``proto`` (a study
        already run by this run is not run again); ``trials`` and ``duration`` [s] default to the config's,
        ``controller`` is the episodes' low-level controller (the study name gets ``-cCONTROLLER`` but for the
        ideal one)."""
        c = self.config
        trials = c.trials if trials is None else trials
        duration = c.duration if duration is None else duration
        name = study_name(robot, scenario, proto, c, trials, duration)
        if controller != "ideal":
            name += f"-c{controller}"
        if name in self.done:
            return self.done[name]
        recipe = EpisodeRecipe(str(self.planner(robot)), scenario, proto.seed, proto.episodes, self.weights,
                               duration, controller=controller)
        self.n_started += 1
        what = f"study {self.n_started}/{self.n_studies} {name}"
        self.progress(f"{what}: tuning {trials} trials ...")
        outcome = run_study(StudyConfig(self.storage, name, trials, proto.seed, c.jobs, progress=False,
                                        table=planner_table(recipe.planner_dir), resume_anyway=c.resume_anyway),
                            recipe)
        best = best_trial(outcome.study)
        self.progress(f"{what}: {outcome.complete} trials ({outcome.new_trials} new) in {outcome.wall_s:.1f} s, "
                      f"best cost {best.value:.4f}")
        manual = [t for t in outcome.study.get_trials() if t.user_attrs.get("source") == "manual"]
        self.studies.append({"study": name, "robot": robot, "scenario": scenario, "protocol": proto,
                             "trials": outcome.complete, "best_trial": best.number, "best_cost": float(best.value),
                             "manual_cost": float(manual[0].value) if manual and manual[0].value is not None else None,
                             "wall_s": round(outcome.wall_s, 1), "new_trials": outcome.new_trials,
                             "code": outcome.study.user_attrs.get("code")})
        self.done[name] = (trial_vector(best, study_table(outcome.study)), outcome.study)
        return self.done[name]

    def evaluate(self, robot: str, scenario: str, sets: dict[str, np.ndarray],
                 observe: str = "state", duration: float | None = None, controller: str = "ideal") -> list[SetResult]:
        self.n_evaluations += 1
        what = f"evaluation {self.n_evaluations}/{self.n_planned_evaluations} {robot} on {scenario}"
        if observe != "state":
            what += f" (observe {observe})"
        if controller != "ideal":
            what += f" ({controller} controller)"
        self.progress(f"{what}: {len(sets)} sets x {len(self.seeds)} test episodes ...")
        t0 = time.perf_counter()
        results = evaluate_sets(self.planner(robot), scenario, sets, self.seeds, self.weights,
                                self.config.duration if duration is None else duration, observe=observe,
                                controller=controller)
        best = min(results, key=lambda r: float(np.mean(r.costs)))
        self.progress(f"{what}: done in {time.perf_counter() - t0:.1f} s, lowest mean cost {best.label} "
                      f"{np.mean(best.costs):.4f}")
        return results



def _compare_protocols(run: _Runner, scenario: str) -> ProtocolComparison:
    c = run.config
    protos = {name: [protocol(c, name, i) for i in range(c.tuning_seeds)] for name in PROTOCOLS}
    sets = {"manual": manual_vector()}
    wall = {}
    for name, seeds in protos.items():
        for p in seeds:
            sets[p.label] = run.tune("panda", scenario, p)[0]
        names = {study_name("panda", scenario, p, c) for p in seeds}
        wall[name] = float(sum(s["wall_s"] for s in run.studies if s["study"] in names))
    return ProtocolComparison(scenario, run.evaluate("panda", scenario, sets), protos, wall)


def run_all(config: ExperimentConfig, out: Path, build_dir: Path,
            progress: Callable[[str], None] | None = None) -> Path:
    """Run the experiments and write ``out/results.md`` with figures under ``out/figures``;
    ``progress`` gets a line before and after each study and evaluation."""
    t0 = time.perf_counter()
    run = _Runner(config, out, build_dir, progress)
    main = protocol(config, config.protocol)
    ring_best, ring_study = run.tune("panda", "ring", main)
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
        own, _ = run.tune(robot, "ring", main)
        cross[f"{robot}, ring"] = run.evaluate(robot, "ring", {"manual": manual_vector(), "panda-ring-tuned": ring_best,
                                                                f"{robot}-tuned": own})
    table_best, _ = run.tune("panda", "table", main)
    cross["panda, table"] = run.evaluate("panda", "table", {"manual": manual_vector(), "ring-tuned": ring_best,
                                                             "table-tuned": table_best})
    plot_boxes({f"{case}: {r.label}": r.costs for case, rs in cross.items() for r in rs if r.label != "manual"},
               run.figures / "cross_evaluation.png", "transferred (panda / ring) vs tuned on the target")

    comparisons = [_compare_protocols(run, scenario) for scenario in PROTOCOL_SCENARIOS]
    plot_boxes({f"{cmp.scenario}: {r.label}": r.costs for cmp in comparisons for r in cmp.results},
               run.figures / "protocols.png", f"Panda: paper vs robust protocol, {len(run.seeds)} test episodes")

    world_best = {scenario: run.tune("panda", scenario, main)[0] for scenario in WORLD_SCENARIOS}
    observed = {mode: run.evaluate("panda", "dynamic", {"manual": manual_vector(), "dynamic-tuned": world_best["dynamic"]},
                                   observe=mode)
                for mode, _ in OBSERVATIONS}
    world = {scenario: run.evaluate("panda", scenario, {"manual": manual_vector(), "ring-tuned": ring_best,
                                                        f"{scenario}-tuned": best})
             for scenario, best in world_best.items()}
    plot_boxes({f"{scenario}: {r.label}": r.costs for scenario, rs in world.items() for r in rs},
               run.figures / "dynamic_world.png", f"Panda: dynamic and shelf, {len(run.seeds)} test episodes")

    sections = (protocol_section(config, comparisons) + world_section(config, observed, world)
                + pareto_section(config, _pareto(run, ring_study, ring_best))
                + mobile_section(config, main, _mobile(run, main)) + hardware_section(config, _hardware(run)))
    wall = time.perf_counter() - t0
    path = out / "results.md"
    path.write_text(page(config, run.studies, run.figure_names, Path(run.storage).name, wall, exp1, cross, sections))
    return path



def _pareto(run: _Runner, ring_study: Any, ring_best: np.ndarray) -> ParetoOutcome:
    """Experiment 7: the multi-objective study of Panda ring (the protocol, trials and seed of experiment 1), the
    pick of the paper's weights from its front, experiment 1's best marked on the figure, and both sets (with
    the manual one) on the held-out test episodes."""
    c = run.config
    main = protocol(c, c.protocol)
    name = study_name("panda", "ring", main, c) + "-m" + "_".join(PARETO_OBJECTIVES)
    recipe = EpisodeRecipe(str(run.planner("panda")), "ring", main.seed, main.episodes, run.weights, c.duration,
                           objectives=PARETO_OBJECTIVES)
    run.n_started += 1
    what = f"study {run.n_started}/{run.n_studies} {name}"
    run.progress(f"{what}: tuning {c.trials} trials ...")
    outcome = run_study(StudyConfig(run.storage, name, c.trials, main.seed, c.jobs, progress=False,
                                    objectives=PARETO_OBJECTIVES, resume_anyway=c.resume_anyway), recipe)
    study = outcome.study
    trials = front(study)
    run.progress(f"{what}: {outcome.complete} trials ({outcome.new_trials} new) in {outcome.wall_s:.1f} s, "
                 f"{len(trials)} on the front")
    weights = parse_pick(",".join(f"{k}={v}" for k, v in asdict_weights(run.weights).items()), PARETO_OBJECTIVES)
    pick = pick_weighted(study, weights)
    best = best_trial(ring_study)
    held_out = run.evaluate("panda", "ring", {"manual": manual_vector(), "front-pick": trial_vector(pick),
                                              "weighted-study-best": ring_best})
    result = ParetoOutcome(study, outcome.complete, trials, weights, pick, best, held_out)
    weighted = f"weighted study's best (trial {best.number}, {best.value:.4f})"
    plot_pareto(study, PARETO_OBJECTIVES, run.figures / "pareto_panda_ring.png", pick,
                f"paper weights' pick (trial {pick.number}, {result.score:.4f})",
                marks={weighted: result.weighted_terms})
    return result


def _mobile(run: _Runner, main: Protocol) -> dict[str, list[SetResult]]:
    """Experiment 8: the mobile manipulator tuned on :data:`MOBILE_TUNE_SCENARIO` with :func:`mobile_trials`
    trials and episodes of the mobile scenarios' length, manual vs tuned on the held-out episodes of every mobile
    scenario (by scenario)."""
    c = run.config
    n_trials, duration = mobile_trials(c), mobile_duration(c)
    best, study = run.tune(MOBILE_ROBOT, MOBILE_TUNE_SCENARIO, main, n_trials, duration)
    plot_history(study, run.figures / f"history_{MOBILE_ROBOT}_{MOBILE_TUNE_SCENARIO}.png")
    results = {scenario: run.evaluate(MOBILE_ROBOT, scenario, {"manual": MOBILE_TABLE.manual_vector(),
                                                               f"{MOBILE_TUNE_SCENARIO}-tuned": best},
                                      duration=duration)
               for scenario in PAPER_MOBILE_SCENARIOS}
    plot_boxes({f"{scenario}: {r.label}": r.costs for scenario, rs in results.items() for r in rs},
               run.figures / "mobile.png", f"{MOBILE_ROBOT}: {len(run.seeds)} test episodes per scenario")
    return results


def _hardware(run: _Runner) -> dict[str, list[SetResult]]:
    """Experiment 9: the Panda on ring tuned by the paper's protocol on the ideal servo and on the hardware proxy
    from each tuning seed of experiment 4 (the ideal studies are experiment 4's), every set and the manual one on
    the held-out episodes with each controller (by controller)."""
    c = run.config
    protos = [protocol(c, "paper", i) for i in range(c.tuning_seeds)]
    sets = {"manual": manual_vector()}
    for p in protos:
        sets[f"ideal-s{p.seed}"] = run.tune("panda", "ring", p)[0]
        sets[f"hardware-s{p.seed}"] = run.tune("panda", "ring", p, controller="hardware")[0]
    results = {controller: run.evaluate("panda", "ring", sets, controller=controller) for controller in CONTROLLERS}
    plot_boxes({f"{controller}: {r.label}": r.costs for controller, rs in results.items() for r in rs},
               run.figures / "hardware.png", f"Panda, ring: tuned on ideal / hardware, evaluated on each, "
                                             f"{len(run.seeds)} test episodes")
    return results
