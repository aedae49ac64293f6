// Shared by the fuzz targets: the bundled robot, and a property check that
// aborts (so libFuzzer keeps the input as a reproducer) with a message.
#pragma once

#include <pcc/config.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace pcc::fuzz {

inline const Config& bundled_config() {
  static const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  return c;
}

#define PCC_FUZZ_CHECK(cond, ...)                                          \
  do {                                                                     \
    if (!(cond)) {                                                         \
      std::fprintf(stderr, "property violated: %s: ", #cond);              \
      std::fprintf(stderr, __VA_ARGS__);                                   \
      std::fprintf(stderr, "\n");                                          \
      std::abort();                                                        \
    }                                                                      \
  } while (0)

}  // namespace pcc::fuzz
