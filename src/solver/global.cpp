// global_family_search and enumerate_inextensible: the global stage, built on
// the paper's exact solution family.
//
// Extensible robots. Every exact solution for a 6-DoF target is a member of
// the three-parameter family of Sec. V: (theta_1, phi_1) fix R_1 by Eq. (43),
// the chord c_1 by Eq. (46) and tip 1 by Eq. (44) (the second intersection of
// the chord line with the tip sphere, Eq. (48)); tau places tip 2 on the tip
// circle of frame 1 and the target (Eq. (42), chord-scaled, see
// two_segment_middle_tip). Each member is exact by construction, so a
// low-discrepancy sample of (theta_1, phi_1, tau) over the box the limits
// allow is a global view of J on the solution set; its best members within
// limits are polished by the SQP (which keeps exactness and the limits).
//
// All-inextensible robots. With three lengths fixed the solutions are isolated
// points. The family members whose lengths come closest to the fixed ones
// seed Newton on the three lengths in the family's own chart (tip 1 on its
// tip sphere, tau; chart_newton), and where that fails the SQP with every
// length held (a square 6 x 6 system); the distinct roots found are the
// solutions.
#include <pcc/fast_math.hpp>
#include <pcc/one_segment.hpp>
#include <pcc/segment.hpp>
#include <pcc/three_segment.hpp>
#include <pcc/two_segment.hpp>

#include <algorithm>
#include <cmath>

#include "global.hpp"

