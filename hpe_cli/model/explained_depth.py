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
    shape: HandShape, joints: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Capsules (a (M, 3), b (M, 3), radius (M,)) m of the model posed as `joints` (21, 3): the
    three moving bones of each chain with their flesh radii, and the palm as a capsule from
    the wrist to each root (thumb CMC, MCPs) of half the palm's thickness."""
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
    return np.concatenate(a), np.concatenate(b), np.concatenate([np.asarray(x, float) for x in r])


def surface_distance(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, radius: np.ndarray
) -> np.ndarray:
    """Distance (N,) m of each point (N, 3) to the nearest capsule's surface (0 inside)."""
    ab = b - a  # (M, 3)
    ap = points[:, None, :] - a[None, :, :]  # (N, M, 3)
    t = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    d = np.linalg.norm(ap - t[..., None] * ab[None], axis=-1) - radius[None, :]
    return np.maximum(d.min(axis=1), 0.0)


def unexplained_m(shape: HandShape, joints: np.ndarray, points: np.ndarray, clip_m: float) -> float:
    """Mean distance (m) of the observed points (N, 3) to the model posed as `joints`, each
    clipped at `clip_m` (a point of the forearm or of clutter costs no more than that)."""
    if not len(points) or not np.isfinite(joints).all():
        return float("nan")
    a, b, r = model_capsules(shape, joints)
    return float(np.minimum(surface_distance(points, a, b, r), clip_m).mean())


__all__ = ["model_capsules", "surface_distance", "unexplained_m"]
