"""The tuner's search space, derived from the one parameter table :mod:`fabgen.params`.

Every parameter with ``tuned=True`` (exactly Table 1 of the paper) becomes an Optuna distribution with its
bounds, integer type and log flag; the untuned ones (goal weights) keep their manual values in the full
runtime vector.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import optuna
from optuna.distributions import BaseDistribution, FloatDistribution, IntDistribution

from fabgen.params import PARAMETERS, Parameter, tuned_parameters, vector_from


def distribution(p: Parameter) -> BaseDistribution:
    """The Optuna distribution of one table entry."""
    if p.kind == "int":
        return IntDistribution(int(p.low), int(p.high), log=p.log)
    if p.kind == "float":
        return FloatDistribution(p.low, p.high, log=p.log)
    raise ValueError(f"parameter {p.name} has kind {p.kind!r}; the tuner knows 'float' and 'int'")


def search_space() -> dict[str, BaseDistribution]:
    """``{name: distribution}`` of the tuned parameters, in table order."""
    return {p.name: distribution(p) for p in tuned_parameters()}


def suggest(trial: optuna.Trial) -> np.ndarray:
    """Sample the tuned parameters on ``trial``; returns the full runtime vector (untuned = manual)."""
    return vector_from({name: _suggest(trial, name, dist) for name, dist in search_space().items()})


def _suggest(trial: optuna.Trial, name: str, dist: BaseDistribution) -> float:
    """``suggest_int`` / ``suggest_float`` for one distribution."""
    if isinstance(dist, IntDistribution):
        return trial.suggest_int(name, dist.low, dist.high, log=dist.log)
    return trial.suggest_float(name, dist.low, dist.high, log=dist.log)


def vector_from_trial_params(values: Mapping[str, float]) -> np.ndarray:
    """Full runtime vector from a trial's ``params`` (names outside the search space are an error)."""
    space = search_space()
    unknown = sorted(set(values) - set(space))
    if unknown:
        raise KeyError(f"trial parameters {unknown} are not in the search space {list(space)}")
    return vector_from(dict(values), check_bounds=True)


def tuned_values(vec: np.ndarray) -> dict[str, float]:
    """The tuned entries of a full vector by name (ints as int), e.g. to enqueue a trial."""
    out: dict[str, float] = {}
    for p, v in zip(PARAMETERS, vector_from(vec)):
        if p.tuned:
            out[p.name] = int(round(v)) if p.kind == "int" else float(v)
    return out


def random_vector(rng: np.random.Generator) -> np.ndarray:
    """A parameter vector drawn from the search space (log-uniform where ``log``, integers uniform)."""
    values: dict[str, float] = {}
    for p in tuned_parameters():
        if p.kind == "int":
            values[p.name] = float(rng.integers(int(p.low), int(p.high) + 1))
        elif p.log:
            values[p.name] = float(np.exp(rng.uniform(np.log(p.low), np.log(p.high))))
        else:
            values[p.name] = float(rng.uniform(p.low, p.high))
    return vector_from(values)
