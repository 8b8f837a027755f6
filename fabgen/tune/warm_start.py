"""Warm starts: known parameter sets enqueued as a new study's first trials after the manual one (the paper:
tuned parameters transfer across robots and scenarios), so that the search starts from the best known set
instead of finding it again.

**Given sets.** ``fabgen tune --init FILE ...``: parameter files (``best.yaml`` of an earlier study, or any
``params: {name: value}`` file, :mod:`fabgen.params_file`) in the planner's parameter table, each tuned value
within its search bounds (:func:`given_sets`).

**Shipped sets.** The package ships a tuned set per shipped spec and built-in scenario (:data:`SHIPPED_DIR`,
``<spec>-<scenario>.yaml``, made by ``scripts/ship_tuned_sets.py``: ``fabgen tune`` with its defaults, the chosen
set of its validation; :data:`NOT_SHIPPED` lists the pairs without one). Without ``--init`` a new study starts
from the closest one (:func:`closest`) of those in
the planner's parameter table (the same tuned names: an arm's sets for an arm, a mobile base's for a mobile
base), ranked by, in order: the same robot and scenario; the same scenario and joint count; the same scenario;
the Panda's; the ``ring`` scenario's (a scenario file matches no built-in scenario); ties by file name. The same
robot is the same planner name or the same spec hash. A shipped set whose values left the search space (the
table's bounds changed since it was made) is not used, with a warning. ``--no-warm-start`` starts from the manual
set alone.

A study enqueues its warm starts when it is created, after the manual trial (``user_attrs["source"] ==
"warm start"``, ``user_attrs["warm_start"]`` naming the set; a set equal to one enqueued before it, such as a
shipped set whose validation kept the manual set, is not run twice): a resumed study is left as it is.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabgen.params import ParameterTable
from fabgen.params_file import ParamsFileError, read_params_file
from fabgen.validation import load_yaml_file

#: the shipped tuned sets (module docstring)
SHIPPED_DIR = Path(__file__).resolve().parent.parent / "tuned"
#: the set a study starts from when nothing closer is shipped
FALLBACK_ROBOT, FALLBACK_SCENARIO = "panda", "ring"
#: the (spec, scenario) pairs without a shipped set, and why (their studies start from the closest other set)
NOT_SHIPPED = {("iiwa7", "tracking"): "most validation seeds of the iiwa7's tracking scenario have no feasible draw "
                                      "for its spheres (its goal box, derived from its reach, with the tool along "
                                      "x lies at the edge of what it reaches), so its study cannot be validated",
               **{(arm, "perceived"): "perceived is the table scenario with props and moving spheres for a depth "
                                      "camera (docs/perception.md): a study tunes on the true primitives, which "
                                      "the table's set already covers, and camera episodes are not tuned yet"
                  for arm in ("panda", "ur5", "xarm7", "iiwa7")},
               **{(arm, "circle"): "circle is a goal going round a circle at 0.2 m/s (issue 22's tracking target): "
                                   "its studies start from the tracking scenario's set"
                  for arm in ("panda", "ur5", "xarm7", "iiwa7")},
               **{(arm, "arm_trap"): "arm_trap is a goal behind a wall or in a U that the planner reaches by a "
                                     "sampling planner's path (fabgen.sim.arm_route), whose episodes run in Python: "
                                     "its studies start from the table scenario's set"
                  for arm in ("panda", "ur5", "xarm7", "iiwa7")},
               **{(mobile, "mobile_blocked"): "mobile_blocked is mobile_reach with a blocker a route goes around "
                                             "(fabgen.sim.route); its studies start from mobile_reach's set"
                  for mobile in ("boxer_panda", "boxer_panda_holonomic")}}


class WarmStartError(ValueError):
    """A parameter file that cannot start a study (the message names the file and the fix)."""


@dataclass(frozen=True)
class WarmStart:
    """A set a study starts from: its label (a file's path, or ``shipped:<spec>-<scenario>``) and its full
    parameter vector in the planner's table."""

    label: str
    vector: np.ndarray


@dataclass(frozen=True)
class ShippedSet:
    """A shipped tuned set: the planner (its spec's name) and scenario it was tuned for, the planner's spec hash
    and joint count, its file."""

    robot: str
    scenario: str
    dof: int
    path: Path
    spec_hash: str = ""

    @property
    def label(self) -> str:
        return f"shipped:{self.path.stem}"


def _in_bounds(vector: np.ndarray, table: ParameterTable, path: Path) -> np.ndarray:
    try:
        return table.vector_from(vector, check_bounds=True)
    except ValueError as e:
        raise WarmStartError(f"--init {path}: {e}; a warm start must lie in the search space (edit the file, or "
                             "start without it)") from None


def _shipped_start(shipped: ShippedSet, table: ParameterTable) -> WarmStart | None:
    """The warm start of a shipped set, or None (with a warning) where its values left the search space (the
    table's bounds changed since it was made: ``scripts/ship_tuned_sets.py`` makes it again)."""
    vector = read_params_file(shipped.path, table).vector
    try:
        return WarmStart(shipped.label, table.vector_from(vector, check_bounds=True))
    except ValueError as e:
        warnings.warn(f"shipped tuned set {shipped.path} is not used as a warm start: {e}; the study starts from "
                      "the manual set (run scripts/ship_tuned_sets.py to make the sets again)", RuntimeWarning,
                      stacklevel=3)
        return None


def given_sets(paths: list[str | Path], table: ParameterTable) -> list[WarmStart]:
    """The sets of ``paths`` (``--init``) in ``table``, in order; a file that is missing, malformed, names a
    parameter ``table`` lacks or holds a tuned value outside its bounds is a :class:`WarmStartError`."""
    out = []
    for path in paths:
        try:
            vector = read_params_file(path, table).vector
        except ParamsFileError as e:
            raise WarmStartError(f"--init: {e}") from None
        out.append(WarmStart(str(path), _in_bounds(vector, table, Path(path))))
    return out


def _shipped(path: Path, table: ParameterTable) -> ShippedSet | None:
    """The shipped set of ``path``, or None when its tuned parameters are not exactly ``table``'s."""
    doc = load_yaml_file(path, "shipped tuned set", error=WarmStartError)
    params, meta = doc.get("params"), doc.get("meta")
    if not isinstance(params, dict) or not isinstance(meta, dict):
        raise WarmStartError(f"shipped tuned set {path}: expected 'params' and 'meta' mappings; reinstall fabgen")
    if not ({p.name for p in table.tuned()} <= set(params) <= set(table.names)):
        return None
    return ShippedSet(str(meta["planner"]), str(meta["scenario"]), int(meta["dof"]), path,
                      str(meta.get("spec_hash", "")))


def shipped_sets(table: ParameterTable, directory: Path = SHIPPED_DIR) -> list[ShippedSet]:
    """The shipped sets whose tuned parameters are exactly ``table``'s, by file name."""
    found = (_shipped(path, table) for path in sorted(directory.glob("*.yaml")))
    return [s for s in found if s is not None]


def closest(robot: str, scenario: str, dof: int, table: ParameterTable, directory: Path = SHIPPED_DIR,
            spec_hash: str | None = None) -> WarmStart | None:
    """The shipped set a new study of planner ``robot`` (its name; ``spec_hash``: its spec's hash, which tells the
    same robot under another planner name) with ``dof`` joints on ``scenario`` (a built-in name or a file) starts
    from, by the ranking of the module docstring; None when none is in ``table``."""
    exact = directory / f"{robot}-{scenario}.yaml"   # the first rank, read alone where it is shipped
    first = _shipped(exact, table) if exact.is_file() else None
    if first is not None and (first.robot, first.scenario) == (robot, scenario):
        return _shipped_start(first, table)
    candidates = shipped_sets(table, directory)
    if not candidates:
        return None

    def rank(s: ShippedSet) -> tuple[bool, ...]:
        same = s.scenario == scenario
        mine = s.robot == robot or (spec_hash is not None and s.spec_hash == spec_hash)
        return (mine and same, same and s.dof == dof, same, s.robot == FALLBACK_ROBOT,
                s.scenario == FALLBACK_SCENARIO)

    return _shipped_start(max(candidates, key=lambda s: (rank(s), s.path.name)), table)
