"""The model tracker's global pose on captures where the frame's own palm circle goes wrong
(on the forearm of a tilted hand, under a fist): the tracked palm must not follow it."""

import dataclasses

import numpy as np
import pytest

from hpe_cli.capture.open import CaptureRequest
from hpe_cli.commands.synth import GROUND_TRUTH
from hpe_cli.commands.track import run_track
from hpe_cli.io.pose_sequence import read_pose_sequence
from hpe_cli.pipeline.params import Params
from tests.synth_captures import random_hand

MCP = [5, 9, 13, 17]
# the pipeline's largest inscribed circle as the palm's, even on a forearm as wide as a fist
# (preprocess._palm_peak off): the circle on the forearm these tests are about
LARGEST = dataclasses.replace(Params(), palm_peak_ratio=1.01)


@pytest.mark.parametrize(
    ("script", "seed", "distance_m", "frames"),
    [
        # relaxed fingers curl toward the camera and the forearm enters the hand's depth band:
        # from frame 11 the palm circle lies on the forearm, 100 mm from the palm
        ("relaxed", 3002, 0.77, 16),
        # a fist with the thumb across it, close to the camera: from frame 9 the palm circle
        # lies on the forearm and the fist's knuckles fit as fingertips of a palm there
        ("hidden", 3000, 0.5, 14),
    ],
)
def test_the_palm_stays_on_the_hand_when_the_palm_circle_jumps_to_the_forearm(
    tmp_path, script, seed, distance_m, frames
):
    """The palm ICP keeps fitting the hand while the frame's palm circle jumps to the forearm;
    a re-initialisation from that circle had put the model's knuckles 90 mm off for the rest
    of the capture. The fitted palm stays unless the detection explains clearly more
    fingers: the knuckles (MCPs) stay within 30 mm of the truth on every frame."""
    cap = tmp_path / "cap"
    random_hand(cap, script, seed, "right", distance_m, "mesh", max_frames=frames)
    out = tmp_path / "poses.h5"
    run_track(CaptureRequest(cap), out, LARGEST, quiet=True)
    est = read_pose_sequence(out).joints[:, MCP]
    gt = read_pose_sequence(cap / GROUND_TRUTH).joints[:, MCP]
    err = np.linalg.norm(est - gt, axis=2).mean(axis=1)
    assert np.isfinite(err).all()
    assert err.max() < 0.03, np.round(err * 1000)


def test_the_palm_does_not_slide_along_itself_while_the_fingers_bend(tmp_path):
    """`relaxed` (open → relaxed → bent → open): point-to-plane ICP of a smooth palm hardly
    pins where along its plane the palm lies, and frame after frame the fitted palm slid
    toward the fingers (the wrist 26 mm off on average). Pulled a little toward the frame's
    detected palm centre each frame, as its turn is, the wrist stays within 15 mm on average,
    less than two thirds of the error without that pull."""
    from hpe_cli.model.params import ModelParams

    cap = tmp_path / "cap"
    random_hand(cap, "relaxed", 6000, "right", 0.5, "capsules")
    gt = read_pose_sequence(cap / GROUND_TRUTH).joints[:, 0]
    err = {}
    for gain in (ModelParams().detection_gain, 0.0):
        out = tmp_path / f"gain-{gain}.h5"
        run_track(
            CaptureRequest(cap), out, quiet=True, model_params=ModelParams(detection_gain=gain)
        )
        est = read_pose_sequence(out).joints[:, 0]
        err[gain] = float(np.linalg.norm(est - gt, axis=1).mean())
    pulled, free = err[ModelParams().detection_gain], err[0.0]
    assert pulled < 0.015, err
    assert pulled < 2 / 3 * free, err


def test_a_detection_that_more_fingers_fit_overrides_a_pose_the_depth_cannot_tell_from_it(
    tmp_path,
):
    """A relaxed mesh hand (random anatomy, left, 0.7 m) starts turned over in its first
    frame (84 mm off): a flat open hand fits the depth about as well either way up (13.1
    and 13.7 mm), so the depth must not keep the tracked pose against a detection that all
    five fingers fit unless it disagrees with the depth clearly more
    (`override_depth_margin_m`): from the second frame on, the joints lie within 30 mm on
    average (with no margin, frames 1 and 2 stayed 83 mm off)."""
    cap = tmp_path / "cap"
    random_hand(cap, "relaxed", 7101, "left", 0.7, "mesh")
    out = tmp_path / "poses.h5"
    run_track(CaptureRequest(cap), out, quiet=True)  # calibrated on all its frames
    est = read_pose_sequence(out).joints
    gt = read_pose_sequence(cap / GROUND_TRUTH).joints
    err = np.linalg.norm(est - gt, axis=2).mean(axis=1)
    assert np.isfinite(err).all()
    assert err[1:3].max() < 0.03, np.round(err * 1000)


