"""Autotuning of compiled planners: the Optuna study, evaluation of parameter sets, the paper's experiments.

Data flow: a compiled planner directory and a scenario -> :mod:`.objective` (the paper's weighted cost of MuJoCo
episodes) -> :mod:`.study` (seeded TPE over :mod:`.search_space`, on an Optuna RDB storage) -> :mod:`.report`
(best-vs-manual table, best-parameters file, C header snippet) and :mod:`.plots` (PNG figures);
:mod:`.pareto` holds the front of a multi-objective study and picks from it;
:mod:`.evaluate` compares parameter sets on held-out test episodes; :mod:`.experiments` runs the paper's
experiments (their sizes, protocols and studies: :mod:`.experiment_plan`) and writes ``results.md``
(:mod:`.results_page`); :mod:`.cli` wires ``fabgen tune``, ``fabgen evaluate`` and ``fabgen experiments``.
"""
