# libFuzzer targets (preset `fuzz`; run by scripts/fuzz.sh from the test command).
# Each has a seed corpus in fuzz/corpus/<name>/.
function(pcc_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE PCC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()
pcc_add_fuzzer(fuzz_solver pcc_solver pcc_config)
pcc_add_fuzzer(fuzz_daemon pcc_daemon)
pcc_add_fuzzer(fuzz_cli_config pcc_cli)
