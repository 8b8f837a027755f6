"""The bridge's logic without ROS: what a robot reported in, one safe command out (:class:`BridgeCore`).

The node (:mod:`fabgen.ros.node`) turns messages into calls of this class and its answers into messages, so
that every rule below is testable in one process and holds the same on a robot:

* **State.** ``q`` and the planner's velocities ``u`` come from the latest joint state (by joint name, any
  order, other joints ignored) and, on a mobile base, the latest odometry (:meth:`BaseType.from_odometry`).
  A joint state that lacks a planner joint, has no velocities, or holds NaN or infinity is refused (it does not
  replace the last good one) with a message naming what is wrong.
* **Goal.** A goal pose gives the goal link's position and, for a planner with an orientation goal, the tool axis
  ``R axis`` (the spec's axis turned by the pose); a goal point gives the position only (the axis stays, the
  current one at start). The goal's velocity and acceleration are backward differences of its last stamped
  positions while they come as a stream (:class:`_Track`; ``world_velocity: difference``), or zero.
* **World.** Markers are kept by ``(ns, id)`` as RViz keeps them (ADD/MODIFY replaces, DELETE removes, DELETEALL
  clears, a non-zero ``lifetime`` expires) and read into the planner's world kinds by :func:`marker_kind`; a
  moving slot's velocity and acceleration are differences of its stamped positions as for the goal. When a kind
  has more markers than the planner's slots, the slots go to those nearest the goal link (then the base).
* **Command.** :meth:`BridgeCore.plan` returns the planner's acceleration, the next period's velocity
  ``qdot + h qddot`` clipped to the velocity limits by the library's ``velocity_command``, and for a mobile base
  its twist; or a **stop**: a zero velocity (an acceleration that brakes to it within ``h``, clipped to the
  planner's acceleration bound), with the reason. The robot stops when there is no joint state or it is older
  than ``state_timeout`` (the odometry too, on a mobile base), when there is no goal, when ``world_timeout`` > 0
  and the world is older, and when the planner returns an error status (anything but success and contact:
  contact is planned through, as in the simulator, and reported). No command holds NaN or infinity: one that
  would is a stop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, NamedTuple

import numpy as np

from ..bases import base_type
from ..runtime import Planner, Status
from ..world import SCENE_KINDS, WorldKind, by_port

#: marker actions of visualization_msgs/Marker
ADD, DELETE, DELETEALL = 0, 2, 3
#: the joint states' intervals whose median is the measured command horizon
INTERVALS = 9


class MarkerIn(NamedTuple):
    """One marker as the bridge reads it (the fields of ``visualization_msgs/Marker`` it uses)."""

    ns: str
    id: int
    action: int
    type: int
    position: np.ndarray   # (3,)
    rotation: np.ndarray   # (3, 3) of the pose's quaternion
    scale: np.ndarray      # (3,)
    frame: str
    stamp: float           # [s]
    lifetime: float        # [s], 0: forever


def marker_kind(marker_type: int, ns: str, kinds: tuple[WorldKind, ...] = SCENE_KINDS) -> WorldKind | None:
    """The world kind a marker is read as: the kind named by its ``ns`` whose marker type it has, else the kind of
    its type that is not read by namespace only (SPHERE: sphere, CUBE: box, CYLINDER: capsule); None: none."""
    for k in kinds:
        if k.marker_type == marker_type and k.name == ns:
            return k
    for k in kinds:
        if k.marker_type == marker_type and not k.marker_by_namespace:
            return k
    return None


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The rotation (3, 3) of a quaternion (normalized here); ValueError for a zero or non-finite one."""
    q = np.array([w, x, y, z], dtype=float)
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError(f"orientation (x, y, z, w) = {x, y, z, w}: not a rotation (zero or non-finite)")
    w, x, y, z = q / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
    v = np.zeros(3)
    v[i] = 0.25 * s
    v[j] = (R[j, i] + R[i, j]) / s
    v[k] = (R[k, i] + R[i, k]) / s
    return (float(v[0]), float(v[1]), float(v[2]), float((R[k, j] - R[j, k]) / s))


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) that turns the direction of ``a`` onto that of ``b`` (both non-zero)."""
    a = np.asarray(a, dtype=float) / np.linalg.norm(a)
    b = np.asarray(b, dtype=float) / np.linalg.norm(b)
    v, c = np.cross(a, b), float(a @ b)
    if c < -1.0 + 1e-12:   # opposite: a half turn about any axis normal to a
        n = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        n /= np.linalg.norm(n)
        return 2.0 * np.outer(n, n) - np.eye(3)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


#: stamps further apart than this [s] are no stream of one moving thing: a goal or an obstacle moved at once
TRACK_GAP_S = 0.5
#: a difference faster than this [m/s] is a jump (a new goal, an obstacle put elsewhere), not a motion
TRACK_MAX_SPEED = 2.0


class _Track:
    """The last three stamped positions of a moving thing: its velocity and acceleration by backward differences
    (:func:`fabgen.sim.observation.position_estimates` with the stamps' own intervals).

    A thing is at rest (zero velocity and acceleration) unless its positions come as a stream: two samples whose
    stamps are at most :data:`TRACK_GAP_S` apart, the last one not older (by its arrival) than twice the interval
    between the last two arrivals, and a difference no faster than :data:`TRACK_MAX_SPEED`. A goal sent once,
    then another one, is two goals at rest, not a goal moving from one to the other; a stream that stops is a
    thing that stopped.
    """

    def __init__(self) -> None:
        self.samples: list[tuple[float, np.ndarray, float]] = []   # (stamp, position, arrival)

    def add(self, t: float, p: np.ndarray, arrival: float) -> None:
        if self.samples and t <= self.samples[-1][0]:   # a repeat (or an older stamp): the position only
            self.samples[-1] = (self.samples[-1][0], p, arrival)
            return
        self.samples = (self.samples + [(t, p, arrival)])[-3:]

    def motion(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        s = self.samples
        v, a = np.zeros(3), np.zeros(3)
        if len(s) < 2 or s[-1][0] - s[-2][0] > TRACK_GAP_S:
            return v, a
        if now - s[-1][2] > max(2.0 * (s[-1][2] - s[-2][2]), 1e-3):
            return v, a
        v = (s[-1][1] - s[-2][1]) / (s[-1][0] - s[-2][0])
        if np.linalg.norm(v) > TRACK_MAX_SPEED:
            return np.zeros(3), a
        if len(s) >= 3 and s[-2][0] - s[-3][0] <= TRACK_GAP_S:
            v_before = (s[-2][1] - s[-3][1]) / (s[-2][0] - s[-3][0])
            if np.linalg.norm(v_before) <= TRACK_MAX_SPEED:
                a = (v - v_before) / (0.5 * (s[-1][0] - s[-3][0]))
        return v, a


@dataclass
class Plan:
    """One answer of :meth:`BridgeCore.plan`.

    Attributes:
        stop: why the robot is stopped (None: it moves by the plan).
        status: the planner's status (0: success; ``Status.CONTACT``: planned through contact), None when it
            did not run.
        qddot: (n_velocity,) the acceleration to publish (the planner's, or the braking one of a stop).
        velocity: (n_velocity,) the velocity command of the next ``horizon`` seconds (zero on a stop).
        twist: (3,) the base's velocity in its own frame (vx, vy, wz), None for a fixed base.
        q: (dof,) the state planned from (None before the first joint state).
        horizon: h [s] of the command.
        goal_distance: the goal link's distance to the goal [m] (None without a goal or a state).
        new_goal: the first command toward a goal that differs from the last one planned to.
        stamp: the stamp of the joint state planned from.
    """

    stop: str | None
    status: int | None
    qddot: np.ndarray
    velocity: np.ndarray
    twist: np.ndarray | None
    q: np.ndarray | None
    horizon: float
    goal_distance: float | None = None
    new_goal: bool = False
    stamp: float | None = None

    @property
    def text(self) -> str:
        """The status line: ``ok``, ``contact`` or ``stopped: <why>``."""
        if self.stop is not None:
            return f"stopped: {self.stop}"
        return "contact" if self.status == Status.CONTACT else "ok"


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


@dataclass
class _World:
    markers: dict[tuple[str, int], MarkerIn] = field(default_factory=dict)
    kinds: dict[tuple[str, int], WorldKind] = field(default_factory=dict)
    tracks: dict[tuple[str, int], _Track] = field(default_factory=dict)
    last: float | None = None     # the arrival of the last obstacle array (the node's clock)
    version: int = 0              # changes with every change of the markers
    expiring: bool = False        # a marker has a lifetime
    cache: tuple[int, dict[str, np.ndarray]] | None = None   # the rows of a version


class BridgeCore:
    """The state a robot reported and the planner's command for it (module docstring).

    Args:
        planner: the compiled planner.
        settings: the bridge's settings (:func:`fabgen.ros.parameters.check_settings`).
    """

    def __init__(self, planner: Planner, settings: Mapping[str, Any]) -> None:
        self.planner = planner
        self.settings = dict(settings)
        m = planner.manifest
        self.joint_names: list[str] = [j["name"] for j in m["joints"]]
        self.base = base_type(planner.base)
        self.n_base = 3 if self.base.mobile else 0
        #: the arm's joints: what a joint state must carry (a mobile base's come from odometry)
        self.arm_joints = self.joint_names[self.n_base:]
        self.offset = float((m.get("base") or {}).get("reference_offset") or 0.0)
        self.dof, self.n_velocity = planner.dof, planner.n_velocity
        self.q = np.zeros(self.dof)
        self.u = np.zeros(self.n_velocity)
        self.arm_time: float | None = None    # the last joint state's arrival
        self.arm_stamp: float | None = None   # and its stamp
        self.base_time: float | None = None
        #: the median of the last INTERVALS intervals between joint states' stamps (a dropped state or a late one
        #: does not make the horizon jump)
        self.state_interval: float | None = None
        self.intervals: list[float] = []
        self.goal: np.ndarray | None = None
        self.goal_serial = 0       # goals taken that differ from the one before
        self.planned_serial = 0    # the goal of the last command that was not a stop
        self.goal_track = _Track()
        self.world = _World()
        self._order: dict[tuple[str, ...], np.ndarray] = {}
        #: the bound of the planner's output (a number, or one per entry of qddot on a mobile base)
        self.max_acceleration = np.asarray(m["output_bound"]["max_acceleration"], dtype=float)
        self._fk_axis = planner.goal_size == 6

    # ---- inputs -----------------------------------------------------------------------------------------
    def joint_state(self, names: list[str], position, velocity, t: float, stamp: float | None = None) -> None:
        """Take a joint state that arrived at ``t`` [s] (staleness counts from there), stamped ``stamp`` (the
        interval between two stamps is the command's horizon by default; None: ``t``). ValueError (the state is
        not taken) when it lacks a planner joint, has no or too few velocities, or holds a non-finite value of a
        planner joint."""
        key = tuple(names)
        idx = self._order.get(key)
        if idx is None:
            where = {n: i for i, n in enumerate(names)}
            missing = [n for n in self.arm_joints if n not in where]
            if missing:
                raise ValueError(f"joint state lacks the planner's joints {', '.join(missing)} (it has "
                                 f"{', '.join(names) or 'none'})")
            idx = np.array([where[n] for n in self.arm_joints], dtype=int)
            if len(self._order) < 64:
                self._order[key] = idx
        pos, vel = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
        if len(pos) != len(names) or len(vel) != len(names):
            raise ValueError(f"joint state has {len(names)} names, {len(pos)} positions and {len(vel)} velocities; "
                             "the bridge needs a position and a velocity for every joint")
        q, qd = pos[idx], vel[idx]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            bad = [self.arm_joints[i] for i in np.flatnonzero(~(np.isfinite(q) & np.isfinite(qd)))]
            raise ValueError(f"joint state has non-finite values for {', '.join(bad)}")
        stamp = t if stamp is None else stamp
        if self.arm_stamp is not None and stamp > self.arm_stamp:
            self.intervals = (self.intervals + [stamp - self.arm_stamp])[-INTERVALS:]
            self.state_interval = float(np.median(self.intervals))
        self.q[self.n_base:] = q
        self.u[self.n_velocity - len(self.arm_joints):] = qd
        self.arm_time, self.arm_stamp = t, stamp

    def odometry(self, pose, twist, t: float) -> None:
        """Take a mobile base's odometry: ``pose`` (x, y, yaw) in the world frame, ``twist`` (vx, vy, wz) in the
        base's frame. ValueError for a fixed-base planner or non-finite values."""
        if not self.base.mobile:
            raise ValueError(f"planner {self.planner.name} has a fixed base: it takes no odometry")
        pose, twist = np.asarray(pose, dtype=float), np.asarray(twist, dtype=float)
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(twist))):
            raise ValueError("odometry has non-finite values")
        q_base, u_base = self.base.from_odometry(pose, twist, self.offset)
        self.q[:3] = q_base
        self.u[:len(u_base)] = u_base
        self.base_time = t

    def set_goal(self, position, rotation: np.ndarray | None, t: float, arrival: float | None = None) -> None:
        """Take a goal stamped ``t`` that arrived at ``arrival`` (None: ``t``): the goal link's position, and the
        pose's rotation (None for a point). ValueError for non-finite values."""
        p = np.asarray(position, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"goal position {p.tolist()} is not finite")
        goal = np.zeros(self.planner.goal_size)
        goal[:3] = p
        if self._fk_axis:
            if rotation is not None:
                goal[3:] = np.asarray(rotation, dtype=float) @ np.asarray(self.planner.manifest["goal"]
                                                                          ["orientation"]["axis"], dtype=float)
            elif self.goal is not None:
                goal[3:] = self.goal[3:]
            elif self.arm_time is None or (self.base.mobile and self.base_time is None):
                raise ValueError("a goal point keeps the tool axis of the robot's pose, and there is no joint state "
                                 "yet; send a goal pose, or the point once the robot's state comes in")
            else:   # the tool axis as it is now
                goal[3:] = self.planner.forward_kinematics(self.q)[3:]
        last = self.goal_track.samples[-1][0] if self.goal_track.samples else None
        if self.goal is None or not np.array_equal(goal, self.goal) or t - last > TRACK_GAP_S:
            self.goal_serial += 1   # another goal, or the same one sent again (not a stream)
        self.goal = goal
        self.goal_track.add(t, p, t if arrival is None else arrival)

    def markers(self, markers: list[MarkerIn], now: float) -> list[str]:
        """Take an obstacle array that arrived at ``now``; returns a problem per marker not taken (its ``ns``/``id``
        and why). The world is fresh again (``world_timeout``) when the array was empty, deleted markers or had a
        marker taken."""
        problems, w = [], self.world
        frame = self.settings["world_frame"]
        usable = not markers   # an empty array is a world without obstacles
        for mk in markers:
            key = (mk.ns, int(mk.id))
            if mk.action == DELETEALL:
                w.markers.clear()
                w.kinds.clear()
                w.tracks.clear()
                usable = True
                continue
            if mk.action == DELETE:
                w.markers.pop(key, None)
                w.kinds.pop(key, None)
                w.tracks.pop(key, None)
                usable = True
                continue
            if mk.action != ADD:
                problems.append(f"marker {mk.ns}/{mk.id}: action {mk.action} is not ADD, DELETE or DELETEALL")
                continue
            if mk.frame not in (frame, ""):
                problems.append(f"marker {mk.ns}/{mk.id}: frame {mk.frame!r} is not the world frame {frame!r}")
                continue
            kind = marker_kind(mk.type, mk.ns)
            if kind is None:
                problems.append(f"marker {mk.ns}/{mk.id}: type {mk.type} is none of the world kinds' "
                                "(SPHERE, CUBE, CYLINDER)")
                continue
            if self.planner.slots(kind.port) == 0:
                problems.append(f"marker {mk.ns}/{mk.id}: the planner has no {kind.port} slots "
                                f"({kind.spec_field} = 0)")
                continue
            if not (np.all(np.isfinite(mk.position)) and np.all(np.isfinite(mk.rotation))):
                problems.append(f"marker {mk.ns}/{mk.id}: non-finite pose")
                continue
            try:
                row = np.asarray(kind.from_marker(mk.position, mk.rotation, mk.scale), dtype=float)
            except ValueError as e:
                problems.append(f"marker {mk.ns}/{mk.id}: {e}")
                continue
            # the kind's row at rest stands in the position's place, a lifetime counts from the arrival (as RViz)
            w.markers[key] = mk._replace(position=row, stamp=now)
            w.kinds[key] = kind
            w.expiring = w.expiring or mk.lifetime > 0
            usable = True
            if kind.static_stride is not None:
                w.tracks.setdefault(key, _Track()).add(mk.stamp, kind.position(row), now)
        if usable:   # an array of refused markers alone does not make the world fresh
            w.last = now
        w.version += 1
        return problems

    # ---- the world as the planner's rows ----------------------------------------------------------------
    def world_rows(self, now: float, every: bool = False) -> dict[str, np.ndarray]:
        """The rows of each world kind the planner has slots for (expired markers dropped), at most its slots of
        each, the nearest (``every``: all of them, for measuring the world). The rows are made again only when
        markers came, expire or move (a world at rest costs a look-up per plan)."""
        w = self.world
        if w.expiring:
            gone = [k for k, mk in w.markers.items() if mk.lifetime > 0 and now > mk.stamp + mk.lifetime]
            for key in gone:
                del w.markers[key]
                w.tracks.pop(key, None)
            if gone:
                w.version += 1
            w.expiring = any(mk.lifetime > 0 for mk in w.markers.values())
        if w.cache is not None and w.cache[0] == w.version and not every:
            return w.cache[1]
        rows: dict[str, list[np.ndarray]] = {}
        difference = self.settings["world_velocity"] == "difference"
        moving = False
        for key, mk in w.markers.items():
            kind = w.kinds[key]
            row = mk.position
            if kind.static_stride is not None:
                v, a = w.tracks[key].motion(now) if difference else (_ZERO3, _ZERO3)
                moving = moving or bool(v.any() or a.any())
                row = np.concatenate((row, v, a))
            rows.setdefault(kind.port, []).append(row)
        out = {}
        for port, rs in rows.items():
            a = np.array(rs)
            n = self.planner.slots(port)
            if len(a) > n and not every:   # the slots go to the nearest
                kind, near = by_port(port), self._near_point()
                d = np.array([float(kind.distance(near, r)) if kind.in_use(r[None])[0] else np.inf for r in a])
                a = a[np.argsort(d, kind="stable")[:n]]
            out[port] = a
        # a moving world's rows change with time (its estimates go stale), and the nearest with the robot
        if not every:
            w.cache = None if moving or any(len(rs) > self.planner.slots(p) for p, rs in rows.items()) else \
                (w.version, out)
        return out

    def _near_point(self) -> np.ndarray:
        """The goal link's position in the last state (the slots go to the markers nearest it)."""
        return self.planner.forward_kinematics(self.q)[:3]

    # ---- the command ------------------------------------------------------------------------------------
    def horizon(self) -> float:
        h = self.settings["command_horizon"]
        if h > 0:
            return h
        if self.settings["trigger"] == "timer" or self.state_interval is None:
            return 1.0 / self.settings["rate"]
        return self.state_interval

    def stop(self, why: str) -> Plan:
        """A stop for ``why`` (the module docstring's stop), whatever the state."""
        return self._stopped(why, self.horizon())

    def _stopped(self, why: str, h: float, status: int | None = None) -> Plan:
        u = self.u if self.arm_time is not None else np.zeros(self.n_velocity)
        brake = np.clip(-u / h, -self.max_acceleration, self.max_acceleration)
        if not np.all(np.isfinite(brake)):
            brake = np.zeros(self.n_velocity)
        return Plan(why, status, brake, np.zeros(self.n_velocity), np.zeros(3) if self.base.mobile else None,
                    self.q.copy() if self.arm_time is not None else None, h)

    def plan(self, now: float, params: np.ndarray | None = None) -> Plan:
        """The command at time ``now`` [s] of the node's clock (module docstring)."""
        s, h = self.settings, self.horizon()
        if self.arm_time is None:
            return self._stopped("no joint state yet", h)
        if now - self.arm_time > s["state_timeout"]:
            return self._stopped(f"the joint state is older than state_timeout ({s['state_timeout']:g} s)", h)
        if self.base.mobile:
            if self.base_time is None:
                return self._stopped("no odometry yet", h)
            if now - self.base_time > s["state_timeout"]:
                return self._stopped(f"the odometry is older than state_timeout ({s['state_timeout']:g} s)", h)
        if self.goal is None:
            return self._stopped("no goal yet", h)
        if s["world_timeout"] > 0 and (self.world.last is None or now - self.world.last > s["world_timeout"]):
            age = "no obstacle array yet" if self.world.last is None else "the obstacle array is older than"
            return self._stopped(f"{age} world_timeout ({s['world_timeout']:g} s)", h)
        v, a = self.goal_track.motion(now) if s["world_velocity"] == "difference" else (np.zeros(3), np.zeros(3))
        status, qddot = self.planner.try_compute(self.q, self.u, self.goal, params=params, goal_velocity=v,
                                                 goal_acceleration=a, **self.world_rows(now))
        if status not in (0, Status.CONTACT):
            return self._stopped(f"planner status {status} ({self.planner.status_string(status)})", h, status)
        if not np.all(np.isfinite(qddot)):
            return self._stopped("the planner's output is not finite", h, status)
        velocity = self.planner.velocity_command(self.u, qddot, h).command
        twist = None
        if self.base.mobile:
            nb = self.n_velocity - len(self.arm_joints)
            twist = self.base.twist(self.q[:3], velocity[:nb], self.offset)
        if not (np.all(np.isfinite(velocity)) and (twist is None or np.all(np.isfinite(twist)))):
            return self._stopped("the velocity command is not finite", h, status)
        ee = self.planner.forward_kinematics(self.q)[:3]
        new_goal = self.planned_serial != self.goal_serial
        self.planned_serial = self.goal_serial
        return Plan(None, int(status), qddot, velocity, twist, self.q.copy(), h,
                    float(np.linalg.norm(ee - self.goal[:3])), new_goal, self.arm_stamp)

    def arm_command(self, plan: Plan) -> np.ndarray:
        """The arm's entries of a plan's velocity (the base's go out as its twist)."""
        return plan.velocity[self.n_velocity - len(self.arm_joints):]
