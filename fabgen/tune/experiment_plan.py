"""What ``fabgen experiments`` runs: its sizes (:class:`ExperimentConfig`), the tuning protocols
(:class:`Protocol`), the robots and scenarios of each experiment, and the studies of one run
(:func:`planned_studies`, named by :func:`study_name`).

A *protocol* is the objective of a study. ``paper``: the weighted cost of the one fixed scenario of the tuning
seed ``S`` (``fabgen tune --seed S``). ``robust``: the mean weighted cost over the K scenarios of seeds
``S .. S+K-1`` (``fabgen tune --seed S --episodes K``). The sampler is seeded with ``S`` in both. Experiments
1-3 use :attr:`ExperimentConfig.protocol` with ``S = seed``; experiment 4 always runs both protocols, the
i-th tuning seed being ``seed + i`` for ``paper`` and ``seed + i K`` for ``robust`` (disjoint scenario sets),
so that its spread across tuning seeds is the spread of what one ``fabgen tune`` run gives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from fabgen.scenarios.durations import DEFAULT_DURATION, MOBILE_DURATION, ScenarioError, check_duration
from fabgen.tune.objective import ObjectiveError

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
        resume_anyway: resume studies measured by other code (:attr:`fabgen.tune.study.StudyConfig.resume_anyway`).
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
    resume_anyway: bool = False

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


#: the paper's sizes, the defaults of ``fabgen experiments``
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
