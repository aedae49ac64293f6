// Helpers shared by the kinematics sources (not part of the public API).
#pragma once

#include <pcc/types.hpp>

namespace pcc::detail {

// Positions closer than this are coincident [m]. Far below any robot's scale
// and far above rounding of coordinates of order 1 m.
constexpr double kCoincidentTolerance_m = 1e-14;

// Solve the 3x3 system M x = rhs if it is well conditioned relative to its rows:
// |det M| / (|r0| |r1| |r2|) > min_conditioning. Returns false otherwise.
bool solve3(const Mat3& M, const Vec3& rhs, Vec3* x, double min_conditioning = 1e-12, double* conditioning = nullptr);

// Row-scaled conditioning measure |det M| / prod |rows| in [0, 1].
double row_conditioning(const Mat3& M);

// Position and orientation residuals of an FK end frame against a target.
void frame_residuals(const Frame& fk, const Frame& target, double* position_m, double* orientation_rad);

}  // namespace pcc::detail
