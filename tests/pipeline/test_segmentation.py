"""Finger segmentation (§2.2) on hand-made depth images: a palm disk with finger strips and a
forearm, flat at 0.6 m, through localise → preprocess → segment."""

import numpy as np
import pytest

from hpe_cli.core.camera import KINECT_V1
from hpe_cli.pipeline.localise import localise
from hpe_cli.pipeline.params import Params
from hpe_cli.pipeline.preprocess import preprocess
from hpe_cli.pipeline.segmentation import palm_plane, segment

CAM = KINECT_V1
Z = 0.6  # the hand's depth (m)
PALM = np.array([0.0, 0.0, Z])  # palm centre, on the optical axis
PALM_RADIUS = 0.04
FINGER_WIDTH = 0.016
FAR = 2.5  # the background, beyond Params().max_depth_m

# every pixel's (x, y) in metres on the plane z = Z
_V, _U = np.mgrid[: CAM.height, : CAM.width]
XY = np.stack([(_U - CAM.cx) * Z / CAM.fx, (_V - CAM.cy) * Z / CAM.fy], axis=-1)


def strip(start: np.ndarray, angle_deg: float, length: float, width: float) -> np.ndarray:
    """Pixels of a rectangle on the plane z = Z from `start` (x, y) along `angle_deg` (0 is
    up in the image, positive toward the image's right)."""
    a = np.radians(angle_deg)
    e = np.array([np.sin(a), -np.cos(a)])
    rel = XY - start
    along = rel @ e
    across = rel @ np.array([-e[1], e[0]])
    return (along >= 0) & (along <= length) & (np.abs(across) <= width / 2)


def hand(angles_deg, lengths):
    """Depth image of a palm disk (radius 4 cm) with one finger strip (1.6 cm wide) per angle,
    reaching `lengths` beyond the palm's rim, and a forearm (6 cm wide) down to the image's
    border; and each finger's pixels outside the palm disk."""
    palm = np.linalg.norm(XY - PALM[:2], axis=-1) <= PALM_RADIUS
    mask = palm | strip(PALM[:2], 180.0, 1.0, 0.06)
    fingers = []
    for a, length in zip(angles_deg, lengths, strict=True):
        e = np.array([np.sin(np.radians(a)), -np.cos(np.radians(a))])
        start = PALM[:2] + (PALM_RADIUS - 0.01) * e  # rooted inside the palm
        f = strip(start, a, length + 0.01, FINGER_WIDTH)
        fingers.append(f & ~palm)
        mask |= f
    depth = np.where(mask, Z, FAR).astype(np.float32)
    return depth, fingers


def segmented(depth):
    p = Params()
    loc = localise(depth, CAM, p)
    assert loc is not None
    pre = preprocess(depth, CAM, loc, p)
    assert pre is not None
    # the palm the stages found is the one drawn
    assert np.linalg.norm(pre.palm_surface - PALM) < 0.005
    assert pre.palm_radius_m == pytest.approx(PALM_RADIUS, abs=0.003)
    seg = segment(pre, CAM, p)
    assert seg is not None
    return seg


HANDS = {
    "five": ([-80, -40, 0, 40, 80], [0.06, 0.07, 0.08, 0.075, 0.065]),
    "four": ([-45, -10, 25, 60], [0.07, 0.08, 0.075, 0.065]),
    "two": ([-30, 30], [0.08, 0.07]),
    "one": ([10], [0.075]),
}


@pytest.mark.parametrize("name", HANDS)
def test_one_finger_cluster_per_finger_drawn(name):
    """A cluster for each finger: every point of a cluster lies on one finger, each finger has
    one cluster, and finger points lie beyond the palm radius from the palm centre."""
    depth, fingers = hand(*HANDS[name])
    seg = segmented(depth)
    assert seg.n_clusters == len(fingers)
    owners = []
    for c in range(seg.n_clusters):
        uv = seg.pixels[seg.cluster == c].astype(int)
        on = [f[uv[:, 1], uv[:, 0]] for f in fingers]
        owner = int(np.argmax([o.sum() for o in on]))
        assert on[owner].all(), f"cluster {c} leaves finger {owner}"
        owners.append(owner)
        dist = np.linalg.norm(seg.points[seg.cluster == c] - PALM, axis=1)
        assert dist.min() > PALM_RADIUS
    assert sorted(owners) == list(range(len(fingers)))
    # the palm's own points are no finger's
    uv = seg.pixels.astype(int)
    on_a_finger = np.any([f[uv[:, 1], uv[:, 0]] for f in fingers], axis=0)
    assert (seg.cluster[~on_a_finger] == -1).all()


