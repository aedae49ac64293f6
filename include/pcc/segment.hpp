// Forward kinematics of PCC segments, chords, and configuration parameters from
// tip positions (paper Sec. II, Eqs. (1)-(12)).
#pragma once

#include <pcc/types.hpp>

namespace pcc {

/// Unit chord e_i^{i-1} of one segment in its base frame, Eq. (11).
Vec3 unit_chord_local(const SegmentParams& q);
Vec3 unit_chord_local(const Vec2& b_rad);

/// Chord length c_i, Eq. (10): 2 r sin(theta/2) = L sinc(theta/2); L at theta = 0.
double chord_length(const SegmentParams& q);

/// Tip frame of one segment in its base frame: T_i^{i-1} of Eq. (1), with the
/// rotation of Eqs. (2)-(5) and the translation of Eq. (7). Written as
/// R = (I - 2 e e^T) diag(1, 1, -1) and d = c e with e, c from Eqs. (10)-(11),
/// which is Eq. (31) for R_{i-1} = I and has no 1/theta (exact when straight).
Frame segment_transform(const SegmentParams& q);
Frame segment_transform(const BendingCoords& c);

/// Forward kinematics of n segments, Eqs. (6) and (8): tips[0] = base,
/// tips[k] = frame of tip k in B. tips must hold n + 1 frames. Allocation-free.
void forward_kinematics(const SegmentParams* q, int n, Frame* tips, const Frame& base = Frame{});

template <std::size_t N>
std::array<Frame, N + 1> forward_kinematics(const std::array<SegmentParams, N>& q, const Frame& base = Frame{}) {
  std::array<Frame, N + 1> tips;
  forward_kinematics(q.data(), static_cast<int>(N), tips.data(), base);
  return tips;
}

/// One segment from its base frame and its tip position (Sec. II, last
/// paragraph): Eq. (8) gives the local chord, Eq. (11) theta and phi, Eq. (10)
/// the length. The tip frame follows from Eq. (31).
struct SegmentFromTip {
  GeometryStatus status = GeometryStatus::kOk;  // kCoincidentEnds if the tips coincide,
                                                // kSingular if theta would be 2*pi
  SegmentParams params;
  Frame tip;
};
SegmentFromTip segment_from_tip(const Frame& base, const Vec3& p_tip);

/// Configuration parameters of n segments from the base frame and the n tip
/// positions tips_p[0..n-1] (tip 1 .. tip n), base to tip. Writes n params and,
/// if frames is non-null, n + 1 frames (frames[0] = base). Allocation-free.
GeometryStatus params_from_tips(const Frame& base, const Vec3* tips_p, int n, SegmentParams* params,
                                Frame* frames = nullptr);

}  // namespace pcc
