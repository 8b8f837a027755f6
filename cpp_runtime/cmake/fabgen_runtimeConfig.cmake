# fabgen_runtimeConfig.cmake: CMake package of fabgen's header-only C++17 wrapper (fabgen/planner.hpp).
#
#     find_package(fabgen_runtime CONFIG REQUIRED)
#     target_link_libraries(my_controller PRIVATE fabgen::runtime fabgen::<planner>)
#
# Installed by `cmake --install` of cpp_runtime, and written into cpp_runtime's build folder: either
# location on CMAKE_PREFIX_PATH (or in fabgen_runtime_DIR) is found. A planner is a package of its own
# (find_package(<planner> CONFIG REQUIRED PATHS <folder written by fabgen build> NO_DEFAULT_PATH)).
include("${CMAKE_CURRENT_LIST_DIR}/fabgen_runtimeTargets.cmake")
set(fabgen_runtime_FOUND TRUE)
