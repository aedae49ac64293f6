# A project of a lab's own that uses pcc-ik, installed:
#   cmake -S examples/consumer -B build/consumer -DCMAKE_PREFIX_PATH=<pcc-ik prefix>
# or as a subproject of its source tree (the same target names):
#   cmake -S examples/consumer -B build/consumer -DPCC_IK_SOURCE_DIR=<pcc-ik clone>
cmake_minimum_required(VERSION 3.22)
project(pcc_consumer LANGUAGES CXX)
if(PCC_IK_SOURCE_DIR)
  add_subdirectory(${PCC_IK_SOURCE_DIR} pcc-ik EXCLUDE_FROM_ALL)
else()
  find_package(pcc_ik 0.4 REQUIRED)
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pcc::solver pcc::config pcc::lcmtypes)

# The LCM client example, built against the same installed package.
add_executable(send_target ../send_target.cpp)
target_link_libraries(send_target PRIVATE pcc::kinematics pcc::lcmtypes)
