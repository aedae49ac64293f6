// The pcc-ik command-line tool, run as a user would: JSON lines in and out.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sys/wait.h>

#include <pcc/config.hpp>
#include <pcc/solver.hpp>

#include "solver_support.hpp"
#include "test_support.hpp"

namespace pcc::test {
namespace {

const std::string kCli = std::string(PCC_BINARY_DIR) + "/pcc-ik";

struct CliRun {
  int exit_code = -1;
  std::vector<std::string> lines;
};

CliRun run_cli(const std::string& args, const std::string& input) {
  const std::string in_path = ::testing::TempDir() + "pcc_cli_input.jsonl";
  std::ofstream(in_path) << input;
  CliRun r;
  FILE* p = popen((kCli + " " + args + " < " + in_path + " 2>/dev/null").c_str(), "r");
  if (!p) return r;
  char buf[1 << 16];
  while (std::fgets(buf, sizeof buf, p)) {
    std::string s(buf);
    if (!s.empty() && s.back() == '\n') s.pop_back();
    r.lines.push_back(s);
  }
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(CliFk, MatchesTheLibraryAndReportsBadLines) {
  auto g = rng(50);
  std::string input;
  std::vector<std::array<SegmentParams, 3>> configs;
  for (int i = 0; i < 20; ++i) {
    std::array<SegmentParams, 3> q{random_segment(g), random_segment(g), random_segment(g)};
    if (i == 0) q = {SegmentParams{0, 0, 0.12}, SegmentParams{0, 0, 0.12}, SegmentParams{0, 0, 0.09}};
    configs.push_back(q);
    nlohmann::json segs = nlohmann::json::array();
    for (const auto& s : q) segs.push_back({{"theta", s.theta}, {"phi", s.phi}, {"length", s.length}});
    input += nlohmann::json{{"segments", segs}}.dump() + "\n";
  }
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"{not json", "malformed JSON"},
      {R"({"segments": []})", "non-empty array"},
      {R"({"segments": [{"theta": 0.1, "phi": 0, "lenght": 0.1}]})", "unknown key"},
      {R"({"segments": [{"theta": 0.1, "phi": 0, "length": -0.1}]})", "must be > 0"},
      {R"({"segments": [{"theta": 7.0, "phi": 0, "length": 0.1}]})", "outside [0, 2 pi)"},
      {R"({"segments": [{"theta": "a", "phi": 0, "length": 0.1}]})", "must be a number"},
      {R"({"segments": [{"theta": 1e999, "phi": 0, "length": 0.1}]})", "number overflow"},
      {R"({"segment": []})", "unknown key"},
      {R"([1, 2])", "JSON object"},
  };
  for (const auto& b : bad) input += b.first + "\n";
  input += "\n";  // blank lines are skipped
  input += nlohmann::json{{"segments", {{{"theta", 0.5}, {"phi", 1.0}, {"length", 0.1}}}}}.dump() + "\n";

  const CliRun r = run_cli("fk", input);
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.lines.size(), configs.size() + bad.size() + 1);
  for (std::size_t i = 0; i < configs.size(); ++i) {
    const auto out = nlohmann::json::parse(r.lines[i]);
    const auto f = forward_kinematics(configs[i]);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(out["position"][k].get<double>(), f[3].p(k), 1e-15);
    const Eigen::Quaterniond q(out["orientation"][0].get<double>(), out["orientation"][1].get<double>(),
                               out["orientation"][2].get<double>(), out["orientation"][3].get<double>());
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_GE(q.w(), 0.0);
    EXPECT_EIGEN_NEAR(q.toRotationMatrix(), f[3].R, 1e-15);
    ASSERT_EQ(out["tips"].size(), 3u);
    for (int t = 0; t < 3; ++t)
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(out["tips"][t][k].get<double>(), f[t + 1].p(k), 1e-15);
  }
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const auto out = nlohmann::json::parse(r.lines[configs.size() + i]);
    EXPECT_EQ(out["status"], "invalid") << bad[i].first;
    EXPECT_NE(out["error"].get<std::string>().find(bad[i].second), std::string::npos)
        << bad[i].first << " -> " << out["error"];
  }
  const auto last = nlohmann::json::parse(r.lines.back());  // processing went on after the bad lines
  EXPECT_EQ(last["tips"].size(), 1u);
}

