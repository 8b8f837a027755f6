"""cpp_runtime: the C++ wrapper compiles cleanly, the CMake project links a generated planner (both
add_subdirectory and find_package), the example controller reaches its goal around a moving obstacle above a
floor plane and tracks a moving goal given its velocity, ctest passes,
and a project outside the repository links the fabgen::runtime target (installed, from the build tree, or by
add_subdirectory); the wrapper's tests, the example and the outside project also run on a differential-drive
planner (boxer_panda, whose qdot and qddot hold u and udot)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import _build
from fabgen import Planner

CPP_RUNTIME = Path(__file__).resolve().parents[1] / "cpp_runtime"
CMAKE = shutil.which("cmake")
CXX = shutil.which("c++") or shutil.which("g++")

needs_toolchain = pytest.mark.skipif(CMAKE is None or CXX is None, reason="cmake and a C++ compiler are needed")


@pytest.fixture(scope="session")
def panda():
    return _build.build("panda")


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    assert p.returncode == 0, f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}"
    return p.stdout


@needs_toolchain
def test_wrapper_and_traits_compile_with_werror(panda, tmp_path):
    tu = tmp_path / "tu.cpp"
    tu.write_text('#include <fabgen/planner.hpp>\n#include <vector>\n#include "panda_traits.hpp"\n'
                  "int main() {\n  const fabgen::Planner<fabgen_planners::panda> p;\n"
                  "  fabgen::Planner<fabgen_planners::panda>::Joints q{}, qd{};\n"
                  "  const std::vector<fabgen::Obstacle> o{{0.5, 0.0, 0.4, 0.05, 0.0, -0.1, 0.0}};\n"
                  "  const std::array<fabgen::Plane, 1> pl{{{0.0, 0.0, 1.0, 0.0}}};\n"
                  "  const fabgen::Box b[1] = {{0.5, 0.3, 0.2, 0.1, 0.1, 0.1, 0.3}};\n"
                  "  fabgen::World w;\n  w.goal_velocity = {0.05, 0.0, 0.0};\n  w.set_obstacles(o).set_planes(pl);\n"
                  "  w.boxes = b;\n  w.n_boxes = 1;\n"
                  "  return p.step(q, qd, p.forward_kinematics(q), w).ok() &&\n"
                  "         p.step(q, qd, p.forward_kinematics(q)).ok() ? 0 : 1;\n}\n")
    _run([CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{CPP_RUNTIME / 'include'}",
          f"-I{panda.dir}", "-fsyntax-only", str(tu)])
    # the C header alone, compiled as C++
    hdr = tmp_path / "hdr.cpp"
    hdr.write_text('#include "panda.h"\nint main() { return panda_default_params()[0] > 0 ? 0 : 1; }\n')
    _run([CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{panda.dir}", "-fsyntax-only",
          str(hdr)])


@needs_toolchain
def test_world_refuses_a_temporary_container(tmp_path):
    """A World views its containers: a temporary's storage ends with the statement, so set_<kind> on one would
    leave a dangling view. The header deletes those overloads: such code does not compile, a named one does."""
    kinds = {"obstacles": "Obstacle", "planes": "Plane", "boxes": "Box", "capsules": "Capsule"}
    for port, cpp_type in kinds.items():
        for arg, compiles in ((f"std::vector<fabgen::{cpp_type}>{{}}", False), ("named", True)):
            tu = tmp_path / f"{port}.cpp"
            tu.write_text("#include <fabgen/world.hpp>\n#include <vector>\n"
                          f"int main() {{\n  const std::vector<fabgen::{cpp_type}> named(1);\n  fabgen::World w;\n"
                          f"  w.set_{port}({arg});\n  return static_cast<int>(w.n_{port});\n}}\n")
            p = subprocess.run([CXX, "-std=c++17", "-Wall", "-Werror", f"-I{CPP_RUNTIME / 'include'}",
                                "-fsyntax-only", str(tu)], capture_output=True, text=True)
            assert (p.returncode == 0) == compiles, (port, arg, p.stderr)
            if not compiles:
                assert "delete" in p.stderr, p.stderr


@needs_toolchain
def test_cmake_project_builds_and_ctest_passes(panda, tmp_path):
    """add_subdirectory of the planner folder, -Werror on the wrapper and examples, then ctest (which also
    builds and runs the outside consumer project with add_subdirectory and with find_package of fabgen::runtime)."""
    build = tmp_path / "build"
    _run([CMAKE, "-S", str(CPP_RUNTIME), "-B", str(build), f"-DFABGEN_PLANNER_DIR={panda.dir}",
          "-DFABGEN_WERROR=ON", "-DCMAKE_BUILD_TYPE=Release"])
    _run([CMAKE, "--build", str(build), "-j", "2"])
    out = _run(["ctest", "--test-dir", str(build), "--output-on-failure"])
    assert "100% tests passed" in out
    # ctest also builds and runs the outside consumer project both ways (add_subdirectory, find_package)
    for name in ("reach_around_obstacle", "planner_wrapper", "consumer_add_subdirectory", "consumer_find_package"):
        assert re.search(rf"Test +#\d+: {name} \.+ +Passed", out), (name, out)
    # the example on its own: the goal is reached with the moving obstacle and the floor present, and the
    # moving goal is tracked when the planner is told its velocity (and lags behind when it is not)
    example = _run([str(build / "reach_around_obstacle")])
    assert re.search(r"obstacle: radius 0\.05 m, velocity \(-?[0-9.]+, -?[0-9.]+, 0\) m/s", example), example
    assert "floor: the plane z = " in example
    m = re.search(r"with obstacle: reached after \d+ steps .* error ([0-9.]+) m", example)
    assert m, example
    assert float(m.group(1)) < 0.02
    m = re.search(r"moving goal \(velocity .* m/s for 2\.0 s\): lag ([0-9.]+) m with its velocity, ([0-9.]+) m without",
                  example)
    assert m, example
    told, blind = float(m.group(1)), float(m.group(2))
    assert told < 0.01 and blind > 2 * told, example
    # it fails (exit code 1) when it cannot reach the goal in time
    p = subprocess.run([str(build / "reach_around_obstacle"), "--steps", "20"], capture_output=True, text=True)
    assert p.returncode == 1 and "NOT reached" in p.stdout


@needs_toolchain
def test_find_package_imports_the_prebuilt_library(panda, tmp_path):
    build = tmp_path / "build"
    _run([CMAKE, "-S", str(CPP_RUNTIME), "-B", str(build), f"-DFABGEN_PLANNER_DIR={panda.dir}",
          "-DFABGEN_USE_FIND_PACKAGE=ON"])
    _run([CMAKE, "--build", str(build), "-j", "2", "--target", "test_planner"])
    out = _run([str(build / "test_planner")])
    assert "panda: 0 failure(s)" in out
    ldd = shutil.which("ldd")
    if ldd:
        assert str(panda.library) in _run([ldd, str(build / "test_planner")])


@needs_toolchain
def test_cmake_refuses_a_folder_that_is_not_a_planner(tmp_path):
    p = subprocess.run([CMAKE, "-S", str(CPP_RUNTIME), "-B", str(tmp_path / "b"), f"-DFABGEN_PLANNER_DIR={tmp_path}"],
                       capture_output=True, text=True)
    assert p.returncode != 0 and "is not a planner folder" in p.stderr


def _consumer_step(consumer_build: Path) -> tuple[int, np.ndarray]:
    """Run the consumer project's program: its status and qddot."""
    out = _run([str(consumer_build / "consumer")])
    m = re.fullmatch(r"status (-?\d+) qddot((?: \S+)+)\n", out)
    assert m, out
    return int(m.group(1)), np.array([float(v) for v in m.group(2).split()])


