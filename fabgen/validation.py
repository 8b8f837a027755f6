"""Checks of user input, shared by their parsers and commands: YAML files (planner specs, scenarios,
parameter files), the values in them, and output folders.

Each check takes the ``path`` of the value in the document (``collision_spheres[1].radius``) or the option
(``--out``) and the exception class of the caller, and raises it with a message that starts with the path.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import yaml

#: the largest YAML file a parser reads (specs, scenarios and parameter files are a few KiB)
MAX_YAML_BYTES = 1 << 20


class _DataLoader(yaml.SafeLoader):
    """PyYAML's safe loader without aliases: a document is a tree of plain data, so no small file can stand
    for an exponentially large one ("billion laughs")."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed; write the value out",
                                              event.start_mark)
        return super().compose_node(parent, index)


def _yaml_position(e: yaml.YAMLError) -> str:
    """``:line:column`` of a YAML error (1-based), or nothing."""
    mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
    return f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""


def _yaml_problem(e: yaml.YAMLError) -> str:
    """The YAML error's description on one line, without PyYAML's excerpt of the text."""
    parts = [getattr(e, "context", None), getattr(e, "problem", None)]
    text = "; ".join(str(x) for x in parts if x) or str(e).splitlines()[0]
    return " ".join(text.split())


def load_yaml_file(path: str | os.PathLike, what: str, *, error: type[Exception] = ValueError) -> Any:
    """The data of a YAML (or JSON) file of at most :data:`MAX_YAML_BYTES`, as plain dicts, lists and scalars.

    Refused with a message naming ``what`` and the file: a larger file, bytes that are not UTF-8, malformed
    YAML, aliases, and tags beyond YAML's plain types (the safe loader's).
    """
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_YAML_BYTES:
            raise error(f"{what} {p} has {size} bytes, more than the {MAX_YAML_BYTES} a {what} may have")
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{what} {p} is not UTF-8 text (byte 0x{e.object[e.start]:02x} at offset {e.start}); save it "
                    "as UTF-8") from None
    except OSError as e:
        raise error(f"cannot read {what} {p}: {e.strerror or e}") from None
    try:
        return yaml.load(text, Loader=_DataLoader)
    except yaml.YAMLError as e:
        raise error(f"{p}{_yaml_position(e)}: malformed YAML: {_yaml_problem(e)}") from None
    except RecursionError:
        raise error(f"{p}: malformed YAML: nested too deeply") from None


def mapping(d: Any, path: str, allowed: set[str], required: set[str] = frozenset(), *,
            error: type[Exception] = ValueError) -> dict:
    """``d`` as a dict with only ``allowed`` keys and every ``required`` one."""
    if not isinstance(d, dict):
        raise error(f"{path}: expected a mapping, got {type(d).__name__}")
    unknown = set(d) - allowed
    if unknown:
        raise error(f"{path}: unknown key(s) {', '.join(sorted(map(str, unknown)))}; allowed: "
                    f"{', '.join(sorted(allowed))}")
    missing = required - set(d)
    if missing:
        raise error(f"{path}: missing required key(s) {', '.join(sorted(missing))}")
    return d


def number(v: Any, path: str, *, positive: bool = False, error: type[Exception] = ValueError) -> float:
    """A finite number (``> 0`` with ``positive``); bools are not numbers here. A string that reads as a number
    (YAML 1.1, which PyYAML follows, takes ``1e30`` and ``1.0e30`` for text: a float needs a dot and a signed
    exponent) is refused with the spelling YAML reads as a number."""
    x = _as_float(v) if isinstance(v, str) else None
    if x is not None and math.isfinite(x):
        if "e" in v.lower():
            raise error(f"{path}: expected a number, got the text {v!r}; YAML reads a number with an exponent only "
                        f"with a dot and a signed exponent: write {_yaml_float(x)}")
        raise error(f"{path}: expected a number, got the text {v!r}; write the number without quotes")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise error(f"{path}: expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise error(f"{path}: expected a finite number, got {v}")
    if positive and v <= 0:
        raise error(f"{path}: must be > 0, got {v}")
    return v


def _as_float(text: str) -> float | None:
    """``text`` as a float where Python reads it as one, else None."""
    try:
        return float(text.strip())
    except ValueError:
        return None


def _yaml_float(x: float) -> str:
    """``x`` spelt as YAML 1.1 reads a float: ``1.0e+30``, ``2.5e-07``, ``0.5``."""
    text = repr(x)
    mantissa, e, exponent = text.partition("e")
    if "." not in mantissa and mantissa.lstrip("-").isdigit():
        mantissa += ".0"
    if e and exponent[0] not in "+-":
        exponent = "+" + exponent
    return mantissa + (f"e{exponent}" if e else "")


def integer(v: Any, path: str, *, minimum: int = 0, error: type[Exception] = ValueError) -> int:
    """An integer ``>= minimum``; bools and floats are not integers here."""
    if isinstance(v, bool) or not isinstance(v, int):
        raise error(f"{path}: expected an integer >= {minimum}, got {v!r}")
    if v < minimum:
        raise error(f"{path}: expected an integer >= {minimum}, got {v}")
    return v


def vector(v: Any, path: str, n: int = 3, *, error: type[Exception] = ValueError) -> tuple[float, ...]:
    """A list of ``n`` finite numbers."""
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise error(f"{path}: expected a list of {n} numbers, got {v!r}")
    return tuple(number(x, f"{path}[{i}]", error=error) for i, x in enumerate(v))


def output_folder(folder: str | os.PathLike, option: str = "--out", *,
                  error: type[Exception] = ValueError) -> Path:
    """``folder`` as a path where an output folder can be written (it may not exist yet), checked before
    any work is done.

    Refused with a message naming ``folder``: an existing file where the folder should be, a file among its
    parents, a folder (or the nearest existing parent) without write permission or on a read-only file system.
    """
    out = Path(folder)
    existing = out
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        where = "exists and is not a folder" if existing == out else f"cannot be created: {existing} is a file"
        raise error(f"{option} {out}: {where}; pass another {option}, a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "" if existing == out else f" (its parent {existing} is not writable)"
        raise error(f"{option} {out}: no permission to write{where}; pass another {option}, a writable folder")
    return out
