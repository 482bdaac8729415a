"""Pose sequences shared by the evaluation, export, calibration and CLI tests: estimates written
by hand, the synthetic ground truths' constants and readers, frames made to look lost."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from hpe_cli.commands.export import UNIT_SCALE
from hpe_cli.export.bvh import AXES
from hpe_cli.io.pose_sequence import PoseWriter
from hpe_cli.model.profile import profile_from_json

TIPS = [4, 8, 12, 16, 20]
# hand frame → camera: the hand's +y up the image (camera −y), the back of the hand away
FACING_CAMERA = np.diag([1.0, -1.0, -1.0])


def facing_camera(points_hand: np.ndarray, distance_m: float = 0.6) -> np.ndarray:
    """Hand-frame points (..., 3) m in camera coordinates: the palm toward a camera
    `distance_m` away, the fingers up the image."""
    return points_hand @ FACING_CAMERA.T + np.array([0.0, 0.0, distance_m])


EST_SERIES = {
    "timestamps": ((), "f8", np.nan),
    "frame_status": ((), "u1", 1),
    "joints": ((21, 3), "f4", np.nan),
    "fingertips": ((5, 3), "f4", np.nan),
}


def write_estimate(path, joints, tips, status=None):
    n = len(tips)
    status = np.zeros(n, np.uint8) if status is None else status
    with PoseWriter(path, EST_SERIES, attrs={"kind": "estimate"}) as w:
        for i in range(n):
            w.append(
                {
                    "timestamps": i / 30,
                    "frame_status": status[i],
                    "joints": joints[i],
                    "fingertips": tips[i],
                }
            )
    return path


FPS = 4.0  # synth rate: 12 frames cover 2.75 s of each script
FRAMES = 12
CASES = [("gestures", "right"), ("rotate", "left")]


def joints_of(path: Path) -> np.ndarray:
    with h5py.File(path) as f:
        return f["joints"][:].astype(np.float64)


def to_camera(points: np.ndarray, up: str, units: str) -> np.ndarray:
    """BVH world points (…, 3) in `units` → camera metres."""
    return points / UNIT_SCALE[units] @ AXES[up]


def max_error_mm(points_m: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Largest joint error per frame (F,) in mm over the frames where /joints are known."""
    ok = np.isfinite(joints).all(axis=(1, 2))
    return 1000 * np.linalg.norm(points_m[ok] - joints[ok], axis=-1).max(axis=1)


def _lose(path: Path, frames: list[int], status: int = 1) -> None:
    """Make `frames` of a pose file look lost (NaN pose, the given status)."""
    with h5py.File(path, "r+") as f:
        for name in ("joints", "joint_angles", "global_rotation", "global_position"):
            d = f[name][:]
            d[frames] = np.nan
            f[name][:] = d
        s = f["frame_status"][:]
        s[frames] = status
        f["frame_status"][:] = s


def _truth(d):
    with h5py.File(d / "ground_truth.h5") as f:
        return profile_from_json(f.attrs["profile"]), f["joints"][:]
