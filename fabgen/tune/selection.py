"""Which parameter set ``best.yaml`` is: the best few trials and the starting set, re-run on validation episodes.

A trial's tuning cost is measured on the tuning seeds (``seed .. seed + K - 1``); the trial with the lowest one
fits those K scenes best, which on a randomized scenario is partly luck: tuned on one fixed scene, it may be
worse than the parameters the study started from on scenes it has not seen. So after the search, before
anything is written, the :data:`VALIDATION_CANDIDATES` trials of lowest tuning cost and the starting set (the
study's manual trial; the manual parameters where the study has none) are re-run on :data:`VALIDATION_EPISODES`
fresh scenario seeds (:func:`validation_seeds`: from :data:`VALIDATION_SEED_OFFSET`, never a tuning seed and
never a test seed of ``fabgen evaluate`` or ``fabgen experiments``, which start at ``TEST_SEED_OFFSET``; a seed
whose scenario has no feasible draw for the planner is passed over, :func:`drawable_seeds`), all
on the same episodes, and the set of lowest mean validation cost is ``best.yaml``. A tie goes to the starting set:
a tuned set must be lower to be taken, so ``best.yaml`` is never a set that validated worse than the start.
Contact is a constraint, not a cost: the candidates are the feasible trials first (no contact, no collision
sphere inside an obstacle on the tuning episodes, :data:`fabgen.tune.objective.CONSTRAINTS`), and a tuned set
with more validation episodes of contact or penetration than the starting set is never taken.

The comparison with the starting set is paired (the same seeds): ``d_i = c_best,i - c_start,i``, reported as its
mean ± its standard error ``sd(d) / sqrt(N)`` and the number of seeds on which the chosen set is lower.

Not validated: a multi-objective study (a front, no single best), a scenario file (one fixed scenario: a trial's
tuning cost is its exact cost there, and there is nothing else to validate on), a run with
``--validation-episodes 0`` (the paper's protocol: the lowest tuning cost).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from itertools import count
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from fabgen.tune.objective import TEST_SEED_OFFSET, EpisodeRecipe, ObjectiveError

if TYPE_CHECKING:   # the command line's parser reads the constants below without Optuna
    import optuna
    from optuna.trial import FrozenTrial

#: validation episodes per set, the default of ``fabgen tune --validation-episodes``: 20, where 10 let a tuned set
#: of ``tracking`` validate lower by chance and be higher on the held-out seeds (``benchmarks/tune_defaults.py``)
VALIDATION_EPISODES = 20
#: trials of lowest tuning cost re-run on the validation episodes (``--validation-candidates``)
VALIDATION_CANDIDATES = 3
#: the first validation seed: above every test seed (``TEST_SEED_OFFSET + i``, i < 1e6)
VALIDATION_SEED_OFFSET = 2 * TEST_SEED_OFFSET
#: the label of the starting set in the validation's tables
START = "start"


#: validation seeds that may be passed over because their scenario has no feasible draw for the planner
#: (:func:`drawable_seeds`) before the validation gives up: each costs every draw's goal-pose search (tens of
#: seconds), and a scenario that fails more often is one the robot's goal region does not suit
MAX_SKIPPED_SEEDS = 3


def validation_seeds(n: int, tuning_seeds: list[int]) -> list[int]:
    """``n`` seeds from :data:`VALIDATION_SEED_OFFSET` on, skipping any tuning seed."""
    if n < 1:
        raise ObjectiveError(f"--validation-episodes must be at least 1 to validate, got {n}")
    taken = set(tuning_seeds)
    return [s for s, _ in zip((s for s in count(VALIDATION_SEED_OFFSET) if s not in taken), range(n))]


def drawable_seeds(scenario: str, robot: Any, spec: Any, n: int, tuning_seeds: list[int],
                   duration: float | None = None) -> tuple[dict[int, Any], list[int]]:
    """The first ``n`` seeds of :func:`validation_seeds`' order whose ``scenario`` the generator draws feasibly for
    ``robot`` and the planner's ``spec``, with their scenarios (by seed, in order), and the seeds passed over (a
    built-in scenario whose every draw of a seed is infeasible for the spec's spheres:
    :func:`fabgen.scenarios.scenario.make_scenario` refuses it).

    Raises:
        ObjectiveError: ``n`` below 1, or more than :data:`MAX_SKIPPED_SEEDS` seeds passed over.
    """
    from fabgen.scenarios.scenario import ScenarioError, make_scenario

    validation_seeds(n, tuning_seeds)   # refuses n < 1
    candidates = validation_seeds(n + MAX_SKIPPED_SEEDS, tuning_seeds)
    drawn: dict[int, Any] = {}
    skipped: list[tuple[int, str]] = []
    for seed in candidates:
        try:
            drawn[seed] = make_scenario(scenario, robot, seed, duration, spec=spec)
        except ScenarioError as e:
            skipped.append((seed, str(e)))
            if len(skipped) > MAX_SKIPPED_SEEDS:
                break
            continue
        if len(drawn) == n:
            return drawn, [s for s, _ in skipped]
    raise ObjectiveError(f"the validation found {len(drawn)} of {n} scenario seeds from {candidates[0]} that "
                         f"{scenario} draws feasibly for this planner ({len(skipped)} passed over; the last: "
                         f"{skipped[-1][1]}); the study is kept: rerun with --validation-episodes 0 to write its "
                         f"lowest tuning cost unvalidated")


def recipe_seeds(recipe: EpisodeRecipe, n: int) -> tuple[dict[int, Any], list[int]]:
    """:func:`drawable_seeds` of ``recipe``'s scenario for its compiled planner."""
    from fabgen.spec import load_robot_for
    from fabgen.tune.objective import compiled_policy

    spec = compiled_policy(recipe.planner_dir).spec
    return drawable_seeds(recipe.scenario, load_robot_for(spec), spec, n, recipe.seeds(), recipe.duration)


