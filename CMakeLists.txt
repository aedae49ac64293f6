cmake_minimum_required(VERSION 3.22)
project(pcc_ik VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(PCC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PCC_BUILD_BENCHMARKS "Build Google Benchmark executables" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
if(PCC_SANITIZE)
  # vptr is left out: LCM 1.5.3's C++ subscription callbacks (lcm-cpp-impl.hpp)
  # trip it on every message although ASan finds no memory error there.
  # -O1: Eigen at -O0 is ~100x slower, too slow for the daemon's 1 kHz tests.
  add_compile_options(-O1 -fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_compile_definitions(PCC_SANITIZE=1)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

# LCM 1.5.3 comes from the project's .venv (PyPI wheel ships the CMake package).
file(GLOB _pcc_lcm_hints "${CMAKE_SOURCE_DIR}/.venv/lib/python3*/site-packages/lib/lcm/cmake")
find_package(lcm 1.5.3 CONFIG REQUIRED HINTS ${_pcc_lcm_hints})
include(${LCM_USE_FILE})

# ---- kinematics library: Eigen only (no LCM, no YAML) -------------------------
add_library(pcc_kinematics
  src/kinematics/segment.cpp
  src/kinematics/one_segment.cpp
  src/kinematics/two_segment.cpp
  src/kinematics/three_segment.cpp
  src/kinematics/jacobian.cpp)
target_include_directories(pcc_kinematics PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(pcc_kinematics PUBLIC Eigen3::Eigen)

# ---- minimal-change solver: Eigen only ---------------------------------------
add_library(pcc_solver src/solver/solver.cpp)
target_link_libraries(pcc_solver PUBLIC pcc_kinematics)

# ---- YAML configuration (start-up only) --------------------------------------
add_library(pcc_config src/config/config.cpp)
target_link_libraries(pcc_config PUBLIC pcc_solver PRIVATE yaml-cpp)

# ---- LCM message types (generated; none hand-written) -------------------------
set(PCC_LCMTYPES lcmtypes/pcc_target_pose_t.lcm lcmtypes/pcc_configuration_t.lcm lcmtypes/pcc_status_t.lcm)
set(PCC_LCMGEN_DIR ${CMAKE_BINARY_DIR}/lcmgen)
lcm_wrap_types(
  CPP_HEADERS pcc_lcm_cpp_headers
  PYTHON_SOURCES pcc_lcm_python_sources
  DESTINATION ${PCC_LCMGEN_DIR}
  ${PCC_LCMTYPES})
lcm_add_library(pcc_lcmtypes CPP ${pcc_lcm_cpp_headers})
# Generated C++ headers are included as <pcc/target_pose_t.hpp>.
target_include_directories(pcc_lcmtypes INTERFACE $<BUILD_INTERFACE:${PCC_LCMGEN_DIR}>)
add_custom_target(pcc_lcm_python ALL DEPENDS ${pcc_lcm_python_sources})

# ---- command-line tool --------------------------------------------------------
add_executable(pcc-ik src/cli/pcc_ik_main.cpp src/cli/json_io.cpp)
target_link_libraries(pcc-ik PRIVATE pcc_kinematics pcc_solver pcc_config nlohmann_json::nlohmann_json)

# ---- the daemon --------------------------------------------------------------
add_library(pcc_daemon src/daemon/daemon.cpp)
target_include_directories(pcc_daemon PUBLIC ${CMAKE_SOURCE_DIR}/src/daemon)
target_link_libraries(pcc_daemon PUBLIC pcc_solver pcc_config pcc_lcmtypes lcm Threads::Threads)
add_executable(pcc-ikd src/daemon/pcc_ikd_main.cpp)
target_link_libraries(pcc-ikd PRIVATE pcc_daemon)

# ---- tests --------------------------------------------------------------------
enable_testing()
add_subdirectory(tests)

if(PCC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