nlohmann::json pose_line(const Frame& f) {
  const Eigen::Quaterniond q(f.R);
  return {{"position", {f.p.x(), f.p.y(), f.p.z()}}, {"orientation", {q.w(), q.x(), q.y(), q.z()}}};
}

Configuration config_of(const nlohmann::json& segs) {
  Configuration q;
  for (int i = 0; i < 3; ++i)
    q[i] = SegmentParams{segs[i]["theta"].get<double>(), segs[i]["phi"].get<double>(), segs[i]["length"].get<double>()};
  return q;
}

TEST(CliSolve, TracksAFileOfPosesAndReportsBadLines) {
  const std::string config = std::string(PCC_SOURCE_DIR) + "/config/default.yaml";
  std::string input;
  std::vector<Frame> targets;
  for (int k = 1; k <= 60; ++k) {  // a smooth path away from the straight start
    const double t = k / 60.0;
    const std::array<SegmentParams, 3> q{{{0.5 * t, 0.3, 0.12 + 0.01 * t}, {0.4 * t, 2.0, 0.12}, {0.6 * t, -1.5, 0.09}}};
    targets.push_back(forward_kinematics(q)[3]);
    input += pose_line(targets.back()).dump() + "\n";
  }
  input += "{not json\n";
  input += R"({"position": [0, 0, 0.3], "orientation": [1.1, 0, 0, 0]})" "\n";
  input += R"({"position": [0, 0, 0.3]})" "\n";
  input += R"({"position": [0, 0, 2.0], "orientation": [1, 0, 0, 0]})" "\n";
  // An explicit previous configuration.
  nlohmann::json with_prev = pose_line(targets.back());
  with_prev["previous"] = {{"segments", {{{"theta", 0.5}, {"phi", 0.3}, {"length", 0.13}},
                                         {{"theta", 0.4}, {"phi", 2.0}, {"length", 0.12}},
                                         {{"theta", 0.6}, {"phi", -1.5}, {"length", 0.09}}}}};
  input += with_prev.dump() + "\n";

  const CliRun r = run_cli("solve --config " + config, input);
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.lines.size(), targets.size() + 5);
  Configuration prev{};
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const auto out = nlohmann::json::parse(r.lines[i]);
    ASSERT_EQ(out["status"], "ok") << r.lines[i];
    const Configuration q = config_of(out["segments"]);
    const auto f = forward_kinematics(q);
    ASSERT_LE(position_error(f[3], targets[i]), 1e-9);
    ASSERT_LE(orientation_error(f[3], targets[i]), 1e-9);
    ASSERT_LE(out["position_error"].get<double>(), 1e-9);
    ASSERT_GT(out["iterations"].get<int>(), 0);
    ASSERT_GT(out["solve_ns"].get<long>(), 0);
    for (const auto& s : q) {
      ASSERT_GE(s.theta, 0.0);
      ASSERT_LE(s.theta, 3.14159);
      ASSERT_GT(s.phi, -M_PI);
      ASSERT_LE(s.phi, M_PI);
    }
    if (i > 0) {
      double step = 0;
      for (int k = 0; k < 3; ++k) step = std::max(step, (to_bending(q[k]).b - to_bending(prev[k]).b).norm());
      ASSERT_LT(step, 0.05) << "line " << i + 1;  // tracked, not re-solved from scratch
    }
    prev = q;
  }
  const std::size_t n = targets.size();
  const std::vector<std::pair<std::string, std::string>> expect = {
      {"invalid", "malformed JSON"}, {"invalid", "norm"}, {"invalid", "orientation"}, {"out_of_reach", "maximum reach"}};
  for (std::size_t k = 0; k < expect.size(); ++k) {
    const auto out = nlohmann::json::parse(r.lines[n + k]);
    EXPECT_EQ(out["status"], expect[k].first) << r.lines[n + k];
    EXPECT_NE(out["error"].get<std::string>().find(expect[k].second), std::string::npos) << r.lines[n + k];
    // The held configuration is repeated unchanged.
    const Configuration held = config_of(out["segments"]);
    for (int s = 0; s < 3; ++s) EXPECT_EQ(held[s].length, prev[s].length);
  }
  const auto last = nlohmann::json::parse(r.lines.back());
  EXPECT_EQ(last["status"], "ok");
  EXPECT_LE(last["cost"].get<double>(), 0.01 * 0.01 / (0.12 * 0.12) + 1e-9);  // previous was 0.01 m off in L_1 only
}

