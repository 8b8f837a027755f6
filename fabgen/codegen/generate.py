"""CasADi C generation of a planner tree: the first step of ``fabgen build``.

Input: a :class:`fabgen.fabric.PlannerTree` (its ``.function`` has exactly the inputs and outputs of
:func:`fabgen.layout.planner_layout`; its ``.stages`` are the pieces the C library runs). Output:
``<name>_tree.c`` and ``<name>_tree.h`` in the build folder, holding the CasADi functions

* ``<name>_kinematics``: ``(q, qdot) -> (points, jacobians)``, every task point's position, velocity, Jacobian
  and ``Jdot qdot`` (:class:`fabgen.fabric.tree.Stages`),
* ``<name>_<kind>_leaf`` per world kind with slots (``obstacles``, ``planes``, ``boxes``): one collision sphere
  against one slot, which the wrapper loops over the slots in use and reduces per sphere, and
  ``<name>_<kind>_gate``, which tells the wrapper where a leaf recedes and may be skipped (for leaf formulas
  whose energy vanishes when receding, the default ones),
* ``<name>_root``: the task points and the per-sphere obstacle sums -> ``qddot`` and the diagnostics,
* ``<name>_fk``: ``q -> goal``, the goal vector at which a configuration has zero attractor error
  (end-effector position, then the tool axis direction when the spec has an orientation goal),
* ``<name>_base_velocity`` for a base with a velocity map ``qdot = J(q) u`` (:mod:`fabgen.bases`): ``(q, qdot)
  -> (J(q) u)[:3]``, the base's world velocity, from the same CasADi ``J`` as the tree,

and a :class:`GeneratedCode` record with their work-array sizes, which the C wrapper shares (one stage runs at
a time): none of them grows with the number of slots, so neither does the code nor the stack.

CasADi's generated code is reentrant: it keeps no mutable global state (``*_checkout`` returns 0 and the
``mem`` argument is unused for SX functions), constants are ``static const``, and every scratch value lives
in the caller's ``arg``/``res``/``iw``/``w`` arrays or in local variables. :func:`check_reentrant` verifies
that on the generated text, so a future CasADi version that changes it fails loudly at build time.

The tree source compiles without warnings under ``-Wall -Wextra`` (and ``-pedantic``): :data:`TREE_PRELUDE`,
prepended to it, switches off the one warning that CasADi's calling convention raises, for that file only.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca

from ..fabric.braking import BRAKING_MARGIN, RHO_ON
from ..fabric.leaves.distance import NO_DISTANCE
from ..fabric.leaves.obstacles import CAPSULE_SUM_FIELDS, CAPSULE_SUM_SIZE, fields_size, sum_offsets
from ..fabric.tree import POINT_ROWS, jacobian_rows, root_inputs
from ..world import by_port

#: CodeGenerator options. ``with_export`` off: the library exports only the wrapper API (see the header's
#: ``*_API`` macro); ``verbose`` off: the per-instruction comments would triple the file for no reader.
CODEGEN_OPTIONS: dict[str, Any] = {
    "with_header": True,
    "with_export": False,
    "casadi_real": "double",
    "casadi_int": "int",
    "verbose": False,
}

WORK_FIELDS = ("sz_arg", "sz_res", "sz_iw", "sz_w")

#: Prepended to ``<name>_tree.c``. Every function CasADi generates has the signature of its function interface,
#: ``(arg, res, iw, w, mem)``, whether or not its body uses the work arrays ``iw``, ``w`` or the memory index
#: ``mem`` (an SX function never uses ``mem``), and ``<function>_release(int mem)`` ignores its argument: under
#: ``-Wextra`` each is a ``-Wunused-parameter`` warning. That is the interface, not a
#: defect, so this translation unit alone switches that warning off; every other warning stays on, and the
#: wrapper fabgen writes (``<name>.c``) switches off none.
TREE_PRELUDE = """\
/*
 * fabgen: compiler diagnostics of this CasADi-generated file. Every generated function has CasADi's
 * signature (arg, res, iw, w, mem) whether or not it uses iw, w or mem, and <function>_release(int mem)
 * ignores mem: -Wunused-parameter is switched off here, for this file only, and every other warning stays on.
 */
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#elif defined(_MSC_VER)
#pragma warning(disable : 4100)
#endif

