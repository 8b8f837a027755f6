"""``fabgen build``: spec -> symbolic tree -> CasADi C -> rendered wrapper, header, CMake -> shared library.

Data flows one way::

    spec --fabric.build_tree--> PlannerTree --generate.generate_c--> <name>_tree.c/.h
         --manifest.make_manifest--> manifest dict --render.render_all--> <name>.h/.c, traits, CMake
         --compile.compile_library--> lib<name>.so --manifest.file_sha256--> library_sha256
         --manifest.write_manifest--> manifest.json (last)

The build folder is a cache keyed by the *build id*: a hash of the spec hash, the fabgen and CasADi versions,
the sources of the stages above, the templates, the compiler and its flags. When ``manifest.json`` in the
folder has the same build id and the library is there with the SHA-256 the manifest records,
:func:`build_planner` returns at once with ``cached=True`` (a damaged or replaced library is rebuilt). The
manifest is written last, after the library's hash is taken, and removed before a rebuild starts, so an
interrupted build is never mistaken for a finished one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import keyword
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import yaml

from ..sources import BUILD_SOURCES, digest, sources_digest
from ..spec import PlannerSpec, SpecError, load_spec
from . import compile as _compile
from .generate import generate_c
from .manifest import (MANIFEST_NAME, ManifestError, file_sha256, load_manifest, make_manifest, versions,
                       write_manifest)
from .render import render_all, templates_dir

#: sources whose change changes what a build produces (part of the build id)
_C_KEYWORDS = {"auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
               "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
               "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
               "volatile", "while", "bool", "true", "false", "class", "namespace", "template", "new", "delete",
               }


@dataclass
class BuildResult:
    """What :func:`build_planner` produced.

    Attributes:
        dir: the build folder.
        name: the planner name (prefix of every C symbol).
        cached: True when an identical earlier build was reused (nothing was regenerated or compiled).
        timings: seconds of this run: ``symbolic`` (tree), ``codegen`` (CasADi C, templates, manifest),
            ``compile`` (C compiler), ``total``; a cached build reports the original build's figures under
            ``original`` and its own ``total``.
        spec_hash, build_id: identity of the spec and of the build.
        library, header, manifest, c_source: paths.
        c_bytes: size of the generated tree C file.
        n_instructions: SX instructions of the tree.
    """

    dir: Path
    name: str
    cached: bool
    timings: dict[str, Any]
    spec_hash: str
    build_id: str
    library: Path
    header: Path
    manifest: Path
    c_source: Path
    c_bytes: int
    n_instructions: int
    paths: dict[str, Path] = field(default_factory=dict)

    def summary(self) -> str:
        """One line for the CLI."""
        if self.cached:
            return (f"{self.name}: up to date in {self.dir} (cached build, spec hash {self.spec_hash[:12]}); "
                    f"library {self.library.name}")
        t = self.timings
        return (f"{self.name}: built {self.library} in {t['total']:.2f} s (symbolic {t['symbolic']:.2f} s, "
                f"codegen {t['codegen']:.2f} s, compile {t['compile']:.2f} s; C {self.c_bytes / 1024:.0f} KiB, "
                f"{self.n_instructions} SX instructions)")


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise _compile.BuildError(f"planner name {name!r} is not a C identifier; use letters, digits and _ "
                                  "(not starting with a digit), e.g. --name panda_ring")
    if name in _C_KEYWORDS or keyword.iskeyword(name) or name.startswith("__"):
        raise _compile.BuildError(f"planner name {name!r} is reserved in C/C++; pick another with --name")
    return name


def _templates_digest() -> str:
    """Every template file: a template change invalidates the cache."""
    d = templates_dir()
    return digest(sorted(d.glob("*.j2")), d)


def _tree_builder_id(builder: Callable | None) -> str:
    if builder is None:
        return "fabgen.fabric.build_tree"
    return f"{getattr(builder, '__module__', '?')}.{getattr(builder, '__qualname__', repr(builder))}"


def build_id(spec_hash: str, *, name: str, opt: Sequence[str], compiler: _compile.Compiler,
             tree_builder: Callable | None = None) -> str:
    """The cache key of a build."""
    key = {"spec_hash": spec_hash, "name": name, "versions": versions(), "sources": sources_digest(BUILD_SOURCES),
           "templates": _templates_digest(), "opt": list(opt), "cc": compiler.identity(),
           "tree_builder": _tree_builder_id(tree_builder)}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def _resolve_spec(spec_or_path: PlannerSpec | str | Path, name: str | None,
                  slots: dict[str, int | None]) -> PlannerSpec:
    spec = spec_or_path if isinstance(spec_or_path, PlannerSpec) else load_spec(spec_or_path)
    changes: dict[str, Any] = {}
    if name is not None:
        changes["name"] = _check_name(name)
    for key, value in slots.items():
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise _compile.BuildError(f"{key} must be an integer >= 0, got {value!r}")
        changes[key] = value   # the upper bounds: checked by the spec
    # a copy: the caller's spec is never modified
    spec = dataclasses.replace(spec, **changes)
    _check_name(spec.name)
    return spec


def spec_document(spec: PlannerSpec) -> dict[str, Any]:
    """The spec as plain data that :func:`fabgen.spec.parse_spec` reads back to the same spec."""
    d = json.loads(json.dumps(spec.to_dict()))
    d["formulas"] = {fam: {k: v for k, v in f.items() if v is not None} for fam, f in d["formulas"].items()}
    d["formulas"] = {fam: f for fam, f in d["formulas"].items() if f}
    if not d["formulas"]:
        del d["formulas"]
    if d["goal"].get("orientation") is None:
        d["goal"].pop("orientation", None)
    if spec.base is not None:
        # the base section as the spec writes it (not BaseSpec's fields); the description's footprint spheres,
        # which parsing appended to collision_spheres, are added again when it is read back
        b = spec.base
        d["base"] = {"type": b.kind, "model": b.model, "mount": {"xyz": list(b.mount_xyz), "rpy": list(b.mount_rpy)},
                     "max_velocity": {"linear": b.max_velocity.linear, "angular": b.max_velocity.angular},
                     "max_acceleration": {"linear": b.max_acceleration.linear, "angular": b.max_acceleration.angular},
                     "footprint_spheres": b.footprint_spheres}
        if b.type.reference_point:
            d["base"]["reference_offset"] = b.reference_offset
        if b.footprint_spheres:
            d["collision_spheres"] = d["collision_spheres"][:-len(b.description.footprint_spheres)]
    return d


def _cached(out_dir: Path, bid: str) -> dict[str, Any] | None:
    """The manifest of a complete earlier build with build id ``bid`` in ``out_dir``, else None: its files are
    there and the library is the one it was compiled into (same SHA-256)."""
    try:
        m = load_manifest(out_dir)
    except ManifestError:
        return None
    if m["build_id"] != bid:
        return None
    files = m["files"]
    names = [files.get(k) for k in ("library", "header", "wrapper", "tree_source")]
    if not all(isinstance(f, str) and (out_dir / f).is_file() for f in names):
        return None
    if file_sha256(out_dir / files["library"]) != m["library_sha256"]:
        return None
    return m


def _result(out_dir: Path, m: dict[str, Any], cached: bool, timings: dict[str, Any]) -> BuildResult:
    files = {k: out_dir / v for k, v in m["files"].items()}
    files["manifest"] = out_dir / MANIFEST_NAME
    return BuildResult(dir=out_dir, name=m["name"], cached=cached, timings=timings, spec_hash=m["spec_hash"],
                       build_id=m["build_id"], library=files["library"], header=files["header"],
                       manifest=files["manifest"], c_source=files["tree_source"], c_bytes=m["codegen"]["c_bytes"],
                       n_instructions=m["codegen"]["n_instructions"], paths=files)


def build_planner(spec_or_path: PlannerSpec | str | Path, out_dir: str | Path | None = None,
                  name: str | None = None, opt: str | Sequence[str] = _compile.DEFAULT_OPT,
                  cc: str | None = None, *, max_obstacles: int | None = None, max_planes: int | None = None,
                  max_boxes: int | None = None, force: bool = False,
                  tree_builder: Callable[[PlannerSpec], Any] | None = None,
                  on_compile: Callable[[int, float], None] | None = None) -> BuildResult:
    """Build the C planner library of a spec (``fabgen build``).

    Args:
        spec_or_path: a :class:`~fabgen.spec.PlannerSpec`, a YAML path or a shipped spec name.
        out_dir: the build folder [``generated/<name>/`` under the current directory].
        name: planner name (C prefix) [the spec's name].
        opt: compiler optimization flags [:data:`fabgen.codegen.compile.DEFAULT_OPT`].
        cc: C compiler [``$CC``, else ``cc``, else ``gcc``].
        max_obstacles, max_planes, max_boxes: override the spec's sphere, plane and box slots.
        force: rebuild even when the folder holds an identical build.
        tree_builder: ``spec -> PlannerTree`` [:func:`fabgen.fabric.build_tree`]; tests pass stand-ins.
        on_compile: called as ``on_compile(c_bytes, seconds)`` before the compile, with the generated C's size
            and :func:`~fabgen.codegen.compile.estimate_compile_seconds` (``fabgen build`` prints a long one).

    Raises:
        SpecError: invalid spec. BuildError (CompilerNotFound, CompileError with ``.log``): build failures.
    """
    t_start = time.perf_counter()
    spec = _resolve_spec(spec_or_path, name, {"max_obstacles": max_obstacles, "max_planes": max_planes,
                                              "max_boxes": max_boxes})
    name = spec.name
    out = (Path(out_dir) if out_dir is not None else Path.cwd() / "generated" / name).resolve()
    if out.exists() and not out.is_dir():
        raise _compile.BuildError(f"output path {out} exists and is not a folder; pass another --out")
    flags = _compile.parse_opt(opt)
    compiler = _compile.find_compiler(cc)
    spec_hash = spec.hash()
    bid = build_id(spec_hash, name=name, opt=flags, compiler=compiler, tree_builder=tree_builder)

    if not force:
        m = _cached(out, bid)
        if m is not None:
            return _result(out, m, True, {"total": time.perf_counter() - t_start,
                                          "original": m.get("build", {}).get("timings", {})})

    out.mkdir(parents=True, exist_ok=True)
    (out / MANIFEST_NAME).unlink(missing_ok=True)

    t0 = time.perf_counter()
    if tree_builder is None:
        from ..fabric import build_tree as tree_builder  # noqa: N813 - the default stage
    tree = tree_builder(spec)
    t1 = time.perf_counter()

    generated = generate_c(tree, out, name)
    build_info: dict[str, Any] = {"opt": flags, "cc": " ".join(compiler.command), "cc_version": compiler.version,
                                  "c_flags": list(_compile.BASE_FLAGS), "timings": {}}
    manifest = make_manifest(name=name, spec=spec, tree=tree, generated=generated, spec_hash=spec_hash,
                             build_id=bid, build=build_info)
    render_all(manifest, out)
    (out / manifest["files"]["spec"]).write_text(
        f"# copy of the spec of planner {name} (spec hash {spec_hash})\n"
        + yaml.safe_dump(spec_document(spec), sort_keys=False))
    t2 = time.perf_counter()

    if on_compile is not None:
        size = generated.source.stat().st_size
        on_compile(size, _compile.estimate_compile_seconds(size, flags))
    lib, _ = _compile.compile_library(out, name, [out / manifest["files"]["wrapper"], generated.source],
                                      compiler=compiler, opt=flags)
    t3 = time.perf_counter()
    timings = {"symbolic": t1 - t0, "codegen": t2 - t1, "compile": t3 - t2, "total": t3 - t_start}
    manifest["build"]["timings"] = timings
    manifest["library_sha256"] = file_sha256(lib)
    write_manifest(manifest, out)
    return _result(out, manifest, False, timings)


__all__ = ["BuildResult", "build_planner", "build_id", "spec_document", "SpecError"]
