"""results.md: the page that ``fabgen experiments`` writes, rendered from what the run measured (:func:`page`,
and one function per section of the experiments).

Held-out costs are means ± population sd over the test episodes (:func:`md_table`); spreads across tuning seeds
are means ± sample sd (:func:`spread`). The figures it links lie under ``figures/`` beside the page.
"""

from __future__ import annotations

import os
import platform
import subprocess
from dataclasses import dataclass
from typing import Any

import numpy as np

from fabgen.params import MOBILE_TABLE, tuned_parameters
from fabgen.scenarios.arm import MAX_DRAWS
from fabgen.sim.control import ControlConfig
from fabgen.sources import PACKAGE, code_identity
from fabgen.tune.evaluate import RANDOM_SETS_SEED, SetResult
from fabgen.tune.experiment_plan import (MOBILE_ROBOT, MOBILE_TRIAL_SHARE, MOBILE_TUNE_SCENARIO, OBSERVATIONS,
                                         PARETO_OBJECTIVES, PROTOCOLS, ExperimentConfig, Protocol, mobile_duration,
                                         mobile_trials, protocol)
from fabgen.tune.objective import TEST_SEED_OFFSET, Weights
from fabgen.tune.pareto import values_of, weighted_score


def md_table(results: list[SetResult], prefix: str = "") -> list[str]:
    """A markdown table of parameter sets: cost (mean ± sd, median), its terms and the episode rates."""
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


@dataclass(frozen=True)
class ParetoOutcome:
    """Experiment 7 as measured: the multi-objective study of Panda ring and its pick by the paper's weights.

    Attributes:
        study: the multi-objective study; ``complete`` its complete trials, ``front`` the trials on its front.
        weights: the paper's weights by objective; ``pick`` the trial of the front they pick.
        weighted_best: the best trial of experiment 1's weighted study (the same budget).
        held_out: the manual set, the pick and the weighted study's best on the held-out test episodes.
    """

    study: Any
    complete: int
    front: list[Any]
    weights: dict[str, float]
    pick: Any
    weighted_best: Any
    held_out: list[SetResult]

    @property
    def score(self) -> float:
        """The pick's weighted cost."""
        return weighted_score(values_of(self.pick, PARETO_OBJECTIVES), self.weights)

    @property
    def weighted_terms(self) -> dict[str, float]:
        """The cost terms of the weighted study's best trial, by objective."""
        return {name: self.weighted_best.user_attrs["metrics"][f"c_{name}"] for name in PARETO_OBJECTIVES}


def held_out_worlds() -> str:
    """How the worlds of the episodes are drawn (the sentence of the page's setup paragraph)."""
    return ("Held-out worlds, like the tuning ones, are drawn until they are feasible for the planner: an arm's "
            f"scenario draws its world again from its seed's generator (at most {MAX_DRAWS} draws) until the start "
            "pose is collision-free and a collision-free goal pose exists for the planner's collision spheres "
            "(`fabgen/scenarios/arm.py`); the mobile worlds are feasible by construction "
            "(`fabgen/scenarios/mobile.py`).")


def protocol_section(config: ExperimentConfig, comparisons: list[ProtocolComparison]) -> list[str]:
    """Experiment 4: the paper's and the robust protocol by scenario, each from several tuning seeds."""
    c, n = config, config.test_seeds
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
        lines += [f"### panda, {cmp.scenario}: every tuned set", ""] + md_table(cmp.results) + [""]
    lines += ["![protocols](figures/protocols.png)", ""]
    return lines


def world_section(config: ExperimentConfig, observed: dict[str, list[SetResult]],
                  world: dict[str, list[SetResult]]) -> list[str]:
    """Experiments 5 and 6 (the dynamic world): the Panda on ``dynamic`` by what the planner observes
    (``observed``, by mode of :data:`OBSERVATIONS`), and tuned vs manual by scenario (``world``)."""
    n = config.test_seeds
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
        lines += [f"### panda, {scenario}", ""] + md_table(results) + [""]
    lines += ["![dynamic world](figures/dynamic_world.png)", ""]
    return lines


