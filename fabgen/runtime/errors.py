"""The status codes of the generated C API and the runtime's errors: :class:`PlannerError` for a call that returned a
negative status, :class:`PlannerLoadError` for a build folder that cannot be loaded.

The codes are the manifest's :data:`fabgen.codegen.manifest.STATUS_CODES` (the C header's ``fabgen::Status``),
named without their ``ERR_`` prefix.
"""

from __future__ import annotations

import enum

from ..codegen.manifest import STATUS_CODES

Status = enum.IntEnum("Status", {name.removeprefix("ERR_"): value for name, value, _ in STATUS_CODES})
Status.__doc__ = "Status codes of the generated C API (0: success, negative: error)."


class PlannerError(RuntimeError):
    """A planner call returned a negative status.

    Attributes:
        status: the status code (a :class:`Status` value when known).
        status_string: the library's description of the status.
    """

    def __init__(self, status: int, status_string: str, detail: str = ""):
        self.status = Status(status) if status in Status._value2member_map_ else status
        self.status_string = status_string
        name = self.status.name if isinstance(self.status, Status) else "UNKNOWN"
        super().__init__(f"planner status {int(status)} ({name}): {status_string}" + (f"; {detail}" if detail else ""))


class PlannerLoadError(RuntimeError):
    """A planner folder that cannot be loaded: missing files, or a library that does not match its manifest."""
