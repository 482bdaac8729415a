"""`track`: stream a capture through the pipeline into an HDF5 pose sequence."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from hpe_cli.capture.base import Capture
from hpe_cli.io.pose_file import FRAME_STATUS, PoseWriter
from hpe_cli.model.hand_model import ANGLE_NAMES, JOINT_NAMES, PARENTS, TIP_JOINTS
from hpe_cli.model.params import ModelParams
from hpe_cli.model.profile import Profile
from hpe_cli.pipeline.params import Params
from hpe_cli.pipeline.tracker import FrameResult, Tracker

log = logging.getLogger("hpe")
MAX_CANDIDATES = 8

TRACK_SERIES = {
    "timestamps": ((), "f8", np.nan),
    "frame_status": ((), "u1", FRAME_STATUS["no_hand"]),
    "fingertips": ((5, 3), "f4", np.nan),
    "joints": ((21, 3), "f4", np.nan),
    "palm_center": ((3,), "f4", np.nan),
    "carpus": ((3,), "f4", np.nan),
    "palm_radius": ((), "f4", np.nan),
    "palm_normal": ((3,), "f4", np.nan),
    "palm_center_px": ((2,), "f4", np.nan),
    "carpus_px": ((2,), "f4", np.nan),
    "candidates": ((MAX_CANDIDATES, 3), "f4", np.nan),
    "paths/offsets": ((5, 2), "i8", 0),
}
# Added when the model runs (a profile was given or calibrated from the capture).
MODEL_SERIES = {
    "joint_angles": ((20,), "f4", np.nan),
    "global_position": ((3,), "f4", np.nan),
    "global_rotation": ((4,), "f4", np.nan),
    "fingers_measured": ((5,), "bool", False),
    "alignment_case": ((5,), "u1", 0),
    "icp_fitness": ((), "f4", np.nan),
    "icp_rmse": ((), "f4", np.nan),
}


def record_of(res: FrameResult, timestamp: float, writer: PoseWriter) -> dict:
    """The per-frame record of a pipeline result; appends its paths to /paths/points."""
    rec: dict = {"timestamps": timestamp, "frame_status": FRAME_STATUS[res.status]}
    if res.pre is None:
        return rec
    pre = res.pre
    joints = np.full((21, 3), np.nan)
    joints[TIP_JOINTS] = res.fingertips
    joints[0] = pre.carpus
    cand = np.full((MAX_CANDIDATES, 3), np.nan)
    if res.tips is not None and len(res.tips.tips):
        cand[: len(res.tips.tips)] = res.tips.tips[:MAX_CANDIDATES]
    offsets = np.zeros((5, 2), np.int64)
    for f, path in enumerate(res.paths):
        if path is not None and len(path):
            offsets[f] = (writer.extend("paths/points", path.astype(np.float32)), len(path))
    rec.update(
        fingertips=res.fingertips,
        joints=joints,
        palm_center=pre.palm_center,
        carpus=pre.carpus,
        palm_radius=pre.palm_radius_m,
        palm_center_px=pre.palm_px,
        carpus_px=pre.carpus_px,
        candidates=cand,
        **{"paths/offsets": offsets},
    )
    if res.seg is not None:
        rec["palm_normal"] = res.seg.palm_normal
    return rec


def model_record(mf) -> dict:
    """The model's part of a frame record (hpe_cli.model.tracking.ModelFrame)."""
    rec = {"frame_status": FRAME_STATUS[mf.status]}
    if mf.rotation is None:
        if mf.status == "no_hand":  # the model rejected what the pipeline found
            rec.update(fingertips=np.full((5, 3), np.nan), joints=np.full((21, 3), np.nan))
        return rec
    rec.update(
        joints=mf.joints,
        fingertips=mf.fingertips,
        joint_angles=mf.angles,
        global_position=mf.position,
        global_rotation=mf.quaternion,
        fingers_measured=mf.measured,
        alignment_case=mf.cases,
        icp_fitness=mf.icp_fitness,
        icp_rmse=mf.icp_rmse_m,
    )
    return rec


