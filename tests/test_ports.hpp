// Loopback LCM URLs for the tests. Each test has a port of its own, moved by
// PCC_TEST_PORT_OFFSET: scripts/test.sh gives every concurrent run its own
// offset, so two test commands on one machine never meet on the bus.
#pragma once

#include <cstdlib>
#include <string>

namespace pcc::test {

inline int test_port(int port) {
  const char* offset = std::getenv("PCC_TEST_PORT_OFFSET");
  return port + (offset ? std::atoi(offset) : 0);
}

inline std::string url_for(int port) { return "udpm://239.255.76.67:" + std::to_string(test_port(port)) + "?ttl=0"; }

}  // namespace pcc::test
