"""How well a posed hand model explains the observed hand surface: the distance of each
observed point (camera m) to the model's surface, bones and palm as capsules.

The silhouette of a left hand seen from its palm is the mirror image of a right hand seen
from its back; the depth tells them apart, because fingers flex toward the palm: the curled
fingers of the right model lie behind the palm where the camera sees them in front of it.
A model that fits the fingertips but not the side leaves those points unexplained.
"""

from __future__ import annotations

import numpy as np

from hpe_cli.model.hand_model import CHAINS, HandShape


def model_capsules(
    shape: HandShape,
    joints: np.ndarray,
    forearm_radius_m: float = 0.0,
    forearm_length_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Capsules (a (M, 3), b (M, 3), radius (M,)) m of the model posed as `joints` (21, 3): the
    three moving bones of each chain with their flesh radii, and the palm as a capsule from
    the wrist to each root (thumb CMC, MCPs) of half the palm's thickness; with a
    `forearm_radius_m`, also the forearm, a capsule of that radius from the wrist
    `forearm_length_m` away from the MCPs' mean (the wrist straight)."""
    a, b, r = [], [], []
    half = 0.5 * shape.palm_thickness
    for f in range(5):
        c = CHAINS[f]
        a.append(joints[c[:-1]])
        b.append(joints[c[1:]])
        r.append(shape.radii[f])
        a.append(joints[[0]])
        b.append(joints[[c[0]]])
        r.append([half])
    if forearm_radius_m > 0:
        wrist = joints[0]
        axis = joints[CHAINS[1:, 0]].mean(axis=0) - wrist
        axis = axis / max(float(np.linalg.norm(axis)), 1e-9)
        a.append(wrist[None])
        b.append((wrist - forearm_length_m * axis)[None])
        r.append([forearm_radius_m])
    return np.concatenate(a), np.concatenate(b), np.concatenate([np.asarray(x, float) for x in r])


def capsule_distances(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, radius: np.ndarray
) -> np.ndarray:
    """Signed distance (N, M) m of each point (N, 3) to each capsule's surface (a, b (M, 3)
    m, `radius` (M,) m; negative inside)."""
    ab = b - a  # (M, 3)
    ap = points[:, None, :] - a[None, :, :]  # (N, M, 3)
    t = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab[None], axis=-1) - radius[None, :]


def surface_distance(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, radius: np.ndarray
) -> np.ndarray:
    """Distance (N,) m of each point (N, 3) to the nearest capsule's surface (0 inside)."""
    return np.maximum(capsule_distances(points, a, b, radius).min(axis=1), 0.0)


def capsule_samples(a: np.ndarray, b: np.ndarray, per_capsule: int) -> np.ndarray:
    """`per_capsule` points (M, S, 3) evenly along each capsule's axis, none at its ends."""
    t = (np.arange(per_capsule) + 0.5) / per_capsule
    return a[:, None] + t[None, :, None] * (b - a)[:, None]


def unexplained_m(
    shape: HandShape,
    joints: np.ndarray,
    points: np.ndarray,
    clip_m: float,
    forearm: tuple[float, float] = (0.0, 0.0),
) -> float:
    """Mean distance (m) of the observed points (N, 3) to the model posed as `joints`, each
    clipped at `clip_m` (a point of clutter costs no more than that), with a forearm of
    `forearm` (radius, length) m (`model_capsules`)."""
    if not len(points) or not np.isfinite(joints).all():
        return float("nan")
    a, b, r = model_capsules(shape, joints, *forearm)
    return float(np.minimum(surface_distance(points, a, b, r), clip_m).mean())


