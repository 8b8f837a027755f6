"""The C side of planners on a mobile base: the Panda on the differential-drive Boxer (``boxer_panda``, whose qdot
and qddot hold u = (v, omega, qdot_arm) and udot) and on a holonomic variant of the same base (a spec written
here). The C library equals the tree's CasADi Function through every entry point (the packed call, compute_batch,
and compute_ex and compute_work with the world struct), the header documents the mobile layout, and
``<name>_velocity_command`` and ``<name>_base_world_velocity`` keep their contracts, from Python and in C."""

from __future__ import annotations

import ctypes
import dataclasses
import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml

import _build
from fabgen.codegen import build_planner
from fabgen.codegen.manifest import load_manifest, velocity_entries
from fabgen.codegen.render import render_template
from fabgen.fabric import build_tree
from fabgen.bases.diff_drive import j_nh
from fabgen.runtime import Planner, PlannerError, PlannerLoadError, Status
from fabgen.spec import load_spec

#: the spec's base section (fabgen/specs/boxer_panda.yaml)
V_LINEAR, V_ANGULAR, A_LINEAR, A_ANGULAR, OFFSET = 1.0, 1.0, 1.0, 1.0, 0.2
#: states per comparison with the CasADi Function
N_STATES = 60


class MobilePlanner:
    """A built mobile planner, loaded, with its tree (the reference)."""

    def __init__(self, build, tree):
        self.build, self.tree = build, tree
        self.planner = Planner(build.dir)
        self.name = self.planner.name
        self.lib = self.planner._lib


@pytest.fixture(scope="module")
def diff_drive() -> MobilePlanner:
    """boxer_panda with tests/_build.py's obstacle slots (shared with the sanitizer tests)."""
    return MobilePlanner(_build.build("boxer_panda"), _build.tree("boxer_panda"))


@pytest.fixture(scope="module")
def holonomic(tmp_path_factory) -> MobilePlanner:
    """The same robot on a holonomic base: the shipped boxer_panda_holonomic (boxer_panda.yaml with
    ``base.type: holonomic`` and no reference_offset)."""
    spec = load_spec("boxer_panda_holonomic")
    build = build_planner(spec, out_dir=tmp_path_factory.mktemp("holonomic") / "build", max_obstacles=_build.SLOTS)
    return MobilePlanner(build, build_tree(spec, max_obstacles=_build.SLOTS))


@pytest.fixture(scope="module", params=["diff_drive", "holonomic"])
def mobile(request) -> MobilePlanner:
    return request.getfixturevalue(request.param)


# ---- seeded states of a robot anywhere in the plane ---------------------------------------------------------

def random_params(rng: np.random.Generator, rows: list[dict], n: int) -> np.ndarray:
    """(n, len(rows)) parameter vectors inside the manifest's bounds (log, int and uniform as the table says)."""
    cols = []
    for p in rows:
        if p["type"] == "int":
            cols.append(rng.integers(int(p["low"]), int(p["high"]) + 1, n).astype(float))
        elif p["distribution"] == "log":
            cols.append(np.exp(rng.uniform(np.log(p["low"]), np.log(p["high"]), n)))
        else:
            cols.append(rng.uniform(p["low"], p["high"], n))
    return np.stack(cols, axis=1)


