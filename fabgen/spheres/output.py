"""What ``fabgen spheres`` writes and prints of a :class:`~fabgen.spheres.robot_fit.SphereFit`: the commented
spec that :func:`fabgen.spec.load_spec` accepts, and the per-link table."""

from __future__ import annotations

import os
import re
from pathlib import Path

from ..robot import resolve_urdf
from .proposals import PAIR_MIN_FRACTION, PAIR_SAMPLES, PairProposal
from .robot_fit import SphereFit


def _number(x: float) -> str:
    return f"{x:.4f}".rstrip("0").rstrip(".") if x != 0 else "0"


def pair_reason(p: PairProposal, samples: int) -> str:
    return (f"spheres overlap in {100 * p.overlap_fraction:.1f} % of {samples} sampled configurations (closest "
            f"{p.closest:+.3f} m), {p.neutral:.3f} m apart at the neutral pose")


def spec_yaml(result: SphereFit, out: Path, pair_samples: int = PAIR_SAMPLES) -> str:
    """The spec text of a fit (comments say what was fitted and what to review); ``out`` is where it will be
    written (a URDF path in ``robot`` is made relative to its folder)."""
    robot = result.source
    if robot.endswith(".urdf") or os.sep in robot or "/" in robot:
        robot = os.path.relpath(resolve_urdf(robot), out.resolve().parent)
    name = re.sub(r"\W", "_", Path(result.robot.name).stem)
    name = name if re.match(r"[A-Za-z_]", name) else f"robot_{name}"
    how = (f"--tolerance {result.tolerance:g}" if result.per_link is None else f"--per-link {result.per_link}")
    lines = [
        f"# Planner spec of {result.robot.name}, made by `fabgen spheres {result.source} {how}`.",
        "# Collision spheres: every sampled surface point of a link's collision geometry (and of the links that",
        "# move with it) lies inside one of the link's spheres, and no sphere reaches farther beyond the geometry",
        "# than the tolerance stated per link (docs/spheres.md). Review before use: the goal link and its tool",
        "# axis, the self-collision pairs, and the start pose and goal regions of the scenarios you run.",
        f"name: {name}",
        f"robot: {robot}",
        f"joints: [{', '.join(result.joints)}]",
    ]
    if result.locked:
        lines.append("# movable joints off the chain to the goal link, held still")
        lines.append("locked: {" + ", ".join(f"{k}: {_number(v)}" for k, v in result.locked.items()) + "}")
    lines.append("collision_spheres:")
    for link in result.kept_links:
        fit = result.fits[link]
        spheres = result.spheres(link)
        radii = [r for r, _ in spheres]
        fixed = link in result.world_fixed
        lines.append(f"  # {link}: {len(spheres)} sphere{'s' if len(spheres) != 1 else ''}, radius {min(radii):.3f}-"
                     f"{max(radii):.3f} m, at most {fit.excess:.3f} m beyond its {fit.source} geometry"
                     + ("; fixed to the world: self-collision only" if fixed else "")
                     + ("; above the base's mounting plane z = 0" if fit.mounted else ""))
        others = result.bodies.get(link, [link])[1:]
        if others:
            lines.append(f"  #   with the links that move with it: {', '.join(others)}")
        for r, offset in spheres:
            lines.append(f"  - {{link: {link}, radius: {_number(r)}, offset: [{', '.join(_number(x) for x in offset)}]"
                         + (", obstacles: false}" if fixed else "}"))
    if result.pairs:
        lines.append("self_collision_pairs:")
        for p in result.pairs:
            lines.append(f"  # {pair_reason(p, pair_samples)}")
            lines.append(f"  - [{p.links[0]}, {p.links[1]}]")
    else:
        lines.append("self_collision_pairs: []   # no two non-adjacent links approach each other in the samples")
    lines += [
        "max_obstacles: 10",
        "# the table top (a plane) and a shelf (four boxes) of the table and shelf scenarios",
        "max_planes: 1",
        "max_boxes: 4",
        "goal:",
        f"  link: {result.goal}   # {result.goal_reason}",
        *_orientation_lines(result),
        "leaves: {joint_limits: true, obstacles: true, self_collision: true}",
    ]
    return "\n".join(lines) + "\n"


#: the fewest actuated joints that hold a tool axis at every goal position of a workspace (3 for the position, 2
#: for the axis, 1 more so that the wrist can choose the roll about it and keep clear of the limits)
ORIENTATION_DOF = 6


def _orientation_lines(result: SphereFit) -> list[str]:
    """The goal's orientation line: the tool axis for an arm of :data:`ORIENTATION_DOF` joints or more; for fewer
    a comment with the axis (a position goal: an arm with 5 joints or fewer cannot point its tool along one
    axis at every goal position, and the ring and table worlds would find no goal pose)."""
    axis = f"{{axis: [{', '.join(_number(x) for x in result.tool_axis)}], length: 0.1}}"
    if len(result.joints) >= ORIENTATION_DOF:
        return [f"  orientation: {axis}   # the tool axis in the goal link's frame, {result.tool_axis_reason}: "
                "review it"]
    return [f"  # a position goal: {len(result.joints)} joints cannot hold a tool axis at every goal position; where "
            "the arm can hold one, add", f"  # orientation: {axis}   # ({result.tool_axis_reason})"]


def table(result: SphereFit) -> list[str]:
    """The per-link table and the pair reasons that ``fabgen spheres`` prints."""
    rows = [f"{'link':28s} {'spheres':>7s} {'radius [m]':>13s} {'tolerance':>9s} {'excess':>7s} {'uncovered':>9s} "
            f"{'samples':>7s} {'time [s]':>8s}  geometry"]
    for link, fit in result.fits.items():
        kept = link in result.kept_links
        rows.append(f"{link:28s} {len(fit.radii) if kept else 0:7d} {fit.radii.min():6.3f}-{fit.radii.max():6.3f} "
                    f"{fit.tolerance:9.3f} {fit.excess:7.3f} {fit.uncovered:9.3f} {fit.samples:7d} {fit.seconds:8.2f}  "
                    f"{fit.source}" + ("" if kept else " (fixed to the world, in no pair: not written)"))
    rows.append(f"{result.sphere_count} spheres on {len(result.kept_links)} links in {result.seconds:.1f} s "
                "(excess: farthest point of a sphere beyond the geometry; uncovered: farthest fresh surface point "
                "outside every sphere)")
    n = sum(len(v) for v in result.rejected.values()) + len(result.pairs)
    rows.append(f"self-collision pairs: {len(result.pairs)} of {n} link pairs")
    for p in result.pairs:
        rows.append(f"  {p.links[0]} - {p.links[1]}: {pair_reason(p, PAIR_SAMPLES)}")
    neutral = ", ".join(f"{a}-{b}" for a, b in (p.links for p in result.rejected["neutral"]))
    rows.append(f"  not proposed: {len(result.rejected['adjacent'])} adjacent (move together or one joint apart), "
                f"{len(result.rejected['apart'])} never overlap in the samples, {len(result.rejected['rare'])} in "
                f"fewer than {100 * PAIR_MIN_FRACTION:g} % of them, {len(result.rejected['neutral'])} "
                "within their tolerances at the neutral pose" + (f" ({neutral})" if neutral else ""))
    rows.append(f"goal link: {result.goal} ({result.goal_reason}); actuated: {', '.join(result.joints)}"
                + (f"; locked: {', '.join(result.locked)}" if result.locked else ""))
    rows.append(f"tool axis: [{', '.join(_number(x) for x in result.tool_axis)}] in the goal link's frame "
                f"({result.tool_axis_reason})")
    return rows

