"""Frames before the model's start are filled by tracking backward from it, and only those."""

import numpy as np
import pytest

from hpe_cli.capture import open_capture
from hpe_cli.commands.synth import GROUND_TRUTH, write_synthetic
from hpe_cli.io.pose_sequence import read_pose_sequence
from hpe_cli.model.backward_tracking import BackwardFill
from hpe_cli.model.calibration import average_profile
from hpe_cli.model.hand_model import TIP_JOINTS
from hpe_cli.model.model_tracker import ModelTracker
from hpe_cli.model.params import ModelParams
from hpe_cli.pipeline.frame_pipeline import FramePipeline
from hpe_cli.pipeline.params import Params

PALM = [0, *(TIP_JOINTS[1:] - 3)]  # the wrist and the MCPs of index … little

# away, then pointing (one stretched finger: no fresh start), then an open hand (the start)
SCRIPT = """fps = 10
[[key]]
t = 0.0
pose = "point"
visible = false
[[key]]
t = 0.2
pose = "point"
visible = false
[[key]]
t = 0.3
pose = "point"
[[key]]
t = 0.8
pose = "point"
rotate = [0, 8, 0]
[[key]]
t = 1.3
pose = "open"
[[key]]
t = 1.6
pose = "open"
"""


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    root = tmp_path_factory.mktemp("backward")
    script = root / "enter-pointing.toml"
    script.write_text(SCRIPT)
    cap_dir = root / "cap"
    write_synthetic(cap_dir, script=str(script), seed=4301, anatomy="random", wall=False)
    gt = read_pose_sequence(cap_dir / GROUND_TRUTH)
    with open_capture(cap_dir) as cap:
        pipeline = FramePipeline(cap.camera, Params(), "right")
        frames = [(pipeline.process_frame(fr), fr.timestamp_s) for fr in cap]
        profile = average_profile([], "right", ModelParams(), camera=cap.camera)
        camera = cap.camera
    runs = {}
    # a start needs four fingers here: the pointing hand's knuckles give the pipeline three
    # candidates, and fitting three a start could take them
    params = ModelParams(min_fingers_for_detection=4)
    for n in (0, params.max_backward_frames):
        fill = BackwardFill(ModelTracker(profile, params, camera), n)
        out = [tf for res, t in frames for tf in fill.push(res, t)] + fill.flush()
        runs[n] = out
    return gt, frames, runs


def test_every_frame_comes_out_once_and_in_order(tracked):
    _, frames, runs = tracked
    for out in runs.values():
        assert [tf.t_s for tf in out] == [t for _, t in frames]


def test_the_frames_before_the_start_get_joints_by_tracking_backward(tracked):
    gt, frames, runs = tracked
    forward, filled = runs[0], runs[ModelParams().max_backward_frames]
    start = next(i for i, tf in enumerate(forward) if tf.model.rotation is not None)
    hand = np.isfinite(gt.joints).all(axis=(1, 2))
    waited = [i for i in range(start) if hand[i] and frames[i][0].pre is not None]
    assert len(waited) >= 3  # the pointing frames the forward model could not start on
    for i in waited:
        assert filled[i].backward and filled[i].model.rotation is not None
        err = np.linalg.norm(filled[i].model.joints - gt.joints[i], axis=-1) * 1000
        # the palm is tracked: wrist and knuckles near the truth, not just some pose
        assert err[PALM].mean() < 30.0, (i, err[PALM])
    # no hand in view: nothing is filled there
    for i in np.flatnonzero(~hand[:start]):
        assert not filled[i].backward and filled[i].model.rotation is None


def test_the_frames_from_the_start_on_are_those_of_forward_tracking(tracked):
    _, _, runs = tracked
    forward, filled = runs[0], runs[ModelParams().max_backward_frames]
    start = next(i for i, tf in enumerate(forward) if tf.model.rotation is not None)
    for a, b in zip(forward[start:], filled[start:], strict=True):
        assert a.model.status == b.model.status and not b.backward
        np.testing.assert_allclose(a.model.joints, b.model.joints, rtol=0, atol=1e-9)
