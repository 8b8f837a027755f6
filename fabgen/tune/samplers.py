"""The samplers and pruners of a study, and the seeds of its workers."""

from __future__ import annotations

import numpy as np
import optuna

from fabgen.tune.objective import PRUNERS
from fabgen.tune.storage import StudyError


def make_sampler(seed: int, objectives: int = 1) -> optuna.samplers.BaseSampler:
    """The seeded sampler of a study of ``objectives`` objectives: Optuna's TPE (defaults as in the paper) with
    the constant liar for parallel workers.

    Several objectives use TPE's multi-objective mode (MOTPE: the good trials are the best ranks of
    non-domination, ties broken by hypervolume contribution) with the multivariate density that a
    single-objective TPE study uses by default, chosen with ``benchmarks/bench_pareto.py`` on Panda ring
    (docs/tuning.md, *Multi-objective tuning*, compares it with TPE's independent mode, Optuna's default for
    several objectives, with NSGA-II and with random search)."""
    if objectives > 1:
        return optuna.samplers.TPESampler(seed=seed, constant_liar=True, multivariate=True)
    return optuna.samplers.TPESampler(seed=seed, constant_liar=True)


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

