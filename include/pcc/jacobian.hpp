// Forward kinematics of three segments in bending coordinates with its analytic
// Jacobian, for solvers. Smooth and exact through the straight pose.
#pragma once

#include <pcc/types.hpp>

namespace pcc {

/// x = (b_1x, b_1y, L_1, b_2x, b_2y, L_2, b_3x, b_3y, L_3) [rad, rad, m, ...].
using BendingVector9 = Eigen::Matrix<double, 9, 1>;
/// Rows 0-2: d p_end / d x [m per unit]; rows 3-5: spatial angular velocity of
/// the end frame in B per unit of x [rad per unit].
using Jacobian69 = Eigen::Matrix<double, 6, 9>;

/// (theta, phi, L) of three segments to and from x; exact at theta = 0.
BendingVector9 to_bending_vector(const std::array<SegmentParams, 3>& q);
std::array<SegmentParams, 3> from_bending_vector(const BendingVector9& x);

/// End frame of the three-segment robot at x and, if J is non-null, the
/// Jacobian. Per segment, with xh = theta/2: the unit chord e = (b k, cos xh),
/// k = sin(xh)/theta (Eq. (11)), R = (I - 2 e e^T) diag(1, 1, -1) (Eq. (31)),
/// d = 2 k L e (Eqs. (7), (10)); k and its derivative use series below
/// xh = 0.02. Chained by Eqs. (6) and (8). Allocation-free.
Frame forward_kinematics_bending(const BendingVector9& x, Jacobian69* J = nullptr);

}  // namespace pcc
