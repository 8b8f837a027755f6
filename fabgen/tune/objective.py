"""The tuning objective: the paper's weighted cost of MuJoCo episodes of a compiled planner, or its terms.

An objective maps a full runtime parameter vector to an :class:`Evaluation`: the weighted cost that a
single-objective study minimizes, and the terms of :data:`OBJECTIVES` (``dist``, ``path``, ``clear``,
``time``), any two or more of which a multi-objective study minimizes together (``fabgen tune
--objectives``). Study workers may run in other processes, so a study is given a picklable *recipe*
(:class:`ObjectiveRecipe`) that builds the objective where it runs; :meth:`ObjectiveRecipe.describe` is
stored with the study so that a resumed study is checked to optimise the same objective.

The low-level controller of the episodes (``ideal`` or ``hardware``, :mod:`fabgen.sim.control`) is part of the
objective: a study tuned on the hardware proxy records it, and is not resumed with the ideal servo. So is the
robot's collision geometry in MuJoCo (``urdf`` or ``spheres``, :attr:`fabgen.sim.control.ControlConfig.collision`):
a study tuned against the spec's spheres is not resumed against the URDF's meshes.

For a pruner (``fabgen tune --pruner``) an episode objective reports an intermediate cost every
:data:`REPORT_EVERY_S` simulated seconds: at report ``j`` of a trial of K episodes, the mean of the weighted
costs of the episodes finished so far and of the running episode cut at that time (its weighted cost over the
states so far, :meth:`fabgen.sim.episode.Simulator.run`'s ``progress``), with ``j`` counting the reports of
all its episodes; when the pruner rejects the trial it raises :class:`Pruned`.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from fabgen.params import ParameterTable, table_for_names


@dataclass(frozen=True)
class Evaluation:
    """Result of one parameter set.

    Attributes:
        cost: the weighted cost (mean over episodes); NaN marks a trial Optuna records as failed.
        metrics: mean of each episode metric by name (c_dist, c_path, c_clear, success, contacts, ...).
        failed: whether any episode failed (a planner failure or too long in contact; its cost is the worst case).
        values: the objective terms of :data:`OBJECTIVES` by name (mean over episodes), what a multi-objective
            study minimizes; empty for an objective that computes only the weighted cost.
        constraints: the :data:`CONSTRAINTS` by name, each feasible at 0 or less (Optuna's constraints of the
            trial: TPE ranks infeasible trials below every feasible one); empty for an unconstrained objective.
    """

    cost: float
    metrics: dict[str, float] = field(default_factory=dict)
    failed: bool = False
    values: dict[str, float] = field(default_factory=dict)
    constraints: dict[str, float] = field(default_factory=dict)

    @property
    def finite(self) -> bool:
        """Whether the cost is a usable number."""
        return math.isfinite(self.cost)

    @property
    def feasible(self) -> bool:
        """Whether every constraint holds (is 0 or less): no contact, no penetration (:data:`CONSTRAINTS`)."""
        return all(v <= 0 for v in self.constraints.values())


#: ``report(step, intermediate cost) -> stop now?``: what a study gives an objective that it may prune.
Report = Callable[[int, float], bool]
#: Simulated seconds between two intermediate costs of an episode objective (module docstring).
REPORT_EVERY_S = 5.0
#: The samplers of a study (``fabgen tune --sampler``, :func:`fabgen.tune.samplers.make_sampler`): name -> what
#: it is. The constraints (:data:`CONSTRAINTS`, and a multi-objective study's goal) are recorded on every trial
#: whatever the sampler; ``tpe``, ``tpe-independent`` and ``gp`` rank infeasible trials below feasible ones while
#: they search, ``cmaes`` and ``random`` do not (they see an infeasible trial's cost as it is: no penalty); for
#: every sampler, ``best.yaml`` and the Pareto front hold feasible trials first (:mod:`fabgen.tune.selection`,
#: :mod:`fabgen.tune.pareto`).
SAMPLERS: dict[str, str] = {
    "tpe": "Optuna's TPE, multivariate, with the constant liar for parallel workers",
    "tpe-independent": "Optuna's TPE with one density per parameter, with the constant liar",
    "cmaes": "CMA-ES (Optuna's CmaEsSampler, the cmaes package); single-objective",
    "gp": "Optuna's Gaussian-process sampler (GPSampler; needs PyTorch: pip install torch)",
    "random": "uniform random search (Optuna's RandomSampler)",
}
#: the default sampler (docs/tuning.md, *Samplers*: chosen by benchmarks/bench_samplers.py)
DEFAULT_SAMPLER = "tpe"


#: The pruners of a study (``fabgen tune --pruner``, :func:`fabgen.tune.samplers.make_pruner`).
PRUNERS = ("median", "hyperband")


class Pruned(Exception):
    """The pruner stopped the trial at report ``step``, whose intermediate cost was ``value``."""

    def __init__(self, step: int, value: float) -> None:
        super().__init__(f"pruned at report {step} (intermediate cost {value:.6g})")
        self.step, self.value = step, value


class Objective(Protocol):
    """Cost of a parameter vector; one that a pruner may stop also takes ``report`` (:data:`Report`) and raises
    :class:`Pruned` when it says stop."""

    def __call__(self, params: np.ndarray) -> Evaluation: ...


class ObjectiveRecipe(Protocol):
    """A picklable description of an objective, built in each worker process."""

    def build(self) -> Objective: ...

    def describe(self) -> dict[str, Any]: ...


#: ``fabgen tune --protocol``: name -> (tuning episodes per trial K, trials). ``measured``, the default: the
#: cheapest (K, trials) whose held-out cost is within one paired standard error of the best of a sweep over
#: K = 1, 3, 5, 10 and 60, 120, 240 trials on five scenarios (``benchmarks/bench_protocol.py``, docs/tuning.md);
#: its K applies to the randomized built-in scenarios in simulation (a scenario file, one fixed scenario, and
#: the ROS backend's robot tune on one episode a trial). ``paper``: the paper's 60 trials on the one scenario of
#: the tuning seed, the trial of lowest tuning cost written unvalidated.
TUNING_PROTOCOLS: dict[str, tuple[int, int]] = {"measured": (1, 240), "paper": (1, 60)}


#: Seeds of test episodes (``fabgen evaluate``) start here, far from the tuning seeds 0, 1, 2, ...
TEST_SEED_OFFSET = 1_000_000
#: Test episodes of a built-in scenario (ring, table, dynamic, ...) when ``fabgen evaluate --seeds`` is not given.
DEFAULT_TEST_SEEDS = 20


class ObjectiveError(ValueError):
    """Bad objective options: planner folder, scenario, weights (the message names the fix)."""


@dataclass(frozen=True)
class Weights:
    """Weights of the paper's objective terms (defaults: the paper's 0.7 / 0.1 / 0.2, from fabgen.sim)."""

    dist: float
    path: float
    clear: float

    @classmethod
    def paper(cls) -> "Weights":
        from fabgen.sim.metrics import W_CLEAR, W_DIST, W_PATH

        return cls(W_DIST, W_PATH, W_CLEAR)

    @classmethod
    def parse(cls, text: str | None) -> "Weights":
        """``"dist=0.7,path=0.1,clear=0.2"``; missing terms keep the paper's weight."""
        values = asdict_weights(cls.paper())
        if not text:
            return cls(**values)
        for item in text.split(","):
            key, sep, val = item.partition("=")
            key = key.strip()
            if not sep or key not in values:
                raise ObjectiveError(f"bad --weights item {item!r}; write e.g. dist=0.7,path=0.1,clear=0.2 "
                                     f"(terms: {', '.join(values)})")
            try:
                w = float(val)
            except ValueError:
                raise ObjectiveError(f"bad --weights value {val!r} for {key}; give a number") from None
            if not math.isfinite(w) or w < 0:
                raise ObjectiveError(f"--weights {key}={val}: a weight must be finite and >= 0")
            values[key] = w
        return cls(**values)


