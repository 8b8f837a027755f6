"""Where a robot's URDF comes from: fabgen's own models (:data:`ROBOTS_DIR`), example-robot-data's URDFs by
name (:func:`available_robots`) or a path (:func:`resolve_urdf`), and the folders its ``package://`` mesh paths
resolve against (:func:`package_dirs_for`)."""

from __future__ import annotations

import functools
import os
import re
from pathlib import Path

from .errors import RobotError

# Curated short names for example-robot-data URDFs (every URDF stem is accepted as well).
_ALIASES: dict[str, str] = {
    "panda": "panda_description/urdf/panda.urdf",
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
}


@functools.lru_cache(maxsize=1)
def example_robot_data_dir() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots`` (package:// paths resolve against it)."""
    import importlib.metadata as md

    try:
        dist = md.distribution("example-robot-data")
    except md.PackageNotFoundError:  # pragma: no cover - dependency of the package
        raise RobotError("example-robot-data is not installed; run `pip install example-robot-data`") from None
    for f in dist.files or ():
        if str(f).endswith("example-robot-data/package.xml"):
            return Path(dist.locate_file(f)).resolve().parent.parent
    raise RobotError("could not locate example-robot-data's robots folder in its installed files")


def _urdf_files(robots: Path) -> list[Path]:
    """Every URDF that example-robot-data ships: ``<package>/urdf/*.urdf`` and ``<package>/robots/*.urdf``."""
    return sorted([*robots.glob("*/urdf/*.urdf"), *robots.glob("*/robots/*.urdf")])


def _package_prefix(urdf: Path) -> str:
    """The package folder of an example-robot-data URDF without its ``_description``/``_data`` suffix."""
    return re.sub(r"_(description|data)$", "", urdf.parent.parent.name)


@functools.lru_cache(maxsize=1)
def available_robots() -> dict[str, Path]:
    """Every robot name that :func:`load_robot` accepts, mapped to its URDF path (aliases first).

    A URDF is named by its file stem; a stem that several packages ship (``anymal``) or that an alias takes
    (``ur3``) is prefixed with the package (``anymal_b_simple_anymal``, ``ur_ur3``), so every URDF has a name.
    """
    robots = example_robot_data_dir() / "example-robot-data" / "robots"
    out: dict[str, Path] = {}
    for alias, rel in _ALIASES.items():
        if (robots / rel).is_file():
            out[alias] = robots / rel
    files = _urdf_files(robots)
    stems = [urdf.stem for urdf in files]
    for urdf in files:
        if urdf in out.values():
            continue
        unique = stems.count(urdf.stem) == 1 and urdf.stem not in out
        out[urdf.stem if unique else f"{_package_prefix(urdf)}_{urdf.stem}"] = urdf
    return out

#: robot models fabgen ships: ``fabgen/robots/<name>/<name>.urdf`` (the KUKA LBR iiwa 7 R800, ``iiwa7``)
ROBOTS_DIR = Path(__file__).parents[1] / "robots"


@functools.lru_cache(maxsize=1)
def shipped_robots() -> dict[str, Path]:
    """The robot models fabgen ships (:data:`ROBOTS_DIR`), name -> URDF path; a name here is resolved before an
    example-robot-data name of the same spelling."""
    if not ROBOTS_DIR.is_dir():
        return {}
    return {d.name: d / f"{d.name}.urdf" for d in sorted(ROBOTS_DIR.iterdir()) if (d / f"{d.name}.urdf").is_file()}


def resolve_urdf(source: str | os.PathLike) -> Path:
    """A robot name (fabgen's own models, then example-robot-data's), URDF path or ``.xacro`` path (expanded,
    :mod:`fabgen.robot.xacro`) -> an existing URDF path; an unknown name lists the valid ones."""
    s = str(source)
    if s.endswith(".xacro"):   # a xacro description: its expanded URDF
        from .xacro import expand_xacro

        return expand_xacro(s)
    if s.endswith(".urdf") or os.sep in s or "/" in s:
        p = Path(s).expanduser()
        if not p.is_file():
            raise RobotError(f"URDF file {s!r} does not exist")
        return p.resolve()
    own = shipped_robots()
    if s in own:
        return own[s]
    robots = available_robots()
    if s not in robots:
        raise RobotError(f"unknown robot {s!r}; use a URDF path or one of: {', '.join([*own, *robots])} "
                         "(`fabgen robots` lists example-robot-data's)")
    return robots[s]


def package_dirs_for(urdf: Path) -> list[str]:
    """Folders that ``package://NAME/...`` mesh paths of ``urdf`` resolve against (for a URDF expanded from a
    ``.xacro`` file, :mod:`fabgen.robot.xacro`, the folders above that file)."""
    from .xacro import xacro_source

    dirs = [str(example_robot_data_dir())]
    for parent in list((xacro_source(urdf) or urdf).parents)[:4]:
        dirs.append(str(parent))
    return dirs