def _python_step(panda) -> np.ndarray:
    """The consumer's step (middle of the joint ranges, at rest, goal 10 cm along x moving along y, a rising
    obstacle below the end effector, a floor) through the Python wrapper, for the planner of the build ``panda``."""
    planner = Planner(panda.dir)
    joints = planner.manifest["joints"]
    q = np.array([0.5 * (j["lower"] + j["upper"]) if j["lower"] is not None and j["upper"] is not None else 0.0
                  for j in joints])
    goal = planner.forward_kinematics(q)
    obstacle = np.array([[*goal[:3] - [0.0, 0.0, 0.3], 0.05, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0]])
    goal[0] += 0.1
    return planner.compute(q, np.zeros(planner.n_velocity), goal, obstacle, goal_velocity=np.array([0.0, 0.05, 0.0]),
                           planes=np.array([[0.0, 0.0, 1.0, -1.0]]))


def _build_consumer(tmp_path: Path, panda, name: str, *defs: str) -> Path:
    """Configure and build cpp_runtime/tests/consumer, copied outside the repository, with the -D definitions."""
    src = tmp_path / "consumer"
    if not src.exists():
        shutil.copytree(CPP_RUNTIME / "tests" / "consumer", src)
    build = tmp_path / name
    _run([CMAKE, "-S", str(src), "-B", str(build), f"-DFABGEN_PLANNER_DIR={panda.dir}", *defs])
    _run([CMAKE, "--build", str(build), "-j", "2"])
    return build


