"""Forward kinematics of PCC segments (Li, Myszka and Murray 2024, Eqs. (1)-(12)),
independent of the C++ library; both are checked against tests/vectors/fk_vectors.json.
SI units: theta, phi in rad, length in m. Orientation quaternions are (w, x, y, z)."""
import numpy as np

Z_FLIP = np.diag([1.0, 1.0, -1.0])


def sinc(x):
    """sin(x)/x, exact at 0 (numpy's sinc is normalised by pi)."""
    return np.sinc(np.asarray(x) / np.pi)


def segment_transform(theta, phi, length):
    """(R, d) of one segment in its base frame: Eq. (31) with R_{i-1} = I and
    d = c e, with the unit chord e of Eq. (11) and c = L sinc(theta/2) (Eq. (10))."""
    half = 0.5 * theta
    e = np.array([np.sin(half) * np.cos(phi), np.sin(half) * np.sin(phi), np.cos(half)])
    R = (np.eye(3) - 2.0 * np.outer(e, e)) @ Z_FLIP
    return R, length * sinc(half) * e


def forward_kinematics(segments):
    """segments: iterable of (theta, phi, length). Returns (R_end, p_end, tips) with
    tips the positions of every segment's tip (Eqs. (6), (8))."""
    R = np.eye(3)
    p = np.zeros(3)
    tips = []
    for theta, phi, length in segments:
        Ri, di = segment_transform(theta, phi, length)
        p = p + R @ di
        R = R @ Ri
        tips.append(p.copy())
    return R, p, tips


def quaternion_from_matrix(R):
    """Unit quaternion (w, x, y, z), w >= 0, by Shepperd's method."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def matrix_from_quaternion(q):
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def orientation_distance(R_a, R_b):
    """Angle [rad] of R_a^T R_b, accurate near 0 (atan2 of the quaternion parts)."""
    q = quaternion_from_matrix(R_a.T @ R_b)
    return 2.0 * np.arctan2(np.linalg.norm(q[1:]), abs(q[0]))


def pose_error(segments, position, orientation):
    """Position [m] and orientation [rad] error of FK(segments) against a target."""
    R, p, _ = forward_kinematics(segments)
    return float(np.linalg.norm(p - np.asarray(position))), float(orientation_distance(R, matrix_from_quaternion(orientation)))


def bending_vector(theta, phi):
    """b = theta (cos phi, sin phi): smooth through the straight pose."""
    return np.array([theta * np.cos(phi), theta * np.sin(phi)])


def bending_distance(a, b, i):
    """|b_i(a) - b_i(b)| [rad]: how far segment i's bending vector moved
    between two configurations (anything with theta and phi per segment)."""
    return float(np.linalg.norm(bending_vector(a.theta[i], a.phi[i]) - bending_vector(b.theta[i], b.phi[i])))
