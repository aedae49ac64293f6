// Forward kinematics (Eqs. (1)-(12)) and parameters from tips (Sec. II).
#include <pcc/fast_math.hpp>

#include "test_support.hpp"

namespace pcc::test {
namespace {

// The paper's Eqs. (2) and (7) written literally (valid for theta not near 0).
Frame literal_segment(const SegmentParams& q) {
  using Eigen::AngleAxisd;
  Frame T;
  T.R = (AngleAxisd(q.phi, Vec3::UnitZ()) * AngleAxisd(q.theta, Vec3::UnitY()) * AngleAxisd(-q.phi, Vec3::UnitZ()))
            .toRotationMatrix();
  const double r = q.length / q.theta;
  T.p = r * Vec3(std::cos(q.phi) * (1 - std::cos(q.theta)), std::sin(q.phi) * (1 - std::cos(q.theta)), std::sin(q.theta));
  return T;
}

TEST(Sinc, SeriesMatchesDirectAndIsExactAtZero) {
  EXPECT_EQ(sinc(0.0), 1.0);
  for (double x : {1e-12, 1e-8, 1e-5, 9.99e-4, 1.001e-3, 0.1, 1.0, 3.0}) EXPECT_NEAR(sinc(x), std::sin(x) / x, 2.3e-16) << x;
  EXPECT_NEAR(sinc(M_PI), 0.0, 1e-16);
}

// The solver's atan2 (global.cpp: the family members' half-angles) against
// std::atan2: within 3 ulp over every octant and 60 binary orders of
// magnitude, and std::atan2's own answer for zeros, infinities and NaN.
TEST(FastAtan2, WithinThreeUlpOfStdAtan2) {
  auto g = rng(12);
  double worst_ulps = 0.0;
  for (int i = 0; i < 200 * cases(); ++i) {
    double y = std::ldexp(uniform(g, -1.0, 1.0), static_cast<int>(uniform(g, -30.0, 30.0)));
    double x = std::ldexp(uniform(g, -1.0, 1.0), static_cast<int>(uniform(g, -30.0, 30.0)));
    if (i % 3 == 1) y = std::sqrt(std::max(0.0, 1.0 - x * x));  // the half-angles' unit chords (rho, e_z)
    const double expected = std::atan2(y, x), got = detail::fast_atan2(y, x);
    const double ulp = std::nextafter(std::abs(expected), INFINITY) - std::abs(expected);
    worst_ulps = std::max(worst_ulps, std::abs(got - expected) / ulp);
    ASSERT_LE(std::abs(got - expected), 3.0 * ulp) << "atan2(" << y << ", " << x << ")";
  }
  std::cout << "[pcc] fast_atan2: worst " << worst_ulps << " ulp\n";
  const double special[] = {0.0, -0.0, 1.0, -1.0, INFINITY, -INFINITY, NAN};
  for (double y : special)
    for (double x : special) {
      const double expected = std::atan2(y, x), got = detail::fast_atan2(y, x);
      if (std::isnan(expected)) {
        EXPECT_TRUE(std::isnan(got)) << y << ", " << x;
      } else {
        EXPECT_EQ(got, expected) << y << ", " << x;
        EXPECT_EQ(std::signbit(got), std::signbit(expected)) << y << ", " << x;
      }
    }
}

// The forward kinematics' sin and cos (fast_sincos) against std::sin and
// std::cos: within one ulp over |x| <= 100 and beside every multiple of
// pi / 2 (the zeros, where the reduction's rounding is what is left), and
// the library's answers beyond 1e5 and for infinities and NaN.
TEST(FastSincos, WithinOneUlpOfStdSinAndCos) {
  auto g = rng(13);
  auto ulp = [](double v) { return std::nextafter(std::abs(v), INFINITY) - std::abs(v); };
  for (int i = 0; i < 200 * cases(); ++i) {
    double x = uniform(g, -100.0, 100.0);
    if (i % 3 == 1) x = std::ldexp(uniform(g, -1.0, 1.0), -static_cast<int>(uniform(g, 0.0, 60.0)));
    if (i % 3 == 2)
      x = std::nearbyint(x) * M_PI_2 + std::ldexp(uniform(g, -1.0, 1.0), -static_cast<int>(uniform(g, 0.0, 50.0)));
    double s, c;
    detail::fast_sincos(x, &s, &c);
    ASSERT_LE(std::abs(s - std::sin(x)), ulp(std::sin(x)) + 1e-30) << "sin(" << x << ")";
    ASSERT_LE(std::abs(c - std::cos(x)), ulp(std::cos(x)) + 1e-30) << "cos(" << x << ")";
  }
  for (double x : {2e5, -3e7, double(INFINITY), -double(INFINITY), double(NAN)}) {
    double s, c;
    detail::fast_sincos(x, &s, &c);
    EXPECT_TRUE(std::isnan(x) || std::isinf(x) ? std::isnan(s) && std::isnan(c) : s == std::sin(x) && c == std::cos(x))
        << x;
  }
}

TEST(WrapToPi, RangeIsHalfOpenAtMinusPi) {
  EXPECT_DOUBLE_EQ(wrap_to_pi(-M_PI), M_PI);
  EXPECT_DOUBLE_EQ(wrap_to_pi(M_PI), M_PI);
  EXPECT_NEAR(wrap_to_pi(3 * M_PI + 0.1), -M_PI + 0.1, 1e-14);
  EXPECT_NEAR(wrap_to_pi(-0.3), -0.3, 0);
}

TEST(Bending, RoundTripAndStraightPose) {
  auto g = rng(1);
  for (int i = 0; i < cases(); ++i) {
    const SegmentParams q = random_segment(g);
    const SegmentParams back = from_bending(to_bending(q));
    EXPECT_NEAR(back.theta, q.theta, 1e-15);
    EXPECT_NEAR(back.length, q.length, 0);
    if (q.theta > 1e-9) {
      EXPECT_NEAR(std::remainder(back.phi - q.phi, 2 * M_PI), 0.0, 1e-12);
    }
  }
  const SegmentParams straight = from_bending(BendingCoords{Vec2::Zero(), 0.1});
  EXPECT_EQ(straight.theta, 0.0);
  EXPECT_EQ(straight.phi, 0.0);
  EXPECT_EIGEN_NEAR(to_bending(SegmentParams{0.0, 2.0, 0.1}).b, Vec2::Zero(), 0.0);
}

TEST(ForwardKinematics, KnownAnswers) {
  // Straight: d = (0, 0, L), R = I (text after Eq. (7)).
  Frame T = segment_transform(SegmentParams{0.0, 1.234, 0.1});
  EXPECT_EIGEN_NEAR(T.p, Vec3(0, 0, 0.1), 0.0);
  EXPECT_EIGEN_NEAR(T.R, Mat3::Identity(), 0.0);
  // Quarter circle in the xz plane: radius r = L / (pi/2), tip at (r, 0, r), z axis along +x.
  const double L = 0.2, r = L / (M_PI / 2);
  T = segment_transform(SegmentParams{M_PI / 2, 0.0, L});
  EXPECT_EIGEN_NEAR(T.p, Vec3(r, 0, r), 1e-16);
  EXPECT_EIGEN_NEAR(T.R.col(2), Vec3(1, 0, 0), 4e-16);
  EXPECT_EIGEN_NEAR(T.R.col(1), Vec3(0, 1, 0), 4e-16);
  // Half turn towards +y: tip at (0, 2r, 0), z axis reversed.
  T = segment_transform(SegmentParams{M_PI, M_PI / 2, L});
  EXPECT_EIGEN_NEAR(T.p, Vec3(0, 2 * L / M_PI, 0), 1e-16);
  EXPECT_EIGEN_NEAR(T.R.col(2), Vec3(0, 0, -1), 1e-15);
  // Two quarter circles in one plane make a half turn.
  const auto tips = forward_kinematics(std::array<SegmentParams, 2>{{{M_PI / 2, 0, L}, {M_PI / 2, 0, L}}});
  EXPECT_EIGEN_NEAR(tips[2].p, Vec3(2 * r, 0, 0), 1e-16);
  EXPECT_EIGEN_NEAR(tips[2].R.col(2), Vec3(0, 0, -1), 1e-15);
}

TEST(ForwardKinematics, MatchesLiteralEquations) {
  auto g = rng(2);
  for (int i = 0; i < cases(); ++i) {
    const SegmentParams q = random_segment(g, 6.2);
    if (q.theta < 1e-3) continue;
    const Frame a = segment_transform(q), b = literal_segment(q);
    ASSERT_EIGEN_NEAR(a.p, b.p, 1e-15 * (1 + q.length / q.theta));
    ASSERT_EIGEN_NEAR(a.R, b.R, 1e-14);
    // Eq. (3)-(5): the columns are the axes of the tip frame.
    const double c = std::cos(q.phi), s = std::sin(q.phi), ct = std::cos(q.theta), st = std::sin(q.theta);
    ASSERT_EIGEN_NEAR(a.R.col(0), Vec3(c * c * (ct - 1) + 1, s * c * (ct - 1), -c * st), 1e-14);
    ASSERT_EIGEN_NEAR(a.R.col(1), Vec3(s * c * (ct - 1), s * s * (ct - 1) + 1, -s * st), 1e-14);
    ASSERT_EIGEN_NEAR(a.R.col(2), Vec3(c * st, s * st, ct), 1e-14);
    // Eqs. (9)-(11): d = c e.
    ASSERT_NEAR(a.p.norm(), chord_length(q), 1e-16);
    ASSERT_EIGEN_NEAR(a.p.normalized(), unit_chord_local(q), 1e-13);
    ASSERT_EIGEN_NEAR(unit_chord_local(q), unit_chord_local(to_bending(q).b), 1e-15);
    ASSERT_TRUE(segment_transform(to_bending(q)).R.isApprox(a.R, 1e-14));
  }
}

TEST(ForwardKinematics, ContinuousThroughStraight) {
  // Series branch vs. direct branch across the switch, and theta -> 0 limits.
  for (double phi : {0.0, 0.7, -2.9}) {
    Frame prev = segment_transform(SegmentParams{0.0, phi, 0.15});
    for (double theta : {1e-12, 1e-9, 1e-6, 1e-4, 9.999e-4, 1.0001e-3, 1e-2}) {
      const Frame T = segment_transform(SegmentParams{theta, phi, 0.15});
      // |d(theta) - d(0)| <= L theta / 2 + O(theta^2) and |R - I| <= theta.
      EXPECT_LE((T.p - prev.p).norm(), 0.15 * theta) << theta;
      EXPECT_LE((T.R - Mat3::Identity()).cwiseAbs().maxCoeff(), theta * (1 + 1e-12)) << theta;
      if (theta >= 1e-3) {
        // The literal 1 - cos(theta) loses ~1e-16 / theta^2 relative precision.
        const Frame L = literal_segment(SegmentParams{theta, phi, 0.15});
        EXPECT_EIGEN_NEAR(T.p, L.p, 1e-17 / (theta * theta));
      } else {
        // Taylor expansion of Eq. (7): d = L (theta/2 cos phi, theta/2 sin phi, 1 - theta^2/6).
        const Vec3 d_series(0.15 * theta / 2 * std::cos(phi), 0.15 * theta / 2 * std::sin(phi),
                            0.15 * (1 - theta * theta / 6));
        EXPECT_EIGEN_NEAR(T.p, d_series, 1e-17 + 0.15 * theta * theta * theta);
      }
    }
  }
}

TEST(ParamsFromTips, RoundTripRandomAndNearDegenerate) {
  auto g = rng(3);
  for (int i = 0; i < cases(); ++i) {
    std::array<SegmentParams, 3> q;
    for (auto& s : q) s = random_segment(g, 3.1);
    if (i % 4 == 1) q[1].theta = std::pow(10.0, -uniform(g, 4, 12));                 // near-straight
    if (i % 4 == 2) q[2].phi = wrap_to_pi(q[1].phi + std::pow(10.0, -uniform(g, 3, 12)));  // near-planar
    if (i % 4 == 3) q[0].theta = 0.0;
    const auto tips = forward_kinematics(q);
    const Vec3 p[3] = {tips[1].p, tips[2].p, tips[3].p};
    std::array<SegmentParams, 3> back;
    std::array<Frame, 4> frames;
    ASSERT_EQ(params_from_tips(tips[0], p, 3, back.data(), frames.data()), GeometryStatus::kOk);
    const auto again = forward_kinematics(back);
    for (int k = 1; k <= 3; ++k) {
      ASSERT_EIGEN_NEAR(again[k].p, tips[k].p, 1e-12);
      ASSERT_EIGEN_NEAR(again[k].R, tips[k].R, 1e-12);
      ASSERT_EIGEN_NEAR(frames[k].R, tips[k].R, 1e-12);
    }
    for (int k = 0; k < 3; ++k) {
      ASSERT_NEAR(back[k].length, q[k].length, 1e-12);
      ASSERT_EIGEN_NEAR(to_bending(back[k]).b, to_bending(q[k]).b, 1e-9);
      ASSERT_GE(back[k].theta, 0.0);
      ASSERT_LT(back[k].theta, 2 * M_PI);
      ASSERT_GT(back[k].phi, -M_PI);
      ASSERT_LE(back[k].phi, M_PI);
    }
  }
}

TEST(ParamsFromTips, DegenerateInputs) {
  const Frame base;
  EXPECT_EQ(segment_from_tip(base, Vec3::Zero()).status, GeometryStatus::kCoincidentEnds);
  EXPECT_EQ(segment_from_tip(base, Vec3(0, 0, -0.1)).status, GeometryStatus::kSingular);  // theta = 2 pi
  EXPECT_EQ(segment_from_tip(base, Vec3(0, NAN, 0.1)).status, GeometryStatus::kInvalidInput);
  const SegmentFromTip s = segment_from_tip(base, Vec3(0, 0, 0.1));
  EXPECT_EQ(s.status, GeometryStatus::kOk);
  EXPECT_EQ(s.params.theta, 0.0);
  EXPECT_EQ(s.params.phi, 0.0);
  EXPECT_EQ(s.params.length, 0.1);
  // Beyond a half turn: tip behind the base plane, theta in (pi, 2 pi).
  const SegmentFromTip back = segment_from_tip(base, Vec3(0.05, 0, -0.01));
  EXPECT_GT(back.params.theta, M_PI);
  EXPECT_EIGEN_NEAR(segment_transform(back.params).p, Vec3(0.05, 0, -0.01), 1e-15);
}

}  // namespace
}  // namespace pcc::test

