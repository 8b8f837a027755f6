"""Compilation of a build folder into ``lib<name>.so`` with the system C compiler.

The compiler is ``cc`` argument, else ``$CC``, else ``cc``, else ``gcc``. The generated tree and the wrapper
are compiled in parallel (two processes), then linked. Every command and its output go to ``build.log`` in
the build folder; a failure raises :class:`CompileError` naming the log.
"""

from __future__ import annotations

import functools
import os
import shlex
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

#: optimization flags of a build: -O2 inlines CasADi's small helpers (casadi_sq, casadi_sign, fmax) that -O1
#: leaves as calls; -fno-math-errno lets sqrt() be one instruction (the library never reads errno);
#: benchmarks/bench_planner.py times the step with --opt.
DEFAULT_OPT = "-O2 -fno-math-errno"
#: added by ``fabgen build --native``: code for the build machine's CPU (its vector units and FMA); the library
#: then runs only on CPUs with the same instruction set extensions
NATIVE_FLAGS = ("-march=native",)
#: flags for every object
BASE_FLAGS = ("-std=c99", "-fPIC", "-fvisibility=hidden")
#: warnings of every object, written to the build log: the wrapper and the generated tree compile without any
#: (the tree switches off CasADi's unused parameters itself, see :data:`fabgen.codegen.generate.TREE_PRELUDE`)
WARNINGS = ("-Wall", "-Wextra")
LOG_NAME = "build.log"


class BuildError(RuntimeError):
    """``fabgen build`` failed; the message says why and what to do."""


class CompilerNotFound(BuildError):
    pass


class CompileError(BuildError):
    def __init__(self, message: str, log: Path):
        super().__init__(message)
        self.log = log


@dataclass(frozen=True)
class Compiler:
    """A C compiler: its executable, the words that followed it in CC/--cc (``ccache gcc``, ``gcc -m32``)
    and its version line."""

    path: str
    version: str
    args: tuple[str, ...] = ()

    @property
    def command(self) -> list[str]:
        return [self.path, *self.args]

    def identity(self) -> str:
        return f"{' '.join(self.command)} ({self.version})"


#: compile time of the generated C, measured with gcc 12 on one core of a 2-core x86-64 machine: at ``-O2``
#: 0.27 MB (the shipped Panda) 2.7 s, 2.0 MB (Tiago's arm, ``fabgen spheres tiago``) 22 s, 14.3 MB (Tiago's arm
#: with a sphere set per link, 90 spheres, 29 pairs) 949 s; ``-O1`` takes about 0.45 of that, ``-O0`` 0.15.
#: :func:`estimate_compile_seconds` is the fit ``t = 1.5 + k (2.2 x + 4.5 x^2)`` (x the C size in MB)
COMPILE_LINEAR_S, COMPILE_QUADRATIC_S, COMPILE_FIXED_S = 2.2, 4.5, 1.5
COMPILE_LEVEL_SHARE = {"-O0": 0.15, "-O1": 0.45, "-Og": 0.45}
#: ``fabgen build`` says how long the compile will take from this estimate on [s]
LONG_COMPILE_S = 30.0


def estimate_compile_seconds(c_bytes: int, flags: Sequence[str]) -> float:
    """About how long compiling ``c_bytes`` of generated C takes with ``flags`` (:data:`COMPILE_LINEAR_S`; the
    time grows faster than the size: a CasADi function is one C function, and the optimizer's passes over it
    are superlinear). Machines differ by 2x or more; it is meant to tell seconds from minutes from hours."""
    x = c_bytes / 1e6
    level = next((f for f in reversed(list(flags)) if f.startswith("-O")), "-O0")
    share = COMPILE_LEVEL_SHARE.get(level, 1.0)
    return COMPILE_FIXED_S + share * (COMPILE_LINEAR_S * x + COMPILE_QUADRATIC_S * x * x)