TEST(CliFk, UsageErrors) {
  EXPECT_EQ(run_cli("solve", "").exit_code, 2);  // --config required
  EXPECT_EQ(run_cli("solve --config /nonexistent.yaml", "").exit_code, 1);
  EXPECT_EQ(run_cli("--help", "").exit_code, 0);
  EXPECT_EQ(run_cli("", "").exit_code, 2);
  EXPECT_EQ(run_cli("frobnicate", "").exit_code, 2);
  EXPECT_EQ(run_cli("fk --bogus", "").exit_code, 2);
  EXPECT_EQ(run_cli("fk --input /nonexistent/file", "").exit_code, 1);
}

// Each command has its own help; every binary says its version (the project's).
TEST(CliFk, HelpPerCommandAndVersion) {
  const CliRun fk = run_cli("fk --help", "");
  ASSERT_EQ(fk.exit_code, 0);
  ASSERT_FALSE(fk.lines.empty());
  EXPECT_EQ(fk.lines[0].rfind("usage: pcc-ik fk", 0), 0u) << fk.lines[0];
  const CliRun solve = run_cli("solve --help", "");
  ASSERT_EQ(solve.exit_code, 0);
  ASSERT_FALSE(solve.lines.empty());
  EXPECT_EQ(solve.lines[0].rfind("usage: pcc-ik solve", 0), 0u) << solve.lines[0];
  for (const char* args : {"--version", "fk --version"}) {
    const CliRun v = run_cli(args, "");
    EXPECT_EQ(v.exit_code, 0);
    ASSERT_EQ(v.lines.size(), 1u);
    EXPECT_EQ(v.lines[0], std::string("pcc-ik ") + PCC_VERSION);
  }
}

// Blank lines are skipped (documented): the answers stay in the order of the requests.
TEST(CliFk, BlankLinesAreSkipped) {
  const std::string line = R"({"segments": [{"theta": 0.2, "phi": 0.0, "length": 0.1}]})";
  const CliRun r = run_cli("fk", "\n" + line + "\n   \n\t\n" + line + "\n");
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.lines.size(), 2u);
  EXPECT_EQ(r.lines[0], r.lines[1]);
}

// actuate maps a configuration to its actuators and back; solve adds the
// actuators of every answer when the configuration has them.
TEST(CliActuate, BothWaysAndInSolve) {
  const std::string tendon = std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml";
  const Config cfg = load_config_file(tendon);
  const Configuration q{{{0.4, 0.3, 0.12}, {0.7, -1.2, 0.11}, {0.5, 2.0, 0.09}}};
  nlohmann::json segs = nlohmann::json::array();
  for (const auto& s : q) segs.push_back({{"theta", s.theta}, {"phi", s.phi}, {"length", s.length}});
  CliRun r = run_cli("actuate --config " + tendon, nlohmann::json{{"segments", segs}}.dump() + "\n");
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.lines.size(), 1u);
  const auto fwd = nlohmann::json::parse(r.lines[0]);
  ASSERT_EQ(fwd["lengths"].size(), 9u);
  EXPECT_EQ(fwd["names"][3], "t2.1");
  ActuatorValues v;
  actuator_forward(cfg.actuators, cfg.robot, q, &v);
  for (int j = 0; j < 9; ++j) EXPECT_EQ(fwd["lengths"][j].get<double>(), v.length[j]);  // the library's numbers
  r = run_cli("actuate --config " + tendon, nlohmann::json{{"lengths", fwd["lengths"]}}.dump() + "\n" +
                                               R"({"lengths": [0.1, 0.2]})" + "\n");
  ASSERT_EQ(r.lines.size(), 2u);
  const auto back = nlohmann::json::parse(r.lines[0]);
  ASSERT_EQ(back["status"], "ok");
  EXPECT_LE(back["residual"].get<double>(), 1e-14);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back["segments"][i]["length"].get<double>(), q[i].length, 1e-12);
  EXPECT_EQ(nlohmann::json::parse(r.lines[1])["status"], "invalid");
  // solve, with actuators: every answer carries them.
  const TargetPose t = target_of(q);
  const nlohmann::json line = {{"position", {t.p_BT.x(), t.p_BT.y(), t.p_BT.z()}},
                               {"orientation", {t.q_BT.w(), t.q_BT.x(), t.q_BT.y(), t.q_BT.z()}}};
  r = run_cli("solve --config " + tendon, line.dump() + "\n");
  ASSERT_EQ(r.lines.size(), 1u);
  const auto sol = nlohmann::json::parse(r.lines[0]);
  ASSERT_EQ(sol["status"], "ok") << r.lines[0];
  ASSERT_EQ(sol["actuators"]["lengths"].size(), 9u);
  // Without an actuators section, actuate says so.
  EXPECT_EQ(run_cli("actuate --config " + std::string(PCC_SOURCE_DIR) + "/config/default.yaml", "").exit_code, 2);
}

