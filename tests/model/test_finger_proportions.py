"""One frame's finger lengths weighed against each other (calibration.fuse_finger_lengths)."""

import numpy as np

from hpe_cli.model.calibration import AVERAGE_FINGER_LENGTHS_M, fuse_finger_lengths
from hpe_cli.model.params import ModelParams


def test_consistent_lengths_barely_move():
    true = AVERAGE_FINGER_LENGTHS_M * 1.1 * np.array([1.0, 1.02, 0.98, 1.01, 0.99])
    fused = fuse_finger_lengths(true, ModelParams())
    assert np.abs(fused - true).max() < 0.002


def test_a_mismeasured_finger_is_replaced_by_what_the_others_say():
    true = AVERAGE_FINGER_LENGTHS_M * 0.9
    measured = true.copy()
    measured[0] -= 0.025  # a thumb measured 25 mm short (its MCP taken too far out)
    measured[3] += 0.02
    fused = fuse_finger_lengths(measured, ModelParams())
    assert abs(fused[0] - true[0]) < 0.003 and abs(fused[3] - true[3]) < 0.003
    assert np.abs(fused[[1, 2, 4]] - true[[1, 2, 4]]).max() < 0.001


def test_the_palm_breadth_pulls_fingers_all_seen_short_toward_the_hand_it_belongs_to():
    # a broad hand whose four finger webs were all seen 10 mm too far out (fingers touching
    # above them): each finger measured ~12 % short, the thumb right
    from hpe_cli.model.anatomy import AVERAGE_HAND_LENGTH_MM, length_given_breadth

    breadth = 0.09
    size = length_given_breadth(breadth)[0] / (0.001 * AVERAGE_HAND_LENGTH_MM)
    true = AVERAGE_FINGER_LENGTHS_M * size
    measured = true.copy()
    measured[1:] -= 0.01
    alone = fuse_finger_lengths(measured, ModelParams())
    with_breadth = fuse_finger_lengths(measured, ModelParams(), breadth)
    assert np.abs(alone[1:] - true[1:]).min() > 0.008  # the fingers agree with each other
    assert np.abs(with_breadth[1:] - true[1:]).max() < 0.006
    assert abs(with_breadth[0] - true[0]) < 0.003


def test_a_breadth_typical_of_the_measured_fingers_changes_nothing():
    from hpe_cli.model.anatomy import AVERAGE_HAND_LENGTH_MM, length_given_breadth

    breadth = 0.08
    size = length_given_breadth(breadth)[0] / (0.001 * AVERAGE_HAND_LENGTH_MM)
    true = AVERAGE_FINGER_LENGTHS_M * size
    fused = fuse_finger_lengths(true, ModelParams(), breadth)
    assert np.abs(fused - true).max() < 1e-6