def mobile_states(planner: Planner, n: int, seed: int) -> dict[str, np.ndarray]:
    """Seeded inputs of a mobile planner: the base anywhere within 6 m of the origin at any heading (yaw in
    [-2 pi, 2 pi]), the arm within its limits, u or qdot ~ N(0, 0.5), a goal with a random tool axis within 1.5 m
    of the base at 0.2 .. 1.4 m height moving with velocity ~ N(0, 0.2) and acceleration ~ N(0, 0.5), and per state
    0 .. slots moving sphere obstacles and yawed boxes around the base, the floor (z >= 0, a normal of any length)
    or no plane, and parameters inside the bounds; slots beyond the counts disabled as the C wrapper disables
    them."""
    rng = np.random.default_rng(seed)
    m = planner.manifest
    lo = np.array([-np.inf if j["lower"] is None else j["lower"] for j in m["joints"]])
    hi = np.array([np.inf if j["upper"] is None else j["upper"] for j in m["joints"]])
    q = np.empty((n, planner.dof))
    q[:, :2] = rng.uniform(-6.0, 6.0, (n, 2))
    q[:, 2] = rng.uniform(-2 * np.pi, 2 * np.pi, n)
    q[:, 3:] = rng.uniform(lo[3:], hi[3:], (n, planner.dof - 3))
    base = np.c_[q[:, :2], np.zeros(n)]
    goal = np.empty((n, planner.goal_size))
    goal[:, :3] = base + rng.uniform([-1.5, -1.5, 0.2], [1.5, 1.5, 1.4], (n, 3))
    axis = rng.normal(size=(n, 3))
    goal[:, 3:] = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    out = {"q": q, "qdot": rng.normal(0.0, 0.5, (n, planner.n_velocity)), "goal": goal,
           "goal_velocity": rng.normal(0.0, 0.2, (n, 3)), "goal_acceleration": rng.normal(0.0, 0.5, (n, 3))}
    for kind in planner.kinds:
        port, slots = kind.port, planner.slots(kind.port)
        out[port] = np.tile(np.asarray(kind.unused, dtype=float), (n, slots, 1))
        out[f"n_{port}"] = rng.integers(0, slots + 1, n)
    for i in range(n):
        k = out["n_obstacles"][i]
        out["obstacles"][i, :k, :3] = base[i] + rng.uniform([-1.2, -1.2, 0.0], [1.2, 1.2, 1.4], (k, 3))
        out["obstacles"][i, :k, 3] = rng.uniform(0.03, 0.2, k)
        out["obstacles"][i, :k, 4:] = np.c_[rng.normal(0.0, 0.3, (k, 3)), rng.normal(0.0, 1.0, (k, 3))]
        if out["n_planes"][i]:
            out["planes"][i, 0] = [0.0, 0.0, rng.uniform(0.5, 2.0), 0.0]   # the floor
        k = out["n_boxes"][i]
        out["boxes"][i, :k, :3] = base[i] + rng.uniform([-1.5, -1.5, 0.0], [1.5, 1.5, 1.2], (k, 3))
        out["boxes"][i, :k, 3:6] = rng.uniform(0.05, 0.3, (k, 3))
        out["boxes"][i, :k, 6] = rng.uniform(-np.pi, np.pi, k)
    out["params"] = random_params(rng, m["parameters"], n)
    return out


def _relative_error(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref))))


# ---- the C library against the CasADi Function ------------------------------------------------------------

class World(ctypes.Structure):
    """<name>_world."""
    _fields_ = [("goal_velocity", ctypes.c_void_p), ("goal_acceleration", ctypes.c_void_p),
                ("obstacles", ctypes.c_void_p), ("n_obstacles", ctypes.c_int),
                ("planes", ctypes.c_void_p), ("n_planes", ctypes.c_int),
                ("boxes", ctypes.c_void_p), ("n_boxes", ctypes.c_int)]


def _c(fn, restype=ctypes.c_int):
    fn.restype = restype
    return fn


def _ptr(a: np.ndarray) -> ctypes.c_void_p:
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return ctypes.c_void_p(a.ctypes.data)


