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

A *protocol* is the objective of a study. ``paper``: the weighted cost of the one fixed scenario of the tuning
seed ``S`` (``fabgen tune --seed S``). ``robust``: the mean weighted cost over the K scenarios of seeds
``S .. S+K-1`` (``fabgen tune --seed S --episodes K``). The sampler is seeded with ``S`` in both. Experiments
1-3 use :attr:`ExperimentConfig.protocol` with ``S = seed``; experiment 4 always runs both protocols, the
i-th tuning seed being ``seed + i`` for ``paper`` and ``seed + i K`` for ``robust`` (disjoint scenario sets),
so that its spread across tuning seeds is the spread of what one ``fabgen tune`` run gives.

Every study has the manual parameters as trial 0; every comparison runs on the same held-out test episodes
(seeds ``TEST_SEED_OFFSET + i``). Studies live in one SQLite file under the build folder, so a rerun with the
same options reuses them; a study shared by two experiments runs once. ``results.md`` and its figures go to
the output folder (``fabgen experiments`` defaults it to the build folder; the repository's
``docs/results.md`` is regenerated on purpose with ``--out docs``). A ``progress`` callback gets one line
before and after each study and evaluation (``study i/N``, ``evaluation i/M``).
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
from fabgen.params import MOBILE_TABLE, manual_vector, tuned_parameters
from fabgen.sim.control import CONTROLLERS, ControlConfig
from fabgen.scenarios.mobile import MOBILE_DURATION
from fabgen.scenarios.model import DEFAULT_DURATION, check_duration
from fabgen.scenarios.scenario import MOBILE_SCENARIOS
from fabgen.scenarios.setups import ScenarioError
from fabgen.tune.evaluate import RANDOM_SETS_SEED, SetResult, evaluate_sets, test_seeds
from fabgen.tune.objective import (TEST_SEED_OFFSET, EpisodeRecipe, ObjectiveError, Weights, asdict_weights,
                                   planner_table)
from fabgen.tune.pareto import front, parse_pick, pick_weighted, values_of, weighted_score
from fabgen.tune.plots import plot_boxes, plot_history, plot_importances, plot_pareto
from fabgen.tune.report import best_trial, trial_vector
from fabgen.tune.search_space import random_vector
from fabgen.tune.accounting import study_table
from fabgen.tune.study import StudyConfig, run_study

#: robots of the transfer experiment (the paper's UR5 and iiwa, and the xArm7 as a fourth)
TRANSFER_ROBOTS = ("ur5", "iiwa7", "xarm7")
#: the mobile manipulator of experiment 8, the scenario it is tuned on, and its trials as a share of the arms'
#: (the paper: N = 30 on the mobile manipulator, 60 on the arms)
MOBILE_ROBOT = "boxer_panda"
MOBILE_TUNE_SCENARIO = "mobile_reach"
MOBILE_TRIAL_SHARE = 0.5
#: obstacle slots of the experiment planners (ring and table both have 10 spheres)
MAX_OBSTACLES = 10
#: scenarios of the protocol comparison (experiment 4)
PROTOCOL_SCENARIOS = ("ring", "table")
#: tuning protocols: the paper's fixed scenario, or the mean over K seeded scenarios
PROTOCOLS = ("paper", "robust")
#: scenarios of the dynamic world's tuned-vs-manual comparison (experiment 6)
WORLD_SCENARIOS = ("dynamic", "shelf")
#: objectives of the Pareto study (experiment 7): the terms of the paper's weighted cost
PARETO_OBJECTIVES = ("dist", "path", "clear")
#: what the planner observes in experiment 5 (fabgen.sim.episode.OBSERVE_MODES), with the rows' labels
OBSERVATIONS = (("state", "dynamic leaves, true velocity and acceleration"),
                ("position", "dynamic leaves, finite-difference estimates of the positions"),
                ("static", "static leaves: positions only, at rest"))


