#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <iostream>

#include "test_support.hpp"

namespace {
int g_cases = 2000;
std::uint64_t g_seed = 20240301;
double g_soak_s = 0.0;
}  // namespace

namespace pcc::test {
int cases() { return g_cases; }
std::uint64_t seed() { return g_seed; }
double soak_seconds() { return g_soak_s; }
}  // namespace pcc::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);  // removes the gtest flags
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--cases=", 8) == 0) {
      g_cases = std::atoi(argv[i] + 8);
    } else if (std::strncmp(argv[i], "--seed=", 7) == 0) {
      g_seed = std::strtoull(argv[i] + 7, nullptr, 10);
    } else if (std::strncmp(argv[i], "--soak=", 7) == 0) {
      g_soak_s = std::atof(argv[i] + 7);
    } else {
      std::cerr << "unknown argument '" << argv[i] << "' (expected --cases=N, --seed=S, --soak=SECONDS or gtest flags)\n";
      return 2;
    }
  }
  if (g_cases < 1) {
    std::cerr << "--cases must be >= 1\n";
    return 2;
  }
  std::cout << "[pcc] random cases per property: " << g_cases << ", seed: " << g_seed << "\n";
  return RUN_ALL_TESTS();
}
