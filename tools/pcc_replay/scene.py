"""What the 3-D views draw, in the base frame B [m]: the backbone of a
configuration sampled along each segment's arc, the tip frames, and the
tendons or chambers as lines offset from the backbone (docs/actuators.md).
Shared by `view` (Rerun), `export` (MCAP, Foxglove) and the report's
snapshot figure, so the three show the same arm."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Sequence, Tuple

import numpy as np

from .kinematics import segment_transform

Segments = Sequence[Tuple[float, float, float]]  # (theta [rad], phi [rad], length [m]) base to tip
SEGMENT_COLORS = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17)]  # RGB in [0, 1], per segment


@dataclass
class Backbone:
    strips: List[np.ndarray]  # per segment: (samples, 3) points from its base to its tip, in B [m]
    tips: List[Tuple[np.ndarray, np.ndarray]] = field(default_factory=list)  # per segment: tip frame (R (3, 3), p (3,))


def backbone(segments: Segments, samples: int = 16) -> Backbone:
    """Each segment's arc sampled at `samples` points (its base and tip
    included). A point at arc length s of a segment is that segment cut at s
    (Eqs. (1)-(12) with theta s / L, the same phi), chained on the frames of the
    segments below (Eqs. (6), (8)); the last point of each strip is that
    segment's tip, the same numbers as forward_kinematics."""
    R = np.eye(3)
    p = np.zeros(3)
    strips, tips = [], []
    f = np.linspace(0.0, 1.0, samples)
    for theta, phi, length in segments:
        d = _chords(theta, phi, length, f)  # (samples, 3) in the segment's base frame
        Ri, di = segment_transform(theta, phi, length)
        pts = p + d @ R.T
        p = p + R @ di
        R = R @ Ri
        pts[-1] = p  # the tip, as forward_kinematics chains it
        strips.append(pts)
        tips.append((R.copy(), p.copy()))
    return Backbone(strips, tips)


def _chords(theta: float, phi: float, length: float, f: np.ndarray) -> np.ndarray:
    """The segment cut at arc lengths f L: d = f L sinc(f theta / 2) e (Eqs. (10), (11)), all at once."""
    half = 0.5 * theta * f
    e = np.stack([np.sin(half) * np.cos(phi), np.sin(half) * np.sin(phi), np.cos(half)], axis=1)
    return (length * f * np.sinc(half / np.pi))[:, None] * e


def offset_lines(segments: Segments, actuators: Sequence[dict], samples: int = 16) -> List[np.ndarray]:
    """The actuators as lines at their radius and angle in each segment's
    cross-section, base to anchor: q(s) = p(s) + R(s) rho (docs/actuators.md).
    `actuators`: dicts with "first", "last" (0-based segments), "radius" and
    "angle" (per segment, [m], [rad]), as config.load reads them."""
    lines = []
    for a in actuators:
        R = np.eye(3)
        p = np.zeros(3)
        pts = []
        for i, (theta, phi, length) in enumerate(segments):
            if i > a["last"]:
                break
            if i >= a["first"]:
                rho = a["radius"][i] * np.array([np.cos(a["angle"][i]), np.sin(a["angle"][i]), 0.0])
                f = np.linspace(0.0, 1.0, samples)
                half = 0.5 * theta * f
                e = np.stack([np.sin(half) * np.cos(phi), np.sin(half) * np.sin(phi), np.cos(half)], axis=1)
                # The frame at s (cross-sections do not twist, Eq. (2)) applied to rho:
                # R(s) rho = (I - 2 e e^T) diag(1, 1, -1) rho (Eq. (31)), with rho_z = 0.
                Rs_rho = rho - 2.0 * e * (e @ rho)[:, None]
                pts.extend(p + (_chords(theta, phi, length, f) + Rs_rho) @ R.T)
            Ri, di = segment_transform(theta, phi, length)
            p = p + R @ di
            R = R @ Ri
        lines.append(np.array(pts))
    return lines
