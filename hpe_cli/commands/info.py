"""`hpe info`: what the tool sees in a capture (kind, camera, frames, timing, depth range)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hpe_cli.capture.base import Capture
from hpe_cli.capture.open import CaptureRequest


@dataclass
class CaptureInfo:
    """The facts `hpe info` prints (pixels, metres, seconds); None where there is no depth."""

    source: str
    path: str
    frames: int
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_unit_m: float
    fps: float
    duration_s: float
    depth_min_m: float | None
    depth_max_m: float | None
    missing_frames: int
    camera_source: str

    def to_dict(self) -> dict:
        return asdict(self)


def summarize(cap: Capture) -> CaptureInfo:
    """Stream every frame of an open capture once and collect its facts."""
    n = len(cap)
    times = np.array([cap.timestamp(i) for i in range(n)], dtype=np.float64)
    lo, hi, missing = math.inf, -math.inf, 0
    for fr in cap:
        if fr.missing:
            missing += 1
            continue
        valid = fr.depth_m[fr.depth_m > 0]
        if valid.size:
            lo = min(lo, float(valid.min()))
            hi = max(hi, float(valid.max()))
    dt = np.diff(times)
    dt = dt[dt > 0]
    fps = float(1.0 / np.median(dt)) if dt.size else cap.fps
    duration = float(times[-1] - times[0]) + 1.0 / fps if n else 0.0
    c = cap.camera
    return CaptureInfo(
        source=cap.kind,
        path=str(cap.path),
        frames=n,
        width=c.width,
        height=c.height,
        fx=c.fx,
        fy=c.fy,
        cx=c.cx,
        cy=c.cy,
        depth_unit_m=c.depth_unit_m,
        fps=round(fps, 6),
        duration_s=round(duration, 6),
        depth_min_m=lo if math.isfinite(lo) else None,
        depth_max_m=hi if math.isfinite(hi) else None,
        missing_frames=missing,
        camera_source=getattr(cap, "camera_source", "unknown"),
    )


def run_info(capture: CaptureRequest) -> CaptureInfo:
    """Open `capture` and summarise it."""
    with capture.open() as cap:
        return summarize(cap)


def what_is(path: str | Path) -> str:
    """What `hpe info` describes at `path`: "poses" (an hpe pose sequence, HDF5), "profile"
    (a calibration profile, JSON) or "capture" (anything else: the capture readers decide)."""
    p = Path(path)
    if not p.is_file():
        return "capture"
    with p.open("rb") as fh:
        head = fh.read(8)
    if head == b"\x89HDF\r\n\x1a\n":
        import h5py

        from hpe_cli.core.hdf5 import attr_str
        from hpe_cli.io.pose_sequence import FORMAT_NAME

        try:
            with h5py.File(p, "r") as f:
                fmt = attr_str(f.attrs.get("format", ""))
        except OSError:
            return "capture"  # the capture reader says what is wrong with it
        return "poses" if fmt == FORMAT_NAME else "capture"
    if p.suffix.lower() == ".json":
        return "profile"
    return "capture"


def describe_poses(path: str | Path) -> dict:
    """The facts of a pose sequence: frames, statuses, what it holds, where it came from."""
    from hpe_cli.io.pose_sequence import FRAME_STATUS, read_pose_sequence

    p = Path(path)
    seq = read_pose_sequence(p, ("timestamps", "frame_status", "joints", "fingertips"))
    a = seq.attrs
    names = {code: name for name, code in FRAME_STATUS.items()}
    counts = {
        names.get(int(c), str(int(c))): int(n)
        for c, n in zip(*np.unique(seq.status, return_counts=True), strict=True)
    }
    joints, tips, t = seq.get("joints"), seq.get("fingertips"), seq.get("timestamps")
    model_joints = (
        int(np.isfinite(joints[:, 1:4]).all(axis=(1, 2)).sum()) if joints is not None else 0
    )
    n_tips = int(np.isfinite(tips[:, :, 0]).sum()) if tips is not None else 0
    timed = t is not None and len(t) > 0 and bool(np.isfinite(t[[0, -1]]).all())
    duration = float(t[-1] - t[0]) if timed else None
    prof = a.get("profile")
    profile = None
    if isinstance(prof, dict):
        profile = {
            "name": prof.get("name"),
            "hand": prof.get("hand"),
            "finger_lengths_mm": {
                k: round(float(v) * 1000, 1) for k, v in prof.get("finger_lengths_m", {}).items()
            },
        }
    return {
        "kind": "pose sequence",
        "path": str(p),
        "content": a.get("kind", "unknown"),
        "complete": bool(a.get("complete", True)),
        "frames": int(seq.frames),
        "statuses": counts,
        "frames_with_21_joints": model_joints,
        "fingertips_per_frame": round(n_tips / max(int(seq.frames), 1), 3),
        "model": a.get("model", "unknown"),
        "hand": a.get("hand"),
        "source": a.get("source"),
        "profile_source": a.get("profile_source"),
        "profile": profile,
        "duration_s": round(duration, 6) if duration is not None else None,
        "tool_version": a.get("tool_version"),
        "created": a.get("created"),
    }


def describe_profile(path: str | Path) -> dict:
    """The facts of a calibration profile: hand, lengths, quality, source."""
    from hpe_cli.model.hand_model import FINGERS
    from hpe_cli.model.profile import load_profile

    prof = load_profile(path)
    shape = prof.shape
    return {
        "kind": "calibration profile",
        "path": str(path),
        "name": prof.name,
        "hand": prof.hand,
        "created": prof.created,
        "finger_lengths_mm": {
            f: round(float(v) * 1000, 1) for f, v in zip(FINGERS, shape.finger_lengths, strict=True)
        },
        "palm_radius_mm": round(float(shape.extra["palm_r"]) * 1000, 1)
        if "palm_r" in shape.extra
        else None,
        "source": prof.source,
        "quality": prof.quality,
    }
