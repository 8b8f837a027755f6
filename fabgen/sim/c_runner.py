"""The episode in C: the library that runs a whole episode of a compiled planner without returning to Python
between physics steps, how it is built, found and checked.

The runner (``templates/episode_runner.c.j2``) is the Python episode of :mod:`fabgen.sim.episode` stage for
stage: it records each state, calls the planner library's ``<name>_compute_packed`` on the step's packed inputs,
writes the actuators' commands (ideal servo, hardware controller, mobile base), moves the scripted obstacles,
steps MuJoCo and counts the contacts. Python prepares the episode (the packed world of every step, the hardware
controller's noise) and computes the metrics from the trajectory, as for the Python episode. One library serves
every planner and scene: it takes the planner's function pointer, MuJoCo's ``mjModel`` and ``mjData`` (the
simulator's own, ``MjModel._address``) and the simulator's buffers.

**Building.** It is rendered with the mobile base types' C (:attr:`fabgen.bases.BaseType.c_episode`) and compiled
with the system C compiler (:func:`fabgen.codegen.compile.find_compiler`) against the headers of the installed
MuJoCo wheel (``mujoco/include``) and linked to its ``libmujoco``, once per (source, compiler, MuJoCo; the source
known by :func:`source_key`, the digest of what renders it, so that a cache hit renders nothing): into
fabgen's cache folder (:func:`fabgen.cache.cache_dir`, ``episode/<digest>/``). A
build is written next to its final name and renamed into place, so processes that build at once never read a
partial library. ``-ffp-contract=off``: no fused multiply-adds, the arithmetic of numpy's.

**Checked at load.** The library's header version (``mjVERSION_HEADER``), the version of the ``libmujoco`` it
runs with (``mj_version()``) and the Python wheel's ``mujoco.mj_version()`` must be one number, and its
``fabgen_episode`` struct the size of :class:`EpisodeStruct`; otherwise it is refused (:class:`RunnerError`).

:func:`runner` gives the loaded library (built on first use), or raises :class:`RunnerError` with the reason
(no C compiler, a compile error, a version mismatch); :func:`runner_or_none` gives ``None`` and keeps the reason
(:func:`unavailable_reason`), for the simulator's automatic choice.
"""

from __future__ import annotations

import ctypes
import hashlib
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import mujoco

from ..bases import BASE_KINDS, base_type
from ..cache import cache_dir

#: the template of the runner's C
TEMPLATE = "episode_runner.c.j2"
#: compiler flags of the runner: the planner's optimization, C11 (thread-local), no contraction into FMA, and
#: unwind tables (an error handler installed before the runner's, such as the Python bindings', may throw a C++
#: exception through the runner's handler)
FLAGS = ("-std=c11", "-O2", "-fno-math-errno", "-ffp-contract=off", "-fexceptions", "-fPIC", "-shared",
         "-fvisibility=hidden", "-Wall", "-Wextra")
#: why an episode in C ended early (``fabgen_episode.failure``)
FAILURES = {"PLANNER_STATUS": 1, "NONFINITE_OUTPUT": 2, "CONTACT": 3, "UNKNOWN_CONTACT": 4, "MUJOCO_ERROR": 5}
ERROR_SIZE = 256


class RunnerError(RuntimeError):
    """The episode runner cannot be built or loaded (the message says why and what to do)."""


@dataclass(frozen=True)
class Field:
    """One field of the ``fabgen_episode`` struct: its name, C type (``T *`` pointers, ``char[N]``) and meaning."""

    name: str
    ctype: str
    doc: str

    @property
    def declaration(self) -> str:
        if self.ctype.startswith("char["):
            return f"char {self.name}{self.ctype[4:]}"
        star = self.ctype.endswith("*")
        return f"{self.ctype}{'' if star else ' '}{self.name}"

    @property
    def ctypes_type(self):
        if self.ctype.startswith("char["):
            return ctypes.c_char * int(self.ctype[5:-1])
        if self.ctype.endswith("*") or self.ctype == "fabgen_planner_fn":
            return ctypes.c_void_p
        return {"int": ctypes.c_int, "double": ctypes.c_double}[self.ctype]


