"""cpp_runtime: the C++ wrapper compiles cleanly, the CMake project links a generated planner (both
add_subdirectory and find_package), the example controller reaches its goal around an obstacle, ctest passes."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

import _build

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
    tu.write_text('#include <fabgen/planner.hpp>\n#include "panda_traits.hpp"\n'
                  "int main() {\n  const fabgen::Planner<fabgen_planners::panda> p;\n"
                  "  fabgen::Planner<fabgen_planners::panda>::Joints q{}, qd{};\n"
                  "  return p.step(q, qd, p.forward_kinematics(q)).ok() ? 0 : 1;\n}\n")
    _run([CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{CPP_RUNTIME / 'include'}",
          f"-I{panda.dir}", "-fsyntax-only", str(tu)])
    # the C header alone, compiled as C++
    hdr = tmp_path / "hdr.cpp"
    hdr.write_text('#include "panda.h"\nint main() { return panda_default_params()[0] > 0 ? 0 : 1; }\n')
    _run([CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{panda.dir}", "-fsyntax-only",
          str(hdr)])


@needs_toolchain
def test_cmake_project_builds_and_ctest_passes(panda, tmp_path):
    """add_subdirectory of the planner folder, -Werror on the wrapper and examples, then ctest."""
    build = tmp_path / "build"
    _run([CMAKE, "-S", str(CPP_RUNTIME), "-B", str(build), f"-DFABGEN_PLANNER_DIR={panda.dir}",
          "-DFABGEN_WERROR=ON", "-DCMAKE_BUILD_TYPE=Release"])
    _run([CMAKE, "--build", str(build), "-j", "2"])
    out = _run(["ctest", "--test-dir", str(build), "--output-on-failure"])
    assert "100% tests passed" in out
    # the example on its own: the goal is reached with the obstacle present
    example = _run([str(build / "reach_around_obstacle")])
    m = re.search(r"with obstacle: reached after \d+ steps .* error ([0-9.]+) m", example)
    assert m, example
    assert float(m.group(1)) < 0.02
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