namespace pcc::detail {

namespace {

constexpr double radical_inverse(int n, int base) {
  double inv = 1.0 / base, f = inv, r = 0.0;
  while (n > 0) {
    r += f * (n % base);
    n /= base;
    f *= inv;
  }
  return r;
}

// The points every solve's samples use, computed by the compiler (the same
// double operations, so the same bits): the loops above were 2.4 % of an
// inextensible far jump's instructions (13 000 calls of 160 in 200 jumps).
// Every pass's indices at the default family_samples (up to 4 353), 108 KB.
constexpr int kHaltonTabled = 4608;
struct HaltonTable {
  double v[kHaltonTabled][3];
};
constexpr HaltonTable make_halton_table() {
  HaltonTable t{};
  for (int i = 0; i < kHaltonTabled; ++i) {
    t.v[i][0] = radical_inverse(i, 2);
    t.v[i][1] = radical_inverse(i, 3);
    t.v[i][2] = radical_inverse(i, 5);
  }
  return t;
}
constexpr HaltonTable kHalton = make_halton_table();

}  // namespace

Vec3 halton3(int i) noexcept {
  if (i >= 0 && i < kHaltonTabled) return Vec3(kHalton.v[i][0], kHalton.v[i][1], kHalton.v[i][2]);
  return Vec3(radical_inverse(i, 2), radical_inverse(i, 3), radical_inverse(i, 5));
}

namespace {

// How tip 1 is sampled for one target, chosen once per solve from the tip
// sphere (Eq. (48)) and its degenerate cases (Sec. VI-B).
struct FamilyChart {
  enum class Kind { kDirections, kCap, kPlane, kThetaPhi } kind = Kind::kThetaPhi;
  Vec3 center = Vec3::Zero();  // sphere centre o (d_a = 0 lies on the sphere)
  double radius = 0.0;
  // (u1, u2, axis): orthonormal, axis the plane's normal (kPlane) or the
  // direction of the centre (kCap: the tangent plane at 0 is (u1, u2);
  // kDirections: the hemisphere of chord directions that meet the sphere).
  Vec3 u1 = Vec3::UnitX(), u2 = Vec3::UnitY(), axis = Vec3::UnitZ();
  double chord_max = 0.0;  // tip 1 lies within length_max of segment 1 of the base [m]
  double cos_half_theta_max = -1.0;  // kDirections: a chord direction e has theta_1 <= theta_max iff e_z >= this
  Eigen::Quaterniond q_goal = Eigen::Quaterniond::Identity();  // the goal's orientation (circle_axis)
};

FamilyChart make_chart(const Problem& p, const Frame& goal) {
  FamilyChart c;
  c.chord_max = p.seg[0].length_max;
  c.q_goal = Eigen::Quaterniond(goal.R).normalized();
  const TipSphere sphere = tip_sphere(Frame{}, goal);
  auto basis = [&](const Vec3& n) {
    c.axis = n;
    c.u1 = n.unitOrthogonal();
    c.u2 = n.cross(c.u1).normalized();
  };
  if (sphere.status == GeometryStatus::kOk && sphere.radius > 0.0) {
    c.center = sphere.center;
    c.radius = sphere.radius;
    if (sphere.radius < c.chord_max) {
      c.kind = FamilyChart::Kind::kDirections;  // a small sphere: every chord direction meets it near the base
      basis(sphere.center.normalized());        // the hemisphere of directions that meet it
      c.cos_half_theta_max = std::cos(0.5 * p.seg[0].theta_max);  // theta_1 = 2 acos(e_z)
    } else {
      c.kind = FamilyChart::Kind::kCap;  // a large one (near-coplanar targets): only its cap near the base matters
      basis(sphere.center.normalized());
    }
  } else if (sphere.status == GeometryStatus::kCoplanar) {
    c.kind = FamilyChart::Kind::kPlane;
    basis(sphere.plane_normal);
  }
  return c;
}

// tau (the chord-scaled parameter of two_segment_middle_tip()) of sample h
// in [0, 1) for tip 2 anywhere on the tip circle of frame 1 and the goal
// (Eq. (42)), not only on the arc between them. The chord of segment 2 leaves
// tip 1 at the inscribed angle beta = tau * angle / 2 from Delta, so beta over
// an interval of length pi covers the circle once. The chords are
// 2 r sin(angle / 2 - beta) (segment 2) and 2 r sin(beta) (segment 3), with
// r = |Delta| / (2 sin(angle / 2)) the circle's radius (Eq. (41)), and an arc
// is never shorter than its chord: beta is sampled uniformly where both are
// within length_max. Near-equal orientations (the circle becomes the line
// through both ends, Sec. VI-A) keep the chord-scaled window. False when no
// point of the circle is within reach.
bool tau_on_circle(const Problem& p, const Vec3& p_tip1, const Frame& goal, const RotationAxis& ax, double h,
                   double* tau) {
  const double angle = ax.angle;
  if (!(angle > tuning::kSameOrientation_rad)) {
    *tau = tuning::kTauLow + (tuning::kTauHigh - tuning::kTauLow) * h;
    return true;
  }
  const double two_r = (goal.p - p_tip1).norm() / std::sin(0.5 * angle);
  auto half_width = [&](double chord_max) { return chord_max >= two_r ? 0.5 * M_PI : std::asin(chord_max / two_r); };
  const double a3 = half_width(p.seg[2].length_max), a2 = half_width(p.seg[1].length_max);
  // |sin beta| <= ..: beta in [-a3, a3] (beta taken in [-pi/2, pi/2]);
  // |sin(angle/2 - beta)| <= ..: beta in [angle/2 - a2, angle/2 + a2] + m pi.
  double lo[3], hi[3], total = 0.0;
  int n = 0;
  for (int m = -1; m <= 1; ++m) {
    const double l = std::max(-a3, 0.5 * angle - a2 + m * M_PI), u = std::min(a3, 0.5 * angle + a2 + m * M_PI);
    if (u > l) lo[n] = l, hi[n] = u, total += u - l, ++n;
  }
  if (!(total > 0.0)) return false;
  double t = h * total;
  int k = 0;
  while (k + 1 < n && t > hi[k] - lo[k]) t -= hi[k] - lo[k], ++k;
  *tau = 2.0 * (lo[k] + std::min(t, hi[k] - lo[k])) / angle;
  return true;
}

// params_from_tips() and to_bending_vector() in one pass, without the angle
// phi: each segment's unit chord e in its base frame gives theta / 2 =
// atan2(|e_xy|, e_z) (Eq. (11)), the bending vector theta e_xy / |e_xy|, the
// length c / sinc(theta / 2) (Eq. (10)). The next base frame is R_i =
// R_{i-1} H(e) F (Eq. (31)); only R_i^T of the next chord is needed, and
// with H and F symmetric that is F H(e_i) ... F H(e_1) applied to it: two
// reflections of a vector, no 3 x 3 product. False where a segment has no
// chord or closes a full circle (sinc(theta / 2) = 0: its length is
// unbounded).
bool bending_from_tips(const Vec3 (&tips)[kNumSegments], Vec9* x) {
  Vec3 chords[kNumSegments];  // each segment's unit chord in its base frame
  double chord_m[kNumSegments];
  Vec3 base = Vec3::Zero();
  for (int i = 0; i < kNumSegments; ++i) {
    Vec3 d = tips[i] - base;  // Eq. (8) solved for d_i^{i-1}, in the base frame R_0 = I, then
    for (int j = 0; j < i; ++j) {  // into frame j + 1
      d -= (2.0 * chords[j].dot(d)) * chords[j];
      d.z() = -d.z();
    }
    const double c = d.norm();
    if (!(c > 0.0) || !std::isfinite(c)) return false;
    chords[i] = d / c;
    chord_m[i] = c;
    base = tips[i];
  }
  // The half-angles after the chain (which needs only the chords): three
  // independent atan2s side by side, which the CPU overlaps.
  for (int i = 0; i < kNumSegments; ++i) {
    const Vec3& e = chords[i];
    const double rho = std::sqrt(e.x() * e.x() + e.y() * e.y());  // a unit vector's: no overflow to guard
    const double half = fast_atan2(rho, e.z());
    const double k = half > 0.0 ? rho / half : 1.0;  // sinc(theta / 2), as sin(theta / 2) = rho for a unit chord
    if (!(k > 1e-15)) return false;
    const double scale = rho > 0.0 ? 2.0 * half / rho : 0.0;
    x->segment<3>(3 * i) << scale * e.x(), scale * e.y(), chord_m[i] / k;
  }
  return true;
}

// three_segment_from_sphere_point() without its FK: tip 2 at tau on the
// circle of frame 1 (tip 1 at p_tip1) and the goal (Eq. (42); ax from
// circle_axis()), each segment from its two tips. False where the
// construction is singular.
bool member_from_tip1(const Vec3& p_tip1, const Frame& goal, const RotationAxis& ax, double tau, Vec9* x) {
  GeometryStatus st;
  const Vec3 p_tip2 = two_segment_middle_tip(p_tip1, goal.p, ax, tau, &st);
  if (st == GeometryStatus::kCoincidentEnds || st == GeometryStatus::kCircle) return false;
  const Vec3 tips[kNumSegments] = {p_tip1, p_tip2, goal.p};
  return bending_from_tips(tips, x) && x->allFinite();
}

// The axis of tip 2's circle (Eq. (35)), rotation_axis(R_1, goal.R), for
// tip 1 at p_tip1 and the base frame the identity. R_1 = H(e) F (Eq. (31),
// e = p_tip1 / |p_tip1|) is the product of two reflections: the rotation of
// quaternion (e_z, -e_y, e_x, 0). So R_goal R_1^T is q_goal q_1^*, one
// quaternion product in place of R_1, two 3 x 3 products and Shepperd's
// extraction (the same axis to rounding). False at the base (no chord) or
// for a non-finite tip.
bool circle_axis(const Vec3& p_tip1, const Eigen::Quaterniond& q_goal, RotationAxis* ax) {
  const double c = p_tip1.norm();
  if (!(c > 0.0) || !std::isfinite(c)) return false;
  const Vec3 e = p_tip1 / c;
  *ax = rotation_axis_from_vector(rotation_vector(q_goal * Eigen::Quaterniond(e.z(), e.y(), -e.x(), 0.0)));  // q_1^*
  return true;
}

// The member through tip 1 (at p_tip1) whose tip 2 is sample h2 in
// [0, 1) of TipTwo's window (the arc, then the rest of the circle), or false
// when the closed form is singular (a degenerate circle, coincident tips) or
// tip 2 has no point of its circle within reach. It is the closed form
// without its FK check: exact by construction unless the construction was
// near-singular, which exact_member() tells (an FK each, so the searches run
// it only for the members they keep).
bool member_through(const Problem& p, const Vec3& p_tip1, const Frame& goal, const Eigen::Quaterniond& q_goal,
                    double h2, TipTwo tip2, Vec9* x) {
  RotationAxis ax;
  if (!circle_axis(p_tip1, q_goal, &ax)) return false;
  double tau;
  const double window = tip2 == TipTwo::kArc ? 1.0 : tip2 == TipTwo::kArcAndCircle ? 0.5 : 0.0;  // share of h2
  if (h2 < window) {
    tau = tuning::kTauLow + (tuning::kTauHigh - tuning::kTauLow) * h2 / window;
  } else if (!tau_on_circle(p, p_tip1, goal, ax, (h2 - window) / (1.0 - window), &tau)) {
    return false;
  }
  return member_from_tip1(p_tip1, goal, ax, tau, x);
}

// A member is usable (a seed, a candidate) when its FK reaches the goal to
// kSeedResidual.
bool exact_member(const Vec9& x, const Frame& goal) {
  Evaluation ev;
  evaluate(x, goal, &ev, false);
  return ev.position_error <= tuning::kSeedResidual && ev.orientation_error <= tuning::kSeedResidual;
}

// Member x offered to list with its score, checked by exact_member() only
// when the list would keep it (an FK each). False when it was checked and is
// not exact; a member not kept counts as exact (by construction).
template <int N>
bool offer_checked(Best<N>* list, const Vec9& x, double score, const Frame& goal) {
  if (!list->takes(score)) return true;
  if (!exact_member(x, goal)) return false;
  list->offer(x, score);
  return true;
}

// The s-th family member of the sample set (unchecked: member_through), or
// false when its closed form is singular or tip 2 has no point of its
// circle within reach.
bool member_at(const Problem& p, const FamilyChart& chart, const Frame& goal, const Vec3& h, TipTwo tip2, Vec9* x) {
  Vec3 p_tip1;  // (the base frame is the identity)
  switch (chart.kind) {
    case FamilyChart::Kind::kThetaPhi: {  // Eqs. (43)-(46) directly
      Frame frame1;
      if (three_segment_first_frame(Frame{}, goal, h(0) * p.seg[0].theta_max, -M_PI + 2.0 * M_PI * h(1), &frame1) !=
          GeometryStatus::kOk)
        return false;
      p_tip1 = frame1.p;
      break;
    }
    case FamilyChart::Kind::kDirections: {
      // The chord of segment 1 leaves the base at theta_1 / 2 from z (Eq. (11));
      // it meets the sphere again at c = 2 o . e (Eqs. (44), (46)).
      const double half = 0.5 * h(0) * p.seg[0].theta_max, phi = -M_PI + 2.0 * M_PI * h(1);
      double s_half, c_half, s_phi, c_phi;
      fast_sincos(half, &s_half, &c_half);
      fast_sincos(phi, &s_phi, &c_phi);
      Vec3 e(s_half * c_phi, s_half * s_phi, c_half);
      double c = 2.0 * chart.center.dot(e);
      if (!(c > 0.0)) {
        // Only directions towards the centre o meet the sphere again. Where
        // it lies below the base (a curled target near it) they are a thin
        // band of the cone theta_1 <= theta_max, which most samples miss: the
        // sample is taken again, area-uniform on the hemisphere around o, and
        // kept when it is within the cone.
        const double cos_a = 1.0 - h(0), sin_a = std::sqrt(std::max(0.0, 1.0 - cos_a * cos_a));
        double s_beta, c_beta;
        fast_sincos(2.0 * M_PI * h(1), &s_beta, &c_beta);
        e = sin_a * (c_beta * chart.u1 + s_beta * chart.u2) + cos_a * chart.axis;
        if (!(e.z() >= chart.cos_half_theta_max)) return false;
        c = 2.0 * chart.center.dot(e);
        if (!(c > 0.0)) return false;
      }
      p_tip1 = c * e;
      break;
    }
    case FamilyChart::Kind::kCap: {
      // A disc of the tangent plane at the base, projected onto the sphere.
      const double rho = chart.chord_max * std::sqrt(h(0));
      double s_a, c_a;
      fast_sincos(2.0 * M_PI * h(1), &s_a, &c_a);
      const Vec3 q = rho * (c_a * chart.u1 + s_a * chart.u2);
      p_tip1 = chart.center + chart.radius * (q - chart.center).normalized();
      break;
    }
    case FamilyChart::Kind::kPlane: {
      // Coplanar targets (Eq. (56)): tip 1 anywhere in the degenerate plane.
      const double rho = chart.chord_max * std::sqrt(h(0));
      double s_a, c_a;
      fast_sincos(2.0 * M_PI * h(1), &s_a, &c_a);
      p_tip1 = rho * (c_a * chart.u1 + s_a * chart.u2);
      break;
    }
  }
  return member_through(p, p_tip1, goal, chart.q_goal, h(2), tip2, x);
}

// Calls visit(x, s, h) for each member x of samples s in [first, first +
// n_samples) of the sample set, h = halton3(s + 1) its sample coordinates
// (unchecked: the visitor checks the ones it keeps with exact_member),
// checking the deadline every kMembersPerDeadlineCheck. Returns false when
// the deadline cut the set short.
template <typename Visit>
bool for_each_member(const Problem& p, const Frame& goal, int first, int n_samples, TipTwo tip2, std::int64_t deadline_ns,
                     Visit visit) {
  const FamilyChart chart = make_chart(p, goal);
  Vec9 x;
  for (int s = first; s < first + n_samples; ++s) {
    if (s % tuning::kMembersPerDeadlineCheck == tuning::kMembersPerDeadlineCheck - 1 && past_deadline(deadline_ns))
      return false;
    const Vec3 h = halton3(s + 1);
    if (member_at(p, chart, goal, h, tip2, &x)) visit(x, s, h);
  }
  return true;
}

}  // namespace

void NearestCells::reset(int first, int last) noexcept {
  from = first;
  to = last;
  std::fill(v, v + kCells, INFINITY);
}

void NearestCells::record(const Vec3& h_s, const Vec9& x_s, double v_s) noexcept {
  const int row = std::min(tuning::kRefineCells - 1, static_cast<int>(h_s(0) * tuning::kRefineCells));
  const int c = row * tuning::kRefineCells + std::min(tuning::kRefineCells - 1, static_cast<int>(h_s(1) * tuning::kRefineCells));
  if (v_s < v[c]) v[c] = v_s, h[c] = h_s, x[c] = x_s;
}

void global_family_search(const Problem& p, const Vec9& x_prev, const Frame& goal, int first, int n_samples,
                          TipTwo tip2, std::int64_t deadline_ns, FamilyCandidates* out, NearestCells* cells) noexcept {
  if (cells && tip2 == TipTwo::kArcAndCircle) cells->reset(first, std::min(first + n_samples, tuning::kRefineSamples));
  else cells = nullptr;
  out->complete = for_each_member(p, goal, first, n_samples, tip2, deadline_ns, [&](const Vec9& x, int s, const Vec3& h) {
    LimitRef worst;
    const double v = violation(p, x, &worst);
    if (cells && s < cells->to) cells->record(h, x, v);
    if (v == 0.0) {
      out->seen += offer_checked(&out->in_limits, x, cost_x(p, x, x_prev), goal);
    } else {
      // Outside: nearest to the limits first, J as a tie-break.
      const bool nearest = out->outside.count == 0 || v < out->outside.score[0];
      const bool exact = offer_checked(&out->outside, x, v + tuning::kOutsideTieBreak * cost_x(p, x, x_prev), goal);
      out->seen += exact;
      if (exact && nearest) out->blocking = worst;
    }
  });
  if (cells && !out->complete) cells->to = cells->from;  // cut by the deadline: not the whole set
}

// The violation of the member at sample coordinates h (INFINITY where there
// is none), and the member.
double violation_at(const Problem& p, const FamilyChart& chart, const Frame& goal, const Vec3& h, Vec9* x) {
  return member_at(p, chart, goal, h, TipTwo::kArcAndCircle, x) ? violation(p, *x) : INFINITY;
}

// A compass search in the sample coordinates from h (member *x, violation
// v): each coordinate moved by +-step while that lowers the violation, the
// step halved when none does, until a member within the limits is found
// (true) or the step falls below kRefineStepMin. *x ends as the least-
// violation member it reached.
bool refine_in_family(const Problem& p, const FamilyChart& chart, const Frame& goal, Vec3 h, double v, Vec9* x,
                      std::int64_t deadline_ns) {
  double step = tuning::kRefineStepStart;
  Vec9 xt;
  for (int e = 0; e < tuning::kRefineEvaluations && step >= tuning::kRefineStepMin && v > tuning::kWithinLimits; ++e) {
    if (e % tuning::kMembersPerDeadlineCheck == 0 && past_deadline(deadline_ns)) return false;
    bool improved = false;
    for (int d = 0; d < 3 && !improved; ++d)
      for (const double sign : {1.0, -1.0}) {
        Vec3 ht = h;
        ht(d) += sign * step;
        ht(d) = d == 0 ? std::clamp(ht(d), 0.0, 1.0) : ht(d) - std::floor(ht(d));  // phi and the circle wrap
        const double vt = violation_at(p, chart, goal, ht, &xt);
        if (vt < v) {
          h = ht, v = vt, *x = xt, improved = true;
          break;
        }
      }
    if (!improved) step *= 0.5;
  }
  return v <= tuning::kWithinLimits && exact_member(*x, goal);
}

void refine_nearest_members(const Problem& p, const Frame& goal, int n_samples, std::int64_t deadline_ns,
                            const NearestCells* known, Best<tuning::kPinnedSeeds>* found,
                            Best<tuning::kPinnedSeeds>* nearest) noexcept {
  const FamilyChart chart = make_chart(p, goal);
  // The least-violation member of each (h_0, h_1) cell: the global nearest
  // ones crowd into one region, often a local minimum of the violation.
  // Members [from, to) come from `known` (the same members, in the same
  // order between the scans before and after them: the same cells).
  NearestCells cells;
  const bool use_known = known && known->to > known->from && known->to <= n_samples;
  const int from = use_known ? known->from : n_samples, to = use_known ? known->to : n_samples;
  cells.reset(0, n_samples);
  Vec9 x;
  auto scan = [&](int a, int b) {
    for (int s = a; s < b; ++s) {
      if (s % tuning::kMembersPerDeadlineCheck == tuning::kMembersPerDeadlineCheck - 1 && past_deadline(deadline_ns))
        return false;
      const Vec3 h = halton3(s + 1);
      const double v = violation_at(p, chart, goal, h, &x);
      cells.record(h, x, v);
    }
    return true;
  };
  if (!scan(0, from)) return;
  for (int c = 0; use_known && c < NearestCells::kCells; ++c)
    if (known->v[c] < cells.v[c]) cells.v[c] = known->v[c], cells.h[c] = known->h[c], cells.x[c] = known->x[c];
  if (!scan(to, n_samples)) return;
  for (int c = 0; c < NearestCells::kCells; ++c) {
    if (!std::isfinite(cells.v[c])) continue;
    if (refine_in_family(p, chart, goal, cells.h[c], cells.v[c], &cells.x[c], deadline_ns))
      found->offer(cells.x[c], 0.0);
    else
      offer_checked(nearest, cells.x[c], violation(p, cells.x[c]), goal);
  }
}

void theta_max_slice(const Problem& p, const Frame& goal, int n_samples, std::int64_t deadline_ns,
                     Best<tuning::kPinnedSeeds>* nearest) noexcept {
  const Eigen::Quaterniond q_goal = Eigen::Quaterniond(goal.R).normalized();
  for (int s = 0; s < n_samples; ++s) {
    if (s % tuning::kMembersPerDeadlineCheck == tuning::kMembersPerDeadlineCheck - 1 && past_deadline(deadline_ns))
      return;
    const Vec3 h = halton3(s + 1);
    Frame frame1;
    if (three_segment_first_frame(Frame{}, goal, p.seg[0].theta_max, -M_PI + 2.0 * M_PI * h(0), &frame1) !=
        GeometryStatus::kOk)
      continue;
    Vec9 x;
    if (!member_through(p, frame1.p, goal, q_goal, h(1), TipTwo::kArcAndCircle, &x)) continue;
    offer_checked(nearest, x, violation(p, x), goal);
  }
}

namespace {

// What the enumeration runs on (its problems derived from p once, by the
// Solver's constructor: derive_root_problems()). Root finding
// ignores theta_max (relaxed: a root beyond it is a solution outside the
// limits, and Newton may pass there on its way to one inside); the walker
// has free lengths (0.3x to 3x nominal), a metric that weighs lengths far
// above bending, and no limits but those; the sampler places tip 2 where
// segments 2 and 3 are within the walker's lengths (a member's lengths miss
// the fixed ones; the walk brings them there).
struct Enumeration {
  const Problem& p;
  const Vec9& x_prev;
  const Frame& goal;
  std::int64_t deadline_ns;
  int max_iterations_total;
  Seeds seeds_for;
  bool walk_failed_members;  // walk a member seed that fails in the chart (newton_from)
  const Problem &relaxed, &walker, &sampler;
  FamilyChart chart;  // the target's tip surface, for chart_newton()
  // chart_newton()'s equations: null, the three fixed lengths; else these
  // three limits (indices into Problem::limits) met as equalities.
  const std::array<int, kNumSegments>* corner = nullptr;
  // An SQP run's cap within what is left of the iteration budget.
  int cap(int wanted, const int* iterations) const { return std::min(wanted, max_iterations_total - *iterations); }
};

}  // namespace

RootProblems derive_root_problems(const Problem& p) {
  RootProblems r;
  r.relaxed = p;
  set_trust_region(&r.relaxed, tuning::kRootStepBending_rad, tuning::kRootStepLengthRel);
  r.relaxed.restore_from = tuning::kRestoreFromShort;
  for (auto& l : r.relaxed.seg) l.theta_max = tuning::kRelaxedThetaMax;
  r.relaxed.limits.n_rows = 0;  // no actuator limits
  build_segment_limits(&r.relaxed);
  Problem& walker = r.walker;
  walker = r.relaxed;
  for (int i = 0; i < kNumSegments; ++i) {
    SegmentLimits& l = walker.seg[i];
    l.length_min = tuning::kWalkLengthMin * l.length_nominal;
    l.length_max = tuning::kWalkLengthMax * l.length_nominal;
    walker.fixed_length[i] = false;
    walker.w(3 * i) = walker.w(3 * i + 1) = tuning::kWalkBendingWeight;
    walker.w(3 * i + 2) = tuning::kWalkLengthWeight / (l.length_nominal * l.length_nominal);
  }
  walker.all_fixed = false;
  walker.w_inv = walker.w.cwiseInverse();
  build_segment_limits(&walker);
  r.sampler = r.relaxed;
  r.sampler.seg[1].length_max = walker.seg[1].length_max;
  r.sampler.seg[2].length_max = walker.seg[2].length_max;
  build_segment_limits(&r.sampler);
  return r;
}

namespace {

// How far member x's lengths are from the fixed ones (scaled); for an
// answer also how far it is beyond the real theta_max: the sample set spans
// the relaxed one (up to 2 pi), and on a stiff segment most of it lies
// beyond the limit, where roots are found but not answers.
double seed_miss(const Problem& p, const Vec9& x, Seeds seeds_for) {
  double miss = 0.0;
  for (int i = 0; i < kNumSegments; ++i) {
    miss += std::abs(x(3 * i + 2) - p.seg[i].length_min) / p.seg[i].length_nominal;
    if (seeds_for == Seeds::kAnswer) miss += std::max(0.0, x.segment<2>(3 * i).norm() - p.seg[i].theta_max);
  }
  return miss;
}

// Root x (exact, from Newton) added to roots unless it is known. A root on a
// limit (a segment at theta_max, the generator of many targets) comes out of
// Newton a rounding error beyond it: projected onto the limits, it is within
// them and still exact.
void add_one_root(const Problem& p, const Frame& goal, const Vec9& x, Roots* roots) {
  for (int m = 0; m < roots->count; ++m)
    if ((roots->x[m] - x).cwiseAbs().maxCoeff() < tuning::kSameSolution) return;
  if (roots->count >= kMaxInextensibleSolutions) return;
  Vec9 x_root = x;
  const double beyond = violation(p, x_root);
  bool within = beyond <= tuning::kWithinLimits;
  if (!within && beyond <= tuning::kRootOnLimit) {
    Vec9 x_on = x_root;
    clamp_to_box(p, &x_on);
    Evaluation ev_on;
    evaluate(x_on, goal, &ev_on, false);
    if (violation(p, x_on) <= tuning::kWithinLimits && exact_within(ev_on.position_error, ev_on.orientation_error))
      x_root = x_on, within = true;
  }
  roots->x[roots->count] = x_root;
  roots->within_limits[roots->count] = within;
  ++roots->count;
}

// Newton converges only linearly to a root at a singular pose (the straight
// home pose at full reach: a double root) and stops at a point exact to the
// bar up to 1e-4 rad from it, which may cost more than the root itself. So
// the segments of root x bent below kStraightSnap_rad are tried straight as
// well: still exact, that is a root of its own (the least J decides).
void add_root(const Problem& p, const Frame& goal, const Vec9& x, Roots* roots) {
  add_one_root(p, goal, x, roots);
  Vec9 x_straight = x;
  for (int i = 0; i < kNumSegments; ++i)
    if (x.segment<2>(3 * i).norm() < tuning::kStraightSnap_rad) x_straight.segment<2>(3 * i).setZero();
  if (x_straight == x) return;
  Evaluation ev;
  evaluate(x_straight, goal, &ev, false);
  if (exact_within(ev.position_error, ev.orientation_error)) add_one_root(p, goal, x_straight, roots);
}

// ---- Newton in the family's chart (all-inextensible robots). Every member
// of the family is exact (Sec. V), so on it only the three lengths are left
// to meet (Eq. (10)): F(u) = (L_i(u) - L_i) / L_nominal_i, a 3 x 3 system in
// u = (tip 1 moved in the tangent plane of its surface, the tip sphere of
// Eq. (48) or the plane of a coplanar target, and projected back; tau of
// tip 2 on its circle, Eq. (42)). A member costs a fraction of one
// 9-coordinate SQP iteration (an FK, its Jacobian and a QP), and Newton in
// these three coordinates needs no walk along the family first.
struct ChartPoint {
  Vec3 u = Vec3::Zero();  // chart coordinates: tip 1's tangent move per nominal length (2), tau's change
  Vec9 x = Vec9::Zero();
  Vec3 F = Vec3::Zero();  // the lengths' miss, per nominal length
  Vec3 p_tip1 = Vec3::Zero();  // its tip 1 and tip 2's circle axis: a move of tau alone keeps both
  RotationAxis ax;
};

// The chart of one run, fixed around the seed's tip 1 (p0) and tau (tau0):
// tip 1 = p0 + scale (u_0 t1 + u_1 t2) projected onto its surface (from the
// sphere's centre: the hemisphere around p0), tau = tau0 + u_2.
struct ChartFrame {
  Vec3 p0 = Vec3::Zero(), t1 = Vec3::UnitX(), t2 = Vec3::UnitY();
  double tau0 = 0.0, scale_m = 1.0;
  Vec3 s_ref = Vec3::UnitZ();  // the axis of tip 2's circle at the start (see chart_point)
};

// The member of c at tau0 + c->u(2) through c's tip 1, and its F.
bool chart_member(const Enumeration& e, const ChartFrame& f, ChartPoint* c) {
  if (!member_from_tip1(c->p_tip1, e.goal, c->ax, f.tau0 + c->u(2), &c->x)) return false;
  for (int i = 0; i < kNumSegments; ++i)
    c->F(i) = e.corner ? e.p.limits.visit((*e.corner)[i], [&](const auto& l) { return l.scaled(c->x); })
                       : (c->x(3 * i + 2) - e.p.seg[i].length_min) / e.p.seg[i].length_nominal;
  return c->F.allFinite();
}

// The chart point at u. rotation_axis() gives an angle in [0, pi], so where
// frame 1's rotation to the goal passes a half-turn its axis s flips and tau
// names another point of the circle: the lengths jump there, and Newton's
// steps stalled at that wall (83 of the 199 failed runs of bench_solver's
// 200 inextensible far jumps). The same rotation is 2 pi - angle about -s:
// beyond a quarter turn the axis is kept on the side of the start's, so tau
// stays continuous (two_segment_middle_tip() takes any angle below 2 pi).
bool chart_point(const Enumeration& e, const ChartFrame& f, const Vec3& u, ChartPoint* c) {
  Vec3 p_tip1 = f.p0 + f.scale_m * (u(0) * f.t1 + u(1) * f.t2);
  if (e.chart.kind != FamilyChart::Kind::kPlane)
    p_tip1 = e.chart.center + e.chart.radius * (p_tip1 - e.chart.center).normalized();
  c->u = u;
  c->p_tip1 = p_tip1;
  if (!circle_axis(p_tip1, e.chart.q_goal, &c->ax)) return false;
  if (c->ax.angle > 0.5 * M_PI && c->ax.s.dot(f.s_ref) < 0.0) {
    c->ax.s = -c->ax.s;
    c->ax.angle = 2.0 * M_PI - c->ax.angle;
    c->ax.omega = c->ax.angle * c->ax.s;
  }
  return chart_member(e, f, c);
}

// two_segment_middle_tip() inverted: the tau that puts tip 2 at p_tip2 on
// the circle of tip 1 (axis ax) and the goal. There e_1 = Rot(s, -tau
// angle / 2) Delta^ and tip 2 = tip 1 + c_1 e_1, c_1 of either sign: the
// angle from Delta^ to tip 2 is taken mod pi (tau + 2 pi / angle is the same
// point).
double tau_of_tip2(const Vec3& p_tip1, const RotationAxis& ax, const Frame& goal, const Vec3& p_tip2) {
  const Vec3 delta = goal.p - p_tip1, m = p_tip2 - p_tip1;
  const double len = delta.norm();
  const Vec3 d = delta / len;
  if (!(ax.angle > tuning::kSameOrientation_rad)) return 1.0 - m.dot(d) / len;  // the line: c_1 = (1 - tau) |Delta|
  double psi = std::atan2(ax.s.dot(d.cross(m)), d.dot(m));
  if (psi > 0.5 * M_PI) psi -= M_PI;
  if (psi <= -0.5 * M_PI) psi += M_PI;
  return -2.0 * psi / ax.angle;
}

// The chart around member x: its tips 1 and 2 (Eq. (8)), tau from tip 2,
// the tangents of tip 1's surface there.
bool chart_around(const Enumeration& e, const Vec9& x, ChartFrame* f) {
  const Frame f1 = segment_transform(BendingCoords{x.segment<2>(0), x(2)});
  const Frame f2 = segment_transform(BendingCoords{x.segment<2>(3), x(5)});
  const bool plane = e.chart.kind == FamilyChart::Kind::kPlane;
  const Vec3 n = plane ? e.chart.axis : Vec3((f1.p - e.chart.center).normalized());
  f->p0 = plane ? f1.p : Vec3(e.chart.center + e.chart.radius * n);
  f->t1 = n.unitOrthogonal();
  f->t2 = n.cross(f->t1);
  f->scale_m = e.p.seg[0].length_nominal;
  RotationAxis ax;
  if (!circle_axis(f->p0, e.chart.q_goal, &ax)) return false;
  f->tau0 = tau_of_tip2(f->p0, ax, e.goal, f1.p + f1.R * f2.p);
  f->s_ref = ax.s;
  return std::isfinite(f->tau0);
}

// The Jacobian of F at c by forward differences of kChartDifference.
// (The tau column keeps c's tip 1 and circle axis: tip 2 alone moves.)
bool chart_jacobian(const Enumeration& e, const ChartFrame& f, const ChartPoint& c, Mat3* J) {
  ChartPoint t;
  for (int d = 0; d < 2; ++d) {
    if (!chart_point(e, f, c.u + tuning::kChartDifference * Vec3::Unit(d), &t)) return false;
    J->col(d) = (t.F - c.F) / tuning::kChartDifference;
  }
  t = c;
  t.u = c.u + tuning::kChartDifference * Vec3::Unit(2);
  if (!chart_member(e, f, &t)) return false;
  J->col(2) = (t.F - c.F) / tuning::kChartDifference;
  return true;
}

// Trial step du from c (capped at kChartStep chart units): taken, with
// Broyden's update of J (J du = the change of F), when it lowers |F|.
bool chart_try(const Enumeration& e, const ChartFrame& f, Vec3 du, ChartPoint* c, Mat3* J) {
  const double len = du.norm();
  if (!(len > 0.0) || !std::isfinite(len)) return false;
  if (len > tuning::kChartStep) du *= tuning::kChartStep / len;
  ChartPoint t;
  if (!chart_point(e, f, c->u + du, &t) || !(t.F.norm() < c->F.norm())) return false;
  *J += (t.F - c->F - *J * du) * du.transpose() / du.squaredNorm();
  *c = t;
  return true;
}

// J x = b by the adjugate (the rows of J^-1 det J are cross products of J's
// columns), or false when |det J| is below kChartSingular of Hadamard's
// bound (the product of the columns' norms): a fold of the lengths.
bool solve3(const Mat3& J, const Vec3& b, Vec3* x) {
  const Vec3 r0 = J.col(1).cross(J.col(2)), r1 = J.col(2).cross(J.col(0)), r2 = J.col(0).cross(J.col(1));
  const double det = J.col(0).dot(r0);
  if (!(std::abs(det) > tuning::kChartSingular * J.col(0).norm() * J.col(1).norm() * J.col(2).norm())) return false;
  *x = Vec3(r0.dot(b), r1.dot(b), r2.dot(b)) / det;
  return true;
}

// One quasi-Newton step from c with Jacobian J: the Newton step, halved
// until |F| falls. False when J is singular or no trial lowers |F| (a seed
// at a fold of the lengths or past the chart's reach).
bool chart_step(const Enumeration& e, const ChartFrame& f, ChartPoint* c, Mat3* J) {
  Vec3 du;
  if (!solve3(*J, -c->F, &du)) return false;
  for (int k = 0; k < tuning::kChartHalvings; ++k, du *= 0.5)
    if (chart_try(e, f, du, c, J)) return true;
  return false;
}

// The root at chart point c (converged): its lengths put on the fixed ones,
// FK-checked.
bool chart_root(const Enumeration& e, const ChartPoint& c, Vec9* root) {
  *root = c.x;
  if (e.corner) return root->allFinite();  // a seed of the pinned walk, which puts it on its limits
  for (int i = 0; i < kNumSegments; ++i) (*root)(3 * i + 2) = e.p.seg[i].length_min;
  Evaluation ev;
  evaluate(*root, e.goal, &ev, false);
  return exact_within(ev.position_error, ev.orientation_error);
}

// How a chart run ended: at a new exact root, near a root found before (it
// would converge to that one), or without a root.
enum class ChartEnd : std::uint8_t { kRoot, kKnown, kFailed };

// The SQP's rule for the enumeration's runs (sqp_solve's `known`): within
// kSameRoot trust-region units of a root found before.
bool near_known_root(const Enumeration& e, const KnownAnswers& known, const Vec9& x) {
  for (int k = 0; k < known.count; ++k)
    if (trust_units(e.relaxed, x - known.x[k]) <= known.radius) return true;
  return false;
}

// Newton from x_seed (a family member, or any configuration: its tips 1 and
// 2 place the chart) in the chart; kRoot with an exact root. The Jacobian is
// taken by differences at the start, updated by Broyden's rule, and taken
// again when a step fails or makes slow progress (kChartSlow). A run that
// comes near a known root stops (kKnown): 72 % of the converged runs of
// bench_solver's far jumps ended at a root found before. kFailed where the
// target has no tip surface (its chart is (theta_1, phi_1)), the chart is
// singular, the run does not converge within kChartIterations, or the
// iteration budget ends (newton_from() decides what runs then).
ChartEnd chart_newton(const Enumeration& e, const Vec9& x_seed, const KnownAnswers& known, int* iterations,
                      Vec9* root) {
  if (e.chart.kind == FamilyChart::Kind::kThetaPhi) return ChartEnd::kFailed;
  ChartFrame f;
  ChartPoint c;
  Mat3 J;
  if (!chart_around(e, x_seed, &f) || !chart_point(e, f, Vec3::Zero(), &c) || !chart_jacobian(e, f, c, &J))
    return ChartEnd::kFailed;
  bool fresh = true;  // J was just taken by differences
  for (int it = 0; it < tuning::kChartIterations; ++it) {
    if (c.F.cwiseAbs().maxCoeff() <= tuning::kChartLengthTolerance)
      return chart_root(e, c, root) ? ChartEnd::kRoot : ChartEnd::kFailed;
    if (it > 0 && near_known_root(e, known, c.x)) return ChartEnd::kKnown;
    if (e.cap(1, iterations) <= 0 || past_deadline(e.deadline_ns)) return ChartEnd::kFailed;
    ++*iterations;
    const double before = c.F.norm();
    const bool stepped = chart_step(e, f, &c, &J);
    if (!stepped && fresh) return ChartEnd::kFailed;
    fresh = !stepped || c.F.norm() > tuning::kChartSlow * before;  // Broyden's J has drifted: take it again
    if (fresh && !chart_jacobian(e, f, c, &J)) return ChartEnd::kFailed;
  }
  return ChartEnd::kFailed;
}

// Newton with the lengths fixed from x0, its root added to roots. Every
// seed runs chart_newton() first (91 % of the chart runs of bench_solver's
// far jumps converge, at a fraction of the SQP's cost). Where it fails, the
// SQP. The previous configuration runs Newton at once (its nearest root is
// often the answer). A member seed is walked first, and only where
// e.walk_failed_members: its lengths miss the fixed ones, so the walk goes
// along the exact family (lengths free, within a wide box) towards its
// point nearest the fixed lengths, a far larger basin than clamping the
// lengths at once; it need not arrive, only come near enough for Newton
// (tuning::kWalkIterations). A member's chart run fails at a fold of the
// lengths (a near-singular Jacobian, |F| 0.07-0.7 per nominal length): in
// bench_solver's 200 far jumps the walks from such seeds found 3 roots in
// 82 runs, at 18 % of the solve's instructions, and without them no
// answer of 3 600 held-out far jumps was costlier (docs/benchmarks.md,
// twelfth session). False when the deadline or the iteration cap stopped
// it.
bool newton_from(const Enumeration& e, const Vec9& x_seed, bool is_member, int* iterations, Roots* roots) {
  if (past_deadline(e.deadline_ns) || e.cap(1, iterations) <= 0) return false;
  // A run that comes within kSameRoot of a root found before stops: more
  // than half the seeds lead to one (docs/benchmarks.md, eighth session);
  // solve_all (Seeds::kEveryRoot) runs every seed whole.
  const KnownAnswers known{roots->x.data(), e.seeds_for == Seeds::kAnswer ? roots->count : 0, tuning::kSameRoot};
  ++roots->tried;
  Vec9 x0 = x_seed;
  Vec9 x_root;
  switch (chart_newton(e, x_seed, known, iterations, &x_root)) {
    case ChartEnd::kRoot:
      add_root(e.p, e.goal, x_root, roots);
      return true;
    case ChartEnd::kKnown:
      return true;
    case ChartEnd::kFailed:
      break;
  }
  if (past_deadline(e.deadline_ns) || e.cap(1, iterations) <= 0) return false;
  if (is_member && !e.walk_failed_members) return true;
  if (is_member) {
    Vec9 x_fixed = x0;
    for (int i = 0; i < kNumSegments; ++i) x_fixed(3 * i + 2) = e.p.seg[i].length_min;
    const Attempt walk = sqp_solve(e.walker, x_fixed, x0, e.goal, Pull::kFromStart,
                                   e.cap(tuning::kWalkIterations, iterations), e.deadline_ns, Run::kSearch, known);
    *iterations += walk.iterations;
    if (walk.arrived) return true;
    if (walk.ev.position_error <= tuning::kSeedResidual) x0 = walk.x;
    if (e.cap(1, iterations) <= 0) return false;
  }
  // Newton after a walk may start far from its root; from previous (or a
  // failed warm start's end) one warm start's worth: 60 there changed no
  // answer of 1 200 far jumps and ran the slowest of bench_solver's to it.
  const int newton_iterations = is_member ? 2 * e.p.max_iterations : e.p.max_iterations;
  const Attempt a = sqp_solve(e.relaxed, e.x_prev, x0, e.goal, Pull::kOnceFeasible,
                              e.cap(newton_iterations, iterations), e.deadline_ns, Run::kSearch, known);
  *iterations += a.iterations;
  if (!a.arrived && exact_within(a.ev.position_error, a.ev.orientation_error)) add_root(e.p, e.goal, a.x, roots);
  return true;
}

}  // namespace

void enumerate_inextensible(const Problem& p, const RootProblems& rp, const Vec9& x_prev, const Frame& goal,
                            int first, int n_samples, int n_seeds, std::int64_t deadline_ns, int max_iterations_total,
                            Roots* roots, int* iterations, Seeds seeds_for, const Vec9* x_start) noexcept {
  Enumeration e{p, x_prev, goal, deadline_ns, max_iterations_total, seeds_for, true,
                rp.relaxed, rp.walker, rp.sampler, make_chart(p, goal)};
  // The first pass of a solve drops a member seed that fails in the chart
  // (newton_from); later passes (no root within the limits yet), solve_all
  // and targets without a tip surface (no chart runs) walk it.
  e.walk_failed_members = seeds_for == Seeds::kEveryRoot || first > 0 || e.chart.kind == FamilyChart::Kind::kThetaPhi;
  // Seeds: the members whose lengths are nearest the fixed ones. Isolated
  // roots lie anywhere on the tip circles: tip 2 is sampled on the whole
  // circle (the arc window alone missed 5 % of reachable far targets).
  SeedSet seeds;
  seeds.cap = std::clamp(n_seeds, 1, SeedSet::kSize);
  roots->complete = for_each_member(e.sampler, goal, first, n_samples, TipTwo::kCircle, deadline_ns, [&](const Vec9& x, int, const Vec3&) {
    roots->seen += offer_checked(&seeds, x, seed_miss(p, x, seeds_for), goal);
  });
  // The previous configuration first (the nearest root), unless a later
  // pass ran it already or the caller knows that root (roots given). It
  // runs before the seeds' runs, whatever they find: run only when they
  // found no root within the limits, it lost the least-change answer to the
  // straight home pose of an inextensible robot in 70 of 200 far jumps more
  // (docs/benchmarks.md, tenth session).
  if (first == 0 && roots->count == 0 && !newton_from(e, x_start ? *x_start : x_prev, false, iterations, roots)) {
    roots->complete = false;
    return;
  }
  for (int k = 0; k < std::min(seeds.count, n_seeds); ++k) {
    if (!newton_from(e, seeds.x[k], true, iterations, roots)) {
      roots->complete = false;
      return;
    }
  }
}

namespace {

// The three equations of a corner seed x: the robot's fixed lengths (their
// length_min), then the other limits by their excess at x, largest first
// (the ones it violates most, then the ones it is nearest).
std::array<int, kNumSegments> corner_equations(const Problem& p, const Vec9& x) {
  std::array<int, kNumSegments> eq{};
  int n = 0;
  for (int i = 0; i < kNumSegments; ++i)
    if (p.fixed_length[i]) eq[n++] = 3 * i;
  while (n < kNumSegments) {
    int pick = -1;
    double top = -INFINITY;
    p.limits.for_each([&](const auto& l, int k) {
      const bool fixed_max = k < LimitList::kRowsFrom && k % 3 == 1 && p.fixed_length[k / 3];  // its length_min's twin
      if (fixed_max || std::find(eq.begin(), eq.begin() + n, k) != eq.begin() + n) return;
      const double g = l.scaled(x);
      if (g > top) top = g, pick = k;
    });
    if (pick < 0) break;
    eq[n++] = pick;
  }
  return eq;
}

}  // namespace

void corner_newton(const Problem& p, const Frame& goal, std::int64_t deadline_ns, Best<tuning::kPinnedSeeds>* seeds) noexcept {
  const FamilyChart chart = make_chart(p, goal);
  Best<tuning::kPinnedSeeds> moved;
  for (int k = 0; k < seeds->count; ++k) {
    Vec9 x = seeds->x[k];
    if (seeds->score[k] > 0.0 && !past_deadline(deadline_ns)) {
      const std::array<int, kNumSegments> eq = corner_equations(p, x);
      Enumeration e{p, x, goal, deadline_ns, tuning::kChartIterations, Seeds::kAnswer, false, p, p, p, chart};
      e.corner = &eq;
      int iterations = 0;
      Vec9 end;
      if (chart_newton(e, x, KnownAnswers{}, &iterations, &end) == ChartEnd::kRoot) x = end;
    }
    moved.offer(x, violation(p, x));
  }
  *seeds = moved;
}

}  // namespace pcc::detail