#: the struct, the one definition of both its C (the template) and its ctypes Structure
FIELDS: tuple[Field, ...] = (
    Field("model", "const mjModel *", "the compiled scene"),
    Field("data", "mjData *", "its data, stepped in place"),
    Field("planner", "fabgen_planner_fn", "the planner library's compute_packed"),
    Field("steps", "int", "control periods of the episode, T"),
    Field("substeps", "int", "physics steps per control period"),
    Field("dt", "double", "control period [s]"),
    Field("dof", "int", "joints: qpos[0..dof), qvel[0..dof)"),
    Field("n_velocity", "int", "entries of the planner's velocity and output"),
    Field("inputs", "double *", "the planner's packed inputs (params set)"),
    Field("counts", "const int *", "the world kinds' row counts"),
    Field("outputs", "double *", "the planner's packed outputs, qddot first"),
    Field("q_offset", "int", "where q goes in inputs"),
    Field("velocity_offset", "int", "where the velocity input goes"),
    Field("world", "const double *", "(world_rows, world_size) inputs per step"),
    Field("world_offset", "int", "where a world row goes in inputs"),
    Field("world_size", "int", "doubles per world row (0: none change)"),
    Field("world_rows", "int", "rows of world: T + 1, or 1 for every step"),
    Field("status_contact", "int", "ERR_CONTACT, passed on as success"),
    Field("rec_q", "double *", "(T + 1, dof) joint positions"),
    Field("rec_qdot", "double *", "(T + 1, dof) joint velocities"),
    Field("rec_qddot", "double *", "(T, n_velocity) the planner's outputs"),
    Field("rec_ee", "double *", "(T + 1, 3) the goal link's position"),
    Field("rec_spheres", "double *", "(T + 1, S, 3) the sphere sites"),
    Field("rec_capsules", "double *", "(T + 1, n_capsule_sites, 3)"),
    Field("rec_u", "double *", "(T + 1, n_velocity) u on a mobile base"),
    Field("rec_pen", "double *", "(T,) deepest contact per period [m]"),
    Field("rec_times", "double *", "(T,) wall time of each planner call [s]"),
    Field("rec_slip", "double *", "(T,) largest slip per period, or NULL"),
    Field("goal_body", "int", "body of the goal link"),
    Field("sphere_sites", "const int *", "(S,) sites of the collision spheres"),
    Field("n_spheres", "int", "S"),
    Field("capsule_sites", "const int *", "the capsules' end sites"),
    Field("n_capsule_sites", "int", "two per collision capsule"),
    Field("mocap", "const double *", "(T substeps + 1, n_mocap, 3) positions"),
    Field("n_mocap", "int", "moving obstacles (mocap bodies)"),
    Field("hardware", "int", "1: the hardware controller"),
    Field("latency", "int", "its latency L [control periods]"),
    Field("e_q", "const double *", "(T, dof) noise of the measured q"),
    Field("e_qdot", "const double *", "(T, dof) noise of the measured qdot"),
    Field("commands", "double *", "(L + 1, dof) the commands in flight"),
    Field("q_meas", "double *", "(dof,) the measured q"),
    Field("qdot_meas", "double *", "(dof,) the measured qdot"),
    Field("base_type", "int", "0: no mobile base; i: the i-th of BASES"),
    Field("n_base", "int", "u's base entries"),
    Field("base_qpos", "const int *", "(3,) qpos of base_x, base_y, base_yaw"),
    Field("base_dofs", "const int *", "(3,) their qvel"),
    Field("base_actuators", "const int *", "(3,) their servos"),
    Field("arm_ctrl", "const int *", "the arm's servos, in joint order"),
    Field("base_offset", "double", "the reference point's offset [m]"),
    Field("base_bound", "const double *", "(n_base,) bounds of the base command"),
    Field("timestep", "double", "the physics step [s]"),
    Field("u", "double *", "(n_velocity,) the planner's velocity input"),
    Field("u_cmd", "double *", "(n_velocity,) the command u + dt udot"),
    Field("geom_label", "const int *", "(ngeom,) contact label of each geom"),
    Field("geom_robot", "const unsigned char *", "(ngeom,) 1: a robot geom"),
    Field("n_robot_labels", "int", "robot labels: 0 .. n_robot_labels - 1"),
    Field("n_labels", "int", "every label"),
    Field("pair_steps", "int *", "(n_robot_labels, n_labels) steps in contact"),
    Field("pair_stamp", "int *", "(n_robot_labels, n_labels) last step counted"),
    Field("contact_steps", "int", "physics steps with a contact so far"),
    Field("contact_limit", "int", "contact steps past which it fails"),
    Field("physics_step", "int", "contact steps stamped so far"),
    Field("status", "int", "the planner's last status (ERR_CONTACT as 0)"),
    Field("failure", "int", "0, or why the episode ended early"),
    Field("n_steps", "int", "once done: the last state recorded"),
    Field("done", "int", "1: the episode has ended"),
    Field("error", f"char[{ERROR_SIZE}]", "a MuJoCo error's message"),
)