def asdict_weights(w: Weights) -> dict[str, float]:
    """``{"dist": .., "path": .., "clear": ..}``."""
    return {"dist": w.dist, "path": w.path, "clear": w.clear}


#: Episode metrics averaged into :attr:`Evaluation.metrics` (booleans as 0/1).
EPISODE_METRICS = ("c_dist", "c_path", "c_clear", "success", "failed", "final_distance", "min_clearance",
                   "contact_steps", "max_penetration")


#: The constraints of a trial (:attr:`Evaluation.constraints`), each feasible at 0: a trial with contact or with a
#: collision sphere of the planner inside an obstacle is infeasible, however low its cost.
CONSTRAINTS: dict[str, str] = {
    "contact_steps": "physics steps in which the robot touched the world (MuJoCo contacts), summed over the episodes",
    "penetration": "the deepest the planner's own collision spheres went into an obstacle over the episodes [m]",
}


#: The constraint of a multi-objective study's trials beside :data:`CONSTRAINTS`: its front is made of planners
#: that reach the goal (a trial that barely moves is low in path and clearance cost, and on the front otherwise).
GOAL_CONSTRAINT = ("missed_goal", "the share of the trial's episodes that did not reach the goal")


def trial_constraints(ev: Evaluation, objectives: tuple[str, ...] = ()) -> dict[str, float]:
    """The constraints a trial records: the evaluation's (:data:`CONSTRAINTS`) and, in a multi-objective study
    (``objectives``), :data:`GOAL_CONSTRAINT` (``1 - success``, the mean success over its episodes)."""
    out = dict(ev.constraints)
    if objectives and ev.constraints and math.isfinite(ev.metrics.get("success", math.nan)):
        out[GOAL_CONSTRAINT[0]] = 1.0 - float(ev.metrics["success"])
    return out


