# A project of a lab's own that uses an installed pcc-ik:
#   cmake -S examples/consumer -B build/consumer -DCMAKE_PREFIX_PATH=<pcc-ik prefix>
cmake_minimum_required(VERSION 3.22)
project(pcc_consumer LANGUAGES CXX)
find_package(pcc_ik 0.2 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pcc::solver pcc::config pcc::lcmtypes)

# The LCM client example, built against the same installed package.
add_executable(send_target ../send_target.cpp)
target_link_libraries(send_target PRIVATE pcc::kinematics pcc::lcmtypes)
