"""Plot of one episode: end-effector path (side and top view, with the world; a mobile base's path in the top
view) and distances over time.

Static obstacles are discs at their position; a moving obstacle is drawn at its start (light) and end (dark)
with its path; a moving goal's path is a green line. Boxes are their projected edges; planes are their trace
in the view's coordinate plane through the goal (the table's top among them when the planner sees it). The
planner's model of the robot, the spec's collision spheres, is drawn as circles (the spheres' outlines in the
view) at the start (dashed) and final (filled) configurations, placed by fabgen's own forward kinematics
(:func:`sphere_states`), so the plot shows the robot as the planner sees it against the obstacles.
"""

from __future__ import annotations

from itertools import product
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..world.kind import yaw_matrix
from ..robot import Robot
from ..spec import CollisionSphere
from .episode import EpisodeResult

_BOX_EDGES = [(a, b) for a, b in product(range(8), repeat=2) if a < b and bin(a ^ b).count("1") == 1]


def sphere_states(robot: Robot, spheres: Sequence[CollisionSphere], qs: np.ndarray) -> np.ndarray:
    """``(len(qs), S, 4)``: centre ``p_l(q) + R_l(q) offset`` [m] and radius of each sphere at each configuration,
    from the planner's forward kinematics (``Robot.fk_function`` of the spheres' links)."""
    links = list(dict.fromkeys(s.link for s in spheres))
    fk = robot.fk_function(links)
    out = np.zeros((len(qs), len(spheres), 4))
    out[:, :, 3] = [s.radius for s in spheres]
    for n, q in enumerate(np.asarray(qs, dtype=float)):
        poses = fk(q)
        frame = {link: (np.array(poses[2 * k]), np.array(poses[2 * k + 1]).ravel()) for k, link in enumerate(links)}
        for m, s in enumerate(spheres):
            R, p = frame[s.link]
            out[n, m, :3] = p + R @ np.array(s.offset, dtype=float)
    return out


def _spheres(ax, spheres: np.ndarray, i: int, j: int) -> None:
    """The robot's collision spheres at the start (``spheres[0]``, dashed outlines) and at the end (filled)."""
    for n, (state, style) in enumerate(zip((spheres[0], spheres[-1]),
                                           ({"fill": False, "ls": "--", "lw": 0.8, "alpha": 0.6},
                                            {"alpha": 0.3, "lw": 0}))):
        for m, (x, r) in enumerate(zip(state[:, :3], state[:, 3])):
            label = None if m else f"collision spheres ({'start' if n == 0 else 'end'})"
            ax.add_patch(Circle((x[i], x[j]), r, color="tab:cyan", label=label, **style))


def _view(ax, result: EpisodeResult, i: int, j: int, labels: tuple[str, str], spheres: np.ndarray | None) -> None:
    sc = result.scenario
    motions = sc.motions or (None,) * len(sc.obstacles)
    for n, m in enumerate(motions):
        path = result.obstacles[:, n]
        r = path[0, 3]
        if m is None:
            ax.add_patch(Circle((path[0, i], path[0, j]), r, color="tab:red", alpha=0.35, lw=0))
            continue
        ax.add_patch(Circle((path[0, i], path[0, j]), r, color="tab:red", alpha=0.12, lw=0))
        ax.add_patch(Circle((path[-1, i], path[-1, j]), r, color="tab:red", alpha=0.35, lw=0))
        ax.plot(path[:, i], path[:, j], color="tab:red", lw=0.8, ls="--")
    for row in sc.box_rows():
        c, h, R = row[:3], row[3:6], yaw_matrix(row[6])
        corners = c + (np.array(list(product((-1, 1), repeat=3))) * h) @ R.T
        for a, b in _BOX_EDGES:
            ax.plot(corners[[a, b], i], corners[[a, b], j], color="tab:brown", lw=1)
    g0 = result.goal[0]
    k = 3 - i - j
    for row in sc.plane_rows():
        n, d = row[:3], row[3] - row[k] * g0[k]   # n_i x + n_j y = d - n_k g_k in the view plane through the goal
        if abs(n[i]) + abs(n[j]) > 1e-12:
            point = d * np.array([n[i], n[j]]) / (n[i] ** 2 + n[j] ** 2)
            ax.axline(point, point + np.array([-n[j], n[i]]), color="tab:brown", lw=2)
    if sc.table is not None and not sc.table.plane and j == 2:   # else its top is the first plane row
        ax.axhline(sc.table.top, color="tab:brown", lw=2, label="table top")
    base = result.base_pose
    if base is not None and (i, j) == (0, 1):   # the top view: the base's planned point on the floor
        ax.plot(base[:, 0], base[:, 1], color="tab:purple", lw=1.5, label="base (reference point)")
    if spheres is not None:
        _spheres(ax, spheres, i, j)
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
    first and last drawn: :func:`sphere_states` of ``result.q[[0, -1]]``), goal distance and clearance over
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