def episode_constraints(metrics: Sequence[Any]) -> dict[str, float]:
    """The :data:`CONSTRAINTS` of a trial's episodes (their :class:`~fabgen.sim.metrics.EpisodeMetrics`): the
    contact steps added, and the penetration ``max(0, -min_clearance)`` of the worst episode (0 without
    obstacles)."""
    clearances = [float(m.min_clearance) for m in metrics if math.isfinite(float(m.min_clearance))]
    return {"contact_steps": float(sum(int(m.contact_steps) for m in metrics)),
            "penetration": max([0.0] + [-c for c in clearances])}


#: The objectives of a multi-objective study (``fabgen tune --objectives``), each minimized: name -> meaning.
#: The first three are the terms of the paper's weighted cost (:mod:`fabgen.sim.metrics`), ``time`` the time
#: to reach the goal as a fraction of the episode; all four are dimensionless, so the paper's weighted cost is
#: their weighted sum (:func:`fabgen.tune.pareto.weighted_score`).
OBJECTIVES: dict[str, str] = {
    "dist": "c_dist, the mean goal distance over the initial distance",
    "path": "c_path, the end effector's path length over the initial goal distance",
    "clear": "c_clear, 1 - the closest approach to an obstacle over the initial clearance",
    "time": "c_time, the time to reach (and keep) the goal over the episode's length, 1 if never reached",
}
#: Every objective is minimized (Optuna's ``directions``).
DIRECTION = "minimize"


def parse_objectives(text: str) -> tuple[str, ...]:
    """``"dist,path,clear"`` -> ``("dist", "path", "clear")``: two or more distinct names of
    :data:`OBJECTIVES`, in the order given (the order of the study's values)."""
    names = tuple(item.strip() for item in text.split(","))
    for name in names:
        if name not in OBJECTIVES:
            raise ObjectiveError(f"--objectives: unknown objective {name!r}; choose two or more of "
                                 f"{', '.join(OBJECTIVES)} (e.g. --objectives dist,path,clear)")
    if len(set(names)) != len(names):
        raise ObjectiveError(f"--objectives {text}: an objective is named twice; name each once")
    if len(names) < 2:
        raise ObjectiveError(f"--objectives {text}: a multi-objective study needs at least two objectives; for "
                             f"one term alone, tune the weighted cost with --weights (e.g. "
                             f"--weights dist=1,path=0,clear=0)")
    return names


