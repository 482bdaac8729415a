"""Model calibration (§2.5): MCP joints and finger lengths on open hands, a path's bend."""

import numpy as np
import pytest

from hpe_cli.model.calibration import path_bend_deg
from hpe_cli.model.hand_model import forward_kinematics
from hpe_cli.model.params import ModelParams
from tests.model.finger_paths import SHAPE, _angles, _path
from tests.pose_files import TIPS, _truth, facing_camera


@pytest.mark.parametrize("hand", ["right", "left"])
def test_mcp_detection_and_finger_lengths_on_open_hands(open_hands, hand):
    from hpe_cli.capture import open_capture
    from hpe_cli.model.calibration import calibrate_frame
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    d = open_hands[hand]
    truth, joints = _truth(d)
    cap = open_capture(d)
    tracker = FramePipeline(cap.camera, Params(), hand)
    errs, lengths = [], []
    for fr in cap:
        c = calibrate_frame(tracker.process(fr.depth_m), cap.camera, hand, ModelParams(), 0)
        if c.ok:
            errs.append(np.linalg.norm(c.mcps - joints[fr.index][[2, 5, 9, 13, 17]], axis=1))
            lengths.append(c.finger_lengths)
    assert len(errs) >= 5, "open hands should qualify"
    assert np.mean(errs, axis=0).max() < 0.010  # MCPs within 10 mm on average
    err = np.abs(np.median(lengths, axis=0) - truth.shape.finger_lengths)
    assert err.max() < 0.010, err


def test_path_bend_measures_a_fingers_flexion():
    straight = _path(forward_kinematics(SHAPE, _angles(0, 0, 0))[0], 1)
    bent = _path(forward_kinematics(SHAPE, _angles(10, 14, 9))[0], 1)
    assert path_bend_deg(straight) < 1.0
    # the MCP turns the whole path: what bends it are the PIP and DIP (14° + 9°); the
    # thirds' mean directions see a little less
    assert 17.0 < path_bend_deg(bent) < 24.0
    assert np.isnan(path_bend_deg(straight[:4]))


WRIST_BOUND_M = 0.015  # each anatomy's median wrist error
WRIST_MEAN_BOUND_M = 0.010  # their mean: the forearm cut's was 10.8 mm on these


@pytest.fixture(scope="module")
def random_open_hands(tmp_path_factory):
    """Three random adult hands of both sexes' range, open toward the camera, both sides."""
    from hpe_cli.commands.synth import write_synthetic

    out = []
    for seed, distance, hand in ((5201, 0.6, "right"), (5202, 0.75, "left"), (5203, 0.85, "right")):
        d = tmp_path_factory.mktemp("wrist") / str(seed)
        write_synthetic(
            d,
            script="calibration",
            seed=seed,
            hand=hand,
            distance_m=distance,
            max_frames=4,
            anatomy="random",
            renderer="capsules",
            wall=False,
        )
        out.append((d, hand))
    return out


def _calibrated_frames(d, hand: str) -> tuple[np.ndarray, list]:
    """The true joints (frames, 21, 3) m of capture `d` and `calibrate_frame` on each frame."""
    from hpe_cli.capture import open_capture
    from hpe_cli.model.calibration import calibrate_frame
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    _, joints = _truth(d)
    with open_capture(d) as cap:
        pipe = FramePipeline(cap.camera, Params(), hand)
        cals = [
            calibrate_frame(pipe.process(fr.depth_m), cap.camera, hand, ModelParams(), fr.index)
            for fr in cap
        ]
    return joints, cals


def test_the_calibrated_wrist_lies_at_the_true_wrist(random_open_hands):
    """The hand frame's origin (joint 0, the radiocarpal joint) of each calibrated frame, placed
    a palm length behind the knuckles, is near the true wrist whatever the anatomy; the palm
    circle's forearm cut, the former origin, is 9–13 mm off on these (10.8 mm on average) and
    several centimetres on broad hands whose fingers close up. The bound per anatomy is the
    bench's spread (bench/calibration.py: median 8 mm, worst 18–24 mm over 30 anatomies)."""
    medians = []
    for d, hand in random_open_hands:
        joints, cals = _calibrated_frames(d, hand)
        err = [np.linalg.norm(c.position - joints[c.index, 0]) for c in cals if c.ok]
        assert len(err) >= 2, (d.name, [c.reason for c in cals])
        assert np.median(err) < WRIST_BOUND_M, (d.name, np.round(np.array(err) * 1000, 1))
        medians.append(np.median(err))
    assert np.mean(medians) < WRIST_MEAN_BOUND_M, np.round(np.array(medians) * 1000, 1)


