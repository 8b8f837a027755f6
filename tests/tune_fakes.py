"""Stand-in objectives for the tuner tests: picklable recipes, so spawned workers can build them."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from fabgen.params import index
from fabgen.tune.objective import Evaluation


@dataclass(frozen=True)
class QuadraticRecipe:
    """Cost ``sum((log k - log 0.1)^2) + (ex_factor - 10)^2 / 100``; NaN when ``m_base`` is in ``nan_band``."""

    nan_band: tuple[float, float] | None = None
    raise_band: tuple[float, float] | None = None

    def build(self) -> "QuadraticObjective":
        return QuadraticObjective(self)

    def describe(self) -> dict[str, Any]:
        return {"kind": "quadratic", "nan_band": self.nan_band, "raise_band": self.raise_band}


class QuadraticObjective:
    def __init__(self, recipe: QuadraticRecipe) -> None:
        self.recipe = recipe

    def __call__(self, params: np.ndarray) -> Evaluation:
        m = params[index("m_base")]
        if self.recipe.raise_band and self.recipe.raise_band[0] <= m <= self.recipe.raise_band[1]:
            raise RuntimeError("injected objective error")
        if self.recipe.nan_band and self.recipe.nan_band[0] <= m <= self.recipe.nan_band[1]:
            return Evaluation(float("nan"), {"c_dist": float("nan")}, failed=True)
        ks = [params[index(n)] for n in ("k_geo_col", "k_fin_col")]
        cost = float(sum((np.log(k) - np.log(0.1)) ** 2 for k in ks) + (params[index("ex_factor")] - 10) ** 2 / 100)
        return Evaluation(cost, {"c_dist": cost, "success": 1.0})


@dataclass(frozen=True)
class SleepRecipe:
    """The quadratic cost after ``seconds`` of sleep: trials long enough to be in flight when a heartbeat, a
    signal or a busy lock comes."""

    seconds: float = 0.3

    def build(self) -> "SleepObjective":
        return SleepObjective(self.seconds)

    def describe(self) -> dict[str, Any]:
        return {"kind": "sleep", "seconds": self.seconds}


class SleepObjective:
    def __init__(self, seconds: float) -> None:
        self.seconds, self.cost = seconds, QuadraticObjective(QuadraticRecipe())

    def __call__(self, params: np.ndarray) -> Evaluation:
        time.sleep(self.seconds)
        return self.cost(params)


@dataclass(frozen=True)
class InterruptRecipe:
    """Raises KeyboardInterrupt (as Ctrl-C would) on the ``at``-th call of this process."""

    at: int = 3

    def build(self) -> "InterruptObjective":
        return InterruptObjective(self.at)

    def describe(self) -> dict[str, Any]:
        return {"kind": "interrupt"}


class InterruptObjective:
    def __init__(self, at: int) -> None:
        self.at = at
        self.calls = 0

    def __call__(self, params: np.ndarray) -> Evaluation:
        self.calls += 1
        if self.calls == self.at:
            raise KeyboardInterrupt
        return Evaluation(float(params[index("ex_factor")]), {})


class NanPolicy:
    """A compiled planner whose output is NaN when ``m_base`` lies in ``band`` (a diverging planner)."""

    def __init__(self, inner: Any, band: tuple[float, float]) -> None:
        self.inner, self.band = inner, band
        self.spec, self.dof = inner.spec, inner.dof
        self.max_obstacles, self.goal_size = inner.max_obstacles, inner.goal_size

    def step(self, q, qdot, goal, obstacles, params):
        status, qddot = self.inner.step(q, qdot, goal, obstacles, params)
        if self.band[0] <= params[index("m_base")] <= self.band[1]:
            return 0, np.full(self.dof, np.nan)
        return status, qddot


@dataclass(frozen=True)
class NanPlannerRecipe:
    """Real MuJoCo episodes of the compiled planner, with NaN accelerations for ``m_base`` in ``band``."""

    planner_dir: str
    band: tuple[float, float]
    duration: float = 1.0

    def build(self):
        from fabgen.tune.objective import EpisodeObjective, Weights, compiled_policy

        return EpisodeObjective(NanPolicy(compiled_policy(self.planner_dir), self.band), "ring", [0], Weights.paper(),
                                self.duration)

    def describe(self) -> dict[str, Any]:
        return {"kind": "nan-planner", "band": list(self.band)}


@dataclass(frozen=True)
class ContactRecipe:
    """The quadratic cost, lowered by 10 where ``m_base < below``, whose trials there are in contact (one contact
    step per trial): the lowest costs are infeasible (all of them with ``below > 1``)."""

    below: float = 0.5

    def build(self) -> "ContactObjective":
        return ContactObjective(self.below)

    def describe(self) -> dict[str, Any]:
        return {"kind": "contact", "below": self.below}


class ContactObjective:
    def __init__(self, below: float) -> None:
        self.below, self.cost = below, QuadraticObjective(QuadraticRecipe())

    def __call__(self, params: np.ndarray) -> Evaluation:
        ev = self.cost(params)
        touching = params[index("m_base")] < self.below
        cost = ev.cost - 10.0 * touching
        return Evaluation(cost, ev.metrics, values={"dist": cost, "path": float(params[index("ex_factor")])},
                          constraints={"contact_steps": float(touching), "penetration": 0.0})


@dataclass(frozen=True)
class GoalRecipe:
    """Two objective terms of the quadratic cost, ``dist`` and ``path``, and an episode that reaches the goal only
    where ``k_geo_col >= 0.1`` (``path`` is lowest far below it: there, only a goal constraint keeps such trials
    off the front); no contact."""

    def build(self) -> "GoalObjective":
        return GoalObjective()

    def describe(self) -> dict[str, Any]:
        return {"kind": "goal"}


class GoalObjective:
    def __call__(self, params: np.ndarray) -> Evaluation:
        k = params[index("k_geo_col")]
        dist = float((np.log(params[index("k_fin_col")]) - np.log(0.1)) ** 2)
        path = float(np.log(k) - np.log(1e-3))
        reached = 1.0 if k >= 0.1 else 0.0
        return Evaluation(dist + path, {"c_dist": dist, "success": reached},
                          values={"dist": dist, "path": path, "clear": 0.0, "time": 0.0},
                          constraints={"contact_steps": 0.0, "penetration": 0.0})
