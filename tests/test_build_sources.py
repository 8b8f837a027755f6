"""The build id digests every fabgen module a build runs (fabgen/sources.py, BUILD_SOURCES): a module the tree,
the code generation or the spec import, and that the digest missed, would let a cached build outlive a change of
it; a study's code identity likewise digests every module its trials run (STUDY_SOURCES)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from fabgen.sources import BUILD_SOURCES, PACKAGE, STUDY_SOURCES

PKG = PACKAGE


def _module_file(name: str) -> Path | None:
    """The file of the fabgen module ``name`` (``fabgen.world.box``), or None outside fabgen."""
    if name != "fabgen" and not name.startswith("fabgen."):
        return None
    p = PKG.parent / Path(*name.split("."))
    if p.is_dir():
        return p / "__init__.py"
    return p.with_suffix(".py") if p.with_suffix(".py").is_file() else None


def _imports(path: Path) -> set[Path]:
    """The fabgen modules that ``path`` imports (absolute and relative imports, ``from . import x`` of a
    submodule included)."""
    # the package a relative import starts from: a module's own package, and for __init__.py the package itself
    package = ".".join(path.relative_to(PKG.parent).parts[:-1])
    out: set[Path] = set()
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):   # imports for type checkers only are not run
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            node.body = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        out |= {f for f in map(_module_file, names) if f is not None}
    return out


def _digested(entries: tuple[str, ...]) -> set[Path]:
    files: set[Path] = set()
    for entry in entries:
        p = PKG / entry
        files |= set(p.rglob("*.py")) if p.is_dir() else {p}
    return files


def _closure(roots: list[Path]) -> set[Path]:
    seen: set[Path] = set()
    todo = list(roots)
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo += _imports(f)
    return seen


@pytest.mark.parametrize("entries, roots", [
    (BUILD_SOURCES, ["fabric/tree.py", "codegen/build.py", "spec.py"]),   # what a build runs
    (STUDY_SOURCES, ["tune/objective.py", "sim/episode.py", "scenarios/__init__.py"]),   # what a trial runs
], ids=["build", "study"])
def test_every_module_it_runs_is_digested(entries, roots):
    digested = _digested(entries)
    assert all(f.is_file() for f in digested)
    missed = sorted(str(f.relative_to(PKG)) for f in _closure([PKG / r for r in roots]) - digested)
    assert not missed, f"modules it imports but the digest does not cover: {missed}"


def test_the_closure_reaches_the_world_kinds_and_base_types():
    """The import walk above is not vacuous: it finds the world kinds' and base types' modules."""
    seen, todo = set(), [PKG / "fabric" / "tree.py"]
    while todo:
        f = todo.pop()
        if f not in seen:
            seen.add(f)
            todo += _imports(f)
    assert PKG / "world" / "__init__.py" in seen and PKG / "bases" / "__init__.py" in seen
