add_executable(bench_kinematics bench_kinematics.cpp)
target_link_libraries(bench_kinematics PRIVATE pcc_kinematics benchmark::benchmark)
add_executable(bench_solver bench_solver.cpp)
target_link_libraries(bench_solver PRIVATE pcc_solver pcc_config benchmark::benchmark)
target_compile_definitions(bench_solver PRIVATE PCC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The false-refusal study (docs/benchmarks.md): a measurement, not a test.
add_executable(study_false_refusals study_false_refusals.cpp)
target_link_libraries(study_false_refusals PRIVATE pcc_solver pcc_config)
if(PCC_BUILD_TESTS)
  # Issue #22 item 1 as a gate where it holds already: no false refusal of
  # 10 x --cases targets on the study's long, mixed robot (the bundled
  # configs still refuse about 1 in 1000: docs/benchmarks.md).
  math(EXPR _pcc_refusal_targets "${PCC_TEST_CASES} * 10")
  add_test(NAME false_refusals_long_reach
           COMMAND study_false_refusals --count ${_pcc_refusal_targets} --fail-on-refusal
                   ${PROJECT_SOURCE_DIR}/bench/robots/long_reach.yaml)
endif()