def test_c_equals_casadi_on_states_anywhere_in_the_plane(mobile):
    """60 seeded states (the base anywhere, u random, a moving goal, moving obstacles, the floor, boxes): qddot and
    every diagnostic of the C library equal the tree's CasADi Function (1e-9 relative) through compute_batch
    (every slot passed) and through <name>_compute_ex and <name>_compute_work with the world struct and only the
    used slots, which equal each other bit for bit."""
    p, tree = mobile.planner, mobile.tree
    st = mobile_states(p, N_STATES, seed=2024)
    ref = _build.evaluate_tree(tree, st)
    assert ref["qddot"].shape == (N_STATES, p.n_velocity)
    assert all(np.all(np.isfinite(v)) for v in ref.values())
    contact = ref["contact"][:, 0] > 0.5
    assert 0 < contact.sum() < N_STATES, "some contacts and some free states"

    b = p.compute_batch(st["q"], st["qdot"], st["goal"], st["obstacles"], st["params"],
                        goal_velocity=st["goal_velocity"], goal_acceleration=st["goal_acceleration"],
                        planes=st["planes"], boxes=st["boxes"])
    np.testing.assert_array_equal(b.status, np.where(contact, Status.CONTACT, Status.OK))
    assert _relative_error(b.qddot, ref["qddot"]) <= 1e-9
    for name in p.diagnostic_names:
        assert _relative_error(b.diagnostic(name), ref[name][:, 0]) <= 1e-9, name

    n = mobile.name
    compute_ex, compute_work = _c(getattr(mobile.lib, f"{n}_compute_ex")), _c(getattr(mobile.lib, f"{n}_compute_work"))
    work_size = _c(getattr(mobile.lib, f"{n}_work_size"), ctypes.c_size_t)()
    align = _c(getattr(mobile.lib, f"{n}_work_alignment"), ctypes.c_size_t)()
    raw = np.full(work_size + align, 0xA5, dtype=np.uint8)   # garbage: the work area needs no initialisation
    work = ctypes.c_void_p(raw.ctypes.data + (-raw.ctypes.data) % align)
    for i in range(N_STATES):
        rows = {port: np.ascontiguousarray(st[port][i, :st[f"n_{port}"][i]]) for port in mobile.planner.world_slots}
        motion = {k: np.ascontiguousarray(st[k][i]) for k in ("goal_velocity", "goal_acceleration")}
        world = World(_ptr(motion["goal_velocity"]), _ptr(motion["goal_acceleration"]),
                      _ptr(rows["obstacles"]), len(rows["obstacles"]), _ptr(rows["planes"]), len(rows["planes"]),
                      _ptr(rows["boxes"]), len(rows["boxes"]))
        args = [_ptr(np.ascontiguousarray(st[k][i])) for k in ("q", "qdot", "goal")]
        params = np.ascontiguousarray(st["params"][i])
        outs = []
        for fn, extra in ((compute_ex, ()), (compute_work, (work,))):
            qddot, diag = np.full(p.n_velocity, 777.0), np.full(p.n_diagnostics, 777.0)
            status = fn(*args, ctypes.byref(world), _ptr(params), _ptr(qddot), _ptr(diag), *extra)
            outs.append((status, qddot, diag))
        (s_ex, a_ex, d_ex), (s_work, a_work, d_work) = outs
        assert s_ex == s_work == (Status.CONTACT if contact[i] else Status.OK), i
        np.testing.assert_array_equal(a_work, a_ex)
        np.testing.assert_array_equal(d_work, d_ex)
        assert _relative_error(a_ex, ref["qddot"][i]) <= 1e-9, i
        diag_ref = np.array([ref[name][i, 0] for name in p.diagnostic_names])
        assert _relative_error(d_ex, diag_ref) <= 1e-9, i
        # the Python wrapper's single step (the packed call) on the same used rows
        r = p.compute_ex(st["q"][i], st["qdot"][i], st["goal"][i], rows["obstacles"], params, planes=rows["planes"],
                         boxes=rows["boxes"], **motion)
        assert r.status == s_ex and _relative_error(r.qddot, ref["qddot"][i]) <= 1e-9, i


def test_the_mobile_layout_reaches_the_runtime(diff_drive, holonomic):
    """Planner attributes of each base: a differential drive has n_velocity = dof - 1 and the velocities v, omega
    and the arm's joints; a holonomic base n_velocity = dof; both the mobile parameter table (23 entries, the base
    weights last); a qdot of the other length is refused naming the expected shape."""
    d, h = diff_drive.planner, holonomic.planner
    assert (d.base, d.dof, d.n_velocity, d.n_params) == ("diff_drive", 10, 9, 23)
    assert (h.base, h.dof, h.n_velocity, h.n_params) == ("holonomic", 10, 10, 23)
    assert d.velocity_names[:3] == ("v", "omega", "panda_joint1")
    assert h.velocity_names[:4] == ("base_x", "base_y", "base_yaw", "panda_joint1")
    assert d.param_names[-3:] == h.param_names[-3:] == ("m_base_x", "m_base_y", "m_rot")
    q = np.r_[0.0, 0.0, 0.0, np.full(7, 0.1)]
    goal = d.forward_kinematics(q)
    with pytest.raises(ValueError, match=r"qdot has shape \(10,\), expected \(9,\)"):
        d.compute(q, np.zeros(10), goal)
    with pytest.raises(ValueError, match=r"qdot has shape \(9,\), expected \(10,\)"):
        h.compute(q, np.zeros(9), goal)
    assert d.compute(q, np.zeros(9), goal).shape == (9,)