def episode_values(result: Any) -> dict[str, float]:
    """The :data:`OBJECTIVES` of one :class:`~fabgen.sim.result.EpisodeResult`: the terms of its metrics,
    and ``c_time = time_to_goal / (steps * dt)`` (1 when the goal is not reached and kept). After a planner
    failure every value is the failure cost, as the weighted cost is, so a failed episode is dominated by any
    completed one."""
    from fabgen.sim.metrics import FAILURE_COST

    metrics = result.metrics
    if metrics.failed:
        return {name: FAILURE_COST for name in OBJECTIVES}
    duration = metrics.steps * result.dt
    return {"dist": float(metrics.c_dist), "path": float(metrics.c_path), "clear": float(metrics.c_clear),
            "time": 1.0 if metrics.time_to_goal is None else float(metrics.time_to_goal) / duration}


def episode_cost(metrics: Any, weights: Weights) -> float:
    """Cost of one episode's :class:`~fabgen.sim.metrics.EpisodeMetrics` under ``weights`` (the failure cost
    after a planner failure)."""
    from fabgen.sim.metrics import weighted_cost

    return weighted_cost(metrics.c_dist, metrics.c_path, metrics.c_clear, failed=metrics.failed,
                         weights=(weights.dist, weights.path, weights.clear))


def check_planner_dir(planner_dir: str | Path) -> Path:
    """The planner folder, resolved; a clear error when it holds no build."""
    p = Path(planner_dir).expanduser().resolve()
    if not p.is_dir():
        raise ObjectiveError(f"planner folder {p} does not exist; build one with `fabgen build SPEC --out {p}`")
    if not (p / "manifest.json").is_file() or not (p / "spec.yaml").is_file():
        raise ObjectiveError(f"{p} is not a planner folder (no manifest.json / spec.yaml); pass the folder that "
                             f"`fabgen build` wrote")
    return p


def planner_table(planner_dir: str | Path) -> ParameterTable:
    """The parameter table of a built planner (its manifest's parameter names)."""
    from fabgen.codegen.manifest import load_manifest

    return table_for_names(load_manifest(check_planner_dir(planner_dir))["layout"]["param_names"])


def is_fixed_scenario(scenario: str) -> bool:
    """Whether ``scenario`` is a scenario file: one fixed instance (the YAML format describes no
    randomization, so every seed gives the same episode), unlike the seeded built-in scenarios."""
    from fabgen.scenarios.scenario import BUILTIN

    return scenario not in BUILTIN


def scenario_sha256(scenario: str) -> str | None:
    """SHA-256 of a scenario file's bytes (``None`` for a built-in scenario): the scenario's identity, so
    that a file edited in place is another objective, as a changed spec is another build."""
    if not is_fixed_scenario(scenario):
        return None
    try:
        return hashlib.sha256(Path(scenario).read_bytes()).hexdigest()
    except OSError as e:
        raise ObjectiveError(f"scenario file {scenario}: cannot read it ({e.strerror}); use a built-in scenario or a "
                             f"readable YAML file") from None


def compiled_policy(planner_dir: str | Path) -> Any:
    """The compiled planner of ``planner_dir`` as a policy of the episode runner
    (:class:`fabgen.sim.policy.PlannerPolicy`)."""
    from fabgen.sim.policy import PlannerPolicy

    return PlannerPolicy(check_planner_dir(planner_dir))


