"""URDF checking: a URDF file read and checked before Pinocchio parses it (:func:`check_urdf`), so that its
errors name the file, the element and the fix."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from .errors import RobotError

#: the largest URDF file that is read [bytes] (example-robot-data's largest is a few hundred KiB)
MAX_URDF_BYTES = 32 * 1024 * 1024
#: URDF joint types and whether they need a ``<limit>`` element (the URDF specification's rule)
_URDF_JOINT_TYPES = {"revolute": True, "prismatic": True, "continuous": False, "fixed": False,
                     "floating": False, "planar": False}


def _number_attribute(el: ET.Element, key: str, where: str, urdf: Path) -> float | None:
    """Attribute ``key`` of ``el`` checked to be a finite number (``None`` when absent)."""
    raw = el.get(key)
    if raw is None:
        return None
    try:
        v = float(raw)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise RobotError(f"URDF {urdf}: {where}: <{el.tag} {key}=\"{raw}\"> must be a finite number")
    return v


def _vector_attribute(el: ET.Element | None, key: str, where: str, urdf: Path) -> list[float] | None:
    """Attribute ``key`` of ``el`` checked to be three finite numbers (``None`` when absent)."""
    raw = None if el is None else el.get(key)
    if raw is None:
        return None
    try:
        values = [float(v) for v in raw.split()]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise RobotError(f"URDF {urdf}: {where}: <{el.tag} {key}=\"{raw}\"> must be three finite numbers")
    return values


def read_urdf_xml(urdf: Path) -> ET.Element:
    """The ``<robot>`` element of a URDF file of bounded size, without DTD."""
    size = urdf.stat().st_size
    if size > MAX_URDF_BYTES:
        raise RobotError(f"URDF {urdf}: {size} bytes, more than the {MAX_URDF_BYTES} a robot file may have")
    text = urdf.read_bytes()
    if not text.strip():
        raise RobotError(f"URDF {urdf}: the file is empty; a URDF is an XML <robot> with links and joints")
    if b"<!DOCTYPE" in text or b"<!ENTITY" in text:
        raise RobotError(f"URDF {urdf}: a DOCTYPE or ENTITY declaration is not accepted in a URDF; remove it")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise RobotError(f"URDF {urdf}: not well-formed XML ({e}); is the file truncated?") from None
    if root.tag != "robot":
        raise RobotError(f"URDF {urdf}: the root element is <{root.tag}>, a URDF's is <robot>")
    return root


def _check_link(link: ET.Element, where: str, urdf: Path) -> None:
    """The numbers of a link that Pinocchio's parser would otherwise skip (it loads the link with mass 0):
    origins of its inertial, visual and collision elements, mass (finite, >= 0) and inertia (finite)."""
    for el in link:
        if el.tag in ("inertial", "visual", "collision"):
            _vector_attribute(el.find("origin"), "xyz", f"{where} <{el.tag}>", urdf)
            _vector_attribute(el.find("origin"), "rpy", f"{where} <{el.tag}>", urdf)
    mass = link.find("inertial/mass")
    if mass is not None:
        m = _number_attribute(mass, "value", f"{where} <inertial>", urdf)
        if m is None or m < 0:
            raise RobotError(f"URDF {urdf}: {where} <inertial>: <mass value> must be a number >= 0, got "
                             f"{mass.get('value')!r}")
    inertia = link.find("inertial/inertia")
    if inertia is not None:
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            _number_attribute(inertia, key, f"{where} <inertial>", urdf)


def _check_joint(joint: ET.Element, where: str, links: list[str], urdf: Path) -> tuple[str, str]:
    """Type, parent and child links, origin, axis and limits of a joint; returns (parent, child)."""
    kind = joint.get("type")
    if kind not in _URDF_JOINT_TYPES:
        raise RobotError(f"URDF {urdf}: {where}: type {kind!r} is not a URDF joint type; use one of "
                         f"{', '.join(_URDF_JOINT_TYPES)}")
    ends = []
    for role in ("parent", "child"):
        el = joint.find(role)
        link = None if el is None else el.get("link")
        if link is None:
            raise RobotError(f"URDF {urdf}: {where}: missing <{role} link=\"...\"/>")
        if link not in links:
            raise RobotError(f"URDF {urdf}: {where}: {role} link {link!r} is not a <link> of the file; "
                             f"links: {', '.join(links)}")
        ends.append(link)
    _vector_attribute(joint.find("origin"), "xyz", where, urdf)
    _vector_attribute(joint.find("origin"), "rpy", where, urdf)
    axis = _vector_attribute(joint.find("axis"), "xyz", where, urdf)
    if axis is not None and kind in ("revolute", "continuous", "prismatic") and not any(axis):
        raise RobotError(f"URDF {urdf}: {where}: <axis xyz=\"{joint.find('axis').get('xyz')}\"> is not a "
                         "direction; give a non-zero axis")
    if _URDF_JOINT_TYPES[kind]:
        limit = joint.find("limit")
        if limit is None:
            raise RobotError(f"URDF {urdf}: {where} ({kind}) has no <limit>; add <limit lower=\"..\" "
                             "upper=\"..\" effort=\"..\" velocity=\"..\"/> (or make it continuous)")
        for key in ("effort", "velocity"):
            if _number_attribute(limit, key, where, urdf) is None:
                raise RobotError(f"URDF {urdf}: {where}: <limit> has no {key} attribute (the URDF needs it)")
        lower = _number_attribute(limit, "lower", where, urdf)
        upper = _number_attribute(limit, "upper", where, urdf)
        lower = 0.0 if lower is None else lower   # the URDF default of both is 0
        upper = 0.0 if upper is None else upper
        if lower > upper:
            raise RobotError(f"URDF {urdf}: {where}: lower limit {lower:g} > upper limit {upper:g}; swap them")
    return ends[0], ends[1]


def _check_tree(links: list[str], edges: list[tuple[str, str, str]], urdf: Path) -> None:
    """One root link, at most one parent joint per link, every link reached from the root.

    ``edges``: (joint, parent link, child link).
    """
    parent_joint: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint, parent, child in edges:
        if child in parent_joint:
            raise RobotError(f"URDF {urdf}: link {child!r} is the child of two joints, {parent_joint[child]!r} and "
                             f"{joint!r}; a URDF is a tree, every link has at most one parent joint")
        parent_joint[child] = joint
        children.setdefault(parent, []).append(child)
    roots = [link for link in links if link not in parent_joint]
    if len(roots) != 1:
        found = f"{len(roots)} root links ({', '.join(roots)})" if roots else "no root link (the joints form a cycle)"
        raise RobotError(f"URDF {urdf}: {found}; a URDF is one tree, with one link that is no joint's child")
    reached, todo = set(roots), list(roots)
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    if len(reached) != len(links):
        cut = [link for link in links if link not in reached]
        raise RobotError(f"URDF {urdf}: links {', '.join(cut)} are not connected to the root link {roots[0]} "
                         "(their joints form a cycle); a URDF is one tree")


def check_urdf(urdf: Path) -> None:
    """Check a URDF file before Pinocchio reads it, so that errors say what is wrong (Pinocchio's own say
    only that the file "does not contain a valid URDF model", and it loads some broken links with mass 0).

    Checked: size (at most :data:`MAX_URDF_BYTES`), well-formed XML without a DTD, a ``<robot>`` root with at
    least one named ``<link>``, unique link names and joint names, link masses, inertias and origins (finite
    numbers), every joint's name, type, parent and child links (links of the file), origin and axis (three
    finite numbers, a non-zero axis), the ``<limit>`` of revolute and prismatic joints (present, with ``effort`` and
    ``velocity``, finite numbers, ``lower <= upper``), and the tree: one root link, at most one parent joint
    per link, every link connected to the root.

    Raises:
        RobotError: naming the file, the element and the fix.
    """
    root = read_urdf_xml(urdf)
    links: list[str] = []
    for i, link in enumerate(root.findall("link")):
        name = link.get("name")
        if not name:
            raise RobotError(f"URDF {urdf}: <link> number {i + 1} has no name attribute")
        if name in links:
            raise RobotError(f"URDF {urdf}: link {name!r} is defined twice")
        _check_link(link, f"link {name!r}", urdf)
        links.append(name)
    if not links:
        raise RobotError(f"URDF {urdf}: no <link> element; a robot needs at least one link")
    edges = []
    for i, joint in enumerate(root.findall("joint")):
        name = joint.get("name")
        if not name:
            raise RobotError(f"URDF {urdf}: <joint> number {i + 1} has no name attribute")
        if any(name == e[0] for e in edges):
            raise RobotError(f"URDF {urdf}: joint {name!r} is defined twice; give every joint its own name")
        edges.append((name, *_check_joint(joint, f"joint {name!r}", links, urdf)))
    _check_tree(links, edges, urdf)