@needs_toolchain
def test_external_project_finds_the_installed_and_the_build_tree_runtime(panda, tmp_path):
    """cpp_runtime configured without a planner defines and exports fabgen::runtime only; a project elsewhere
    finds it with find_package, installed (cmake --install) or in the build folder, and links it."""
    runtime_build, prefix = tmp_path / "runtime-build", tmp_path / "prefix"
    out = _run([CMAKE, "-S", str(CPP_RUNTIME), "-B", str(runtime_build), f"-DCMAKE_INSTALL_PREFIX={prefix}"])
    assert "no FABGEN_PLANNER_DIR, so no examples or tests" in out
    _run([CMAKE, "--install", str(runtime_build)])
    assert (prefix / "include" / "fabgen" / "planner.hpp").read_bytes() == \
        (CPP_RUNTIME / "include" / "fabgen" / "planner.hpp").read_bytes()
    expected = _python_step(panda)
    for name, root, include in (("installed", prefix, prefix / "include"),
                                ("build-tree", runtime_build, CPP_RUNTIME / "include")):
        build = _build_consumer(tmp_path, panda, name, f"-DCMAKE_PREFIX_PATH={root}")
        cache = (build / "CMakeCache.txt").read_text()
        assert re.search(rf"^fabgen_runtime_DIR:PATH={re.escape(str(root))}", cache, re.M), name
        # the consumer compiles against the package's include folder
        flags = (build / "CMakeFiles" / "consumer.dir" / "flags.make").read_text()
        assert str(include) in flags, (name, flags)
        status, qddot = _consumer_step(build)
        assert status == 0
        np.testing.assert_allclose(qddot, expected, rtol=1e-12, atol=1e-12)


@needs_toolchain
def test_external_project_adds_the_runtime_as_a_subdirectory(panda, tmp_path):
    build = _build_consumer(tmp_path, panda, "sub", f"-DFABGEN_RUNTIME_SOURCE_DIR={CPP_RUNTIME}")
    # a subproject adds no install rules of its own, and builds no examples
    assert not (build / "fabgen_runtime" / "fabgen_runtimeConfig.cmake").exists()
    assert not (build / "fabgen_runtime" / "reach_around_obstacle").exists()
    status, qddot = _consumer_step(build)
    assert status == 0
    np.testing.assert_allclose(qddot, _python_step(panda), rtol=1e-12, atol=1e-12)


def _example_results(example: str) -> tuple[float, float, float]:
    """The example's error with the obstacle, and its lag behind the moving goal with and without its velocity."""
    m = re.search(r"with obstacle: reached after \d+ steps .* error ([0-9.]+) m", example)
    lag = re.search(r"moving goal \(velocity .* m/s for 2\.0 s\): lag ([0-9.]+) m with its velocity, ([0-9.]+) m "
                    r"without", example)
    assert m and lag, example
    return float(m.group(1)), float(lag.group(1)), float(lag.group(2))