@dataclass(frozen=True)
class ExperimentConfig:
    """Sizes of the experiments (defaults: the paper's 60 trials, 7 random sets).

    Attributes:
        protocol: ``paper`` or ``robust``, the objective of the studies of experiments 1-3.
        episodes: K, the scenarios of one robust objective (>= 2; K = 1 is the paper's protocol).
        tuning_seeds: tuning seeds per protocol and scenario in experiment 4.
    """

    trials: int = 60
    test_seeds: int = 20
    random_sets: int = 7
    duration: float = 30.0
    jobs: int = 1
    seed: int = 0
    protocol: str = "paper"
    episodes: int = 5
    tuning_seeds: int = 3

    def __post_init__(self) -> None:
        """Refuse bad sizes before any planner is built."""
        if self.protocol not in PROTOCOLS:
            raise ObjectiveError(f"--protocol must be one of {', '.join(PROTOCOLS)}, got {self.protocol!r}")
        _check_size("episodes", self.episodes, 2, " (the scenarios of one robust objective; one fixed scenario "
                                                  "is --protocol paper)")
        for name in ("trials", "test_seeds", "jobs", "tuning_seeds"):
            _check_size(name, getattr(self, name), 1)
        _check_size("random_sets", self.random_sets, 0)
        try:
            check_duration(self.duration)
        except ScenarioError as e:
            raise ObjectiveError(f"--{e}") from None


def _check_size(name: str, value: Any, minimum: int, why: str = "") -> None:
    """``value`` of the option ``--name`` must be an integer ``>= minimum`` (bools are not integers here)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ObjectiveError(f"--{name.replace('_', '-')} must be an integer >= {minimum}{why}, got {value!r}")

DEFAULTS = ExperimentConfig()


@dataclass(frozen=True)
class Protocol:
    """One study's objective: ``episodes`` scenarios from tuning seed ``seed`` (the sampler's seed too)."""

    name: str
    seed: int
    episodes: int

    @property
    def label(self) -> str:
        """``paper-s0`` or ``robust-k5-s0``."""
        return f"paper-s{self.seed}" if self.name == "paper" else f"robust-k{self.episodes}-s{self.seed}"


def protocol(config: ExperimentConfig, name: str, i: int = 0) -> Protocol:
    """The ``i``-th tuning seed of protocol ``name``: ``seed + i`` (paper) or ``seed + i K`` (robust)."""
    if name == "paper":
        return Protocol("paper", config.seed + i, 1)
    return Protocol("robust", config.seed + i * config.episodes, config.episodes)


def planned_studies(config: ExperimentConfig) -> list[tuple[str, str, Protocol]]:
    """Every distinct study of one run, in run order: ``(robot, scenario, protocol)``."""
    main = protocol(config, config.protocol)
    plan = [("panda", "ring", main)] + [(r, "ring", main) for r in TRANSFER_ROBOTS] + [("panda", "table", main)]
    for scenario in PROTOCOL_SCENARIOS:
        for name in PROTOCOLS:
            plan += [("panda", scenario, protocol(config, name, i)) for i in range(config.tuning_seeds)]
    plan += [("panda", scenario, main) for scenario in WORLD_SCENARIOS]
    plan += [(MOBILE_ROBOT, MOBILE_TUNE_SCENARIO, main)]
    return list(dict.fromkeys(plan))


def mobile_trials(config: ExperimentConfig) -> int:
    """Trials of the mobile manipulator's study: :data:`MOBILE_TRIAL_SHARE` of the arms' (30 of 60), at least 1."""
    return max(1, round(MOBILE_TRIAL_SHARE * config.trials))


def mobile_duration(config: ExperimentConfig) -> float:
    """Episode length of experiment 8 [s]: the mobile scenarios' (20 s) scaled as ``--duration`` scales the
    arms' 30 s (a reduced run shortens both alike)."""
    return MOBILE_DURATION * config.duration / DEFAULT_DURATION


def study_name(robot: str, scenario: str, proto: Protocol, config: ExperimentConfig, trials: int | None = None,
               duration: float | None = None) -> str:
    """``ROBOT-SCENARIO-sSEED-nTRIALS-dDURATION``, with ``-kK`` for a robust study (trials and duration: the
    config's unless given)."""
    k = "" if proto.name == "paper" else f"-k{proto.episodes}"
    n = config.trials if trials is None else trials
    d = config.duration if duration is None else duration
    return f"{robot}-{scenario}-s{proto.seed}{k}-n{n}-d{d:g}"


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
                                      + len(WORLD_SCENARIOS) + len(MOBILE_SCENARIOS) + len(CONTROLLERS))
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
                                        table=planner_table(recipe.planner_dir)), recipe)
        best = best_trial(outcome.study)
        self.progress(f"{what}: {outcome.complete} trials ({outcome.new_trials} new) in {outcome.wall_s:.1f} s, "
                      f"best cost {best.value:.4f}")
        manual = [t for t in outcome.study.get_trials() if t.user_attrs.get("source") == "manual"]
        self.studies.append({"study": name, "robot": robot, "scenario": scenario, "protocol": proto,
                             "trials": outcome.complete, "best_trial": best.number, "best_cost": float(best.value),
                             "manual_cost": float(manual[0].value) if manual and manual[0].value is not None else None,
                             "wall_s": round(outcome.wall_s, 1)})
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


