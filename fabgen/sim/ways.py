"""The way around a planner gets where a reactive planner stalls: a route on the floor for a robot on a mobile base
(:mod:`fabgen.sim.route`), a sampling planner's joint path for an arm (:mod:`fabgen.sim.arm_route`); when
``fabgen sim``, ``fabgen tune`` and ``fabgen evaluate`` give it (``--route``). Light to import (the command
lines' parsers use it)."""

from __future__ import annotations

from typing import Any

#: --route's choices
ROUTE_MODES = ("auto", "on", "off")
#: the built-in scenarios that ``auto`` routes (a way around is measured to help there: docs/mobile.md for the
#: base's route, docs/scenarios.md for an arm's); ``fabgen sim``'s ``auto`` also routes scenario files, and the
#: paper's scenarios stay reactive
ROUTED_SCENARIOS = ("mobile_blocked", "arm_trap")


def routed(mode: str, scenario: str, from_file: bool, mobile: bool, observe: str = "state",
           files: bool = True) -> bool:
    """Whether episodes of ``scenario`` (a built-in name, or a file's when ``from_file``) get a way around under
    ``--route mode``; ``mobile``: the robot is on a mobile base; ``files``: whether ``auto`` routes scenario files
    (``fabgen sim``'s one episode; not ``fabgen tune``'s thousands, which a way around moves from C to Python).
    An arm's ``auto`` is off with ``--observe camera`` (its sampling planner checks the primitives the planner is
    given, and a camera's field has none)."""
    if mode not in ROUTE_MODES:
        raise ValueError(f"--route must be one of {', '.join(ROUTE_MODES)}, got {mode!r}")
    if mode != "auto":
        return mode == "on"
    return ((from_file and files) or scenario in ROUTED_SCENARIOS) and (mobile or observe != "camera")


def way_around(policy: Any, seed: int = 0) -> Any:
    """``policy`` wrapped in its way around: a :class:`~fabgen.sim.route.RoutePolicy` on a mobile base, an
    :class:`~fabgen.sim.arm_route.ArmRoutePolicy` (seeded with ``seed``) on a fixed one."""
    if policy.spec.base is not None:
        from .route import RoutePolicy

        return RoutePolicy(policy)
    from .arm_route import ArmRoutePolicy

    return ArmRoutePolicy(policy, seed=seed)


def start_episode(policy: Any, seed: int | None) -> None:
    """Forget the plan of a policy :func:`way_around` made before an episode of scenario ``seed`` (an arm's
    sampling planner is seeded by it; None, a file's scenario: 0)."""
    from .arm_route import ArmRoutePolicy

    policy.reset()
    if isinstance(policy, ArmRoutePolicy):
        policy.seed = 0 if seed is None else seed
