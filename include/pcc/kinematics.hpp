// Closed-form PCC kinematics through three segments: Li, Myszka and Murray,
// "The Kinematics of Constant Curvature Continuum Robots Through Three
// Segments", IEEE RA-L 9(3), 2024. Equation numbers in this library refer to it.
#pragma once

#include <pcc/one_segment.hpp>
#include <pcc/segment.hpp>
#include <pcc/three_segment.hpp>
#include <pcc/two_segment.hpp>
#include <pcc/types.hpp>
#include <pcc/jacobian.hpp>
