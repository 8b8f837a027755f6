"""The fit of a whole robot (``fabgen spheres``): the goal link and its joints, every link's spheres, the
self-collision pairs and the tool axis, in one :class:`SphereFit`."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..robot import Robot, load_robot
from .bodies import rigid_bodies
from .fit import LinkFit, fit_link
from .link_geometry import read_link_geometry
from .options import DEFAULT_SEED, DEFAULT_TOLERANCE, MAX_PER_LINK, SpheresError, check_options
from .proposals import (PAIR_SAMPLES, PairProposal, carrier_joint, chain_joints, mounting_plane, propose_goal,
                        propose_pairs, propose_tool_axis)


#: the most spheres of the body fixed to the world (it avoids nothing; it only keeps moving links off itself)
WORLD_FIXED_MOST = 8
#: the most spheres of a moving body that needs more than MAX_PER_LINK at the default tolerance
LARGE_BODY_MOST = 6


@dataclass
class SphereFit:
    """The result of :func:`fit_robot`: what :func:`~fabgen.spheres.output.spec_yaml` writes and ``fabgen spheres``
    prints."""

    source: str
    robot: Robot
    goal: str
    goal_reason: str
    joints: list[str]
    locked: dict[str, float]
    fits: dict[str, LinkFit]
    world_fixed: list[str]
    pairs: list[PairProposal]
    rejected: dict[str, list[PairProposal]]
    tolerance: float | None
    per_link: int | None
    seconds: float
    tool_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    tool_axis_reason: str = ""
    warnings: list[str] = field(default_factory=list)
    #: fitted link -> the links whose geometry its spheres cover (itself first: :mod:`~fabgen.spheres.bodies`)
    bodies: dict[str, list[str]] = field(default_factory=dict)

    def body_of(self, link: str) -> str:
        """The fitted link whose spheres cover ``link``'s geometry."""
        return next(root for root, members in self.bodies.items() if link in members)

    def spheres(self, link: str) -> list[tuple[float, tuple[float, float, float]]]:
        """(radius, offset) of the link's spheres as the spec writes them: offsets rounded to 0.1 mm, radii
        rounded up to 0.1 mm plus the rounding of the offset (so the written spheres contain the fitted ones)."""
        fit = self.fits[link]
        out = []
        for c, r in zip(fit.centres, fit.radii):
            offset = tuple(float(round(x, 4)) + 0.0 for x in c)
            shift = float(np.linalg.norm(np.array(offset) - c))
            out.append((math.ceil((r + shift) * 1e4 - 1e-9) / 1e4, offset))
        return list(dict.fromkeys(out))

    @property
    def kept_links(self) -> list[str]:
        """Links whose spheres the spec carries: every moving link, and the world-fixed ones in a pair."""
        paired = {x for p in self.pairs for x in p.links}
        return [link for link in self.fits if link not in self.world_fixed or link in paired]

    @property
    def sphere_count(self) -> int:
        return sum(len(self.spheres(link)) for link in self.kept_links)


