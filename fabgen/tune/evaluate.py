"""Comparison of parameter sets on randomized test episodes (the paper's "importance of tuning" figure).

Test episodes use the scenario seeds ``TEST_SEED_OFFSET + i`` (i = 0 .. n-1), disjoint from the tuning seeds
``seed .. seed + K - 1`` of ``fabgen tune`` for any ``seed`` + ``K`` below 1e6. Parameter sets are named on
the command line as ``manual``, ``random:N`` (N sets drawn uniformly / log-uniformly from the planner's search
space, Table 1 for a fixed-base planner, the i-th with ``numpy.random.default_rng([RANDOM_SETS_SEED, i])``) or
a parameter file, all in the planner's parameter table. A scenario
file is one fixed scenario (the format describes no randomization): it is evaluated once per set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from fabgen.params import ARM_TABLE, ParameterTable
from fabgen.params_file import read_params_file
from fabgen.scenarios.scenario import BUILTIN
from fabgen.tune.objective import (DEFAULT_TEST_SEEDS, EPISODE_METRICS, TEST_SEED_OFFSET, EpisodeObjective,
                                   ObjectiveError, Weights, compiled_policy, control_config, episode_cost,
                                   is_fixed_scenario)
from fabgen.tune.processes import FORKS, ForkedCall, HelperError
from fabgen.tune.search_space import random_vector

#: Root seed of the ``random:N`` parameter sets.
RANDOM_SETS_SEED = 7


@dataclass(frozen=True)
class ParamSets:
    """Parameter sets by label, with what the command line should tell the user about them.

    Attributes:
        vectors: ``{label: full parameter vector}`` in command-line order.
        tuned_for: for each set read from a file, the planner it records (``{"planner", "spec_hash"}``,
            ``None`` values where the file records none).
        notes: one line per set used on a planner it was not tuned for, or that records no planner.
    """

    vectors: dict[str, np.ndarray]
    tuned_for: dict[str, dict[str, str | None]]
    notes: list[str]


def parse_param_sets(items: list[str], planner: str, spec_hash: str, allow_transfer: bool = False,
                     table: ParameterTable = ARM_TABLE) -> ParamSets:
    """``manual``, ``random:N`` or a file path -> the sets (labels: manual, random-0.., file stem, or the
    folder of a ``best.yaml``), for the planner named ``planner`` with spec hash ``spec_hash`` and parameter
    table ``table`` (every set a vector of it: the manual values, draws from its search space, a file read in
    it).

    A file tuned for another planner (another name or spec hash) is refused unless ``allow_transfer``; then
    it is used with a note, as is a file that records no planner (written before files named it).
    """
    sets: dict[str, np.ndarray] = {}
    tuned_for: dict[str, dict[str, str | None]] = {}
    notes: list[str] = []
    for item in items:
        if item == "manual":
            sets["manual"] = table.manual_vector()
        elif item.startswith("random:"):
            try:
                n = int(item.split(":", 1)[1])
            except ValueError:
                n = -1
            if n < 1:
                raise ObjectiveError(f"bad parameter set {item!r}; write random:N with N >= 1 (e.g. random:7)")
            for i in range(n):
                sets[f"random-{i}"] = random_vector(np.random.default_rng([RANDOM_SETS_SEED, i]), table)
        else:
            path = Path(item)
            label = path.parent.name if path.stem == "best" and path.parent.name else path.stem
            while label in sets:
                label += "'"
            pf = read_params_file(path, table)
            mismatch = pf.mismatch(planner, spec_hash)
            if mismatch is not None and not allow_transfer:
                raise ObjectiveError(f"{mismatch}; parameters tuned for one planner need not suit another: "
                                     f"evaluate them on the planner they were tuned for, or pass "
                                     f"--allow-transfer to use them here on purpose (a transfer across robots "
                                     f"or specs)")
            if mismatch is not None:
                notes.append(f"note: {mismatch}; used as a transfer (--allow-transfer)")
            elif pf.planner is None and pf.spec_hash is None:
                notes.append(f"note: {path} records no planner (meta.planner, meta.spec_hash); it cannot be "
                             f"checked against planner {planner}")
            sets[label] = pf.vector
            tuned_for[label] = {"planner": pf.planner, "spec_hash": pf.spec_hash}
    if not sets:
        raise ObjectiveError("no parameter sets given; pass e.g. --params manual random:7 best.yaml")
    return ParamSets(sets, tuned_for, notes)


def test_seeds(n: int, offset: int = TEST_SEED_OFFSET) -> list[int]:
    """Seeds of ``n`` test episodes."""
    if n < 1:
        raise ObjectiveError(f"--seeds must be at least 1, got {n}")
    return [offset + i for i in range(n)]


def evaluation_seeds(scenario: str, n_seeds: int | None, seed_offset: int | None) -> list[int] | None:
    """Seeds of the test episodes of ``scenario`` (``None`` values: the defaults, 20 seeds from
    :data:`TEST_SEED_OFFSET`); ``None`` for a scenario file, which is one fixed scenario evaluated once.

    A scenario file has no randomization, so N seeds would be N identical episodes: ``n_seeds`` > 1 or a
    ``seed_offset`` with a file is refused, not run.
    """
    if not is_fixed_scenario(scenario):
        return test_seeds(DEFAULT_TEST_SEEDS if n_seeds is None else n_seeds,
                          TEST_SEED_OFFSET if seed_offset is None else seed_offset)
    if n_seeds is not None and n_seeds != 1:
        raise ObjectiveError(f"--seeds {n_seeds}: scenario file {scenario} is one fixed scenario (a scenario file "
                             f"describes no randomization), so its {n_seeds} episodes would be identical; leave "
                             f"out --seeds (one episode per set) or evaluate on a built-in scenario "
                             f"({', '.join(BUILTIN)})")
    if seed_offset is not None:
        raise ObjectiveError(f"--seed-offset: scenario file {scenario} is one fixed scenario and has no seeds; "
                             f"leave out --seed-offset")
    return None


@dataclass(frozen=True)
class SetResult:
    """Per-episode costs and metrics of one parameter set."""

    label: str
    params: np.ndarray
    costs: list[float]
    episodes: list[dict[str, Any]]

    def stats(self) -> dict[str, Any]:
        """Mean and standard deviation of the cost and each metric; success and contact rates."""
        out: dict[str, Any] = {"label": self.label, "episodes": len(self.costs)}
        for name in ("cost",) + EPISODE_METRICS:
            values = np.array([float(e[name]) for e in self.episodes], dtype=float)
            finite = values[np.isfinite(values)]
            out[name] = {"mean": float(finite.mean()) if finite.size else None,
                         "std": float(finite.std()) if finite.size else None,
                         "median": float(np.median(finite)) if finite.size else None}
        out["success_rate"] = float(np.mean([bool(e["success"]) for e in self.episodes]))
        out["contact_rate"] = float(np.mean([e["contact_steps"] > 0 for e in self.episodes]))
        out["failure_rate"] = float(np.mean([bool(e["failed"]) for e in self.episodes]))
        return out


def _episode(objective: EpisodeObjective, vec: np.ndarray, index: int, weights: Weights) -> dict[str, Any]:
    """The metrics, cost and seed of the episode of scenario ``index`` with ``vec``."""
    r = objective.run(index, vec)
    e = {k: getattr(r.metrics, k) for k in EPISODE_METRICS}
    e["cost"] = episode_cost(r.metrics, weights)
    e["seed"] = r.scenario.seed
    return e


def _seeds_part(shared: tuple[Any, ...], seeds: list[int]) -> list[list[dict[str, Any]]]:
    """In a forked helper (:class:`~fabgen.tune.processes.ForkedCall`): the episodes of every set (in order) on
    ``seeds``, the scenes built here; ``shared``: the objective's arguments but its seeds, and the sets."""
    policy, scenario, sets, weights, duration, observe, control, drawn, route = shared
    objective = EpisodeObjective(policy, scenario, seeds, weights, duration, observe, control, drawn, route)
    return [[_episode(objective, vec, i, weights) for i in range(len(seeds))] for vec in sets.values()]


