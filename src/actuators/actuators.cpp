#include <pcc/actuators.hpp>

#include <pcc/jacobian.hpp>

#include <Eigen/SVD>
#include <cmath>

namespace pcc {

double actuator_length(const Actuator& a, const Configuration& q) noexcept {
  double l = 0.0;
  for (int i = a.first_segment; i <= a.last_segment; ++i) {
    const Vec2 b = to_bending(q[i]).b;
    l += q[i].length - a.radius[i] * (b.x() * std::cos(a.angle[i]) + b.y() * std::sin(a.angle[i]));
  }
  return l;
}

double actuator_straight_length(const Actuator& a, const RobotModel& robot) noexcept {
  double l = 0.0;
  for (int i = a.first_segment; i <= a.last_segment; ++i) l += robot.segments[i].length_nominal;
  return l;
}

void actuator_forward(const ActuatorModel& model, const RobotModel& robot, const Configuration& q,
                      ActuatorValues* out) noexcept {
  out->count = model.count;
  for (int j = 0; j < model.count; ++j) {
    const Actuator& a = model.actuators[j];
    out->length[j] = actuator_length(a, q);
    out->displacement[j] = out->length[j] - actuator_straight_length(a, robot);
  }
}

int first_actuator_beyond_limits(const ActuatorModel& model, const ActuatorValues& v) noexcept {
  for (int j = 0; j < v.count; ++j) {
    const Actuator& a = model.actuators[j];
    if (v.displacement[j] < a.displacement_min - kActuatorLimitSlack_m ||
        v.displacement[j] > a.displacement_max + kActuatorLimitSlack_m)
      return j;
  }
  return -1;
}

Eigen::Matrix<double, 1, 9> actuator_row(const Actuator& a) noexcept {
  Eigen::Matrix<double, 1, 9> row = Eigen::Matrix<double, 1, 9>::Zero();
  for (int i = a.first_segment; i <= a.last_segment; ++i) {
    row(3 * i) = -a.radius[i] * std::cos(a.angle[i]);
    row(3 * i + 1) = -a.radius[i] * std::sin(a.angle[i]);
    row(3 * i + 2) = 1.0;
  }
  return row;
}

const char* to_string(ActuatorInverseStatus s) {
  switch (s) {
    case ActuatorInverseStatus::kOk: return "ok";
    case ActuatorInverseStatus::kTooFew: return "too_few";
    case ActuatorInverseStatus::kDegenerate: return "degenerate";
  }
  return "unknown";
}

namespace {

// The least-squares map of the offset-line model: rows A (length = A x) and
// the matrix M with x = M l, or why there is none. Each row is scaled like a
// length; the columns b (rad, times a radius) and L differ by the radius, so
// rank is judged on column-normalised A.
struct InverseSolve {
  ActuatorInverseStatus status = ActuatorInverseStatus::kTooFew;
  Eigen::MatrixXd A, M;
};

InverseSolve inverse_solve(const ActuatorModel& model) {
  InverseSolve out;
  if (model.count < 9) return out;  // kTooFew
  out.A.resize(model.count, 9);
  for (int j = 0; j < model.count; ++j) out.A.row(j) = actuator_row(model.actuators[j]);
  const Eigen::VectorXd scale = out.A.colwise().norm().transpose();
  for (int c = 0; c < 9; ++c)
    if (scale(c) == 0.0) {
      out.status = ActuatorInverseStatus::kDegenerate;  // a segment no actuator crosses
      return out;
    }
  const Eigen::MatrixXd An = out.A * scale.cwiseInverse().asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(An, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (!(sv(8) > 1e-9 * sv(0))) {
    out.status = ActuatorInverseStatus::kDegenerate;  // collinear angles: a bending direction is not seen
    return out;
  }
  // M = diag(1/scale) V S^-1 U^T: the SVD's least-squares solve as a matrix.
  out.M = scale.cwiseInverse().asDiagonal() * svd.matrixV() * sv.cwiseInverse().asDiagonal() *
          svd.matrixU().transpose();
  out.status = ActuatorInverseStatus::kOk;
  return out;
}

}  // namespace

ActuatorInverse actuator_inverse(const ActuatorModel& model, const std::vector<double>& lengths_m) {
  ActuatorInverse out;
  if (static_cast<int>(lengths_m.size()) != model.count) return out;  // kTooFew
  const InverseSolve s = inverse_solve(model);
  out.status = s.status;
  if (s.status != ActuatorInverseStatus::kOk) return out;
  const Eigen::Map<const Eigen::VectorXd> l(lengths_m.data(), model.count);
  const Eigen::Matrix<double, 9, 1> x = s.M * l;
  out.configuration = from_bending_vector(x);
  out.residual_m = std::sqrt((s.A * x - l).squaredNorm() / model.count);
  return out;
}

ActuatorInverseStatus actuator_inverse_status(const ActuatorModel& model) { return inverse_solve(model).status; }

ActuatorInverseMap::ActuatorInverseMap(const ActuatorModel& model) : count_(model.count) {
  const InverseSolve s = inverse_solve(model);
  status_ = s.status;
  if (status_ != ActuatorInverseStatus::kOk) return;
  rows_.topRows(count_) = s.A;
  solve_.leftCols(count_) = s.M;
}

ActuatorInverse ActuatorInverseMap::apply(const double* lengths_m) const noexcept {
  ActuatorInverse out;
  out.status = status_;
  if (status_ != ActuatorInverseStatus::kOk) return out;
  Eigen::Matrix<double, kMaxActuators, 1> l = Eigen::Matrix<double, kMaxActuators, 1>::Zero();
  for (int j = 0; j < count_; ++j) l(j) = lengths_m[j];
  const Eigen::Matrix<double, 9, 1> x = solve_ * l;
  out.configuration = from_bending_vector(x);
  out.residual_m = std::sqrt((rows_ * x - l).squaredNorm() / count_);
  return out;
}

}  // namespace pcc
