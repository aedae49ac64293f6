// Two-segment results: rotation axis (Eqs. (34)-(35)), reachability (Eq. (32)),
// tip circle (Eq. (42)), eta and chord-fraction IK (Eqs. (36)-(38), (51)), and
// the degenerate cases of Sec. VI-A with sweeps through their neighbourhoods.
#include "test_support.hpp"

namespace pcc::test {
namespace {

constexpr double kExact = 1e-9;  // the project's exactness bar [m], [rad]

struct TwoSeg {
  std::array<SegmentParams, 2> q;
  std::array<Frame, 3> f;
};

TwoSeg make(const std::array<SegmentParams, 2>& q, const Frame& base = Frame{}) {
  return TwoSeg{q, forward_kinematics(q, base)};
}

TwoSeg random_two(std::mt19937_64& g) {
  return make({random_segment(g, 2.8), random_segment(g, 2.8)}, random_frame(g));
}

void expect_reaches(const TwoSegmentSolution& s, const Frame& b, const std::string& what) {
  ASSERT_EQ(s.status, GeometryStatus::kOk) << what;
  // Recompute by FK here rather than trusting the reported residuals.
  const auto f = forward_kinematics(s.segments, s.frames[0]);
  ASSERT_LE(position_error(f[2], b), kExact) << what;
  ASSERT_LE(orientation_error(f[2], b), kExact) << what;
  ASSERT_NEAR(s.position_residual, position_error(f[2], b), 1e-15);
  for (const auto& seg : s.segments) {
    ASSERT_GE(seg.theta, 0.0);
    ASSERT_LT(seg.theta, 2 * M_PI);
    ASSERT_GT(seg.length, 0.0);
  }
}

TEST(RotationAxis, MatchesEq35AwayFromPiAndStaysAccurateAtPi) {
  auto g = rng(20);
  for (int i = 0; i < cases(); ++i) {
    const Mat3 Ra = random_rotation(g);
    const Vec3 axis_B = random_unit(g);
    const double angle = uniform(g, 1e-3, M_PI - 1e-3);
    const Mat3 Rb = rotation_from_vector(angle * axis_B) * Ra;  // rotation about axis_B in B
    const RotationAxis ax = rotation_axis(Ra, Rb);
    ASSERT_EIGEN_NEAR(ax.s, axis_B, 1e-12);
    ASSERT_NEAR(ax.angle, angle, 1e-12);
    ASSERT_EIGEN_NEAR(rotation_axis_eq35(Ra, Rb), 2 * std::sin(angle) * axis_B, 1e-12);  // Eq. (35)
    // (R_b - R_a)^T s = 0, Eq. (34).
    ASSERT_EIGEN_NEAR(((Rb - Ra).transpose() * ax.s).eval(), Vec3::Zero().eval(), 1e-12);
  }
  // At and near a half turn the skew part of Eq. (35) vanishes; the axis must not.
  for (double eps : {0.0, 1e-14, 1e-10, 1e-6, 1e-3}) {
    const Mat3 Ra = random_rotation(g);
    const Vec3 axis_B = random_unit(g);
    const Mat3 Rb = rotation_from_vector((M_PI - eps) * axis_B) * Ra;
    const RotationAxis ax = rotation_axis(Ra, Rb);
    EXPECT_NEAR(std::abs(ax.s.dot(axis_B)), 1.0, 1e-12) << eps;
    EXPECT_NEAR(ax.angle, M_PI - eps, 1e-12) << eps;
    EXPECT_EIGEN_NEAR(((Rb - Ra).transpose() * ax.s).eval(), Vec3::Zero().eval(), 1e-12);
  }
  EXPECT_EQ(rotation_axis(Mat3::Identity(), Mat3::Identity()).status, GeometryStatus::kEqualOrientations);
}

TEST(TwoSegmentReachability, FkFramesPassAndPerturbedFramesFail) {
  auto g = rng(21);
  for (int i = 0; i < cases(); ++i) {
    const TwoSeg t = random_two(g);
    const TwoSegmentReachability r = two_segment_reachability(t.f[0], t.f[2]);
    ASSERT_TRUE(r.reachable) << r.residual_m;
    ASSERT_LE(std::min(r.residual_m, r.residual_rad), 1e-12);
    const RotationAxis ax = rotation_axis(t.f[0].R, t.f[2].R);
    const Vec3 delta = t.f[2].p - t.f[0].p;
    if (r.status != GeometryStatus::kOk || ax.angle < 0.1 || delta.norm() < 0.01) continue;
    // Moving the end by 1e-7 m along s leaves the tip plane (Eq. (32)).
    const TwoSegmentReachability moved = two_segment_reachability(t.f[0], Frame{t.f[2].R, t.f[2].p + 1e-7 * r.s});
    ASSERT_FALSE(moved.reachable) << moved.residual_m << " " << moved.residual_rad;
    // So does tilting the rotation axis out of the tip plane by 1e-6 rad.
    const Vec3 tilt = delta.normalized().cross(ax.s);  // rotates s towards Delta
    const Mat3 Rb = rotation_from_vector(ax.angle * rotation_from_vector(1e-6 * tilt) * ax.s) * t.f[0].R;
    ASSERT_FALSE(two_segment_reachability(t.f[0], Frame{Rb, t.f[2].p}).reachable);
  }
}

TEST(TipCircle, ContainsEveryMiddleTipAndEveryPointSolves) {
  auto g = rng(22);
  for (int i = 0; i < cases(); ++i) {
    const TwoSeg t = random_two(g);
    const TipCircle c = tip_circle(t.f[0], t.f[2]);
    ASSERT_EQ(c.status, GeometryStatus::kOk);
    const double scale = std::max(1.0, c.radius);
    // Eq. (41): equidistant; Eq. (39): in the tip plane.
    ASSERT_NEAR((t.f[1].p - c.center).norm(), c.radius, 1e-12 * scale);
    ASSERT_NEAR((t.f[2].p - c.center).norm(), c.radius, 1e-12 * scale);
    ASSERT_NEAR((t.f[1].p - c.center).dot(c.normal), 0.0, 1e-12 * scale);
    // Any point of the circle is a middle tip (Sec. IV-C).
    for (int k = 0; k < 4; ++k) {
      const double angle = uniform(g, 0.05, 2 * M_PI - 0.05);
      const Vec3 m = tip_circle_point(c, t.f[0].p, angle);
      if ((m - t.f[2].p).norm() < 1e-6) continue;  // the end itself: segment 2 vanishes
      expect_reaches(two_segment_from_middle_tip(t.f[0], t.f[2], m), t.f[2], "circle angle " + std::to_string(angle));
    }
  }
}

TEST(TipCircle, AllThreeInstancesOfEq40AgreeWithTheChosenOne) {
  // A twist about z with a horizontal displacement: z_a = z_b, so the z
  // instance of Eq. (40) is identically 0 and the x or y instance must be used.
  const Frame a;
  const Frame b{rotation_from_vector(Vec3(0, 0, 1.0)), Vec3(0.1, 0.05, 0.0)};
  ASSERT_TRUE(two_segment_reachability(a, b).reachable);
  const TipCircle c = tip_circle(a, b);
  ASSERT_EQ(c.status, GeometryStatus::kOk);
  EXPECT_NE(c.row_used, 2);
  for (double tau : {0.3, 0.5, 0.7}) {
    const TwoSegmentSolution s = two_segment_from_chord_fraction(a, b, tau);
    expect_reaches(s, b, "twist");
    EXPECT_NEAR((s.frames[1].p - c.center).norm(), c.radius, 1e-15);
    EXPECT_NEAR(s.segments[0].theta, M_PI, 1e-12);  // horizontal chord: a half turn
  }
}

TEST(TwoSegmentEta, Eqs36To38SolveForEveryConeAngle) {
  auto g = rng(23);
  int solved = 0;
  for (int i = 0; i < cases(); ++i) {
    const TwoSeg t = random_two(g);
    const double eta = uniform(g, 0, 2 * M_PI);
    const TwoSegmentSolution s = two_segment_from_eta(t.f[0], t.f[2], eta);
    if (s.status == GeometryStatus::kSingular) continue;
    if (s.status == GeometryStatus::kCoincidentEnds) continue;  // eta picked d_a itself
    expect_reaches(s, t.f[2], "eta");
    // Eq. (36): the middle z axis is -R(s, eta) z_a.
    const RotationAxis ax = rotation_axis(t.f[0].R, t.f[2].R);
    ASSERT_EIGEN_NEAR(s.frames[1].R.col(2), (-(rotation_from_vector(eta * ax.s) * t.f[0].R.col(2))).eval(), 1e-8);
    const TipCircle c = tip_circle(t.f[0], t.f[2]);
    ASSERT_NEAR((s.frames[1].p - c.center).norm(), c.radius, 1e-10 * std::max(1.0, c.radius));
    ++solved;
  }
  EXPECT_GT(solved, cases() * 9 / 10);
}

TEST(TwoSegmentChordFraction, EveryTauSolvesAndStaysOnTheCircle) {
  auto g = rng(24);
  for (int i = 0; i < cases(); ++i) {
    const TwoSeg t = random_two(g);
    const double tau = uniform(g, -1.0, 2.0);
    if (std::abs(tau) < 1e-6 || std::abs(tau - 1) < 1e-6) continue;
    const TwoSegmentSolution s = two_segment_from_chord_fraction(t.f[0], t.f[2], tau);
    expect_reaches(s, t.f[2], "tau " + std::to_string(tau));
    const TipCircle c = tip_circle(t.f[0], t.f[2]);
    ASSERT_NEAR((s.frames[1].p - c.center).norm(), c.radius, 1e-10 * std::max(1.0, c.radius));
  }
}

// The rotation from a to b is also 2 pi - angle about -s. The global search
// keeps the axis on one side across a half-turn (so tau stays continuous),
// which hands two_segment_middle_tip() angles in (pi, 2 pi): every tau must
// still give a middle tip on the same circle that solves.
TEST(TwoSegmentChordFraction, TheOtherAxisOfTheRotationGivesTheSameCircle) {
  auto g = rng(28);
  int checked = 0;
  for (int i = 0; i < cases(); ++i) {
    const TwoSeg t = random_two(g);
    const RotationAxis ax = rotation_axis(t.f[0].R, t.f[2].R);
    if (!(ax.angle > 0.05 && ax.angle < M_PI - 0.05)) continue;
    RotationAxis other = ax;
    other.s = -ax.s;
    other.angle = 2.0 * M_PI - ax.angle;
    other.omega = other.angle * other.s;
    const TipCircle c = tip_circle(t.f[0], t.f[2]);
    for (int k = 0; k < 4; ++k) {
      const double tau = uniform(g, -1.0, 2.0);
      GeometryStatus st;
      const Vec3 m = two_segment_middle_tip(t.f[0], t.f[2], other, tau, &st);
      ASSERT_EQ(st, GeometryStatus::kOk);
      ASSERT_NEAR((m - c.center).norm(), c.radius, 1e-10 * std::max(1.0, c.radius)) << "tau " << tau;
      if ((m - t.f[2].p).norm() < 1e-6 || (m - t.f[0].p).norm() < 1e-6) continue;  // a segment vanishes
      expect_reaches(two_segment_from_middle_tip(t.f[0], t.f[2], m), t.f[2], "other axis, tau " + std::to_string(tau));
      ++checked;
    }
  }
  EXPECT_GT(checked, cases());
}

// ---- Sec. VI-A degenerate cases: known answers ---------------------------------

TEST(TwoSegmentDegenerate, CoincidentEndsCollapseTheCircle) {
  const Frame a;
  const Frame b{rotation_from_vector(Vec3(0.4, -0.2, 0.1)), Vec3::Zero()};
  EXPECT_FALSE(two_segment_reachability(a, b).reachable);
  EXPECT_EQ(two_segment_reachability(a, b).status, GeometryStatus::kCoincidentEnds);
  const TipCircle c = tip_circle(a, b);
  EXPECT_EQ(c.status, GeometryStatus::kCoincidentEnds);  // Eq. (50)
  EXPECT_EQ(c.radius, 0.0);
  EXPECT_EQ(two_segment_from_chord_fraction(a, b, 0.5).status, GeometryStatus::kCoincidentEnds);
}

TEST(TwoSegmentDegenerate, EqualOrientationsGiveCollinearChords) {
  // Straight: L1 = 0.1, L2 = 0.2.
  const TwoSeg straight = make({SegmentParams{0, 0, 0.1}, SegmentParams{0, 0, 0.2}});
  EXPECT_EQ(tip_circle(straight.f[0], straight.f[2]).status, GeometryStatus::kEqualOrientations);
  EXPECT_TRUE(two_segment_reachability(straight.f[0], straight.f[2]).reachable);
  for (double tau : {0.1, 0.5, 2.0 / 3.0, 0.9}) {
    const TwoSegmentSolution s = two_segment_from_chord_fraction(straight.f[0], straight.f[2], tau);
    expect_reaches(s, straight.f[2], "straight");
    EXPECT_EIGEN_NEAR(s.frames[1].p, Vec3(0, 0, 0.3 * (1 - tau)), 1e-16);
    EXPECT_EQ(s.segments[0].theta, 0.0);
  }
  // S-shape: equal bends in opposite directions, R_b = R_a, Eq. (52).
  const TwoSeg s_shape = make({SegmentParams{0.8, 0.3, 0.1}, SegmentParams{0.8, wrap_to_pi(0.3 + M_PI), 0.1}});
  ASSERT_EIGEN_NEAR(s_shape.f[2].R, Mat3::Identity(), 1e-15);
  for (double tau : {0.25, 0.5, 0.75}) {
    const TwoSegmentSolution s = two_segment_from_chord_fraction(s_shape.f[0], s_shape.f[2], tau);
    expect_reaches(s, s_shape.f[2], "S");
    const Vec3 e1 = (s.frames[1].p - s.frames[0].p).normalized(), e2 = (s.frames[2].p - s.frames[1].p).normalized();
    EXPECT_NEAR(e1.dot(e2), 1.0, 1e-15);  // collinear chords
  }
  // tau = 0.5 reproduces the symmetric generating S-shape.
  const TwoSegmentSolution mid = two_segment_from_chord_fraction(s_shape.f[0], s_shape.f[2], 0.5);
  EXPECT_EIGEN_NEAR(mid.frames[1].p, s_shape.f[1].p, 1e-15);
}

TEST(TwoSegmentDegenerate, CoincidentEndsWithEqualOrientationsMakeACircle) {
  // Two half circles close a full circle: any middle tip works, Eq. (53).
  const Frame a;
  EXPECT_EQ(two_segment_reachability(a, a).status, GeometryStatus::kCircle);
  EXPECT_TRUE(two_segment_reachability(a, a).reachable);
  EXPECT_EQ(tip_circle(a, a).status, GeometryStatus::kCircle);
  auto g = rng(25);
  for (int i = 0; i < 100; ++i) {
    const Vec3 m = 0.2 * random_unit(g);
    expect_reaches(two_segment_from_middle_tip(a, a, m), a, "circle");
  }
}

// ---- sweeps through the near-degenerate neighbourhoods ------------------------

// Near S-shape (phi_2 = phi_1 + pi + dphi, theta_2 = theta_1 + dtheta) and
// near-straight (theta of 1e-12 ... 1e-4) pairs, from random base frames.
TEST(TwoSegmentNearDegenerate, SweepsStayExactAndContinuous) {
  auto g = rng(26);
  const int n = std::max(1, cases() / 20);
  for (int i = 0; i < n; ++i) {
    const Frame base = random_frame(g);
    const double phi = uniform(g, -M_PI, M_PI), theta = uniform(g, 0.1, 2.0);
    const double l1 = uniform(g, 0.05, 0.2), l2 = uniform(g, 0.05, 0.2);
    Vec3 prev_mid = Vec3::Constant(NAN);
    double prev_eps = 0.0;
    for (double eps : {1e-3, 1e-5, 1e-7, 1e-9, 1e-12, 0.0}) {
      const std::array<std::array<SegmentParams, 2>, 3> families = {{
          {{{theta, phi, l1}, {theta + eps, wrap_to_pi(phi + M_PI + eps), l2}}},  // near S
          {{{eps, phi, l1}, {eps * 0.5, wrap_to_pi(phi + 1.0), l2}}},             // near straight
          {{{theta, phi, l1}, {M_PI - theta - eps, phi, l2}}},                    // near half turn, planar
      }};
      for (std::size_t fam = 0; fam < families.size(); ++fam) {
        const TwoSeg t = make(families[fam], base);
        const TwoSegmentReachability r = two_segment_reachability(t.f[0], t.f[2]);
        ASSERT_TRUE(r.reachable) << "family " << fam << " eps " << eps << " residual " << r.residual_m;
        for (double tau : {0.2, 0.5, 0.8, 1.5}) {
          // Straight pairs have only the chord between the ends (tau > 1 would
          // need a segment bent by 2 pi).
          if (fam == 1 && tau > 1.0) continue;
          const TwoSegmentSolution s = two_segment_from_chord_fraction(t.f[0], t.f[2], tau);
          expect_reaches(s, t.f[2], "family " + std::to_string(fam) + " eps " + std::to_string(eps));
        }
      }
      // Continuity in eps of the near-S family's tau = 0.5 middle tip.
      const TwoSeg t = make(families[0], base);
      const Vec3 mid = two_segment_from_chord_fraction(t.f[0], t.f[2], 0.5).frames[1].p;
      if (prev_mid.allFinite()) {
        ASSERT_LE((mid - prev_mid).norm(), 1.0 * prev_eps + 1e-14) << eps;  // |d mid / d eps| <= 1 m/rad
      }
      prev_mid = mid;
      prev_eps = eps;
    }
  }
}

}  // namespace
}  // namespace pcc::test
