"""`hpe track`: stream a capture through the per-frame pipeline and the hand model into an HDF5
pose sequence (formats/pose_sequence.md)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hpe_cli.capture.base import Capture
from hpe_cli.capture.open import CaptureRequest
from hpe_cli.capture.read_ahead import read_ahead
from hpe_cli.core.errors import HpeError
from hpe_cli.core.output import check_output, lock_output
from hpe_cli.io.pose_sequence import (
    ALIGNMENT_CASE,
    FRAME_STATUS,
    MAX_CANDIDATES,
    MODEL_SERIES,
    TRACK_SERIES,
    PoseWriter,
)
from hpe_cli.model.hand_model import ANGLE_NAMES, JOINT_NAMES, PARENTS, TIP_JOINTS
from hpe_cli.model.params import ModelParams
from hpe_cli.model.profile import Profile
from hpe_cli.pipeline.frame_pipeline import FramePipeline, FrameResult
from hpe_cli.pipeline.params import Params

log = logging.getLogger("hpe")

Hints = dict[int, tuple[float, float, float]]


@dataclass
class TrackResult:
    """What `run_track` wrote: frame counts, tips per frame with a hand, model restarts."""

    out: Path
    frames: int
    with_hand: int
    tips_per_frame: float
    reinitialised: int
    model: bool
    seconds: float
    resumed_from: int = 0  # the first frame this run tracked (after --resume)

    @property
    def fps(self) -> float:
        return self.frames / max(self.seconds, 1e-9)


def resolve_hand(
    requested: str | None, profile: Profile | None, model: bool, source: str | Path = ""
) -> str | None:
    """The hand to track: the profile's (a different `requested` one is an error naming
    `source`), else `requested`; right without the model; None lets calibration tell."""
    if profile is not None:
        if requested is not None and requested != profile.hand:
            raise HpeError(
                f"{source}: the profile is of a {profile.hand} hand, but --hand {requested} was "
                "given (calibrate that hand, or leave --hand out)"
            )
        return profile.hand
    if requested is None and not model:
        return "right"
    return requested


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
    """The model's part of a frame record (hpe_cli.model.model_tracker.ModelFrame)."""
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
        alignment_case=np.array([ALIGNMENT_CASE[c] for c in mf.cases], dtype=np.uint8),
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
    hints: Hints | None = None,
    average: str = "fallback",
) -> tuple[Profile, str]:
    """A profile from the capture itself and where it came from (`profile_source`): its best
    frames calibrated as `calibrate` does, or, when none qualifies (`average` "fallback") or
    without trying (`average` "always", --profile average), the average adult hand scaled to
    what the capture shows."""
    from hpe_cli.commands.calibrate import calibrate_capture, scan_stride, summary_lines

    if average == "always":
        log.info("--profile average: the average adult hand, scaled to the capture (a first pass)")
    else:
        log.info("no --profile: calibrating on the capture's best frames (a first pass)")
    # a first pass through every `scan_stride`-th frame and around the best of them
    cal = calibrate_capture(
        cap,
        params,
        model_params,
        hand,
        name="auto",
        quiet=quiet,
        hints=hints,
        average=average,
        stride=scan_stride(cap, model_params) if average != "always" else 1,
    )
    if cal.method == "average":
        if average != "always":
            best = max(cal.frames, key=lambda c: c.score) if cal.frames else None
            why = f" (best frame {best.index}: {best.reason})" if best else ""
            log.warning(
                "%s: no frame qualifies for calibration%s; tracking with the average adult "
                "hand scaled to the capture",
                cap.path,
                why,
            )
        source = "average adult hand scaled to the capture"
    else:
        source = "calibrated from the capture"
    for line in summary_lines(cal.profile, cal.used):
        log.info("%s", line)
    return cal.profile, source