@dataclass(frozen=True)
class Selection:
    """The validation's outcome.

    Attributes:
        seeds: the validation episodes' scenario seeds.
        costs: per set label (``start``, ``trial N``) its cost on each validation seed, in ``seeds`` order.
        tuning_costs: per set label its tuning cost (the trial's value; ``None`` for a starting set that is no
            trial of the study).
        chosen: the label of the set ``best.yaml`` is.
        trial: the chosen study trial (``None`` when the chosen set is the manual parameters and the study has no
            manual trial).
        vector: the chosen set's full parameter vector.
        start_trial: the study's trial of the starting set, or ``None``.
        infeasible: per set label its validation episodes with contact or a collision sphere inside an obstacle
            (:data:`fabgen.tune.objective.CONSTRAINTS`); a tuned set with more of them than the starting set is
            never chosen.
        skipped_seeds: validation seeds passed over: their scenario has no feasible draw for the planner
            (:func:`drawable_seeds`).
    """

    seeds: list[int]
    costs: dict[str, list[float]]
    tuning_costs: dict[str, float | None]
    chosen: str
    trial: FrozenTrial | None
    vector: np.ndarray
    start_trial: FrozenTrial | None
    infeasible: dict[str, int] = field(default_factory=dict)
    skipped_seeds: list[int] = field(default_factory=list)

    @property
    def is_start(self) -> bool:
        """Whether no tuned set beat the starting set on the validation episodes."""
        return self.chosen == START

    def mean(self, label: str) -> float:
        return float(np.mean(self.costs[label]))

    def paired(self, label: str | None = None) -> dict[str, float | int | None]:
        """``label`` [the chosen set] against the starting set on the same seeds: the mean and the standard
        error of ``d_i = c_label,i - c_start,i`` (``None`` from one seed), and on how many seeds ``label`` is
        lower."""
        d = np.array(self.costs[label or self.chosen]) - np.array(self.costs[START])
        se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else None
        return {"mean": float(d.mean()), "se": se, "lower_on": int((d < 0).sum()), "n": int(d.size)}

    def best_tuned(self) -> str:
        """The tuned candidate with the fewest infeasible validation episodes and of them the lowest mean
        validation cost, the first of them (lowest tuning cost) on a tie: the chosen one unless the start won."""
        return min((label for label in self.costs if label != START),
                   key=lambda label: (self.infeasible.get(label, 0), self.mean(label)))

    def compared(self) -> str:
        """The tuned set the paired comparison reports: the chosen one, or where the start won the best tuned."""
        return self.best_tuned() if self.is_start else self.chosen

    def eligible(self, label: str) -> bool:
        """Whether tuned set ``label`` may replace the starting set: no more infeasible validation episodes and
        a lower mean validation cost."""
        return (self.infeasible.get(label, 0) <= self.infeasible.get(START, 0)
                and self.mean(label) < self.mean(START))

    def as_dict(self) -> dict[str, Any]:
        return {"seeds": self.seeds, "skipped_seeds": self.skipped_seeds, "chosen": self.chosen, "trial": None if self.trial is None else self.trial.number,
                "start_trial": None if self.start_trial is None else self.start_trial.number,
                "is_start": self.is_start,
                "sets": {label: {"validation_mean": self.mean(label), "validation_costs": costs,
                                 "tuning_cost": self.tuning_costs[label],
                                 "infeasible_episodes": self.infeasible.get(label, 0)}
                         for label, costs in self.costs.items()},
                "paired": self.paired(self.compared())}

    def lines(self) -> list[str]:
        """What ``fabgen tune`` prints: each set's validation cost, the paired comparison, the choice."""
        n = len(self.seeds)
        rows = [f"validation on {n} episodes (seeds {self.seeds[0]}..{self.seeds[-1]}, none of them a tuning or a "
                f"test seed" + (f"; passed over, no feasible draw for this planner: "
                                f"{', '.join(map(str, self.skipped_seeds))}" if self.skipped_seeds else "") + "):"]
        for label in self.costs:
            tuned = self.tuning_costs[label]
            bad = self.infeasible.get(label, 0)
            rows.append(f"  {label:12s} validation {self.mean(label):.4g}   tuning "
                        f"{'-' if tuned is None else f'{tuned:.4g}'}"
                        + (f"   {bad} episode{'s' if bad > 1 else ''} with contact or penetration" if bad else ""))
        best = self.compared()
        p = self.paired(best)
        spread = "" if p["se"] is None else f" ± {p['se']:.2g}"
        rows.append(f"  {best} - start = {p['mean']:+.4g}{spread} over {n} validation episodes, lower on "
                    f"{p['lower_on']}")
        if self.is_start:
            rows.append("  no tuned set beat the starting set on the validation episodes (lower cost, no more "
                        "episodes with contact): best.yaml is the starting set"
                        + ("" if self.start_trial is None else f" (trial {self.start_trial.number})"))
        else:
            rows.append(f"  best.yaml: {self.chosen} (lowest validation cost)")
        return rows