// Reproducers of issue #10: none of these may abort, hang, flood or lose a later line.
TEST(CliHostileInput, NonUtf8BytesGiveAnInvalidLineAndLaterLinesAreAnswered) {
  const std::string good = R"({"segments": [{"theta": 0.2, "phi": 0.0, "length": 0.1}]})";
  const CliRun r = run_cli("fk", "\xff\n" + good + "\n{\"segments\": \"\xc3\x28\"}\n" + good + "\n");
  ASSERT_EQ(r.exit_code, 0);  // was rc 134: an uncaught type_error.316
  ASSERT_EQ(r.lines.size(), 4u);
  EXPECT_EQ(nlohmann::json::parse(r.lines[0])["status"], "invalid");
  EXPECT_TRUE(nlohmann::json::parse(r.lines[1]).contains("position"));
  EXPECT_EQ(nlohmann::json::parse(r.lines[2])["status"], "invalid");  // a string of invalid UTF-8, echoed replaced
  EXPECT_EQ(r.lines[3], r.lines[1]);
}

TEST(CliHostileInput, DeepNestingAndHugeValuesGiveShortErrors) {
  for (const int depth : {70000, 300000}) {  // was a stack overflow in dump() of the error text
    const std::string nested = std::string(depth, '[') + std::string(depth, ']');
    const CliRun r = run_cli("fk", "{\"segments\": [{\"theta\": " + nested + ", \"phi\": 0, \"length\": 0.1}]}\n");
    ASSERT_EQ(r.exit_code, 0) << depth;
    ASSERT_EQ(r.lines.size(), 1u);
    EXPECT_LT(r.lines[0].size(), 400u);
    EXPECT_NE(r.lines[0].find("must be a number, got an array"), std::string::npos) << r.lines[0];
  }
  // A 3 MB string value: one short error line, not a 3 MB one (lines are bounded at 1 MiB).
  const std::string big = "{\"segments\": [{\"theta\": \"" + std::string(3 << 20, 'x') + "\", \"phi\": 0, \"length\": 0.1}]}";
  CliRun r = run_cli("fk", big + "\n" + R"({"segments": [{"theta": 0.1, "phi": 0, "length": 0.1}]})" + "\n");
  ASSERT_EQ(r.lines.size(), 2u);
  EXPECT_LT(r.lines[0].size(), 400u);
  EXPECT_NE(r.lines[0].find("longer than 1 MiB"), std::string::npos) << r.lines[0];
  EXPECT_TRUE(nlohmann::json::parse(r.lines[1]).contains("position"));
  // A bad value below the line bound is quoted cut short.
  r = run_cli("fk", "{\"segments\": [{\"theta\": \"" + std::string(500000, 'y') + "\", \"phi\": 0, \"length\": 0.1}]}\n");
  ASSERT_EQ(r.lines.size(), 1u);
  EXPECT_LT(r.lines[0].size(), 400u) << r.lines[0].substr(0, 200);
}

