"""The URDF's collision meshes for the MuJoCo scene (:mod:`fabgen.sim.scene`): which of them can be used, and each
one as a MuJoCo mesh.

* Every collision mesh's file is found by :func:`fabgen.robot.resolve_mesh` (the rule the sphere fitter reads
  meshes by) and read by coal (any format it reads through assimp: STL, OBJ, COLLADA .dae, ...). A mesh whose file
  is missing, that coal cannot read, or that has no triangles is left out of the geometry, as an
  :class:`UnusableMesh` (its link gets the spec's collision spheres instead, :mod:`fabgen.sim.scene`); every other
  mesh path is made absolute (:func:`usable_collision_urdf`). The meshes are read one by one only when Pinocchio
  cannot read the geometry with all of them (coal's loader, called from Python, reads a file again each time).
* A binary STL, OBJ or MSH file goes to MuJoCo's own loader (with the URDF's mesh scale); any other mesh (Kinova's
  .dae, an ASCII STL) is converted at build time: the vertices and triangles of coal's mesh, which already has the
  scale applied, become a MuJoCo user mesh (``uservert``, ``userface``) (:func:`add_mesh`).
* Meshes are read once per process (coal's cached loader, :data:`MESH_LOADER`), and converted once per process.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import coal
import mujoco
import numpy as np

from ..robot import MeshFileError, resolve_mesh

#: the mesh files MuJoCo's own loader reads (an STL only when binary: :func:`mujoco_reads`)
_MUJOCO_MESH_SUFFIXES = (".stl", ".obj", ".msh")
#: coal's mesh loader that keeps what it read (keyed by file and scale, read again when the file changes), so the
#: scenes of one robot (one per scenario seed in a tuning objective) read its meshes once
MESH_LOADER = coal.CachedMeshLoader()
#: (file, scale, modification time, size) -> (vertices, triangles) of the meshes converted for MuJoCo, so that
#: each is converted once per process (the triangles are read one call per triangle)
_USER_MESHES: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


@dataclass(frozen=True)
class UnusableMesh:
    """A collision mesh of the URDF that the scene cannot use.

    Attributes:
        link: the URDF link it belongs to.
        file: the mesh's file name as the URDF gives it, or the file it resolved to.
        reason: why (``not found``, ``cannot be read (...)``, ``has no triangles``).
    """

    link: str
    file: str
    reason: str


def usable_collision_urdf(urdf: Path, package_dirs: Sequence[str], *,
                          read: bool = False) -> tuple[str, list[UnusableMesh]]:
    """The URDF's text with every collision mesh's path made absolute (:func:`fabgen.robot.resolve_mesh`
    against ``package_dirs``) and without the ``<collision>`` elements whose mesh is missing (``read``: or that coal
    cannot read, or that has no triangles, each mesh read to find out); and the meshes left out, in URDF order."""
    root = ET.parse(urdf).getroot()
    unusable: list[UnusableMesh] = []
    for link in root.iter("link"):
        for collision in link.findall("collision"):
            mesh = collision.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            try:
                path = resolve_mesh(filename, urdf, package_dirs)
            except MeshFileError:
                unusable.append(UnusableMesh(link.get("name", ""), filename, "not found"))
                link.remove(collision)
                continue
            reason = _unreadable(path, mesh.get("scale", "1 1 1")) if read else None
            if reason is None:
                mesh.set("filename", str(path))
            else:
                unusable.append(UnusableMesh(link.get("name", ""), str(path), reason))
                link.remove(collision)
    return ET.tostring(root, encoding="unicode"), unusable


def _unreadable(path: Path, scale: str) -> str | None:
    """Why coal cannot use the mesh file ``path`` at the URDF's ``scale`` attribute (``None``: it can)."""
    try:
        values = [float(v) for v in scale.split()]
        bvh = MESH_LOADER.load(str(path), np.array(values * 3 if len(values) == 1 else values))
    except Exception as e:   # a bad scale, or one of the errors coal's loader raises for a bad file
        return f"cannot be read ({str(e).strip().splitlines()[-1] or type(e).__name__})"
    return None if bvh.num_tris > 0 else "has no triangles"


def mujoco_reads(path: Path) -> bool:
    """Whether MuJoCo's own loader reads the mesh file: an OBJ, an MSH, or a binary STL (whose size is
    ``84 + 50 n`` bytes for the ``n`` triangles its header counts; MuJoCo reads no ASCII STL)."""
    suffix = path.suffix.lower()
    if suffix != ".stl":
        return suffix in _MUJOCO_MESH_SUFFIXES
    with open(path, "rb") as f:
        header = f.read(84)
    return len(header) == 84 and path.stat().st_size == 84 + 50 * int.from_bytes(header[80:], "little")


def _mesh_arrays(bvh, path: Path, scale: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float, triangles (m, 3) int32) of coal's mesh ``bvh`` of ``path`` at ``scale``."""
    stat = path.stat()
    key = (str(path), scale, stat.st_mtime_ns, stat.st_size)
    if key not in _USER_MESHES:
        index = bvh.tri_indices
        faces = np.fromiter((v for i in range(bvh.num_tris) for t in (index(i),) for v in (t[0], t[1], t[2])),
                            dtype=np.int32, count=3 * bvh.num_tris)
        _USER_MESHES[key] = np.array(bvh.vertices(), dtype=float), faces.reshape(-1, 3)
    return _USER_MESHES[key]


def add_mesh(mj: mujoco.MjSpec, obj, meshes: dict[str, str]) -> str:
    """The name of the MuJoCo mesh of the Pinocchio mesh geometry ``obj`` (module docstring), added to ``mj`` the
    first time its file and scale are seen (``meshes``: ``file|scale`` -> mesh name, one per scene)."""
    path = Path(obj.meshPath)
    scale = tuple(float(s) for s in obj.meshScale)
    key = f"{path}|{scale}"
    if key not in meshes:
        meshes[key] = f"mesh{len(meshes)}"
        if mujoco_reads(path):
            mj.add_mesh(name=meshes[key], file=str(path), scale=list(scale))
        else:   # coal's mesh, its vertices already scaled
            vertices, faces = _mesh_arrays(obj.geometry, path, scale)
            mj.add_mesh(name=meshes[key], uservert=vertices.ravel(), userface=faces.ravel())
    return meshes[key]
