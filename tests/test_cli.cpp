// The pcc-ik command-line tool, run as a user would: JSON lines in and out.
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <sys/wait.h>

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

TEST(CliFk, UsageErrors) {
  EXPECT_EQ(run_cli("--help", "").exit_code, 0);
  EXPECT_EQ(run_cli("", "").exit_code, 2);
  EXPECT_EQ(run_cli("frobnicate", "").exit_code, 2);
  EXPECT_EQ(run_cli("fk --bogus", "").exit_code, 2);
  EXPECT_EQ(run_cli("fk --input /nonexistent/file", "").exit_code, 1);
}

}  // namespace
}  // namespace pcc::test