def run_track(
    capture: CaptureRequest | Capture,
    out: str | Path,
    params: Params | None = None,
    hand: str | None = None,
    hints: Hints | None = None,
    force: bool = False,
    quiet: bool = False,
    profile: Profile | None = None,
    model_params: ModelParams | None = None,
    model: bool = True,
    profile_path: str | Path | None = None,
    average: bool = False,
    resume: bool = False,
    fingerprint: str | None = None,
) -> TrackResult:
    """Track every frame of a capture into pose sequence `out`.

    With `model` the hand model runs from `profile`, or from a profile calibrated on the
    capture itself when `profile` is None; without one the output holds fingertips only.
    `hand` None: the profile's, or the one its calibration tells by the thumb's side (right
    when it cannot). `profile_path` names the profile in errors. `average` (--profile
    average): the average adult hand scaled to the capture instead of a calibration; it is
    also what the model starts from when no frame of the capture qualifies for calibration.
    `fingerprint` (batch/fingerprint.py) is stored in the file; with `resume`, an incomplete
    `out` of the same fingerprint is continued after its last frame (formats/run.md).
    """
    inputs = tuple(
        p for p in (getattr(capture, "path", None), profile_path) if p not in (None, "average")
    )
    out = check_output(out, force or resume, inputs=inputs)
    params = params or Params()
    model_params = model_params or ModelParams()
    if not model:
        profile = None
    hand = resolve_hand(hand, profile, model, profile_path or "profile")
    with lock_output(out) as lock:  # before the calibration: a second run stops at once
        cont = resumable(out, fingerprint) if resume else None
        args = (out, params, hand, hints, force, quiet, profile, model_params, model, average)
        args += (cont, fingerprint, inputs, lock)
        if isinstance(capture, CaptureRequest):
            with capture.open() as cap:
                return _track(cap, *args)
        return _track(capture, *args)


