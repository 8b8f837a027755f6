"""Robot front end: where a robot's URDF comes from, its checks, its model with symbolic forward kinematics,
and what ``fabgen robots`` says of it.

Modules, each importing only those before it: :mod:`.errors` (:class:`RobotError`), :mod:`.sources` (robot
names and URDF paths: fabgen's own models, example-robot-data's, ``package://`` folders), :mod:`.mesh_files`
(where a URDF mesh's file lies, the rule the sphere fitter and the scene share), :mod:`.urdf_check`
(a URDF file checked before Pinocchio reads it), :mod:`.model` (:class:`Robot`, :func:`load_robot`: the
Pinocchio model reduced to the actuated joints, optionally on a planar base, and its CasADi forward kinematics)
and :mod:`.summary` (:func:`describe_robot`: a URDF's group, an arm's chain and tool frames, a gripper's joints).
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports
from .errors import RobotError
from .mesh_files import MeshFileError, resolve_mesh
from .sources import (ROBOTS_DIR, available_robots, example_robot_data_dir, package_dirs_for, resolve_urdf,
                      shipped_robots)
from .summary import (MIN_ARM_JOINTS, ROBOT_GROUPS, TOOL_NAMES, RobotSummary, describe_robot, gripper_joints,
                      gripper_links, tool_rank)
from .urdf_check import MAX_URDF_BYTES, check_urdf, read_urdf_xml

__all__ = ["MAX_URDF_BYTES", "MIN_ARM_JOINTS", "ROBOTS_DIR", "ROBOT_GROUPS", "TOOL_NAMES", "UNBOUNDED_SAMPLING",
           "MeshFileError", "Robot", "RobotError", "RobotSummary", "available_robots", "check_urdf", "describe_robot",
           "example_robot_data_dir", "gripper_joints", "gripper_links", "load_robot", "package_dirs_for",
           "read_urdf_xml", "resolve_mesh", "resolve_urdf", "shipped_robots", "tool_rank"]

# the model (Pinocchio, CasADi) is imported when first used (fabgen._lazy): naming a robot's URDF, checking it or
# describing it does not need it
__getattr__, __dir__ = lazy_exports(__name__, globals(),
                                    {"UNBOUNDED_SAMPLING": "model", "Robot": "model", "load_robot": "model"})

if TYPE_CHECKING:
    from .model import UNBOUNDED_SAMPLING, Robot, load_robot
