"""Plot of one episode: end-effector path (side and top view, with the world; a mobile base's path in the top
view) and distances over time.

Every world kind is drawn by its own outline (:meth:`fabgen.world.WorldKind.outline`: a sphere's disc, a box's
projected edges, a plane's trace in the view's coordinate plane through the goal (the table's top among them
when the planner sees it), a capsule's projected outline), at its position at the start; a moving obstacle is
also drawn at its end (dark) with its path; a moving goal's path is a green line. The planner's model of the
robot, the spec's collision spheres, is drawn as circles (the spheres' outlines in the view) at the start
(dashed) and final (filled) configurations, placed by fabgen's own forward kinematics (:meth:`Robot.sphere_states
<fabgen.robot.Robot.sphere_states>`),
and its collision capsules likewise from the episode's recorded ends, so the plot shows the robot as the planner
sees it against the obstacles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..world import SCENE_KINDS
from ..world.capsule import capsule_outline
from .result import EpisodeResult

#: the colour of a world kind's outline by port, and whether it is filled (a sphere's disc) [brown, drawn]
_STYLES = {"obstacles": ("tab:red", True)}


def _spheres(ax, spheres: np.ndarray, i: int, j: int) -> None:
    """The robot's collision spheres at the start (``spheres[0]``, dashed outlines) and at the end (filled)."""
    for n, (state, style) in enumerate(zip((spheres[0], spheres[-1]),
                                           ({"fill": False, "ls": "--", "lw": 0.8, "alpha": 0.6},
                                            {"alpha": 0.3, "lw": 0}))):
        for m, (x, r) in enumerate(zip(state[:, :3], state[:, 3])):
            label = None if m else f"collision spheres ({'start' if n == 0 else 'end'})"
            ax.add_patch(Circle((x[i], x[j]), r, color="tab:cyan", label=label, **style))


def _capsules(ax, ends: np.ndarray, radii: np.ndarray, i: int, j: int) -> None:
    """The robot's collision capsules (``ends`` (K + 1, C, 2, 3), ``radii`` (C,)) at the start (dashed) and at
    the end."""
    for n, (state, style) in enumerate(zip((ends[0], ends[-1]), ("--", "-"))):
        for m, ((a, b), r) in enumerate(zip(state, radii)):
            label = None if m else f"collision capsules ({'start' if n == 0 else 'end'})"
            for k, line in enumerate(capsule_outline(a[[i, j]], b[[i, j]], float(r))):
                ax.plot(line[:, 0], line[:, 1], color="tab:cyan", lw=0.8, ls=style, label=label if k == 0 else None)


def _view(ax, result: EpisodeResult, i: int, j: int, labels: tuple[str, str], spheres: np.ndarray | None) -> None:
    sc = result.scenario
    motions = sc.motions or (None,) * len(sc.obstacles)
    for n, m in enumerate(motions):   # a moving sphere's end and path (its start is drawn with the world below)
        if m is not None:
            path = result.obstacles[:, n]
            ax.add_patch(Circle((path[-1, i], path[-1, j]), path[0, 3], color="tab:red", alpha=0.35, lw=0))
            ax.plot(path[:, i], path[:, j], color="tab:red", lw=0.8, ls="--")
    # each kind's rows at the start by port, and which of them move (drawn light at their start)
    rows = {"obstacles": result.obstacles[0], "planes": sc.plane_rows(), "boxes": sc.box_rows(), **sc.other_rows()}
    moves = {"obstacles": [m is not None for m in motions]}
    for kind in SCENE_KINDS:
        colour, filled = _STYLES.get(kind.port, ("tab:brown", False))
        for n, row in enumerate(rows[kind.port]):
            moving = n < len(moves.get(kind.port, ())) and moves[kind.port][n]
            for line in kind.outline(row, i, j, result.goal[0]):
                if filled:
                    ax.fill(line[:, 0], line[:, 1], color=colour, alpha=0.12 if moving else 0.35, lw=0)
                else:
                    ax.plot(line[:, 0], line[:, 1], color=colour, lw=1)
    if sc.table is not None and not sc.table.plane and j == 2:   # else its top is the first plane row
        ax.axhline(sc.table.top, color="tab:brown", lw=2, label="table top")
    base = result.base_pose
    if base is not None and (i, j) == (0, 1):   # the top view: the base's planned point on the floor
        ax.plot(base[:, 0], base[:, 1], color="tab:purple", lw=1.5, label="base (reference point)")
    if spheres is not None:
        _spheres(ax, spheres, i, j)
    if result.capsules is not None:
        _capsules(ax, result.capsules, result.capsule_radii, i, j)
    ax.plot(result.ee[:, i], result.ee[:, j], color="tab:blue", lw=1.5, label="end effector")
    ax.plot(*result.ee[0, [i, j]], "o", color="tab:blue", label="start")
    if sc.goal_path is not None:
        ax.plot(result.goal[:, i], result.goal[:, j], color="tab:green", lw=1, label="goal path")
    ax.plot(result.goal[-1, i], result.goal[-1, j], "*", color="tab:green", ms=14, label="goal")
    # the limits frame the robot's path, the goal and the static world; a moving obstacle's path may leave them
    near = [result.ee, result.goal] + [result.obstacles[0, [n], :3] for n, m in enumerate(motions) if m is None]
    near += [sc.box_rows()[:, :3]] + ([] if base is None else [np.c_[base[:, :2], result.ee[:len(base), 2]]])
    near += [] if spheres is None else [spheres[[0, -1], :, :3].reshape(-1, 3)]
    pts = np.vstack(near)
    low, high = pts.min(axis=0) - 0.3, pts.max(axis=0) + 0.3
    ax.set_xlim(low[i], high[i])
    ax.set_ylim(low[j], high[j])
    ax.set_xlabel(f"{labels[0]} [m]")
    ax.set_ylabel(f"{labels[1]} [m]")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(alpha=0.3)


