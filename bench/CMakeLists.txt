add_executable(bench_kinematics bench_kinematics.cpp)
target_link_libraries(bench_kinematics PRIVATE pcc_kinematics benchmark::benchmark)
add_executable(bench_solver bench_solver.cpp)
target_link_libraries(bench_solver PRIVATE pcc_solver pcc_config benchmark::benchmark)
target_compile_definitions(bench_solver PRIVATE PCC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The false-refusal study (docs/benchmarks.md): a measurement, not a test.
add_executable(study_false_refusals study_false_refusals.cpp)
target_link_libraries(study_false_refusals PRIVATE pcc_solver pcc_config)
if(PCC_BUILD_TESTS)
  # Issue #22 item 1: no false refusal of 10 x --cases in-limit targets
  # (20 000 in the full run), without a budget, on the three bundled robots
  # and on the study's two (docs/benchmarks.md; on chamber about half the
  # generators are beyond an actuator limit and skipped).
  math(EXPR _pcc_refusal_targets "${PCC_TEST_CASES} * 10")
  foreach(_robot IN ITEMS config/default config/tendon config/chamber bench/robots/long_reach
                          bench/robots/short_curl)
    get_filename_component(_name ${_robot} NAME)
    add_test(NAME false_refusals_${_name}
             COMMAND study_false_refusals --count ${_pcc_refusal_targets} --fail-on-refusal
                     ${PROJECT_SOURCE_DIR}/${_robot}.yaml)
  endforeach()
  # And within the shipped iteration cap, what `pcc-ik solve` and the daemon
  # run, on a mixed robot whose corner targets need the most of it (at the
  # old cap of 800, 6 of the full run's 20 000 ended search_stopped).
  add_test(NAME false_refusals_two_fixed_shipped_cap
           COMMAND study_false_refusals --count ${_pcc_refusal_targets} --fail-on-refusal --shipped-cap
                   ${PROJECT_SOURCE_DIR}/bench/robots/two_fixed.yaml)
endif()
