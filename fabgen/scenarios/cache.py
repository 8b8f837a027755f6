"""The feasible draws of the built-in arm scenarios, kept on disk: a scenario that IPOPT proved feasible
(:mod:`fabgen.scenarios.feasibility`, tens of milliseconds of solving per draw, and CasADi's import and the
problem's build before the first) is read back on the next run instead of drawn and solved again.

**What an entry is keyed by.** Everything the draw depends on: the scenario's name, seed and duration; the spec's
hash (its collision spheres, setup section and robot file, :meth:`fabgen.spec.PlannerSpec.hash`); the robot
model's URDF file, joints, limits and base; the digest of the code that draws and checks it (:data:`SOURCES`,
:func:`fabgen.sources.sources_digest`); and the versions of numpy (its random streams), CasADi (IPOPT) and
Pinocchio. A change of any of them is a new key, so an old entry is never read for it.

**What an entry holds.** The scenario in its file form (:meth:`~fabgen.scenarios.model.Scenario.to_dict`, read
back by :func:`~fabgen.scenarios.files.scenario_from_dict`) and its draw count. A scenario whose file form does
not read back equal to it (or that JSON does not hold) is not kept, so what is read back is what the draw gave.
Infeasible seeds are not kept (each run solves their draws again), nor are old entries removed.

**Misses.** An absent, unreadable, oversized or corrupt entry, or one of another key, is a miss: the scenario is
drawn again and its entry rewritten. Entries are written next to their final name and renamed into place
(processes that draw at once never read a partial one). A folder that cannot be written keeps nothing (said
once per process); ``FABGEN_SCENARIO_CACHE=0`` keeps and reads nothing.

Folder: :func:`fabgen.cache.cache_dir` ``/scenarios``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..cache import cache_dir
from ..robot import Robot
from ..sources import BUILD_SOURCES, sources_digest
from ..spec import PlannerSpec
from .model import Scenario

#: the code whose change changes a draw: the planner's stages the spec and robot come from, and the scenarios
SOURCES = (*BUILD_SOURCES, "scenarios")
#: the layout of an entry; a new one makes every older entry a miss
FORMAT = 1
#: the largest entry read [bytes]: a scenario's file form is a few kilobytes
MAX_ENTRY_BYTES = 1 << 20
#: the environment variable that turns the cache off (``0``)
SWITCH = "FABGEN_SCENARIO_CACHE"

_warned = False


def enabled() -> bool:
    """Whether draws are kept and read (module docstring)."""
    return os.environ.get(SWITCH, "1") != "0"


def folder() -> Path:
    """The entries' folder."""
    return cache_dir() / "scenarios"


@functools.lru_cache(maxsize=None)
def _code() -> tuple[str, dict[str, str]]:
    """The digest of :data:`SOURCES` and the versions a draw depends on (computed once per process)."""
    from importlib.metadata import version

    import numpy
    import pinocchio

    return sources_digest(SOURCES), {"numpy": numpy.__version__, "casadi": version("casadi"),
                                     "pinocchio": pinocchio.__version__}


def _robot(robot: Robot) -> str:
    """The digest of the robot model a draw is set up and checked with: its URDF file, actuated and locked joints,
    limits and base (a robot passed beside a spec need not be the spec's)."""
    h = hashlib.sha256(Path(robot.urdf).read_bytes())
    h.update(json.dumps([robot.name, list(robot.joint_names), sorted(robot.locked.items()),
                         [repr(float(x)) for x in robot.q_min], [repr(float(x)) for x in robot.q_max],
                         repr(robot.base)]).encode())
    return h.hexdigest()


def key(name: str, seed: int, duration: float, robot: Robot, spec: PlannerSpec, given: bool = True) -> str:
    """The entry's key of scenario ``name`` with ``seed`` and ``duration`` for ``robot`` checked against ``spec``
    (module docstring); ``given``: the caller gave ``spec`` (else it is the robot's shipped spec, and the robot's
    setup is drawn without it)."""
    sources, versions = _code()
    identity = {"format": FORMAT, "scenario": name, "seed": int(seed), "duration": float(duration),
                "spec": spec.hash(), "given": bool(given), "robot": _robot(robot), "sources": sources,
                "versions": versions}
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


def load(entry_key: str, robot: Robot, spec: PlannerSpec) -> Scenario | None:
    """The kept scenario of ``entry_key`` with its draw count, or ``None`` (a miss, module docstring)."""
    if not enabled():
        return None
    from .files import scenario_from_dict
    from .setups import ScenarioError

    path = folder() / f"{entry_key}.json"
    try:
        if path.stat().st_size > MAX_ENTRY_BYTES:
            return None
        entry = json.loads(path.read_text())
        if not isinstance(entry, dict) or entry.get("key") != entry_key:
            return None
        draws = entry["draws"]
        if not isinstance(draws, int) or isinstance(draws, bool) or draws < 1:
            return None
        return replace(scenario_from_dict(entry["scenario"], robot, spec=spec), draws=draws)
    except (OSError, ValueError, KeyError, TypeError, ScenarioError):
        return None


def store(entry_key: str, scenario: Scenario, robot: Robot, spec: PlannerSpec) -> bool:
    """Keep ``scenario`` (a feasible draw, its ``draws`` set) under ``entry_key``; whether it was kept (not when
    the cache is off, its file form does not read back equal to it, or the folder cannot be written)."""
    if not enabled():
        return False
    from .files import scenario_from_dict
    from .setups import ScenarioError

    form = scenario.to_dict()
    try:
        if scenario_from_dict(json.loads(json.dumps(form)), robot, spec=spec) != scenario:
            return False
    except (TypeError, ValueError, ScenarioError):   # a form that JSON or the file format does not hold
        return False
    entry: dict[str, Any] = {"key": entry_key, "draws": int(scenario.draws), "scenario": form}
    out = folder()
    partial: Path | None = None
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=out, suffix=".partial", delete=False) as f:
            partial = Path(f.name)
            json.dump(entry, f)
        partial.replace(out / f"{entry_key}.json")
        return True
    except OSError as e:
        if partial is not None:
            partial.unlink(missing_ok=True)
        global _warned
        if not _warned:
            _warned = True
            warnings.warn(f"cannot keep drawn scenarios in {out}: {e}; each run draws them again (set "
                          "FABGEN_CACHE_DIR to a writable folder)", RuntimeWarning, stacklevel=3)
        return False