def parse_opt(opt: str | Sequence[str]) -> list[str]:
    """Optimization flags from a string (``"-O1"``, ``"-O2 -march=native"``) or a sequence."""
    flags = shlex.split(opt) if isinstance(opt, str) else [str(f) for f in opt]
    if not flags:
        raise BuildError("opt is empty; give compiler optimization flags such as -O1")
    bad = [f for f in flags if not f.startswith("-")]
    if bad:
        raise BuildError(f"opt {bad} are not compiler flags; give flags such as -O1 or '-O2 -march=native'")
    return flags


@functools.lru_cache(maxsize=8)
def _version_of(command: tuple[str, ...]) -> str:
    try:
        out = subprocess.run([*command, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise CompilerNotFound(f"C compiler {' '.join(command)} does not run ({e}); install gcc or clang, or set "
                               "CC") from None
    first = (out.stdout or out.stderr).strip().splitlines()
    return first[0] if first else "unknown version"


def find_compiler(cc: str | None = None) -> Compiler:
    """The C compiler to use: ``cc``, else ``$CC``, else ``cc``/``gcc`` on the PATH."""
    candidates = [cc] if cc else ([os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc"])
    for c in candidates:
        words = shlex.split(c)
        path = shutil.which(words[0]) if words else None
        if path:
            return Compiler(path, _version_of((path, *words[1:])), tuple(words[1:]))
    where = "the cc argument" if cc else ("$CC" if os.environ.get("CC") else "the PATH (cc, gcc)")
    raise CompilerNotFound(f"no C compiler found ({', '.join(map(repr, candidates))} from {where}); install one "
                           "(e.g. `apt-get install gcc`) or pass --cc / set CC to its path")


def _run_all(cmds: list[list[str]], log, cwd: Path) -> list[int]:
    procs = []
    for cmd in cmds:
        log.write("$ " + shlex.join(cmd) + "\n")
        procs.append(subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    codes = []
    for cmd, p in zip(cmds, procs):
        out, _ = p.communicate()
        if out:
            log.write(f"--- output of {os.path.basename(cmd[-1])} ---\n{out}")
        codes.append(p.returncode)
    log.flush()
    return codes


def compile_library(out_dir: Path, name: str, sources: Sequence[Path], *, compiler: Compiler,
                    opt: Sequence[str]) -> tuple[Path, float]:
    """Compile ``sources`` (with :data:`WARNINGS`) into ``out_dir/lib<name>.so``; returns (path, seconds)."""
    t0 = time.perf_counter()
    log_path = out_dir / LOG_NAME
    lib = out_dir / f"lib{name}.so"
    objs = [out_dir / (s.stem + ".o") for s in sources]
    with log_path.open("w") as log:
        log.write(f"compiler: {compiler.identity()}\n")
        cmds = []
        for src, obj in zip(sources, objs):
            cmds.append([*compiler.command, *BASE_FLAGS, *opt, *WARNINGS, "-c", "-o", str(obj), str(src)])
        try:
            codes = _run_all(cmds, log, out_dir)
        except OSError as e:
            raise CompilerNotFound(f"cannot run the C compiler {compiler.identity()}: {e}") from None
        if any(codes):
            failed = [s.name for s, c in zip(sources, codes) if c]
            raise CompileError(f"compiling {', '.join(failed)} failed with {compiler.path}; the compiler output "
                               f"is in {log_path}", log_path)
        tmp = lib.with_name(lib.name + ".tmp")
        link = [*compiler.command, "-shared", f"-Wl,-soname,{lib.name}", "-o", str(tmp), *map(str, objs), "-lm"]
        if _run_all([link], log, out_dir)[0]:
            raise CompileError(f"linking {lib.name} failed with {compiler.path}; the linker output is in {log_path}",
                               log_path)
        # replace, never overwrite in place: a process that has the old library mapped keeps working
        tmp.replace(lib)
        log.write(f"ok: {lib} in {time.perf_counter() - t0:.2f} s\n")
    return lib, time.perf_counter() - t0
