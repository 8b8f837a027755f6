# A project outside fabgen that links the C++ runtime and a generated planner, as a controller would.
# tests/test_cpp_runtime.py copies it out of the repository and configures it both ways:
#
#     cmake -S . -B build -DFABGEN_PLANNER_DIR=<planner folder> -DCMAKE_PREFIX_PATH=<cpp_runtime install or build>
#     cmake -S . -B build -DFABGEN_PLANNER_DIR=<planner folder> -DFABGEN_RUNTIME_SOURCE_DIR=<cpp_runtime>
#
# FABGEN_RUNTIME_SOURCE_DIR set: add_subdirectory of cpp_runtime; else find_package(fabgen_runtime).
cmake_minimum_required(VERSION 3.19)
project(fabgen_consumer LANGUAGES CXX)

set(FABGEN_PLANNER_DIR "" CACHE PATH "folder written by fabgen build")
set(FABGEN_RUNTIME_SOURCE_DIR "" CACHE PATH "cpp_runtime folder to add_subdirectory (else: find_package)")

if(FABGEN_RUNTIME_SOURCE_DIR)
  add_subdirectory("${FABGEN_RUNTIME_SOURCE_DIR}" fabgen_runtime)
else()
  find_package(fabgen_runtime CONFIG REQUIRED)
endif()

file(READ "${FABGEN_PLANNER_DIR}/manifest.json" _manifest)
string(JSON _planner GET "${_manifest}" name)
find_package(${_planner} CONFIG REQUIRED PATHS "${FABGEN_PLANNER_DIR}" NO_DEFAULT_PATH)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE fabgen::runtime fabgen::${_planner})
target_compile_definitions(consumer PRIVATE FABGEN_PLANNER_TRAITS_HEADER="${_planner}_traits.hpp"
                                            FABGEN_PLANNER_TRAITS=fabgen_planners::${_planner})
target_compile_options(consumer PRIVATE -Wall -Wextra -Werror)
