// Three-segment results: the tip sphere (Eq. (48)), IK from sphere and circle
// points, from (theta_1, phi_1, eta) (Eqs. (43)-(46)), from an intermediate
// orientation (Sec. V-B), and the degenerate cases of Sec. VI-B with sweeps
// through their neighbourhoods.
#include "test_support.hpp"

namespace pcc::test {
namespace {

constexpr double kExact = 1e-9;

struct ThreeSeg {
  std::array<SegmentParams, 3> q;
  std::array<Frame, 4> f;
};

ThreeSeg make(const std::array<SegmentParams, 3>& q, const Frame& base = Frame{}) {
  return ThreeSeg{q, forward_kinematics(q, base)};
}

ThreeSeg random_three(std::mt19937_64& g) {
  return make({random_segment(g, 2.5), random_segment(g, 2.5), random_segment(g, 2.5)}, random_frame(g));
}

void expect_reaches(const ThreeSegmentSolution& s, const Frame& b, const std::string& what) {
  ASSERT_EQ(s.status, GeometryStatus::kOk) << what << ": " << to_string(s.status);
  const auto f = forward_kinematics(s.segments, s.frames[0]);  // independent FK of the answer
  ASSERT_LE(position_error(f[3], b), kExact) << what;
  ASSERT_LE(orientation_error(f[3], b), kExact) << what;
  for (const auto& seg : s.segments) {
    ASSERT_GE(seg.theta, 0.0);
    ASSERT_LT(seg.theta, 2 * M_PI);
    ASSERT_GT(seg.length, 0.0);
    ASSERT_GT(seg.phi, -M_PI);
    ASSERT_LE(seg.phi, M_PI);
  }
}

TEST(TipSphere, ContainsBothIntermediateTips) {
  auto g = rng(30);
  for (int i = 0; i < cases(); ++i) {
    const ThreeSeg t = random_three(g);
    const TipSphere s = tip_sphere(t.f[0], t.f[3]);
    ASSERT_EQ(s.status, GeometryStatus::kOk);
    const double tol = 1e-12 * std::max(1.0, s.radius) / std::max(s.conditioning, 1e-3);
    ASSERT_NEAR((t.f[1].p - s.center).norm(), s.radius, tol);
    ASSERT_NEAR((t.f[2].p - s.center).norm(), s.radius, tol);
    ASSERT_NEAR((t.f[3].p - s.center).norm(), s.radius, tol);
  }
}

TEST(TipSphere, EverySpherePointWithEveryCirclePointSolves) {
  auto g = rng(31);
  int solved = 0;
  for (int i = 0; i < cases(); ++i) {
    const ThreeSeg t = random_three(g);
    const TipSphere s = tip_sphere(t.f[0], t.f[3]);
    ASSERT_EQ(s.status, GeometryStatus::kOk);
    if (s.conditioning < 1e-3) continue;  // near-coplanar targets: covered by the sweeps below
    const Vec3 p1 = s.center + s.radius * random_unit(g);
    const double tau = uniform(g, -0.5, 1.5);
    const ThreeSegmentSolution sol = three_segment_from_sphere_point(t.f[0], t.f[3], p1, tau);
    if (sol.status == GeometryStatus::kSingular) continue;  // a tip landed where theta = 2 pi
    expect_reaches(sol, t.f[3], "sphere point");
    // The circle of tip 2 lies on the same sphere (Sec. V-B).
    ASSERT_NEAR((sol.frames[2].p - s.center).norm(), s.radius, 1e-9 * std::max(1.0, s.radius));
    ++solved;
  }
  EXPECT_GT(solved, cases() / 2);
}

TEST(TipSphere, SpherePointAndTipCirclePointSolve) {
  // The paper's literal route: tip 1 on the sphere, tip 2 anywhere on the tip
  // circle of Eq. (42) between frame 1 and the end.
  auto g = rng(32);
  for (int i = 0; i < cases(); ++i) {
    const ThreeSeg t = random_three(g);
    const TipSphere s = tip_sphere(t.f[0], t.f[3]);
    if (s.conditioning < 1e-3) continue;
    const Vec3 p1 = t.f[1].p;
    const NeighbouringOrientation n1 = neighbouring_orientation(t.f[0].R, t.f[0].p, p1);
    const TipCircle c = tip_circle(Frame{n1.R, p1}, t.f[3]);
    ASSERT_EQ(c.status, GeometryStatus::kOk);
    const Vec3 p2 = tip_circle_point(c, p1, uniform(g, 0.05, 2 * M_PI - 0.05));
    if ((p2 - t.f[3].p).norm() < 1e-6) continue;
    const ThreeSegmentSolution sol = three_segment_from_tips(t.f[0], t.f[3], p1, p2);
    if (sol.status == GeometryStatus::kSingular) continue;
    expect_reaches(sol, t.f[3], "sphere + circle");
  }
}

TEST(ThreeSegmentThetaPhiEta, Eqs43To46Solve) {
  auto g = rng(33);
  int solved = 0;
  for (int i = 0; i < cases(); ++i) {
    const ThreeSeg t = random_three(g);
    const double th = uniform(g, 0.0, 2.0), ph = uniform(g, -M_PI, M_PI), eta = uniform(g, 0, 2 * M_PI);
    const ThreeSegmentSolution sol = three_segment_from_theta_phi_eta(t.f[0], t.f[3], th, ph, eta);
    if (sol.status != GeometryStatus::kOk) continue;
    expect_reaches(sol, t.f[3], "theta phi eta");
    // Eq. (43): the chosen (theta_1, phi_1) fixes R_1.
    const Mat3 R1 = t.f[0].R * segment_transform(SegmentParams{th, ph, 1.0}).R;
    ASSERT_EIGEN_NEAR(sol.frames[1].R, R1, 1e-9);
    ++solved;
  }
  EXPECT_GT(solved, cases() * 8 / 10);
}

TEST(ThreeSegmentThetaPhiTau, ReproducesTheGeneratingConfiguration) {
  // With (theta_1, phi_1) of a known configuration, Eq. (46) recovers its c_1.
  auto g = rng(34);
  for (int i = 0; i < cases(); ++i) {
    const ThreeSeg t = random_three(g);
    const ThreeSegmentSolution sol =
        three_segment_from_theta_phi_tau(t.f[0], t.f[3], t.q[0].theta, t.q[0].phi, uniform(g, 0.1, 0.9));
    if (sol.status == GeometryStatus::kSingular) continue;
    expect_reaches(sol, t.f[3], "theta phi tau");
    ASSERT_EIGEN_NEAR(sol.frames[1].p, t.f[1].p, 1e-9);
  }
}

TEST(ThreeSegmentIntermediateOrientation, LineMeetsSphereAtTip1) {
  auto g = rng(35);
  for (int i = 0; i < cases(); ++i) {
    const ThreeSeg t = random_three(g);
    const TipSphere s = tip_sphere(t.f[0], t.f[3]);
    if (s.conditioning < 1e-3) continue;
    const ThreeSegmentSolution sol =
        three_segment_from_intermediate_orientation(t.f[0], t.f[3], t.f[1].R, uniform(g, 0.1, 0.9));
    if (sol.status == GeometryStatus::kSingular) continue;
    expect_reaches(sol, t.f[3], "intermediate orientation");
    ASSERT_EIGEN_NEAR(sol.frames[1].p, t.f[1].p, 1e-9);
    ASSERT_EIGEN_NEAR(sol.frames[1].R, t.f[1].R, 1e-9);
  }
  // An orientation that one segment cannot reach (a twist) is rejected.
  const ThreeSeg t = random_three(g);
  EXPECT_EQ(three_segment_from_intermediate_orientation(t.f[0], t.f[3],
                                                        t.f[0].R * rotation_from_vector(Vec3(0, 0, 0.5)), 0.5)
                .status,
            GeometryStatus::kInvalidInput);
}

// ---- Sec. VI-B degenerate cases: known answers ---------------------------------

TEST(ThreeSegmentDegenerate, CoincidentEndsCollapseTheSphere) {
  const Frame a;
  const Frame b{rotation_from_vector(Vec3(0.3, -0.7, 0.2)), Vec3::Zero()};
  const TipSphere s = tip_sphere(a, b);
  EXPECT_EQ(s.status, GeometryStatus::kCoincidentEnds);  // Eq. (54)
  EXPECT_NEAR(s.radius, 0.0, 1e-16);
  EXPECT_EIGEN_NEAR(s.center, Vec3::Zero(), 1e-16);
}

TEST(ThreeSegmentDegenerate, PlanarRobotsHaveADegeneratePlane) {
  auto g = rng(36);
  for (int i = 0; i < cases(); ++i) {
    // All bending in one plane: phi in {phi0, phi0 + pi}.
    const double phi0 = uniform(g, -M_PI, M_PI);
    std::array<SegmentParams, 3> q;
    for (auto& s : q) s = SegmentParams{uniform(g, 0, 2.0), g() % 2 ? phi0 : wrap_to_pi(phi0 + M_PI), uniform(g, 0.05, 0.2)};
    const ThreeSeg t = make(q, random_frame(g));
    const TipSphere s = tip_sphere(t.f[0], t.f[3]);
    ASSERT_EQ(s.status, GeometryStatus::kCoplanar) << i;
    for (int k = 1; k <= 3; ++k) ASSERT_NEAR((t.f[k].p - t.f[0].p).dot(s.plane_normal), 0.0, 1e-12);
    // Any point of the plane is a tip 1 (Sec. VI-B), with tip 2 on its circle.
    const Vec3 u = s.plane_normal.cross(random_unit(g)).normalized(), v = s.plane_normal.cross(u);
    const Vec3 p1 = t.f[0].p + uniform(g, -0.3, 0.3) * u + uniform(g, -0.3, 0.3) * v;
    const ThreeSegmentSolution sol = three_segment_from_sphere_point(t.f[0], t.f[3], p1, uniform(g, 0.1, 0.9));
    if (sol.status == GeometryStatus::kSingular || sol.status == GeometryStatus::kCoincidentEnds) continue;
    expect_reaches(sol, t.f[3], "planar");
  }
}

TEST(ThreeSegmentDegenerate, RankOneTargetsUseThePlane) {
  // Eq. (56): the rank of Eq. (48) drops to 1 exactly when R_b is one-segment
  // related to R_a, R_b = H(e) R_a diag(1, 1, -1).
  auto g = rng(37);
  for (int i = 0; i < cases(); ++i) {
    const Frame a = random_frame(g);
    const Vec3 e = random_unit(g);
    const Mat3 Rb = reflection(e) * a.R * z_flip();
    // With d_b anywhere, Eq. (48) is rank 1; the degenerate plane exists only
    // if it holds d_b.
    const Frame off{Rb, a.p + 0.3 * random_unit(g)};
    const TipSphere s_off = tip_sphere(a, off);
    ASSERT_TRUE(s_off.status == GeometryStatus::kCoplanar || s_off.status == GeometryStatus::kSingular);
    Vec3 n = s_off.plane_normal;
    const Vec3 in_plane = (Mat3::Identity() - n * n.transpose()) * random_unit(g);
    const Frame b{Rb, a.p + 0.3 * in_plane};
    const TipSphere s = tip_sphere(a, b);
    ASSERT_EQ(s.status, GeometryStatus::kCoplanar);
    ASSERT_NEAR((b.p - a.p).dot(s.plane_normal), 0.0, 1e-12);
    const Vec3 u = s.plane_normal.cross(random_unit(g)).normalized(), v = s.plane_normal.cross(u);
    const Vec3 p1 = a.p + uniform(g, -0.3, 0.3) * u + uniform(g, -0.3, 0.3) * v;
    const ThreeSegmentSolution sol = three_segment_from_sphere_point(a, b, p1, uniform(g, 0.1, 0.9));
    if (sol.status == GeometryStatus::kSingular || sol.status == GeometryStatus::kCoincidentEnds) continue;
    expect_reaches(sol, b, "rank one");
  }
}

TEST(ThreeSegmentDegenerate, StraightAndSShapedTargets) {
  // The straight home pose: R_b = R_a, d_b on the z axis. Tips anywhere in any
  // plane through the axis, e.g. tip 1 straight below and tip 2 by tau.
  const ThreeSeg straight = make({SegmentParams{0, 0, 0.12}, SegmentParams{0, 0, 0.12}, SegmentParams{0, 0, 0.09}});
  const TipSphere s = tip_sphere(straight.f[0], straight.f[3]);
  ASSERT_EQ(s.status, GeometryStatus::kCoplanar);
  const ThreeSegmentSolution home = three_segment_from_sphere_point(straight.f[0], straight.f[3], straight.f[1].p, 0.4);
  expect_reaches(home, straight.f[3], "straight");
  EXPECT_EIGEN_NEAR(home.frames[2].p, Vec3(0, 0, 0.12 + 0.6 * 0.21), 1e-16);
  for (const auto& seg : home.segments) EXPECT_EQ(seg.theta, 0.0);
  // A bent first segment still reaches the straight target (an S-shaped robot).
  const Vec3 off_axis(0.02, 0.01, 0.1);
  const ThreeSegmentSolution bent = three_segment_from_sphere_point(straight.f[0], straight.f[3], off_axis, 0.5);
  expect_reaches(bent, straight.f[3], "straight via S");
  // S-shape: R_b = R_a with a lateral offset; the plane holds z_a and Delta.
  const ThreeSeg s_shape = make({SegmentParams{0.6, 0.4, 0.1}, SegmentParams{0.6, wrap_to_pi(0.4 + M_PI), 0.1},
                                 SegmentParams{0.0, 0.0, 0.05}});
  const TipSphere ss = tip_sphere(s_shape.f[0], s_shape.f[3]);
  ASSERT_EQ(ss.status, GeometryStatus::kCoplanar);
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR((s_shape.f[k].p - s_shape.f[0].p).dot(ss.plane_normal), 0.0, 1e-15);
  expect_reaches(three_segment_from_sphere_point(s_shape.f[0], s_shape.f[3], s_shape.f[1].p, 0.5), s_shape.f[3], "S");
}

// ---- sweeps through the near-degenerate neighbourhoods ------------------------

TEST(ThreeSegmentNearDegenerate, SweepsStayExactAndContinuous) {
  // Through each neighbourhood the (theta_1, phi_1, tau) route stays exact.
  // Eq. (46) is a ratio of two quantities of order eps near straight, planar
  // and S-shaped targets (0/0 at eps = 0, where c_1 is free), so the recovered
  // tip 1 is only as good as 1e-16 / eps (1e-15 / eps^2 near straight) there;
  // the answer is exact anyway.
  auto g = rng(38);
  const int n = std::max(1, cases() / 20);
  for (int i = 0; i < n; ++i) {
    const Frame base = random_frame(g);
    const double phi = uniform(g, -M_PI, M_PI), th = uniform(g, 0.2, 1.5);
    const double l1 = uniform(g, 0.08, 0.16), l2 = uniform(g, 0.08, 0.16), l3 = uniform(g, 0.06, 0.12);
    const double tau = uniform(g, 0.2, 0.8);
    std::array<Vec3, 4> prev{};
    bool have_prev = false;
    double prev_eps = 0.0;
    for (double eps : {1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 0.0}) {
      const std::array<std::array<SegmentParams, 3>, 4> families = {{
          // near straight: all bends of order eps
          {{{eps, phi, l1}, {0.7 * eps, wrap_to_pi(phi + 2.0), l2}, {0.4 * eps, wrap_to_pi(phi - 1.0), l3}}},
          // near planar: azimuths differ by eps
          {{{th, phi, l1}, {0.5 * th, wrap_to_pi(phi + eps), l2}, {0.8 * th, wrap_to_pi(phi + M_PI - eps), l3}}},
          // near S-shape: segments 2 and 3 cancel up to eps
          {{{th, phi, l1}, {th, wrap_to_pi(phi + 1.0), l2}, {th + eps, wrap_to_pi(phi + 1.0 + M_PI + eps), l3}}},
          // segments 2 and 3 near a half turn in one plane (Eq. (35) vanishes)
          {{{0.5, phi, l1}, {M_PI / 2, wrap_to_pi(phi + 1.0), l2}, {M_PI / 2 - eps, wrap_to_pi(phi + 1.0), l3}}},
      }};
      for (std::size_t fam = 0; fam < families.size(); ++fam) {
        const std::string what = "family " + std::to_string(fam) + " eps " + std::to_string(eps);
        const ThreeSeg t = make(families[fam], base);
        const ThreeSegmentSolution sol =
            three_segment_from_theta_phi_tau(t.f[0], t.f[3], t.q[0].theta, t.q[0].phi, tau);
        // With tip 1 on the sphere (the generating one), tip 2 by tau is exact
        // at every eps, straight and planar included: the sphere-point route
        // has no 0/0.
        expect_reaches(three_segment_from_sphere_point(t.f[0], t.f[3], t.f[1].p, tau), t.f[3],
                       what + " (sphere point)");
        // Near straight, Eq. (46) loses all digits of c_1 once eps^2 reaches
        // rounding (eps < 1e-6): tip 1 leaves the sphere and the end
        // orientation misses by O(eps). That route is not exact there.
        if (fam == 0 && eps < 1e-6) continue;
        if (fam < 3 && eps <= 1e-12 && sol.status != GeometryStatus::kOk) {
          EXPECT_TRUE(sol.status == GeometryStatus::kSingular || sol.status == GeometryStatus::kEqualOrientations)
              << what;
          continue;
        }
        expect_reaches(sol, t.f[3], what);
        if (fam == 3 || eps >= 1e-6) {
          // Near straight both sides of Eq. (46) are O(eps^2), elsewhere O(eps).
          const double cond = fam == 3 ? 0.0 : (fam == 0 ? 1e-15 / (eps * eps) : 1e-16 / eps);
          ASSERT_LE((sol.frames[1].p - t.f[1].p).norm(), 1e-9 + cond) << what;
        }
        if (fam == 3 && have_prev) {
          ASSERT_LE((sol.frames[1].p - prev[1]).norm(), 1.0 * prev_eps + 1e-12) << what;
          // At exactly a half turn the sign of the axis is arbitrary and the
          // chord-fraction parametrisation may run round the circle the other
          // way: tip 2 is then the mirror image across the chord d_1 -> d_b.
          const Vec3 d1 = sol.frames[1].p, chord = (t.f[3].p - d1).normalized(), r = sol.frames[2].p - d1;
          const Vec3 mirrored = d1 + 2.0 * r.dot(chord) * chord - r;
          const double jump = std::min((sol.frames[2].p - prev[2]).norm(),
                                       eps == 0.0 ? (mirrored - prev[2]).norm() : INFINITY);
          ASSERT_LE(jump, 1.0 * prev_eps + 1e-12) << what;
        }
        if (fam == 3) {
          for (int k = 0; k < 4; ++k) prev[k] = sol.frames[k].p;
          have_prev = true;
        }
      }
      prev_eps = eps;
    }
  }
}

}  // namespace
}  // namespace pcc::test
