"""What the planner's calls return besides a bare ``qddot``: one step with its diagnostics (:class:`StepResult`),
many steps (:class:`BatchResult`) and a velocity command (:class:`VelocityCommand`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass
class StepResult:
    """One planner step with its diagnostics (see :meth:`Planner.compute_ex`)."""

    status: int
    qddot: np.ndarray
    diagnostics: dict[str, float]

    @property
    def ok(self) -> bool:
        return self.status == 0

    def __getattr__(self, name: str) -> float:
        try:
            return self.__dict__["diagnostics"][name]
        except KeyError:
            raise AttributeError(name) from None


class VelocityCommand(NamedTuple):
    """The command of :meth:`Planner.velocity_command`: ``command, n_clipped = planner.velocity_command(...)``.

    Attributes:
        command: (n_velocity,) ``qdot + dt * qddot``, each entry clipped to ``[-limit_i, limit_i]``.
        n_clipped: how many entries were clipped (0: ``command`` is exactly ``qdot + dt * qddot``).
    """

    command: np.ndarray
    n_clipped: int

    @property
    def clipped(self) -> bool:
        return self.n_clipped > 0


@dataclass
class BatchResult:
    """Many planner steps (see :meth:`Planner.compute_batch`).

    Attributes:
        status: (n,) int32 status per state.
        qddot: (n, n_velocity) accelerations.
        diagnostics: (n, n_diagnostics), columns named by :attr:`diagnostic_names`.
    """

    status: np.ndarray
    qddot: np.ndarray
    diagnostics: np.ndarray
    diagnostic_names: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return bool(np.all(self.status == 0))

    def diagnostic(self, name: str) -> np.ndarray:
        return self.diagnostics[:, self.diagnostic_names.index(name)]