def _track(
    cap: Capture,
    out: Path,
    params: Params,
    hand: str | None,
    hints: Hints | None,
    force: bool,
    quiet: bool,
    profile: Profile | None,
    model_params: ModelParams,
    model: bool,
    average: bool,
    cont: tuple[int, dict] | None = None,
    fingerprint: str | None = None,
    inputs: tuple = (),
    lock=None,
) -> TrackResult:
    from hpe_cli.core.progress import Progress

    if hints and hasattr(hints, "check_frames"):
        hints.check_frames(len(cap))
    profile_source = "file" if profile is not None else None
    start = 0
    if cont is not None:
        # the model goes on from the profile the file was made with (formats/run.md)
        from hpe_cli.model.profile import Profile

        start, prev = cont
        profile_source = prev.get("profile_source")
        profile = Profile.from_dict(prev["profile"], source=str(out)) if "profile" in prev else None
        hand = prev.get("hand", hand)
        log.info("%s: resuming after frame %d of %d", out, start - 1, len(cap))
    if model and profile is None and cont is None:
        profile, profile_source = auto_profile(
            cap, params, model_params, hand, quiet, hints, "always" if average else "fallback"
        )
    if hand is None:
        hand = profile.hand if profile is not None else "right"
        if profile is None:
            log.warning("no --hand: taking it for a right hand (give --hand left if not)")
    if profile is not None:
        import open3d  # noqa: F401  (a second to import: before the frames, not inside one)
    pipeline = FramePipeline(cap.camera, params, hand)
    attrs = {
        "kind": "estimate",
        "source": str(cap.path),
        "source_kind": cap.kind,
        "camera": cap.camera.to_dict(),
        "hand": hand,
        "params": params.to_dict(),
        "model": "hand model" if profile is not None else "fingertips only",
    }
    if fingerprint:
        attrs["fingerprint"] = fingerprint
    static = {"joint_names": np.array(JOINT_NAMES), "skeleton_parents": PARENTS.astype(np.int16)}
    series = TRACK_SERIES
    backfill = None
    if profile is not None:
        from hpe_cli.model.backward_tracking import BackwardFill
        from hpe_cli.model.model_tracker import ModelTracker

        tracker = ModelTracker(profile, model_params, cap.camera)
        backfill = BackwardFill(tracker, model_params.max_backward_frames)
        series = TRACK_SERIES + MODEL_SERIES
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
    progress = Progress(len(cap) - start, quiet=quiet)
    with_hand = tips_total = reinit = 0
    sides: list[float] = []  # the thumb's side where it was recognised (check_hand)
    t0 = time.monotonic()
    if start:
        writer = PoseWriter.resume(out, series, ragged=("paths/points",), inputs=inputs, lock=lock)
    else:
        writer = PoseWriter(
            out, series, static, attrs, force, ragged=("paths/points",), inputs=inputs, lock=lock
        )
    with writer as w:

        def write(res, t_s: float, mf=None) -> None:
            nonlocal with_hand, tips_total, reinit
            rec = record_of(res, t_s, w)
            if res.identity is not None and res.identity.confident:
                sides.append(float(res.identity.thumb_side))
            if mf is not None:
                rec.update(model_record(mf))
                reinit += mf.status == "reinitialised"
            elif res.found and model:
                rec["frame_status"] = FRAME_STATUS["fingertips_only"]
            w.append(rec)
            # what the file holds: a held pose is a hand too; a frame the model found no
            # calibrated hand in is not, whatever the pipeline saw
            if rec["frame_status"] not in (FRAME_STATUS["no_hand"], FRAME_STATUS["missing_frame"]):
                with_hand += 1
                tips = rec.get("fingertips", res.fingertips)
                tips_total += int(np.isfinite(np.asarray(tips)[:, 0]).sum())

        try:
            frames = _frames_from(cap, start, model_params.resume_warmup_frames)
            # decoding and the per-frame pipeline run ahead in a thread (with two cores or
            # more), the model and the writing here: each in frame order
            found = ((fr, pipeline.process_frame(fr, hints)) for fr in frames)
            for fr, res in read_ahead(found):
                if fr.index < start:  # warm-up before the cut: the model's state, not written
                    if backfill is not None:
                        backfill.tracker.update(res, fr.timestamp_s)
                    continue
                if backfill is None:
                    write(res, fr.timestamp_s)
                else:
                    for tf in backfill.push(res, fr.timestamp_s):
                        write(tf.res, tf.t_s, tf.model)
                progress.update(extra=f"{tips_total / max(with_hand, 1):.1f} tips/frame")
        except KeyboardInterrupt:
            if backfill is not None:  # frames held for tracking backward are finished too
                for tf in backfill.flush(fit=False):
                    write(tf.res, tf.t_s, tf.model)
            raise
        finally:
            progress.close()
        if backfill is not None:
            for tf in backfill.flush():
                write(tf.res, tf.t_s, tf.model)
    if profile is not None and profile_source == "file":
        from hpe_cli.commands.calibrate import check_hand

        check_hand(cap.path, hand, sides, "the profile", model_params.min_frames_for_hand)
    return TrackResult(
        out=out,
        frames=w.n - start,
        with_hand=with_hand,
        tips_per_frame=tips_total / with_hand if with_hand else 0.0,
        reinitialised=reinit,
        model=backfill is not None,
        seconds=time.monotonic() - t0,
        resumed_from=start,
    )


def _frames_from(cap: Capture, start: int, warmup: int):
    """The capture's frames from `start` − `warmup` on (all of them when `start` is 0)."""
    if start == 0:
        yield from cap
        return
    for i in range(max(0, start - warmup), len(cap)):
        yield cap.frame(i)


def resumable(out: Path, fingerprint: str | None) -> tuple[int, dict] | None:
    """(frames done, root attributes) of an incomplete pose sequence at `out` made with
    `fingerprint`; None if there is none to continue."""
    import h5py

    from hpe_cli.core.hdf5 import read_attr_json

    if not out.is_file():
        return None
    try:
        with h5py.File(out, "r") as f:
            if bool(f.attrs.get("complete", True)):
                return None
            fp = f.attrs.get("fingerprint")
            fp = fp.decode() if isinstance(fp, bytes) else fp
            if fingerprint is None or fp != fingerprint:
                log.info("%s: made from another input or parameters: tracking it again", out)
                return None
            attrs = {k: read_attr_json(f, k) for k in f.attrs}
            n = int(attrs.get("frames", 0))
    except OSError:
        return None
    return (n, attrs) if n > 0 else None
