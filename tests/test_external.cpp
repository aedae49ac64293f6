// Third-party cross-check: samples of the CRVisToolkit two-segment benchmark
// (vendored in tests/data/external with their source and licence, FK-generated
// targets in this project's convention).
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>

#include "test_support.hpp"

namespace pcc::test {
namespace {

struct Case {
  std::array<SegmentParams, 2> target_robot;
  Frame target;
};

std::vector<Case> load(const std::string& name) {
  const std::string path = std::string(PCC_SOURCE_DIR) + "/tests/data/external/" + name;
  std::ifstream f(path);
  if (!f) {
    ADD_FAILURE() << "cannot open " << path;
    return {};
  }
  const nlohmann::json j = nlohmann::json::parse(f);
  std::vector<Case> out;
  for (const auto& c : j.at("cases")) {
    Case k;
    for (int i = 0; i < 2; ++i) {
      const auto& s = c.at("target_robot").at(i);
      k.target_robot[i] = SegmentParams{s.at("theta"), s.at("phi"), s.at("length")};
    }
    for (int r = 0; r < 3; ++r) {
      k.target.p(r) = c.at("target_position").at(r);
      for (int col = 0; col < 3; ++col) k.target.R(r, col) = c.at("target_rotation").at(r).at(col);
    }
    out.push_back(k);
  }
  return out;
}

class External : public ::testing::TestWithParam<const char*> {};

TEST_P(External, TargetsAreReachableAndEveryCirclePointSolvesThem) {
  const std::vector<Case> cases = load(GetParam());
  ASSERT_GE(cases.size(), 20u);
  const Frame base;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const std::string what = std::string(GetParam()) + " case " + std::to_string(i);
    // The stored convention: FK of target_robot is the target.
    const auto f = forward_kinematics(c.target_robot);
    ASSERT_LE(position_error(f[2], c.target), 1e-12) << what;
    ASSERT_LE(orientation_error(f[2], c.target), 1e-12) << what;
    // Eq. (32).
    const TwoSegmentReachability r = two_segment_reachability(base, c.target);
    ASSERT_TRUE(r.reachable) << what << " residual " << r.residual_m;
    // Perturbed out of the tip plane by 1e-6 m: not reachable.
    ASSERT_FALSE(two_segment_reachability(base, Frame{c.target.R, c.target.p + 1e-6 * r.s}).reachable) << what;
    // The stored middle tip lies on the tip circle and solves the target.
    const TipCircle circle = tip_circle(base, c.target);
    ASSERT_EQ(circle.status, GeometryStatus::kOk) << what;
    ASSERT_NEAR((f[1].p - circle.center).norm(), circle.radius, 1e-12) << what;
    std::vector<Vec3> middles = {f[1].p};
    for (double a : {0.5, 1.5, 2.5, 3.5, 4.5, 5.5}) middles.push_back(tip_circle_point(circle, base.p, a));
    for (double tau : {0.1, 0.5, 0.9, 1.3}) middles.push_back(two_segment_middle_tip(base, c.target, tau));
    for (const Vec3& m : middles) {
      const TwoSegmentSolution s = two_segment_from_middle_tip(base, c.target, m);
      if (s.status == GeometryStatus::kSingular) continue;  // a point that needs theta = 2 pi
      ASSERT_EQ(s.status, GeometryStatus::kOk) << what;
      const auto g = forward_kinematics(s.segments);
      ASSERT_LE(position_error(g[2], c.target), 1e-9) << what;
      ASSERT_LE(orientation_error(g[2], c.target), 1e-9) << what;
    }
    // The stored middle tip gives back the stored configuration.
    const TwoSegmentSolution back = two_segment_from_middle_tip(base, c.target, f[1].p);
    for (int k = 0; k < 2; ++k) {
      ASSERT_NEAR(back.segments[k].length, c.target_robot[k].length, 1e-12) << what;
      ASSERT_EIGEN_NEAR(to_bending(back.segments[k]).b, to_bending(c.target_robot[k]).b, 1e-10);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(CRVisToolkit, External,
                         ::testing::Values("crvistoolkit-2seg-extensible-sample.json",
                                           "crvistoolkit-2seg-perturbed-0.1-sample.json"));

}  // namespace
}  // namespace pcc::test