@dataclass(frozen=True)
class ProtocolComparison:
    """Experiment 4 on one scenario: the held-out results of the manual set and of every tuned set.

    Attributes:
        scenario: ``ring`` or ``table``.
        results: the manual set, then each protocol's tuning seeds, labelled by :attr:`Protocol.label`.
        protocols: ``{protocol name: its tuning seeds}`` in :data:`PROTOCOLS` order.
        wall_s: ``{protocol name: tuning wall time of its studies [s]}`` (0 for a study resumed complete).
    """

    scenario: str
    results: list[SetResult]
    protocols: dict[str, list[Protocol]]
    wall_s: dict[str, float]

    def costs(self, proto: Protocol) -> np.ndarray:
        """Held-out costs of the set tuned under ``proto``, one per test seed."""
        return np.array(next(r.costs for r in self.results if r.label == proto.label), dtype=float)


def spread(values: np.ndarray | list[float]) -> tuple[float, float | None]:
    """Mean and sample standard deviation ``sqrt(sum (v - mean)^2 / (n - 1))`` (``None`` for one value)."""
    v = np.asarray(values, dtype=float)
    return float(v.mean()), (float(v.std(ddof=1)) if v.size > 1 else None)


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
    """Run the four experiments and write ``out/results.md`` with figures under ``out/figures``;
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

    pareto = _pareto_section(run, ring_study, ring_best)
    mobile = _mobile_section(run, main)
    hardware = _hardware_section(run)
    wall = time.perf_counter() - t0
    path = out / "results.md"
    path.write_text(_markdown(run, exp1, cross, comparisons, wall,
                              _world_section(run, observed, world) + pareto + mobile + hardware))
    return path


def _hardware_section(run: _Runner) -> list[str]:
    """Experiment 9, as markdown: the Panda on ring tuned by the paper's protocol on the ideal servo and on the
    hardware proxy from each tuning seed of experiment 4 (the ideal studies are experiment 4's), every set and
    the manual one on the held-out episodes with each controller, and the paired difference of the two tuned
    sets of each seed on the hardware proxy."""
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
    n = len(run.seeds)
    model = ", ".join(f"{k} {v}" for k, v in ControlConfig(controller="hardware").describe().items()
                      if k not in ("controller", "joints"))
    stats = {controller: {r.label: r.stats() for r in rs} for controller, rs in results.items()}
    costs = {r.label: np.array(r.costs) for r in results["hardware"]}
    lines = [
        "## 9. Sim-to-real on a hardware proxy (Panda, ring)", "",
        "The paper tuned on the real robot and found that the low-level controller matters (accumulated distance "
        "0.14 m tuned on the robot vs 0.16 m tuned in simulation). Here the robot is a hardware proxy, "
        "`--controller hardware` (`fabgen/sim/control.py`, docs/tuning.md): the URDF's torque limits with gravity "
        "compensation inside them, a joint velocity PI controller with Franka's joint impedance gains, the joints' "
        f"friction, damping and reflected rotor inertia, and {model}. From each tuning seed S of experiment 4 "
        f"(the paper's protocol, {c.trials} trials, S = {', '.join(str(p.seed) for p in protos)}), `ideal-sS` is "
        f"tuned on the ideal servo (experiment 4's study) and `hardware-sS` on the proxy; every set runs on the "
        f"same {n} held-out test episodes with each controller (mean ± sd over the episodes).", "",
        "| parameter set | on ideal: cost | on hardware: cost | on hardware: c_dist | on hardware: c_path | "
        "on hardware: success | on hardware: contact |",
        "|---|---|---|---|---|---|---|",
    ]
    for label in sets:
        on_ideal, on_hw = stats["ideal"][label], stats["hardware"][label]
        lines.append(f"| {label} | {on_ideal['cost']['mean']:.4f} ± {on_ideal['cost']['std']:.4f} | "
                     f"{on_hw['cost']['mean']:.4f} ± {on_hw['cost']['std']:.4f} | {on_hw['c_dist']['mean']:.4f} | "
                     f"{on_hw['c_path']['mean']:.3f} | {on_hw['success_rate']:.0%} | {on_hw['contact_rate']:.0%} |")
    lines.append("")
    diffs = []
    for p in protos:
        d = costs[f"hardware-s{p.seed}"] - costs[f"ideal-s{p.seed}"]
        diffs.append(d)
        mean, sd = spread(d)
        lines.append(f"- tuning seed {p.seed}: on the hardware proxy, hardware - ideal = {mean:+.4f}"
                     + ("" if sd is None else f" ± {sd:.4f}") + f" (paired, {d.size} episodes; hardware-tuned "
                     f"lower on {int(np.sum(d < 0))}).")
    for name in ("ideal", "hardware"):
        means = [float(np.mean(costs[f"{name}-s{p.seed}"])) for p in protos]
        mean, sd = spread(means)
        lines.append(f"- tuned on {name}, across tuning seeds: {mean:.4f}" + ("" if sd is None else f" ± {sd:.4f}")
                     + f" on the hardware proxy (worst tuning seed {max(means):.4f}).")
    all_d = np.concatenate(diffs)
    mean, sd = spread(all_d)
    lines += [f"- all pairs: hardware - ideal = {mean:+.4f}" + ("" if sd is None else f" ± {sd:.4f}")
              + f" over {all_d.size} pairs; hardware-tuned lower on {int(np.sum(all_d < 0))}.", ""]
    for controller, rs in results.items():
        lines += [f"### panda, ring, evaluated on the {controller} controller", ""] + _md_table(rs) + [""]
    lines += ["![hardware](figures/hardware.png)", ""]
    return lines


def _mobile_section(run: _Runner, main: Protocol) -> list[str]:
    """Experiment 8, as markdown: the mobile manipulator tuned on :data:`MOBILE_TUNE_SCENARIO` with
    :func:`mobile_trials` trials and episodes of the mobile scenarios' length, manual vs tuned on the held-out
    episodes of every mobile scenario."""
    c = run.config
    n_trials, duration = mobile_trials(c), mobile_duration(c)
    best, study = run.tune(MOBILE_ROBOT, MOBILE_TUNE_SCENARIO, main, n_trials, duration)
    plot_history(study, run.figures / f"history_{MOBILE_ROBOT}_{MOBILE_TUNE_SCENARIO}.png")
    results = {scenario: run.evaluate(MOBILE_ROBOT, scenario, {"manual": MOBILE_TABLE.manual_vector(),
                                                               f"{MOBILE_TUNE_SCENARIO}-tuned": best},
                                      duration=duration)
               for scenario in MOBILE_SCENARIOS}
    plot_boxes({f"{scenario}: {r.label}": r.costs for scenario, rs in results.items() for r in rs},
               run.figures / "mobile.png", f"{MOBILE_ROBOT}: {len(run.seeds)} test episodes per scenario")
    n = len(run.seeds)
    lines = [
        "## 8. Mobile manipulation (Panda on a differential-drive Boxer)", "",
        f"`{MOBILE_ROBOT}` (10 coordinates, the planner in u = (v, omega, qdot_arm), the base's weights m_base_x, "
        f"m_base_y, m_rot tuned with Table 1: {len(MOBILE_TABLE.tuned())} parameters) tuned on "
        f"`{MOBILE_TUNE_SCENARIO}` (a shelf 3-3.9 m away, obstacles beside the way, the floor) with {n_trials} "
        f"trials ({MOBILE_TRIAL_SHARE:g} of the arms', as the paper's N = 30 against 60), protocol `{main.label}`, "
        f"{duration:g} s episodes; manual vs tuned on {n} held-out test episodes of `mobile_reach` and of "
        "`mobile_picking` (the product moving along the shelf at 2-5 cm/s, its velocity given to the planner). "
        "Success: the goal reached within 5 cm at the end; contact: any MuJoCo contact of the robot, base "
        "included.", "",
    ]
    for scenario, rs in results.items():
        lines += [f"### {MOBILE_ROBOT}, {scenario}", ""] + _md_table(rs) + [""]
    lines += [f"![mobile](figures/mobile.png) ![history](figures/history_{MOBILE_ROBOT}_{MOBILE_TUNE_SCENARIO}.png)",
              ""]
    return lines


def _pareto_section(run: _Runner, ring_study: Any, ring_best: np.ndarray) -> list[str]:
    """Experiment 7, as markdown: the multi-objective study of Panda ring (the protocol, trials and seed of
    experiment 1), the pick of the paper's weights from its front, experiment 1's best marked on the figure,
    and both sets (with the manual one) on the held-out test episodes."""
    c = run.config
    main = protocol(c, c.protocol)
    name = study_name("panda", "ring", main, c) + "-m" + "_".join(PARETO_OBJECTIVES)
    recipe = EpisodeRecipe(str(run.planner("panda")), "ring", main.seed, main.episodes, run.weights, c.duration,
                           objectives=PARETO_OBJECTIVES)
    run.n_started += 1
    what = f"study {run.n_started}/{run.n_studies} {name}"
    run.progress(f"{what}: tuning {c.trials} trials ...")
    outcome = run_study(StudyConfig(run.storage, name, c.trials, main.seed, c.jobs, progress=False,
                                    objectives=PARETO_OBJECTIVES), recipe)
    study = outcome.study
    trials = front(study)
    run.progress(f"{what}: {outcome.complete} trials ({outcome.new_trials} new) in {outcome.wall_s:.1f} s, "
                 f"{len(trials)} on the front")
    weights = parse_pick(",".join(f"{k}={v}" for k, v in asdict_weights(run.weights).items()), PARETO_OBJECTIVES)
    pick = pick_weighted(study, weights)
    score = weighted_score(values_of(pick, PARETO_OBJECTIVES), weights)
    best = best_trial(ring_study)
    terms = {name: best.user_attrs["metrics"][f"c_{name}"] for name in PARETO_OBJECTIVES}
    weighted = f"weighted study's best (trial {best.number}, {best.value:.4f})"
    plot_pareto(study, PARETO_OBJECTIVES, run.figures / "pareto_panda_ring.png", pick,
                f"paper weights' pick (trial {pick.number}, {score:.4f})", marks={weighted: terms})
    held_out = run.evaluate("panda", "ring", {"manual": manual_vector(), "front-pick": trial_vector(pick),
                                              "weighted-study-best": ring_best})
    w = ", ".join(f"{k}={v:g}" for k, v in weights.items())
    rows = [("manual (trial 0)", next(t for t in study.get_trials() if t.user_attrs.get("source") == "manual")),
            (f"picked by the paper's weights (trial {pick.number})", pick)]
    rows += [(f"least {name} on the front (trial {t.number})", t)
             for i, name in enumerate(PARETO_OBJECTIVES) for t in [min(trials, key=lambda t: t.values[i])]]
    lines = [
        "## 7. The Pareto front (Panda, ring)", "",
        f"A multi-objective study (`fabgen tune --objectives {','.join(PARETO_OBJECTIVES)}`: TPE's multi-objective "
        f"mode, the protocol, {c.trials} trials and seed of experiment 1, the manual parameters as trial 0) "
        f"minimizes the three terms of the weighted cost apart. {len(trials)} of its {outcome.complete} trials are "
        f"on its front. The paper's weights ({w}; `--pick {','.join(f'{k}={v:g}' for k, v in weights.items())}`) "
        f"pick trial {pick.number}, weighted cost {score:.4f}; the weighted study of experiment 1, with the same "
        f"budget, reached {best.value:.4f} (trial {best.number}; the diamond in the figure).", "",
        "| trial | c_dist | c_path | c_clear | weighted cost |", "|---|---|---|---|---|",
    ]
    for label, t in rows:
        v = values_of(t, PARETO_OBJECTIVES)
        lines.append(f"| {label} | {v['dist']:.4f} | {v['path']:.4f} | {v['clear']:.4f} | "
                     f"{weighted_score(v, weights):.4f} |")
    lines.append(f"| weighted study's best (experiment 1, trial {best.number}) | {terms['dist']:.4f} | "
                 f"{terms['path']:.4f} | {terms['clear']:.4f} | {best.value:.4f} |")
    lines += ["", "![Pareto front](figures/pareto_panda_ring.png)", "",
              f"On the {len(run.seeds)} held-out test episodes:", ""] + _md_table(held_out) + [""]
    return lines


def _world_section(run: _Runner, observed: dict[str, list[SetResult]],
                   world: dict[str, list[SetResult]]) -> list[str]:
    """Experiments 5 and 6 (the dynamic world), as markdown."""
    n = len(run.seeds)
    lines = [
        "## 5. The dynamic world: dynamic vs static-only leaves (Panda, dynamic)", "",
        f"`dynamic`: spheres crossing the path to the goal at 0.1-0.5 m/s ({n} held-out test episodes, the same for "
        "every row). The same compiled planner observes the obstacles three ways (`fabgen sim --observe`): their "
        "true position, velocity and acceleration; finite-difference estimates from the positions (a camera); or "
        "their positions only, at rest, which is exactly the static-world planner re-planning on each period's "
        "positions. Success: the goal reached (within 5 cm at the end); contact: any MuJoCo contact of the "
        "robot with an obstacle; min clearance: the smallest signed distance of the collision spheres to the "
        "obstacles over the episode (negative: penetration of the planner's model).", "",
        "| planner observes | parameter set | success | contact | success without contact | min clearance "
        "(mean, worst) [m] | cost (mean ± sd) |",
        "|---|---|---|---|---|---|---|",
    ]
    labels = dict(OBSERVATIONS)
    for mode, results in observed.items():
        for r in results:
            s = r.stats()
            clean = np.mean([bool(e["success"]) and e["contact_steps"] == 0 for e in r.episodes])
            worst = min(float(e["min_clearance"]) for e in r.episodes)
            lines.append(f"| {labels[mode]} | {r.label} | {s['success_rate']:.0%} | {s['contact_rate']:.0%} | "
                         f"{clean:.0%} | {s['min_clearance']['mean']:.3f}, {worst:.3f} | "
                         f"{s['cost']['mean']:.3f} ± {s['cost']['std']:.3f} |")
    lines += ["", "## 6. Tuned vs manual in the dynamic world (Panda, dynamic and shelf)", "",
              "Each scenario's own tuned set (protocol and trials as in experiments 1-3), the manual set and the "
              f"ring-tuned set, on {n} held-out test episodes.", ""]
    for scenario, results in world.items():
        lines += [f"### panda, {scenario}", ""] + _md_table(results) + [""]
    lines += ["![dynamic world](figures/dynamic_world.png)", ""]
    return lines


def _protocol_section(run: _Runner, comparisons: list[ProtocolComparison]) -> list[str]:
    c = run.config
    n = len(run.seeds)
    paper, robust = (protocol(c, name) for name in PROTOCOLS)
    lines = [
        f"## 4. Tuning protocols: one fixed scenario vs the mean over K = {c.episodes} (Panda, ring and table)", "",
        f"Paper protocol: a study tunes on the fixed scenario of its tuning seed S (`fabgen tune --seed S`), "
        f"S = {', '.join(str(p.seed) for p in comparisons[0].protocols['paper'])}. Robust protocol: on the mean "
        f"cost of the {c.episodes} scenarios of seeds S..S+{c.episodes - 1} (`fabgen tune --seed S --episodes "
        f"{c.episodes}`), S = {', '.join(str(p.seed) for p in comparisons[0].protocols['robust'])} (no scenario "
        f"in two robust studies). Same sampler, {c.trials} trials per study, manual parameters as trial 0; every tuned "
        f"set and the manual one run on the same {n} held-out test episodes as above. "
        f"`{paper.label}` / `{robust.label}`: the set tuned under that protocol from tuning seed S. Held-out "
        f"cost: mean ± sd over the {n} test episodes (population sd, as in the tables above); across tuning "
        f"seeds: mean ± sample sd (n - 1) of those means; paired: robust - paper on the same test episode, "
        f"the i-th tuning seed of each protocol paired, over all {n} x {c.tuning_seeds} pairs.", "",
        "| scenario | protocol | held-out cost per tuning seed | across tuning seeds | worst tuning seed | "
        "tuning wall [s] |",
        "|---|---|---|---|---|---|",
    ]
    for cmp in comparisons:
        for name, protos in cmp.protocols.items():
            per = [spread(cmp.costs(p)) for p in protos]
            means = [m for m, _ in per]
            mean, sd = spread(means)
            per_text = ", ".join(f"{p.seed}: {np.mean(cmp.costs(p)):.3f} ± {np.std(cmp.costs(p)):.3f}"
                                 for p in protos)
            across = f"{mean:.3f}" + ("" if sd is None else f" ± {sd:.3f}")
            k = "1 fixed scenario" if name == "paper" else f"K = {c.episodes}"
            lines.append(f"| {cmp.scenario} | {name} ({k}) | {per_text} | {across} | {max(means):.3f} | "
                         f"{cmp.wall_s[name]:.1f} |")
    lines.append("")
    for cmp in comparisons:
        d = np.concatenate([cmp.costs(r) - cmp.costs(p)
                            for p, r in zip(cmp.protocols["paper"], cmp.protocols["robust"])])
        mean, sd = spread(d)
        lines.append(f"- {cmp.scenario}: robust - paper = {mean:+.4f}" + ("" if sd is None else f" ± {sd:.4f}")
                     + f" (paired, {d.size} pairs); robust lower on {int(np.sum(d < 0))}, equal on "
                     f"{int(np.sum(d == 0))}, higher on {int(np.sum(d > 0))}.")
    lines.append("")
    for cmp in comparisons:
        lines += [f"### panda, {cmp.scenario}: every tuned set", ""] + _md_table(cmp.results) + [""]
    lines += ["![protocols](figures/protocols.png)", ""]
    return lines


def _markdown(run: _Runner, exp1: list[SetResult], cross: dict[str, list[SetResult]],
              comparisons: list[ProtocolComparison], wall: float, world: list[str]) -> str:
    c = run.config
    dt = ControlConfig().dt
    steps = round(c.duration / dt)
    w = Weights.paper()
    main = protocol(c, c.protocol)
    if main.episodes == 1:
        objective = (f"one {c.duration:g} s episode ({steps} control steps at {dt:g} s) of the fixed tuning "
                     f"scenario of seed {main.seed}")
    else:
        objective = (f"{main.episodes} {c.duration:g} s episodes ({steps} control steps at {dt:g} s) averaged, "
                     f"the scenarios of seeds {main.seed}..{main.seed + main.episodes - 1}")
    label = "the paper's sizes" if (c.trials, c.random_sets) == (60, 7) else \
        f"REDUCED run: {c.trials} trials per study, {c.random_sets} random sets, {c.test_seeds} test episodes"
    lines = [
        "# Results: autotuning the compiled fabric planners",
        "",
        f"Generated by `fabgen experiments --trials {c.trials} --test-seeds {c.test_seeds} --random-sets "
        f"{c.random_sets} --duration {c.duration:g} --jobs {c.jobs} --seed {c.seed} --protocol {c.protocol} "
        f"--episodes {c.episodes} --tuning-seeds {c.tuning_seeds}` ({label}); total run time "
        f"{wall:.0f} s on {os.cpu_count()} CPUs ({platform.machine()}, Python {platform.python_version()}).",
        "",
        f"Setup: Optuna TPE (seeded, manual parameters enqueued as trial 0) over the {len(tuned_parameters())} "
        f"parameters of Table 1; objective: the weighted cost {w.dist:g} c_dist + {w.path:g} c_path + {w.clear:g} "
        f"c_clear (see `fabgen/sim/metrics.py` for the terms) of {objective}, in experiments 1-3 (protocol "
        f"`{c.protocol}`; experiment 4 compares both). "
        f"Evaluation: {c.test_seeds} randomized test episodes, scenario seeds "
        f"{TEST_SEED_OFFSET}..{TEST_SEED_OFFSET + c.test_seeds - 1} (never used for tuning). Random parameter "
        f"sets: `numpy.random.default_rng([{RANDOM_SETS_SEED}, i])`, uniform / log-uniform as in Table 1. "
        "The paper's iiwa is fabgen's KUKA LBR iiwa 7 R800 model (`fabgen/robots/iiwa7`, written from published "
        "data; example-robot-data has no iiwa); the xArm7 is a fourth robot.",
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
    lines += ["![cross evaluation](figures/cross_evaluation.png)", ""]
    lines += _protocol_section(run, comparisons)
    lines += world
    lines += ["Reproduce: `fabgen experiments` (options above); the studies are in "
              f"`{Path(run.storage).name}` under the build folder (`optuna-dashboard sqlite:///...`).", ""]
    return "\n".join(lines)

