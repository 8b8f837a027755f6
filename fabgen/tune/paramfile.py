"""Parameter-set files: YAML with the parameters by name and free-form metadata.

::

    params: {m_base: 0.23, k_geo_col: 0.05, ...}   # any subset; missing names keep their manual value
    meta: {study: panda-ring-s0-k1, trial: 41, cost: 0.21, ...}

``fabgen.runtime.Planner(dir, params=load_params_file(path))`` loads such a file; a bare mapping of names
to values (no ``params`` key) is accepted too.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fabgen.params import as_dict, vector_from


class ParamsFileError(ValueError):
    """A parameter file that cannot be read (the message names the file and the problem)."""


def save_params_file(path: str | Path, vec: np.ndarray, meta: dict[str, Any] | None = None) -> Path:
    """Write the full vector ``vec`` by name, with ``meta``."""
    doc = {"params": as_dict(vec), "meta": dict(meta or {})}
    p = Path(path)
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def load_params_file(path: str | Path) -> np.ndarray:
    """The full parameter vector of a file (bounds are not enforced: the planner accepts any finite value)."""
    p = Path(path)
    if not p.is_file():
        raise ParamsFileError(f"parameter file {p} does not exist; pass a file written by `fabgen tune` "
                              f"(best.yaml in its output folder)")
    try:
        doc = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise ParamsFileError(f"parameter file {p} is not valid YAML: {e}") from None
    values = doc.get("params", doc) if isinstance(doc, dict) else None
    if not isinstance(values, dict):
        raise ParamsFileError(f"parameter file {p} must hold a mapping 'params: {{name: value}}'")
    try:
        return vector_from(values)
    except (KeyError, ValueError, TypeError) as e:
        raise ParamsFileError(f"parameter file {p}: {e}") from None
