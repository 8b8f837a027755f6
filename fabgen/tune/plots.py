"""PNG figures of a study: optimization history, parameter importances and the Pareto front of a
multi-objective study (matplotlib, Agg backend)."""

from __future__ import annotations

import itertools
import math
import warnings
from pathlib import Path
from typing import Any, Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import optuna  # noqa: E402

from optuna.trial import FrozenTrial  # noqa: E402

from fabgen.tune.report import feasible, finite_complete  # noqa: E402


def plot_history(study: optuna.Study, path: str | Path) -> Path:
    """:func:`history_figure` written to ``path``."""
    fig = history_figure(study)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def history_figure(study: optuna.Study) -> Any:
    """Cost of every completed trial against the trial number, the infeasible ones (contact or penetration,
    :func:`fabgen.tune.report.feasible`) as red crosses, and the best feasible cost so far."""
    trials = sorted(finite_complete(study), key=lambda t: t.number)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    if trials:
        n = np.array([t.number for t in trials])
        v = np.array([t.value for t in trials])
        ok = np.array([feasible(t) for t in trials])
        ax.scatter(n[ok], v[ok], s=14, color="tab:blue", label="trial cost")
        if not ok.all():
            ax.scatter(n[~ok], v[~ok], s=22, marker="x", color="tab:red", label="infeasible: contact or penetration")
        if ok.any():
            best = np.minimum.accumulate(np.where(ok, v, np.inf))
            shown = np.isfinite(best)
            ax.step(n[shown], best[shown], where="post", color="tab:green", label="best feasible so far")
        manual = [t for t in trials if t.user_attrs.get("source") == "manual"]
        if manual:
            ax.axhline(manual[0].value, color="tab:gray", ls="--", lw=1, label="manual parameters")
        if v.max() > 20 * max(np.median(v), 1e-9):
            ax.set_yscale("log")
        ax.legend()
    ax.set_xlabel("trial")
    ax.set_ylabel("weighted cost")
    ax.set_title(f"optimization history: {study.study_name}")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def param_importances(study: optuna.Study) -> tuple[dict[str, float], str]:
    """Importances of the tuned parameters and the method used.

    Optuna's PED-ANOVA evaluator (no scikit-learn needed) when it can work with the trials; otherwise the
    normalized absolute Spearman rank correlation of each parameter with the cost (numpy only).
    """
    trials = finite_complete(study)
    if len(trials) < 2:
        raise ValueError(f"parameter importances need at least 2 completed trials, study {study.study_name!r} "
                         f"has {len(trials)}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            imp = optuna.importance.get_param_importances(
                study, evaluator=optuna.importance.PedAnovaImportanceEvaluator())
        if imp and all(math.isfinite(v) for v in imp.values()) and sum(imp.values()) > 0:
            return dict(imp), "PED-ANOVA"
    except (ValueError, RuntimeError, ZeroDivisionError):
        pass
    return _rank_correlation_importances(trials), "|Spearman rank correlation| with the cost"


def _ranks(x: np.ndarray) -> np.ndarray:
    """Average ranks (ties share their mean rank)."""
    order = np.argsort(x, kind="mergesort")
    ranks = np.empty(len(x))
    ranks[order] = np.arange(len(x), dtype=float)
    for value in np.unique(x):
        tie = x == value
        ranks[tie] = ranks[tie].mean()
    return ranks


def _rank_correlation_importances(trials: list) -> dict[str, float]:
    """``|rho_s(param, cost)|`` normalized to sum 1 (0 for constant parameters)."""
    names = sorted({k for t in trials for k in t.params})
    cost = _ranks(np.array([t.value for t in trials]))
    out: dict[str, float] = {}
    for name in names:
        x = _ranks(np.array([t.params.get(name, np.nan) for t in trials], dtype=float))
        sx, sc = x.std(), cost.std()
        out[name] = 0.0 if sx == 0 or sc == 0 else abs(float(np.mean((x - x.mean()) * (cost - cost.mean())) / (sx * sc)))
    total = sum(out.values())
    return {k: (v / total if total > 0 else 0.0) for k, v in sorted(out.items(), key=lambda kv: -kv[1])}