def episode_figure(result: EpisodeResult, title: str | None = None, spheres: np.ndarray | None = None) -> Figure:
    """The figure of :func:`plot_episode`: side view (x-z) and top view (x-y) of the path (and of the base's), with
    the robot's collision spheres at the start and the end when ``spheres`` (``(2, S, 4)`` or more states, the
    first and last drawn: :meth:`Robot.sphere_states
    <fabgen.robot.Robot.sphere_states>` of ``result.q[[0, -1]]``), goal distance and clearance over
    time."""
    m = result.metrics
    fig = Figure(figsize=(16, 5))  # no pyplot: no global backend, nothing left open
    axes = fig.subplots(1, 3)
    _view(axes[0], result, 0, 2, ("x", "z"), spheres)
    axes[0].set_title("side view")
    axes[0].legend(loc="best", fontsize=8)
    _view(axes[1], result, 0, 1, ("x", "y"), spheres)
    axes[1].set_title("top view")
    ax = axes[2]
    ax.plot(result.t, result.distance, label="goal distance", color="tab:blue")
    if np.isfinite(result.clearance).any():
        ax.plot(result.t, result.clearance, label="clearance (collision spheres)", color="tab:orange")
    if m.tracking_lag is not None:
        ax.axhline(m.tracking_lag, color="tab:green", ls="--", lw=1, label=f"tracking lag {m.tracking_lag:.3g} m")
    ax.axhline(m.tolerance, color="tab:blue", ls=":", lw=1, label=f"goal tolerance {m.tolerance:g} m")
    ax.axhline(0.0, color="k", lw=0.8)
    contact = np.flatnonzero(result.penetration > 0)
    if len(contact):
        ax.plot(result.t[contact], np.zeros(len(contact)), "x", color="tab:red", label="MuJoCo contact")
    low = min(0.0, float(np.min(result.clearance))) if np.isfinite(result.clearance).any() else 0.0
    ax.set_ylim(low - 0.02, 1.1 * max(float(result.distance.max()), m.tolerance))   # clearance far off: clipped
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[m]")
    ax.set_title(f"cost {m.cost:.3f}: c_dist {m.c_dist:.3f}, c_path {m.c_path:.3f}, c_clear {m.c_clear:.3f}")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    status = "FAILED: " + m.failure if m.failed else ("success" if m.success else "goal not reached")
    fig.suptitle(title or f"{result.scenario.name} (seed {result.scenario.seed}): {status}")
    fig.tight_layout()
    return fig


def plot_episode(result: EpisodeResult, path: str | Path, title: str | None = None,
                 spheres: np.ndarray | None = None) -> Path:
    """Write the PNG of :func:`episode_figure`."""
    out = Path(path)
    episode_figure(result, title, spheres).savefig(out, dpi=100)
    return out
