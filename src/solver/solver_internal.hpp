// Internals of the solver shared by its phases (not installed).
#pragma once

#include <pcc/jacobian.hpp>
#include <pcc/solver.hpp>

#include "limits.hpp"

#include <array>
#include <cmath>
#include <cstdint>

namespace pcc::detail {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat69 = Jacobian69;

// ---- tuning: every number the solver's behaviour depends on ----------------
namespace tuning {
constexpr double kAcceptPosition_m = 1e-9;      // the project's exactness bar
constexpr double kAcceptOrientation_rad = 1e-9;
// The trust region per SQP iteration: a far jump's walk along the solution
// set takes whole steps of it once kRestoreFrom lets them be restored
// (docs/benchmarks.md, 2026-12-17: 0.4 / 1e-2 took half steps).
constexpr double kMaxStepBending_rad = 0.8;
constexpr double kMaxStepLengthRel = 0.8;       // of length_nominal
// The root finders' trust region (the inextensible enumeration's walks and
// Newton runs, the pinned walk) and their restoration bar, kRestoreFromShort
// on every trial: which root a seed reaches depends on both, and their seeds
// were chosen at these (with the SQP's 0.8 / 1e-1 an inextensible target of
// the study's short_curl robot lost its only root within the limits).
constexpr double kRootStepBending_rad = 0.4;
constexpr double kRootStepLengthRel = 0.4;      // of length_nominal
constexpr double kConvergedStep = 1e-7;         // a feasible iterate whose next step is below this (trust-region
                                                // units) is taken as the KKT point: the step is O(distance)
constexpr int kActiveSetPasses = 8;             // add/release rounds per iteration
constexpr int kMaxRows = 9;                     // 6 pose rows + at most 3 active general limits
constexpr int kPullTrials = 6;                  // alpha = 1, then at most half the last, on the pull
constexpr int kDampedTrials = 3;                // then feasibility-only steps, damping x100 each
// The secant step: W ignores the constraints' curvature, so near a minimum
// of a far jump (large multipliers) the pull can converge linearly, each
// step rho times the last (0.84: a polish crept for its 60 iterations), or
// overshoot (rho < -1: it oscillates outward). A pull step from a feasible
// point along the last one (same active set, |W-metric cosine| above
// kSecantCosine) with |rho| at least kSecantRhoMin (faster runs need
// nothing) and rho within [kSecantRhoLow, kSecantRhoHigh] (beyond, the
// factor is a noise estimate) is also tried scaled by 1 / (1 - rho), the
// Newton step along that direction, and taken when it stays within every
// limit and lowers the merit J + mu res below the plain step's.
constexpr double kSecantCosine = 0.999;
constexpr double kSecantRhoMin = 0.5;
constexpr double kSecantRhoLow = -20.0;   // factor >= 1/21
constexpr double kSecantRhoHigh = 0.98;   // factor <= 50
constexpr double kSecantMeritWeight = 4.0;  // mu = this x |lambda| of the pose rows: twice J's multipliers
                                            // (J has no 1/2, so they are 2 lambda), an exact penalty
// A pull step on the solution set along the last one (W-metric cosine
// above kHeadingCosine, ratio rho in (0, kSecantRhoHigh]) predicts where
// the run ends: its steps summed, 1 / (1 - rho) times this one. A run whose
// end so predicted is within kDescendingInto of a known minimum with J no
// lower stops there (`arrived`): polishes crept into the best answer's
// basin for their whole cap (docs/benchmarks.md, seventeenth session).
// 0.999 (the secant step's) saved 144 k instructions of the slowest such
// far jump, 0.99 186 k.
constexpr double kHeadingCosine = 0.99;
constexpr double kRestoreFrom = 1e-1;           // the full step of a pull this close (scaled residual) is restored,
constexpr double kRestoreFromShort = 1e-2;      // a shorter trial this close: a run that is not converging (an
                                                // unreachable target's warm start) restores at most once more per
                                                // iteration than with 1e-2 alone (the tick's worst case)
// A pull trial from the solution set that is too far off it to restore is
// followed by one at this share of the alpha where the trial's residual,
// growing as alpha^2, would meet kRestoreFromShort (when nearer than half):
// a far jump's walk along the set took three failed trials and 1/8 steps
// (docs/benchmarks.md, sixteenth session).
constexpr double kCurvatureTrial = 0.9;
constexpr int kRestoreSteps = 4;                // ... by at most this many Newton steps
constexpr double kRegularisation = 1e-14;       // relative to trace: keeps the straight pose's rank-5 A solvable
constexpr double kRegularisationFallback = 1e-8;
// The one definition of a KKT point (is_kkt_point below): stationary to
// kStationarityTolerance and every active multiplier above
// -kMultiplierTolerance. The active set releases a limit by the same bar, so
// a run that stops on its KKT test and certify() agree.
constexpr double kMultiplierTolerance = 1e-9;   // a multiplier above -this counts as signed right [J units]
constexpr double kActiveTolerance = 1e-10;      // a limit within this is active [m, rad]
constexpr double kStationarityTolerance = 1e-6; // relative, for the KKT certificate
// The global stage runs when the warm start fails, or when its answer costs
// more than this (a jump, not a tracking step: a 1 kHz step costs ~1e-4).
constexpr double kFarJumpCost = 0.02;
// A target this far from previous's pose (of the reach, and in orientation)
// skips the warm start of an all-inextensible robot (solver.cpp's
// warm_start_first: its enumeration's run from previous is the same search).
constexpr double kFarTargetReach = 0.1;
constexpr double kFarTarget_rad = 0.3;
// The first-order predictor is used when the step before previous cost at
// most this (a 1 kHz step costs ~1e-5..1e-4; beyond this it was a jump, and
// extrapolating it would overshoot).
constexpr double kPredictorCost = 1e-2;
// A run from the prediction that converges to an answer costing more than
// this times the step before previous is checked by a run from previous as
// well (the better answer kept): near a bifurcation (a bend through zero on
// an inextensible robot) the prediction can lie in another root's basin, and
// every root is a KKT point. A smooth stream's consecutive steps cost about
// the same (the square of the speed ratio).
constexpr double kPredictorStepRatio = 4.0;
// The anytime search under SolverOptions::time_budget_ns stops this long (at
// most a tenth of the budget) before the budget ends [ns]: the work in flight
// (one SQP iteration's line search) and the final certificate and FK check
// fit in it (the overruns it absorbs: docs/benchmarks.md).
constexpr std::int64_t kBudgetReserve_ns = 50000;
constexpr int kFamilySamplesAll = 4096;         // solve_all's denser set
constexpr double kTauLow = -0.25, kTauHigh = 1.25;  // tip-2 position on its circle (chord-scaled)
constexpr int kDenserPass = 4;                  // no in-limit root after the first pass: continue to 4x as many
// No converged in-limit answer after the family's first pass: the sample set
// continued to 8 x family_samples (256, the extent it had with 64 first).
constexpr int kFamilyDenserPass = 8;
// The inextensible enumeration draws its seeds from twice the family's first
// pass: its roots are isolated points that a seed must come near, where every
// family member is an exact answer that a polish only moves (32 samples: the
// same least-change answers on 1 600 held-out far jumps as 64; the roots
// lost 7 of 200 least-change answers at 32, docs/benchmarks.md).
constexpr int kRootSampleFactor = 2;
constexpr int kPolishCandidates = 4;            // best exact in-limit members polished by the SQP
constexpr int kPolishInfeasible = 2;            // least-violation members polished when none is in limits
// ... and, after the search and while the budget lasts, this many more
// whenever the in-limit members do not fill their kPolishCandidates slots:
// where under 1 % of the family is within the limits (far jumps of the
// default robot) the least-change branch is often reached only from outside
// (what they buy and cost: docs/benchmarks.md).
constexpr int kPolishInfeasibleMore = 6;
// A candidate of the global stage (after its first) whose J is above this
// times the best answer's, plus kPolishCostFloor, is not polished: on 200 far
// jumps none of the 514 such polishes (without the floor) lowered J, and they
// were about 40 % of the polish iterations; 1.5 made 7 of 2 400 held-out
// answers costlier (docs/benchmarks.md) ...
constexpr double kPolishCostRatio = 2.0;
// ... and below the family samples' resolution a member's J says little about
// where its polish ends: 64 members of the 3-D set are about a quarter of each
// parameter's range apart (0.8 rad in theta_1, J ~ 0.6). Without it a step of
// a tracking test along limit corners lost its least-change answer (J 0.0052
// for 0.0024: a member at J > 0.01 led to it).
constexpr double kPolishCostFloor = 1.0;
constexpr int kInextensibleSeeds = 6;           // roots tried per solve (all-inextensible robots)
// Iterations of the walk along the family that brings a seed's lengths near
// the fixed ones before Newton: Newton needs only a nearby start
// (docs/benchmarks.md: 30 made the walks half of all iterations).
constexpr int kWalkIterations = 10;
constexpr int kInextensibleSeedsAll = 160;
// The share of max_total_iterations that the first two root passes leave to
// the fallbacks after them (root_passes): on half_turns.yaml at a cap of 800
// (then shipped), passes that took all of it left none for corners the
// fallbacks find in 7-150 (1/8: 597 -> 161 search_stopped of 2 M, 3 found
// before now stopped; 1/4: 120 and 6; docs/benchmarks.md).
constexpr double kFallbackShare = 0.125;
// Newton in the family's chart (chart_newton, inextensible robots). A run
// has converged when every length is within kChartLengthTolerance of its
// fixed one (per nominal length: 1e-11 m on a 0.1 m segment, and the FK
// check decides); it fails after kChartIterations (the SQP from the same
// seed runs then: 20 left 33 of 3 636 runs there, 30 gained nothing). Its
// Jacobian is taken by differences of kChartDifference and again after a
// step that leaves |F| above kChartSlow of what it was. A Newton step is
// capped at kChartStep chart units (nominal lengths of tip 1's move, and
// tau; 0.25 and 0.5 cost 9 % and 5 % more instructions, and beyond 2 it no
// longer binds) and halved kChartHalvings times at most
// (docs/benchmarks.md, tenth session). A Jacobian whose determinant is below
// kChartSingular of Hadamard's bound is singular (rounding: a few ulps of
// the columns' product).
constexpr double kChartLengthTolerance = 1e-10;
constexpr double kChartSingular = 1e-14;
constexpr int kChartIterations = 20;
constexpr double kChartDifference = 1e-7;
constexpr double kChartSlow = 0.5;
constexpr double kChartStep = 2.0;
constexpr int kChartHalvings = 8;
// A search run whose iterate comes this close (trust-region units, max-norm)
// to the answer a run before it converged to stops: it is in that answer's
// basin and would only reach it again, with the full tail of a linearly
// converging walk (most far-jump polishes end at the warm start's answer).
constexpr double kSameAnswer = 2e-2;
// An enumeration run (inextensible robots) this close to a root found before
// stops: 0.8 mrad at kRootStepBending_rad (two distinct roots near a fold
// were 0.012 apart; solve_all, which lists every root, does not stop).
constexpr double kSameRoot = 2e-3;
// A candidate this close to a converged minimum (trust-region units,
// max-norm: 2.4 rad of bending, 2.4 nominal lengths) with J no lower is not
// polished: its walk would end there. 3 600 far jumps: 21 % fewer
// iterations than at 1.5, one answer 0.4 % costlier (two minima 0.26 apart),
// the same least-change share against the fine search (docs/benchmarks.md).
constexpr double kSameBasin = 3.0;
// A polish whose iterate on the solution set comes this close to the
// converged best answer with J no lower stops: it is walking down into that
// answer. Not kSameBasin: a walk passed 1.1 units from one minimum with J
// higher and ended at another 0.26 from it with J lower (docs/benchmarks.md).
constexpr double kDescendingInto = 0.2;
// The converged minima a solve remembers for its later polishes to arrive
// at (the best answer and up to 7 costlier ones: in one far jump three
// polishes walked to the same costlier minimum).
constexpr int kKnownMinima = 8;
// A run off the solution set whose scaled residual falls by less than
// 1 - kStalledRatio per iteration for kStalledIterations in a row, still
// above kStalledFloor, stops once a converged answer is known: it is
// converging to a point outside (a walk in from outside ran 47 iterations to
// a residual of 0.35); of 3 300 traced polishes none so cut ended on the
// solution set (docs/benchmarks.md). Without an answer it goes on: the
// corner slivers are reached by such walks. A warm start so stalled stops
// too (the global stage follows it): the slowest extensible far jumps ran
// it 30 iterations to a residual of 0.29 m (eleventh session).
constexpr double kStalledRatio = 0.95;
constexpr int kStalledIterations = 3;
constexpr double kStalledFloor = 1e-3;
// A run off the solution set, a converged answer known, whose residual
// would still be above kOutrunBar (where the full step's restoration takes
// over) after its remaining iterations at its last rate, judged once it has
// been off the set for more than kOutrunAfter iterations, stops: walks in
// from outside crawling at a corner (zero-length QP steps, damped steps at
// 0.8-0.98 a step) ran to their cap. The slowest extensible far jump of
// bench_solver lost 20 % of its instructions, and no answer of 2 400 far
// jumps changed (docs/benchmarks.md, seventeenth session).
constexpr double kOutrunBar = kRestoreFrom;
constexpr int kOutrunAfter = 2;
constexpr double kStraightSnap_rad = 1e-3;      // a root's segment bent below this is tried straight (global.cpp add_root)
constexpr double kSameSolution = 1e-6;          // two roots closer than this (max-norm of x) are one
constexpr double kRootOnLimit = 1e-9;           // a root beyond a limit by at most this (scaled) is on it: Newton's
                                                // rounding; projected onto the limit and checked exact again
constexpr double kSeedResidual = 1e-6;          // a closed-form member is usable as a seed below this [m, rad]
// ---- the bars inside an SQP run (scaled residual: |p error| / reach + |angle|) ----
constexpr double kFloorShare = 0.5;             // converged below this share of the convergence tolerances
constexpr double kFeasibleShare = 0.1;          // "on the solution set" below this share of the acceptance bar,
                                                // so an answer from there passes it with room to spare
constexpr double kResidualDecrease = 0.9;       // a trial from off the solution set must cut the residual to this
                                                // share (a sufficient decrease, not any decrease)
constexpr double kDeferredResidual = 10.0;      // a warm start defers its last FK only below this times
                                                // kConvergedStep: a residual of the step's order, not a blocked pose
constexpr double kTinyFullStep = 1e-3;          // a full step below this times kConvergedStep from an exact point:
                                                // converged (the next one is of its square)
constexpr double kFeasibleDescent = 1e-12;      // a restored trial must lower J by this share: no descent on rounding
constexpr double kWithinLimits = 1e-12;         // a violation (scaled to each limit's size) below this is none:
                                                // the rounding of a point projected onto the limits
constexpr double kCrossingNoise = 1e-15;        // a limit crossed by less than this is not added (rounding)
constexpr double kThetaTangentFrom = 0.5;       // theta_max rows are re-linearised only where |b| is above this
                                                // share of theta_max: below it the direction is poorly defined
constexpr double kOnThetaMax = 1e-12;           // |b| within this share of theta_max is on it (use its tangent)
constexpr double kOutsideTieBreak = 1e-6;       // J's weight against the violation when ranking members outside
// ---- the pinned walk (corner.cpp): Levenberg-Marquardt on the pose alone ----
constexpr double kPinnedDamping = 1e-3;         // Marquardt's mu at the start (times diag(A^T A)) ...
constexpr double kPinnedDampingMin = 1e-16;     // ... cut 10x per accepted step to here (Gauss-Newton's rate) ...
constexpr double kPinnedDampingMax = 1e6;       // ... raised 10x per rejected one to here: then it has stalled
// The loop seeds (Search::try_loops): a pair of adjacent segments is tried
// when both may bend beyond kLoopThetaMax (0.9 pi: a loop turns 2 pi), at
// kLoopSamples azimuths (the SQP's basin around a near-loop answer of
// chamber.yaml was about 0.4 rad wide in it, and one of 16 seeds 0.39 rad
// apart reached it), each run kLoopIterations (that one converged in 12;
// the 32 runs took 109 iterations on an unreachable target of the default
// robot, within the cap of 800 then shipped, after the other fallbacks' 532).
constexpr double kLoopThetaMax = 2.8;  // [rad]
constexpr int kLoopSamples = 16;
constexpr int kLoopIterations = 12;
constexpr int kPinnedIterations = 40;           // per walk: quadratic from nearby, it needs < 10 there
constexpr int kCornerWalkIterations = 200;      // from a two-on-theta_max seed: near three half-turns it crawls
                                                // along two weak rows (40: 1 of 4 000 such corners missed)
constexpr int kCornerGrid = 64;               // (phi_1, phi_3) cells of the all-on-theta_max corner's scan
constexpr int kCornerNewton = 30;             // Newton steps from a cell with a root (quadratic: < 8 there)
constexpr double kCornerRootTolerance = 1e-15; // [rad] the two orientation equations met to rounding
constexpr double kCornerDifference = 1e-6;    // [rad] central differences of the two equations
constexpr int kCurveSearchSteps = 60;        // golden-section steps along a two-on-theta_max curve between rows
                                             // (0.618^60 of a row: 1e-14 rad; it stops once within the limits)
constexpr double kCurveSearchBelow = 0.5;    // only seeds this near the limits (scaled violation) are searched:
                                             // half a row moved the two that needed it from 0.017 to 0; the
                                             // worst-case unreachable target's are at 1.7-2.3 (26 % slower)
constexpr int kCornerBisections = 40;        // along a grid row to the two-on-theta_max curve: 2 pi / 64 / 2^40
constexpr double kCornerLengthSnap_m = 1e-6;  // a corner's length this near a bound is put on it, the others solved
                                              // again (near three half-turns their 3 x 3 system is ill-conditioned:
                                              // 2e-9 m beyond length_min seen); the FK check decides
constexpr int kCornerRoots = 8;               // corners kept (lowest J) for an SQP run each
constexpr int kPinnedSeeds = 8;                 // the nearest members outside (or roots beyond the limits) walked
// The last resort for in-limit regions thinner than the samples' spacing
// (refine_nearest_members; docs/benchmarks.md: 4 of 5 such refusals in
// 600 000 targets solved by it, the fifth by a pinned walk from where it
// stopped): the least-violation member of each of kRefineCells^2 cells of
// (theta_1, phi_1) moved by a compass search.
constexpr int kRefineSamples = 4096;          // members scanned (solve_all's dense set)
constexpr int kRefineCells = 8;               // cells a side (the top 8 overall were all in one or two basins)
constexpr double kRefineStepStart = 1.0 / 16;  // first step in sample coordinates (4 096 samples' spacing) ...
constexpr double kRefineStepMin = 1e-6;       // ... halved down to this
constexpr int kRefineEvaluations = 60;       // members per compass search
constexpr int kSliceSamples = 1024;            // members of the theta_max slice (2-D: 32 a side, as the dense
                                                // 3-D pass's 16): its two corner refusals in 20 000 were found
// ---- the inextensible enumeration's root finding and walk ----
constexpr double kRelaxedThetaMax = 2.0 * M_PI - 1e-6;  // roots are found with theta_max this open: a root
                                                         // beyond the real one is a solution outside the limits
constexpr double kWalkLengthMin = 0.3, kWalkLengthMax = 3.0;  // the walker's free lengths, x nominal
constexpr double kWalkBendingWeight = 1e-3;   // the walker's metric: bending nearly free ...
constexpr double kWalkLengthWeight = 1e3;     // ... lengths held hard (per nominal length squared)
constexpr double kSameOrientation_rad = 1e-9;  // frame 1 and the goal this close: tip 2's circle is a line
                                               // (Sec. VI-A), sampled in the chord-scaled window
constexpr int kMembersPerDeadlineCheck = 4;     // family members between deadline checks (about 5 us)
constexpr double kQuaternionNorm = 1e-3;      // a target quaternion's norm must be within this of 1
}  // namespace tuning

/// The read-only problem data of a Solver, derived once.
struct Problem {
  std::array<SegmentLimits, kNumSegments> seg{};
  Vec9 w = Vec9::Ones();      // the metric W of J (diagonal)
  Vec9 w_inv = Vec9::Ones();
  Vec9 step_scale = Vec9::Ones();  // 1 / trust-region size per coordinate
  double row_scale = 1.0;     // position rows of A are scaled by 1 / reach to balance them with rotation
  double reach_max = 0.0;     // sum of length_max [m]
  bool fixed_length[kNumSegments] = {false, false, false};
  bool all_fixed = false;
  double tol_position = 1e-12, tol_orientation = 1e-12;
  int max_iterations = 30;
  int max_total_iterations = 0;  // over all phases of one solve: SolverOptions' (make_problem)
  int family_samples = 32;
  double restore_from = tuning::kRestoreFrom;  // the full step's bar; the root finders' problems: kRestoreFromShort
  double posture_weight = 0.0;       // solver.posture.weight; 0: off
  Vec9 x_posture = Vec9::Zero();     // solver.posture.configuration in bending coordinates
  // Every limit as an object: the segments' from seg (build_segment_limits()
  // after changing seg), the actuators' rows from the ActuatorModel. Last: it
  // is large, and the fields above are read on every iteration.
  LimitList limits;
};
Problem make_problem(const RobotModel& m, const SolverOptions& o, const ActuatorModel& a);
/// Problem::limits' length and theta_max limits from seg (the actuator rows stay).
void build_segment_limits(Problem* p) noexcept;
/// Problem::step_scale for a trust region of bending_rad per bending
/// coordinate and length_rel x length_nominal per length (from seg).
void set_trust_region(Problem* p, double bending_rad, double length_rel) noexcept;

/// FK of x, the residual r = (p - p*, log(R R*^T)) and (when asked) its
/// Jacobian A (spatial).
struct Evaluation {
  Frame end;
  Vec6 r = Vec6::Zero();
  Mat69 A = Mat69::Zero();
  double position_error = INFINITY;
  double orientation_error = INFINITY;
  bool has_jacobian = false;
};
void evaluate(const Vec9& x, const Frame& target, Evaluation* ev, bool with_jacobian);
Vec3 rotation_error(const Mat3& R, const Mat3& R_target);
/// The pose residual with the position rows scaled by 1 / reach, as the SQP
/// and the pinned walk measure it.
inline double scaled_residual(const Problem& p, const Evaluation& ev) {
  return ev.r.head<3>().norm() * p.row_scale + ev.r.tail<3>().norm();
}

/// How an SQP run treats the pull towards x' while the pose is not yet met.
enum class Pull : std::uint8_t {
  kFromStart,       // warm start and polish of exact seeds: the full SQP step from the first iteration
  kOnceFeasible,    // restarts from far away: walk to the solution set first, then descend J on it
};

/// The result of one SQP run.
struct Attempt {
  Vec9 x = Vec9::Zero();
  Evaluation ev{};
  double cost = INFINITY;
  int iterations = 0;
  bool feasible = false;       // exact to the acceptance bar, within limits
  bool converged = false;      // stopped by the KKT test, not by a cap or the deadline
  bool arrived = false;        // stopped on reaching the known answer's neighbourhood (see sqp_solve)
  LimitRef blocking{};         // the limit most recently hit (for the reason when infeasible)
  bool has_certificate = false;  // stopped by the KKT test: certificate and binding are of the answer
  // Run::kWarmStart: the last, tiny step was taken without an FK; ev
  // is of the point before it. The caller's FK of the published form checks
  // x (feasible then means within limits only).
  bool pose_unchecked = false;
  Certificate certificate{};
  LimitRef binding{};
};

/// What an SQP run is for.
enum class Run : std::uint8_t {
  // Tracking from the previous answer (or its prediction): the active set
  // starts with the limits x0 sits on; a step that ends exact is certified by
  // its QP's multipliers (certify_by_multipliers) with no further QP; and the
  // FK after the last, tiny step is left to Solver::solve's check of the
  // published form, which every answer passes anyway (pose_unchecked).
  kWarmStart,
  // The global stage's polishes and restarts: none of these. Their
  // `converged` flags steer the stage (a converged answer skips the denser
  // pass), and stopping them at the first certifiable point measurably
  // skipped better minima on far jumps.
  kSearch,
  // A walk in from outside, clamped onto the limits it crossed: a search
  // run whose active set starts with the limits x0 sits on, so it slides
  // along them (a family member whose in-limit part is a corner sliver).
  kFromLimits,
};

/// Answers a search run need not find again: count of them at x, and how
/// near (trust-region units, max-norm) an iterate must come to one to stop.
/// With cost (their J: converged minima of J), an iterate on the solution
/// set with J no lower than one's also stops within kDescendingInto of it.
struct KnownAnswers {
  const Vec9* x = nullptr;
  int count = 0;
  double radius = tuning::kSameAnswer;
  const double* cost = nullptr;
  bool has_minimum() const { return count > 0 && cost != nullptr; }
};

/// Active-set SQP from x0 towards min J(x; x_prev) s.t. FK(x) = target within
/// every limit. deadline_ns: CLOCK_MONOTONIC [ns] past which it stops (0: none).
/// known: answers found before (KKT points, or the roots of an inextensible
/// robot); a run whose iterate comes within known.radius of one stops there
/// (`arrived`): it would converge to the same answer.
Attempt sqp_solve(const Problem& p, const Vec9& x_prev, const Vec9& x0, const Frame& target, Pull pull,
                  int max_iterations, std::int64_t deadline_ns, Run run = Run::kSearch,
                  KnownAnswers known = {}) noexcept;

double cost_x(const Problem& p, const Vec9& x, const Vec9& x_prev) noexcept;

/// The trust region: the max-norm of d in units of the largest step per
/// coordinate (kMaxStepBending_rad, kMaxStepLengthRel).
inline double trust_units(const Problem& p, const Vec9& d) noexcept {
  return d.cwiseProduct(p.step_scale).cwiseAbs().maxCoeff();
}

/// Sum of limit violations of x, each scaled to its limit's size, and the
/// worst one. 0 when within every limit.
double violation(const Problem& p, const Vec9& x, LimitRef* worst = nullptr) noexcept;

/// Clamp lengths and |b| into their limits (actuator limits are not projected).
void clamp_to_box(const Problem& p, Vec9* x) noexcept;

/// A KKT point: stationary, and every active limit's multiplier signed right
/// (both within tuning's one pair of tolerances).
inline bool is_kkt_point(double stationarity, double worst_multiplier) noexcept {
  return stationarity <= tuning::kStationarityTolerance && worst_multiplier >= -tuning::kMultiplierTolerance;
}

/// The KKT certificate of x (feasible or not) against x_prev.
void certify(const Problem& p, const Vec9& x, const Vec9& x_prev, const Frame& target, Certificate* c,
             LimitRef* binding) noexcept;

/// The best few candidates by score (lowest first), fixed-size.
template <int Size>
struct Best {
  static constexpr int kSize = Size;
  int count = 0;
  int cap = Size;  // keep at most this many (<= Size)
  std::array<Vec9, Size> x{};
  std::array<double, Size> score{};
  // Whether offer() would keep a candidate of score s.
  bool takes(double s) const noexcept { return count < cap || s < score[cap - 1]; }
  void offer(const Vec9& xc, double s) noexcept {
    if (!takes(s)) return;
    int k = count < cap ? count++ : cap - 1;
    while (k > 0 && score[k - 1] > s) {
      x[k] = x[k - 1];
      score[k] = score[k - 1];
      --k;
    }
    x[k] = xc;
    score[k] = s;
  }
};

std::int64_t now_ns() noexcept;

/// The one deadline test: CLOCK_MONOTONIC is past deadline_ns (0: none).
inline bool past_deadline(std::int64_t deadline_ns) noexcept { return deadline_ns != 0 && now_ns() > deadline_ns; }

/// The one exactness test: errors within the project's acceptance bar
/// (1e-9 m, 1e-9 rad), or within the given tolerances.
inline bool exact_within(double position_error, double orientation_error,
                         double tol_position = tuning::kAcceptPosition_m,
                         double tol_orientation = tuning::kAcceptOrientation_rad) noexcept {
  return position_error <= tol_position && orientation_error <= tol_orientation;
}

/// The i-th point of the Halton sequence in bases 2, 3, 5, in [0, 1)^3.
Vec3 halton3(int i) noexcept;

}  // namespace pcc::detail