# ---- the header -------------------------------------------------------------------------------------------

def _macro(header: str, name: str) -> str:
    found = re.search(rf"^#define {name} (.+)$", header, re.M)
    assert found, f"{name} missing from the header"
    return found.group(1).strip()


def test_header_documents_the_differential_drive(diff_drive):
    """The header of boxer_panda states the sizes (N_VELOCITY = DOF - 1), what qdot and qddot hold (u and udot),
    J_nh with the reference offset's value, the base weights, the base's limits with their values, how a
    velocity-controlled base uses the output, and the new entry points; qdot and qddot are N_VELOCITY doubles
    wherever their length is given."""
    h = diff_drive.build.header.read_text()
    N = diff_drive.name.upper()
    compact = re.sub(r"\s*\n \*\s*", " ", h)   # the comment's lines joined
    assert (_macro(h, f"{N}_DOF"), _macro(h, f"{N}_N_VELOCITY")) == ("10", "9")
    assert _macro(h, f"{N}_BASE_TYPE") == '"diff_drive"' and float(_macro(h, f"{N}_REFERENCE_OFFSET")) == OFFSET
    assert [float(_macro(h, f"{N}_BASE_MAX_{k}")) for k in ("LINEAR_VELOCITY", "ANGULAR_VELOCITY", "LINEAR_ACCELERATION",
                                                           "ANGULAR_ACCELERATION")] == [V_LINEAR, V_ANGULAR, A_LINEAR,
                                                                                        A_ANGULAR]
    for fact in ("q = (x, y, yaw, the arm's joints)", f"l = {OFFSET} m ({N}_REFERENCE_OFFSET) ahead of the middle of "
                 "the drive axle", "u = (v, omega, qdot_arm)", f"{N}_N_VELOCITY = {N}_DOF - 1 = 9 doubles",
                 "udot = (vdot [m/s^2], omegadot [rad/s^2], the arm's joint accelerations)",
                 "(J_nh^T M J_nh) udot = -J_nh^T (f + M Jdot_nh u)",
                 "diag(m_base_x, m_base_y, m_rot, m_base, ..., m_base)",
                 f"|vdot| <= {A_LINEAR} m/s^2 and |omegadot| <= {A_ANGULAR} rad/s^2",
                 f"|v| <= {V_LINEAR} m/s and |omega| <= {V_ANGULAR} rad/s",
                 "send (command[0], command[1]) = (v, omega) to the base's drive controller",
                 "Velocities (the order of qdot and qddot): v, omega, panda_joint1"):
        assert fact in compact, fact
    for line in (" *     dx/dt   = v cos(yaw) - l omega sin(yaw)          l = 0.2 m",
                 " *     dy/dt   = v sin(yaw) + l omega cos(yaw)", " *     dyaw/dt = omega,    d(q_arm)/dt = qdot_arm",
                 " *         0  v                         1.0      (m/s, the spec's base.max_velocity.linear)",
                 " *         1  omega                     1.0      (rad/s, the spec's base.max_velocity.angular)",
                 " *         2  panda_joint1              2.175    (rad/s or m/s, the robot model's velocity limit)"):
        assert line + "\n" in h, line
    # every length of qdot and qddot is N_VELOCITY, none is DOF
    assert f"double qddot[{N}_N_VELOCITY];" in h
    assert f"qdot         {N}_N_VELOCITY doubles: u = (v, omega, the arm's joint velocities)." in h
    assert f"qddot        output, {N}_N_VELOCITY doubles: udot." in h
    assert f"qddot    output, n_states * {N}_N_VELOCITY doubles" in h
    assert not re.search(rf"(qdot|qddot)[^.;]*{N}_DOF doubles", compact), "a qdot/qddot length in DOF"
    n = diff_drive.name
    for fn in (f"int {n}_velocity_command(const double *qdot, const double *qddot, double dt, double *command);",
               f"int {n}_velocity_limits(double *limits);",
               f"int {n}_base_world_velocity(const double *q, const double *u, double *velocity);",
               f"int {n}_velocity_size(void);", f"const char *{n}_base_type(void);"):
        assert fn in compact, fn
    # the mobile section is wrapped to 115 columns, whatever the length of the generated names
    section = h[h.index(" * Mobile base:"):h.index(" * Thread safety:")]
    assert max(map(len, section.splitlines())) <= 115


