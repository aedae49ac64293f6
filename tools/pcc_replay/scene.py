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
    tips: List[np.ndarray] = field(default_factory=list)  # per segment: its tip frame, (R (3, 3), p (3,))


def backbone(segments: Segments, samples: int = 16) -> Backbone:
    """Each segment's arc sampled at `samples` points (its base and tip
    included). A point at arc length s of a segment is that segment cut at s
    (Eqs. (1)-(12) with theta s / L, the same phi), chained on the frames of the
    segments below (Eqs. (6), (8)); the last point of each strip is that
    segment's tip, the same numbers as forward_kinematics."""
    R = np.eye(3)
    p = np.zeros(3)
    strips, tips = [], []
    for theta, phi, length in segments:
        pts = [p.copy()]
        for k in range(1, samples):
            f = k / (samples - 1)
            _, d = segment_transform(theta * f, phi, length * f)
            pts.append(p + R @ d)
        Ri, di = segment_transform(theta, phi, length)
        p = p + R @ di
        R = R @ Ri
        pts[-1] = p.copy()
        strips.append(np.array(pts))
        tips.append((R.copy(), p.copy()))
    return Backbone(strips, tips)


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
                for k in range(samples):
                    f = k / (samples - 1)
                    Rs, d = segment_transform(theta * f, phi, length * f)
                    # Rs of a cut segment is its frame at s: cross-sections do not twist (Eq. (2)).
                    pts.append(p + R @ (d + Rs @ rho))
            Ri, di = segment_transform(theta, phi, length)
            p = p + R @ di
            R = R @ Ri
        lines.append(np.array(pts))
    return lines
