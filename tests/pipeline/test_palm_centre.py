"""The palm centre of a clawed mesh hand against the ground truth: the gaps that the curled
fingers and the thumb leave break up the palm, and the largest inscribed circle slid onto the
forearm (as wide as the fist) unless it is looked for near the end of the hand's thick part."""

import dataclasses

import numpy as np

from hpe_cli.capture import open_capture
from hpe_cli.commands.synth import GROUND_TRUTH
from hpe_cli.io.pose_sequence import read_pose_sequence
from hpe_cli.pipeline.frame_pipeline import FramePipeline
from hpe_cli.pipeline.params import Params
from tests.synth_captures import random_hand


def _palm_errors_mm(cap, params: Params) -> np.ndarray:
    """Per frame, the pipeline's palm centre's distance (mm) from the truth; NaN: no hand."""
    truth = read_pose_sequence(cap / GROUND_TRUTH).series("palm_center")
    c = open_capture(cap)
    tr = FramePipeline(c.camera, params, "right")
    err = []
    for i, fr in enumerate(c):
        r = tr.process_frame(fr)
        ok = r.pre is not None and np.isfinite(truth[i]).all()
        err.append(1000 * np.linalg.norm(r.pre.palm_center - truth[i]) if ok else np.nan)
    return np.array(err)


def test_a_claws_palm_centre_is_on_the_palm_not_the_forearm(tmp_path):
    """Mesh hand (random anatomy, seed 3000) at 0.77 m, claw-pinch frames 12–19: the claw's
    palm centre within 25 mm of the truth in all but one frame (it was 50–60 mm off, on the
    wrist, with the circle searched within hand_reach_m of the fingertips only)."""
    cap = tmp_path / "claw"
    random_hand(cap, "claw-pinch", 3000, "right", 0.77, "mesh", max_frames=20)
    claw = slice(12, 20)
    err = _palm_errors_mm(cap, Params())[claw]
    assert np.isfinite(err).all()
    assert np.sum(err > 25) <= 1, err
    old = _palm_errors_mm(cap, dataclasses.replace(Params(), palm_reach_m=1.0))[claw]
    assert np.sum(old > 45) >= 4, old  # the forearm, without the restriction