def test_the_calibrated_knuckles_lie_at_the_true_knuckles_depth(random_open_hands):
    """The MCPs of index…little lie a proximal phalanx's radius behind the skin seen at the
    webs: each anatomy's mean depth error (along the palm normal) is within 3 mm. A fixed
    12 mm put them 1.9–4.9 mm too deep on these (the mesh hand's: 6.5–7.9; 2.9–3.8 now)."""
    from hpe_cli.evaluation.calibration import mcp_error_parts

    for d, hand in random_open_hands:
        joints, cals = _calibrated_frames(d, hand)
        depth_mm = [mcp_error_parts(c.mcps, joints[c.index])[1:, 2] for c in cals if c.ok]
        assert len(depth_mm) >= 2, (d.name, [c.reason for c in cals])
        assert abs(np.mean(depth_mm)) < 3.0, (d.name, np.round(np.mean(depth_mm, axis=0), 1))


def test_the_calibrated_thumb_knuckle_lies_toward_the_thumbs_cmc(random_open_hands):
    """The thumb's MCP lies its measured length back from the tip toward the CMC of the
    average hand fitted to the four knuckles: each anatomy's median error is within 5 mm. Where
    the thumb's centred path enters the palm, the former MCP, it was 5.4–8.1 mm off on these
    (the path runs from the tip for the palm centre, inside the thumb's turn; 2.3–4.0 now)."""
    for d, hand in random_open_hands:
        joints, cals = _calibrated_frames(d, hand)
        err = [np.linalg.norm(c.mcps[0] - joints[c.index, 2]) for c in cals if c.ok]
        assert len(err) >= 2, (d.name, [c.reason for c in cals])
        assert np.median(err) < 0.005, (d.name, np.round(np.array(err) * 1000, 1))


def _arc_webs_camera(shift_m: float = 0.0):
    """The average hand's three finger webs and fingertips in a camera frame (palm facing the
    camera 0.6 m away, fingers up the image), the webs `shift_m` along the hand's axis."""
    from hpe_cli.model.calibration import _average_web_levels_m
    from hpe_cli.model.hand_model import HandShape

    shape = HandShape.default()
    joints, _ = forward_kinematics(shape, np.zeros(20))
    x = 0.5 * (shape.roots[1:-1, 0] + shape.roots[2:, 0])
    webs_h = np.stack([x, _average_web_levels_m(0.35) + shift_m, np.zeros(3)], axis=1)
    return facing_camera(webs_h), facing_camera(joints[TIPS])


def test_a_web_seen_up_the_finger_returns_to_the_knuckle_arc():
    from hpe_cli.model.calibration import arc_webs

    params = ModelParams()
    webs, tips = _arc_webs_camera(0.004)  # the whole arc 4 mm distal: nothing to say
    assert np.allclose(arc_webs(webs, tips, params), webs)
    touching = webs.copy()
    touching[1, 1] -= 0.015  # middle|ring seen 15 mm up the fingers (toward the tips)
    fixed = arc_webs(touching, tips, params)
    assert np.allclose(fixed[[0, 2]], webs[[0, 2]])
    back = np.linalg.norm(fixed[1] - webs[1])
    assert back <= params.web_arc_tolerance_m + 1e-3