def ranked_trials(study: optuna.Study, n: int) -> tuple[FrozenTrial | None, list[FrozenTrial]]:
    """The study's starting trial (its completed manual trial, or None) and its ``n`` other completed trials of
    lowest tuning cost, feasible ones first (:func:`fabgen.tune.report.feasible`), lowest first (the lower number
    on a tie)."""
    from fabgen.tune.report import feasible, finite_complete, manual_trial

    start = manual_trial(study)
    tuned = sorted((t for t in finite_complete(study) if start is None or t.number != start.number),
                   key=lambda t: (not feasible(t), t.value, t.number))
    return start, tuned[:n]


def select_best(study: optuna.Study, recipe: EpisodeRecipe, episodes: int = VALIDATION_EPISODES,
                candidates: int = VALIDATION_CANDIDATES,
                on_episode: Callable[[], None] | None = None, jobs: int = 1) -> Selection:
    """Re-run the ``candidates`` trials of lowest tuning cost and the starting set (:func:`ranked_trials`) on
    ``episodes`` validation episodes of ``recipe``'s scenario and choose the set ``best.yaml`` is (module
    docstring); the episodes run in ``jobs`` processes (:func:`fabgen.tune.evaluate.evaluate_sets`).

    Raises:
        ObjectiveError: ``episodes`` or ``candidates`` below 1, or no completed trial to choose from.
    """
    from fabgen.tune.accounting import study_table
    from fabgen.tune.evaluate import evaluate_sets
    from fabgen.tune.report import trial_vector

    if candidates < 1:
        raise ObjectiveError(f"--validation-candidates must be at least 1, got {candidates}")
    if episodes < 1:
        raise ObjectiveError(f"--validation-episodes must be at least 1 to validate, got {episodes}")
    table = study_table(study)
    start, tuned = ranked_trials(study, candidates)
    if not tuned:
        raise ObjectiveError(f"study {study.study_name!r} has no completed tuned trial to validate")
    sets = {START: table.manual_vector() if start is None else trial_vector(start, table)}
    sets.update({f"trial {t.number}": trial_vector(t, table) for t in tuned})
    drawn, skipped = recipe_seeds(recipe, episodes)
    seeds = list(drawn)
    results = evaluate_sets(recipe.planner_dir, recipe.scenario, sets, seeds, recipe.weights, recipe.duration,
                            on_episode, recipe.observe, recipe.controller, recipe.collision, jobs, drawn,
                            recipe.route)
    costs = {r.label: [float(c) for c in r.costs] for r in results}
    infeasible = {r.label: sum(e["contact_steps"] > 0 or e["min_clearance"] < 0 for e in r.episodes) for r in results}
    tuning_costs: dict[str, float | None] = {START: None if start is None else float(start.value)}
    tuning_costs.update({f"trial {t.number}": float(t.value) for t in tuned})
    by_label = {f"trial {t.number}": t for t in tuned}
    selection = Selection(seeds=seeds, costs=costs, tuning_costs=tuning_costs, chosen=START, trial=start,
                          vector=sets[START], start_trial=start, infeasible=infeasible, skipped_seeds=skipped)
    eligible = [label for label in by_label if selection.eligible(label)]
    if eligible:
        best = min(eligible, key=lambda label: (infeasible[label], selection.mean(label)))
        selection = replace(selection, chosen=best, trial=by_label[best], vector=sets[best])
    return selection
