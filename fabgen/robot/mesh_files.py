"""Where the file of a URDF ``<mesh filename="...">`` lies: the one rule that the sphere fitter
(:mod:`fabgen.spheres`) and the MuJoCo scene (:mod:`fabgen.sim.scene`) read meshes by.

* ``package://PATH``: ``D/PATH`` for the first folder ``D`` of the package folders that has it
  (:func:`fabgen.robot.package_dirs_for`: example-robot-data's ``share`` folder, then the URDF's four nearest
  parent folders);
* ``file://PATH`` and absolute paths: the path as it is;
* any other path: relative to the URDF's folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from .sources import package_dirs_for

_PACKAGE, _FILE = "package://", "file://"


class MeshFileError(ValueError):
    """A URDF mesh whose file does not exist; the message names the file, where it was looked for, and the fix."""


def resolve_mesh(filename: str, urdf: Path, package_dirs: Sequence[str] | None = None) -> Path:
    """The existing file of the mesh ``filename`` of ``urdf`` (module docstring).

    Args:
        filename: the ``<mesh>`` element's ``filename`` attribute.
        urdf: the URDF file it belongs to.
        package_dirs: the folders ``package://`` paths resolve against (default
            :func:`fabgen.robot.package_dirs_for` of ``urdf``).

    Raises:
        MeshFileError: an empty ``filename``, or no such file.
    """
    urdf = Path(urdf)
    if not filename:
        raise MeshFileError(f"a <mesh> of URDF {urdf} has no filename; give the mesh file's path relative to the "
                            "URDF's folder, or a package:// path")
    if filename.startswith(_PACKAGE):
        rest = filename[len(_PACKAGE):]
        dirs = list(package_dirs_for(urdf) if package_dirs is None else package_dirs)
        found = next((Path(d) / rest for d in dirs if (Path(d) / rest).is_file()), None)
        if found is None:
            raise MeshFileError(f"mesh file {filename} of URDF {urdf} is under none of the package folders "
                                f"{', '.join(dirs)}; put it at {rest} under one of them, or give its path relative "
                                "to the URDF's folder")
        return found
    path = Path(filename[len(_FILE):] if filename.startswith(_FILE) else filename)
    path = path if path.is_absolute() else urdf.parent / path
    if not path.is_file():
        raise MeshFileError(f"mesh file {path} (filename \"{filename}\" of URDF {urdf}) does not exist; put the file "
                            "there, or fix the filename (a relative path resolves against the URDF's folder)")
    return path
