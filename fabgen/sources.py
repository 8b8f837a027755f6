"""Digests of fabgen's own code: what a build and a study are made from.

A build is cached under an id that includes the digest of :data:`BUILD_SOURCES` (the stages whose change changes
the generated planner, :mod:`fabgen.codegen.build`); a study records the code that measured its trials
(:func:`code_identity`: fabgen's version, the digest of :data:`STUDY_SOURCES`, the planner's stages and the
scenario generator, the episode and the objective, and the build id of the planner it tunes, which covers its C
templates and compiler flags), so that a study is not resumed across a change of them unnoticed
(:mod:`fabgen.tune.study`). This module imports nothing of fabgen's but its version.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path
from typing import Sequence

#: the package folder
PACKAGE = Path(__file__).resolve().parent
#: the code whose change changes what a build produces (files and folders of the package)
BUILD_SOURCES = ("__init__.py", "_lazy.py", "params.py", "layout.py", "robot", "spec.py", "fabric", "codegen", "world",
                 "bases", "validation.py", "sources.py", "cache.py")
#: the code whose change changes what a study's trials measure: the planner's, the scenarios, the episode
#: (simulator, runtime) and the objective
STUDY_SOURCES = (*BUILD_SOURCES, "scenarios", "sim", "runtime", "params_file.py", "tune/objective.py", "mesh.py",
                 "field.py")


def templates_dir() -> Path:
    """The folder of the jinja2 templates: ``$FABGEN_TEMPLATES``, else ``templates/`` at the repository root
    (editable install), else ``<prefix>/share/fabgen/templates`` (wheel install)."""
    env = os.environ.get("FABGEN_TEMPLATES")
    if env:
        d = Path(env)
    else:
        d = PACKAGE.parent / "templates"
        if not d.is_dir():
            d = Path(sys.prefix) / "share" / "fabgen" / "templates"
    if not (d / "planner.h.j2").is_file():
        raise FileNotFoundError(f"fabgen's C templates are not in {d}; reinstall fabgen from its repository "
                                "(pip install -e .) or set FABGEN_TEMPLATES to the folder holding planner.h.j2")
    return d


def digest(files: Sequence[Path], root: Path) -> str:
    """SHA-256 over the names (relative to ``root``) and contents of ``files``."""
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def sources_digest(entries: Sequence[str] = BUILD_SOURCES, root: Path = PACKAGE) -> str:
    """The digest of the Python files of ``entries`` (files, and folders searched recursively) under ``root``."""
    files: list[Path] = []
    for entry in entries:
        p = root / entry
        files += sorted(p.rglob("*.py")) if p.is_dir() else [p]
    return digest(files, root)


def code_identity(planner_dir: str | Path | None = None) -> dict[str, str]:
    """The code a study's trials are measured with: ``{"fabgen": version, "sources": digest of STUDY_SOURCES}``
    and, for a study of a built planner in ``planner_dir``, ``"planner_build"``: its build id (the manifest's
    ``build_id``: the spec, the sources and templates it was generated from, the compiler and its flags)."""
    import json

    from . import __version__

    out = {"fabgen": __version__, "sources": sources_digest(STUDY_SOURCES)}
    if planner_dir is not None:
        manifest = Path(planner_dir) / "manifest.json"
        try:
            out["planner_build"] = str(json.loads(manifest.read_text())["build_id"])
        except (OSError, ValueError, KeyError, TypeError):
            out["planner_build"] = "unknown"   # the objective refuses a folder without a valid build
    return out
