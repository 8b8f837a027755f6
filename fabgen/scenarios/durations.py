"""Episode lengths: the built-in scenarios' and the bounds of any (:func:`check_duration`), and the error of a
scenario (:class:`ScenarioError`). Imports nothing of the scenario generators (Pinocchio, CasADi), so the
command line's defaults and checks come without them."""

from __future__ import annotations

from typing import Any

import numpy as np

#: episode length of the paper's experiments [s]
DEFAULT_DURATION = 30.0
#: episode length of the mobile scenarios [s]
MOBILE_DURATION = 20.0
#: the longest episode [s]: one hour, 72 000 control steps (the trajectory buffers are allocated up front)
MAX_DURATION = 3600.0


class ScenarioError(ValueError):
    """A scenario that cannot be made or read."""


def check_duration(value: Any) -> float:
    """``value`` as an episode length [s]: a finite number in ``(0, MAX_DURATION]``."""
    is_number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if not (is_number and 0.0 < float(value) <= MAX_DURATION):   # NaN fails the comparison too
        raise ScenarioError(f"duration: must be > 0 and at most {MAX_DURATION:g} (the episode length in seconds), "
                            f"got {value!r}")
    return float(value)