def pareto_section(config: ExperimentConfig, outcome: ParetoOutcome) -> list[str]:
    """Experiment 7: the multi-objective study of Panda ring (the protocol, trials and seed of experiment 1), the
    pick of the paper's weights from its front against experiment 1's best, and both sets (with the manual one)
    on the held-out test episodes."""
    c, study, trials, weights = config, outcome.study, outcome.front, outcome.weights
    pick, best, score, terms = outcome.pick, outcome.weighted_best, outcome.score, outcome.weighted_terms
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
              f"On the {c.test_seeds} held-out test episodes:", ""] + md_table(outcome.held_out) + [""]
    return lines


def mobile_section(config: ExperimentConfig, main: Protocol, results: dict[str, list[SetResult]]) -> list[str]:
    """Experiment 8: the mobile manipulator tuned under ``main`` on :data:`MOBILE_TUNE_SCENARIO` with
    :func:`mobile_trials` trials and episodes of the mobile scenarios' length, ``results`` by mobile scenario:
    manual vs tuned on its held-out episodes."""
    n_trials, duration, n = mobile_trials(config), mobile_duration(config), config.test_seeds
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
        lines += [f"### {MOBILE_ROBOT}, {scenario}", ""] + md_table(rs) + [""]
    lines += [f"![mobile](figures/mobile.png) ![history](figures/history_{MOBILE_ROBOT}_{MOBILE_TUNE_SCENARIO}.png)",
              ""]
    return lines


def hardware_section(config: ExperimentConfig, results: dict[str, list[SetResult]]) -> list[str]:
    """Experiment 9: the Panda on ring tuned by the paper's protocol on the ideal servo (``ideal-sS``) and on the
    hardware proxy (``hardware-sS``) from each tuning seed S of experiment 4, ``results`` by controller: the
    manual and every tuned set on the held-out episodes with that controller; and the paired difference of the
    two tuned sets of each seed on the hardware proxy."""
    c, n = config, config.test_seeds
    protos = [protocol(c, "paper", i) for i in range(c.tuning_seeds)]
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
    for label in (r.label for r in results["ideal"]):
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
        lines += [f"### panda, ring, evaluated on the {controller} controller", ""] + md_table(rs) + [""]
    lines += ["![hardware](figures/hardware.png)", ""]
    return lines


#: the benchmark blocks of :func:`benchmark_section`: rendered into the page by ``scripts/docs_numbers.py`` from
#: ``benchmarks/results/`` (their runs are benchmarks of their own, not studies of this run)
BENCHMARK_BLOCKS = ("perceived", "broad-phase-sweep")


def benchmark_section() -> list[str]:
    """Section 10: the perceived world (``benchmarks/perceived_success.py``) and the broad phase's sweep of slots
    in use (``benchmarks/bench_broad_phase_sweep.py``), as empty ``numbers`` blocks (:data:`BENCHMARK_BLOCKS`)
    that ``scripts/docs_numbers.py`` fills from those benchmarks' results files."""
    return [
        "## 10. Perceived worlds and the broad phase (benchmarks)", "",
        "Not studies of this run: these are the benchmarks `benchmarks/perceived_success.py` and "
        "`benchmarks/bench_broad_phase_sweep.py`, rendered by `scripts/docs_numbers.py` from their results files "
        "(`docs/perception.md`, `docs/world.md`).", "",
        "**The perceived world:** the shipped Panda spec given every object of `perceived` as a true primitive, "
        "against the same spec with `distance_field: true` planning against the field of what its depth camera sees "
        "(`--observe camera`), with the manual and the tuned parameters.", "",
        "<!-- numbers: perceived -->", "<!-- end numbers -->", "",
        "**The broad phase's sweep of sphere slots in use:**", "",
        "<!-- numbers: broad-phase-sweep -->", "<!-- end numbers -->", ""]


