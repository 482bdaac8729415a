"""A calibration's knuckle errors split along the true hand's directions."""

import numpy as np

from hpe_cli.evaluation.calibration import MCP_JOINTS, mcp_error_parts
from hpe_cli.model.hand_model import HandShape, forward_kinematics
from tests.pose_files import facing_camera


def _hand_in_camera() -> np.ndarray:
    """The average right hand's 21 joints (m), palm toward a camera 0.6 m away, fingers up."""
    return facing_camera(forward_kinematics(HandShape.default(), np.zeros(20))[0])


def test_a_knuckle_error_is_told_apart_along_the_finger_across_the_palm_and_in_depth():
    joints = _hand_in_camera()
    mcps = joints[MCP_JOINTS].copy()
    mcps[1, 1] -= 0.004  # the index MCP 4 mm up the image: toward the fingertips
    mcps[2, 2] += 0.006  # the middle MCP 6 mm farther from the camera: too deep
    mcps[4, 0] -= 0.003  # the little MCP 3 mm toward the index (image −x for a right hand)
    parts = mcp_error_parts(mcps, joints)
    assert np.allclose(parts[[0, 3]], 0.0)
    assert parts[1, 0] > 3.5 and abs(parts[1, 2]) < 0.5  # along the hand's axis
    assert parts[2, 2] > 5.5 and abs(parts[2, 0]) < 0.6  # in depth, away from the camera
    assert parts[4, 1] < -2.9 and abs(parts[4, 2]) < 0.3  # across, toward the index
    # the three directions are orthogonal: the parts keep the error's length
    assert np.allclose(
        np.linalg.norm(parts, axis=1), np.linalg.norm(mcps - joints[MCP_JOINTS], axis=1) * 1000
    )