@pytest.mark.parametrize(
    "pose, why",
    [("claw", ""), ("four", "fingers bent|thumb folded")],
)
def test_a_claw_or_a_folded_thumb_does_not_calibrate(tmp_path, pose, why):
    """Five tips show in a claw and in `four` (the thumb folded across the palm), but a claw's
    paths run over bent fingers and a folded thumb lies on the other side of the palm: such a
    frame would calibrate lengths 30 mm too long, or take a right hand for a left one (before
    the rules of `calibrate_frame` for them, `four` qualified here)."""
    from hpe_cli.capture import open_capture
    from hpe_cli.commands.synth import write_synthetic
    from hpe_cli.model.calibration import calibrate_frame
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    script = tmp_path / "pose.toml"
    script.write_text(
        f'fps = 10\n[[key]]\nt = 0.0\npose = "{pose}"\n[[key]]\nt = 0.3\npose = "{pose}"\n'
    )
    cap_dir = tmp_path / "cap"
    write_synthetic(
        cap_dir, script=str(script), seed=4001, anatomy="random", distance_m=0.5, wall=False
    )
    with open_capture(cap_dir) as cap:
        pipe = FramePipeline(cap.camera, Params(), "right")
        cals = [
            calibrate_frame(pipe.process_frame(fr), cap.camera, "right", ModelParams(), fr.index)
            for fr in cap
        ]
    assert not any(c.ok for c in cals), [(c.index, c.reason) for c in cals]
    import re

    assert not why or any(re.search(why, c.reason) for c in cals), [c.reason for c in cals]


def _drawn_hand(middle_px: float) -> tuple[np.ndarray, np.ndarray]:
    """A silhouette (ROI mask) of a palm and five straight fingers 14 px wide, their tips
    (5, 2) px thumb … little, the middle finger `middle_px` long; the gaps between the
    fingers reach down to the palm's top edge at v = 120."""
    import cv2

    mask = np.zeros((240, 240), np.uint8)
    cv2.rectangle(mask, (70, 120), (170, 200), 1, -1)
    bases = [(75, 175), (80, 125), (106, 125), (132, 125), (158, 125)]
    dirs = np.array([[-0.8, -0.6], [-0.25, -1.0], [-0.05, -1.0], [0.12, -1.0], [0.3, -1.0]])
    lengths = [50.0, 70.0, middle_px, 72.0, 55.0]
    tips = []
    for (u, v), d, n in zip(bases, dirs, lengths, strict=True):
        d = d / np.linalg.norm(d)
        end = (int(round(u + d[0] * n)), int(round(v + d[1] * n)))
        cv2.line(mask, (u, v), end, 1, 14)
        tips.append(np.array(end, np.float64) - 4.0 * d)  # a tip a little inside the end
    return mask.astype(bool), np.array(tips)


@pytest.mark.parametrize("middle_px", [72.0, 64.0])
def test_every_finger_gap_is_found_even_where_the_hull_skips_a_fingertip(middle_px):
    """The convexity defects give one gap per pair of adjacent fingers while every fingertip
    is a corner of the hull; a middle finger shorter than its neighbours' line (a tilted hand,
    a far one) is not, and the gaps beside it are the deepest contour points below the line
    between each pair of tips. Both ways the four webs lie at the foot of their gaps."""
    from hpe_cli.model.calibration import find_defects

    mask, tips = _drawn_hand(middle_px)
    px_per_m = 1000.0  # 1 mm a pixel
    d = find_defects(mask, (0, 0), tips, px_per_m, ModelParams())
    assert d is not None
    # each web at the palm's top edge between its two fingers' bases, within a few pixels
    assert np.all(np.abs(d.webs_px[1:, 1] - 120) <= 6), d.webs_px
    between = np.array([93.0, 119.0, 145.0])
    assert np.all(np.abs(d.webs_px[1:, 0] - between) <= 8), d.webs_px
    if middle_px < 70:
        # without the search below the line the gaps beside the middle finger are missed
        strict = ModelParams(max_tip_inside_hull_m=0.0)
        assert find_defects(mask, (0, 0), tips, px_per_m, strict) is None