def test_header_of_a_holonomic_base_and_of_a_fixed_base(holonomic, panda_build):
    """A holonomic base: N_VELOCITY = DOF, qdot the world velocity of the base first, per-coordinate limits, and no
    reference offset or base_world_velocity. A fixed base says nothing about a base beyond its type, and keeps its
    joint table of q, qdot and qddot."""
    h = holonomic.build.header.read_text()
    N = holonomic.name.upper()
    compact = re.sub(r"\s*\n \*\s*", " ", h)
    assert (_macro(h, f"{N}_DOF"), _macro(h, f"{N}_N_VELOCITY"), _macro(h, f"{N}_BASE_TYPE")) == ("10", "10",
                                                                                               '"holonomic"')
    for fact in ("Mobile base: a holonomic (omnidirectional) base", "qdot = (dx/dt, dy/dt, dyaw/dt, the arm's joint "
                 "velocities), the base's velocity in the world frame first",
                 f"max_velocity, |dx/dt| and |dy/dt| up to {V_LINEAR} m/s and |dyaw/dt| up to {V_ANGULAR} rad/s",
                 "Joints (the order of q, qdot and qddot"):
        assert fact in compact, fact
    assert " *         2  base_yaw                  1.0      (rad/s, the spec's base.max_velocity.angular)\n" in h
    assert "REFERENCE_OFFSET" not in h and "base_world_velocity" not in h and "J_nh" not in h
    fixed = panda_build.header.read_text()
    assert _macro(fixed, "PANDA_BASE_TYPE") == '"fixed"' and _macro(fixed, "PANDA_N_VELOCITY") == "7"
    assert "Mobile base" not in fixed and "base_world_velocity" not in fixed and "BASE_MAX" not in fixed
    assert " * Joints (the order of q, qdot and qddot; limits in rad or m):\n" in fixed
    assert "int panda_velocity_command(const double *qdot, const double *qddot, double dt, double *command);" in fixed


# ---- velocity commands ------------------------------------------------------------------------------------

def _urdf_velocity_limits(planner: Planner) -> dict[str, float]:
    """<limit velocity=...> of every joint in the robot's URDF, read here."""
    root = ET.parse(planner.manifest["robot"]["urdf"]).getroot()
    return {j.get("name"): float(j.find("limit").get("velocity")) for j in root.iter("joint")
            if j.find("limit") is not None and j.find("limit").get("velocity") is not None}


def test_velocity_limits_are_the_base_section_and_the_urdf(diff_drive, holonomic, planner):
    """The bounds velocity_command clips to: (linear, angular) on (v, omega) of a differential drive, (linear,
    linear, angular) on a holonomic base's world velocity, then the arm's URDF velocity limits; the same in the
    library (<name>_velocity_limits), the Python planner and the header's macros."""
    urdf = _urdf_velocity_limits(planner)
    arm = [urdf[f"panda_joint{i}"] for i in range(1, 8)]
    np.testing.assert_array_equal(diff_drive.planner.velocity_limits, [V_LINEAR, V_ANGULAR, *arm])
    np.testing.assert_array_equal(holonomic.planner.velocity_limits, [V_LINEAR, V_LINEAR, V_ANGULAR, *arm])
    np.testing.assert_array_equal(planner.velocity_limits, arm)
    for mp in (diff_drive, holonomic):
        got = np.empty(mp.planner.n_velocity)
        assert _c(getattr(mp.lib, f"{mp.name}_velocity_limits"))(_ptr(got)) == Status.OK
        np.testing.assert_array_equal(got, mp.planner.velocity_limits)
        assert _c(getattr(mp.lib, f"{mp.name}_velocity_limits"))(None) == Status.BAD_ARGUMENT


