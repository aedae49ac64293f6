cmake_minimum_required(VERSION 3.22)
project(pcc_ik VERSION 0.4.0
        DESCRIPTION "Real-time PCC inverse kinematics for three-segment continuum robots (library, LCM daemon, CLI)"
        HOMEPAGE_URL "https://github.com/pcc-ik/pcc-ik"
        LANGUAGES C CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Tests and benchmarks (and so GoogleTest and Google Benchmark) only when asked
# for: on by default at the top level and in the presets, off when pcc-ik is
# pulled in with add_subdirectory().
option(PCC_BUILD_TESTS "Build the GoogleTest suites" ${PROJECT_IS_TOP_LEVEL})
option(PCC_BUILD_BENCHMARKS "Build the Google Benchmark executables" ${PROJECT_IS_TOP_LEVEL})
option(PCC_BUILD_JAVA "Build the Java LCM types jar (for lcm-spy) when a JDK is found" ON)
option(PCC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PCC_FUZZ "Build the libFuzzer targets in fuzz/ (clang; ASan+UBSan)" OFF)
option(PCC_TSAN "Build with ThreadSanitizer (the tsan preset: the mailbox stress test)" OFF)
# The libraries alone (kinematics, solver, config) need only Eigen and yaml-cpp;
# the tools (LCM types, pcc-ik, pcc-ikd) and the install rules need LCM and
# nlohmann_json. The Python module (python/) builds the libraries alone.
option(PCC_BUILD_TOOLS "Build the LCM types, pcc-ik and pcc-ikd, with their install rules" ON)
# Install layout. Relative paths follow --prefix; the Debian package sets them
# absolute (packaging/ and the `package` preset), so /etc and /lib are used there.
set(PCC_INSTALL_SYSCONFDIR "${CMAKE_INSTALL_SYSCONFDIR}/pcc-ik" CACHE STRING "Where pcc-ik.yaml is installed")
set(PCC_INSTALL_UNITDIR "lib/systemd/system" CACHE STRING "Where the systemd unit is installed")

if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()
# The static libraries may be linked into a consumer's shared library.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

add_compile_options(-Wall -Wextra -Wpedantic)
# The presets build with line tables only (-g1): sanitizer reports and perf
# still get file:line, and the builds take about 40 % less time than with -g.
if(PCC_SANITIZE)
  # vptr is left out: LCM 1.5.3's C++ subscription callbacks (lcm-cpp-impl.hpp)
  # trip it on every message although ASan finds no memory error there.
  # -O1: Eigen at -O0 is ~100x slower, too slow for the daemon's 1 kHz tests.
  add_compile_options(-O1 -fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_compile_definitions(PCC_SANITIZE=1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PCC_TSAN)
  add_compile_options(-O1 -g1 -fsanitize=thread -fno-omit-frame-pointer)
  add_compile_definitions(PCC_SANITIZE=1)
  add_link_options(-fsanitize=thread)
endif()
if(PCC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PCC_FUZZ needs clang (libFuzzer): use the 'fuzz' preset")
  endif()
  # Everything instrumented for coverage and checked by ASan+UBSan; only the
  # fuzz targets link libFuzzer's main.
  add_compile_options(-O1 -g1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize=vptr
                      -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_compile_definitions(PCC_SANITIZE=1)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(Threads REQUIRED)
if(PCC_BUILD_TOOLS)
  find_package(nlohmann_json 3.10 REQUIRED)

  # LCM 1.5.3 comes from the project's .venv (the PyPI wheel ships the CMake
  # package); a parent project may have found it already, or pass lcm_DIR.
  if(NOT TARGET lcm)
    file(GLOB _pcc_lcm_hints "${PROJECT_SOURCE_DIR}/.venv/lib/python3*/site-packages/lib/lcm/cmake")
    find_package(lcm 1.5.3 CONFIG REQUIRED HINTS ${_pcc_lcm_hints})
  endif()
  include(${LCM_USE_FILE})
  # Visible to a parent project that links our targets (add_subdirectory).
  foreach(_t lcm Eigen3::Eigen yaml-cpp)
    get_target_property(_imported ${_t} IMPORTED)
    get_target_property(_global ${_t} IMPORTED_GLOBAL)
    if(_imported AND NOT _global)
      set_target_properties(${_t} PROPERTIES IMPORTED_GLOBAL TRUE)
    endif()
  endforeach()
endif()

set(PCC_INCLUDE_DIRS $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

# pcc_add_library(<target> <export name> sources...): a library with its pcc:: alias.
function(pcc_add_library target export_name)
  add_library(${target} ${ARGN})
  add_library(pcc::${export_name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name})
endfunction()

# ---- kinematics library: Eigen only (no LCM, no YAML) -------------------------
pcc_add_library(pcc_kinematics kinematics
  src/kinematics/segment.cpp
  src/kinematics/one_segment.cpp
  src/kinematics/two_segment.cpp
  src/kinematics/three_segment.cpp
  src/kinematics/jacobian.cpp
  src/actuators/actuators.cpp)
target_include_directories(pcc_kinematics PUBLIC ${PCC_INCLUDE_DIRS})
target_compile_features(pcc_kinematics PUBLIC cxx_std_17)
target_link_libraries(pcc_kinematics PUBLIC Eigen3::Eigen)

# ---- minimal-change solver: Eigen only ---------------------------------------
pcc_add_library(pcc_solver solver src/solver/solver.cpp src/solver/sqp.cpp src/solver/global.cpp src/solver/corner.cpp src/solver/batch.cpp
                src/motion/motion.cpp)
target_link_libraries(pcc_solver PUBLIC pcc_kinematics Threads::Threads)

# The tick path (FK, Jacobian, the SQP's small fixed-size matrices): -O3
# unrolls and vectorises Eigen's 6x9 products that -O2 leaves as loops, and
# -fno-math-errno lets sqrt inline (errno is never read). Measured in
# docs/benchmarks.md. Not in Debug, where the sanitizers want plain code.
foreach(_t pcc_kinematics pcc_solver)
  target_compile_options(${_t} PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3> -fno-math-errno)
endforeach()

# ---- YAML configuration (start-up only) --------------------------------------
pcc_add_library(pcc_config config src/config/config.cpp)
target_link_libraries(pcc_config PUBLIC pcc_solver PRIVATE yaml-cpp)

if(PCC_BUILD_TOOLS)  # down to the install rules
# ---- LCM message types (generated; none hand-written) -------------------------
set(PCC_LCMTYPES lcmtypes/pcc_target_pose_t.lcm lcmtypes/pcc_configuration_t.lcm lcmtypes/pcc_status_t.lcm
                 lcmtypes/pcc_actuator_command_t.lcm lcmtypes/pcc_actuator_state_t.lcm lcmtypes/pcc_command_t.lcm
                 lcmtypes/pcc_configuration_target_t.lcm)
set(PCC_LCMGEN_DIR ${PROJECT_BINARY_DIR}/lcmgen)
lcm_wrap_types(
  CPP_HEADERS pcc_lcm_cpp_headers
  PYTHON_SOURCES pcc_lcm_python_sources
  JAVA_SOURCES pcc_lcm_java_sources
  DESTINATION ${PCC_LCMGEN_DIR}
  ${PCC_LCMTYPES})
add_custom_target(pcc_lcmtypes_generated ALL DEPENDS ${pcc_lcm_cpp_headers} ${pcc_lcm_python_sources})
# pcc-replay carries the generated Python types (tools/pcc_replay/msgs, checked
# against these by tools/tests/test_package.py); this refreshes them after an .lcm change.
add_custom_target(pcc_update_python_types
  COMMAND ${CMAKE_COMMAND} -E copy ${pcc_lcm_python_sources} ${PROJECT_SOURCE_DIR}/tools/pcc_replay/msgs/
  DEPENDS ${pcc_lcm_python_sources} VERBATIM)
# Header-only; generated headers are included as <pcc/target_pose_t.hpp>. Not
# lcm_add_library(): its link to LCM's build-tree target cannot be exported.
pcc_add_library(pcc_lcmtypes lcmtypes INTERFACE)
add_dependencies(pcc_lcmtypes pcc_lcmtypes_generated)
target_include_directories(pcc_lcmtypes INTERFACE $<BUILD_INTERFACE:${PCC_LCMGEN_DIR}>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pcc_lcmtypes INTERFACE $<BUILD_INTERFACE:lcm> $<INSTALL_INTERFACE:pcc::lcm>)

# The Java jar of the types, for lcm-spy (CLASSPATH=pcc_lcmtypes.jar lcm-spy).
if(PCC_BUILD_JAVA)
  find_package(Java 11 COMPONENTS Development)
  if(Java_FOUND)
    include(UseJava)
    get_target_property(PCC_LCM_JAR lcm-java JAR_FILE)
    add_jar(pcc_lcmtypes_java SOURCES ${pcc_lcm_java_sources} INCLUDE_JARS ${PCC_LCM_JAR}
            OUTPUT_NAME pcc_lcmtypes)
  else()
    message(STATUS "pcc-ik: no JDK found, the Java types jar (lcm-spy) is not built")
  endif()
endif()

# ---- command-line tool --------------------------------------------------------
add_library(pcc_cli STATIC src/cli/commands.cpp src/cli/json_io.cpp src/cli/workspace.cpp)
target_include_directories(pcc_cli PUBLIC ${PROJECT_SOURCE_DIR}/src/cli)
target_link_libraries(pcc_cli PUBLIC pcc_solver pcc_config nlohmann_json::nlohmann_json)
add_executable(pcc-ik src/cli/pcc_ik_main.cpp)
target_link_libraries(pcc-ik PRIVATE pcc_cli)
target_compile_definitions(pcc-ik PRIVATE PCC_VERSION="${PROJECT_VERSION}")

# ---- the daemon --------------------------------------------------------------
add_library(pcc_daemon STATIC src/daemon/daemon.cpp src/daemon/background_search.cpp src/daemon/instance.cpp
                              src/daemon/realtime.cpp)
target_include_directories(pcc_daemon PUBLIC ${PROJECT_SOURCE_DIR}/src/daemon)
target_link_libraries(pcc_daemon PUBLIC pcc_solver pcc_config pcc_lcmtypes lcm Threads::Threads)
add_executable(pcc-ikd src/daemon/pcc_ikd_main.cpp)
target_link_libraries(pcc-ikd PRIVATE pcc_daemon nlohmann_json::nlohmann_json)
target_compile_definitions(pcc-ikd PRIVATE PCC_VERSION="${PROJECT_VERSION}")
# The machine's timer floor, measured like pcc-ikd's loop (pcc-replay run --baseline).
add_executable(pcc-timer-floor src/daemon/timer_floor_main.cpp)
target_link_libraries(pcc-timer-floor PRIVATE pcc_daemon)

# ---- install and the CMake package --------------------------------------------
include(packaging/install.cmake)
endif()  # PCC_BUILD_TOOLS

# ---- tests and benchmarks ------------------------------------------------------
if(PCC_BUILD_TESTS AND PCC_BUILD_TOOLS)  # the suites run the tools
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PCC_BUILD_BENCHMARKS AND PCC_BUILD_TOOLS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

if(PCC_FUZZ)
  add_subdirectory(fuzz)
endif()

if(PCC_BUILD_TOOLS)
  include(packaging/cpack.cmake)
endif()
