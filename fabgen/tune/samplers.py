"""The samplers and pruners of a study, and the seeds of its workers."""

from __future__ import annotations

import importlib.util
import warnings

import numpy as np
import optuna

from fabgen.tune.objective import DEFAULT_SAMPLER, PRUNERS, SAMPLERS
from fabgen.tune.storage import StudyError


class SamplerError(StudyError):
    """A sampler that does not exist, or does not fit the study (the message names the fix)."""


def make_sampler(seed: int, objectives: int = 1, name: str = DEFAULT_SAMPLER) -> optuna.samplers.BaseSampler:
    """The seeded sampler ``name`` (:data:`SAMPLERS`) of a study of ``objectives`` objectives.

    ``tpe``: Optuna's TPE with the constant liar for parallel workers and the multivariate density (for several
    objectives, TPE's multi-objective mode, MOTPE: the good trials are the best ranks of non-domination, ties
    broken by hypervolume contribution, chosen with ``benchmarks/bench_pareto.py`` on Panda ring; docs/tuning.md,
    *Multi-objective tuning*, compares it with TPE's independent mode, NSGA-II and random search)."""
    if name not in SAMPLERS:
        raise SamplerError(f"--sampler must be one of {', '.join(SAMPLERS)}, got {name!r}")
    with warnings.catch_warnings():   # multivariate TPE, the GP and CMA-ES samplers are "experimental" to Optuna
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if name in ("tpe", "tpe-independent"):
            return optuna.samplers.TPESampler(seed=seed, constant_liar=True, multivariate=name == "tpe")
        if name == "random":
            return optuna.samplers.RandomSampler(seed=seed)
        if name == "cmaes":
            if objectives > 1:
                raise SamplerError("--sampler cmaes optimizes one objective; leave out --objectives, or choose "
                                   "--sampler tpe, gp or random for a multi-objective study")
            if importlib.util.find_spec("cmaes") is None:
                raise SamplerError("--sampler cmaes needs the cmaes package: pip install cmaes")
            return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
        if importlib.util.find_spec("torch") is None:
            raise SamplerError("--sampler gp needs PyTorch (the CPU build is enough): pip install torch; or choose "
                               "another --sampler")
        return optuna.samplers.GPSampler(seed=seed)


def make_pruner(name: str | None) -> optuna.pruners.BasePruner:
    """The pruner ``name`` (:data:`PRUNERS`) with Optuna's defaults (the median rule waits for 5 finished
    trials; Hyperband sizes its brackets from the first finished trial's reports), or none."""
    if name is None:
        return optuna.pruners.NopPruner()
    if name == "median":
        return optuna.pruners.MedianPruner()
    if name == "hyperband":
        return optuna.pruners.HyperbandPruner()
    raise StudyError(f"--pruner must be one of {', '.join(PRUNERS)}, got {name!r}")


def worker_seed(seed: int, trials_done: int, worker: int) -> int:
    """Deterministic seed of worker ``worker`` when the study already has ``trials_done`` trials (a resumed
    study does not replay the random start-up draws of its first run)."""
    return int(np.random.SeedSequence([seed, trials_done, worker]).generate_state(1)[0])

