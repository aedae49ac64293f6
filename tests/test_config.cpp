// YAML configuration: the bundled default loads, and every kind of mistake is
// an error that names the key path and the value.
#include <pcc/config.hpp>

#include <fstream>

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
  EXPECT_EQ(d.solver.max_total_iterations, SolverOptions{}.max_total_iterations);
  // The cap that search_stopped names is a key (docs/configuration.md).
  EXPECT_EQ(parse_config(kValid + "solver:\n  max_total_iterations: 5000\n").solver.max_total_iterations, 5000);
  // Inextensible segments are allowed.
  EXPECT_NO_THROW(parse_config(replace(kValid, "length_max: 0.16, length_nominal: 0.12", "length_max: 0.08, length_nominal: 0.08")));
}

TEST(Config, MistakesNameTheKeyAndTheValue) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {replace(kValid, "length_min: 0.08, length_max: 0.16", "lenght_min: 0.08, length_max: 0.16"),
       {"robot.segments[0].lenght_min", "not a known key", "test.yaml:4"}},
      {kValid + "solvr: {}\n", {"'solvr'", "not a known key"}},
      {replace(kValid, "length_max: 0.12,", "length_max: 0.05,"), {"robot.segments[2].length_max", "0.05", "less than length_min"}},
      {replace(kValid, "length_min: 0.06", "length_min: -0.06"), {"robot.segments[2].length_min", "must be at least 0.0001 m"}},
      {replace(kValid, "length_min: 0.06, length_max: 0.12, length_nominal: 0.09",
               "length_min: 0.06, length_max: 0.12, length_nominal: 0.2"),
       {"robot.segments[2].length_nominal", "outside"}},
      {replace(kValid, "theta_max: 3.14159}\n    - {length_min: 0.06", "theta_max: 7.0}\n    - {length_min: 0.06"),
       {"robot.segments[1].theta_max", "7", "[0.001, 2 pi)"}},
      {replace(kValid, "theta_max: 3.14159}\n    - {length_min: 0.06", "theta_max: 0}\n    - {length_min: 0.06"),
       {"robot.segments[1].theta_max", "[0.001, 2 pi)"}},
      {replace(kValid, "length_nominal: 0.09,", "length_nominal: abc,"), {"robot.segments[2].length_nominal", "must be a number", "abc"}},
      {replace(kValid, "length_nominal: 0.09,", "length_nominal: .inf,"), {"robot.segments[2].length_nominal", "finite"}},
      {replace(kValid, ", theta_max: 3.14159}\n    - {length_min: 0.06", "}\n    - {length_min: 0.06"),
       {"robot.segments[1].theta_max", "missing"}},
      {replace(kValid, "    - {length_min: 0.06, length_max: 0.12, length_nominal: 0.09, theta_max: 3.14159}\n", ""),
       {"robot.segments", "exactly 3"}},
      {kValid + "  initial: bent\n", {"robot.initial", "'straight'", "bent"}},
      {kValid + "  initial:\n    - {theta: 0.1, phi: 0, length: 0.5}\n    - {theta: 0, phi: 0, length: 0.1}\n    - {theta: 0, phi: 0, length: 0.1}\n",
       {"robot.initial[0].length", "0.5", "outside"}},
      {kValid + "solver:\n  weights: {bending: 0}\n", {"solver.weights.bending", "outside [1e-06, 1000000]"}},
      // Values that make no sense (issue #10, item 9): wrong units or nonsense, each named.
      {replace(kValid, "theta_max: 3.14159}\n    - {length_min: 0.06", "theta_max: 5e-324}\n    - {length_min: 0.06"),
       {"robot.segments[1].theta_max", "outside [0.001, 2 pi)"}},
      {replace(kValid, "length_min: 0.06, length_max: 0.12", "length_min: 0.06, length_max: 1e308"),
       {"robot.segments[2].length_max", "above 100 m"}},
      {kValid + "solver:\n  weights: {length: 1e300}\n", {"solver.weights.length", "1e+300", "outside"}},
      // A key that is not a scalar (issue #10, item 3): no uncaught YAML::TypedBadConversion.
      {kValid + "? {a: 1}\n: 2\n", {"has a key that is not a plain name"}},
      {replace(kValid, "robot:\n", "robot:\n  ? [x]\n  : 1\n"), {"'robot'", "not a plain name"}},
      // Channels are literal names (issue #10, item 4): no regex, no NULL subscription.
      {kValid + "daemon: {channels: {target: '['}}\n", {"daemon.channels.target", "not a pattern"}},
      {kValid + "daemon: {channels: {target: '\\'}}\n", {"daemon.channels.target", "not a pattern"}},
      {kValid + "daemon: {channels: {target: '.*'}}\n", {"daemon.channels.target", "not a pattern"}},
      {kValid + "daemon: {channels: {status: 'PCC STATUS'}}\n", {"daemon.channels.status", "not a pattern"}},
      // Rates and windows within real bounds (issue #10, item 6).
      {kValid + "daemon: {rate_hz: 1e-11}\n", {"daemon.rate_hz", "outside [1, 10000]"}},
      {kValid + "daemon: {rate_hz: 20000}\n", {"daemon.rate_hz", "outside [1, 10000]"}},
      {kValid + "daemon: {status_rate_hz: 1e-5}\n", {"daemon.status_rate_hz", "rate_hz / 1e6"}},
      {kValid + "daemon: {target_timeout_s: 0.001}\n", {"daemon.target_timeout_s", "2 periods"}},
      {kValid + "daemon: {solve_budget_fraction: 1.5}\n", {"daemon.solve_budget_fraction", "(0, 0.9]"}},
      {kValid + "daemon: {local_only: perhaps}\n", {"daemon.local_only", "true or false"}},
      {kValid + "daemon: {tick_phase: follow}\n", {"daemon.tick_phase", "free or follow_targets", "follow"}},
      // Issue #18: the modes' keys.
      {kValid + "  initial: measured\n", {"robot.initial", "measured needs an `actuators:` section"}},
      {kValid + "daemon: {require_enable: sometimes}\n", {"daemon.require_enable", "true or false"}},
      {kValid + "daemon: {measured: {timeout_s: 0}}\n", {"daemon.measured.timeout_s", "outside (0, 60]"}},
      {kValid + "daemon: {measured: {max_residual: 1}}\n", {"daemon.measured.max_residual", "outside (0, 0.1]"}},
      {kValid + "daemon: {measured: {max_tracking_eror: 0.01}}\n", {"daemon.measured.max_tracking_eror", "not a known key"}},
      {kValid + "daemon: {channels: {command: PCC_TARGET}}\n", {"daemon.channels", "'PCC_TARGET' is both target and command"}},
      {kValid + "daemon: {channels: {configuration_target: 'a b'}}\n", {"daemon.channels.configuration_target", "not a pattern"}},
      {kValid + "daemon: {rate_hz: ~}\n", {"daemon.rate_hz", "must be a number"}},  // null is not absent here
      {kValid + "daemon: {motion: {max_bending_rate: ~}}\n", {"daemon.motion.max_bending_rate", "must be a number"}},
      {kValid + "daemon: {motion: {max_bending_rate: 1e-300}}\n", {"daemon.motion.max_bending_rate", "more than a day"}},
      {kValid + "daemon: {motion: {max_length_rate: 1e-9}}\n", {"daemon.motion.max_length_rate", "more than a day"}},
      {kValid + "daemon: {tick_phase_margin_us: 800}\n", {"daemon.tick_phase_margin_us", "half a period"}},
      // Issue #19: the acceleration caps.
      {kValid + "daemon: {motion: {max_bending_accel: -1}}\n", {"daemon.motion.max_bending_accel", "outside"}},
      {kValid + "daemon: {motion: {max_length_accel: 1e-300}}\n", {"daemon.motion.max_length_accel", "more than a day"}},
      {kValid + "daemon: {motion: {max_actuator_accel: 1}}\n", {"daemon.motion.max_actuator_accel", "needs an `actuators:` section"}},
      {kValid + "daemon: {motion: {max_bending_acel: 1}}\n", {"daemon.motion.max_bending_acel", "not a known key"}},
      // Only the providers the daemon is meant for (issue #10, security).
      {kValid + "daemon: {lcm_url: 'file:///tmp/x?mode=w'}\n", {"daemon.lcm_url", "provider 'file'", "not accepted"}},
      {kValid + "daemon: {lcm_url: 'udpm://239.255.76.67:7667?ttl=1'}\n", {"daemon.lcm_url", "ttl=1", "local_only"}},
      {kValid + "daemon: {lcm_url: 'udpm://10.0.0.1:7667'}\n", {"daemon.lcm_url", "multicast group"}},
      {kValid + "daemon: {lcm_url: 'udpm://239.255.76.67:99999'}\n", {"daemon.lcm_url", "port"}},
      {kValid + "daemon: {lcm_url: 'udpm://239.255.76.67:7667?mode=w'}\n", {"daemon.lcm_url", "'mode=w'", "not accepted"}},
      {kValid + "solver:\n  weights: {bend: 1}\n", {"solver.weights.bend", "not a known key"}},
      {kValid + "solver:\n  max_iterations: 2.5\n", {"solver.max_iterations", "integer"}},
      {kValid + "solver:\n  max_total_iterations: 0\n", {"solver.max_total_iterations", "outside [1, 1000000]"}},
      {kValid + "solver:\n  max_total_iterations: 1e9\n", {"solver.max_total_iterations", "integer"}},
      {kValid + "solver:\n  budget_us: -5\n", {"solver.budget_us", "outside"}},
      {kValid + "solver:\n  budget_ms: 1\n", {"solver.budget_ms", "not a known key"}},
      // Issue #22: solver.posture.
      {kValid + "solver:\n  posture: {configuration: straight}\n", {"solver.posture.weight", "is missing"}},
      {kValid + "solver:\n  posture: {weight: 2}\n", {"solver.posture.weight", "outside [0, 1]"}},
      {kValid + "solver:\n  posture: {weight: 0.1, weigth: 1}\n", {"solver.posture.weigth", "not a known key"}},
      {kValid + "solver:\n  posture: {weight: 0.1, configuration: bent}\n",
       {"solver.posture.configuration", "must be 'straight' or a list of 3"}},
      {kValid + "solver:\n  posture: {weight: 0.1, configuration: [{theta: 4, phi: 0, length: 0.12}, "
                "{theta: 0, phi: 0, length: 0.12}, {theta: 0, phi: 0, length: 0.09}]}\n",
       {"solver.posture.configuration[0].theta", "outside [0, theta_max"}},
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