def test_a_frame_whose_fingers_bend_does_not_calibrate(tmp_path):
    """A relaxed hand curling its fingers still shows five tips and the gaps between them, but
    the knuckles placed on straight lines back from bent fingers tilt the hand: each frame
    refused for its bend that would qualify without the rule puts the wrist more than 30 mm
    off (45–57 mm here), while the frames that qualify put it within 15 mm on the median. A
    capture that never opens (`no-open`, design seed 7231) had only such a frame qualify, and
    was tracked 70.6 mm off with it."""
    from hpe_cli.capture import open_capture
    from hpe_cli.model.calibration import calibrate_frame
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params
    from tests.synth_captures import random_hand

    d = random_hand(tmp_path / "relaxed", "relaxed", 4520, "left", 0.6, "mesh")
    _, joints = _truth(d)
    unlimited = ModelParams(max_calibration_bend_deg=180.0)
    with open_capture(d) as cap:
        pipe = FramePipeline(cap.camera, Params(), "left")
        results = [pipe.process_frame(fr) for fr in cap]
        cals = [
            calibrate_frame(r, cap.camera, "left", ModelParams(), i) for i, r in enumerate(results)
        ]
        bent = [c.index for c in cals if c.reason.startswith("fingers bent")]
        assert bent, [(c.index, c.reason) for c in cals]
        unbent = [calibrate_frame(results[i], cap.camera, "left", unlimited, i) for i in bent]
    # without the rule, some of them qualify (the others fail a later one)
    off = [np.linalg.norm(c.position - joints[c.index, 0]) for c in unbent if c.ok]
    assert off and min(off) > 0.030, np.round(np.array(off) * 1000)
    err = [np.linalg.norm(c.position - joints[c.index, 0]) for c in cals if c.ok]
    assert len(err) >= 3 and np.median(err) < WRIST_BOUND_M, np.round(np.array(err) * 1000)


def test_five_tips_whose_thumb_no_gap_tells_are_refused_for_that(open_hands):
    """A frame whose five tips the identity could not order by the thumb's gap says so, not
    "5 of 5 fingers found"."""
    from dataclasses import replace

    from hpe_cli.capture import open_capture
    from hpe_cli.model.calibration import calibrate_frame
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    cap = open_capture(open_hands["right"])
    res = FramePipeline(cap.camera, Params(), "right").process(cap.frame(0).depth_m)
    assert calibrate_frame(res, cap.camera, "right", ModelParams()).ok
    unsure = replace(res, identity=replace(res.identity, confident=False))
    c = calibrate_frame(unsure, cap.camera, "right", ModelParams())
    assert not c.ok and c.reason == "no gap tells which finger is the thumb"


def test_an_open_hand_whose_thumb_lies_close_to_the_palm_calibrates(tmp_path):
    """An open hand whose thumb stretches close beside the palm (its tip 1.5–1.8 palm radii
    from the palm centre in the palm's plane, 45–100° round from the hand's axis like any
    stretched thumb's) calibrates, its thumb measured within 8 mm: a rule of 1.8 radii alone
    took such thumbs for folded and refused a broad hand's every frame. A thumb folded across
    the palm lies 100–170° round (`four`, test above)."""
    from hpe_cli.capture import open_capture
    from hpe_cli.model.calibration import calibrate_frame
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params
    from tests.synth_captures import random_hand

    d = random_hand(tmp_path / "open", "calibration", 5224, "right", 0.8, "capsules", max_frames=4)
    truth, _ = _truth(d)
    radius_only = ModelParams(min_thumb_reach_palm_ratio=1.8, max_thumb_angle_deg=180.0)
    with open_capture(d) as cap:
        pipe = FramePipeline(cap.camera, Params(), "right")
        results = [pipe.process_frame(fr) for fr in cap]
        cals = [
            calibrate_frame(r, cap.camera, "right", ModelParams(), i) for i, r in enumerate(results)
        ]
        old = [
            calibrate_frame(r, cap.camera, "right", radius_only, i) for i, r in enumerate(results)
        ]
    assert all(c.ok for c in cals), [(c.index, c.reason) for c in cals]
    assert sum(c.reason == "thumb folded across the palm" for c in old) >= len(old) / 2
    thumb = np.median([c.finger_lengths[0] for c in cals])
    assert abs(thumb - truth.shape.finger_lengths[0]) < 0.008, thumb
    # where some frame shows the thumb out of the palm, the profile is made of those
    from hpe_cli.model.calibration import combine

    out = ModelParams().stretched_thumb_reach_palm_ratio
    reach = [c.thumb_reach for c in cals]
    assert min(reach) < out <= max(reach), reach  # here 1.5–1.8: one frame shows it out
    _, used = combine(cals, "right", ModelParams())
    assert used and all(c.thumb_reach >= out for c in used), reach
    assert all(c.reason.startswith("thumb close") for c in cals if c.thumb_reach < out)