@dataclass(frozen=True)
class EpisodeRecipe:
    """The paper's objective: the weighted cost of MuJoCo episodes of the compiled planner.

    Attributes:
        planner_dir: folder written by ``fabgen build``.
        scenario: a built-in scenario (``ring``, ``table``, ``dynamic``, ``shelf``, ``tracking``) or a YAML file.
        seed: seed of the (first) scenario instance.
        episodes: 1: the fixed scenario of ``seed`` (as in the paper); K > 1: the mean over the K scenario
            instances of seeds ``seed .. seed + K - 1``.
        weights: weights of the cost terms.
        duration: episode length [s] (``None``: the scenario's, 30 s = 600 steps).
        observe: what the planner observes of the moving world (``fabgen.sim.episode.OBSERVE_MODES``).
        objectives: the :data:`OBJECTIVES` of a multi-objective study, in its order; empty: the weighted cost
            alone (``weights``), as in the paper.
        controller: the low-level controller of the episodes (:data:`fabgen.sim.control.CONTROLLERS`).
        collision: the robot's collision geometry in MuJoCo (:data:`fabgen.sim.control.COLLISION_MODELS`).
        route: the episodes give the planner its way around (:func:`fabgen.sim.ways.way_around`: a route on the
            floor for a base, a sampling planner's path for an arm that stalls); they then run in Python.
    """

    planner_dir: str
    scenario: str = "ring"
    seed: int = 0
    episodes: int = 1
    weights: Weights = field(default_factory=Weights.paper)
    duration: float | None = None
    observe: str = "state"
    objectives: tuple[str, ...] = ()
    controller: str = "ideal"
    collision: str = "urdf"
    route: bool = False

    def seeds(self) -> list[int]:
        """Scenario seeds of the objective."""
        return [self.seed + i for i in range(self.episodes)]

    def describe(self) -> dict[str, Any]:
        from fabgen.codegen.manifest import load_manifest

        m = load_manifest(check_planner_dir(self.planner_dir))
        out = {"kind": "episodes", "planner": m["name"], "spec_hash": m["spec_hash"], "scenario": self.scenario,
               "seeds": self.seeds(), "weights": asdict_weights(self.weights), "duration": self.duration}
        if self.observe != "state":   # the default keeps the description (and the studies) of earlier versions
            out["observe"] = self.observe
        if self.objectives:   # the terms are minimized together; no weights are involved
            del out["weights"]
            out["objectives"] = list(self.objectives)
        digest = scenario_sha256(self.scenario)
        if digest is not None:   # a scenario file: its content, not its path, is the objective
            out["scenario_sha256"] = digest
        control = control_config(self.controller, self.collision)
        if control.is_hardware:   # the ideal servo keeps the description (and the studies) of earlier versions
            out["controller"] = control.describe()
        if control.collision != "urdf":   # the URDF's geometry keeps the description of earlier versions
            out["collision"] = control.collision
        if self.route:   # reactive episodes keep the description of earlier versions
            out["route"] = "way around"
        return out

    def build(self) -> "EpisodeObjective":
        return EpisodeObjective(compiled_policy(self.planner_dir), self.scenario, self.seeds(), self.weights,
                                self.duration, self.observe, control_config(self.controller, self.collision),
                                route=self.route)