class EpisodeStruct(ctypes.Structure):
    """``fabgen_episode`` (the runner's C struct), field for field from :data:`FIELDS`."""

    _fields_ = [(f.name, f.ctypes_type) for f in FIELDS]


def mobile_bases() -> list:
    """The mobile base types the runner has C for (their :attr:`~fabgen.bases.BaseType.c_episode`), in order
    (``fabgen_episode.base_type`` is the position + 1); a type without runs its episodes in Python."""
    return [base_type(name) for name in BASE_KINDS if base_type(name).mobile and base_type(name).c_episode]


def source(fields: tuple[Field, ...] = FIELDS) -> str:
    """The runner's C source (with the struct of ``fields``: :data:`FIELDS`, or another one a test compiles to
    see it refused)."""
    from ..codegen.render import render_template

    return render_template(TEMPLATE, {"fields": fields, "bases": mobile_bases(), "failures": FAILURES,
                                      "mujoco_version": mujoco.__version__})


def source_key(fields: tuple[Field, ...] = FIELDS) -> str:
    """A digest of what :func:`source` renders, without rendering it (no jinja2 on a cache hit): the template's,
    the renderer's (its filters) and this module's text (the context :func:`source` builds, the fields' C), the
    context itself (the struct's fields, each mobile base type's C, the failure codes, the MuJoCo version) and
    jinja2's version (its built-in filters)."""
    from importlib.metadata import version

    from ..sources import PACKAGE, templates_dir

    bases = [(b.name, sorted(b.c_episode.items())) for b in mobile_bases()]
    h = hashlib.sha256()
    try:
        texts = [(templates_dir() / TEMPLATE).read_bytes(), (PACKAGE / "codegen" / "render.py").read_bytes(),
                 Path(__file__).read_bytes()]
    except OSError as e:
        raise RunnerError(f"the episode runner's sources cannot be read ({e}); reinstall fabgen, or run episodes "
                          "in Python (engine='python')") from None
    for part in (*texts, repr((fields, bases, sorted(FAILURES.items()), mujoco.__version__,
                               version("jinja2"))).encode()):
        h.update(hashlib.sha256(part).digest())
    return h.hexdigest()


def _mujoco_paths() -> tuple[Path, Path]:
    """The wheel's header folder and its libmujoco."""
    root = Path(mujoco.__file__).resolve().parent
    libs = sorted(root.glob("libmujoco.so*")) + sorted(root.glob("libmujoco*.dylib"))
    include = root / "include"
    if not (include / "mujoco" / "mujoco.h").is_file() or not libs:
        raise RunnerError(f"the MuJoCo wheel in {root} has no headers (include/mujoco) or no libmujoco; the episode "
                          "in C needs both: reinstall mujoco from PyPI, or run episodes in Python (engine='python')")
    return include, libs[0]