@pytest.mark.parametrize("kind", ["diff_drive", "holonomic", "fixed"])
def test_velocity_command_integrates_and_clips_at_the_limits(kind, request):
    """Inside the limits the command is qdot + dt * qddot and nothing is clipped; 300 random commands (up to 1.5
    times the limits) are numpy's clip of qdot + dt * qddot to [-limit, limit], exactly at the limit where clipped,
    and n_clipped counts the clipped entries."""
    p = request.getfixturevalue(kind).planner if kind != "fixed" else request.getfixturevalue("planner")
    lim = p.velocity_limits
    assert np.all(np.isfinite(lim))
    rng = np.random.default_rng(7)
    u = rng.uniform(-0.5, 0.5, p.n_velocity) * lim
    a = rng.normal(0.0, 1.0, p.n_velocity)
    command, n_clipped = p.velocity_command(u, a, 0.01)
    np.testing.assert_allclose(command, u + 0.01 * a, rtol=1e-15, atol=1e-15)
    assert n_clipped == 0 and not p.velocity_command(u, a, 0.01).clipped
    clipped_total = 0
    for _ in range(300):
        u = rng.uniform(-1.5, 1.5, p.n_velocity) * lim
        a = rng.normal(0.0, 20.0, p.n_velocity)
        dt = rng.uniform(1e-3, 0.05)
        raw = u + dt * a
        command, n_clipped = p.velocity_command(u, a, dt)
        over = np.abs(raw) > lim
        np.testing.assert_array_equal(command[over], np.sign(raw[over]) * lim[over])
        np.testing.assert_allclose(command[~over], raw[~over], rtol=1e-15, atol=1e-15)
        assert n_clipped == over.sum()
        clipped_total += n_clipped
    assert clipped_total > 0


def test_velocity_command_refuses_bad_arguments(diff_drive):
    """Python: dt not a finite number > 0 is a ValueError naming dt, a string a TypeError, a wrong shape a
    ValueError, NaN in qdot or qddot a PlannerError naming the input. C: ERR_BAD_ARGUMENT for every NULL pointer
    and bad dt (command set to 0), ERR_NONFINITE_INPUT for NaN/inf, the command in place (command = qdot)."""
    p = diff_drive.planner
    u, a = np.full(9, 0.1), np.full(9, 1.0)
    for dt in (0.0, -0.01, np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match=r"dt = .*: the control period must be a finite number of seconds > 0"):
            p.velocity_command(u, a, dt)
    with pytest.raises(TypeError, match="dt is str"):
        p.velocity_command(u, a, "0.01")
    with pytest.raises(ValueError, match=r"qddot has shape \(10,\), expected \(9,\)"):
        p.velocity_command(u, np.zeros(10), 0.01)
    bad = u.copy()
    bad[4] = np.nan
    with pytest.raises(PlannerError, match=r"NONFINITE_INPUT.*velocity_command: non-finite values in qdot at \[4\]"):
        p.velocity_command(bad, a, 0.01)
    with pytest.raises(PlannerError, match=r"non-finite values in qddot at \[0\]") as err:
        p.velocity_command(u, np.r_[np.inf, a[1:]], 0.01)
    assert err.value.status == Status.NONFINITE_INPUT

    fn = _c(getattr(diff_drive.lib, f"{diff_drive.name}_velocity_command"))
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p]
    out = np.full(9, 777.0)
    for args in ((None, _ptr(a), 0.01, _ptr(out)), (_ptr(u), None, 0.01, _ptr(out)), (_ptr(u), _ptr(a), 0.0, _ptr(out)),
                 (_ptr(u), _ptr(a), -1.0, _ptr(out)), (_ptr(u), _ptr(a), np.nan, _ptr(out)),
                 (_ptr(u), _ptr(a), np.inf, _ptr(out))):
        out[:] = 777.0
        assert fn(*args) == Status.BAD_ARGUMENT
        np.testing.assert_array_equal(out, 0.0)
    assert fn(_ptr(u), _ptr(a), 0.01, None) == Status.BAD_ARGUMENT
    assert fn(_ptr(bad), _ptr(a), 0.01, _ptr(out)) == Status.NONFINITE_INPUT and not out.any()
    # in place: u += dt udot, clipped (v up to 1 m/s)
    inplace = np.r_[0.995, -0.5, np.full(7, 0.1)]
    expect = np.clip(inplace + 0.01 * a, -p.velocity_limits, p.velocity_limits)
    assert fn(_ptr(inplace), _ptr(a), 0.01, _ptr(inplace)) == 1
    np.testing.assert_allclose(inplace, expect, rtol=1e-15)
    assert inplace[0] == V_LINEAR