"""


class CodegenError(RuntimeError):
    """The tree cannot be generated as the layout says (a bug in the tree, or an unsupported CasADi)."""


@dataclass
class GeneratedCode:
    """What :func:`generate_c` wrote and what the wrapper needs to know about it.

    ``functions`` maps each role (``kinematics``, ``root``, ``fk``) to its C function, ``leaves`` lists the
    ``{port, function, gate}`` of each world kind's leaf (``gate`` None where every leaf is evaluated), ``work`` has the work sizes of every function and ``stack``
    their maxima (the wrapper's shared work arrays); ``stages`` describes the data between the stages for the
    wrapper (task points, the obstacle spheres and the sum layout).
    """

    functions: dict[str, str]
    leaves: list[dict[str, str | None]]
    stages: dict[str, Any]
    source: Path
    header: Path
    work: dict[str, dict[str, int]]
    n_instructions: int
    c_bytes: int
    seconds: float
    casadi_version: str = field(default_factory=lambda: ca.__version__)

    @property
    def stack(self) -> dict[str, int]:
        """The largest of each work size over the functions (one runs at a time)."""
        return {f: max(w[f] for w in self.work.values()) for f in WORK_FIELDS}

    def to_dict(self) -> dict[str, Any]:
        return {"functions": dict(self.functions), "leaves": [dict(x) for x in self.leaves],
                "stages": self.stages, "source": self.source.name, "header": self.header.name, "work": self.work,
                "stack": self.stack, "n_instructions": self.n_instructions, "c_bytes": self.c_bytes,
                "options": dict(CODEGEN_OPTIONS)}


def check_signature(fn: ca.Function, layout) -> None:
    """Raise :class:`CodegenError` unless ``fn`` has the layout's inputs and outputs (names, dense sizes)."""
    def ports(kind: str, n: int, name_of, sparsity_of, expected) -> None:
        got = [name_of(i) for i in range(n)]
        want = [p.name for p in expected]
        if got != want:
            raise CodegenError(f"tree function {fn.name()} has {kind}s {got}, the layout says {want}")
        for i, p in enumerate(expected):
            sp = sparsity_of(i)
            if (sp.size1(), sp.size2()) != (p.size, 1) or not sp.is_dense():
                raise CodegenError(f"tree function {fn.name()}: {kind} {p.name} is {sp.size1()}x{sp.size2()} "
                                   f"({'dense' if sp.is_dense() else 'sparse'}), the layout says a dense "
                                   f"{p.size}x1 column")
    ports("input", fn.n_in(), fn.name_in, fn.sparsity_in, layout.inputs)
    ports("output", fn.n_out(), fn.name_out, fn.sparsity_out, layout.outputs)


def _rename(fn: ca.Function, new_name: str) -> ca.Function:
    """``fn`` under the C symbol ``new_name``: an SX function re-evaluated on its own symbols (the same
    instructions, no extra call), another function wrapped in an MX function with one call node."""
    if fn.name() == new_name:
        return fn
    args = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
    return ca.Function(new_name, args, fn.call(args), fn.name_in(), fn.name_out())


def parse_work_sizes(header_text: str, function: str) -> dict[str, int]:
    """The ``<function>_SZ_ARG/RES/IW/W`` macros of a CasADi-generated header."""
    sizes = {}
    for f in WORK_FIELDS:
        m = re.search(rf"^#define {re.escape(function)}_{f.upper()} (\d+)\s*$", header_text, re.M)
        if m is None:
            raise CodegenError(f"CasADi {ca.__version__} did not write #define {function}_{f.upper()} in the "
                               "generated header; fabgen needs CasADi >= 3.6")
        sizes[f] = int(m.group(1))
    return sizes


#: a file-scope declaration that is neither const nor a function: mutable global state
_MUTABLE_GLOBAL = re.compile(r"^(?:static\s+)?(?!const\b)(?:unsigned\s+)?(?:casadi_real|casadi_int|double|float|int|"
                             r"long|char)\b[^(]*?(?:=|;)\s*$", re.M)


def check_reentrant(c_text: str) -> None:
    """Raise :class:`CodegenError` if generated C has mutable globals or allocates memory."""
    bad = [m.group(0).strip() for m in _MUTABLE_GLOBAL.finditer(c_text)]
    if bad:
        raise CodegenError("the generated C has mutable global state, which would make the library "
                           f"unsafe to share between threads: {bad[:3]}")
    for fn in ("malloc", "calloc", "realloc", "free"):
        if re.search(rf"\b{fn}\s*\(", c_text):
            raise CodegenError(f"the generated C calls {fn}(); the planner must not allocate")


def _fields(fields: tuple[tuple[str, int, str], ...]) -> list[dict[str, Any]]:
    at = sum_offsets(fields)
    return [{"name": n, "offset": at[n], "size": size, "reduction": red} for n, size, red in fields]


def stage_description(tree) -> dict[str, Any]:
    """What the wrapper needs to know about the data between the stages (manifest ``codegen.stages``): the task
    points, the obstacle spheres and capsules with their sum layouts, the base velocity's reads."""
    st = tree.stages
    spheres = [{"point": k, "radius": r} for k, r in st.obstacle_spheres]
    for sphere, budget in zip(spheres, st.budgets):   # a planner with braking spheres: every sphere's budget
        sphere["brake"] = budget
    d = {"n_points": st.n_points, "point_rows": POINT_ROWS, "jacobian_rows": jacobian_rows(tree.robot.dof),
         "obstacle_spheres": spheres, "sum_size": fields_size(st.sum_fields),
         "no_distance": NO_DISTANCE, "sum_fields": _fields(st.sum_fields),
         "base_velocity_reads": None if st.base_velocity is None else reads(st.base_velocity)}
    if st.budgets:   # the braking law's constants the header states (fabgen.fabric.braking)
        d["braking"] = {"margin": BRAKING_MARGIN, "rho_on": RHO_ON}
    if tree.spec.influence is not None and (st.leaves or st.capsule_leaves):
        d["influence"] = tree.spec.influence
        # the C broad phase: only where a kind with leaves is bounded (planes alone skip nothing)
        d["broad_phase"] = any(by_port(port).c_bound is not None for port, _, _ in (*st.leaves, *st.capsule_leaves))
    if tree.spec.collision_capsules:
        d.update(obstacle_capsules=[{"points": [a, b], "radius": r} for a, b, r in st.obstacle_capsules],
                 capsule_sum_size=CAPSULE_SUM_SIZE, capsule_sum_fields=_fields(CAPSULE_SUM_FIELDS))
    return d


def reads(fn: ca.Function) -> dict[str, list[int]]:
    """The entries of each input that a Function's outputs depend on (its Jacobian's sparsity), by input name:
    what the wrapper checks for NaN and infinity before it calls the Function."""
    out = {}
    for i in range(fn.n_in()):
        used = set()
        for j in range(fn.n_out()):
            used |= {c for _, c in zip(*fn.jac_sparsity(j, i).get_triplet())}
        out[fn.name_in(i)] = sorted(used)
    return out


def check_root_signature(root: ca.Function, tree) -> None:
    """Raise :class:`CodegenError` unless the root stage has the inputs of
    :func:`fabgen.fabric.tree.root_inputs` and the layout's outputs."""
    got_in = tuple(root.name_in())
    got_out = [root.name_out(i) for i in range(root.n_out())]
    want_in = root_inputs(tree.spec)
    if got_in != want_in or got_out != [p.name for p in tree.layout.outputs]:
        raise CodegenError(f"root stage {root.name()} has inputs {list(got_in)} and outputs {got_out}; "
                           f"expected {list(want_in)} and {[p.name for p in tree.layout.outputs]}")


def check_dense(fn: ca.Function) -> None:
    """Raise :class:`CodegenError` unless every input and output of a stage is dense (the wrapper passes and
    reads whole arrays; CasADi writes only the structural nonzeros of a sparse output)."""
    sparse = [fn.name_in(i) for i in range(fn.n_in()) if not fn.sparsity_in(i).is_dense()]
    sparse += [fn.name_out(i) for i in range(fn.n_out()) if not fn.sparsity_out(i).is_dense()]
    if sparse:
        raise CodegenError(f"stage {fn.name()} has sparse ports {sparse}; the wrapper needs dense ones")


def generate_c(tree, out_dir: Path, name: str) -> GeneratedCode:
    """Write ``<name>_tree.c`` and ``<name>_tree.h`` for ``tree`` into ``out_dir``."""
    t0 = time.perf_counter()
    check_signature(tree.function, tree.layout)
    st = tree.stages
    check_root_signature(st.root, tree)
    kinematics = _rename(st.kinematics, f"{name}_kinematics")
    root = _rename(st.root, f"{name}_root")
    leaves = [(port, _rename(leaf, f"{name}_{port}_leaf"), gate and _rename(gate, f"{name}_{port}_gate"))
              for port, leaf, gate in st.leaves]
    capsule_leaves = [(port, _rename(leaf, f"{name}_{port}_capsule_leaf"),
                       gate and _rename(gate, f"{name}_{port}_capsule_gate")) for port, leaf, gate in st.capsule_leaves]
    fk_fn = tree.goal_function(f"{name}_fk")
    base_velocity = None if st.base_velocity is None else _rename(st.base_velocity, f"{name}_base_velocity")
    out_dir.mkdir(parents=True, exist_ok=True)
    basename = f"{name}_tree"
    cg = ca.CodeGenerator(f"{basename}.c", dict(CODEGEN_OPTIONS))
    functions = [kinematics, *(fn for _, leaf, gate in leaves + capsule_leaves for fn in (leaf, gate) if fn is not None),
                 root,
                 fk_fn, *([base_velocity] if base_velocity is not None else [])]
    for fn in functions:
        check_dense(fn)
        cg.add(fn)
    # CodeGenerator writes into a prefix folder; keep everything in the build folder.
    cg.generate(str(out_dir) + "/")
    source, header = out_dir / f"{basename}.c", out_dir / f"{basename}.h"
    c_text, h_text = TREE_PRELUDE + source.read_text(), header.read_text()
    source.write_text(c_text)
    check_reentrant(c_text)
    work = {fn.name(): parse_work_sizes(h_text, fn.name()) for fn in functions}
    n_instr = getattr(tree, "n_instructions", None)
    if not isinstance(n_instr, int):
        n_instr = tree.function.n_instructions()
    roles = {"kinematics": kinematics.name(), "root": root.name(), "fk": fk_fn.name()}
    if base_velocity is not None:
        roles["base_velocity"] = base_velocity.name()
    stages = stage_description(tree)
    if capsule_leaves:
        stages["capsule_leaves"] = [{"port": port, "function": leaf.name(), "gate": gate.name() if gate else None}
                                    for port, leaf, gate in capsule_leaves]
    return GeneratedCode(roles,
                         [{"port": port, "function": leaf.name(), "gate": gate.name() if gate else None}
                          for port, leaf, gate in leaves], stages,
                         source, header, work, n_instr, source.stat().st_size, time.perf_counter() - t0)
