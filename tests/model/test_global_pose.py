"""The global pose by palm ICP: a known motion recovered, a turn too fast refused, a bad fit
reported."""

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from hpe_cli.model.global_pose import register, template_normals
from hpe_cli.model.params import ModelParams


def _palm_cloud(rng: np.random.Generator) -> np.ndarray:
    """A palm-like surface in the hand frame: an elliptic patch, cupped, with the thenar
    eminence on the thumb's side and the pads below the fingers along its distal edge."""
    u, v = rng.uniform(-1, 1, (2, 4000))
    keep = u**2 + v**2 <= 1
    x, y = 0.04 * u[keep], 0.045 + 0.045 * v[keep]
    z = -0.013 + 0.004 * (1 - u[keep] ** 2 - v[keep] ** 2)
    z -= 0.012 * np.exp(-((x + 0.022) ** 2 + (y - 0.025) ** 2) / 0.018**2)  # thenar
    z -= 0.006 * np.exp(-((y - 0.082) ** 2) / 0.008**2)  # finger pads
    return np.stack([x, y, z], axis=1)


def test_icp_recovers_a_known_rigid_motion():
    rng = np.random.default_rng(5)
    template = _palm_cloud(rng)
    r0 = Rotation.from_euler("xyz", [180, 0, 0], degrees=True).as_matrix()
    p0 = np.array([0.02, -0.01, 0.6])
    motion = Rotation.from_euler("xyz", [4, -6, 8], degrees=True).as_matrix()
    r1, p1 = motion @ r0, p0 + np.array([0.008, -0.005, 0.006])  # turned about the wrist
    seen = _palm_cloud(rng) @ r1.T + p1 + rng.normal(0, 0.0008, (1, 3))
    res = register(template, seen, r0, p0, ModelParams(), template_normals(template))
    assert res.ok, res.reason
    ang = np.degrees(np.arccos(np.clip((np.trace(res.rotation.T @ r1) - 1) / 2, -1, 1)))
    assert ang < 1.0
    assert np.linalg.norm(res.position - p1) < 0.002


def test_icp_refuses_a_turn_faster_than_a_hand_turns():
    """A palm tilted 10° between two frames 1/30 s apart (300°/s) is refused when hands are
    taken to turn at most 180°/s, with the reason; 0.2 s apart (50°/s) the same tilt is
    taken. ICP itself recovers the tilt either way."""
    rng = np.random.default_rng(7)
    template = _palm_cloud(rng)
    r0 = Rotation.from_euler("xyz", [180, 0, 0], degrees=True).as_matrix()
    p0 = np.array([0.0, 0.0, 0.6])
    tilt = Rotation.from_euler("y", 10, degrees=True).as_matrix()
    centre = r0 @ template.mean(axis=0) + p0
    r1, p1 = tilt @ r0, tilt @ (p0 - centre) + centre
    seen = _palm_cloud(rng) @ r1.T + p1
    params = dataclasses.replace(ModelParams(), icp_max_turn_deg_s=180.0)
    normals = template_normals(template)
    fast = register(template, seen, r0, p0, params, normals, dt_s=1 / 30)
    assert not fast.ok and "turned" in fast.reason
    slow = register(template, seen, r0, p0, params, normals, dt_s=0.2)
    assert slow.ok, slow.reason
    assert np.linalg.norm(slow.position - p1) < 0.002


def test_icp_reports_a_bad_fit():
    rng = np.random.default_rng(6)
    template = _palm_cloud(rng)
    other = rng.uniform(-0.1, 0.1, (800, 3)) + [0, 0, 0.6]
    res = register(template, other, np.eye(3), np.array([0, 0, 0.6]), ModelParams())
    assert not res.ok and "fitness" in res.reason


def _posed_hand(side: str, flex_deg: np.ndarray):
    """A default hand posed at 0.6 m, turned, with its finger tips (5, 3) camera m."""
    from hpe_cli.model.hand_model import HandShape, forward_kinematics

    shape = HandShape.default(1.1, side)
    rot = Rotation.from_euler("xyz", [20, -15, 160], degrees=True).as_matrix()
    pos = np.array([0.03, 0.05, 0.6])
    angles = np.zeros(20)
    angles[2::4] = np.deg2rad(flex_deg)  # PIP flexion per chain
    angles[3::4] = np.deg2rad(flex_deg) * 2 / 3
    joints, _ = forward_kinematics(shape, angles, rot, pos)
    return shape, rot, pos, joints[4::4]


def test_stretch_shift_moves_a_misplaced_hand_until_its_straightest_finger_is_straight():
    from hpe_cli.model.global_pose import stretch_shift

    for side in ("right", "left"):
        # index and middle straight, ring and little curled: the straight ones decide
        shape, rot, pos, tips = _posed_hand(side, np.array([0.0, 0.0, 0.0, 60.0, 80.0]))
        for dy in (-0.03, -0.01, 0.0, 0.02):
            placed = pos - dy * rot[:, 1]  # the palm circle slid by −dy along the hand
            got = stretch_shift(shape, rot, placed, tips[1:], max_shift_m=0.05, min_fingers=2)
            assert abs(got - dy) < 1e-6, (side, dy, got)


def test_stretch_shift_is_identity_free_clipped_and_needs_enough_fingers():
    from hpe_cli.model.global_pose import stretch_shift

    shape, rot, pos, tips = _posed_hand("right", np.zeros(5))
    # the tips in any order: the same shift
    assert abs(stretch_shift(shape, rot, pos, tips[[4, 1, 3, 2]], 0.05, 2)) < 1e-6
    # far off: clipped
    assert stretch_shift(shape, rot, pos - 0.2 * rot[:, 1], tips[1:], 0.04, 2) == 0.04
    # one tip (or NaN rows only) is not enough
    assert stretch_shift(shape, rot, pos - 0.02 * rot[:, 1], tips[1:2], 0.05, 2) == 0.0
    assert stretch_shift(shape, rot, pos, np.full((3, 3), np.nan), 0.05, 2) == 0.0


def test_icp_ends_the_same_on_the_same_frame_while_another_thread_loads_the_cpu():
    # a multi-threaded reduction sums in an order that depends on the load: open3d's ICP runs
    # on one thread, so the same palm points always give the same pose, bit for bit
    import threading

    import open3d as o3d

    rng = np.random.default_rng(7)
    template = _palm_cloud(rng)
    normals = template_normals(template)
    r0 = Rotation.from_euler("xyz", [180, 0, 0], degrees=True).as_matrix()
    p0 = np.array([0.0, 0.0, 0.6])
    motion = Rotation.from_euler("xyz", [3, -4, 5], degrees=True).as_matrix()
    seen = (template @ (motion @ r0).T + p0 + [0.004, -0.003, 0.002])[::2]
    seen = seen + rng.normal(0.0, 0.001, seen.shape)
    first = register(template, seen, r0, p0, ModelParams(), normals)
    assert o3d.utility.get_max_threads() == 1
    stop = threading.Event()

    def busy() -> None:
        a = rng.normal(size=(300, 300))
        while not stop.is_set():
            a = np.tanh(a @ a.T * 1e-3)

    load = threading.Thread(target=busy)
    load.start()
    try:
        again = [register(template, seen, r0, p0, ModelParams(), normals) for _ in range(10)]
    finally:
        stop.set()
        load.join()
    for r in again:
        assert np.array_equal(r.rotation, first.rotation)
        assert np.array_equal(r.position, first.position)
