"""A ``.xacro`` robot description expanded to its URDF, with the ``xacro`` package (ROS's macro language for
XML; pure Python on PyPI), before Pinocchio loads it.

:func:`expand_xacro` writes the expanded URDF into fabgen's cache folder (:mod:`fabgen.cache`), one folder per
digest of the file's bytes and its arguments, and returns its path; an unchanged file is expanded once. The
folder also holds ``source`` (the ``.xacro`` file's path), so that ``package://`` mesh paths resolve against the
source's folders as they would for a URDF beside it (:func:`fabgen.robot.sources.package_dirs_for`).

``$(find PKG)`` resolves to a folder named ``PKG`` (a ROS package) among the folders above the file and
example-robot-data's robots (ROS's package index is not needed); ``$(arg NAME)`` takes the file's
``<xacro:arg>`` defaults. xacro evaluates the ``${...}`` expressions of the description with its own
restricted evaluator (the format needs one); the file is bounded to :data:`MAX_XACRO_BYTES`. A file that xacro
cannot expand is a :class:`~fabgen.robot.errors.RobotError` naming it and xacro's reason.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path
from typing import Iterator

from ..cache import cache_dir
from .errors import RobotError

#: the largest .xacro file expanded [bytes]
MAX_XACRO_BYTES = 5_000_000
#: how many folders above the file ``$(find PKG)`` looks in
FIND_DEPTH = 4


def _package_roots(path: Path) -> list[Path]:
    from .sources import example_robot_data_dir

    return [*list(path.parents)[:FIND_DEPTH], example_robot_data_dir() / "example-robot-data" / "robots"]


@contextlib.contextmanager
def _find_without_ros(path: Path) -> Iterator[None]:
    """xacro's ``$(find PKG)`` answered from :func:`_package_roots` for the time of one expansion."""
    from xacro import substitution_args

    def find(package: str) -> str:
        for root in _package_roots(path):
            if (root / package).is_dir():
                return str(root / package)
            if root.name == package:
                return str(root)
        raise RobotError(f"{path}: $(find {package}): no folder {package!r} above the file or among "
                         "example-robot-data's robots; place the package beside the description's package")

    saved = substitution_args._eval_find
    substitution_args._eval_find = find
    try:
        yield
    finally:
        substitution_args._eval_find = saved


def expand_xacro(source: str | os.PathLike) -> Path:
    """The URDF that ``source`` (a ``.xacro`` file) expands to, in the cache (module docstring)."""
    path = Path(source).expanduser().resolve()
    if not path.is_file():
        raise RobotError(f"xacro file {str(source)!r} does not exist")
    size = path.stat().st_size
    if size > MAX_XACRO_BYTES:
        raise RobotError(f"{path}: {size} bytes, more than {MAX_XACRO_BYTES}; is it a robot description?")
    digest = hashlib.sha256(path.read_bytes() + str(path).encode()).hexdigest()[:16]
    folder = cache_dir() / "xacro" / digest
    urdf = folder / (path.name.removesuffix(".xacro").removesuffix(".urdf") + ".urdf")
    if urdf.is_file():
        return urdf
    import xacro

    try:
        with _find_without_ros(path):
            text = xacro.process_file(str(path)).toprettyxml(indent="  ")
    except RobotError:
        raise
    except Exception as e:   # xacro raises XacroException, XML errors, NameError, ... with a message
        raise RobotError(f"{path}: xacro could not expand it: {type(e).__name__}: {e}") from None
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "source").write_text(str(path) + "\n")
    tmp = urdf.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(text)
    tmp.replace(urdf)   # atomic: a concurrent expansion writes the same text
    return urdf


def xacro_source(urdf: Path) -> Path | None:
    """The ``.xacro`` file that the cached URDF ``urdf`` was expanded from, or None for any other URDF."""
    marker = urdf.parent / "source"
    if urdf.parent.parent == cache_dir() / "xacro" and marker.is_file():
        return Path(marker.read_text().strip())
    return None