def plot_importances(study: optuna.Study, path: str | Path) -> Path:
    """Horizontal bar chart of :func:`param_importances`."""
    imp, method = param_importances(study)
    names = list(imp)[::-1]
    fig, ax = plt.subplots(figsize=(6.4, 0.28 * len(names) + 1.4))
    ax.barh(names, [imp[n] for n in names], color="tab:blue")
    ax.set_xlabel(f"importance ({method})")
    ax.set_title(f"parameter importances: {study.study_name}")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def box_figure(costs: dict[str, list[float]], title: str, xlabel: str = "weighted cost") -> Any:
    """The figure of :func:`plot_boxes`: one horizontal box per parameter set, its label on the y axis.

    Labels stand one per row, so they cannot overlap however long they are; the figure grows with the
    number of sets (0.42 in per box) and the width of the longest label (about 0.08 in per character).
    """
    labels = list(costs)
    width = max(6.4, 3.5 + 0.08 * max((len(k) for k in labels), default=0))
    fig, ax = plt.subplots(figsize=(width, 1.6 + 0.42 * max(len(labels), 1)))
    data = [np.asarray(costs[k], dtype=float) for k in labels]
    ax.boxplot(data, orientation="horizontal", showmeans=True)
    ax.set_yticks(range(1, len(labels) + 1), labels)
    ax.invert_yaxis()   # the first set on top, as listed
    finite = np.concatenate([d[np.isfinite(d)] for d in data]) if data else np.array([])
    if finite.size and finite.max() > 20 * max(np.median(finite), 1e-9):
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    fig.suptitle(title)   # centred on the figure, which tight_layout keeps inside it
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_boxes(costs: dict[str, list[float]], path: str | Path, title: str, xlabel: str = "weighted cost") -> Path:
    """Box plot of per-episode costs, one box per parameter set (the paper's "importance of tuning")."""
    fig = box_figure(costs, title, xlabel)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def pareto_figure(study: optuna.Study, objectives: tuple[str, ...], picked: FrozenTrial | None = None,
                  pick_label: str | None = None, marks: Mapping[str, Mapping[str, float]] | None = None) -> Any:
    """The figure of :func:`plot_pareto`: one panel per pair of objectives, every completed trial in grey, the
    Pareto front (of all the objectives, so a front trial can look dominated in one pair's projection) in red,
    the manual trial as a black cross, the picked trial (when given) as a star labelled ``pick_label``, and
    each of ``marks`` (``{label: {objective: value}}``, e.g. the best trial of a single-objective study of the
    same scenario) as a labelled hollow diamond (what it lies on stays visible). Trials whose planner failed
    (every value the failure cost) are left out so that they do not squash the axes; the title counts them."""
    trials = finite_complete(study)
    shown = [t for t in trials if not t.user_attrs.get("planner_failed")]
    on_front = {t.number for t in study.best_trials}
    pairs = list(itertools.combinations(range(len(objectives)), 2))
    cols = min(3, len(pairs))
    rows = math.ceil(len(pairs) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.8 * rows), squeeze=False)
    values = np.array([t.values for t in shown]).reshape(len(shown), len(objectives))
    front_mask = np.array([t.number in on_front for t in shown], dtype=bool)
    manual = [i for i, t in enumerate(shown) if t.user_attrs.get("source") == "manual"]
    pick = [i for i, t in enumerate(shown) if picked is not None and t.number == picked.number]
    colors = itertools.cycle(["tab:blue", "tab:green", "tab:purple", "tab:orange"])
    extra = [(label, [point[name] for name in objectives], next(colors)) for label, point in (marks or {}).items()]
    for ax, (i, j) in zip(axes.flat, pairs):
        ax.scatter(values[~front_mask, i], values[~front_mask, j], s=12, color="tab:gray", alpha=0.5,
                   label="trial")
        ax.scatter(values[front_mask, i], values[front_mask, j], s=22, color="tab:red", label="Pareto front")
        if pick:
            ax.scatter(values[pick, i], values[pick, j], s=180, marker="*", color="gold", edgecolor="black",
                       zorder=5, label=pick_label or f"picked (trial {picked.number})")
        if manual:
            ax.scatter(values[manual, i], values[manual, j], s=50, marker="x", color="black", zorder=6,
                       label="manual")
        for label, point, color in extra:
            ax.scatter([point[i]], [point[j]], s=90, marker="D", facecolors="none", edgecolors=color,
                       linewidths=1.8, zorder=7, label=label)
        ax.set_xlabel(f"{objectives[i]} (c_{objectives[i]})")
        ax.set_ylabel(f"{objectives[j]} (c_{objectives[j]})")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(pairs):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    failed = len(trials) - len(shown)
    fig.suptitle(f"Pareto front of {study.study_name}: {int(front_mask.sum())} of {len(shown)} trials"
                 + (f" ({failed} with planner failures not shown)" if failed else ""))
    fig.tight_layout()
    return fig


def plot_pareto(study: optuna.Study, objectives: tuple[str, ...], path: str | Path, picked: FrozenTrial | None = None,
                pick_label: str | None = None, marks: Mapping[str, Mapping[str, float]] | None = None) -> Path:
    """Pairwise scatter of the objective values of a multi-objective study with its front highlighted
    (:func:`pareto_figure`), as a PNG."""
    fig = pareto_figure(study, objectives, picked, pick_label, marks)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
