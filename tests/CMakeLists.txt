# Test binaries take --cases=N (random cases per property) and --seed=S.
set(PCC_TEST_CASES 2000 CACHE STRING "Random cases per property test")

configure_file(test_paths.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/test_paths.cpp @ONLY)
add_library(pcc_test_main STATIC test_main.cpp ${CMAKE_CURRENT_BINARY_DIR}/test_paths.cpp)
target_link_libraries(pcc_test_main PUBLIC pcc_kinematics GTest::gtest)

function(pcc_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE pcc_test_main)
  # The paths are functions of test_paths.cpp (declared in test_support.hpp).
  target_compile_definitions(${name} PRIVATE
    PCC_SOURCE_DIR=pcc_test_source_dir\(\)
    PCC_BINARY_DIR=pcc_test_binary_dir\(\)
    PCC_VERSION="${PROJECT_VERSION}")
  add_test(NAME ${name} COMMAND ${name} --cases=${PCC_TEST_CASES})
endfunction()

pcc_add_test(test_segment test_segment.cpp)
target_link_libraries(test_segment PRIVATE nlohmann_json::nlohmann_json)
pcc_add_test(test_one_segment test_one_segment.cpp)
pcc_add_test(test_two_segment test_two_segment.cpp)
pcc_add_test(test_three_segment test_three_segment.cpp)
pcc_add_test(test_external test_external.cpp)
target_link_libraries(test_external PRIVATE nlohmann_json::nlohmann_json)
pcc_add_test(test_cli test_cli.cpp)
target_link_libraries(test_cli PRIVATE nlohmann_json::nlohmann_json pcc_solver pcc_config)
add_dependencies(test_cli pcc-ik)
pcc_add_test(test_solver test_solver.cpp)
target_link_libraries(test_solver PRIVATE pcc_solver pcc_config)
pcc_add_test(test_solver_global test_solver_global.cpp)
target_link_libraries(test_solver_global PRIVATE pcc_solver pcc_config)
pcc_add_test(test_solver_alloc test_solver_alloc.cpp)
target_link_libraries(test_solver_alloc PRIVATE pcc_solver pcc_config)
pcc_add_test(test_config test_config.cpp)
target_link_libraries(test_config PRIVATE pcc_config)
pcc_add_test(test_motion test_motion.cpp)
target_link_libraries(test_motion PRIVATE pcc_config)
pcc_add_test(test_daemon test_daemon.cpp)
target_link_libraries(test_daemon PRIVATE pcc_daemon)
pcc_add_test(test_daemon_alloc test_daemon_alloc.cpp)
target_link_libraries(test_daemon_alloc PRIVATE pcc_daemon)
pcc_add_test(test_daemon_process test_daemon_process.cpp)
target_link_libraries(test_daemon_process PRIVATE pcc_daemon)
add_dependencies(test_daemon_process pcc-ikd)
# Timing-sensitive (tick rate under a flood): not in parallel with other suites.
set_tests_properties(test_daemon_process PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)

# The Java types jar (lcm-spy) decodes what C++ encodes: same fingerprints, same fields.
add_executable(lcm_encode_samples lcm_encode_samples.cpp)
target_link_libraries(lcm_encode_samples PRIVATE pcc_lcmtypes)
if(TARGET pcc_lcmtypes_java)
  get_target_property(_pcc_types_jar pcc_lcmtypes_java JAR_FILE)
  add_jar(pcc_decode_check java/DecodeCheck.java INCLUDE_JARS ${PCC_LCM_JAR} pcc_lcmtypes_java)
  get_target_property(_pcc_check_jar pcc_decode_check JAR_FILE)
  add_test(NAME test_java_types
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/java/check_types.sh $<TARGET_FILE:lcm_encode_samples> ${Java_JAVA_EXECUTABLE}
                   "${PCC_LCM_JAR}:${_pcc_types_jar}:${_pcc_check_jar}" ${CMAKE_CURRENT_BINARY_DIR}/java_types)
endif()

# daemon.local_only against a real non-loopback route, in a network namespace (root; else skipped).
add_test(NAME test_local_only_netns
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/security/local_only_netns.sh $<TARGET_FILE:pcc-ikd>
                 ${PROJECT_SOURCE_DIR}/config/default.yaml)
set_tests_properties(test_local_only_netns PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
pcc_add_test(test_actuators test_actuators.cpp)
# The receive-to-tick hand-overs under two threads (ThreadSanitizer: the tsan preset).
pcc_add_test(test_mailbox test_mailbox.cpp)
target_link_libraries(test_mailbox PRIVATE pcc_daemon)

# The fuzz targets' seed corpora, replayed once per input by a plain driver
# (fuzz/replay_main.cpp), so every build (the sanitizer one above all) checks
# them; the timed libFuzzer run is `scripts/test.sh --fuzz-seconds S`. The
# targets use LLVM's FuzzedDataProvider.h (header-only, from clang's resource
# directory: Debian's libclang-rt-14-dev).
find_path(PCC_FUZZED_DATA_PROVIDER_DIR fuzzer/FuzzedDataProvider.h
          HINTS /usr/lib/llvm-14/lib/clang/14.0.6/include /usr/lib/llvm-14/lib/clang/14/include)
if(PCC_FUZZED_DATA_PROVIDER_DIR)
  # That header alone (clang's resource directory also holds its own stddef.h,
  # which gcc must not see): copied into the build tree.
  set(_fdp_dir ${CMAKE_CURRENT_BINARY_DIR}/fuzzed_data_provider)
  configure_file(${PCC_FUZZED_DATA_PROVIDER_DIR}/fuzzer/FuzzedDataProvider.h ${_fdp_dir}/fuzzer/FuzzedDataProvider.h
                 COPYONLY)
  foreach(_f fuzz_solver fuzz_daemon fuzz_cli_config)
    add_executable(${_f}_replay ${PROJECT_SOURCE_DIR}/fuzz/${_f}.cpp ${PROJECT_SOURCE_DIR}/fuzz/replay_main.cpp)
    target_include_directories(${_f}_replay SYSTEM PRIVATE ${_fdp_dir})
    target_compile_definitions(${_f}_replay PRIVATE PCC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_test(NAME ${_f}_corpus COMMAND ${_f}_replay ${PROJECT_SOURCE_DIR}/fuzz/corpus/${_f})
  endforeach()
  target_link_libraries(fuzz_solver_replay PRIVATE pcc_solver pcc_config)
  target_link_libraries(fuzz_daemon_replay PRIVATE pcc_daemon)
  target_link_libraries(fuzz_cli_config_replay PRIVATE pcc_cli)
else()
  message(STATUS "pcc-ik: no fuzzer/FuzzedDataProvider.h (libclang-rt-14-dev): the corpus replay tests are not built")
endif()

# The solver's readability rules (functions <= 60 lines, nesting <= 3; issue
# #22), on its sources, and the checker's own self-test (it can fail).
find_program(PCC_PYTHON3 python3 REQUIRED)
file(GLOB _pcc_solver_sources ${PROJECT_SOURCE_DIR}/src/solver/*.cpp ${PROJECT_SOURCE_DIR}/src/solver/*.hpp)
add_test(NAME solver_structure COMMAND ${PCC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_solver_structure.py
                                       ${_pcc_solver_sources})
add_test(NAME solver_structure_self_test COMMAND ${PCC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_solver_structure.py
                                                 --self-test)
