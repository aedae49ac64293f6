// Shared test support: the Eigen comparison helper, the seeded random case
// generator, and the command-line options (--cases=N, --seed=S) of every test
// binary.
#pragma once

#include <gtest/gtest.h>
#include <pcc/kinematics.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>

// PCC_SOURCE_DIR and PCC_BINARY_DIR (the test binaries' compile
// definitions) call these: the clone's and the build's paths.
const char* pcc_test_source_dir();
const char* pcc_test_binary_dir();

namespace pcc::test {

/// Number of random cases per property test (--cases=N, default 2000).
int cases();
/// Base seed of the random generators (--seed=S, default 20240301).
std::uint64_t seed();
/// Length of the process soak test [s] (--soak=SECONDS; 0, the default: skipped).
double soak_seconds();

/// The sanitizer build runs the solver 20-50x slower. It is there to check
/// memory and undefined behaviour on every path, not statistics: its
/// statistical tests run fewer cases (scripts/test.sh also gives it a tenth of
/// --cases), and the release build holds them to their full counts and gates.
#if defined(PCC_SANITIZE)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

/// A generator seeded from the base seed and a per-test salt, so that tests are
/// independent of each other's order and count.
inline std::mt19937_64 rng(std::uint64_t salt) { return std::mt19937_64(seed() * 0x9E3779B97F4A7C15ull + salt); }

template <typename A, typename B>
::testing::AssertionResult eigen_near(const char* a_expr, const char* b_expr, const char* tol_expr,
                                      const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b, double tol) {
  if (a.rows() == b.rows() && a.cols() == b.cols() && a.allFinite() && b.allFinite() &&
      (a - b).cwiseAbs().maxCoeff() <= tol)
    return ::testing::AssertionSuccess();
  std::ostringstream os;
  os.precision(17);
  os << a_expr << " and " << b_expr << " differ by more than " << tol_expr << " = " << tol;
  if (a.rows() == b.rows() && a.cols() == b.cols()) os << " (max |diff| = " << (a - b).cwiseAbs().maxCoeff() << ")";
  os << "\n" << a_expr << " =\n" << a << "\n" << b_expr << " =\n" << b;
  return ::testing::AssertionFailure() << os.str();
}

// Element-wise |a - b| <= tol, printing both operands on failure.
#define EXPECT_EIGEN_NEAR(a, b, tol) EXPECT_PRED_FORMAT3(::pcc::test::eigen_near, a, b, tol)
#define ASSERT_EIGEN_NEAR(a, b, tol) ASSERT_PRED_FORMAT3(::pcc::test::eigen_near, a, b, tol)

inline double uniform(std::mt19937_64& g, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(g);
}

/// A random segment: theta in [0, theta_max], phi in (-pi, pi], length in [l_lo, l_hi].
inline SegmentParams random_segment(std::mt19937_64& g, double theta_max = 2.5, double l_lo = 0.05,
                                    double l_hi = 0.2) {
  return SegmentParams{uniform(g, 0.0, theta_max), wrap_to_pi(uniform(g, -M_PI, M_PI)), uniform(g, l_lo, l_hi)};
}

inline Vec3 random_unit(std::mt19937_64& g) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec3 v(n(g), n(g), n(g));
  return v.normalized();
}

inline Mat3 random_rotation(std::mt19937_64& g) {
  Eigen::Quaterniond q(Eigen::Vector4d(uniform(g, -1, 1), uniform(g, -1, 1), uniform(g, -1, 1), uniform(g, -1, 1)));
  return q.normalized().toRotationMatrix();
}

inline Frame random_frame(std::mt19937_64& g) { return Frame{random_rotation(g), Vec3(uniform(g, -0.3, 0.3), uniform(g, -0.3, 0.3), uniform(g, -0.3, 0.3))}; }

/// Position [m] and orientation [rad] distance between two frames.
inline double position_error(const Frame& a, const Frame& b) { return (a.p - b.p).norm(); }
inline double orientation_error(const Frame& a, const Frame& b) { return orientation_distance(a.R, b.R); }

}  // namespace pcc::test