def test_a_palm_without_fingers_has_no_finger_cluster():
    depth, _ = hand([], [])
    seg = segmented(depth)
    assert seg.n_clusters == 0 and (seg.cluster == -1).all()
    assert len(seg.points) > 100  # the palm is there


@pytest.mark.parametrize("gap_m, clusters", [(0.004, 1), (0.014, 2)])
def test_fingers_closer_than_the_cluster_tolerance_are_one_cluster(gap_m, clusters):
    """Two parallel fingers `gap_m` apart: closer than `cluster_tolerance_m` (8 mm) they are one
    cluster (the fingertip stage splits it by its second tip), farther apart two."""
    assert (gap_m < Params().cluster_tolerance_m) == (clusters == 1)
    offset = 0.5 * (FINGER_WIDTH + gap_m)
    palm = np.linalg.norm(XY - PALM[:2], axis=-1) <= PALM_RADIUS
    mask = palm | strip(PALM[:2], 180.0, 1.0, 0.06)
    for dx in (-offset, offset):
        mask |= strip(PALM[:2] + [dx, 0.0], 0.0, PALM_RADIUS + 0.075, FINGER_WIDTH)
    seg = segmented(np.where(mask, Z, FAR).astype(np.float32))
    assert seg.n_clusters == clusters


def _disc(normal: np.ndarray, radius_m: float, spacing_m: float, offset_m: float = 0.0):
    """Points (N, 3) m of a disc through PALM (moved `offset_m` along `normal`) with that
    normal, on a grid of `spacing_m`."""
    u = np.cross(normal, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    g = np.arange(-radius_m, radius_m + 1e-9, spacing_m)
    a, b = (x.ravel() for x in np.meshgrid(g, g))
    keep = a**2 + b**2 <= radius_m**2
    return PALM + offset_m * normal + a[keep, None] * u + b[keep, None] * v, a[keep], b[keep]


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two lines (either sign), degrees."""
    return float(
        np.degrees(np.arccos(min(abs(a @ b) / np.linalg.norm(a) / np.linalg.norm(b), 1.0)))
    )


def test_the_palm_plane_is_the_palm_not_the_fingers_curled_in_front_of_it():
    """A palm (radius 4 cm, tilted 25° from the camera) with curled fingers in front of its
    upper half (a slab 2.5 cm nearer, tilted another 30°) and Kinect-like depth noise: the
    palm's plane is within 3° of the palm's, where a least-squares plane through all the points
    is more than 8° off."""
    rng = np.random.default_rng(5)
    n = np.array([0.0, np.sin(np.radians(25)), -np.cos(np.radians(25))])
    palm, _, _ = _disc(n, PALM_RADIUS, 0.003)
    tilt = np.array([np.sin(np.radians(30)), 0.0, 0.0])
    front, a, _ = _disc((n + tilt) / np.linalg.norm(n + tilt), PALM_RADIUS, 0.003, 0.025)
    pts = np.concatenate([palm, front[a > 0.0]])
    pts[:, 2] += rng.normal(0.0, 0.0015, len(pts))
    q = pts - pts.mean(axis=0)
    least_squares = np.linalg.eigh(q.T @ q)[1][:, 0]
    assert _angle_deg(least_squares, n) > 8.0
    p = Params()
    normal, origin = palm_plane(pts, p.palm_plane_tolerance_m, p.palm_plane_samples)
    assert _angle_deg(normal, n) < 3.0
    assert abs((origin - PALM) @ n) < 0.003  # on the palm, not between it and the fingers