TEST(CliHostileInput, FilesThatAreNotJsonLinesExitNonZero) {
  // /dev/zero grew to 1 GB and exited 0 with no output; a directory exited 0 silently.
  EXPECT_EQ(run_cli("fk --input /dev/zero", "").exit_code, 1);
  EXPECT_EQ(run_cli("fk --input /tmp", "").exit_code, 1);
  EXPECT_EQ(run_cli("fk", std::string("{\"segments\"\0: []}\n", 18)).exit_code, 1);
  EXPECT_EQ(run_cli("solve --config /dev/zero", "").exit_code, 1);
  EXPECT_EQ(run_cli("solve --config /tmp", "").exit_code, 1);
}

TEST(CliHostileInput, NonFiniteResultsAreInvalidLinesNeverNull) {
  // FK overflow printed "position": [0.0, 0.0, null].
  const CliRun r = run_cli(
      "fk", R"({"segments": [{"theta": 0.0, "phi": 0, "length": 1e308}, {"theta": 0.0, "phi": 0, "length": 1e308}]})"
            "\n");
  ASSERT_EQ(r.lines.size(), 1u);
  EXPECT_EQ(r.lines[0].find("null"), std::string::npos) << r.lines[0];
  EXPECT_EQ(nlohmann::json::parse(r.lines[0])["status"], "invalid");
  // solve with a previous configuration far outside any sense: not "ok" with a null cost.
  const std::string config = std::string(PCC_SOURCE_DIR) + "/config/default.yaml";
  const CliRun s = run_cli("solve --config " + config,
                           R"({"position": [0, 0, 0.33], "orientation": [1, 0, 0, 0], "previous": {"segments": [)"
                           R"({"theta": 0, "phi": 0, "length": 1e308}, {"theta": 0, "phi": 0, "length": 1e308},)"
                           R"({"theta": 0, "phi": 0, "length": 1e308}]}})"
                           "\n");
  ASSERT_EQ(s.lines.size(), 1u);
  const auto out = nlohmann::json::parse(s.lines[0]);
  EXPECT_NE(out["status"], "ok") << s.lines[0];
  EXPECT_TRUE(out["cost"].is_null() || std::isfinite(out["cost"].get<double>()));
}

TEST(CliHostileInput, AYamlKeyThatIsNotAScalarIsAnError) {
  const std::string bad = ::testing::TempDir() + "pcc_cli_key.yaml";
  std::ofstream(bad) << "? {a: 1}\n: 2\n";
  EXPECT_EQ(run_cli("solve --config " + bad, "").exit_code, 1);  // was an uncaught YAML::TypedBadConversion
}

}  // namespace
}  // namespace pcc::test

