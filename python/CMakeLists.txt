# The pcc_ik Python module, built by scikit-build-core (`pip install ./python`)
# from the same library targets as the C++ tools: the parent project is added
# with its tools off (no LCM, no CLI, no install rules of its own), so the
# wheel holds the module and the Python package, nothing the .deb installs.
cmake_minimum_required(VERSION 3.22)
project(pcc_ik_python LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(PCC_BUILD_TOOLS OFF CACHE BOOL "" FORCE)
set(PCC_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(PCC_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. pcc EXCLUDE_FROM_ALL)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module ${SKBUILD_SABI_COMPONENT})
find_package(nanobind CONFIG REQUIRED)

# STABLE_ABI: one wheel for every CPython >= 3.12 (ignored on older Pythons,
# which get a wheel for their own version). NB_STATIC: libnanobind linked in.
nanobind_add_module(_core STABLE_ABI NB_STATIC src/core.cpp)
target_link_libraries(_core PRIVATE pcc_solver pcc_config)
target_compile_options(_core PRIVATE -O3 -fno-math-errno)

# Type stubs generated from the built module (nanobind's stubgen), the
# private entry points too: the pcc_ik package calls them, and mypy checks it.
nanobind_add_stub(_core_stub MODULE _core INCLUDE_PRIVATE OUTPUT _core.pyi PYTHON_PATH $<TARGET_FILE_DIR:_core> DEPENDS _core)

install(TARGETS _core LIBRARY DESTINATION pcc_ik)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi DESTINATION pcc_ik)
