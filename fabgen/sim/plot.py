"""Plot of one episode: end-effector path (side and top view, with the obstacles) and distances over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from .episode import EpisodeResult


def _view(ax, result: EpisodeResult, i: int, j: int, labels: tuple[str, str]) -> None:
    sc = result.scenario
    for x, y, z, r in sc.obstacles:
        c = (x, y, z)
        ax.add_patch(Circle((c[i], c[j]), r, color="tab:red", alpha=0.35, lw=0))
    if sc.table is not None and j == 2:
        ax.axhline(sc.table.top, color="tab:brown", lw=2, label="table top")
    ax.plot(result.ee[:, i], result.ee[:, j], color="tab:blue", lw=1.5, label="end effector")
    ax.plot(*result.ee[0, [i, j]], "o", color="tab:blue", label="start")
    ax.plot(sc.goal[i], sc.goal[j], "*", color="tab:green", ms=14, label="goal")
    ax.set_xlabel(f"{labels[0]} [m]")
    ax.set_ylabel(f"{labels[1]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


def plot_episode(result: EpisodeResult, path: str | Path, title: str | None = None) -> Path:
    """Write a PNG: side view (x-z) and top view (x-y) of the path, goal distance and clearance over time."""
    m = result.metrics
    fig = Figure(figsize=(16, 5))  # no pyplot: no global backend, nothing left open
    axes = fig.subplots(1, 3)
    _view(axes[0], result, 0, 2, ("x", "z"))
    axes[0].set_title("side view")
    axes[0].legend(loc="best", fontsize=8)
    _view(axes[1], result, 0, 1, ("x", "y"))
    axes[1].set_title("top view")
    ax = axes[2]
    ax.plot(result.t, result.distance, label="goal distance", color="tab:blue")
    if np.isfinite(result.clearance).any():
        ax.plot(result.t, result.clearance, label="clearance (collision spheres)", color="tab:orange")
    ax.axhline(m.tolerance, color="tab:blue", ls=":", lw=1, label=f"goal tolerance {m.tolerance:g} m")
    ax.axhline(0.0, color="k", lw=0.8)
    contact = np.flatnonzero(result.penetration > 0)
    if len(contact):
        ax.plot(result.t[contact], np.zeros(len(contact)), "x", color="tab:red", label="MuJoCo contact")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[m]")
    ax.set_title(f"cost {m.cost:.3f}: c_dist {m.c_dist:.3f}, c_path {m.c_path:.3f}, c_clear {m.c_clear:.3f}")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    status = "FAILED: " + m.failure if m.failed else ("success" if m.success else "goal not reached")
    fig.suptitle(title or f"{result.scenario.name} (seed {result.scenario.seed}): {status}")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    return out
