// YAML configuration: the bundled default loads, and every kind of mistake is
// an error that names the key path and the value.
#include <pcc/config.hpp>

#include "test_support.hpp"

namespace pcc::test {
namespace {

const std::string kValid = R"(
robot:
  segments:
    - {length_min: 0.08, length_max: 0.16, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.08, length_max: 0.16, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.06, length_max: 0.12, length_nominal: 0.09, theta_max: 3.14159}
)";

std::string error_of(const std::string& yaml) {
  try {
    parse_config(yaml, "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto i = s.find(from);
  EXPECT_NE(i, std::string::npos) << from;
  return s.replace(i, from.size(), to);
}

TEST(Config, BundledDefaultLoads) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  EXPECT_EQ(c.robot.segments[2].length_max, 0.12);
  EXPECT_EQ(c.robot.segments[0].theta_max, 3.14159);
  EXPECT_EQ(c.robot.initial[1].length, 0.12);
  EXPECT_EQ(c.robot.initial[1].theta, 0.0);
  EXPECT_EQ(c.solver.weights.bending, 1.0);
  EXPECT_EQ(c.solver.weights.length, 1.0);
}

TEST(Config, OptionalSectionsTakeDefaults) {
  const Config c = parse_config(kValid);
  EXPECT_EQ(c.solver.weights.length, 1.0);
  EXPECT_EQ(c.robot.initial[2].length, 0.09);
  const Config d = parse_config(kValid + R"(
  initial:
    - {theta: 0.1, phi: 0.2, length: 0.1}
    - {theta: 0.0, phi: 0.0, length: 0.12}
    - {theta: 0.3, phi: -1.0, length: 0.07}
solver:
  weights: {bending: 2.0}
)");
  EXPECT_EQ(d.robot.initial[0].theta, 0.1);
  EXPECT_EQ(d.robot.initial[2].length, 0.07);
  EXPECT_EQ(d.solver.weights.bending, 2.0);
  EXPECT_EQ(d.solver.weights.length, 1.0);
  // Inextensible segments are allowed.
  EXPECT_NO_THROW(parse_config(replace(kValid, "length_max: 0.16, length_nominal: 0.12", "length_max: 0.08, length_nominal: 0.08")));
}

TEST(Config, MistakesNameTheKeyAndTheValue) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {replace(kValid, "length_min: 0.08, length_max: 0.16", "lenght_min: 0.08, length_max: 0.16"),
       {"robot.segments[0].lenght_min", "not a known key", "test.yaml:4"}},
      {kValid + "solvr: {}\n", {"'solvr'", "not a known key"}},
      {replace(kValid, "length_max: 0.12,", "length_max: 0.05,"), {"robot.segments[2].length_max", "0.05", "less than length_min"}},
      {replace(kValid, "length_min: 0.06", "length_min: -0.06"), {"robot.segments[2].length_min", "must be > 0"}},
      {replace(kValid, "length_min: 0.06, length_max: 0.12, length_nominal: 0.09",
               "length_min: 0.06, length_max: 0.12, length_nominal: 0.2"),
       {"robot.segments[2].length_nominal", "outside"}},
      {replace(kValid, "theta_max: 3.14159}\n    - {length_min: 0.06", "theta_max: 7.0}\n    - {length_min: 0.06"),
       {"robot.segments[1].theta_max", "7", "(0, 2 pi)"}},
      {replace(kValid, "theta_max: 3.14159}\n    - {length_min: 0.06", "theta_max: 0}\n    - {length_min: 0.06"),
       {"robot.segments[1].theta_max", "(0, 2 pi)"}},
      {replace(kValid, "length_nominal: 0.09,", "length_nominal: abc,"), {"robot.segments[2].length_nominal", "must be a number", "abc"}},
      {replace(kValid, "length_nominal: 0.09,", "length_nominal: .inf,"), {"robot.segments[2].length_nominal", "finite"}},
      {replace(kValid, ", theta_max: 3.14159}\n    - {length_min: 0.06", "}\n    - {length_min: 0.06"),
       {"robot.segments[1].theta_max", "missing"}},
      {replace(kValid, "    - {length_min: 0.06, length_max: 0.12, length_nominal: 0.09, theta_max: 3.14159}\n", ""),
       {"robot.segments", "exactly 3"}},
      {kValid + "  initial: bent\n", {"robot.initial", "'straight'", "bent"}},
      {kValid + "  initial:\n    - {theta: 0.1, phi: 0, length: 0.5}\n    - {theta: 0, phi: 0, length: 0.1}\n    - {theta: 0, phi: 0, length: 0.1}\n",
       {"robot.initial[0].length", "0.5", "outside"}},
      {kValid + "solver:\n  weights: {bending: 0}\n", {"solver.weights.bending", "must be > 0"}},
      {kValid + "solver:\n  weights: {bend: 1}\n", {"solver.weights.bend", "not a known key"}},
      {kValid + "solver:\n  max_iterations: 2.5\n", {"solver.max_iterations", "integer"}},
      {"robot: [1, 2]\n", {"'robot'", "mapping"}},
      {"", {"empty"}},
      {"robot: {segments: [\n", {"not valid YAML"}},
      {kValid + "solver: {}\nsolver: {}\n", {"'solver'", "appears twice"}},
      {kValid + "daemon: {rate_hz: 0}\n", {"daemon.rate_hz", "outside"}},
      {kValid + "daemon: {realtime: {priority: 120}}\n", {"daemon.realtime.priority", "120"}},
      {kValid + "daemon: {channels: {target: A, configuration: A}}\n", {"daemon.channels", "different"}},
      {kValid + "daemon: {realtime: {lock_memory: maybe}}\n", {"daemon.realtime.lock_memory", "true or false"}},
      {kValid + "daemon: {status_rate_hz: 5000}\n", {"daemon.status_rate_hz", "rate_hz"}},
  };
  for (const auto& [yaml, expected] : cases) {
    const std::string err = error_of(yaml);
    ASSERT_FALSE(err.empty()) << "accepted:\n" << yaml;
    for (const std::string& e : expected) EXPECT_NE(err.find(e), std::string::npos) << "'" << e << "' not in: " << err;
  }
  try {
    load_config_file("/nonexistent/pcc.yaml");
    FAIL() << "missing file accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

}  // namespace
}  // namespace pcc::test
