"""The distance of observed hand points to a posed model's surface."""

import numpy as np

from hpe_cli.model.explained_depth import model_capsules, surface_distance, unexplained_m
from hpe_cli.model.hand_model import HandShape, forward_kinematics


def _surface_points(shape, joints, rng, n=400):
    """Points on the capsules' surfaces (camera m)."""
    a, b, r = model_capsules(shape, joints)
    k = rng.integers(0, len(r), n)
    t = rng.uniform(0, 1, n)
    axis = a[k] + t[:, None] * (b[k] - a[k])
    d = rng.normal(size=(n, 3))
    ab = (b[k] - a[k]) / np.linalg.norm(b[k] - a[k], axis=1, keepdims=True)
    d -= (d * ab).sum(1, keepdims=True) * ab
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return axis + r[k, None] * d, a, b, r


def test_points_on_the_model_are_explained_and_points_off_it_by_their_distance():
    rng = np.random.default_rng(3)
    shape = HandShape.default()
    joints, _ = forward_kinematics(shape, np.zeros(20), np.eye(3), np.array([0.0, 0.0, 0.6]))
    pts, a, b, r = _surface_points(shape, joints, rng)
    assert surface_distance(pts, a, b, r).max() < 1e-9
    # a point well away from every capsule: its distance to the nearest surface
    far = joints[12] + np.array([0.0, 0.0, -0.05])  # 5 cm in front of the middle fingertip
    d = surface_distance(far[None], a, b, r)[0]
    assert abs(d - (0.05 - shape.radii[2, 2])) < 1e-3
    # the mean, clipped: clutter costs no more than the clip
    got = unexplained_m(shape, joints, np.vstack([pts, far[None]]), 0.01)
    assert abs(got - 0.01 / (len(pts) + 1)) < 1e-9


def test_a_mirrored_hand_explains_a_curled_hand_worse_than_the_hand_itself():
    rng = np.random.default_rng(4)
    right = HandShape.default(side="right")
    left = HandShape.default(side="left")
    curl = np.zeros(20)
    curl[4:] = np.tile(np.deg2rad([60, 0, 70, 47]), 4)  # index…little curled toward the palm
    pos = np.array([0.0, 0.0, 0.6])
    joints, _ = forward_kinematics(left, curl, np.eye(3), pos)
    pts, *_ = _surface_points(left, joints, rng)
    # the right hand turned to show the same silhouette: 180° about the hand's axis
    turn = np.diag([-1.0, 1.0, -1.0])
    mirrored, _ = forward_kinematics(right, curl, turn, pos)
    own = unexplained_m(left, joints, pts, 0.03)
    other = unexplained_m(right, mirrored, pts, 0.03)
    assert own < 1e-9 and other > 0.005
