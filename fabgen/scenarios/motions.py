"""Scripted motions of a point: exact position, velocity and acceleration at any time.

Moving obstacles of the simulator follow a motion (MuJoCo mocap bodies), and so does a moving goal. A motion
starts at the point's position ``p0`` at ``t = 0`` and is evaluated vectorized: ``motion.state(p0, t)`` with
``t`` of shape ``(n,)`` returns position, velocity and acceleration, each ``(n, 3)``, in closed form (no
numerical differentiation). Every motion is a frozen dataclass of plain numbers, so scenarios holding motions
stay hashable (the simulator caches scenes by scenario), and has a YAML form (:meth:`to_dict`,
:func:`motion_from_dict`):

* ``linear`` (constant velocity ``v``)::

      p(t) = p0 + v t,   pdot = v,   pddot = 0

* ``circular`` (rotation about the axis through ``c`` with unit direction ``k``, angular velocity ``w``
  [rad/s], counter-clockwise about ``k`` for ``w > 0``): with ``r = p0 - c``, ``r_par = (r . k) k``,
  ``r_perp = r - r_par`` and ``s = k x r_perp``::

      p(t) = c + r_par + cos(w t) r_perp + sin(w t) s
      pdot = w (-sin(w t) r_perp + cos(w t) s),   pddot = -w^2 (cos(w t) r_perp + sin(w t) s)

  The radius is ``|r_perp|`` and the speed ``|w| |r_perp|``.
* ``back_and_forth`` (a sinusoid of amplitude ``A`` and period ``T`` along the unit direction ``u``), with
  ``W = 2 pi / T``::

      p(t) = p0 + A sin(W t) u,   pdot = A W cos(W t) u,   pddot = -A W^2 sin(W t) u

  It starts at ``p0`` moving along ``+u`` at its peak speed ``A W``.
* ``smooth`` (a seeded closed path, for a moving goal): a Fourier series of ``K`` harmonics of the base
  frequency ``w`` with coefficient vectors ``a_k, b_k``::

      p(t) = p0 + sum_k a_k (cos(k w t) - 1) + b_k sin(k w t)
      pdot = sum_k k w (-a_k sin(k w t) + b_k cos(k w t)),   pddot = -sum_k (k w)^2 (a_k cos(k w t) + b_k sin(k w t))

  The coefficients are drawn from ``numpy.random.default_rng(seed)`` (normal, the ``k``-th scaled by
  ``1 / k^2`` so the path is dominated by its first harmonics), then each axis is scaled so that its excursion
  over one period spans ``[-extent_i, extent_i]`` about its mid-range, and ``w`` is chosen so that the peak
  speed over one period (sampled at :data:`PEAK_SAMPLES` points) is ``speed``. The path repeats every
  ``2 pi / w`` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .. import validation

#: samples of one period of a smooth path at which its excursion and peak speed are measured
PEAK_SAMPLES = 4096
#: the most harmonics of a smooth path
MAX_HARMONICS = 8
#: default harmonics of a smooth path
DEFAULT_HARMONICS = 3

State = tuple[np.ndarray, np.ndarray, np.ndarray]


class MotionError(ValueError):
    """An invalid motion; the message names the field."""


class Motion(Protocol):
    """A scripted motion of a point that is at ``p0`` at ``t = 0``."""

    kind: str

    def state(self, p0, t) -> State:
        """Position, velocity and acceleration at the times ``t`` (``(n,)``), each ``(n, 3)``."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """The YAML form (``type`` and the parameters)."""
        ...


def _times(t) -> np.ndarray:
    return np.atleast_1d(np.asarray(t, dtype=float))


def _start(p0, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(p0, dtype=float).reshape(1, 3), (n, 3))


def _unit(v: tuple[float, ...], path: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    norm = np.linalg.norm(a)
    if not norm > 1e-12:
        raise MotionError(f"{path}: must be a non-zero vector, got {list(v)}")
    return a / norm


@dataclass(frozen=True)
class Linear:
    """Constant velocity ``velocity`` [m/s]."""

    velocity: tuple[float, float, float]
    kind: str = field(default="linear", init=False)

    def state(self, p0, t) -> State:
        t = _times(t)
        v = np.broadcast_to(np.asarray(self.velocity, dtype=float), (len(t), 3))
        return _start(p0, len(t)) + t[:, None] * v, v.copy(), np.zeros((len(t), 3))

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.kind, "velocity": list(self.velocity)}


@dataclass(frozen=True)
class Circular:
    """Rotation about the axis through ``center`` along ``axis`` at ``angular_velocity`` [rad/s]."""

    center: tuple[float, float, float]
    axis: tuple[float, float, float]
    angular_velocity: float
    kind: str = field(default="circular", init=False)

    def __post_init__(self) -> None:
        _unit(self.axis, "axis")

    def state(self, p0, t) -> State:
        t = _times(t)
        k = _unit(self.axis, "axis")
        c = np.asarray(self.center, dtype=float)
        r = np.asarray(p0, dtype=float) - c
        r_par = (r @ k) * k
        r_perp = r - r_par
        s = np.cross(k, r_perp)
        w = self.angular_velocity
        cos, sin = np.cos(w * t)[:, None], np.sin(w * t)[:, None]
        p = c + r_par + cos * r_perp + sin * s
        v = w * (-sin * r_perp + cos * s)
        a = -w * w * (cos * r_perp + sin * s)
        return p, v, a

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.kind, "center": list(self.center), "axis": list(self.axis),
                "angular_velocity": self.angular_velocity}


@dataclass(frozen=True)
class BackAndForth:
    """A sinusoid of ``amplitude`` [m] and ``period`` [s] along ``direction`` (any non-zero length)."""

    direction: tuple[float, float, float]
    amplitude: float
    period: float
    kind: str = field(default="back_and_forth", init=False)

    def __post_init__(self) -> None:
        _unit(self.direction, "direction")
        if not self.period > 0:
            raise MotionError(f"period: must be > 0, got {self.period}")

    def state(self, p0, t) -> State:
        t = _times(t)
        u = _unit(self.direction, "direction")
        w = 2.0 * np.pi / self.period
        sin, cos = np.sin(w * t)[:, None], np.cos(w * t)[:, None]
        A = self.amplitude
        return _start(p0, len(t)) + A * sin * u, A * w * cos * u, -A * w * w * sin * u

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.kind, "direction": list(self.direction), "amplitude": self.amplitude,
                "period": self.period}


@dataclass(frozen=True)
class Smooth:
    """A seeded closed path (module docstring): excursion ``extent`` [m] per axis, peak speed ``speed`` [m/s].

    The Fourier coefficients, the base frequency ``omega`` and ``midrange`` (the middle of the displacement's
    range over a period, per axis: the path spans ``p0 + midrange +- extent``) are derived from the four fields
    (equal fields, equal path).
    """

    seed: int
    extent: tuple[float, float, float]
    speed: float
    harmonics: int = DEFAULT_HARMONICS
    kind: str = field(default="smooth", init=False)
    a: np.ndarray = field(init=False, repr=False, compare=False)
    b: np.ndarray = field(init=False, repr=False, compare=False)
    omega: float = field(init=False, repr=False, compare=False)
    midrange: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not 1 <= self.harmonics <= MAX_HARMONICS:
            raise MotionError(f"harmonics: must be 1 .. {MAX_HARMONICS}, got {self.harmonics}")
        extent = np.asarray(self.extent, dtype=float)
        if np.any(extent < 0) or not np.any(extent > 0):
            raise MotionError(f"extent: every value must be >= 0 and one > 0, got {list(self.extent)}")
        if not self.speed > 0:
            raise MotionError(f"speed: must be > 0, got {self.speed}")
        rng = np.random.default_rng(self.seed)
        k = np.arange(1, self.harmonics + 1, dtype=float)[:, None]
        a = rng.normal(size=(self.harmonics, 3)) / k ** 2
        b = rng.normal(size=(self.harmonics, 3)) / k ** 2
        phase = 2.0 * np.pi * np.arange(PEAK_SAMPLES) / PEAK_SAMPLES     # w t over one period
        cos, sin = np.cos(np.outer(phase, k[:, 0])), np.sin(np.outer(phase, k[:, 0]))
        disp = (cos - 1.0) @ a + sin @ b                                   # (samples, 3)
        span = disp.max(axis=0) - disp.min(axis=0)
        scale = np.where(extent > 0, 2.0 * extent / np.where(span > 0, span, 1.0), 0.0)
        a, b = a * scale, b * scale
        rate = (-sin * k[:, 0]) @ a + (cos * k[:, 0]) @ b                # d p / d(w t)
        peak = float(np.linalg.norm(rate, axis=1).max())
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "omega", self.speed / peak)
        object.__setattr__(self, "midrange", 0.5 * scale * (disp.max(axis=0) + disp.min(axis=0)))

    @property
    def period(self) -> float:
        """The path's period [s]."""
        return 2.0 * np.pi / self.omega

    def state(self, p0, t) -> State:
        t = _times(t)
        k = np.arange(1, self.harmonics + 1, dtype=float)
        kw = k * self.omega
        cos, sin = np.cos(np.outer(t, kw)), np.sin(np.outer(t, kw))
        p = _start(p0, len(t)) + (cos - 1.0) @ self.a + sin @ self.b
        v = (-sin * kw) @ self.a + (cos * kw) @ self.b
        acc = -(cos * kw ** 2) @ self.a - (sin * kw ** 2) @ self.b
        return p, v, acc

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.kind, "seed": self.seed, "extent": list(self.extent), "speed": self.speed,
                "harmonics": self.harmonics}


