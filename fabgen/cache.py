"""fabgen's cache folder: where what fabgen derives and may reuse is kept between runs (the episode runner's
builds, :mod:`fabgen.sim.c_runner`; the feasible draws of the built-in scenarios, :mod:`fabgen.scenarios.cache`).

``$FABGEN_CACHE_DIR``, else ``$XDG_CACHE_HOME/fabgen``, else ``~/.cache/fabgen``. Nothing in it is needed: a
missing entry is derived again. This module imports nothing of fabgen's.
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """The cache folder (module docstring)."""
    if os.environ.get("FABGEN_CACHE_DIR"):
        return Path(os.environ["FABGEN_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fabgen"
