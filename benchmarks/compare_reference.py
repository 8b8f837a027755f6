"""fabgen against the reference implementation (the ``fabrics`` package, 0.10.0) on the same Panda URDF.

Both planners are built with matched components, in four cumulative stages (joint limits + position
attractor; + sphere obstacles; + self-collision; + tool-axis orientation attractor), and evaluated on the
same seeded states (configuration within the limits, velocity, goal, obstacles near the collision spheres,
every leaf clear of contact), each state with two parameter sets (:data:`PARAMETER_SETS`): Table 1's manual
values, and a random Table 1 vector drawn within the table's bounds (``fabgen.tune.search_space.random_vector``,
seeded), one per state. The parameters are runtime inputs on both sides: fabgen's ``params`` vector (the C
library's), and the reference's symbolic parameters (its formula strings name them with ``sym('k_geo_col')``,
each leaf gets its own copy, all fed the same value). Per stage and parameter set the script reports the
median and the largest relative difference of ``qddot`` (relative: ``max_i |dq_i| / max_i |q_fabgen_i|`` per
state) and the largest absolute one, between fabgen and

* the reference as installed,
* the reference with the sign of its curvature term flipped (its ``DifferentialMap`` defaults to
  ``Jdot_sign = -1``, i.e. pulls with ``- Jdot qdot``; fabgen pulls with ``+ Jdot qdot``, which a
  finite-difference chain rule confirms: ``tests/test_conventions.py``),
* the reference with the flipped sign and ``Spec.Minv = inv(M)`` (installed: ``pinv(M + 1e-6 I)``, which
  is regularized and squares the condition number of ``M``; fabgen solves ``M x = b`` by Cholesky of ``M``),

twice: fabgen's fabric acceleration before its output cap (the tree's ``qddot_fabric``), and fabgen's output
(the C library's, capped at the spec's ``max_acceleration``, which the reference does not have). Per stage and
set it counts the states the cap changes and by how much (``max_i |capped - uncapped| / max_i |uncapped|``).

A dynamic world (:data:`DYNAMIC`, the whole planner, manual values) compares fabgen's fabric acceleration, built
with each of its spec's conventions (``conventions: fabgen``, the default, and ``reference``, whose output is
uncapped), against the reference's dynamic obstacle leaves (``add_dynamic_spherical_obstacle_geometry``) on
moving obstacles (all, or the first only) and its dynamic attractor (``GenericDynamicAttractor``) on a moving
goal, each also at rest (where the reference's dynamic components are also compared with its static ones): the
sizes of the README's departures for moving obstacles and a moving goal. Since the reference sums its dynamic
leaves into one Lagrangian whose energy term is taken against one obstacle's motion for the whole root, its
planner cannot check a moving leaf's own energy terms; those are compared leaf by leaf instead (``leaf
energy``): per collision sphere, the sum over the obstacles of ``[v^T M v, v^T (f - f_le)]`` of each of the
reference's dynamic leaves after its dynamic pull (in the sphere's space, ``v`` its relative velocity ``pdot -
odot``) against the energy terms ``E`` of fabgen's leaves with ``conventions: reference``.

It also times both side by side: fabgen's compiled C step (``templates/bench_planner.c.j2``, as
``bench_planner.py`` does) and its ctypes ``Planner.compute``, the reference's ``compute_action`` from
Python and, with ``--reference-c``, the reference's exported C in a C timing loop.

The reference runs in its own virtual environment (it pins numpy < 2 and pulls forwardkinematics and
others; fabgen's environment stays free of them)::

    python3 -m venv .venv-reference && .venv-reference/bin/pip install fabrics==0.10.0
    .venv/bin/python benchmarks/compare_reference.py [--reference-python .venv-reference/bin/python]
        [--states 500] [--obstacles 3] [--reference-c] [--out DIR]
    .venv/bin/python benchmarks/compare_reference.py --render-only   # the .md again from the JSON, no venv needed

Two processes: this script draws the states and parameter sets and runs fabgen, then runs itself with
``--worker`` under the reference's interpreter (which imports only ``fabrics``, ``casadi`` and ``numpy``);
they exchange a JSON description and ``.npz`` arrays. The reference is evaluated through its CasADi function
(``planner._funs``, mapped over the states), not ``compute_action``, which zeroes an action whose norm is below
1e-6 or above 1e6 (random parameters reach above). Results: ``benchmarks/results/compare_reference.json`` and
``.md`` (``--out`` another folder); the ``.md`` is rendered from the JSON alone (:func:`render_markdown`).

Alignments made on the reference's side (its public building blocks, no change to its code):

* leaf formulas: fabgen's defaults as the reference's formula strings, with Table 1's parameters as symbolic
  parameters. The reference's own defaults differ in values and put the switch ``s(xdot)`` in the geometry
  of obstacle and self-collision leaves; fabgen puts it in the Finsler energy of every family;
* damper: the reference's ``damper_beta``/``damper_eta`` strings with the parameters ``alpha_b, r_shift,
  B_max, B_min, ex_factor`` and fabgen's ``0.5 L_ex`` in ``s_eta`` (the reference's default has 0.9/2);
  base energy ``0.5 m_base |qdot|^2``, fed ``max(m_base, 1e-3)`` (fabgen's clamp, applied inside its planner);
* collision spheres: one reference leaf per fabgen sphere, on an expression of the reference's own
  forward kinematics (``forwardkinematics``, from the same URDF) with the sphere's offset, each sphere
  with its own radius parameter (the reference's helpers key radii by link name, and fabgen's Panda has
  three spheres on ``panda_link5``); each self-collision leaf named by both spheres (the reference's
  ``SelfCollisionLeaf`` names a leaf by its first link only, which would give two leaves one parameter name);
* orientation: the reference's ``GenericAttractor`` on the tool-axis tip ``R_ee a l`` with the goal
  ``l d_goal`` (its sub-goal helper only takes differences of link origins);
* attractor weight: none needed. Both use the Lagrangian ``xdot^T G xdot`` (metric ``2 G``) with the
  weight on the potential only (``f = 2 w G grad psi``), so ``w_goal_position``/``w_goal_orientation``
  go to the reference's ``weight_goal_0``/``weight_goal_1`` unchanged.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
#: (name, obstacles, self-collision, orientation); joint limits and the position attractor are always on
STAGES = (("limits + attractor", False, False, False), ("+ obstacles", True, False, False),
          ("+ self-collision", True, True, False), ("+ orientation", True, True, True))
#: reference variants: (name, Jdot_sign, exact inverse: Spec.Minv = inv(M) instead of pinv(M + 1e-6 I))
VARIANTS = (("as installed", -1, False), ("Jdot flipped", 1, False), ("Jdot flipped, inv(M)", 1, True))
#: the dynamic cases, on the whole planner (the last stage) with Table 1's manual values: (name, reference
#: components, how many obstacles move (the first ones; None: all), whether the goal moves): moving obstacles
#: (velocity ~ N(0, 0.3^2) m/s, acceleration ~ N(0, 1) m/s^2 per axis) against the reference's dynamic obstacle
#: leaves; a moving goal (velocity ~ N(0, 0.1^2), acceleration ~ N(0, 0.3^2)) and a goal at rest against its
#: dynamic attractor
DYNAMIC = (("moving obstacles", "obstacles", None, False), ("one moving obstacle", "obstacles", 1, False),
           ("obstacles at rest, dynamic leaves", "obstacles", 0, False),
           ("moving goal", "goal", 0, True), ("goal at rest, dynamic attractor", "goal", 0, False))
#: fabgen's spec conventions compared in the dynamic world (``conventions:``)
CONVENTIONS = ("fabgen", "reference")
#: the parameter sets every state is evaluated with: Table 1's manual values, and a random Table 1 vector per state
PARAMETER_SETS = ("manual", "random")
TIMING_STATES = 64
#: every leaf's task variable at least this far from contact in the drawn states (fabgen evaluates nearer leaves at its floor x = 0.01)
MIN_CLEARANCE = 0.05


# ---------------------------------------------------------------------------------------------------------
# reference side (runs under the reference's interpreter: no fabgen import here)
# ---------------------------------------------------------------------------------------------------------
def _formulas() -> dict:
    """The reference's configuration strings carrying fabgen's formulas, each Table 1 parameter a symbolic
    parameter (``sym('k_geo_col')``: the reference names it ``k_geo_col_<leaf>`` in a leaf, ``..._damper`` in
    the damper, ``m_base`` in the base energy; :func:`_parameter_inputs` feeds them)."""
    s = "(-0.5 * (ca.sign(xdot) - 1))"
    geo = lambda k: f"-sym('k_geo_{k}') / (x ** sym('beta_geo_{k}')) * xdot ** 2"
    fin = lambda k: f"sym('k_fin_{k}') / (x ** sym('beta_fin_{k}')) * {s} * xdot ** 2"
    return {
        "forcing_type": "speed-controlled",
        "base_energy": "0.5 * sym('m_base') * ca.dot(xdot, xdot)",
        "collision_geometry": geo("col"), "collision_finsler": fin("col"),
        "self_collision_geometry": geo("self"), "self_collision_finsler": fin("self"),
        "limit_geometry": geo("limit"), "limit_finsler": fin("limit"),
        "damper_beta": ("0.5 * (ca.tanh(-sym('alpha_b') * (ca.norm_2(x) - sym('r_shift'))) + 1) * sym('B_max') "
                        "+ sym('B_min') + ca.fmax(0, sym('a_ex') - sym('a_le'))"),
        "damper_eta": "0.5 * (ca.tanh(-0.5 * ca.dot(xdot, xdot) * (1 - sym('ex_factor')) - 0.5) + 1)",
    }


def _parameter_inputs(names: list[str], values: dict) -> dict:
    """The reference function's inputs that carry a Table 1 parameter, with its value: an input named as the
    parameter, or as it with a leaf's or the damper's suffix (the longest matching name wins)."""
    out = {}
    for n in names:
        match = [p for p in values if n == p or n.startswith(p + "_")]
        if match:
            out[n] = values[max(match, key=len)]
    return out


def _reference_planner(desc: dict, stage: tuple, jdot_sign: int, exact_inverse: bool, motion: tuple[str, ...] = ()):
    """The reference planner of one stage, built from its public components; with ``"obstacles"`` in ``motion``
    its dynamic obstacle leaves (``x_obst_dynamic_j`` with velocity and acceleration), with ``"goal"`` its
    dynamic attractor on the position goal (``x_ref_goal_0_leaf`` ...)."""
    import casadi as ca
    import fabrics.diffGeometry.diffMap as diff_map
    import fabrics.diffGeometry.spec as spec_module
    from fabrics.components.energies.execution_energies import ExecutionLagrangian
    from fabrics.components.leaves.attractor import GenericAttractor
    from fabrics.components.leaves.dynamic_attractor import GenericDynamicAttractor
    from fabrics.components.leaves.geometry import SelfCollisionLeaf
    from fabrics.planner.parameterized_planner import ParameterizedFabricPlanner
    from forwardkinematics.urdfFks.generic_urdf_fk import GenericURDFFk

    original = getattr(diff_map.DifferentialMap, "_original_init", diff_map.DifferentialMap.__init__)

    def init(self, phi, variables, **kwargs):
        kwargs.setdefault("Jdot_sign", jdot_sign)
        original(self, phi, variables, **kwargs)

    init._original_init = original
    diff_map.DifferentialMap._original_init = original
    diff_map.DifferentialMap.__init__ = init
    original_minv = getattr(spec_module.Spec, "_original_minv", spec_module.Spec.Minv)
    spec_module.Spec._original_minv = original_minv
    # inv(M): a solve with M itself; the installed pinv(M + 1e-6 I) is regularized and, through the normal
    # equations, squares M's condition number
    spec_module.Spec.Minv = (lambda self: ca.inv(self._M)) if exact_inverse else original_minv

    _, obstacles, self_collision, orientation = stage
    fk = GenericURDFFk(Path(desc["urdf"]).read_text(), root_link=desc["root_link"], end_links=[desc["goal_link"]])
    planner = ParameterizedFabricPlanner(len(desc["q_min"]), fk, **_formulas())
    q = planner.variables.position_variable()
    frames = {}

    def frame(link):
        if link not in frames:
            frames[link] = fk.casadi(q, link, position_only=False)
        return frames[link]

    centres = [frame(s["link"])[:3, 3] + frame(s["link"])[:3, :3] @ ca.DM(s["offset"]) for s in desc["spheres"]]
    moving = [{f"{k}_obst_dynamic_{j}": ca.SX.sym(f"{k}_obst_dynamic_{j}", 3) for k in ("x", "xdot", "xddot")}
              for j in range(desc["n_obstacles"])]
    if obstacles:
        for k, s in enumerate(desc["spheres"]):
            if s["obstacles"]:
                for j in range(desc["n_obstacles"]):
                    if "obstacles" in motion:
                        planner.add_dynamic_spherical_obstacle_geometry(f"obst_dynamic_{j}", f"sphere_{k}",
                                                                        centres[k], moving[j])
                    else:
                        planner.add_spherical_obstacle_geometry(f"obst_{j}", f"sphere_{k}", centres[k])
    if self_collision:
        for i, j in desc["pairs"]:
            leaf = SelfCollisionLeaf(planner.variables, centres[i] - centres[j], f"sphere_{i}", f"sphere_{j}")
            leaf._leaf_name = f"self_collision_sphere_{i}_sphere_{j}"   # its own name: its own parameters
            leaf.set_geometry(planner.config.self_collision_geometry)
            leaf.set_finsler_structure(planner.config.self_collision_finsler)
            planner.add_leaf(leaf)
    for i, limited in enumerate(desc["limited"]):
        if limited:
            planner.add_limit_geometry(i, [desc["q_min"][i], desc["q_max"][i]])
    T_ee = frame(desc["goal_link"])
    maps = [("goal_0", T_ee[:3, 3])]
    if orientation:
        o = desc["orientation"]
        maps.append(("goal_1", T_ee[:3, :3] @ ca.DM(np.asarray(o["axis"]) * o["length"])))
    for k, (name, expr) in enumerate(maps):
        kind = GenericDynamicAttractor if "goal" in motion and k == 0 else GenericAttractor
        attractor = kind(planner.variables, expr, name)
        attractor.set_potential(planner.config.attractor_potential)
        attractor.set_metric(planner.config.attractor_metric)
        planner.add_leaf(attractor, prime_leaf=(k == 0))
    planner.set_execution_energy(ExecutionLagrangian(planner.variables))
    planner.set_speed_control()
    planner.concretize()
    planner.sphere_centres = centres
    return planner, fk


def _reference_inputs(desc: dict, stage: tuple, states: dict, i: int, values: dict, names: list[str]) -> dict:
    """The inputs ``names`` of the reference's function for state ``i`` with the Table 1 values ``values``."""
    o = desc["orientation"]
    kw = {"q": states["q"][i], "qdot": states["qdot"][i], "x_goal_0": states["goal"][i, :3],
          "weight_goal_0": values["w_goal_position"]}
    if stage[3]:
        d = states["goal"][i, 3:6]
        kw.update(x_goal_1=d / np.linalg.norm(d) * o["length"], weight_goal_1=values["w_goal_orientation"])
    if stage[1]:
        for j, (x, y, z, r) in enumerate(states["obstacles"][i]):
            kw[f"x_obst_{j}"], kw[f"radius_obst_{j}"] = np.array([x, y, z]), r
            kw[f"x_obst_dynamic_{j}"], kw[f"radius_obst_dynamic_{j}"] = np.array([x, y, z]), r
            if "obstacle_motion" in states:
                kw[f"xdot_obst_dynamic_{j}"] = states["obstacle_motion"][i, j, :3]
                kw[f"xddot_obst_dynamic_{j}"] = states["obstacle_motion"][i, j, 3:]
    if "goal_motion" in states:
        kw.update(x_ref_goal_0_leaf=states["goal"][i, :3], xdot_ref_goal_0_leaf=states["goal_motion"][i, :3],
                  xddot_ref_goal_0_leaf=states["goal_motion"][i, 3:])
    for k, s in enumerate(desc["spheres"]):
        kw[f"radius_body_sphere_{k}"] = s["radius"]
    kw.update(_parameter_inputs(names, values))
    missing = [n for n in names if n not in kw]
    if missing:
        raise KeyError(f"no value for the reference's inputs {missing}")
    return {n: kw[n] for n in names}


