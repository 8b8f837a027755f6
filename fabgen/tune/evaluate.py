"""Comparison of parameter sets on randomized test episodes (the paper's "importance of tuning" figure).

Test episodes use the scenario seeds ``TEST_SEED_OFFSET + i`` (i = 0 .. n-1), disjoint from the tuning seeds
``seed .. seed + K - 1`` of ``fabgen tune`` for any ``seed`` + ``K`` below 1e6. Parameter sets are named on
the command line as ``manual``, ``random:N`` (N sets drawn uniformly / log-uniformly from the Table 1 search
space, the i-th with ``numpy.random.default_rng([RANDOM_SETS_SEED, i])``) or a parameter file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fabgen.params import manual_vector
from fabgen.params_file import load_params_file
from fabgen.tune.objective import (EPISODE_METRICS, TEST_SEED_OFFSET, EpisodeObjective, ObjectiveError, Weights,
                                   compiled_policy, episode_cost)
from fabgen.tune.search_space import random_vector

#: Root seed of the ``random:N`` parameter sets.
RANDOM_SETS_SEED = 7


def parse_param_sets(items: list[str]) -> dict[str, np.ndarray]:
    """``manual``, ``random:N`` or a file path -> ``{label: vector}`` (labels: manual, random-0.., file stem)."""
    sets: dict[str, np.ndarray] = {}
    for item in items:
        if item == "manual":
            sets["manual"] = manual_vector()
        elif item.startswith("random:"):
            try:
                n = int(item.split(":", 1)[1])
            except ValueError:
                n = -1
            if n < 1:
                raise ObjectiveError(f"bad parameter set {item!r}; write random:N with N >= 1 (e.g. random:7)")
            for i in range(n):
                sets[f"random-{i}"] = random_vector(np.random.default_rng([RANDOM_SETS_SEED, i]))
        else:
            path = Path(item)
            label = path.parent.name if path.stem == "best" and path.parent.name else path.stem
            while label in sets:
                label += "'"
            sets[label] = load_params_file(path)
    if not sets:
        raise ObjectiveError("no parameter sets given; pass e.g. --params manual random:7 best.yaml")
    return sets


def test_seeds(n: int, offset: int = TEST_SEED_OFFSET) -> list[int]:
    """Seeds of ``n`` test episodes."""
    if n < 1:
        raise ObjectiveError(f"--seeds must be at least 1, got {n}")
    return [offset + i for i in range(n)]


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


def evaluate_sets(planner_dir: str | Path, scenario: str, sets: dict[str, np.ndarray], seeds: list[int],
                  weights: Weights, duration: float | None = None) -> list[SetResult]:
    """Run every parameter set on the same test episodes (scenes compiled once)."""
    objective = EpisodeObjective(compiled_policy(planner_dir), scenario, seeds, weights, duration)
    results = []
    for label, vec in sets.items():
        episodes = []
        for r in objective.episodes(vec):
            e = {k: getattr(r.metrics, k) for k in EPISODE_METRICS}
            e["cost"] = episode_cost(r.metrics, weights)
            e["seed"] = r.scenario.seed
            episodes.append(e)
        results.append(SetResult(label, vec, [e["cost"] for e in episodes], episodes))
    return results


def _pm(s: dict[str, Any]) -> str:
    if s["mean"] is None:
        return "-"
    return f"{s['mean']:.3g} ± {s['std']:.2g}"


def results_table(stats: list[dict[str, Any]]) -> str:
    """Plain-text table, one row per parameter set."""
    head = (f"{'set':24s} {'cost':>16s} {'c_dist':>14s} {'c_path':>14s} {'c_clear':>14s} {'success':>8s} "
            f"{'contact':>8s} {'failed':>7s}")
    rows = [head]
    for s in stats:
        rows.append(f"{s['label'][:24]:24s} {_pm(s['cost']):>16s} {_pm(s['c_dist']):>14s} {_pm(s['c_path']):>14s} "
                    f"{_pm(s['c_clear']):>14s} {s['success_rate']:>8.0%} {s['contact_rate']:>8.0%} "
                    f"{s['failure_rate']:>7.0%}")
    return "\n".join(rows)


def finite_or_none(x: Any) -> Any:
    """JSON-safe value (non-finite floats -> None)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