def control_config(controller: str, collision: str = "urdf") -> Any:
    """The :class:`~fabgen.sim.control.ControlConfig` of the episodes of ``controller`` (the default timing, and
    the hardware proxy's default model) with the robot's ``collision`` geometry; an :class:`ObjectiveError` names
    the choices."""
    from fabgen.sim.control import COLLISION_MODELS, CONTROLLERS, ControlConfig

    if controller not in CONTROLLERS:
        raise ObjectiveError(f"--controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    if collision not in COLLISION_MODELS:
        raise ObjectiveError(f"--collision must be one of {', '.join(COLLISION_MODELS)}, got {collision!r}")
    return ControlConfig(controller=controller, collision=collision)


class EpisodeObjective:
    """Runs the episodes of fixed scenario instances (their MuJoCo scenes are compiled once); ``drawn``: scenarios
    of some of the seeds made already (by seed), which are not drawn again."""

    def __init__(self, policy: Any, scenario: str, seeds: list[int], weights: Weights,
                 duration: float | None = None, observe: str = "state", control: Any = None,
                 drawn: dict[int, Any] | None = None, route: bool = False) -> None:
        from fabgen.sim import c_runner
        from fabgen.sim.control import ControlConfig
        from fabgen.sim.episode import OBSERVE_MODES, Simulator
        from fabgen.scenarios.scenario import ScenarioError, make_scenario
        from fabgen.sim.scene import SceneError
        from fabgen.spec import load_robot_for

        if not seeds:
            raise ObjectiveError("an objective needs at least one episode (--episodes >= 1)")
        if observe not in OBSERVE_MODES:
            raise ObjectiveError(f"observe {observe!r}: choose one of {', '.join(OBSERVE_MODES)}")
        from fabgen.sim.ways import way_around

        #: the policy the episodes run (with ``route``, the planner in its way around)
        self.policy = way_around(policy) if route else policy
        self.route = route
        self.weights = weights
        self.observe = observe
        robot = load_robot_for(policy.spec)
        control = ControlConfig() if control is None else control
        try:
            scenarios = [(drawn or {}).get(s) or make_scenario(scenario, robot, s, duration, spec=policy.spec)
                         for s in seeds]
            self.simulators = [Simulator(policy.spec, sc, control, robot=robot) for sc in scenarios]
        except (ScenarioError, SceneError) as e:
            raise ObjectiveError(str(e)) from None
        # the episode runner loaded (built on a first run) here: processes forked from this one inherit it
        c_runner.runner_or_none()
        self.report_every = max(1, round(REPORT_EVERY_S / control.dt))
        #: per seed, the draws its scenario took until it was feasible (None: a file's scenario)
        self.draws = {s: sc.draws for s, sc in zip(seeds, scenarios)}

    def episodes(self, params: np.ndarray, on_episode: Callable[[], None] | None = None,
                 report: Report | None = None) -> list[Any]:
        """The :class:`~fabgen.sim.result.EpisodeResult` of every episode (``on_episode`` is called after
        each one, e.g. to move a progress bar; ``report`` gets the intermediate costs, module docstring)."""
        results: list[Any] = []
        reports = 0

        def progress(k: int, metrics: Any) -> None:
            nonlocal reports
            costs = [episode_cost(r.metrics, self.weights) for r in results] + [episode_cost(metrics, self.weights)]
            value = float(np.mean(costs))
            if report(reports, value):
                raise Pruned(reports, value)
            reports += 1

        for index in range(len(self.simulators)):
            results.append(self.run(index, params, progress=None if report is None else progress))
            if on_episode is not None:
                on_episode()
        return results

    def run(self, index: int, params: np.ndarray, progress: Callable[[int, Any], None] | None = None) -> Any:
        """The :class:`~fabgen.sim.result.EpisodeResult` of scenario ``index`` with ``params`` (a way around starts
        each episode afresh)."""
        from fabgen.sim.ways import start_episode

        sim = self.simulators[index]
        if self.route:
            start_episode(self.policy, sim.scenario.seed)
        return sim.run(self.policy, params, observe=self.observe, progress=progress, progress_every=self.report_every)

    def __call__(self, params: np.ndarray, report: Report | None = None) -> Evaluation:
        results = self.episodes(params, report=report)
        costs = [episode_cost(r.metrics, self.weights) for r in results]
        metrics = {k: float(np.mean([float(getattr(r.metrics, k)) for r in results])) for k in EPISODE_METRICS}
        values = [episode_values(r) for r in results]
        return Evaluation(cost=float(np.mean(costs)), metrics=metrics, failed=any(r.metrics.failed for r in results),
                          values={name: float(np.mean([v[name] for v in values])) for name in OBJECTIVES},
                          constraints=episode_constraints([r.metrics for r in results]))