def fit_robot(source: str, *, tolerance: float | None = None, per_link: int | None = None,
              links: Sequence[str] | None = None, goal: str | None = None, seed: int = DEFAULT_SEED,
              pair_samples: int = PAIR_SAMPLES) -> SphereFit:
    """Fit spheres to a robot's links and propose its goal, joints and self-collision pairs.

    Args:
        source: a robot name or URDF path (as a spec's ``robot``).
        tolerance: the bound M [m] (default :data:`DEFAULT_TOLERANCE` unless ``per_link`` is given).
        per_link: at most this many spheres per link, with the smallest tolerance found.
        links: the links to fit (default: every link with collision geometry); a named link without collision
            geometry is fitted to its visual geometry or inertia box, with a warning.
        goal: the goal link (default: :func:`propose_goal`).
        seed: the seed of the random draws (the result is the same for the same seed).

    Raises:
        SpheresError: bad options, unknown links (the message lists the valid ones), a given tolerance that needs
            more than :data:`MAX_PER_LINK` spheres on a body, or a robot with nothing to fit.
        RobotError: the robot cannot be loaded.

    The links one joint carries are fitted as one body (:func:`~fabgen.spheres.bodies.rigid_bodies`); at the
    default tolerance a moving body that needs more than :data:`MAX_PER_LINK` spheres gets at most
    :data:`LARGE_BODY_MOST`, and the body fixed to the world at most :data:`WORLD_FIXED_MOST`, each with a warning
    stating the tolerance reached.
    """
    start = time.perf_counter()
    check_options(tolerance, per_link)
    default_tolerance = tolerance is None and per_link is None
    if default_tolerance:
        tolerance = DEFAULT_TOLERANCE
    full = load_robot(source)
    if goal is None:
        goal, why = propose_goal(full)
    else:
        if goal not in full.link_names:
            raise SpheresError(f"--goal: unknown link {goal!r}; valid links: {', '.join(full.link_names)}")
        why = "given"
    joints = chain_joints(full, goal)
    if not joints:
        raise SpheresError(f"--goal: link {goal!r} is fixed to the robot's root: no joint moves it; name a link "
                           "behind a movable joint")
    locked = {}
    for name in full.joint_names:
        if name not in joints:
            i = full.joint_names.index(name)
            lo, hi = full.q_min[i], full.q_max[i]
            locked[name] = float(np.clip(0.0, lo, hi)) if full.limited[i] else 0.0
    robot = load_robot(source, joints, locked)
    if links is not None:
        links = list(links)
        unknown = [x for x in links if x not in robot.link_names]
        if unknown:
            raise SpheresError(f"--links: unknown link(s) {', '.join(map(repr, unknown))}; valid links: "
                               f"{', '.join(robot.link_names)}")
        if len(set(links)) != len(links):
            raise SpheresError(f"--links: {', '.join(sorted({x for x in links if links.count(x) > 1}))} listed more "
                               "than once; list each link once")
    warnings: list[str] = []
    geometry = read_link_geometry(robot.urdf, links or robot.link_names, required=links or (), warn=warnings.append)
    if not geometry:
        raise SpheresError(f"robot {robot.name}: none of the links {', '.join(links or robot.link_names)} has geometry "
                           "to fit; give --links with links that have <collision>, <visual> or <inertial> elements")
    bodies = rigid_bodies(robot, geometry)
    fits = {}
    for i, (link, body) in enumerate(bodies.items()):
        fixed, mounting = carrier_joint(robot, link) == 0, mounting_plane(robot, link)
        try:
            fit = fit_link(body.geometry, tolerance=tolerance, per_link=per_link,
                           rng=np.random.default_rng([seed, i]), mounting=mounting)
        except SpheresError:
            if not default_tolerance:
                raise
            fit = None
        most = WORLD_FIXED_MOST if fixed else LARGE_BODY_MOST
        if default_tolerance and (fit is None or (fixed and len(fit.radii) > most)):   # fewer, larger spheres
            fit = fit_link(body.geometry, per_link=most, rng=np.random.default_rng([seed, i]), mounting=mounting)
            warnings.append(f"link {link}: fixed to the world (a self-collision partner only), fitted with at most "
                            f"{most} spheres (tolerance {fit.tolerance:.3f} m)" if fixed else
                            f"link {link}: more than {MAX_PER_LINK} spheres at the default tolerance; fitted with at "
                            f"most {most} (tolerance {fit.tolerance:.3f} m; --tolerance asks for another)")
        fits[link] = fit
    world_fixed = [link for link in fits if carrier_joint(robot, link) == 0]
    if len(world_fixed) == len(fits):
        raise SpheresError(f"robot {robot.name}: every fitted link ({', '.join(fits)}) is fixed to the world, so no "
                           "sphere can avoid obstacles; fit links behind the joints (--links)")
    pairs, rejected = propose_pairs(robot, fits, np.random.default_rng([seed, len(geometry)]), pair_samples)
    axis, axis_why = propose_tool_axis(robot, goal)
    return SphereFit(source=str(source), robot=robot, goal=goal, goal_reason=why, joints=joints, locked=locked,
                     fits=fits, world_fixed=world_fixed, pairs=pairs, rejected=rejected, tolerance=tolerance,
                     per_link=per_link, seconds=time.perf_counter() - start, tool_axis=axis,
                     tool_axis_reason=axis_why, warnings=warnings,
                     bodies={root: body.members for root, body in bodies.items()})
