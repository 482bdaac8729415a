"""The average hand scaled to a capture that never opens: what a fist or a pointing hand shows
of the hand's size, not the reach of a curled finger or a folded thumb."""

import numpy as np
import pytest

from hpe_cli.capture import open_capture
from hpe_cli.commands.calibrate import calibrate_capture
from hpe_cli.commands.synth import GROUND_TRUTH
from hpe_cli.io.pose_sequence import read_pose_sequence
from hpe_cli.model.anatomy import AVERAGE_HAND_BREADTH_MM
from hpe_cli.model.calibration import FrameCalibration, average_profile
from hpe_cli.model.hand_model import HandShape
from hpe_cli.model.params import ModelParams
from hpe_cli.pipeline.params import Params
from tests.synth_captures import random_hand


def _true_lengths(cap_dir) -> np.ndarray:
    """The rendered hand's finger lengths (5,) m, from the ground truth's profile."""
    return read_pose_sequence(cap_dir / GROUND_TRUTH, ("joints",)).profile.shape.finger_lengths


@pytest.mark.parametrize(
    ("script", "seed", "renderer", "distance_m"),
    [("fist-only", 4711, "capsules", 0.9), ("fist-only", 4713, "mesh", 0.7)],
)
def test_a_fist_scales_the_average_hand_by_its_palm_not_by_its_folded_thumb(
    tmp_path, script, seed, renderer, distance_m
):
    cap_dir = tmp_path / "cap"
    random_hand(cap_dir, script, seed, "right", distance_m, renderer)
    with open_capture(cap_dir) as cap:
        cal = calibrate_capture(cap, Params(), ModelParams(), "right", quiet=True, average="always")
    got = cal.profile.shape.finger_lengths
    err_mm = np.abs(got - _true_lengths(cap_dir)) * 1000
    # a fist shows no finger's length: the palm's width tells the hand's size within the
    # spread of finger length for a given breadth (about 7 %: 6 mm of a 90 mm finger)
    assert err_mm.mean() <= 10.0, (err_mm, cal.profile.quality)
    assert "palm width" in cal.profile.quality["scaled_by"]


def _frame(tips: np.ndarray, bends: np.ndarray, palm_r: float) -> FrameCalibration:
    return FrameCalibration(
        0,
        False,
        0.0,
        "fingers not spread",
        tips=tips,
        palm_center=np.zeros(3),
        palm_radius_m=palm_r,
        bends_deg=bends,
    )


def test_only_tips_that_reach_as_far_as_an_adults_stretched_finger_scale_the_hand():
    params = ModelParams()
    shape = HandShape.default()
    palm_r = 0.5 * 0.001 * AVERAGE_HAND_BREADTH_MM  # the palm of scale 1
    direction = np.array([0.0, -1.0, 0.0])
    # a thumb and a curled index in front of the palm, their paths straight: 45 mm from the
    # palm centre, less than any adult's stretched finger reaches
    tips = np.full((5, 3), np.nan)
    tips[0] = 0.045 * direction
    tips[1] = 0.045 * direction
    bends = np.array([5.0, 5.0, np.nan, np.nan, np.nan])
    frames = [_frame(tips, bends, palm_r) for _ in range(6)]
    prof = average_profile(frames, "right", params)
    assert prof.quality["scale"] == pytest.approx(1.0, abs=0.02)
    assert prof.quality["stretched_frames_per_finger"]["thumb"] == 0
    np.testing.assert_allclose(prof.shape.finger_lengths, shape.finger_lengths, rtol=0.03)


@pytest.mark.parametrize(
    ("script", "seed", "renderer", "hand", "distance_m"),
    [
        ("relaxed", 4715, "capsules", "left", 0.6),
        ("point-only", 4716, "mesh", "right", 0.8),
        ("fist-only", 4717, "mesh", "left", 0.7),
    ],
)
def test_the_average_hand_puts_its_knuckles_where_the_palm_circle_lies_on_a_hand(
    tmp_path, script, seed, renderer, hand, distance_m
):
    """The average hand hangs on the frame's palm circle: placed with the true orientation at
    each frame's palm centre, its four MCPs' mean lies within 3 mm of the true one across the
    palm (the circle sits toward the thumb, where the thenar widens the palm; with the circle
    centred between the bones, 2026-12-24, the MCPs lay 5.6-6.7 mm toward the thumb on these
    three captures)."""
    from scipy.spatial.transform import Rotation

    from hpe_cli.model.hand_model import forward_kinematics, wrist_for_palm_center
    from hpe_cli.pipeline.frame_pipeline import FramePipeline

    cap_dir = tmp_path / "cap"
    random_hand(cap_dir, script, seed, hand, distance_m, renderer)
    gt = read_pose_sequence(cap_dir / GROUND_TRUTH, ("joints", "global_rotation"))
    rot = Rotation.from_quat(gt.get("global_rotation")[:, [1, 2, 3, 0]]).as_matrix()
    with open_capture(cap_dir) as cap:
        cal = calibrate_capture(cap, Params(), ModelParams(), hand, quiet=True, average="always")
        shape = cal.profile.shape
        pipeline = FramePipeline(cap.camera, Params(), hand)
        mirror = np.diag([1.0 if hand == "right" else -1.0, 1.0, 1.0])
        off = []
        for frame in cap:
            res = pipeline.process_frame(frame)
            i = frame.index
            if res.pre is None:
                continue
            wrist = wrist_for_palm_center(shape, rot[i], res.pre.palm_center)
            joints, _ = forward_kinematics(shape, np.zeros(20), rot[i], wrist)
            d = joints[[5, 9, 13, 17]].mean(axis=0) - gt.joints[i, [5, 9, 13, 17]].mean(axis=0)
            off.append((d @ rot[i]) @ mirror)
    across = float(np.median(np.array(off)[:, 0])) * 1000
    assert abs(across) <= 3.0, across
