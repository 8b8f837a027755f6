"""The tuning objective: the paper's weighted cost of MuJoCo episodes of a compiled planner.

An objective maps a full runtime parameter vector to an :class:`Evaluation`. Study workers may run in other
processes, so a study is given a picklable *recipe* (:class:`ObjectiveRecipe`) that builds the objective
where it runs; :meth:`ObjectiveRecipe.describe` is stored with the study so that a resumed study is checked
to optimise the same objective.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np


@dataclass(frozen=True)
class Evaluation:
    """Result of one parameter set.

    Attributes:
        cost: the weighted cost (mean over episodes); NaN marks a trial Optuna records as failed.
        metrics: mean of each episode metric by name (c_dist, c_path, c_clear, success, contacts, ...).
        failed: whether any episode ended in a planner failure (its cost is the worst case).
    """

    cost: float
    metrics: dict[str, float] = field(default_factory=dict)
    failed: bool = False

    @property
    def finite(self) -> bool:
        """Whether the cost is a usable number."""
        return math.isfinite(self.cost)


class Objective(Protocol):
    """Cost of a parameter vector."""

    def __call__(self, params: np.ndarray) -> Evaluation: ...


class ObjectiveRecipe(Protocol):
    """A picklable description of an objective, built in each worker process."""

    def build(self) -> Objective: ...

    def describe(self) -> dict[str, Any]: ...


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


def is_fixed_scenario(scenario: str) -> bool:
    """Whether ``scenario`` is a scenario file: one fixed instance (the YAML format describes no
    randomization, so every seed gives the same episode), unlike the seeded built-in scenarios."""
    from fabgen.sim.scenarios import BUILTIN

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
    """

    planner_dir: str
    scenario: str = "ring"
    seed: int = 0
    episodes: int = 1
    weights: Weights = field(default_factory=Weights.paper)
    duration: float | None = None
    observe: str = "state"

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
        digest = scenario_sha256(self.scenario)
        if digest is not None:   # a scenario file: its content, not its path, is the objective
            out["scenario_sha256"] = digest
        return out

    def build(self) -> "EpisodeObjective":
        return EpisodeObjective(compiled_policy(self.planner_dir), self.scenario, self.seeds(), self.weights,
                                self.duration, self.observe)


class EpisodeObjective:
    """Runs the episodes of fixed scenario instances (their MuJoCo scenes are compiled once)."""

    def __init__(self, policy: Any, scenario: str, seeds: list[int], weights: Weights,
                 duration: float | None = None, observe: str = "state") -> None:
        from fabgen.sim.episode import OBSERVE_MODES, Simulator
        from fabgen.sim.scenarios import ScenarioError, make_scenario
        from fabgen.sim.scene import SceneError
        from fabgen.spec import load_robot_for

        if not seeds:
            raise ObjectiveError("an objective needs at least one episode (--episodes >= 1)")
        if observe not in OBSERVE_MODES:
            raise ObjectiveError(f"observe {observe!r}: choose one of {', '.join(OBSERVE_MODES)}")
        self.policy = policy
        self.weights = weights
        self.observe = observe
        robot = load_robot_for(policy.spec)
        try:
            self.simulators = [Simulator(policy.spec, make_scenario(scenario, robot, s, duration), robot=robot)
                               for s in seeds]
        except (ScenarioError, SceneError) as e:
            raise ObjectiveError(str(e)) from None

    def episodes(self, params: np.ndarray, on_episode: Callable[[], None] | None = None) -> list[Any]:
        """The :class:`~fabgen.sim.episode.EpisodeResult` of every episode (``on_episode`` is called after
        each one, e.g. to move a progress bar)."""
        results = []
        for sim in self.simulators:
            results.append(sim.run(self.policy, params, observe=self.observe))
            if on_episode is not None:
                on_episode()
        return results

    def __call__(self, params: np.ndarray) -> Evaluation:
        results = self.episodes(params)
        costs = [episode_cost(r.metrics, self.weights) for r in results]
        metrics = {k: float(np.mean([float(getattr(r.metrics, k)) for r in results])) for k in EPISODE_METRICS}
        return Evaluation(cost=float(np.mean(costs)), metrics=metrics, failed=any(r.metrics.failed for r in results))
