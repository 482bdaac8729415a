"""Kinematic alignment (§2.6): each finger chain to its centred geodesic path.

Everything here works in the right-hand frame of `HandShape` (metres): the caller moves the
paths into it with the global pose. A chain is aligned joint by joint from its first moving
joint; each bone points at the path point whose distance to the previous joint equals the
bone's length (case 1), at the path's end when the path is shorter than the rest of the
chain (case 2a), and the joints after that follow the coupling θ_next = 2/3 · θ_prev of
Lin et al. (case 2b). Every angle is then mapped onto its range (the cone constraint), and
the next joint is placed by forward kinematics, so bones keep their lengths.

A finger with no path is not seen on its own: `hidden_curl` curls it (MCP, PIP and DIP
together, DIP = 2/3 PIP) until it agrees with the depth image where it would be;
`hidden_thumb` folds the thumb (CMC, MCP and IP flexion together, at a CMC abduction from
flexion across the palm to opposition) the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hpe_cli.model.explained_depth import depth_disagreement_m
from hpe_cli.model.hand_model import (
    ANGLE_LIMITS,
    CHAINS,
    HandShape,
    _rot_x,
    _rot_z,
    chain_positions,
    forward_kinematics,
)
from hpe_cli.model.params import ModelParams

COUPLING = 2.0 / 3.0  # θ_DIP = 2/3 · θ_PIP (Lin, Wu & Huang 2000)
CASES = ("none", "case1", "case2a", "case2b", "hidden")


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


def first_angles_all(bases: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """`first_angles` of several chains at once: bases (K, 3, 3), directions (K, 3) → (K, 2)
    flexion and abduction (rad)."""
    local = np.einsum("kji,kj->ki", bases, directions)
    local = local / np.linalg.norm(local, axis=1, keepdims=True)
    flex = np.arctan2(-local[:, 2], np.hypot(local[:, 0], local[:, 1]))
    abd = np.arctan2(-local[:, 0], local[:, 1])
    return np.stack([flex, abd], axis=1)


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


def _reachable_tips(shape: HandShape, f: int, steps: int) -> np.ndarray:
    """Chain f's tip (N, 3) m in the right-hand frame over a grid of `steps` angles per joint
    within its ranges."""
    lim = ANGLE_LIMITS[4 * f : 4 * f + 4]
    g = np.meshgrid(*[np.linspace(lo, hi, steps) for lo, hi in lim], indexing="ij")
    angles = np.zeros((g[0].size, 20))
    angles[:, 4 * f : 4 * f + 4] = np.stack([x.ravel() for x in g], axis=1)
    right = HandShape(
        shape.roots,
        shape.base_frames,
        shape.bones,
        shape.radii,
        shape.palm_center,
        shape.palm_thickness,
    )
    joints, _ = forward_kinematics(right, angles)
    return joints[:, CHAINS[f][3]]


def chain_reach(shape: HandShape, f: int, steps: int) -> tuple[float, np.ndarray]:
    """Where chain f's tip can lie as seen from its root, over its joint ranges on a grid of
    `steps` angles per joint: the least distance (m) from the root (a thumb cannot fold its
    tip onto its own CMC) and the range (2,) rad (min, max) of the flexion of the direction
    to it (`first_angles`). The thumb's root is its CMC, a metacarpal behind its first
    visible joint, so its tip's direction takes in the MCP's and IP's flexion as well: a
    thumb folded over the fingers lies 60-90° round from where its metacarpal points at
    rest, where the CMC alone flexes 50°."""
    # the mirror changes neither distances nor flexion: the right-hand frame is enough
    rel = _reachable_tips(shape, f, steps) - shape.roots[f]
    flex = first_angles_all(np.broadcast_to(shape.base_frames[f], (len(rel), 3, 3)), rel)[:, 0]
    return float(np.linalg.norm(rel, axis=1).min()), np.array([flex.min(), flex.max()])


def nearest_reach(shape: HandShape, f: int, steps: int) -> float:
    """The least distance (m) from chain f's root to its tip (`chain_reach`)."""
    return chain_reach(shape, f, steps)[0]


