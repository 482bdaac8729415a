"""The per-frame pipeline against the ground truth of synthetic frames, and real SR305 frames."""

import numpy as np
import pytest

from hpe_cli.capture import open_capture
from hpe_cli.core.camera import KINECT_V1
from hpe_cli.pipeline.frame_pipeline import FramePipeline
from hpe_cli.pipeline.params import Params
from hpe_cli.synth.raycast import LABEL_FOREARM
from hpe_cli.synth.script import parse_script
from tests.pipeline.synthetic_frames import _frames

CASES = [  # seed, distance (m), scale, hand
    (101, 0.5, 1.0, "right"),
    pytest.param(
        102,
        0.65,
        0.85,
        "left",
        marks=pytest.mark.xfail(
            strict=True,
            reason="known: with the sensor's widened finger bases the inscribed palm circle "
            "sits at the knuckles in one frame (palm centre 47 mm off; tips are fine)",
        ),
    ),
    (103, 0.8, 1.15, "right"),  # two touching fingers: one cluster, split by its second tip
    (104, 0.6, 1.0, "left"),
    (105, 0.7, 0.95, "right"),
]


@pytest.mark.parametrize("seed,distance,scale,hand", CASES)
def test_open_hand_stages_against_ground_truth(seed, distance, scale, hand):
    frames = _frames("calibration", 4, seed, distance, scale, hand, step=10)
    tr = FramePipeline(KINECT_V1, Params(), hand)
    found = 0
    for fr in frames:
        r = tr.process(fr.depth_m)
        assert r.status == "ok"
        gt = fr.truth
        # §2.1 palm centre and carpus
        assert np.linalg.norm(r.pre.palm_center - gt["palm_center"]) < 0.015
        assert np.linalg.norm(r.pre.carpus - gt["joints"][0]) < 0.025
        # the forearm is cut: no forearm pixel 3 cm or more beyond the carpus stays
        u0, v0, u1, v1 = r.pre.roi
        lab = fr.label[v0:v1, u0:u1]
        vv, uu = np.nonzero(r.pre.mask & (lab == LABEL_FOREARM))
        if len(uu):
            beyond = (np.stack([uu + u0, vv + v0], 1) - r.pre.carpus_px) @ r.pre.forearm_dir
            px3cm = 0.03 * KINECT_V1.fx / r.pre.palm_surface[2]
            assert beyond.max() < px3cm
        # §2.2 one cluster per extended finger
        assert r.seg.n_clusters == 5
        # §2.3 tips in their slots, within 20 mm of the visible true tips
        vis = gt["visible"][[4, 8, 12, 16, 20]]
        err = np.linalg.norm(r.fingertips - gt["fingertips"], axis=1)
        found += int(np.sum(vis & (err < 0.02)))
        assert np.nanmean(np.where(vis, err, np.nan)) < 0.012
    assert found >= 0.95 * 5 * len(frames)


def test_frames_without_a_hand_and_missing_frames():
    tr = FramePipeline(KINECT_V1, Params(), "right")
    assert tr.process(np.zeros((480, 640), np.float32)).status == "no_hand"
    wall = np.full((480, 640), 2.5, np.float32)
    assert tr.process(wall).status == "no_hand"
    hidden = parse_script("[[key]]\nt = 0\nvisible = false\n[[key]]\nt = 0.1\n", "x")
    fr = _frames(hidden, 1, 0, 0.6, 1.0, "right")[0]
    assert tr.process(fr.depth_m).status == "no_hand"  # body and head only
    assert tr.process(fr.depth_m, missing=True).status == "missing_frame"
    # and the next frame with a hand is found again
    good = _frames("calibration", 1, 5, 0.6, 1.0, "right")[0]
    r = tr.process(good.depth_m)
    assert r.status == "ok"
    assert np.linalg.norm(r.pre.palm_center - good.truth["palm_center"]) < 0.015


def test_hand_at_the_image_border():
    parsed = parse_script("[[key]]\nt = 0\nmove = [0.26, 0.0, 0.0]\n[[key]]\nt = 0.1\n", "x")
    fr = _frames(parsed, 1, 3, 0.6, 1.0, "right")[0]
    u = KINECT_V1.project(fr.truth["fingertips"])[:, 0]
    assert u.max() > 639, "part of the hand is outside the image"
    r = FramePipeline(KINECT_V1, Params(), "right").process(fr.depth_m)
    assert r.status == "ok"
    assert np.linalg.norm(r.pre.palm_center - fr.truth["palm_center"]) < 0.02
    vis = fr.truth["visible"][[4, 8, 12, 16, 20]]
    err = np.linalg.norm(r.fingertips - fr.truth["fingertips"], axis=1)
    assert np.all(err[vis & np.isfinite(err)] < 0.02)


def test_real_sr305_open_palms_give_a_hand_and_its_tips(sr305_open):
    cap = open_capture(sr305_open)
    tr = FramePipeline(cap.camera, Params(), "right")
    counts = []
    for fr in cap:  # as `hpe track` runs: one tracker over the sequence
        r = tr.process(fr.depth_m)
        assert r.status == "ok"
        assert 0.025 < r.pre.palm_radius_m < 0.06
        counts.append(int(np.isfinite(r.fingertips[:, 0]).sum()))
    assert sum(c == 5 for c in counts) >= 7, counts
    assert min(counts) >= 4, counts


@pytest.mark.parametrize("recheck", [True, False])
def test_a_lock_taken_on_the_forearm_end_moves_to_the_hand_a_fresh_search_finds(tmp_path, recheck):
    """A pointing hand raised above a whole forearm in view (design seed 7210): in the first
    four frames the forearm's free lower end shows nearly as many thin parts as the hand's
    end (57 and 69 on the search grid in frame 0), so the nearer end is taken, the forearm's.
    Searched near the previous palm, that end keeps giving a palm circle with candidate tips:
    without the re-check of the lock (`recheck=False`, the control) the whole capture is
    tracked on the forearm, about 0.2 m from the palm."""
    from hpe_cli.commands.synth import GROUND_TRUTH, write_synthetic
    from hpe_cli.io.pose_sequence import read_pose_sequence

    cap = tmp_path / "point"
    write_synthetic(
        cap,
        script="point-only",
        seed=7210,
        hand="left",
        distance_m=0.67,
        fps=10.0,
        max_frames=12,
        anatomy="random",
        wall=False,
    )
    gt = read_pose_sequence(cap / GROUND_TRUTH).joints
    palm_gt = gt[:, [0, 5, 9, 13, 17]].mean(axis=1)  # wrist and MCPs: the palm's middle
    capture = open_capture(cap)
    params = Params() if recheck else Params(lock_recheck_frames=0)
    tr = FramePipeline(capture.camera, params, "left")
    off = []
    for fr in capture:
        r = tr.process_frame(fr)
        assert r.status == "ok"
        off.append(np.linalg.norm(r.pre.palm_center - palm_gt[fr.index]))
    off = np.array(off)
    assert off[0] > 0.15  # the first frame takes the forearm's end, either way
    if recheck:
        # a decisive search by frame 4, checked every lock_recheck_frames tracked frames
        moved = 4 + params.lock_recheck_frames
        assert np.all(off[moved:] < 0.05)  # the palm circle vs the middle of wrist and MCPs
    else:
        assert np.all(off > 0.15)