def test_base_world_velocity_is_j_nh_u(diff_drive, holonomic, planner):
    """The differential drive's base world velocity is the first three rows of J_nh(q) u (fabgen.fabric.
    nonholonomic, and the unicycle written out) at any heading; the holonomic base's is qdot[:3]; a fixed base has
    none. In C: NULL arguments are ERR_BAD_ARGUMENT, NaN in yaw, v or omega ERR_NONFINITE_INPUT (velocity 0), and
    other entries are not read."""
    p = diff_drive.planner
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = np.r_[rng.uniform(-5, 5, 2), rng.uniform(-7, 7), rng.uniform(-1, 1, 7)]
        u = rng.normal(0.0, 1.0, 9)
        got = p.base_world_velocity(q, u)
        np.testing.assert_allclose(got, (j_nh(q, OFFSET) @ u)[:3], rtol=1e-14, atol=1e-15)
        c, s = np.cos(q[2]), np.sin(q[2])
        np.testing.assert_allclose(got, [u[0] * c - OFFSET * u[1] * s, u[0] * s + OFFSET * u[1] * c, u[1]],
                                   rtol=1e-14, atol=1e-15)
    u10 = rng.normal(size=10)
    np.testing.assert_array_equal(holonomic.planner.base_world_velocity(np.zeros(10), u10), u10[:3])
    with pytest.raises(ValueError, match="planner panda has a fixed base"):
        planner.base_world_velocity(np.zeros(7), np.zeros(7))

    fn = _c(getattr(diff_drive.lib, f"{diff_drive.name}_base_world_velocity"))
    q, u, out = np.zeros(10), np.full(9, 0.5), np.full(3, 777.0)
    assert fn(None, _ptr(u), _ptr(out)) == Status.BAD_ARGUMENT and not out.any()
    assert fn(_ptr(q), None, _ptr(out)) == Status.BAD_ARGUMENT
    assert fn(_ptr(q), _ptr(u), None) == Status.BAD_ARGUMENT
    q[5], u[6] = np.nan, np.inf   # not read
    assert fn(_ptr(q), _ptr(u), _ptr(out)) == Status.OK
    np.testing.assert_array_equal(out, [0.5, 0.5 * OFFSET, 0.5])
    q[2] = np.nan
    out[:] = 777.0
    assert fn(_ptr(q), _ptr(u), _ptr(out)) == Status.NONFINITE_INPUT and not out.any()
    with pytest.raises(PlannerError, match="NONFINITE_INPUT"):
        p.base_world_velocity(q, u)


# ---- loading ----------------------------------------------------------------------------------------------

def test_edited_mobile_manifest_is_refused(diff_drive, tmp_path):
    """A differential drive's manifest edited to the joint velocities (n_velocity = dof) or to another base type is
    refused naming the field."""
    for edit, pattern in ((lambda m: m["layout"].update(n_velocity=10),
                           r"layout\.n_velocity is 10, a diff_drive planner with layout\.dof 10 has 9 \(dof - 1: "
                           r"u = \(v, omega, the arm's joints\)\)"),
                          (lambda m: m["base"].update(type="holonomic"), r"base\.type is 'holonomic', layout\.base is "
                                                                         r"'diff_drive'"),
                          (lambda m: m["base"]["max_velocity"].update(angular=0.0),
                           r"base\.max_velocity\.angular must be a finite number > 0, got a number 0\.0")):
        d = tmp_path / "copy"
        shutil.rmtree(d, ignore_errors=True)
        shutil.copytree(diff_drive.build.dir, d)
        m = json.loads((d / "manifest.json").read_text())
        edit(m)
        (d / "manifest.json").write_text(json.dumps(m))
        with pytest.raises(PlannerLoadError, match=pattern):
            Planner(d)


# ---- an entry without a velocity limit -----------------------------------------------------------------------

