"""The leaf family: the abstract base that every family of leaves of the tree of fabrics implements.

A leaf family (joint limits, sphere obstacles, self-collision) shares one scalar geometry
``xddot + h(x, xdot) = 0`` and one Finsler energy ``L(x, xdot)`` over all its leaves; only the maps
``x = phi(q)`` differ. Defaults are the paper's, with the switch ``s(xdot) = -0.5 (sgn(xdot) - 1)``
(1 approaching, 0 receding) in the Finsler energy for every family, as the paper writes it::

    h = -k_geo / x^beta_geo * xdot^2
    L =  k_fin / x^beta_fin * s(xdot) * xdot^2

so a receding leaf has zero metric and contributes nothing. A spec may override either formula; the
rules of :mod:`fabgen.fabric.formulas` are checked at build time.
"""

from __future__ import annotations

import itertools
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import sympy as sp

from ...params import N_PARAMS, PARAMETERS, index, manual_vector
from ..algebra import WeightedSpec
from ..context import TreeContext
from ..formulas import XDOT, LeafTerms, check_rules, euler_lagrange, parse, to_casadi

if TYPE_CHECKING:
    from ...spec import LeafFormulas, PlannerSpec

#: distance floor of every leaf: a leaf with task variable ``x < X_FLOOR`` (near contact, or penetration at
#: ``x <= 0``) is evaluated at ``x = X_FLOOR``. It bounds the barrier terms: for parameters inside Table 1 the
#: default leaf's metric is at most ``2 k_fin X_FLOOR^-beta_fin <= 2e10`` and its geometry at most
#: ``k_geo X_FLOOR^-beta_geo xdot^2 <= 1e10 xdot^2``, which keeps the root metric's condition number below
#: ~1e13 (with ``m_b >= 1e-3``), so the Cholesky root solve stays accurate: within 1e-4 of a 40-digit solve on the
#: worst near-contact and penetration states (``tests/test_output_bound.py``); docs/tuning.md has the errors
#: measured at this floor and what a floor of ``1e-3`` did.
#: For the Panda's spheres (``r + r_o ~ 0.16 m``) the floor sits 1.6 mm before contact.
X_FLOOR = 1e-2


def default_geometry(suffix: str) -> str:
    return f"-k_geo_{suffix} / x**beta_geo_{suffix} * xdot**2"


def default_energy(suffix: str) -> str:
    return f"k_fin_{suffix} / x**beta_fin_{suffix} * (-0.5 * (sgn(xdot) - 1)) * xdot**2"


@dataclass
class Contribution:
    """What a leaf family adds to the tree: a spec in q-space and diagnostics.

    ``energy`` is the family's part ``[qdot^T M qdot, qdot^T (f - f_le)]`` of the system energy's coefficient
    ``alpha_le`` (summed over families by the tree); ``None``: computed from ``spec`` (every leaf counts in full).
    """

    spec: WeightedSpec
    contact: ca.SX = field(default_factory=lambda: ca.SX(0))
    distances: list[ca.SX] = field(default_factory=list)
    #: leaf Functions called (not inlined) by the contribution, for instruction counts
    functions: list[ca.Function] = field(default_factory=list)
    energy: ca.SX | None = None

    def add(self, spec: WeightedSpec, contact: ca.SX, distance: ca.SX, energy: ca.SX) -> None:
        """Sum one pulled leaf group into the contribution, with its part of ``energy``."""
        self.spec = self.spec + spec
        self.contact = self.contact + contact
        self.distances.append(distance)
        self.energy = energy if self.energy is None else self.energy + energy

    def energy_terms(self, qdot: ca.SX) -> ca.SX:
        """``[qdot^T M qdot, qdot^T (f - f_le)]`` of the family (``energy``, or from the spec)."""
        if self.energy is not None:
            return self.energy
        return ca.vertcat(ca.dot(qdot, self.spec.M @ qdot), ca.dot(qdot, self.spec.f - self.spec.f_le))