def auto_profile(
    cap: Capture,
    params: Params,
    model_params: ModelParams,
    hand: str | None,
    quiet: bool,
    hints: dict[int, tuple[float, float, float]] | None = None,
) -> Profile | None:
    """Calibrate on the capture's own best frames (as `calibrate` does); None if none
    qualifies."""
    from hpe_cli.calibrate import calibrate_capture, summary_lines
    from hpe_cli.errors import HpeError

    log.info("no --profile: calibrating on the capture's best frames (a first pass)")
    try:
        profile, used, _ = calibrate_capture(
            cap, params, model_params, hand, name="auto", quiet=quiet, hints=hints
        )
    except HpeError as e:
        log.warning("%s; tracking fingertips only", str(e).split("; ")[0])
        return None
    for line in summary_lines(profile, used):
        log.info("%s", line)
    return profile


def run_track(
    cap: Capture,
    out: Path,
    params: Params,
    hand: str | None = "right",
    hints: dict[int, tuple[float, float, float]] | None = None,
    force: bool = False,
    quiet: bool = False,
    profile: Profile | None = None,
    model_params: ModelParams | None = None,
    model: bool = True,
) -> dict:
    """Track every frame of `cap` into `out`; returns a summary (frames, with hand, tips).

    With `model` the hand model runs from `profile`, or from a profile calibrated on the
    capture itself when `profile` is None; without one the output holds fingertips only.
    `hand` None: the profile's, or the one its calibration tells by the thumb's side (right
    when it cannot).
    """
    from hpe_cli.errors import HpeError
    from hpe_cli.progress import Progress

    model_params = model_params or ModelParams()
    if not model:
        profile = None
    profile_source = "file" if profile is not None else None
    if model and profile is None:
        profile = auto_profile(cap, params, model_params, hand, quiet, hints)
        profile_source = "calibrated from the capture" if profile is not None else None
    if hand is None:
        hand = profile.hand if profile is not None else "right"
        if profile is None:
            log.warning("no --hand: taking it for a right hand (give --hand left if not)")
    if profile is not None and profile.hand != hand:
        raise HpeError(f"{cap.path}: the profile is of a {profile.hand} hand, not a {hand} one")
    if profile is not None:
        import open3d  # noqa: F401  (a second to import: before the frames, not inside one)
    tracker = Tracker(cap.camera, params, hand)
    attrs = {
        "kind": "estimate",
        "source": str(cap.path),
        "source_kind": cap.kind,
        "camera": cap.camera.to_dict(),
        "hand": hand,
        "params": params.to_dict(),
        "model": "hand model" if profile is not None else "fingertips only",
    }
    static = {"joint_names": np.array(JOINT_NAMES), "skeleton_parents": PARENTS.astype(np.int16)}
    series = dict(TRACK_SERIES)
    mtracker = None
    if profile is not None:
        from hpe_cli.model.tracking import ModelTracker

        mtracker = ModelTracker(profile, model_params, cap.camera)
        series.update(MODEL_SERIES)
        attrs.update(
            profile=profile.to_dict(),
            profile_source=profile_source,
            model_params=model_params.to_dict(),
        )
        static.update(
            joint_angle_names=np.array(ANGLE_NAMES),
            bone_lengths=profile.shape.bone_lengths().astype(np.float32),
            finger_lengths=profile.shape.finger_lengths.astype(np.float32),
        )
    n = len(cap)
    progress = Progress(n, quiet=quiet)
    with_hand = tips_total = reinit = 0
    t0 = time.monotonic()
    with PoseWriter(
        out, series, static, attrs, force=force, ragged={"paths/points": ((3,), "f4")}
    ) as w:
        try:
            for fr in cap:
                res = tracker.process_frame(fr, hints)
                rec = record_of(res, fr.timestamp_s, w)
                if mtracker is not None:
                    mf = mtracker.update(res, fr.timestamp_s)
                    rec.update(model_record(mf))
                    reinit += mf.status == "reinitialised"
                elif res.found and model:
                    rec["frame_status"] = FRAME_STATUS["fingertips_only"]
                w.append(rec)
                if res.found:
                    with_hand += 1
                    tips_total += int(np.isfinite(res.fingertips[:, 0]).sum())
                progress.update(extra=f"{tips_total / max(with_hand, 1):.1f} tips/frame")
        finally:
            progress.close()
    return {
        "frames": w.n,
        "with_hand": with_hand,
        "tips_per_frame": tips_total / with_hand if with_hand else 0.0,
        "reinitialised": reinit,
        "model": mtracker is not None,
        "seconds": time.monotonic() - t0,
    }