// Files that are not configurations get a clear error, never a bad_alloc
// (issue #10, item 7: --config /dev/zero, a directory, a huge file).
TEST(Config, FilesThatAreNotConfigurations) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/dev/zero", "not a regular file"}, {"/tmp", "is a directory"}};
  for (const auto& [path, expected] : cases) {
    try {
      load_config_file(path);
      ADD_FAILURE() << path << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  }
  const std::string big = ::testing::TempDir() + "pcc_big.yaml";
  std::ofstream(big) << std::string(2 << 20, '#');
  try {
    load_config_file(big);
    ADD_FAILURE() << "a 2 MiB file accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("larger than 1024 KiB"), std::string::npos) << e.what();
  }
  const std::string nul = ::testing::TempDir() + "pcc_nul.yaml";
  std::ofstream(nul) << kValid << std::string(3, '\0');
  EXPECT_THROW(load_config_file(nul), ConfigError);
}

TEST(Config, TheExampleActuatorRobotsLoad) {
  const Config t = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  ASSERT_EQ(t.actuators.count, 9);
  EXPECT_STREQ(t.actuators.actuators[4].name.data(), "t2.2");
  EXPECT_EQ(t.actuators.actuators[4].first_segment, 0);  // routed from the base
  EXPECT_EQ(t.actuators.actuators[4].last_segment, 1);
  EXPECT_DOUBLE_EQ(t.actuators.actuators[4].radius[1], 0.010);
  EXPECT_NEAR(t.actuators.actuators[4].angle[0], 160.0 * M_PI / 180.0, 1e-15);
  EXPECT_EQ(t.actuators.actuators[8].displacement_max, 0.20);
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/chamber.yaml");
  ASSERT_EQ(c.actuators.count, 9);
  EXPECT_EQ(c.actuators.actuators[3].first_segment, 1);  // within its segment
  EXPECT_NEAR(c.actuators.actuators[3].displacement_min, 0.06 - 0.12, 1e-15);  // length limits kept as displacements
  // Both determine the configuration from their lengths.
  for (const Config* cfg : {&t, &c}) {
    const Configuration q{{{0.4, 0.3, 0.12}, {0.7, -1.2, 0.11}, {0.5, 2.0, 0.09}}};
    ActuatorValues v;
    actuator_forward(cfg->actuators, cfg->robot, q, &v);
    const ActuatorInverse inv = actuator_inverse(cfg->actuators, std::vector<double>(v.length.begin(), v.length.begin() + v.count));
    ASSERT_EQ(inv.status, ActuatorInverseStatus::kOk);
    EXPECT_NEAR(inv.configuration[1].length, 0.11, 1e-12);
  }
  EXPECT_EQ(load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml").actuators.count, 0);
}

TEST(Config, ActuatorMistakesNameTheKey) {
  const std::string head = kValid + "actuators:\n  kind: tendon\n  angle_unit: degrees\n  groups:\n";
  const std::string group = "    - {segment: 1, radius: 0.01, angles: [0, 120, 240]}\n";
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {kValid + "actuators:\n  kind: cable\n  angle_unit: degrees\n  groups: []\n", {"actuators.kind", "tendon or chamber", "cable"}},
      {kValid + "actuators:\n  kind: tendon\n  groups: []\n", {"actuators.angle_unit", "missing"}},
      {head + "    - {segment: 4, radius: 0.01, angles: [0]}\n", {"actuators.groups[0].segment", "1, 2 or 3"}},
      {head + "    - {segment: 2, radius: [0.01], angles: [0]}\n", {"actuators.groups[0].radius", "2 segment(s)"}},
      {head + "    - {segment: 1, radius: -0.01, angles: [0]}\n", {"actuators.groups[0].radius", "(0, 1]"}},
      {head + "    - {segment: 1, radius: 0.01, angles: [0, 90], names: [a]}\n", {"actuators.groups[0].names", "one name per angle"}},
      {head + group + "    - {segment: 2, radius: 0.01, angles: [0], names: [t1.2]}\n", {"actuators.groups[1].names[0]", "used twice"}},
      {head + "    - {segment: 1, radius: 0.01, angles: [0], displacement: {min: 0.01, max: -0.01}}\n",
       {"actuators.groups[0].displacement", "must be below"}},
      {head + "    - {segment: 1, radius: 0.01, angles: [0], displacement: {min: 0.01, max: 0.02}}\n",
       {"actuators.groups[0].displacement", "excludes the straight robot"}},
      {head + "    - {segment: 1, radius: 0.01, angles: [0], length: {min: 0.1, max: 0.2}, displacement: {min: -1, max: 1}}\n",
       {"actuators.groups[0]", "both displacement and length"}},
      {head + "    - {segment: 1, radius: 0.01, angles: [0], lenght: {min: 0.1, max: 0.2}}\n", {"actuators.groups[0].lenght", "not a known key"}},
      {head + "    - {segment: 1, radius: 0.01, angles: [" + std::string(24 * 3, ' ').replace(0, 0, "0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,22,23,24") + "]}\n",
       {"actuators.groups[0].angles", "more than 24"}},
      // Issue #19: configurations that cannot be physical.
      {head + "    - {segment: 1, radius: 0.01, angles: [0, 120], names: ['t,1', t2]}\n",
       {"actuators.groups[0].names[0]", "must be an identifier"}},
      {head + "    - {segment: 1, radius: 0.01, angles: [0], names: [\"t\\x01\"]}\n",
       {"actuators.groups[0].names[0]", "must be an identifier"}},
      {head + "    - {segment: 1, radius: 0.2, angles: [0]}\n", {"actuators.groups[0].radius", "kappa r", ">= 1"}},
      {kValid +
           "  initial: [{theta: 1.0, phi: 0, length: 0.12}, {theta: 0, phi: 0, length: 0.12}, "
           "{theta: 0, phi: 0, length: 0.09}]\n" +
           "actuators:\n  kind: tendon\n  angle_unit: degrees\n  groups:\n"
           "    - {segment: 1, radius: 0.012, angles: [0, 120, 240], displacement: {min: -0.002, max: 0.002}}\n",
       {"robot.initial", "puts t1.1 at displacement", "beyond its"}},
  };
  for (const auto& [yaml, expected] : cases) {
    const std::string err = error_of(yaml);
    ASSERT_FALSE(err.empty()) << "accepted:\n" << yaml;
    for (const std::string& e : expected) EXPECT_NE(err.find(e), std::string::npos) << "'" << e << "' not in: " << err;
  }
}

