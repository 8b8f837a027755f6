"""Parameter-set files: the runtime parameters by name, with free-form metadata (YAML or JSON).

::

    params: {m_base: 0.23, k_geo_col: 0.05, ...}   # any subset; missing names keep their manual value
    meta: {study: panda-ring-s0, trial: 41, cost: 0.21}

A bare mapping of names to values (no ``params`` key) is read too. ``.json`` files are written as JSON,
everything else as YAML (JSON is read by the same YAML parser). ``fabgen sim --params FILE`` reads them;
the tuner writes its best parameters with :func:`save_params_file`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .params import as_dict, vector_from
from .validation import load_yaml_file


class ParamsFileError(ValueError):
    """A parameter file that cannot be read; the message names the file and the problem."""


def save_params_file(path: str | Path, vec, meta: dict[str, Any] | None = None) -> Path:
    """Write the full parameter vector ``vec`` (or a dict by name) by name, with ``meta``."""
    doc = {"params": as_dict(vec), "meta": dict(meta or {})}
    p = Path(path)
    if p.suffix.lower() == ".json":
        p.write_text(json.dumps(doc, indent=2) + "\n")
    else:
        p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def load_params_file(path: str | Path) -> np.ndarray:
    """The full parameter vector of a file (bounds are not enforced: the planner takes any finite value)."""
    p = Path(path)
    if not p.is_file():
        where = "is a folder" if p.is_dir() else "does not exist"
        raise ParamsFileError(f"parameter file {p} {where}; pass a YAML/JSON file of "
                              "'params: {name: value}' (fabgen tune writes best.yaml)")
    doc = load_yaml_file(p, "parameter file", error=ParamsFileError)
    values = doc.get("params", doc) if isinstance(doc, dict) else None
    if not isinstance(values, dict):
        raise ParamsFileError(f"parameter file {p} must hold a mapping 'params: {{name: value}}'")
    try:
        return vector_from(values)
    except (KeyError, ValueError, TypeError) as e:
        raise ParamsFileError(f"parameter file {p}: {e}") from None