def test_a_joint_without_a_velocity_limit_is_not_clipped(panda_build, tree_panda_without_a_limit, tmp_path):
    """A joint whose robot model has no velocity limit (0, negative or infinite) gets none in the manifest
    (``limit: null``), "none" in the header's table and INFINITY in the wrapper: velocity_command passes it through
    however large, and only there can qdot + dt * qddot overflow, which is ERR_NONFINITE_RESULT with the command 0.
    (The Panda's wrapper rendered with joint 4 unlimited, linked with its compiled tree.)"""
    spec, robot, layout = tree_panda_without_a_limit
    entries = velocity_entries(spec, robot, layout)
    assert [e["limit"] is None for e in entries] == [False, False, True, True, True, False, False]
    assert entries[2]["source"] is None and entries[0] == {"index": 0, "name": "panda_joint1", "limit": 2.175,
                                                           "source": "urdf"}
    m = load_manifest(panda_build.dir)
    m["velocities"] = entries
    (tmp_path / "panda.h").write_text(render_template("planner.h.j2", m))
    (tmp_path / "panda.c").write_text(render_template("planner.c.j2", m))
    header = (tmp_path / "panda.h").read_text()
    assert " *         3  panda_joint4              none     (not clipped: the robot model has no velocity limit)\n" \
        in header
    assert "static const double k_velocity_limit[NU] = {2.175, 2.175, INFINITY, INFINITY, INFINITY, 2.61, 2.61};" in \
        (tmp_path / "panda.c").read_text()
    (tmp_path / "main.c").write_text(r'''#include <math.h>
#include <stdio.h>
#include "panda.h"
int main(void) {
    double u[PANDA_N_VELOCITY] = {0.1, 0.1, 0.1, 1e308, 5.0, 0.1, 0.1}, a[PANDA_N_VELOCITY] = {0}, c[PANDA_N_VELOCITY];
    double limits[PANDA_N_VELOCITY];
    int n = panda_velocity_command(u, a, 0.01, c), overflow;
    printf("%d %.17g %.17g %.17g ", n, c[0], c[3], c[4]);
    panda_velocity_limits(limits);
    a[3] = 1e308;
    overflow = panda_velocity_command(u, a, 10.0, c);
    printf("%d %.17g %d %d\n", overflow, c[3], isinf(limits[3]) && limits[3] > 0, isinf(limits[4]) && limits[4] > 0);
    return 0;
}
''')
    cc = shutil.which("cc") or shutil.which("gcc")
    exe = tmp_path / "main"
    p = subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{tmp_path}",
                        f"-I{panda_build.dir}", "-o", str(exe), str(tmp_path / "main.c"), str(tmp_path / "panda.c"),
                        str(panda_build.dir / "panda_tree.o"), "-lm"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    # 1e308 and 5.0 pass where there is no limit; then 1e308 + 10 * 1e308 overflows there
    assert out == ["0", "0.10000000000000001", "1e+308", "5", str(Status.NONFINITE_RESULT.value), "0", "1", "1"]


@pytest.fixture()
def tree_panda_without_a_limit():
    """The Panda's spec, robot and layout with the model's velocity limits of joints 3, 4 and 5 set to 0, -1 and
    infinity (a URDF without them)."""
    tree = _build.tree("panda")
    model = pin.Model(tree.robot.model)
    limits = model.velocityLimit.copy()
    limits[2:5] = [0.0, -1.0, np.inf]
    model.velocityLimit = limits
    return tree.spec, dataclasses.replace(tree.robot, model=model), tree.layout


@pytest.mark.parametrize("name", ["panda", "boxer_panda", "boxer_panda_holonomic", "iiwa7"])
def test_the_spec_a_build_writes_reads_back_to_the_same_spec(name):
    """spec.yaml of a build folder is the spec as a user writes it: parse_spec reads it back to the same hash
    (a base section in the spec's own keys; the footprint spheres added once, by parsing)."""
    from fabgen.codegen.build import spec_document
    from fabgen.spec import parse_spec

    spec = load_spec(name)
    doc = spec_document(spec)
    back = parse_spec(yaml.safe_load(yaml.safe_dump(doc)))
    assert back.hash() == spec.hash()
    assert back.collision_spheres == spec.collision_spheres


def test_a_mobile_build_folder_loads_on_its_own_in_the_simulator(diff_drive, tmp_path, capsys):
    """fabgen sim on a mobile planner folder (its spec read back from spec.yaml): a mobile_reach episode runs and
    reports the base's slip, at the integrator's precision."""
    import argparse

    from fabgen.sim import cli

    parser = argparse.ArgumentParser(prog="fabgen")
    cli.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sim", str(diff_drive.build.dir), "--scenario", "mobile_reach", "--duration", "4",
                              "--out", str(tmp_path), "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    metrics = out.get("metrics", out)
    assert 0 <= metrics["max_slip"] < 1e-8
