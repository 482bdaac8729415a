"""The palm centre of a clawed or fisted mesh hand against the ground truth: the gaps that the
curled fingers and the thumb leave break up the palm, and the largest inscribed circle slid onto
the forearm (as wide as the fist) unless it is looked for near the end of the hand's thick part;
under a fist even there, unless the circle beyond the wrist is taken."""

import dataclasses

import numpy as np
import pytest

from hpe_cli.capture import open_capture
from hpe_cli.commands.synth import GROUND_TRUTH
from hpe_cli.io.pose_sequence import read_pose_sequence
from hpe_cli.pipeline.frame_pipeline import FramePipeline
from hpe_cli.pipeline.params import Params
from tests.synth_captures import random_hand


def _palm_errors_mm(cap, params: Params, hand: str = "right", across: bool = False) -> np.ndarray:
    """Per frame, the pipeline's palm centre's distance (mm) from the truth, or with `across`
    its distance across the viewing ray (what the image shows); NaN: no hand."""
    truth = read_pose_sequence(cap / GROUND_TRUTH).series("palm_center")
    c = open_capture(cap)
    tr = FramePipeline(c.camera, params, hand)
    err = []
    for i, fr in enumerate(c):
        r = tr.process_frame(fr)
        if r.pre is None or not np.isfinite(truth[i]).all():
            err.append(np.nan)
            continue
        d = r.pre.palm_center - truth[i]
        if across:
            ray = truth[i] / np.linalg.norm(truth[i])
            d = d - (d @ ray) * ray
        err.append(1000 * np.linalg.norm(d))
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


@pytest.mark.parametrize(
    ("seed", "hand", "distance_m"), [(4549, "right", 0.6), (4550, "left", 0.75)]
)
def test_a_fists_palm_centre_is_on_the_fist_not_on_a_forearm_as_wide(
    tmp_path, seed, hand, distance_m
):
    """Mesh hand (random anatomies) in a fist, whose forearm is as wide as the fist: across the
    viewing ray, the palm centre within 30 mm of the truth in at least 85 % of the frames
    (along it, the circle on the fist measures the curled fingers' depth in front of the
    palm). The largest inscribed circle (`_palm_peak` off: its ratio above 1) lies 45 mm or
    more off, on the forearm, in at least 40 % of them."""
    cap = tmp_path / "fist"
    random_hand(cap, "fist-only", seed, hand, distance_m, "mesh", max_frames=16)
    err = _palm_errors_mm(cap, Params(), hand, across=True)
    assert np.isfinite(err).all()
    assert np.mean(err <= 30) >= 0.85, err
    off = dataclasses.replace(Params(), palm_peak_ratio=1.01)
    largest = _palm_errors_mm(cap, off, hand, across=True)
    assert np.mean(largest > 45) >= 0.4, largest