def align_hand(
    shape: HandShape, paths: list[np.ndarray | None], prev: np.ndarray | None = None
) -> tuple[np.ndarray, list[FingerAlignment]]:
    """All five chains: angles (20,) rad in ANGLE_NAMES order and each finger's alignment."""
    prev = np.zeros(20) if prev is None else np.asarray(prev, dtype=np.float64)
    out = [align_finger(shape, f, paths[f], prev[4 * f : 4 * f + 4]) for f in range(5)]
    return np.concatenate([o.angles for o in out]), out


def curl_angles(f: int, curl: np.ndarray, abduction: float) -> np.ndarray:
    """Chain angles (N, 4) rad of finger f (1–4) for curls (N,) in 0 (stretched) … 1 (MCP and
    PIP at their largest flexion, DIP = 2/3 PIP), at the given abduction."""
    lim = ANGLE_LIMITS[4 * f : 4 * f + 4]
    curl = np.asarray(curl, dtype=np.float64)
    a = np.zeros(curl.shape + (4,))
    a[..., 0] = curl * lim[0, 1]
    a[..., 1] = abduction
    a[..., 2] = curl * lim[2, 1]
    a[..., 3] = COUPLING * a[..., 2]
    return np.clip(a, lim[:, 0], lim[:, 1])


def hook_angles(f: int, curl: np.ndarray, abduction: float) -> np.ndarray:
    """Chain angles (N, 4) rad of finger f (1–4) for hooks (N,) in 0 (stretched) … 1 (PIP at
    its largest flexion, DIP = 2/3 PIP) with the MCP extended: a claw, or a hook grip."""
    a = curl_angles(f, curl, abduction)
    a[..., 0] = 0.0
    return a


def depth_cost(
    shape: HandShape,
    f: int,
    chains: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    depth_m: np.ndarray,
    mask: np.ndarray,
    project,
    tolerance_m: float,
    miss_m: float,
    points_per_bone: int = ModelParams.hidden_points_per_bone,
) -> np.ndarray:
    """How badly candidate chain angles (N, 4) rad of finger f (0 thumb … 4 little) disagree
    with the depth image (N,) m, the other chains left at zero (each chain moves alone).

    Each candidate is posed with the global pose; `points_per_bone` points along each of the
    three bones (evenly, the last at the bone's end) are projected (`project`: camera points
    (..., 3) m → pixel coordinates (..., 2) of `depth_m`). A point off the hand `mask` costs
    `miss_m` (the finger would be seen there); on it, a finger surface (a bone's radius in
    front of its axis) more than `tolerance_m` in front of the observed depth costs that much
    (up to `miss_m`), one behind it is occluded and costs nothing. The cost is the mean."""
    chains = np.asarray(chains, dtype=np.float64).reshape(-1, 4)
    c = chain_positions(shape, f, chains, rotation, position)  # (N, 4, 3): root … tip
    t = (np.arange(points_per_bone) + 1.0) / points_per_bone
    pts = c[:, :-1, None] + t[None, None, :, None] * (c[:, 1:, None] - c[:, :-1, None])
    radius = shape.radii[f][:, None]  # per bone, against (N, 3 bones, points_per_bone)
    return depth_disagreement_m(
        pts, radius, depth_m, mask, project, tolerance_m, miss_m, axis=(1, 2)
    )


def hidden_curl(
    shape: HandShape,
    f: int,
    prev: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    depth_m: np.ndarray,
    mask: np.ndarray,
    project,
    steps: int,
    tolerance_m: float,
    miss_m: float,
    prior_m: float,
    points_per_bone: int = ModelParams.hidden_points_per_bone,
    hook: bool = False,
) -> tuple[np.ndarray, float]:
    """The chain angles (4,) rad of finger f (1–4), seen by the segmentation in no path, that
    best agree with the depth image, and their cost (m).

    Candidate curls (`steps`, from stretched to fist, abduction kept from `prev`; with `hook`,
    hooks from stretched to a claw, `hook_angles`) are scored by `depth_cost`; that plus
    `prior_m` per unit of curl away from `prev` picks the curl."""
    curls = np.linspace(0.0, 1.0, steps)
    chain = (hook_angles if hook else curl_angles)(f, curls, float(prev[1]))
    cost = depth_cost(
        shape,
        f,
        chain,
        rotation,
        position,
        depth_m,
        mask,
        project,
        tolerance_m,
        miss_m,
        points_per_bone,
    )
    was = float(np.clip(prev[2] / ANGLE_LIMITS[4 * f + 2, 1], 0.0, 1.0))
    cost = cost + prior_m * np.abs(curls - was)
    k = int(np.argmin(cost))
    return chain[k], float(cost[k])


