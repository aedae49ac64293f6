// One-segment results: bisecting plane (Eqs. (13)-(19)), reachability
// (Eqs. (20), (22)-(24)) and the neighbouring orientation (Eqs. (25), (31)).
#include "test_support.hpp"

namespace pcc::test {
namespace {

// A random segment from a random base frame, including near-straight ones.
std::pair<Frame, Frame> random_segment_frames(std::mt19937_64& g, int i) {
  SegmentParams q = random_segment(g, 6.0);
  if (i % 3 == 1) q.theta = std::pow(10.0, -uniform(g, 4, 12));
  if (i % 7 == 2) q.theta = 0.0;
  const Frame a = random_frame(g);
  const auto f = forward_kinematics(std::array<SegmentParams, 1>{q}, a);
  return {f[0], f[1]};
}

Mat3 perturb(const Mat3& R, const Vec3& w) { return rotation_from_vector(w) * R; }

TEST(BisectingPlane, PropertiesHoldOnThePlaneOnly) {
  auto g = rng(10);
  for (int i = 0; i < cases(); ++i) {
    const auto [a, b] = random_segment_frames(g, i);
    const Vec3 t = 0.5 * random_unit(g);
    const Vec3 p = bisecting_plane_point(a.p, b.p, t);
    ASSERT_NEAR((p - a.p).norm(), (p - b.p).norm(), 1e-14);  // definition: equidistant
    const BisectingResiduals r = bisecting_plane_residuals(a, b, p);
    ASSERT_NEAR(r.x, 0.0, 1e-14);  // Eq. (15)
    ASSERT_NEAR(r.y, 0.0, 1e-14);  // Eq. (18)
    ASSERT_NEAR(r.z, 0.0, 1e-14);  // Eq. (19)
    // Off the plane the z property fails: z_a.(p - d_a) + z_b.(p - d_b) changes
    // by (z_a + z_b).chord, which is nonzero unless theta = pi.
    const Vec3 chord = (b.p - a.p).normalized();
    const Vec3 q = p + 1e-3 * chord;
    const BisectingResiduals off = bisecting_plane_residuals(a, b, q);
    const double expected = 1e-3 * (a.R.col(2) + b.R.col(2)).dot(chord);
    ASSERT_NEAR(off.z, expected, 1e-14);
  }
}

TEST(OneSegmentReachability, FkFramesPassAndPerturbedFramesFail) {
  auto g = rng(11);
  const double tol = 1e-9;
  for (int i = 0; i < cases(); ++i) {
    const auto [a, b] = random_segment_frames(g, i);
    const OneSegmentReachability ok = one_segment_reachability(a, b, tol);
    ASSERT_EQ(ok.status, GeometryStatus::kOk);
    ASSERT_TRUE(ok.reachable) << ok.residual;
    ASSERT_LT(ok.residual, 1e-13);
    // A rotation of 1e-7 rad of the tip frame about any axis, or a move of the
    // tip by 1e-7 m across the chord, breaks the criterion.
    const Vec3 w = 1e-7 * random_unit(g);
    const OneSegmentReachability rot = one_segment_reachability(a, Frame{perturb(b.R, w), b.p}, tol);
    ASSERT_FALSE(rot.reachable) << rot.residual;
    const Vec3 chord = b.p - a.p;
    const Vec3 across = random_unit(g).cross(chord).normalized();
    const OneSegmentReachability mv = one_segment_reachability(a, Frame{b.R, b.p + 1e-7 * across}, tol);
    ASSERT_FALSE(mv.reachable) << mv.residual;
  }
}

TEST(OneSegmentReachability, KnownAnswers) {
  const Frame a;
  // Straight up: reachable. Straight up but twisted about z: not reachable.
  EXPECT_TRUE(one_segment_reachability(a, Frame{Mat3::Identity(), Vec3(0, 0, 0.1)}).reachable);
  EXPECT_FALSE(
      one_segment_reachability(a, Frame{rotation_from_vector(Vec3(0, 0, 0.3)), Vec3(0, 0, 0.1)}).reachable);
  // Quarter circle in xz: reachable; same frame placed at the wrong point: not.
  const Frame b = segment_transform(SegmentParams{M_PI / 2, 0, 0.1});
  EXPECT_TRUE(one_segment_reachability(a, b).reachable);
  EXPECT_FALSE(one_segment_reachability(a, Frame{b.R, b.p + Vec3(0, 0, 0.01)}).reachable);
  EXPECT_EQ(one_segment_reachability(a, Frame{b.R, a.p}).status, GeometryStatus::kCoincidentEnds);
}

TEST(NeighbouringOrientation, Eq31AgreesWithFk) {
  auto g = rng(12);
  for (int i = 0; i < cases(); ++i) {
    const auto [a, b] = random_segment_frames(g, i);
    const NeighbouringOrientation n = neighbouring_orientation(a.R, a.p, b.p);
    ASSERT_EQ(n.status, GeometryStatus::kOk);
    ASSERT_EIGEN_NEAR(n.R, b.R, 1e-13);
    // Eq. (25): the same chord from the orientations alone (up to sign).
    const ChordFromOrientations ch = chord_from_orientations(a.R, b.R);
    ASSERT_EQ(ch.status, GeometryStatus::kOk) << ch.residual;
    ASSERT_NEAR(std::abs(ch.e.dot(n.e)), 1.0, 1e-12);
  }
  EXPECT_EQ(neighbouring_orientation(Mat3::Identity(), Vec3::Zero(), Vec3::Zero()).status,
            GeometryStatus::kCoincidentEnds);
  // Not one-segment related: a pure twist about z.
  EXPECT_EQ(chord_from_orientations(Mat3::Identity(), rotation_from_vector(Vec3(0, 0, 0.5))).status,
            GeometryStatus::kInvalidInput);
}

}  // namespace
}  // namespace pcc::test
