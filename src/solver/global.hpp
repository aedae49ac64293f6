// The solver's global stage (internal).
#pragma once

#include "solver_internal.hpp"

namespace pcc::detail {

/// What a family search saw: the best exact members within limits (by J),
/// the nearest ones outside (by violation), and the limit the nearest
/// outside member violates most.
struct FamilyCandidates {
  Best<tuning::kPolishCandidates> in_limits;
  Best<tuning::kPolishInfeasible + tuning::kPolishInfeasibleMore> outside;
  LimitRef blocking{};
  int seen = 0;          // exact members evaluated
  bool complete = true;  // false: the deadline cut the sample set short
};

/// The least-violation member of each (theta_1, phi_1) cell
/// (kRefineCells^2 of them) over members [from, to) of the sample set with
/// tip 2 on TipTwo::kArcAndCircle, the first of equal ones kept: what
/// refine_nearest_members() scans. The dense family pass records them as it
/// goes, so that the scan of the same 4 096 members is not run twice (it was
/// a third of a refusal's time).
struct NearestCells {
  static constexpr int kCells = tuning::kRefineCells * tuning::kRefineCells;
  int from = 0, to = 0;  // the members recorded; none while to <= from
  Vec3 h[kCells];
  Vec9 x[kCells];
  double v[kCells];
  /// Starts recording members [first, last).
  void reset(int first, int last) noexcept;
  /// Member x at sample coordinates h, violation v (INFINITY: no member).
  void record(const Vec3& h_s, const Vec9& x_s, double v_s) noexcept;
};

/// Where the family samples tip 2 on its tip circle (Eq. (42)).
enum class TipTwo : std::uint8_t {
  kArc,            // the chord-scaled window around the arc between frame 1 and the goal
  kArcAndCircle,   // half the samples there, half on the whole circle within reach
  kCircle,         // the whole circle within reach
};

/// Samples members [first, first + n_samples) of the exact family's
/// low-discrepancy set (see global.cpp). cells (tip2 kArcAndCircle only):
/// also records the members below kRefineSamples for refine_nearest_members().
void global_family_search(const Problem& p, const Vec9& x_prev, const Frame& goal, int first, int n_samples,
                          TipTwo tip2, std::int64_t deadline_ns, FamilyCandidates* out,
                          NearestCells* cells = nullptr) noexcept;

using SeedSet = Best<tuning::kInextensibleSeedsAll>;

/// The distinct exact roots of an all-inextensible robot found from the
/// previous configuration and the n_seeds nearest family members.
struct Roots {
  int count = 0;
  std::array<Vec9, kMaxInextensibleSolutions> x{};
  std::array<bool, kMaxInextensibleSolutions> within_limits{};
  int seen = 0;   // exact family members evaluated
  int tried = 0;  // seeds run (the previous configuration and the members)
  bool complete = true;
  bool any_within_limits() const {
    for (int k = 0; k < count; ++k)
      if (within_limits[k]) return true;
    return false;
  }
};
/// Samples members [first, first + n_samples); roots are added to those
/// already in `roots` (first > 0: a later pass; or, at first = 0, the root
/// nearest previous, found by the caller: either skips the Newton run from
/// the previous configuration). x_start: where that run starts (null:
/// previous itself; the solver passes a failed warm start's end).
/// iterations: added to; the runs stop (roots->complete = false) when it
/// reaches max_iterations_total.
/// Seeds::kAnswer ranks the seeds also by how far beyond theta_max they are
/// (solve: the few seeds should find roots that can answer); kEveryRoot by
/// their lengths alone (solve_all: roots beyond the limits count too).
enum class Seeds : std::uint8_t { kAnswer, kEveryRoot };
/// The problems the enumeration's runs solve, derived from the solver's once
/// (the Solver's constructor; three of them are 17 KB, which each solve
/// used to zero and copy): root finding with theta_max relaxed, the walker
/// with free lengths, the sampler (global.cpp).
struct RootProblems {
  Problem relaxed, walker, sampler;
};
RootProblems derive_root_problems(const Problem& p);
void enumerate_inextensible(const Problem& p, const RootProblems& rp, const Vec9& x_prev, const Frame& goal,
                            int first, int n_samples, int n_seeds, std::int64_t deadline_ns, int max_iterations_total,
                            Roots* roots, int* iterations, Seeds seeds_for = Seeds::kAnswer,
                            const Vec9* x_start = nullptr) noexcept;

/// The pinned walk: from x0 projected onto the segment limits, every limit
/// it is then on held (a segment on theta_max turns along it, a length on a
/// bound stays there) and every one a step crosses added, the pose equations
/// solved in the least-squares sense in the remaining unknowns
/// (Levenberg-Marquardt; see corner.cpp). For corners of the limits where
/// more limits are active than the SQP's active set can hold. The result is
/// `feasible` when exact and within every limit; cost is J from x_anchor.
Attempt pinned_walk(const Problem& p, const Vec9& x_anchor, const Vec9& x0, const Frame& goal, int max_iterations,
                    std::int64_t deadline_ns) noexcept;

/// The family's slice with segment 1 on theta_max (Eqs. (43)-(46) at
/// theta_1 = theta_max, phi_1 and tau sampled: a 2-D set, n_samples members):
/// the members nearest the limits (least violation) kept in `nearest`, seeds
/// for the pinned walk. For corners with segment 1 and another on theta_max
/// and the lengths on their bounds, which no member of the 3-D set comes near.
void theta_max_slice(const Problem& p, const Frame& goal, int n_samples, std::int64_t deadline_ns,
                     Best<tuning::kPinnedSeeds>* nearest) noexcept;

/// Of samples [0, n_samples), the member nearest the limits in each of
/// kRefineCells^2 cells of (theta_1, phi_1), each moved by a compass search
/// in the sample coordinates toward less violation; those that arrive within
/// every limit (exact, checked) are kept in `found`, the others' end points
/// nearest the limits in `nearest` (seeds for the pinned walk). For
/// in-limit regions of the family thinner than the samples' spacing (two
/// near-half-turns closing a loop: a band 0.04 rad wide in theta_1, phi_1).
/// known: the cells of members a family pass already scanned (or null).
void refine_nearest_members(const Problem& p, const Frame& goal, int n_samples, std::int64_t deadline_ns,
                            const NearestCells* known, Best<tuning::kPinnedSeeds>* found,
                            Best<tuning::kPinnedSeeds>* nearest) noexcept;

/// Each seed outside the limits moved onto its corner: Newton in the
/// family's chart (as for the inextensible roots) on three of its limits met
/// as equalities (the robot's fixed lengths, then the limits it violates
/// most, then those it is nearest), kept where it converges, rescored by
/// its violation. For in-limit points of the family that are corners of
/// three limits (a segment on theta_max and two lengths on their bounds),
/// where the compass search stops short and the pinned walk from there
/// does not arrive.
void corner_newton(const Problem& p, const Frame& goal, std::int64_t deadline_ns,
                   Best<tuning::kPinnedSeeds>* seeds) noexcept;

/// Every segment on theta_max: the exact configurations of that corner that
/// are within every limit (lowest J from x_anchor kept in `out`), by a scan
/// of the two orientation equations in (phi_1, phi_3), Newton on them, and
/// the lengths from the position, which is linear in them (corner.cpp).
/// Returns how many were found. Near three half-turns the SQP and the pinned
/// walk see this corner through two rows ~(pi - theta_max) small and crawl.
int corner_all_theta_max(const Problem& p, const Vec9& x_anchor, const Frame& goal, Best<tuning::kCornerRoots>* out,
                         std::int64_t deadline_ns) noexcept;

/// Two segments on theta_max, the third free: points of the orientation's
/// solution curves in the two directions (scanned on kCornerGrid rows and
/// bisected), their lengths from the position, the ones nearest the limits
/// (and, where a length is fixed, the position) kept in `nearest`: seeds for
/// the pinned walk (corner.cpp). For corners of two half-turns and the
/// lengths on their bounds.
void corner_two_on_theta_max(const Problem& p, const Frame& goal, Best<tuning::kPinnedSeeds>* nearest,
                             std::int64_t deadline_ns) noexcept;

}  // namespace pcc::detail