def thumb_fold_angles(fold: np.ndarray, abduction: np.ndarray, folded: np.ndarray) -> np.ndarray:
    """Thumb chain angles (..., 4) rad along its fold: CMC, MCP and IP flexion together from
    stretched (`fold` 0) to `folded` (3,) rad (CMC, MCP, IP; `fold` 1), at CMC `abduction`
    (rad; low: flexion across the palm, high: opposition toward the little finger)."""
    fold, abduction = np.broadcast_arrays(
        np.asarray(fold, dtype=np.float64), np.asarray(abduction, dtype=np.float64)
    )
    a = np.stack([fold * folded[0], abduction, fold * folded[1], fold * folded[2]], axis=-1)
    return np.clip(a, ANGLE_LIMITS[:4, 0], ANGLE_LIMITS[:4, 1])


def thumb_fold_of(angles: np.ndarray, folded: np.ndarray) -> float:
    """Where thumb angles (4,) rad lie along the fold to `folded` (3,): 0 … 1, the mean of
    the three flexions' fractions."""
    a = np.asarray(angles, dtype=np.float64)
    frac = np.array([a[0], a[2], a[3]]) / np.maximum(folded, 1e-9)
    return float(np.clip(frac.mean(), 0.0, 1.0))


def hidden_thumb(
    shape: HandShape,
    prev: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    depth_m: np.ndarray,
    mask: np.ndarray,
    project,
    folded: np.ndarray,
    abduction: tuple[float, float],
    fold_steps: int,
    abduction_steps: int,
    tolerance_m: float,
    miss_m: float,
    prior_m: float,
    points_per_bone: int = ModelParams.hidden_points_per_bone,
) -> tuple[np.ndarray, float]:
    """The thumb's chain angles (4,) rad, seen by the segmentation in no path, that best agree
    with the depth image, and their cost (m).

    Candidates: `fold_steps` folds from stretched to `folded` (3,) rad (CMC, MCP and IP
    flexion together, `thumb_fold_angles`) times `abduction_steps` CMC abductions evenly in
    `abduction` (lo, hi) rad: from flexion across the palm to opposition toward the little
    finger's base. Each is scored by `depth_cost`; that plus `prior_m` per unit of fold, and
    per unit of the abduction's span, away from `prev` picks the pose."""
    folded = np.asarray(folded, dtype=np.float64)
    lo, hi = abduction
    s, b = np.meshgrid(
        np.linspace(0.0, 1.0, fold_steps), np.linspace(lo, hi, abduction_steps), indexing="ij"
    )
    chain = thumb_fold_angles(s.ravel(), b.ravel(), folded)
    cost = depth_cost(
        shape,
        0,
        chain,
        rotation,
        position,
        depth_m,
        mask,
        project,
        tolerance_m,
        miss_m,
        points_per_bone,
    )
    was = thumb_fold_of(prev, folded)
    span = max(hi - lo, 1e-9)
    cost = cost + prior_m * (np.abs(s.ravel() - was) + np.abs(b.ravel() - prev[1]) / span)
    k = int(np.argmin(cost))
    return chain[k], float(cost[k])


__all__ = [
    "CASES",
    "COUPLING",
    "FingerAlignment",
    "align_finger",
    "align_hand",
    "curl_angles",
    "depth_cost",
    "hidden_curl",
    "hidden_thumb",
    "hook_angles",
    "chain_reach",
    "nearest_reach",
    "target_on_path",
    "thumb_fold_angles",
    "thumb_fold_of",
]
