"""One rotation at a time between a 3 × 3 matrix and a unit quaternion, without SciPy's
per-call overhead (SciPy's `Rotation` costs about 0.1 ms a call, several a frame); and many
turns about one axis at once."""

from __future__ import annotations

import math

import numpy as np


def quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w) of a rotation matrix (3, 3): from its largest of the
    trace and the diagonal, for accuracy (Shepperd 1978; Markley 2008, the method of SciPy's
    `Rotation.from_matrix` for a matrix that is already a rotation), the same sign as SciPy's."""
    r = np.asarray(rotation, dtype=np.float64)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    diag = (r[0, 0], r[1, 1], r[2, 2], tr)
    i = max(range(4), key=diag.__getitem__)
    q = [0.0, 0.0, 0.0, 0.0]
    if i == 3:
        q = [r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1], 1.0 + tr]
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = 1.0 - tr + 2.0 * r[i, i]
        q[j] = r[j, i] + r[i, j]
        q[k] = r[k, i] + r[i, k]
        q[3] = r[k, j] - r[j, k]
    q = np.array(q)
    return q / math.sqrt(float(q @ q))


def matrix_of_xyzw(q: np.ndarray, normalise: bool = True) -> np.ndarray:
    """The rotation matrix (3, 3) of a quaternion (x, y, z, w), normalised first unless it is
    unit already (SciPy's `Rotation.from_quat(q).as_matrix()`, term for term)."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = q / math.sqrt(float(q @ q)) if normalise else q
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )


def matrix_of_rotvec(v: np.ndarray) -> np.ndarray:
    """The rotation matrix (3, 3) of a rotation vector (axis × angle, rad) (SciPy's
    `Rotation.from_rotvec(v).as_matrix()`, term for term)."""
    v = np.asarray(v, dtype=np.float64)
    angle = math.sqrt(float(v @ v))
    if angle <= 1e-3:
        a2 = angle * angle
        scale = 0.5 - a2 / 48 + a2 * a2 / 3840
    else:
        scale = math.sin(angle / 2) / angle
    return matrix_of_xyzw(np.array([*(v * scale), math.cos(angle / 2)]), normalise=False)


def matrices_about(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) by `angles` (K,) rad about the unit `axis` (3,)
    (Rodrigues' formula)."""
    k = np.asarray(axis, dtype=np.float64)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    a = np.asarray(angles, dtype=np.float64)[:, None, None]
    return np.eye(3) + np.sin(a) * kx + (1.0 - np.cos(a)) * (kx @ kx)


def turn_deg(rotation: np.ndarray) -> float:
    """The angle (deg) of a rotation matrix (3, 3): of a @ b.T, the turn between a and b."""
    cos = (float(np.trace(rotation)) - 1.0) / 2.0
    return math.degrees(math.acos(min(max(cos, -1.0), 1.0)))


__all__ = ["matrices_about", "matrix_of_rotvec", "matrix_of_xyzw", "quaternion_xyzw", "turn_deg"]
