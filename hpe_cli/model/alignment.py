"""Kinematic alignment (§2.6): each finger chain to its centred geodesic path.

Everything here works in the right-hand frame of `HandShape` (metres): the caller moves the
paths into it with the global pose. A chain is aligned joint by joint from its first moving
joint; each bone points at the path point whose distance to the previous joint equals the
bone's length (case 1), at the path's end when the path is shorter than the rest of the
chain (case 2a), and the joints after that follow the coupling θ_next = 2/3 · θ_prev of
Lin et al. (case 2b). Every angle is then mapped onto its range (the cone constraint), and
the next joint is placed by forward kinematics, so bones keep their lengths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hpe_cli.model.hand_model import ANGLE_LIMITS, HandShape, _rot_x, _rot_z

COUPLING = 2.0 / 3.0  # θ_DIP = 2/3 · θ_PIP (Lin, Wu & Huang 2000)
CASES = ("none", "case1", "case2a", "case2b")


@dataclass
class FingerAlignment:
    """The four angles of one chain (rad; flexion, abduction, hinge, hinge) and how."""

    angles: np.ndarray
    case: str
    aligned_bones: int  # bones set from the path (0–3); the rest come from the coupling


def target_on_path(path: np.ndarray, p: np.ndarray, length: float) -> tuple[np.ndarray, bool]:
    """The paper's search: walking from the tip (path[0]) toward the palm, the first point
    whose distance to `p` is at most `length`. Returns (point, found); when the path's tip is
    already closer than `length` the chain is longer than the path: (path[0], False)."""
    d = np.linalg.norm(path - p, axis=1)
    if d[0] < length - 1e-9:
        return path[0], False
    inside = np.flatnonzero(d <= length)
    if inside.size == 0:
        # the whole path lies beyond one bone length (a path that starts off the root)
        return path[int(np.argmin(np.abs(d - length)))], True
    k = int(inside[0])
    if k == 0:
        return path[0], True
    # interpolate between path[k-1] (outside) and path[k] (inside) to the exact distance
    a, b = path[k - 1], path[k]
    da, db = d[k - 1], d[k]
    w = 0.0 if da == db else (da - length) / (da - db)
    return a + w * (b - a), True


def first_angles(base: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    """Flexion and abduction (rad) that point a chain's first bone along `direction`."""
    local = base.T @ direction
    local = local / np.linalg.norm(local)
    flex = float(np.arctan2(-local[2], np.hypot(local[0], local[1])))
    abd = float(np.arctan2(-local[0], local[1]))
    return flex, abd


def _hinge_angle(frame: np.ndarray, direction: np.ndarray) -> float:
    """Hinge flexion (rad) about the bone frame's x axis toward `direction` (projected)."""
    local = frame.T @ direction
    return float(np.arctan2(-local[2], local[1]))


def align_finger(
    shape: HandShape, f: int, path: np.ndarray | None, prev: np.ndarray | None = None
) -> FingerAlignment:
    """Align chain `f` (0 thumb … 4 little) to `path` (N, 3) m in the hand frame, tip first.

    `prev` (4,) are the chain's previous angles, used for nothing but the fallback when
    the path is missing or degenerate.
    """
    lim = ANGLE_LIMITS[4 * f : 4 * f + 4]
    if path is None or len(path) < 2:
        a = np.zeros(4) if prev is None else np.asarray(prev, dtype=np.float64).copy()
        return FingerAlignment(np.clip(a, lim[:, 0], lim[:, 1]), "none", 0)
    bones = shape.bones[f]
    base = shape.base_frames[f]
    p = shape.roots[f].astype(np.float64)
    a = np.zeros(4)
    case = "case1"
    aligned = 0
    # bone 1: two degrees of freedom
    q, found = target_on_path(path, p, bones[0])
    if np.linalg.norm(q - p) < 1e-6:
        return align_finger(shape, f, None, prev)
    a[0], a[1] = first_angles(base, q - p)
    a[:2] = np.clip(a[:2], lim[:2, 0], lim[:2, 1])
    aligned = 1
    r = base @ _rot_z(np.array(a[1])) @ _rot_x(np.array(-a[0]))
    if not found:
        case = "case2b"
        a[2] = COUPLING * a[0]
        a[3] = COUPLING * a[2]
    else:
        p = p + r[:, 1] * bones[0]
        for k in (2, 3):
            q, found = target_on_path(path, p, bones[k - 1])
            a[k] = _hinge_angle(r, q - p) if np.linalg.norm(q - p) > 1e-6 else 0.0
            a[k] = float(np.clip(a[k], lim[k, 0], lim[k, 1]))
            aligned += 1
            r = r @ _rot_x(np.array(-a[k]))
            p = p + r[:, 1] * bones[k - 1]
            if not found:
                if k == 2:
                    case = "case2b"
                    a[3] = COUPLING * a[2]
                else:
                    case = "case2a"
                break
    a = np.clip(a, lim[:, 0], lim[:, 1])
    return FingerAlignment(a, case, aligned)


def align_hand(
    shape: HandShape, paths: list[np.ndarray | None], prev: np.ndarray | None = None
) -> tuple[np.ndarray, list[FingerAlignment]]:
    """All five chains: angles (20,) rad in ANGLE_NAMES order and each finger's alignment."""
    prev = np.zeros(20) if prev is None else np.asarray(prev, dtype=np.float64)
    out = [align_finger(shape, f, paths[f], prev[4 * f : 4 * f + 4]) for f in range(5)]
    return np.concatenate([o.angles for o in out]), out


__all__ = ["CASES", "COUPLING", "FingerAlignment", "align_finger", "align_hand", "target_on_path"]
