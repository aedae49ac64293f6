// Actuator space: tendon (cable) and chamber (pneumatic, hydraulic, bellows)
// lengths of a PCC robot, forward from a configuration and inverse from
// measured lengths. Eigen only.
//
// The map. Under PCC with the paper's frames (Eq. (2): R(s) = Rz(phi) Ry(kappa s)
// Rz(-phi), so cross-sections do not twist), take a line parallel to the
// backbone at radius r and angle sigma in a segment's cross-section:
// q(s) = p(s) + R(s) rho, rho = (r cos sigma, r sin sigma, 0). With
// dp/ds = R e_z and dR/ds = R [omega]x, omega = kappa Rz(phi) e_y =
// kappa (-sin phi, cos phi, 0):
//   dq/ds = R (e_z + omega x rho) = R (0, 0, 1 - kappa r cos(phi - sigma)),
// so (while kappa r < 1) the line's length through the segment is
//   l = L - r theta cos(phi - sigma) = L - r (b_x cos sigma + b_y sin sigma),
// exact, and linear in the solver's coordinates (b, L). A tendon routed from
// the base and anchored at the tip of segment k crosses segments 1..k (radius
// and angle may differ per segment); its length is the sum. A chamber lies in
// one segment. Displacements are against the straight robot at nominal lengths.
#pragma once

#include <pcc/robot_model.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace pcc {

constexpr int kMaxActuators = 24;

enum class ActuatorKind : std::uint8_t { kTendon, kChamber };

struct Actuator {
  ActuatorKind kind = ActuatorKind::kTendon;
  int first_segment = 0;                       // 0-based, inclusive: a tendon 0, a chamber its segment
  int last_segment = 0;                        // a tendon's anchor segment, a chamber's segment
  std::array<double, kNumSegments> radius{};   // [m] in each segment crossed (unused elsewhere)
  std::array<double, kNumSegments> angle{};    // sigma [rad] from the x axis of the segment's base frame
  double displacement_min = -std::numeric_limits<double>::infinity();  // [m]
  double displacement_max = std::numeric_limits<double>::infinity();   // [m]
  std::array<char, 32> name{};                 // NUL-terminated
};

/// The robot's actuators, fixed-size (read-only on the tick path).
struct ActuatorModel {
  int count = 0;
  std::array<Actuator, kMaxActuators> actuators{};
};

/// Lengths [m] and displacements [m] (against the straight robot at nominal
/// lengths), in the model's order.
struct ActuatorValues {
  int count = 0;
  std::array<double, kMaxActuators> length{};
  std::array<double, kMaxActuators> displacement{};
};

/// Length of one actuator in a configuration [m]. Real-time safe.
double actuator_length(const Actuator& a, const Configuration& q) noexcept;

/// Its length on the straight robot at nominal lengths [m]: displacements are
/// measured from it.
double actuator_straight_length(const Actuator& a, const RobotModel& robot) noexcept;

/// All actuators: lengths and displacements. Real-time safe.
void actuator_forward(const ActuatorModel& model, const RobotModel& robot, const Configuration& q,
                      ActuatorValues* out) noexcept;

/// Rounding allowed beyond an actuator limit [m] (the solver holds an active
/// limit to about 1e-13 m), as within_limits() allows for the segment limits.
constexpr double kActuatorLimitSlack_m = 1e-12;

/// The first actuator whose displacement lies beyond its limits by more than
/// kActuatorLimitSlack_m, or -1 when all are within. Real-time safe.
int first_actuator_beyond_limits(const ActuatorModel& model, const ActuatorValues& v) noexcept;

/// The actuator's length as a linear function of x = (b_1, L_1, b_2, L_2, b_3,
/// L_3): length = row . x (no constant). The solver's coordinates.
Eigen::Matrix<double, 1, 9> actuator_row(const Actuator& a) noexcept;

enum class ActuatorInverseStatus : std::uint8_t {
  kOk = 0,
  kTooFew,      // fewer lengths than the 9 unknowns, or not one per actuator
  kDegenerate,  // the actuators do not determine every segment (collinear angles, a segment without any)
};
const char* to_string(ActuatorInverseStatus s);

struct ActuatorInverse {
  ActuatorInverseStatus status = ActuatorInverseStatus::kTooFew;
  Configuration configuration{};
  double residual_m = 0.0;  // RMS of (model lengths - measured lengths) [m]
};

/// The configuration from measured lengths [m] (one per actuator, in order):
/// linear least squares on the rows above, exact with three or more
/// actuators at non-collinear angles per segment. Start-up / offline use
/// (allocates).
ActuatorInverse actuator_inverse(const ActuatorModel& model, const std::vector<double>& lengths_m);

/// Whether measured lengths determine a configuration: kOk, kTooFew (fewer
/// than 9 actuators) or kDegenerate (collinear angles, an uncrossed segment).
ActuatorInverseStatus actuator_inverse_status(const ActuatorModel& model);

/// actuator_inverse() for the tick path (pcc-ikd's measured state): the
/// least-squares solution matrix is computed once here (allocates), then
/// apply() maps lengths to a configuration without allocating.
class ActuatorInverseMap {
 public:
  ActuatorInverseMap() = default;
  explicit ActuatorInverseMap(const ActuatorModel& model);
  ActuatorInverseStatus status() const { return status_; }
  /// `lengths_m`: one per actuator of the model, in order. Real-time safe.
  ActuatorInverse apply(const double* lengths_m) const noexcept;

 private:
  ActuatorInverseStatus status_ = ActuatorInverseStatus::kTooFew;
  int count_ = 0;
  Eigen::Matrix<double, kMaxActuators, 9> rows_ = Eigen::Matrix<double, kMaxActuators, 9>::Zero();
  Eigen::Matrix<double, 9, kMaxActuators> solve_ = Eigen::Matrix<double, 9, kMaxActuators>::Zero();  // x = solve_ l
};

}  // namespace pcc