def _set_values(desc: dict, states: dict, parameter_set: str, i: int) -> dict:
    """Table 1 by name for state ``i`` in a parameter set, ``m_base`` clamped as fabgen's planner does."""
    vec = np.asarray(desc["manual"]) if parameter_set == "manual" else states["params_random"][i]
    values = dict(zip(desc["param_names"], map(float, vec)))
    values["m_base"] = max(values["m_base"], desc["m_base_floor"])
    return values


def _evaluate(fn, desc: dict, stage: tuple, states: dict, parameter_set: str, output: str = "action") -> np.ndarray:
    """The reference's action (or another output of ``fn``) on every state (its function mapped over them; no
    zeroing of large actions)."""
    names = fn.name_in()
    rows = [_reference_inputs(desc, stage, states, i, _set_values(desc, states, parameter_set, i), names)
            for i in range(len(states["q"]))]
    args = {n: np.column_stack([np.ravel(r[n]) for r in rows]) for n in names}
    out = fn.map(len(rows))(**args)
    return np.array(out[output]).T


def _leaf_energy_function(planner, desc: dict, centres: list):
    """``E``: per collision sphere that checks obstacles, the sum over the obstacles of ``[v^T M v, v^T (f -
    f_le)]`` of each of the reference's dynamic obstacle leaves pulled through its sphere map and its dynamic
    map (``v = pdot - odot``, the Lagrangian's relative velocity there), as a Function of the planner's inputs."""
    import casadi as ca
    from fabrics.diffGeometry.energized_geometry import WeightedGeometry

    q, qdot = planner.variables.position_variable(), planner.variables.velocity_variable()
    rows = []
    for k, s in enumerate(desc["spheres"]):
        if not s["obstacles"]:
            continue
        total = ca.SX.zeros(2)
        for j in range(desc["n_obstacles"]):
            leaf = planner.leaves[f"obst_dynamic_{j}_sphere_{k}_leaf"]
            wg = WeightedGeometry(g=leaf.geometry(), le=leaf.lagrangian(), ref_names=leaf.dynamic_map().ref_names())
            pwg = wg.pull(leaf.geometry_map()).dynamic_pull(leaf.dynamic_map())
            v = pwg._le.xdot_rel()
            e = ca.vertcat(ca.dot(v, ca.mtimes(pwg._le._S.M(), v)), ca.dot(v, pwg.f() - pwg._le._S.f()))
            total += ca.substitute(e, ca.vertcat(leaf._fk_x, leaf._fk_xdot),
                                   ca.vertcat(centres[k], ca.jtimes(centres[k], q, qdot)))
        rows.append(total)
    params = planner.variables.parameters()
    return ca.Function("leaf_energy", [q, qdot, *params.values()], [ca.vertcat(*rows)],
                       ["q", "qdot", *params], ["E"])


