"""Collision spheres fitted to a robot's links, and a planner spec around them (``fabgen spheres``).

From a robot (a name or a URDF), :func:`fit_robot` proposes the goal link and the actuated joints, fits spheres to
each link's collision geometry, proposes self-collision pairs, and :func:`spec_yaml` writes a complete,
commented spec that :func:`fabgen.spec.load_spec` accepts.

The modules, each importing only those above it:

* :mod:`~fabgen.spheres.options`: the options' bounds and :class:`SpheresError`;
* :mod:`~fabgen.spheres.meshes`: triangle meshes as solids (winding number, boundary faces, coarse copies);
* :mod:`~fabgen.spheres.shapes`: a link's collision shapes (:class:`Shape`);
* :mod:`~fabgen.spheres.link_geometry`: a link's shapes read from its URDF (:class:`LinkGeometry`);
* :mod:`~fabgen.spheres.fit`: the spheres of one link (:func:`fit_link`, the guarantee it keeps);
* :mod:`~fabgen.spheres.proposals`: self-collision pairs, goal link, joints, tool axis, mounting plane;
* :mod:`~fabgen.spheres.robot_fit`: the whole robot (:func:`fit_robot`, :class:`SphereFit`);
* :mod:`~fabgen.spheres.output`: the spec text and the table ``fabgen spheres`` prints.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports
from .options import DEFAULT_SEED, DEFAULT_TOLERANCE, MAX_PER_LINK, TOLERANCE_MAX, TOLERANCE_MIN, SpheresError

# the fitting modules (Pinocchio, meshes) are imported when first used (fabgen._lazy): the options are enough for
# the command line
__getattr__, __dir__ = lazy_exports(__name__, globals(), {
    "MOUNTING_CLEARANCE": "fit", "LinkFit": "fit", "fit_link": "fit",
    "LinkGeometry": "link_geometry", "read_link_geometry": "link_geometry",
    "boundary_triangles": "meshes", "winding_number": "meshes",
    "spec_yaml": "output", "table": "output",
    "PAIR_SAMPLES": "proposals", "TOOL_AXIS_MIN_OFFSET": "proposals", "PairProposal": "proposals",
    "chain_joints": "proposals", "mounting_plane": "proposals", "propose_goal": "proposals",
    "propose_pairs": "proposals", "propose_tool_axis": "proposals",
    "SphereFit": "robot_fit", "fit_robot": "robot_fit",
    "Shape": "shapes", "mesh_shape": "shapes",
})

if TYPE_CHECKING:
    from .fit import MOUNTING_CLEARANCE, LinkFit, fit_link
    from .link_geometry import LinkGeometry, read_link_geometry
    from .meshes import boundary_triangles, winding_number
    from .output import spec_yaml, table
    from .proposals import (PAIR_SAMPLES, TOOL_AXIS_MIN_OFFSET, PairProposal, chain_joints, mounting_plane,
                            propose_goal, propose_pairs, propose_tool_axis)
    from .robot_fit import SphereFit, fit_robot
    from .shapes import Shape, mesh_shape

__all__ = [
    "DEFAULT_SEED", "DEFAULT_TOLERANCE", "MAX_PER_LINK", "MOUNTING_CLEARANCE", "PAIR_SAMPLES", "TOLERANCE_MAX",
    "TOLERANCE_MIN", "TOOL_AXIS_MIN_OFFSET", "LinkFit", "LinkGeometry", "PairProposal", "Shape", "SphereFit",
    "SpheresError", "boundary_triangles", "chain_joints", "fit_link", "fit_robot", "mesh_shape", "mounting_plane",
    "propose_goal", "propose_pairs", "propose_tool_axis", "read_link_geometry", "spec_yaml", "table",
    "winding_number",
]
