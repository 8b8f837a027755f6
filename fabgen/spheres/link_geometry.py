"""A link's collision geometry read from its URDF, as :class:`~fabgen.spheres.shapes.Shape` objects in the
link frame.

Geometry that cannot be read (a mesh file that is missing, or in a format coal cannot read) falls back to the
link's ``<visual>`` shapes, then to the box with the link's mass and inertia, each with a warning naming the link.
Mesh files are found by :func:`fabgen.robot.resolve_mesh`, the rule the simulator's scene reads them by too.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import coal
import numpy as np
import pinocchio as pin

from ..robot import MeshFileError, resolve_mesh
from ..robot import read_urdf_xml
from .shapes import Shape, mesh_shape


class _Unreadable(Exception):
    """A URDF geometry element that cannot be turned into a :class:`Shape` (the message says why)."""


@dataclass
class LinkGeometry:
    """The shapes of one link and where they came from: ``collision``, ``visual`` (the collision geometry
    could not be read) or ``inertia box`` (neither could)."""

    link: str
    shapes: list[Shape]
    source: str


def _floats(raw: str | None, n: int, what: str, default: Sequence[float], *, uniform: bool = False) -> list[float]:
    """The ``n`` finite numbers of an attribute (``default`` when absent; ``uniform``: one number stands for all)."""
    if raw is None:
        return list(default)
    try:
        values = [float(v) for v in raw.split()]
    except ValueError:
        values = []
    if uniform and len(values) == 1:
        values *= n
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise _Unreadable(f"{what}=\"{raw}\" is not {n} finite numbers")
    return values


def _shape(element: ET.Element, urdf: Path) -> Shape:
    """The :class:`Shape` of a ``<collision>`` or ``<visual>`` element."""
    origin = element.find("origin")
    xyz = _floats(None if origin is None else origin.get("xyz"), 3, "xyz", (0, 0, 0))
    rpy = _floats(None if origin is None else origin.get("rpy"), 3, "rpy", (0, 0, 0))
    R, t = pin.rpy.rpyToMatrix(*rpy), np.array(xyz)
    geometry = element.find("geometry")
    g = None if geometry is None else next(iter(geometry), None)
    if g is None:
        raise _Unreadable("no <geometry> shape")

    def positive(key: str) -> float:
        v = _floats(g.get(key), 1, key, ())[0] if g.get(key) is not None else None
        if v is None or not v > 0:
            raise _Unreadable(f"<{g.tag}> needs a positive {key}, got {g.get(key)!r}")
        return v

    if g.tag == "box":
        size = _floats(g.get("size"), 3, "size", ())
        if min(size) <= 0:
            raise _Unreadable(f"<box size=\"{g.get('size')}\"> needs three positive sides")
        return Shape("box", R, t, tuple(0.5 * s for s in size))
    if g.tag == "sphere":
        return Shape("sphere", R, t, (positive("radius"),))
    if g.tag in ("cylinder", "capsule"):
        return Shape(g.tag, R, t, (positive("radius"), 0.5 * positive("length")))
    if g.tag == "mesh":
        try:
            path = resolve_mesh(g.get("filename") or "", urdf)
        except MeshFileError as e:
            raise _Unreadable(str(e)) from None
        scale = _floats(g.get("scale"), 3, "scale", (1, 1, 1), uniform=True)
        try:
            bvh = coal.MeshLoader().load(str(path), np.array(scale, dtype=float))
        except Exception as e:   # coal's loader raises several kinds of errors for a file it cannot read
            raise _Unreadable(f"mesh file {path} cannot be read ({str(e).strip() or type(e).__name__})") from None
        if bvh.num_tris == 0:
            raise _Unreadable(f"mesh file {path} has no triangles")
        shape = mesh_shape(bvh, R, t)
        if not shape.area > 0:
            raise _Unreadable(f"mesh file {path} has no area (its triangles are degenerate)")
        return shape
    raise _Unreadable(f"geometry <{g.tag}> is not a box, cylinder, sphere, capsule or mesh")


def _inertia_box(link: ET.Element) -> Shape | None:
    """The uniform box with the link's mass and inertia (sides from the principal moments: for a box of sides
    a, b, c, ``I_1 = m (b^2 + c^2) / 12``, so ``a^2 = 6 (I_2 + I_3 - I_1) / m``), or ``None`` without them."""
    mass, inertia = link.find("inertial/mass"), link.find("inertial/inertia")
    if mass is None or inertia is None:
        return None
    try:
        m = float(mass.get("value", "0"))
        i = {k: float(inertia.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    except ValueError:
        return None
    if not m > 0:
        return None
    I = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])
    moments, axes = np.linalg.eigh(I)
    sides2 = 6.0 * (moments.sum() - 2.0 * moments) / m
    if not np.all(np.isfinite(sides2)) or sides2.max() <= 0:
        return None
    half = 0.5 * np.sqrt(np.maximum(sides2, (0.01 * math.sqrt(sides2.max())) ** 2))
    origin = link.find("inertial/origin")
    xyz = _floats(None if origin is None else origin.get("xyz"), 3, "xyz", (0, 0, 0))
    rpy = _floats(None if origin is None else origin.get("rpy"), 3, "rpy", (0, 0, 0))
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1
    return Shape("box", pin.rpy.rpyToMatrix(*rpy) @ axes, np.array(xyz), tuple(half))


def read_link_geometry(urdf: Path, links: Sequence[str], required: Sequence[str] = (),
                       warn: Callable[[str], None] = lambda message: None) -> dict[str, LinkGeometry]:
    """The collision geometry of ``links`` (link frame), with the fallbacks of the module docstring.

    A link without ``<collision>`` elements is left out, unless it is ``required`` (then its visual shapes or its
    inertia box are used, with a warning). Each fallback is reported through ``warn`` with the link's name.
    """
    root = read_urdf_xml(urdf)
    elements = {el.get("name"): el for el in root.findall("link")}
    out: dict[str, LinkGeometry] = {}
    for link in links:
        el = elements.get(link)
        if el is None:
            continue
        collisions = el.findall("collision")
        if not collisions and link not in required:
            continue
        shapes, problems = [], []
        for c in collisions:
            try:
                shapes.append(_shape(c, urdf))
            except _Unreadable as e:
                problems.append(str(e))
        if shapes and not problems:
            out[link] = LinkGeometry(link, shapes, "collision")
            continue
        why = "; ".join(problems) if problems else "it has no <collision> element"
        visual, visual_problems = [], []
        for v in el.findall("visual"):
            try:
                visual.append(_shape(v, urdf))
            except _Unreadable as e:
                visual_problems.append(str(e))
        if visual and not visual_problems:
            warn(f"link {link}: its collision geometry cannot be used ({why}); its visual geometry is fitted instead")
            out[link] = LinkGeometry(link, visual, "visual")
        elif shapes:
            warn(f"link {link}: part of its collision geometry cannot be used ({why}); the rest is fitted")
            out[link] = LinkGeometry(link, shapes, "part of collision")
        else:
            box = _inertia_box(el)
            if box is None:
                warn(f"link {link}: neither its collision nor its visual geometry can be used ({why}) and it has no "
                     "mass and inertia to size a box: no spheres; place them by hand")
                continue
            warn(f"link {link}: neither its collision nor its visual geometry can be used ({why}); the box with its "
                 f"mass and inertia ({' x '.join(f'{2 * h:.3f}' for h in box.size)} m) is fitted instead")
            out[link] = LinkGeometry(link, [box], "inertia box")
    return out