def _median_us(fn, n: int, rounds: int) -> float:
    fn()
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / n)
    return float(np.median(times) * 1e6)


C_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef long long int casadi_int;
int funs(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int funs_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);
static const int offsets[] = {OFFSETS};
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b;
                                               return (x > y) - (x < y); }
static double now_us(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t);
                             return t.tv_sec * 1e6 + t.tv_nsec * 1e-3; }
int main(int argc, char **argv) {
    int n_states = atoi(argv[2]), rounds = atoi(argv[3]), n_in = sizeof offsets / sizeof offsets[0] - 1;
    double *in = malloc(sizeof(double) * n_states * offsets[n_in]), *out = malloc(sizeof(double) * n_states * DOF);
    FILE *f = fopen(argv[1], "rb");
    if (!f || fread(in, sizeof(double) * offsets[n_in], n_states, f) != (size_t)n_states) return 2;
    fclose(f);
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    funs_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    const double **arg = malloc(sizeof(double *) * sz_arg);
    double **res = malloc(sizeof(double *) * sz_res), *w = malloc(sizeof(double) * (sz_w + 1));
    casadi_int *iw = malloc(sizeof(casadi_int) * (sz_iw + 1));
    double *per_call = malloc(sizeof(double) * rounds);
    for (int r = 0; r < rounds; ++r) {
        double t0 = now_us();
        for (int s = 0; s < n_states; ++s) {
            for (int k = 0; k < n_in; ++k) arg[k] = in + s * offsets[n_in] + offsets[k];
            res[0] = out + s * DOF;
            funs(arg, res, iw, w, 0);
        }
        per_call[r] = (now_us() - t0) / n_states;
    }
    qsort(per_call, rounds, sizeof(double), cmp);
    f = fopen(argv[4], "wb");
    fwrite(out, sizeof(double), n_states * DOF, f);
    fclose(f);
    printf("{\"median_us\": %.4f, \"min_us\": %.4f}\n", per_call[rounds / 2], per_call[0]);
    return 0;
}
"""


def _reference_c(planner, desc: dict, stage: tuple, states: dict, rounds: int, workdir: Path) -> dict:
    """Export the reference planner as C, compile it with gcc -O1 and time it in a C loop."""
    fn = planner._funs.function()
    names = fn.name_in()
    sizes = [fn.size1_in(k) * fn.size2_in(k) for k in range(fn.n_in())]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    n = min(TIMING_STATES, len(states["q"]))
    packed = np.zeros((n, offsets[-1]))
    for i in range(n):
        kw = _reference_inputs(desc, stage, states, i, _set_values(desc, states, "manual", i), names)
        for k, name in enumerate(names):
            packed[i, offsets[k]:offsets[k + 1]] = np.ravel(kw[name])
    t0 = time.perf_counter()
    planner.export_as_c(str(workdir / "funs.c"))
    t1 = time.perf_counter()
    (workdir / "harness.c").write_text(C_HARNESS.replace("OFFSETS", ", ".join(map(str, offsets)))
                                       .replace("DOF", str(len(desc["q_min"]))))
    exe = workdir / "reference_bench"
    subprocess.run(["gcc", "-std=c99", "-O1", "-o", str(exe), str(workdir / "funs.c"), str(workdir / "harness.c"),
                    "-lm"], check=True)
    t2 = time.perf_counter()
    packed.tofile(workdir / "states.bin")
    run = subprocess.run([str(exe), str(workdir / "states.bin"), str(n), str(rounds), str(workdir / "out.bin")],
                         check=True, capture_output=True, text=True)
    out = np.fromfile(workdir / "out.bin").reshape(n, -1)
    python = np.array([planner.compute_action(**_reference_inputs(desc, stage, states, i,
                                                                  _set_values(desc, states, "manual", i), names))
                       for i in range(n)])
    return {**json.loads(run.stdout), "export_s": t1 - t0, "compile_s": t2 - t1,
            "c_bytes": (workdir / "funs.c").stat().st_size,
            "max_abs_c_vs_python": float(np.abs(out - python).max())}


def worker(desc_path: Path, states_path: Path, out_path: Path) -> None:
    """Build the reference planners of every stage and variant, evaluate them on every parameter set and time
    them."""
    import casadi as ca
    import fabrics

    desc = json.loads(desc_path.read_text())
    states = dict(np.load(states_path))
    n = len(states["q"])
    result = {"fabrics": getattr(fabrics, "__version__", "?"), "casadi": ca.__version__, "stages": []}
    arrays = {}
    for s, stage in enumerate(desc["stages"]):
        stage = tuple(stage)
        row = {"stage": stage[0], "variants": []}
        for v, (vname, sign, exact) in enumerate(VARIANTS):
            t0 = time.perf_counter()
            planner, fk = _reference_planner(desc, stage, sign, exact)
            build_s = time.perf_counter() - t0
            fn = planner._funs.function()
            for parameter_set in PARAMETER_SETS:
                arrays[f"qddot_{s}_{v}_{parameter_set}"] = _evaluate(fn, desc, stage, states, parameter_set)
            entry = {"variant": vname, "jdot_sign": sign, "exact_inverse": exact, "build_s": build_s}
            if v == 0:
                m = min(TIMING_STATES, n)
                inputs = [_reference_inputs(desc, stage, states, i, _set_values(desc, states, "manual", i),
                                            fn.name_in()) for i in range(m)]
                entry["compute_action_us"] = _median_us(
                    lambda: [planner.compute_action(**kw) for kw in inputs], m, desc["python_rounds"])
                if desc["reference_c"] and s == len(desc["stages"]) - 1:
                    with tempfile.TemporaryDirectory(prefix="fabrics-c-") as tmp:
                        entry["c"] = _reference_c(planner, desc, stage, states, desc["c_rounds"], Path(tmp))
            row["variants"].append(entry)
            print(f"reference: {stage[0]}, {vname}: built in {build_s:.1f} s", flush=True)
        result["stages"].append(row)
    full = tuple(desc["stages"][-1])
    for c, (name, motion, n_moving, goal_moves) in enumerate(DYNAMIC):
        moved = {**states, "obstacle_motion": moving_obstacles(states["obstacle_motion"], n_moving),
                 "goal_motion": states["goal_motion"] * goal_moves}
        # the case's dynamic components, and (against fabgen's reference conventions) the dynamic attractor too
        for key, components in ((f"dynamic_{c}", (motion,)), (f"dynamic_{c}_goal", (motion, "goal"))):
            planner, _ = _reference_planner(desc, full, *VARIANTS[-1][1:], motion=components)
            inputs = moved if "goal" in components else {k: v for k, v in moved.items() if k != "goal_motion"}
            arrays[key] = _evaluate(planner._funs.function(), desc, full, inputs, "manual")
        if c == 0:   # every obstacle moving: the leaves' own energy terms
            arrays["leaf_energy"] = _evaluate(_leaf_energy_function(planner, desc, planner.sphere_centres), desc,
                                              full, moved, "manual", "E")
        print(f"reference: {name} evaluated", flush=True)
    # forward kinematics agreement: the reference's sphere centres against fabgen's (from Pinocchio)
    q = planner.variables.position_variable()
    link_fk = {s["link"]: ca.Function("fk", [q], [fk.casadi(q, s["link"], position_only=False)])
               for s in desc["spheres"]}
    centres = np.array([[np.array(link_fk[s["link"]](states["q"][i]))[:3, :3] @ s["offset"]
                         + np.array(link_fk[s["link"]](states["q"][i]))[:3, 3] for s in desc["spheres"]]
                        for i in range(n)])
    result["fk_max_abs_m"] = float(np.abs(centres - states["centres"]).max())
    out_path.with_suffix(".json").write_text(json.dumps(result))
    np.savez(out_path, **arrays)


# ---------------------------------------------------------------------------------------------------------
# fabgen side
# ---------------------------------------------------------------------------------------------------------
def _stage_spec(stage: tuple, n_obstacles: int):
    import yaml

    from fabgen.spec import SPECS_DIR, parse_spec

    _, obstacles, self_collision, orientation = stage
    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    d["leaves"] = {"joint_limits": True, "obstacles": obstacles, "self_collision": self_collision}
    d["max_obstacles"] = n_obstacles if obstacles else 0
    d["max_planes"] = d["max_boxes"] = 0      # the reference comparison covers sphere obstacles only
    if not orientation:
        d["goal"].pop("orientation", None)
    return parse_spec(d)


def draw_states(robot, spec, n: int, n_obstacles: int, seed: int) -> dict:
    """Seeded states: q within the limits (5 % margin), qdot ~ N(0, 0.5^2), a goal position in front of the
    robot with a random tool-axis direction, obstacles of radius 0.05..0.15 m near random collision
    spheres; every obstacle and self-collision leaf at x >= MIN_CLEARANCE."""
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    data = robot.model.createData()
    spheres = spec.collision_spheres
    pairs = spec.sphere_pairs()
    margin = 0.05 * (robot.q_max - robot.q_min)
    out = {k: [] for k in ("q", "qdot", "goal", "obstacles", "centres")}
    while len(out["q"]) < n:
        q = rng.uniform(robot.q_min + margin, robot.q_max - margin)
        pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(q))
        c = []
        for s in spheres:
            T = data.oMf[robot.model.getFrameId(s.link)]
            c.append(T.translation + T.rotation @ np.asarray(s.offset))
        c = np.array(c)
        if any(np.linalg.norm(c[i] - c[j]) / (spheres[i].radius + spheres[j].radius) - 1 < MIN_CLEARANCE
               for i, j in pairs):
            continue
        obstacle_idx = [k for k, s in enumerate(spheres) if s.obstacles]
        obst = []
        while len(obst) < n_obstacles:
            k = rng.choice(obstacle_idx)
            r_o = rng.uniform(0.05, 0.15)
            u = rng.normal(size=3)
            o = c[k] + u / np.linalg.norm(u) * (r_o + spheres[k].radius) * rng.uniform(1.1, 2.5)
            if all(np.linalg.norm(c[m] - o) / (r_o + spheres[m].radius) - 1 >= MIN_CLEARANCE for m in obstacle_idx):
                obst.append([*o, r_o])
        d = rng.normal(size=3)
        out["q"].append(q)
        out["qdot"].append(rng.normal(scale=0.5, size=robot.dof))
        out["goal"].append(np.r_[rng.uniform([0.3, -0.4, 0.2], [0.7, 0.4, 0.8]), d / np.linalg.norm(d)])
        out["obstacles"].append(np.array(obst).reshape(n_obstacles, 4))
        out["centres"].append(c)
    return {k: np.array(v) for k, v in out.items()}


def _pack(planner, q, qd, goal, obst) -> np.ndarray:
    """Packed input rows (the C layout of ``<name>_compute_packed``) for the C timing program."""
    from fabgen.params import manual_vector

    from fabgen.layout import WorldInputs, planner_layout

    lay = planner.manifest["layout"]
    layout = planner_layout(lay["dof"], lay["max_obstacles"], lay["goal_size"], lay["max_planes"], lay["max_boxes"])
    off = {p["name"]: (p["offset"], p["size"]) for p in lay["inputs"]}
    rows = np.zeros((len(q), sum(s for _, s in off.values())))
    for i in range(len(q)):
        world = WorldInputs(obstacles=obst[i]).packed(layout)
        vals = {"q": q[i], "qdot": qd[i], "goal": goal[i], **world, "params": manual_vector()}
        for name, (o, s) in off.items():
            rows[i, o:o + s] = vals[name]
    return rows


def run_fabgen(stage: tuple, states: dict, n_obstacles: int, workdir: Path, rounds: int, cc: str) -> dict:
    """Build fabgen's planner of a stage, evaluate it on the states with every parameter set (the C library's
    capped output and the tree's uncapped ``qddot_fabric``), time it in C and through ctypes."""
    sys.path.insert(0, str(HERE))
    from bench_planner import time_in_c  # noqa: E402  (the C timing program of bench_planner.py)

    from fabgen.codegen import build_planner
    from fabgen.fabric import build_tree
    from fabgen.params import manual_vector
    from fabgen.runtime import Planner

    spec = _stage_spec(stage, n_obstacles)
    build = build_planner(spec, out_dir=workdir / f"stage_{spec.leaves['obstacles']}_{spec.leaves['self_collision']}"
                                                  f"_{spec.goal.orientation is not None}", force=True, cc=cc)
    planner = Planner(build.dir)
    tree = build_tree(spec)
    terms = tree.terms_function("qddot_fabric", "M_f")
    gs = spec.goal.size
    n_obst = n_obstacles if stage[1] else 0
    obst = states["obstacles"][:, :n_obst]
    n = len(states["q"])
    out = {}
    for parameter_set in PARAMETER_SETS:
        params = [manual_vector() if parameter_set == "manual" else states["params_random"][i] for i in range(n)]
        args = [(states["q"][i], states["qdot"][i], states["goal"][i, :gs], obst[i]) for i in range(n)]
        capped = np.array([planner.compute(*a, params=params[i]) for i, a in enumerate(args)])
        evaluated = [terms(*tree.args(*a, params=params[i])) for i, a in enumerate(args)]
        out[parameter_set] = {"capped": capped, "uncapped": np.array([np.ravel(e[0]) for e in evaluated]),
                              "max_cond_M_f": float(max(np.linalg.cond(np.array(e[1])) for e in evaluated))}
    m = min(TIMING_STATES, n)
    packed = _pack(planner, states["q"][:m], states["qdot"][:m], states["goal"][:m, :gs], obst[:m])
    c = time_in_c(build, planner, packed, n_obst, rounds, cc)
    args = [(states["q"][i], states["qdot"][i], states["goal"][i, :gs], obst[i]) for i in range(m)]
    ctypes_us = _median_us(lambda: [planner.compute(*a) for a in args], m, max(rounds // 2, 20))
    return {"sets": out, "build_s": build.timings["total"], "c_bytes": build.c_bytes,
            "c_step_us": c["median_us"], "ctypes_compute_us": ctypes_us, "cap": spec.max_acceleration}


def moving_obstacles(motion: np.ndarray, n_moving: int | None) -> np.ndarray:
    """The obstacles' motion ``(states, obstacles, 6)`` with only the first ``n_moving`` moving (None: all)."""
    out = motion.copy()
    if n_moving is not None:
        out[:, n_moving:] = 0.0
    return out


def run_fabgen_dynamic(states: dict, n_obstacles: int, conventions: str) -> tuple[list[np.ndarray], np.ndarray]:
    """fabgen's fabric acceleration of the whole planner built with ``conventions`` (``qddot_fabric`` before the
    cap for ``fabgen``, the output ``qddot`` for ``reference``, which has none) with Table 1's manual values on
    every case of :data:`DYNAMIC`, and the energy terms ``E`` of each obstacle sphere's leaves summed over the
    obstacles (``(states, 2 * spheres)``) with every obstacle moving."""
    import dataclasses

    from fabgen.fabric import build_tree
    from fabgen.layout import WorldInputs
    from fabgen.params import manual_vector

    spec = _stage_spec(STAGES[-1], n_obstacles)
    if conventions != spec.conventions:
        spec = dataclasses.replace(spec, conventions=conventions, max_acceleration=None)
    tree = build_tree(spec)
    terms = tree.terms_function("qddot_fabric" if conventions == "fabgen" else "qddot")
    out = []
    for _, _, n_moving, goal_moves in DYNAMIC:
        rows = []
        motion = moving_obstacles(states["obstacle_motion"], n_moving)
        for i in range(len(states["q"])):
            obst = np.concatenate([states["obstacles"][i], motion[i]], axis=1)
            world = WorldInputs(goal_velocity=states["goal_motion"][i, :3] * goal_moves,
                                goal_acceleration=states["goal_motion"][i, 3:] * goal_moves, obstacles=obst)
            rows.append(np.ravel(terms(*tree.args(states["q"][i], states["qdot"][i], states["goal"][i], world=world))))
        out.append(np.array(rows))
    st = tree.stages
    (_, leaf, _), = st.leaves
    params = manual_vector()
    energy = []
    for i in range(len(states["q"])):
        points = np.array(st.kinematics(states["q"][i], states["qdot"][i])[0])
        obst = np.concatenate([states["obstacles"][i], states["obstacle_motion"][i]], axis=1)
        energy.append(np.concatenate([sum(np.array(leaf(points[:3, k], points[3:, k], o, r, params)[-1]).ravel()
                                          for o in obst)
                                      for k, r in st.obstacle_spheres]))
    return out, np.array(energy)


def _errors(a: np.ndarray, ref: np.ndarray) -> dict:
    """Largest absolute difference, and the median and largest relative one over the states."""
    diff = np.abs(a - ref)
    rel = diff.max(axis=1) / np.maximum(np.abs(a).max(axis=1), 1e-12)
    return {"max_abs": float(diff.max()), "max_rel": float(rel.max()), "median_rel": float(np.median(rel))}


def _cap_effect(capped: np.ndarray, uncapped: np.ndarray) -> dict:
    """How many states the output cap changes, and by how much: ``max_i |capped - uncapped| / max_i |uncapped|``
    (median and largest over the changed states; 0 where none is)."""
    peak = np.abs(uncapped).max(axis=1)
    change = np.abs(capped - uncapped).max(axis=1) / np.maximum(peak, 1e-300)
    changed = change > 1e-9
    return {"changed": int(changed.sum()), "states": len(peak), "largest_uncapped": float(peak.max()),
            "change_median": float(np.median(change[changed])) if changed.any() else 0.0,
            "change_max": float(change.max()) if changed.any() else 0.0}


EXACT = VARIANTS[-1][0]


def render_markdown(result: dict) -> str:
    """The ``compare_reference.md`` page of a results dict (the JSON this script writes)."""
    o = result["options"]
    lines = [f"fabgen vs fabrics {result['reference']['fabrics']} on the Panda: {o['states']} seeded states per stage, "
             f"{o['obstacles']} obstacles, seed {o['seed']}, each state with Table 1's manual values and with a random "
             f"Table 1 vector (parameters seed {o['seed'] + 1}); reference FK vs Pinocchio: "
             f"{result['fk_max_abs_m']:.1e} m", "",
             "qddot difference before fabgen's output cap, median rel / max rel (max abs); rel = max_i |dqddot_i| / "
             "max_i |qddot_i| of a state; cond: largest condition number of fabgen's forced metric M_f over the "
             "states:", "",
             "| stage | parameters | " + " | ".join(v[0] for v in VARIANTS) + " | cond(M_f) |",
             "|---|---|" + "---|" * (len(VARIANTS) + 1)]
    for row in result["stages"]:
        for name in PARAMETER_SETS:
            x = row["sets"][name]
            lines.append(f"| {row['stage']} | {name} | " + " | ".join(
                f"{e['median_rel']:.0e} / {e['max_rel']:.1e} ({e['max_abs']:.1e})"
                for e in (x["errors"][v[0]] for v in VARIANTS)) + f" | {x['max_cond_M_f']:.0e} |")
    lines += ["", f"fabgen's output cap (every |qddot_i| <= {result['cap']:g}, scaled with the direction kept; the "
              f"reference has none): states it changes, the change max_i |capped - uncapped| / max_i |uncapped| "
              f"(median, largest), and fabgen's capped output against the reference ({EXACT}), median rel / max rel:",
              "", "| stage | parameters | changed | change | capped vs reference | largest max_i |qddot_i| |",
              "|---|---|---|---|---|---|"]
    for row in result["stages"]:
        for name in PARAMETER_SETS:
            x = row["sets"][name]
            c, e = x["cap"], x["errors_capped"][EXACT]
            change = f"{c['change_median']:.2f}, {c['change_max']:.2f}" if c["changed"] else "-"
            lines.append(f"| {row['stage']} | {name} | {c['changed']} of {c['states']} | {change} | "
                         f"{e['median_rel']:.0e} / {e['max_rel']:.1e} | {c['largest_uncapped']:.1e} |")
    lines += ["", f"Dynamic world, whole planner, manual values: fabgen's fabric acceleration, built with its default "
              f"conventions and with `conventions: reference` (its output, uncapped), against the reference's dynamic "
              f"components ({EXACT}): the case's, and for `conventions: reference` its dynamic attractor in every case "
              "(the goal at rest where it does not move); median rel / max rel (max abs); for the cases at rest also "
              "the reference's dynamic components against its static ones:", "",
              "| case | fabgen vs reference | reference conventions vs reference | reference dynamic vs static |",
              "|---|---|---|---|"]
    cell = lambda e: f"{e['median_rel']:.0e} / {e['max_rel']:.1e} ({e['max_abs']:.1e})"   # noqa: E731
    for d in result["dynamic"]:
        r = d.get("reference_vs_static")
        lines.append(f"| {d['case']} | {cell(d['errors'])} | {cell(d['errors_reference_conventions'])} | "
                     + (cell(r) if r else "-") + " |")
    e = result["leaf_energy"]
    lines += ["", "Leaf energy, every obstacle moving: per obstacle sphere, the energy terms `[v^T M v, v^T (f - f_le)]` "
              "of its leaves summed over the obstacles, fabgen with `conventions: reference` against the reference's "
              f"dynamic leaves one by one (`v = pdot - odot`), median rel / max rel (max abs): {cell(e)}"]
    lines += ["", "time per step (us) and build (s), same machine, same run (manual parameters):", "",
              "| stage | fabgen C | fabgen ctypes | reference compute_action | reference C | fabgen build | "
              "reference build |", "|---|---|---|---|---|---|---|"]
    for row in result["stages"]:
        f, r = row["fabgen"], row["reference"]
        c = f"{r['c']['median_us']:.1f} (gcc {r['c']['compile_s']:.0f} s, {r['c']['c_bytes'] / 2**20:.1f} MiB)" \
            if "c" in r else "-"
        lines.append(f"| {row['stage']} | {f['c_step_us']:.2f} | {f['ctypes_compute_us']:.2f} | "
                     f"{r['compute_action_us']:.0f} | {c} | {f['build_s']:.1f} | {r['build_s']:.1f} |")
    options = (f"`--states {o['states']} --obstacles {o['obstacles']} --seed {o['seed']}"
               + (" --reference-c" if o["reference_c"] else "") + "`")
    return ("# fabgen vs the reference implementation\n\nWritten by `benchmarks/compare_reference.py` "
            f"({options}); its docstring lists the alignments.\n\n" + "\n".join(lines) + "\n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference-python", default=str(HERE.parent / ".venv-reference" / "bin" / "python"),
                    help="interpreter of the environment with fabrics==0.10.0 [.venv-reference/bin/python]")
    ap.add_argument("--states", type=int, default=500, help="seeded states per stage [500]")
    ap.add_argument("--obstacles", type=int, default=3, help="obstacle slots (all in use) [3]")
    ap.add_argument("--seed", type=int, default=0, help="seed of the states [0]")
    ap.add_argument("--rounds", type=int, default=200, help="timing rounds of fabgen's C step [200]")
    ap.add_argument("--python-rounds", type=int, default=5, help="timing rounds of compute_action [5]")
    ap.add_argument("--reference-c", action="store_true",
                    help="also export, compile (gcc -O1) and time the reference's C of the last stage")
    ap.add_argument("--out", default=str(RESULTS), help="folder of compare_reference.json and .md [benchmarks/results]")
    ap.add_argument("--render-only", action="store_true",
                    help="only rewrite compare_reference.md from the folder's compare_reference.json")
    ap.add_argument("--worker", nargs=3, metavar=("DESC", "STATES", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(*map(Path, args.worker))
        return 0
    out = Path(args.out)
    if args.render_only:
        source = out / "compare_reference.json"
        if not source.exists():
            print(f"compare_reference: --render-only: no {source}; run the comparison first", file=sys.stderr)
            return 2
        (out / "compare_reference.md").write_text(render_markdown(json.loads(source.read_text())))
        print(f"wrote {out / 'compare_reference.md'}")
        return 0
    if not (args.states >= 1 and args.obstacles >= 1):
        ap.error("--states and --obstacles must be >= 1")
    ref_python = Path(args.reference_python)
    if not ref_python.exists():
        print(f"compare_reference: no interpreter at {ref_python}; create the reference's environment with\n"
              f"  python3 -m venv .venv-reference && .venv-reference/bin/pip install fabrics==0.10.0\n"
              f"or pass --reference-python PATH", file=sys.stderr)
        return 2

    import casadi as ca

    from fabgen.codegen.compile import find_compiler
    from fabgen.params import M_BASE_FLOOR, PARAM_NAMES, manual_vector
    from fabgen.spec import load_robot_for
    from fabgen.tune.search_space import random_vector

    full = _stage_spec(STAGES[-1], args.obstacles)
    robot = load_robot_for(full)
    states = draw_states(robot, full, args.states, args.obstacles, args.seed)
    rng = np.random.default_rng(args.seed + 1)
    states["params_random"] = np.array([random_vector(rng) for _ in range(args.states)])
    rng = np.random.default_rng(args.seed + 2)
    states["obstacle_motion"] = np.concatenate([rng.normal(scale=0.3, size=(args.states, args.obstacles, 3)),
                                                rng.normal(scale=1.0, size=(args.states, args.obstacles, 3))], axis=2)
    states["goal_motion"] = np.c_[rng.normal(scale=0.1, size=(args.states, 3)), rng.normal(scale=0.3, size=(args.states, 3))]
    o = full.goal.orientation
    desc = {"urdf": str(robot.urdf), "root_link": robot.model.frames[1].name, "goal_link": full.goal.link,
            "q_min": robot.q_min.tolist(), "q_max": robot.q_max.tolist(), "limited": robot.limited.tolist(),
            "spheres": [{"link": s.link, "offset": list(s.offset), "radius": s.radius, "obstacles": s.obstacles}
                        for s in full.collision_spheres],
            "pairs": full.sphere_pairs(), "orientation": {"axis": list(o.axis), "length": o.length},
            "manual": manual_vector().tolist(), "param_names": list(PARAM_NAMES), "m_base_floor": M_BASE_FLOOR,
            "n_obstacles": args.obstacles, "stages": STAGES, "reference_c": args.reference_c,
            "python_rounds": args.python_rounds, "c_rounds": max(args.rounds // 10, 5)}
    cc = find_compiler().path
    with tempfile.TemporaryDirectory(prefix="fabgen-compare-") as tmp:
        tmp = Path(tmp)
        (tmp / "desc.json").write_text(json.dumps(desc))
        np.savez(tmp / "states.npz", **states)
        t0 = time.perf_counter()
        # the reference's URDF parser and planner print a lot; only the worker's own progress lines are shown
        ref = subprocess.run([str(ref_python), str(Path(__file__).resolve()), "--worker", str(tmp / "desc.json"),
                              str(tmp / "states.npz"), str(tmp / "reference.npz")], text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        if ref.returncode != 0:
            print(ref.stdout[-4000:], file=sys.stderr)
            print(f"compare_reference: the reference's worker failed (exit {ref.returncode}); its output's end is above",
                  file=sys.stderr)
            return 1
        print("\n".join(line for line in ref.stdout.splitlines() if line.startswith("reference:")))
        ref_s = time.perf_counter() - t0
        ref_info = json.loads((tmp / "reference.json").read_text())
        ref_q = dict(np.load(tmp / "reference.npz"))
        fab = [run_fabgen(stage, states, args.obstacles, tmp, args.rounds, cc) for stage in STAGES]
        fab_dynamic = {c: run_fabgen_dynamic(states, args.obstacles, c) for c in CONVENTIONS}

    rows = []
    for s, (stage, f, r) in enumerate(zip(STAGES, fab, ref_info["stages"])):
        sets = {}
        for name in PARAMETER_SETS:
            x = f["sets"][name]
            refs = {v["variant"]: ref_q[f"qddot_{s}_{k}_{name}"] for k, v in enumerate(r["variants"])}
            sets[name] = {"errors": {v: _errors(x["uncapped"], q) for v, q in refs.items()},
                          "errors_capped": {v: _errors(x["capped"], q) for v, q in refs.items()},
                          "cap": _cap_effect(x["capped"], x["uncapped"]), "max_cond_M_f": x["max_cond_M_f"]}
        base = r["variants"][0]
        rows.append({"stage": stage[0], "sets": sets,
                     "fabgen": {k: f[k] for k in ("build_s", "c_bytes", "c_step_us", "ctypes_compute_us")},
                     "reference": {"build_s": base["build_s"], "compute_action_us": base["compute_action_us"],
                                   **({"c": base["c"]} if "c" in base else {})}})
    static_reference = ref_q[f"qddot_{len(STAGES) - 1}_{len(VARIANTS) - 1}_manual"]
    dynamic = []
    for c, (name, _, n_moving, goal_moves) in enumerate(DYNAMIC):
        entry = {"case": name, "errors": _errors(fab_dynamic["fabgen"][0][c], ref_q[f"dynamic_{c}"]),
                 "errors_reference_conventions": _errors(fab_dynamic["reference"][0][c], ref_q[f"dynamic_{c}_goal"])}
        if n_moving == 0 and not goal_moves:   # the reference's dynamic components at rest against its static ones
            entry["reference_vs_static"] = _errors(static_reference, ref_q[f"dynamic_{c}"])
        dynamic.append(entry)
    leaf_energy = _errors(fab_dynamic["reference"][1], ref_q["leaf_energy"])
    result = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "casadi": ca.__version__},
        "reference": {"fabrics": ref_info["fabrics"], "casadi": ref_info["casadi"], "worker_s": ref_s},
        "options": {"states": args.states, "obstacles": args.obstacles, "seed": args.seed,
                    "reference_c": args.reference_c},
        "fk_max_abs_m": ref_info["fk_max_abs_m"], "cap": fab[0]["cap"], "stages": rows,
        "dynamic": dynamic, "leaf_energy": leaf_energy}
    page = render_markdown(result)
    print(page)
    out.mkdir(parents=True, exist_ok=True)
    (out / "compare_reference.json").write_text(json.dumps(result, indent=2) + "\n")
    (out / "compare_reference.md").write_text(page)
    print(f"wrote {out / 'compare_reference.json'} and .md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