def test_a_hand_is_not_turned_over_onto_fewer_of_its_fingertips(tmp_path):
    """A relaxed mesh hand (random anatomy, right, 0.5 m) whose five fingers all fit its
    detected pose, with its thumb calibrated 20° closer to the fingers and its CMC 25 mm off
    (15 mm out, 20 mm toward the wrist; with a calibration that took the thumb's axis from its
    own points, 12° and 20 mm off, the first frames were tracked turned over, 179° and 69 mm
    off, 2026-12-24): turned over, the model fits three of the fingertips, yet its curled
    thumb and little finger lie over the depth better by more than `side_margin_m` (6.8
    against 8.0 mm). The other face is taken only where it fits as many fingertips: the
    start keeps the detected one."""
    from dataclasses import replace

    from hpe_cli.capture import open_capture
    from hpe_cli.commands.calibrate import calibrate_capture
    from hpe_cli.model.global_pose import wrist_for_palm_center
    from hpe_cli.model.model_tracker import ModelTracker
    from hpe_cli.model.params import ModelParams
    from hpe_cli.model.rotations import matrices_about
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    cap_dir = tmp_path / "cap"
    random_hand(cap_dir, "relaxed", 7100, "right", 0.5, "mesh")
    with open_capture(cap_dir) as cap:
        profile = calibrate_capture(cap, Params(), ModelParams(), "right").profile
        shape = profile.shape
        roots, frames = shape.roots.copy(), shape.base_frames.copy()
        frames[0] = matrices_about(np.array([0.0, 0.0, 1.0]), np.deg2rad([-20.0]))[0] @ frames[0]
        roots[0] += [-0.015, -0.02, 0.0]
        tracker = ModelTracker(
            replace(profile, shape=replace(shape, roots=roots, base_frames=frames)),
            ModelParams(),
            cap.camera,
        )
        pipeline = FramePipeline(cap.camera, Params(), "right")
        res = [pipeline.process_frame(fr, None) for fr in cap][2]
    rot, pos = tracker._detected(res, None)
    alt = rot @ np.diag([-1.0, 1.0, -1.0])
    alt_pos = tracker._shifted(
        res, alt, wrist_for_palm_center(tracker.shape, alt, res.pre.palm_center)
    )
    far, n_fit = tracker._unexplained(res, rot, pos)
    far_alt, n_fit_alt = tracker._unexplained(res, alt, alt_pos)
    # the depth alone would turn it over; the fingertips it fits keep it
    assert far_alt < far - ModelParams().side_margin_m, (far, far_alt)
    assert n_fit_alt < n_fit, (n_fit, n_fit_alt)
    side, _ = tracker._better_side(res, rot, pos)
    assert np.allclose(side, rot)


def test_a_fist_after_a_failed_icp_is_held_rather_than_restarted_on_the_forearm(tmp_path):
    """`hidden`'s fist (a right mesh hand at 0.77 m, random anatomy 9402, one of the seeds
    `bench/accuracy.py --first-seed 9400` reports), its palm circle the largest (`LARGEST`):
    the palm ICP fails as the hand closes, and the fist's knuckles around a palm circle on
    the forearm count as four stretched fingers, enough for a fresh detection. That restart
    put the wrist 72–93 mm off for the fist's eight frames (joints 74.8 mm; 60.7 over the
    capture). The detection fits the depth worse than the held pose, which is kept and steps
    toward the depth instead: the wrist within 25 mm on each of those frames (5–17 mm;
    joints 14.3, 19.8 over the capture; 4–7 mm since the fit start's polish). Without that
    check, the fit a re-initialisation from a detection tries (`fit_instead`, 2026-12-24)
    also keeps the wrist within 25 mm (14–19). The held pose is held here (`held_fit` off):
    fitted to the depth instead, as by default since 2026-12-25, the fist's last two frames
    move their wrists 31–35 mm off (the depth fit's optimum lies toward the camera of a mesh
    fist). With the circle on the fist (`_palm_peak`) no detection comes, and by default the
    capture's joints are 18.2 mm off (25.8 with the largest circle, 2026-12-25)."""
    from hpe_cli.model.params import ModelParams

    cap = tmp_path / "cap"
    random_hand(cap, "hidden", 9402, "right", 0.7666666666666666, "mesh")
    gt = read_pose_sequence(cap / GROUND_TRUTH)
    fist = (gt.timestamps >= 1.0) & (gt.timestamps <= 1.7)
    wrist = {}
    # an override margin no detection exceeds turns the check off
    for name, params in {
        "check": ModelParams(held_fit=False),
        "fit": ModelParams(override_depth_margin_m=1.0, held_fit=False),
        "none": ModelParams(override_depth_margin_m=1.0, fit_instead=False, held_fit=False),
    }.items():
        out = tmp_path / f"{name}.h5"
        run_track(CaptureRequest(cap), out, LARGEST, hand="right", quiet=True, model_params=params)
        joints = read_pose_sequence(out).joints[fist]
        wrist[name] = np.linalg.norm(joints[:, 0] - gt.joints[fist, 0], axis=-1) * 1000
    assert fist.sum() == 8
    assert (wrist["check"] < 25.0).all(), wrist
    assert (wrist["fit"] < 25.0).all(), wrist
    assert (wrist["none"] > 50.0).all(), wrist