class LeafFamily(ABC):
    """A family of scalar leaves sharing a geometry and a Finsler energy."""

    #: key of the family in the spec (``leaves:`` and ``formulas:``)
    family: str
    #: suffix of the family's parameters (``k_geo_<suffix>`` ...)
    suffix: str

    def __init__(self, formulas: "LeafFormulas | None" = None, conventions: str = "fabgen"):
        #: the spec's ``conventions``: ``reference`` evaluates a moving leaf's energy terms as the reference does
        #: (:func:`fabgen.fabric.leaves.distance.point_leaf_terms`)
        self.conventions = conventions
        geo = (formulas.geometry if formulas and formulas.geometry else default_geometry(self.suffix))
        ene = (formulas.energy if formulas and formulas.energy else default_energy(self.suffix))
        self.terms = LeafTerms(self.family, parse(geo, leaf=self.family, what="geometry"),
                               parse(ene, leaf=self.family, what="energy"))
        check_rules(self.terms)
        self._scalar = self._scalar_function()
        self.vanishes_receding = self._vanishes_receding()

    @classmethod
    def from_spec(cls, spec: "PlannerSpec") -> "LeafFamily":
        """The family as the spec ``spec`` configures it (its formulas and conventions)."""
        return cls(spec.formulas.get(cls.family), spec.conventions)

    def _vanishes_receding(self) -> bool:
        """Whether the energy is identically zero for ``xdot > 0`` (sympy proves ``L(x, xdot) = 0`` for a positive
        ``xdot``). Then so are a receding leaf's metric ``d^2 L / d xdot^2``, its forcing ``f = M h`` and its
        Euler-Lagrange forcing, and the C library may skip evaluating such a leaf (its gate, see
        :func:`fabgen.fabric.leaves.distance.point_leaf_terms`). True for the default energy's switch
        ``s(xdot) = -0.5 (sgn(xdot) - 1)``; False where sympy cannot prove it (the leaf is then always evaluated).
        """
        receding = sp.Symbol("xdot_receding", positive=True)
        try:
            return sp.simplify(self.terms.energy.subs(XDOT, receding)) == 0
        except (TypeError, ValueError, RecursionError):   # an expression sympy cannot simplify: not proven
            return False

    def _scalar_function(self) -> ca.Function:
        x, xd = ca.SX.sym("x"), ca.SX.sym("xdot")
        th = ca.SX.sym("params", N_PARAMS)
        h = to_casadi(self.terms.geometry, x, xd, th)
        L = to_casadi(self.terms.energy, x, xd, th)
        M, f_le = euler_lagrange(L, x, xd)
        return ca.Function(f"leaf_{self.family}", [x, xd, th], [M, M @ h, f_le, L],
                           ["x", "xdot", "params"], ["M", "f", "f_le", "L"])

    @property
    def scalar_function(self) -> ca.Function:
        """``(x, xdot, params) -> (M, f = M h, f_le, L)`` of one leaf in its task space."""
        return self._scalar

    def scalar(self, x: ca.SX, xdot: ca.SX, params: ca.SX) -> WeightedSpec:
        """The leaf's weighted spec at a task variable (inlined expressions)."""
        return WeightedSpec(*self._scalar.call([x, xdot, params], True, False))

    def bounds_at_floor(self) -> dict[str, float]:
        """The largest leaf terms the planner can see, for documentation of the output bound.

        Evaluated at the distance floor ``x = X_FLOOR`` while approaching (``xdot = -1``) over every corner of
        the family's parameter box (``k_geo, k_fin, beta_geo, beta_fin`` at their Table 1 bounds, the other
        parameters at their manual values): ``metric_max`` bounds the leaf metric ``m`` and ``geometry_max``
        bounds ``|h| / xdot^2``. For the default formulas (monotone in every parameter and decreasing in ``x``)
        these are the exact maxima over the search space and ``x >= X_FLOOR``; for a custom formula they are the
        maxima over the corners.
        """
        x, xd = ca.SX.sym("x"), ca.SX.sym("xdot")
        th = ca.SX.sym("params", N_PARAMS)
        fn = ca.Function("bounds", [x, xd, th], [self._scalar(x, xd, th)[0],
                                                 to_casadi(self.terms.geometry, x, xd, th)])
        names = [f"{k}_{self.suffix}" for k in ("k_geo", "k_fin", "beta_geo", "beta_fin")]
        idx = [index(n) for n in names]
        boxes = [(PARAMETERS[i].low, PARAMETERS[i].high) for i in idx]
        metric, geometry = 0.0, 0.0
        for corner in itertools.product(*boxes):
            vec = manual_vector()
            vec[idx] = corner
            m, h = (abs(float(v)) for v in fn(X_FLOOR, -1.0, vec))
            metric, geometry = max(metric, m), max(geometry, h)
        return {"metric_max": metric, "geometry_max": geometry}

    @abstractmethod
    def contribute(self, ctx: TreeContext) -> Contribution:
        """The family's leaves, pulled into configuration space and summed."""