#: motion types by their YAML ``type``
MOTION_TYPES = {"linear": Linear, "circular": Circular, "back_and_forth": BackAndForth, "smooth": Smooth}


def motion_from_dict(d: Any, path: str, error: type[Exception] = MotionError) -> Motion:
    """Parse the YAML form of a motion; every error is ``error`` with a message starting with ``path``."""
    if not isinstance(d, dict):
        raise error(f"{path}: expected a mapping with a type ({', '.join(MOTION_TYPES)}), got {type(d).__name__}")
    kind = d.get("type")
    if kind not in MOTION_TYPES:
        raise error(f"{path}.type: expected one of {', '.join(MOTION_TYPES)}, got {kind!r}")

    def vec(key: str) -> tuple[float, ...]:
        return validation.vector(d[key], f"{path}.{key}", 3, error=error)

    def num(key: str, positive: bool = False) -> float:
        return validation.number(d[key], f"{path}.{key}", positive=positive, error=error)

    if kind == "linear":
        validation.mapping(d, path, {"type", "velocity"}, {"velocity"}, error=error)
        cls, args = Linear, (vec("velocity"),)
    elif kind == "circular":
        validation.mapping(d, path, {"type", "center", "axis", "angular_velocity"}, {"center", "angular_velocity"},
                           error=error)
        cls, args = Circular, (vec("center"), vec("axis") if "axis" in d else (0.0, 0.0, 1.0),
                               num("angular_velocity"))
    elif kind == "back_and_forth":
        validation.mapping(d, path, {"type", "direction", "amplitude", "period"}, {"direction", "amplitude", "period"},
                           error=error)
        cls, args = BackAndForth, (vec("direction"), num("amplitude", True), num("period", True))
    else:
        validation.mapping(d, path, {"type", "seed", "extent", "speed", "harmonics"}, {"seed", "extent", "speed"},
                           error=error)
        harmonics = validation.integer(d.get("harmonics", DEFAULT_HARMONICS), f"{path}.harmonics", minimum=1,
                                       error=error)
        cls, args = Smooth, (validation.integer(d["seed"], f"{path}.seed", error=error), vec("extent"),
                             num("speed", True), harmonics)
    try:
        return cls(*args)
    except MotionError as e:   # the constructor's checks name the field within the motion
        raise error(f"{path}.{e}") from None