@needs_toolchain
def test_wrapper_example_and_consumer_on_a_differential_drive_planner(tmp_path):
    """boxer_panda, imported with find_package (-Werror on the C++): the wrapper's tests pass (the velocity command
    inside and at the limits, coordinate_velocity = J_nh(q) u, contact with a box around the base wherever it is);
    the example, which integrates udot and moves the coordinates with J_nh(q) u, reaches its goal around the
    moving obstacle above the floor and tracks the moving goal; the outside project's step equals the Python
    wrapper's."""
    diff = _build.build("boxer_panda")
    build = tmp_path / "build"
    _run([CMAKE, "-S", str(CPP_RUNTIME), "-B", str(build), f"-DFABGEN_PLANNER_DIR={diff.dir}",
          "-DFABGEN_USE_FIND_PACKAGE=ON", "-DFABGEN_WERROR=ON"])
    _run([CMAKE, "--build", str(build), "-j", "2", "--target", "test_planner", "reach_around_obstacle"])
    assert "boxer_panda: 0 failure(s)" in _run([str(build / "test_planner")])
    error, told, blind = _example_results(_run([str(build / "reach_around_obstacle")]))
    assert error < 0.02 and told < 0.01 and blind > 2 * told
    status, qddot = _consumer_step(_build_consumer(tmp_path, diff, "consumer",
                                                   f"-DFABGEN_RUNTIME_SOURCE_DIR={CPP_RUNTIME}"))
    assert status == 0 and qddot.shape == (9,)
    np.testing.assert_allclose(qddot, _python_step(diff), rtol=1e-12, atol=1e-12)


def test_world_header_is_generated_from_the_registry():
    """cpp_runtime's fabgen/world.hpp is what scripts/generate_cpp_world.py renders from the world kinds now."""
    from fabgen.codegen.render import render_cpp_world

    assert (CPP_RUNTIME / "include" / "fabgen" / "world.hpp").read_text() == render_cpp_world(), \
        "cpp_runtime/include/fabgen/world.hpp is stale: run python scripts/generate_cpp_world.py"


@needs_toolchain
def test_capsules_reach_the_cpp_wrapper(panda, tmp_path):
    """fabgen::Capsule rows through fabgen::World give the Python planner's qddot (1e-12) on a planner with
    capsule slots; on one without them a World with capsules is Status::bad_argument."""
    caps = _build.build(_build.spec_file("panda", "panda_capsules", max_capsules=2))
    q = np.array([0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0])
    capsule = [0.3, -0.3, 0.6, 0.3, 0.3, 0.6, 0.05, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0]
    for build, traits in ((caps, "panda_capsules"), (panda, "panda")):
        tu = tmp_path / f"{traits}.cpp"
        tu.write_text(f'#include <cstdio>\n#include <vector>\n#include <fabgen/planner.hpp>\n#include "{traits}_traits.hpp"\n'
                      f"int main() {{\n  const fabgen::Planner<fabgen_planners::{traits}> p;\n"
                      f"  fabgen::Planner<fabgen_planners::{traits}>::Joints q{{{', '.join(map(str, q))}}}, qd{{}};\n"
                      f"  const std::vector<fabgen::Capsule> c{{{{{', '.join(map(str, capsule))}}}}};\n"
                      "  fabgen::World w;\n  w.set_capsules(c);\n"
                      "  auto goal = p.forward_kinematics(q);\n  goal[0] += 0.2;\n"
                      "  const auto r = p.step(q, qd, goal, w);\n  std::printf(\"%d\", static_cast<int>(r.status));\n"
                      "  for (double a : r.qddot) std::printf(\" %.17g\", a);\n  std::printf(\"\\n\");\n}\n")
        exe = tmp_path / traits
        _run([CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{CPP_RUNTIME / 'include'}",
              f"-I{build.dir}", "-o", str(exe), str(tu), f"-L{build.dir}", f"-l{build.name}",
              f"-Wl,-rpath,{build.dir}"])
        status, *qddot = _run([str(exe)]).split()
        planner = Planner(build.dir)
        goal = planner.forward_kinematics(q)
        goal[0] += 0.2
        if traits == "panda":
            assert int(status) == -1   # Status::bad_argument: the planner has no capsule slots
            continue
        want = planner.compute_ex(q, np.zeros(7), goal, capsules=np.array([capsule]))
        assert int(status) == want.status
        np.testing.assert_allclose(np.array(qddot, dtype=float), want.qddot, rtol=1e-12, atol=1e-12)


