add_executable(bench_kinematics bench_kinematics.cpp)
target_link_libraries(bench_kinematics PRIVATE pcc_kinematics benchmark::benchmark)
add_executable(bench_solver bench_solver.cpp)
target_link_libraries(bench_solver PRIVATE pcc_solver pcc_config benchmark::benchmark)
target_compile_definitions(bench_solver PRIVATE PCC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The false-refusal study (docs/benchmarks.md): a measurement, not a test.
add_executable(study_false_refusals study_false_refusals.cpp)
target_link_libraries(study_false_refusals PRIVATE pcc_solver pcc_config)