TEST(Config, LcmUrls) {
  const LcmUrl u = parse_lcm_url("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152");
  EXPECT_EQ(u.provider, "udpm");
  EXPECT_EQ(u.group, "239.255.76.67");
  EXPECT_EQ(u.port, 7667);
  EXPECT_EQ(u.ttl, 0);
  EXPECT_EQ(parse_lcm_url("udpm://239.255.76.67:7667?ttl=3").ttl, 3);
  EXPECT_EQ(parse_lcm_url("memq://").provider, "memq");
  for (const char* bad : {"file:///etc/passwd?mode=w", "tcpq://localhost:7700", "udpm://", "udpm://239.255.76.67",
                          "udpm://239.255.76.67:0", "udpm://239.255.76.67:7667?ttl=300", "memq://x", "nonsense", ""})
    EXPECT_THROW(parse_lcm_url(bad), ConfigError) << bad;
  // The daemon section: a ttl above 0 only with local_only false.
  DaemonConfig d;
  d.lcm_url = "udpm://239.255.76.67:7667?ttl=1";
  EXPECT_THROW(validate_daemon_config(d), ConfigError);
  d.local_only = false;
  EXPECT_NO_THROW(validate_daemon_config(d));
  const char* source = nullptr;
  EXPECT_EQ(resolve_lcm_url("memq://", &source), "memq://");
  EXPECT_STREQ(source, "configured");
}

}  // namespace
}  // namespace pcc::test