// The FK vectors shared with the Python suite (tools/tests/test_kinematics.py).
#include <fstream>
#include <nlohmann/json.hpp>

namespace pcc::test {
namespace {
TEST(ForwardKinematics, SharedVectors) {
  std::ifstream f(std::string(PCC_SOURCE_DIR) + "/tests/vectors/fk_vectors.json");
  ASSERT_TRUE(f) << "tests/vectors/fk_vectors.json missing";
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_GE(j["vectors"].size(), 30u);
  for (const auto& v : j["vectors"]) {
    std::vector<SegmentParams> q;
    for (const auto& s : v["segments"]) q.push_back(SegmentParams{s["theta"], s["phi"], s["length"]});
    std::vector<Frame> tips(q.size() + 1);
    forward_kinematics(q.data(), static_cast<int>(q.size()), tips.data());
    for (std::size_t k = 0; k < q.size(); ++k)
      for (int i = 0; i < 3; ++i) ASSERT_NEAR(tips[k + 1].p(i), v["tips"][k][i].get<double>(), 1e-15);
    const Eigen::Quaterniond qe(v["orientation"][0].get<double>(), v["orientation"][1].get<double>(),
                                v["orientation"][2].get<double>(), v["orientation"][3].get<double>());
    ASSERT_EIGEN_NEAR(qe.toRotationMatrix(), tips.back().R, 1e-14);
  }
}
}  // namespace
}  // namespace pcc::test