def hand_pixels(px: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel positions (..., 2) (u, v; non-finite ones off the image) rounded and clipped to
    the image of `mask`: (u, v) integer indices and whether each lies on the image and on the
    mask."""
    px = np.rint(np.where(np.isfinite(px), px, -1.0)).astype(np.int64)
    h, w = mask.shape
    inside = (px[..., 0] >= 0) & (px[..., 0] < w) & (px[..., 1] >= 0) & (px[..., 1] < h)
    u, v = np.clip(px[..., 0], 0, w - 1), np.clip(px[..., 1], 0, h - 1)
    return u, v, inside & mask[v, u]


def depth_disagreement_m(
    samples: np.ndarray,
    radius: np.ndarray,
    depth_m: np.ndarray,
    mask: np.ndarray,
    project,
    tolerance_m: float,
    miss_m: float,
    axis: int | tuple[int, ...] = -1,
) -> np.ndarray:
    """The other way round: how badly model surface points disagree with the depth image,
    the mean m over `axis` of the points (by default the last but one axis of `samples`
    (..., S, 3) camera m), points on capsule axes of `radius` (S,) m (or any shape that
    broadcasts against the points). A point projected (`project`: camera points → pixels of
    `depth_m`) off the hand `mask` costs `miss_m` (it would be seen there); on it, a surface
    more than `tolerance_m` in front of the observed depth costs that much (up to `miss_m`);
    one behind it is occluded and costs nothing (as alignment.depth_cost, for a whole hand)."""
    front = samples[..., 2] - radius
    u, v, on_mask = hand_pixels(project(samples), mask)
    on_hand = on_mask & (samples[..., 2] > 0)
    ahead = depth_m[v, u] - front - tolerance_m
    return np.where(on_hand, np.clip(ahead, 0.0, miss_m), miss_m).mean(axis=axis)


def capsule_terms(
    a: np.ndarray,
    b: np.ndarray,
    radius: np.ndarray,
    points: np.ndarray,
    depth_m: np.ndarray,
    mask: np.ndarray,
    project,
    tolerance_m: float,
    miss_m: float,
    per_capsule: int = 4,
) -> tuple[np.ndarray, np.ndarray]:
    """The both-way disagreement of capsules (a, b (M, 3) camera m, `radius` (M,) m) with
    the frame, capsule by capsule: the signed distance (N, M) m of each point (N, 3) to each
    capsule's surface (negative inside) and each capsule's `depth_disagreement_m` (M,) m,
    the mean over `per_capsule` points along its axis. `terms_cost` adds them up as
    `rigid_fit_costs` does; a pose that moves a few capsules recomputes only theirs."""
    dist = capsule_distances(points, a, b, radius)
    samples = capsule_samples(a, b, per_capsule)
    far = depth_disagreement_m(
        samples, radius[:, None], depth_m, mask, project, tolerance_m, miss_m
    )
    return dist, far


def terms_cost(dist: np.ndarray, far: np.ndarray, clip_m: float) -> float:
    """`rigid_fit_costs` of one placement from its `capsule_terms`: the points' mean clipped
    distance to the nearest capsule (over every column of `dist`, a forearm's included) plus
    the mean depth disagreement of the capsules in `far` (the ones looked for), m."""
    near = np.minimum(np.maximum(dist.min(axis=1), 0.0), clip_m).mean()
    return float(near + far.mean())


def rigid_fit_costs(
    shape: HandShape,
    joints_hand: np.ndarray,
    rotations: np.ndarray,
    positions: np.ndarray,
    points: np.ndarray,
    depth_m: np.ndarray,
    mask: np.ndarray,
    project,
    clip_m: float,
    tolerance_m: float,
    miss_m: float,
    forearm: tuple[float, float] = (0.0, 0.0),
    per_capsule: int = 4,
    chunk: int = 16,
) -> np.ndarray:
    """Both-way disagreement (K,) m of one posed hand, `joints_hand` (21, 3) m in the hand
    frame, placed K ways (rotations (K, 3, 3), wrists positions (K, 3) camera m) with the
    observed hand: the mean clipped distance of the `points` (N, 3) to the model's capsules
    (`unexplained_m`) plus the `depth_disagreement_m` of `per_capsule` points along each
    capsule. `forearm` (radius, length) m adds a forearm (`model_capsules`) that explains
    points but is not looked for in the depth: the hand points run on past the wrist as far
    as the forearm cut leaves them, and a sleeve or the depth band may hide the arm. Points
    are moved into each placement's hand frame rather than the model out of it; `chunk`
    placements at a time bound the memory (chunk × N × capsules)."""
    a, b, r = model_capsules(shape, joints_hand)
    fa, fb, fr = model_capsules(shape, joints_hand, *forearm)
    samples = capsule_samples(a, b, per_capsule).reshape(-1, 3)
    s_r = np.repeat(r, per_capsule)
    out = np.empty(len(rotations))
    for k in range(0, len(rotations), chunk):
        rot, pos = rotations[k : k + chunk], positions[k : k + chunk]
        local = np.einsum("nj,kji->kni", points, rot) - np.einsum("kj,kji->ki", pos, rot)[:, None]
        d = surface_distance(local.reshape(-1, 3), fa, fb, fr).reshape(len(rot), -1)
        near = np.minimum(d, clip_m).mean(axis=1)
        cam = np.einsum("kij,sj->ksi", rot, samples) + pos[:, None]
        far = depth_disagreement_m(cam, s_r, depth_m, mask, project, tolerance_m, miss_m)
        out[k : k + chunk] = near + far
    return out


__all__ = [
    "capsule_distances",
    "capsule_samples",
    "capsule_terms",
    "depth_disagreement_m",
    "hand_pixels",
    "model_capsules",
    "rigid_fit_costs",
    "surface_distance",
    "terms_cost",
    "unexplained_m",
]