def build(directory: Path | None = None, fields: tuple[Field, ...] = FIELDS) -> Path:
    """The runner's library, compiled if its build is not in the cache (``directory``, else
    :func:`fabgen.cache.cache_dir`; module docstring); returns its path. ``fields``: as for :func:`source`."""
    from ..codegen.compile import BuildError, find_compiler

    try:
        compiler = find_compiler()
    except BuildError as e:
        raise RunnerError(f"the episode in C needs a C compiler: {e}") from None
    include, lib = _mujoco_paths()
    key = hashlib.sha256("\0".join([source_key(fields), compiler.identity(), " ".join(FLAGS), mujoco.__version__,
                                    str(lib)]).encode()).hexdigest()[:20]
    out = (directory or cache_dir()) / "episode" / key
    target = out / "libfabgen_episode.so"
    if target.is_file():
        return target
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunnerError(f"cannot create the episode runner's cache folder {out}: {e}; set FABGEN_CACHE_DIR to a "
                          "writable folder") from None
    try:
        # this build's own source and library, renamed into place when done: processes that build at once never
        # read each other's partial files
        with tempfile.NamedTemporaryFile("w", dir=out, prefix=".source-", suffix=".c", delete=False) as src:
            src.write(source(fields))
        with tempfile.NamedTemporaryFile(dir=out, prefix=".build-", suffix=".so", delete=False) as tmp:
            partial = Path(tmp.name)
        cmd = [*compiler.command, *FLAGS, f"-I{include}", "-o", str(partial), src.name, str(lib),
               f"-Wl,-rpath,{lib.parent}", "-lm"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode:
            partial.unlink(missing_ok=True)
            Path(src.name).unlink(missing_ok=True)
            (out / "build.log").write_text(" ".join(cmd) + "\n" + p.stdout + p.stderr)
            raise RunnerError(f"compiling the episode runner failed; the compiler's output is in {out / 'build.log'}")
        Path(src.name).replace(out / "fabgen_episode.c")   # the source beside its library, for a reader
        partial.replace(target)
    except OSError as e:
        raise RunnerError(f"cannot build the episode runner in {out}: {e}; set FABGEN_CACHE_DIR to a writable "
                          "folder") from None
    return target


class Runner:
    """The loaded runner library: :meth:`run` and :meth:`record` of an :class:`EpisodeStruct`.

    Attributes:
        bases: the names of the mobile base types it has C for, in its order (``base_type`` is the position + 1):
            those registered when it was built (:func:`mobile_bases`); a type registered later runs in Python.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        lib = ctypes.CDLL(str(path))
        lib.fabgen_episode_bases.restype = ctypes.c_char_p
        self.bases: tuple[str, ...] = tuple(n for n in lib.fabgen_episode_bases().decode().split(",") if n)
        for name in ("fabgen_episode_header_version", "fabgen_episode_library_version", "fabgen_episode_struct_size"):
            getattr(lib, name).restype = ctypes.c_int
        header, linked, wheel = (lib.fabgen_episode_header_version(), lib.fabgen_episode_library_version(),
                                 mujoco.mj_version())
        if not header == linked == wheel:
            raise RunnerError(f"the episode runner {path} was compiled for MuJoCo {header} and runs with libmujoco "
                              f"{linked}, but Python's mujoco is {wheel}; delete {path.parent} to rebuild it")
        size = lib.fabgen_episode_struct_size()
        if size != ctypes.sizeof(EpisodeStruct):
            raise RunnerError(f"the episode runner {path} has a struct of {size} bytes, fabgen's of "
                              f"{ctypes.sizeof(EpisodeStruct)}; delete {path.parent} to rebuild it")
        self._run = lib.fabgen_episode_run
        self._run.restype, self._run.argtypes = ctypes.c_int, [ctypes.POINTER(EpisodeStruct), ctypes.c_int,
                                                               ctypes.c_int]
        self._record = lib.fabgen_episode_record
        self._record.restype, self._record.argtypes = None, [ctypes.POINTER(EpisodeStruct), ctypes.c_int]
        self._lib = lib

    def run(self, episode: EpisodeStruct, k_begin: int, k_end: int) -> int:
        """Run control periods ``k_begin .. k_end - 1``; the next period to run (the C function's contract)."""
        return self._run(ctypes.byref(episode), k_begin, k_end)

    def record(self, episode: EpisodeStruct, k: int) -> None:
        """Record state ``k`` into the trajectory."""
        self._record(ctypes.byref(episode), k)


_RUNNER: Runner | None = None
_REASON: str | None = None


def runner() -> Runner:
    """The runner library of this process, built and loaded on first use; :class:`RunnerError` if it cannot be."""
    global _RUNNER, _REASON
    if _RUNNER is None:
        try:
            _RUNNER = Runner(build())
        except RunnerError as e:
            _REASON = str(e)
            raise
        except OSError as e:
            _REASON = f"the episode runner cannot be loaded: {e}"
            raise RunnerError(_REASON) from None
    return _RUNNER


def runner_or_none() -> Runner | None:
    """:func:`runner`, or ``None`` once it has failed (:func:`unavailable_reason` says why); it is not retried."""
    if _RUNNER is None and _REASON is not None:
        return None
    try:
        return runner()
    except RunnerError:
        return None


def unavailable_reason() -> str | None:
    """Why :func:`runner` failed in this process, or ``None``."""
    return _REASON
