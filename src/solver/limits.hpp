// The robot's limits as the solver sees them (internal): one object per
// limit, each with its value, gradient and description, in one list. A new
// kind of limit is one new class here with the same members, given its place
// in LimitList; the SQP (sqp.cpp) and the global stage use only these members.
//
// Coordinates x = (b_1, L_1, b_2, L_2, b_3, L_3), see jacobian.hpp. Every
// limit reads g(x) <= 0:
//   LengthBound  L_i >= length_min (LengthMin) or L_i <= length_max (LengthMax):
//                a simple bound, which
//                the active set holds by fixing the coordinate (no row);
//   ThetaNorm    |b_i| <= theta_max: convex, linearised as u . b_i <= theta_max
//                with u = b_i / |b_i|, so a segment on it slides along it;
//   LinearRow    g . x <= upper: an actuator limit (actuators.hpp), exact.
#pragma once

#include <pcc/jacobian.hpp>
#include <pcc/solver.hpp>

#include <array>
#include <cmath>
#include <cstdio>

namespace pcc::detail {

using Vec9 = BendingVector9;
using Row9 = Eigen::Matrix<double, 1, 9>;

// How an active set holds a segment's length.
enum class Held : std::int8_t { kFree = 0, kAtMax = 1, kAtMin = -1, kFixed = 2 /* inextensible */ };

/// The same limit (kind and index).
inline bool same_limit(const LimitRef& a, const LimitRef& b) { return a.kind == b.kind && a.index == b.index; }

/// A row of an active set: g . x <= upper as an equality of the step.
struct LimitRow {
  Row9 g = Row9::Zero();
  double upper = 0.0;
  LimitRef ref{};
  int limit = -1;  // its object in Problem::limits (re-linearised from it each iteration)
};

// kUpper: L <= length_max, else L >= length_min (the side is the type's, so
// visiting costs no branch on it).
template <bool kUpper>
struct LengthBound {
  static constexpr Held side = kUpper ? Held::kAtMax : Held::kAtMin;
  static constexpr double kSign = kUpper ? 1.0 : -1.0;  // excess = sign (L - bound), exactly bound - L below
  int segment = 0;
  double bound = 0.0;    // [m]
  double nominal = 1.0;  // length_nominal [m]: the violation's scale
  static constexpr bool kSimpleBound = true;
  LimitRef ref() const { return {kUpper ? LimitRef::Kind::kLengthMax : LimitRef::Kind::kLengthMin, segment}; }
  double length(const Vec9& x) const { return x(3 * segment + 2); }
  /// g(x) in the limit's unit [m]; > 0 beyond it.
  double excess(const Vec9& x) const { return kSign * (length(x) - bound); }
  /// g(x) scaled to the limit's size (of length_nominal).
  double scaled(const Vec9& x) const { return excess(x) / nominal; }
  Row9 gradient(const Vec9&) const {
    Row9 g = Row9::Zero();
    g(3 * segment + 2) = kSign;
    return g;
  }
  /// x is on the limit (within tol [m]) or beyond it.
  bool on(const Vec9& x, double tol) const { return kUpper ? length(x) >= bound - tol : length(x) <= bound + tol; }
  /// Moves x onto the limit when it is beyond it.
  void project(Vec9* x) const {
    double& L = (*x)(3 * segment + 2);
    L = kUpper ? std::min(L, bound) : std::max(L, bound);
  }
  /// The share t of the step d that keeps a free length within the bound.
  double ratio(const Vec9& x, const Vec9& d) const {
    const double L = length(x), dL = d(3 * segment + 2);
    if (dL == 0.0) return 1.0;
    if (kUpper ? L + dL > bound : L + dL < bound) return std::max(0.0, (bound - L) / dL);
    return 1.0;
  }
  int describe(const ActuatorModel&, char* out, std::size_t size) const {
    return std::snprintf(out, size, "segment %d %s (%.6g m)", segment + 1, kUpper ? "length_max" : "length_min",
                         bound);
  }
};
using LengthMin = LengthBound<false>;
using LengthMax = LengthBound<true>;

struct ThetaNorm {
  int segment = 0;
  double theta_max = M_PI;  // [rad]
  static constexpr bool kSimpleBound = false;
  LimitRef ref() const { return {LimitRef::Kind::kThetaMax, segment}; }
  Vec2 b(const Vec9& x) const { return x.segment<2>(3 * segment); }
  double excess(const Vec9& x) const { return b(x).norm() - theta_max; }  // [rad]
  double scaled(const Vec9& x) const { return excess(x); }
  /// The tangent u = b / |b| at x (the gradient of |b|).
  Row9 gradient(const Vec9& x) const {
    Row9 g = Row9::Zero();
    g.segment<2>(3 * segment) = b(x).normalized().transpose();
    return g;
  }
  bool on(const Vec9& x, double tol) const { return b(x).norm() >= theta_max - tol; }
  /// The row of the active limit at x (on it): its tangent there.
  LimitRow active_row(const Vec9& x) const { return LimitRow{gradient(x), theta_max, ref(), -1}; }
  void project(Vec9* x) const {
    const double th = b(*x).norm();
    if (th > theta_max) x->segment<2>(3 * segment) *= theta_max / th;
  }
  double ratio(const Vec9&, const Vec9&) const { return 1.0; }  // not linear: added as a row instead
  /// The row added when the step d crosses it: the tangent where the segment
  /// is on the limit, else where the step meets it.
  LimitRow crossing_row(const Vec9& x, const Vec9& d, double on_share) const {
    const Vec2 bx = b(x);
    const Vec2 u = bx.norm() >= theta_max * (1.0 - on_share) ? bx.normalized()
                                                              : (bx + d.segment<2>(3 * segment)).normalized();
    LimitRow row;
    row.g.segment<2>(3 * segment) = u.transpose();
    row.upper = theta_max;
    row.ref = ref();
    return row;
  }
  /// Re-linearises an active row at x: u = b / |b| where |b| is above
  /// `from_share` of theta_max (below it the direction is poorly defined).
  void relinearise(const Vec9& x, double from_share, LimitRow* row) const {
    const Vec2 bx = b(x);
    if (bx.norm() > from_share * theta_max) row->g.segment<2>(3 * segment) = bx.normalized().transpose();
  }
  /// The row at x and its slack (for a certificate at x); false at b = 0.
  bool row_at(const Vec9& x, Row9* g, double* slack) const {
    const double th = b(x).norm();
    if (!(th > 0.0)) return false;
    *g = gradient(x);
    *slack = theta_max - th;
    return true;
  }
  int describe(const ActuatorModel&, char* out, std::size_t size) const {
    return std::snprintf(out, size, "segment %d theta_max (%.6g rad)", segment + 1, theta_max);
  }
};

struct LinearRow {
  Row9 g = Row9::Zero();
  double upper = 0.0;  // g . x <= upper
  LimitRef ref_{};
  double scale = 1.0;  // the violation's scale: 1 / the nominal reach
  double displacement = 0.0;  // the actuator's displacement limit [m], for the description
  static constexpr bool kSimpleBound = false;
  LimitRef ref() const { return ref_; }
  double excess(const Vec9& x) const { return g.dot(x) - upper; }  // [m] of actuator length
  double scaled(const Vec9& x) const { return excess(x) * scale; }
  Row9 gradient(const Vec9&) const { return g; }
  bool on(const Vec9& x, double tol) const { return g.dot(x) >= upper - tol; }
  LimitRow active_row(const Vec9& x) const { return LimitRow{gradient(x), upper, ref_, -1}; }
  void project(Vec9*) const {}  // not projected (a clamped start walks in instead)
  double ratio(const Vec9& x, const Vec9& d) const {
    const double gd = g.dot(d), slack = upper - g.dot(x);
    return gd > 0.0 && gd > slack ? std::max(0.0, slack / gd) : 1.0;
  }
  LimitRow crossing_row(const Vec9& x, const Vec9&, double) const { return active_row(x); }
  void relinearise(const Vec9&, double, LimitRow*) const {}  // linear
  bool row_at(const Vec9& x, Row9* gx, double* slack) const {
    *gx = gradient(x);
    *slack = -excess(x);
    return true;
  }
  int describe(const ActuatorModel& act, char* out, std::size_t size) const {
    const bool max = ref_.kind == LimitRef::Kind::kActuatorMax;
    const int j = ref_.index;
    const char* name = j >= 0 && j < act.count ? act.actuators[j].name.data() : "?";
    return std::snprintf(out, size, "actuator %s %s (%.6g m)", name, max ? "displacement_max" : "displacement_min",
                         displacement);
  }
};

/// Every limit of a robot as one list, in a fixed order: per segment
/// length_min, length_max, theta_max (index 3 i, 3 i + 1, 3 i + 2), then the
/// actuator rows (index 9 + j); the order of sums and ties. Kept by kind, so
/// that visiting them costs no dispatch on the tick path (a new kind: its
/// array here, and its place in for_each and visit). Fixed-size: no
/// allocation.
struct LimitList {
  static constexpr int kRowsFrom = 3 * kNumSegments;
  std::array<LengthMin, kNumSegments> length_min{};
  std::array<LengthMax, kNumSegments> length_max{};
  std::array<ThetaNorm, kNumSegments> theta{};
  std::array<LinearRow, 2 * kMaxActuators> row{};
  int n_rows = 0;
  /// f(limit, index) for every limit, in order.
  template <typename F>
  void for_each(F&& f) const {
    for (int i = 0; i < kNumSegments; ++i) {
      f(length_min[i], 3 * i);
      f(length_max[i], 3 * i + 1);
      f(theta[i], 3 * i + 2);
    }
    for (int j = 0; j < n_rows; ++j) f(row[j], kRowsFrom + j);
  }
  /// f(limit) for the limit of index k.
  template <typename F>
  decltype(auto) visit(int k, F&& f) const {
    if (k >= kRowsFrom) return f(row[k - kRowsFrom]);
    const int i = k / 3;
    if (k % 3 == 0) return f(length_min[i]);
    if (k % 3 == 1) return f(length_max[i]);
    return f(theta[i]);
  }
};

}  // namespace pcc::detail