def code_line() -> str:
    """The code the page was made from: fabgen's version, the studies' sources digest
    (:func:`fabgen.sources.code_identity`) and the git commit of the checkout (with ``+ changes`` where its
    tracked files differ from it), or that it is not a git checkout."""
    now = code_identity()
    root = PACKAGE.parent
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
        where = f"commit `{commit[:12]}`" + (" + changes" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        where = "not a git checkout"
    return (f"Code: fabgen {now['fabgen']}, {where}; the studies' code (planner, scenarios, episode, objective: "
            f"`fabgen/sources.py`) has the sources digest `{now['sources'][:12]}`.")


def page(config: ExperimentConfig, studies: list[dict[str, Any]], figure_names: list[str], storage: str,
         wall: float, exp1: list[SetResult], cross: dict[str, list[SetResult]], sections: list[str]) -> str:
    """The whole page: the run's options and setup, its ``studies`` (with the study figures ``figure_names`` of
    Panda ring), experiment 1 (``exp1``), experiments 2-3 (``cross``, by case), then ``sections`` (experiments
    4-9, rendered), the benchmark blocks (:func:`benchmark_section`), and how to reproduce it from the storage file ``storage``; ``wall``: the run time [s]."""
    c = config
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
        code_line(),
        "",
        f"Setup: Optuna TPE (seeded, manual parameters enqueued as trial 0) over the {len(tuned_parameters())} "
        f"parameters of Table 1; objective: the weighted cost {w.dist:g} c_dist + {w.path:g} c_path + {w.clear:g} "
        f"c_clear (see `fabgen/sim/metrics.py` for the terms) of {objective}, in experiments 1-3 (protocol "
        f"`{c.protocol}`; experiment 4 compares both). "
        f"Evaluation: {c.test_seeds} randomized test episodes, scenario seeds "
        f"{TEST_SEED_OFFSET}..{TEST_SEED_OFFSET + c.test_seeds - 1} (never used for tuning). {held_out_worlds()} "
        "Random parameter "
        f"sets: `numpy.random.default_rng([{RANDOM_SETS_SEED}, i])`, uniform / log-uniform as in Table 1. "
        "The paper's iiwa is fabgen's KUKA LBR iiwa 7 R800 model (`fabgen/robots/iiwa7`, written from published "
        "data; example-robot-data has no iiwa); the xArm7 is a fourth robot.",
        "",
        "## Studies",
        "",
        "| study | robot | scenario | trials (new, resumed) | manual cost (trial 0) | best cost | best trial | wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in studies:
        man = "-" if s["manual_cost"] is None else f"{s['manual_cost']:.4f}"
        new = s["new_trials"]
        lines.append(f"| {s['study']} | {s['robot']} | {s['scenario']} | {s['trials']} ({new}, {s['trials'] - new}) | "
                     f"{man} | {s['best_cost']:.4f} | {s['best_trial']} | {s['wall_s']} |")
    mixed = [s for s in studies if len(s["code"] or []) > 1]
    if mixed:
        lines += [""] + [f"- {s['study']}: resumed across a code change (`--resume-anyway`): "
                         + "; ".join(f"from trial {c['from_trial']} fabgen {c['fabgen']}, sources "
                                     f"{str(c['sources'])[:12]}" for c in s["code"]) + "." for s in mixed]
    lines += ["", " ".join(f"![{f}](figures/{f}_panda_ring.png)" for f in figure_names), "",
              "## 1. Importance of tuning (Panda, ring)", ""]
    lines += md_table(exp1)
    lines += ["", "![importance of tuning](figures/importance_of_tuning.png)", "",
              "## 2-3. Transfer across robots and scenarios", "",
              "Parameters tuned on the Panda in `ring`, used without retuning, against parameters tuned on the target.",
              ""]
    for case, results in cross.items():
        lines += [f"### {case}", ""] + md_table(results) + [""]
    lines += ["![cross evaluation](figures/cross_evaluation.png)", ""]
    lines += sections
    lines += benchmark_section()
    lines += ["Reproduce: `fabgen experiments` (options above); the studies are in "
              f"`{storage}` under the build folder (`optuna-dashboard sqlite:///...`).", ""]
    return "\n".join(lines)