@needs_toolchain
def test_a_field_reaches_the_cpp_wrapper(panda, tmp_path):
    """fabgen::FieldGrid through Planner::field_samples and World::set_field gives the Python planner's samples
    and qddot (1e-12) on a planner with a distance field."""
    from fabgen.field import DistanceField

    build = _build.build(_build.spec_file("panda", "panda_field", distance_field=True))
    q = np.array([0.0, -1.0, 0.0, -1.501, 0.0, 1.8675, 0.0])
    origin, dims, h = np.array([-0.5, -0.6, -0.1]), (50, 40, 45), 0.03
    field = DistanceField.from_world({"obstacles": [[0.5, 0.1, 0.45, 0.08]]}, origin, dims, h)
    (tmp_path / "field.bin").write_bytes(field.values.tobytes())
    tu = tmp_path / "field.cpp"
    tu.write_text('#include <cstdio>\n#include <vector>\n#include <fabgen/planner.hpp>\n#include "panda_field_traits.hpp"\n'
                  "int main(int, char** argv) {\n  const fabgen::Planner<fabgen_planners::panda_field> p;\n"
                  f"  std::vector<double> d({int(np.prod(dims))});\n"
                  "  std::FILE* f = std::fopen(argv[1], \"rb\");\n"
                  "  if (!f || std::fread(d.data(), sizeof(double), d.size(), f) != d.size()) return 2;\n"
                  "  std::fclose(f);\n"
                  f"  const fabgen::FieldGrid grid{{{{{', '.join(map(str, origin))}}}, {h}, {{{', '.join(map(str, dims))}}}, d.data()}};\n"
                  f"  fabgen::Planner<fabgen_planners::panda_field>::Joints q{{{', '.join(map(str, q))}}}, qd{{}};\n"
                  "  const auto samples = p.field_samples(q, grid);\n"
                  "  fabgen::World w;\n  w.set_field(samples);\n"
                  "  auto goal = p.forward_kinematics(q);\n  goal[0] += 0.2;\n"
                  "  const auto r = p.step(q, qd, goal, w);\n  std::printf(\"%d\", static_cast<int>(r.status));\n"
                  "  for (double a : r.qddot) std::printf(\" %.17g\", a);\n"
                  "  for (const auto& s : samples) std::printf(\" %.17g\", s.distance);\n  std::printf(\"\\n\");\n}\n")
    exe = tmp_path / "field"
    _run([CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{CPP_RUNTIME / 'include'}",
          f"-I{build.dir}", "-o", str(exe), str(tu), f"-L{build.dir}", f"-l{build.name}",
          f"-Wl,-rpath,{build.dir}"])
    out = [float(v) for v in _run([str(exe), str(tmp_path / "field.bin")]).split()]
    planner = Planner(build.dir)
    samples = planner.field_samples(q, field)
    goal = planner.forward_kinematics(q)
    goal[0] += 0.2
    want = planner.compute_ex(q, np.zeros(7), goal, field=samples)
    assert out[0] == want.status
    np.testing.assert_allclose(out[1:8], want.qddot, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out[8:], samples[:, 0], rtol=1e-12, atol=1e-15)
    assert np.all(samples[:, 11] == 1)   # every sphere inside the grid: the field acts