def _run_parts(shared: tuple[Any, ...], parts: list[list[int]]) -> list[list[list[dict[str, Any]]]]:
    """:func:`_seeds_part` of each part in its own forked helper; a part's error is raised here (one that ended
    its process without a word as an :class:`ObjectiveError`)."""
    calls: list[ForkedCall] = []
    try:
        calls = [ForkedCall(_seeds_part, shared, part) for part in parts]
        return [call.result() for call in calls]
    except HelperError as e:
        raise ObjectiveError(f"a validation process failed: {e}") from None
    finally:
        for call in calls:
            call.stop()


def evaluate_sets(planner_dir: str | Path, scenario: str, sets: dict[str, np.ndarray], seeds: list[int] | None,
                  weights: Weights, duration: float | None = None,
                  on_episode: Callable[[], None] | None = None, observe: str = "state",
                  controller: str = "ideal", collision: str = "urdf", jobs: int = 1,
                  drawn: dict[int, Any] | None = None, route: bool = False) -> list[SetResult]:
    """Run every parameter set on the same test episodes (scenes compiled once); ``seeds`` ``None``: the one
    episode of a fixed scenario file. ``on_episode`` is called after every episode; ``observe``: what the planner
    observes of the moving world (``fabgen.sim.episode.OBSERVE_MODES``); ``controller``: the low-level controller
    of the episodes (``ideal`` or ``hardware``, :mod:`fabgen.sim.control`); ``collision``: the robot's collision
    geometry (``urdf`` or ``spheres``). ``jobs`` > 1: the seeds are split into that many parts, each run (its
    scenes built too) in a process forked from this one, where fabgen forks
    (:data:`fabgen.tune.processes.FORKS`); the results are those of one process (an episode depends on its scene
    and set alone), in the same order. ``drawn``: the scenarios of seeds drawn already (by seed); ``route``: the
    episodes give the planner its way around (:class:`~fabgen.tune.objective.EpisodeRecipe`)."""
    policy, control = compiled_policy(planner_dir), control_config(controller, collision)
    # a scenario file ignores the seed: one instance, whatever its value
    seeds = [0] if seeds is None else list(seeds)
    parts = [seeds[i::jobs] for i in range(min(jobs, len(seeds)))]
    if len(parts) > 1 and FORKS:
        done = _run_parts((policy, scenario, sets, weights, duration, observe, control, drawn, route), parts)
        # back to the order of the seeds: part p holds seeds p, p + jobs, ...
        per_set = [[None] * len(seeds) for _ in sets]
        for p, part in enumerate(done):
            for k, episodes in enumerate(part):
                for j, e in enumerate(episodes):
                    per_set[k][p + j * len(parts)] = e
        if on_episode is not None:
            for _ in range(len(sets) * len(seeds)):
                on_episode()
    else:
        objective = EpisodeObjective(policy, scenario, seeds, weights, duration, observe, control, drawn, route)
        per_set = []
        for vec in sets.values():
            episodes = []
            for i in range(len(seeds)):
                episodes.append(_episode(objective, vec, i, weights))
                if on_episode is not None:
                    on_episode()
            per_set.append(episodes)
    return [SetResult(label, vec, [e["cost"] for e in episodes], episodes)
            for (label, vec), episodes in zip(sets.items(), per_set)]


def _pm(s: dict[str, Any], episodes: int) -> str:
    if s["mean"] is None:
        return "-"
    return f"{s['mean']:.3g}" if episodes == 1 else f"{s['mean']:.3g} ± {s['std']:.2g}"


def results_table(stats: list[dict[str, Any]]) -> str:
    """Plain-text table, one row per parameter set: mean ± sd over its episodes (the value of a single
    episode alone)."""
    head = (f"{'set':24s} {'cost':>16s} {'c_dist':>14s} {'c_path':>14s} {'c_clear':>14s} {'success':>8s} "
            f"{'contact':>8s} {'failed':>7s}")
    rows = [head]
    for s in stats:
        n = s["episodes"]
        rows.append(f"{s['label'][:24]:24s} {_pm(s['cost'], n):>16s} {_pm(s['c_dist'], n):>14s} "
                    f"{_pm(s['c_path'], n):>14s} {_pm(s['c_clear'], n):>14s} {s['success_rate']:>8.0%} "
                    f"{s['contact_rate']:>8.0%} "
                    f"{s['failure_rate']:>7.0%}")
    return "\n".join(rows)


def finite_or_none(x: Any) -> Any:
    """JSON-safe value (non-finite floats -> None)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