namespace pcc::test {
namespace {

// solve --all: every exact solution of an all-inextensible robot, each
// checked by FK here; an extensible robot is told why there is no list.
TEST(CliSolve, AllListsEveryInextensibleSolution) {
  const std::string config = ::testing::TempDir() + "pcc_inextensible.yaml";
  std::ofstream(config) << "robot:\n  segments:\n"
                           "    - {length_min: 0.12, length_max: 0.12, length_nominal: 0.12, theta_max: 3.14159}\n"
                           "    - {length_min: 0.12, length_max: 0.12, length_nominal: 0.12, theta_max: 3.14159}\n"
                           "    - {length_min: 0.09, length_max: 0.09, length_nominal: 0.09, theta_max: 3.14159}\n";
  const std::array<SegmentParams, 3> q{{{0.9, 0.3, 0.12}, {1.1, 2.0, 0.12}, {0.7, -1.5, 0.09}}};
  const Frame target = forward_kinematics(q)[3];
  const CliRun r = run_cli("solve --all --config " + config, pose_line(target).dump() + "\n");
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.lines.size(), 1u);
  const nlohmann::json a = nlohmann::json::parse(r.lines[0]);
  ASSERT_EQ(a["status"], "ok") << r.lines[0];
  ASSERT_GE(a["count"].get<int>(), 1);
  ASSERT_EQ(a["solutions"].size(), a["count"].get<std::size_t>());
  for (const auto& s : a["solutions"]) {
    std::array<SegmentParams, 3> c;
    for (int i = 0; i < 3; ++i)
      c[i] = SegmentParams{s["segments"][i]["theta"], s["segments"][i]["phi"], s["segments"][i]["length"]};
    const Frame f = forward_kinematics(c)[3];
    EXPECT_LE((f.p - target.p).norm(), 1e-9);
    EXPECT_LE(orientation_distance(f.R, target.R), 1e-9);
    EXPECT_GE(s["cost"].get<double>(), 0.0);
  }
  EXPECT_TRUE(a["best"].is_number());
  const CliRun e = run_cli("solve --all --config " + std::string(PCC_SOURCE_DIR) + "/config/default.yaml",
                           pose_line(target).dump() + "\n");
  ASSERT_EQ(e.lines.size(), 1u);
  EXPECT_NE(e.lines[0].find("continuum"), std::string::npos) << e.lines[0];
}

// Issue #18: an answer that cannot be written is a failure, not exit 0 with
// nothing written: a full disk (/dev/full), --output to it, a closed stdout;
// and pcc-ikd --check-config likewise.
TEST(CliOutput, WriteFailuresExitNonZeroWithAMessage) {
  const std::string line = "{\"segments\": [{\"theta\": 0.1, \"phi\": 0, \"length\": 0.1}]}\n";
  const std::string in_path = ::testing::TempDir() + "pcc_cli_full.jsonl";
  std::ofstream(in_path) << line;
  const std::string err = ::testing::TempDir() + "pcc_cli_full.err";
  auto run = [&](const std::string& cmd) {
    const int st = std::system((cmd + " < " + in_path + " 2> " + err).c_str());
    std::ifstream f(err);
    return std::make_pair(WIFEXITED(st) ? WEXITSTATUS(st) : -1,
                          std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()));
  };
  const std::string config = std::string(PCC_SOURCE_DIR) + "/config/default.yaml";
  for (const std::string& cmd : {kCli + " fk > /dev/full", kCli + " fk --output /dev/full", kCli + " fk >&-",
                                 kCli + " solve --config " + config + " > /dev/full"}) {
    const auto [code, text] = run(cmd);
    EXPECT_EQ(code, 1) << cmd;
    EXPECT_NE(text.find("cannot write the output"), std::string::npos) << cmd << ": " << text;
  }
  const auto [code, text] = run(std::string(PCC_BINARY_DIR) + "/pcc-ikd --config " + config + " --check-config > /dev/full");
  EXPECT_NE(code, 0);
  EXPECT_NE(text.find("cannot write standard output"), std::string::npos) << text;
  EXPECT_EQ(run(kCli + " fk > /dev/null").first, 0);  // the same line, written: success
}

// Lengths that solve the linear actuator map but describe no robot (a
// segment of length <= 0, a bend beyond theta_max) are refused, not "ok".
TEST(CliActuate, LengthsOfNoPhysicalConfigurationAreRefused) {
  const std::string config = std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml";
  const CliRun r = run_cli("actuate --config " + config,
                           "{\"lengths\": [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]}\n"
                           "{\"lengths\": [-0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]}\n");
  ASSERT_EQ(r.lines.size(), 2u);
  const auto a = nlohmann::json::parse(r.lines[0]), b = nlohmann::json::parse(r.lines[1]);
  EXPECT_EQ(a["status"], "not_physical");
  EXPECT_NE(a["error"].get<std::string>().find("segment 3 would have length"), std::string::npos) << a;
  EXPECT_EQ(b["status"], "not_physical");
  EXPECT_NE(b["error"].get<std::string>().find("beyond theta_max"), std::string::npos) << b;
  // Lengths of a real configuration still map back: ok.
  const CliRun ok = run_cli("actuate --config " + config,
                            "{\"segments\": [{\"theta\": 0.3, \"phi\": 0.2, \"length\": 0.12}, {\"theta\": 0.2, "
                            "\"phi\": 1, \"length\": 0.11}, {\"theta\": 0.1, \"phi\": -1, \"length\": 0.09}]}\n");
  ASSERT_EQ(ok.lines.size(), 1u);
  const auto lengths = nlohmann::json::parse(ok.lines[0])["lengths"];
  const CliRun back = run_cli("actuate --config " + config, "{\"lengths\": " + lengths.dump() + "}\n");
  EXPECT_EQ(nlohmann::json::parse(back.lines[0])["status"], "ok");
}

}  // namespace
}  // namespace pcc::test
