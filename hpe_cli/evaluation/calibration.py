"""A calibration against ground truth: finger lengths and knuckle (MCP) positions.

The profile's finger lengths (MCP → tip, metres) are compared with the ground truth's
`/finger_lengths`; each calibrated frame's MCPs (the thumb's MCP and the four fingers' MCPs,
camera metres) with that frame's ground-truth joints 2, 5, 9, 13, 17, and its wrist (the hand
frame's origin, where the profile's initial pose puts it) with joint 0. Errors in millimetres.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hpe_cli.io.pose_sequence import read_pose_sequence
from hpe_cli.model.hand_model import FINGERS

MCP_JOINTS = np.array([2, 5, 9, 13, 17])  # thumb MCP, index … little MCP


@dataclass
class CalibrationError:
    """Signed finger-length errors (5,) mm (estimate − truth), MCP distance errors (5,) mm
    and the wrist's distance error (mm) (medians over the frames used)."""

    finger_length_mm: np.ndarray
    mcp_mm: np.ndarray
    wrist_mm: float = float("nan")
    mcp_parts_mm: np.ndarray | None = None  # (5, 3) signed: axis, across, depth (mcp_error_parts)

    def to_dict(self) -> dict:
        return {
            "finger_length_mm": dict(
                zip(FINGERS, np.round(self.finger_length_mm, 2).tolist(), strict=True)
            ),
            "mcp_mm": dict(zip(FINGERS, np.round(self.mcp_mm, 2).tolist(), strict=True)),
            "wrist_mm": round(float(self.wrist_mm), 2),
            **(
                {}
                if self.mcp_parts_mm is None
                else {
                    "mcp_parts_mm": dict(
                        zip(FINGERS, np.round(self.mcp_parts_mm, 2).tolist(), strict=True)
                    )
                }
            ),
        }


def mcp_error_parts(mcps: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """The MCP errors `mcps` (5, 3) m − the truth's (joints (21, 3) m, camera coordinates)
    along three orthogonal directions of the true hand, (5, 3) mm: its axis (wrist → middle
    MCP, + toward the fingers), across the palm (+ toward the little finger's MCP) and the
    palm's normal (+ away from the camera: a knuckle placed too deep)."""
    axis = joints[9] - joints[0]
    axis /= np.linalg.norm(axis)
    across = joints[17] - joints[5]
    across -= (across @ axis) * axis
    across /= np.linalg.norm(across)
    normal = np.cross(axis, across)
    if normal @ joints[9] < 0:
        normal = -normal
    e = (mcps - joints[MCP_JOINTS]) * 1000.0
    return np.stack([e @ axis, e @ across, e @ normal], axis=1)


def calibration_error(profile, used, truth: str | Path) -> CalibrationError:
    """Errors of `profile` (model.profile.Profile) and of the frames it was made from (`used`,
    model.calibration.FrameCalibration list) against the ground truth file `truth`."""
    import h5py

    with h5py.File(truth, "r") as f:
        true_lengths = f["finger_lengths"][:].astype(np.float64)
    gt = read_pose_sequence(truth, ("joints",))
    fl = (profile.shape.finger_lengths - true_lengths) * 1000.0
    errs = [np.linalg.norm(c.mcps - gt.joints[c.index, MCP_JOINTS], axis=1) * 1000.0 for c in used]
    wrist = [np.linalg.norm(c.position - gt.joints[c.index, 0]) * 1000.0 for c in used]
    parts = np.median([mcp_error_parts(c.mcps, gt.joints[c.index]) for c in used], axis=0)
    return CalibrationError(fl, np.median(errs, axis=0), float(np.median(wrist)), parts)
