"""`hpe calibrate`: score the frames of a capture, average the best into a calibration profile."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hpe_cli.capture.base import Capture
from hpe_cli.capture.open import CaptureRequest
from hpe_cli.capture.read_ahead import read_ahead
from hpe_cli.core.errors import HpeError
from hpe_cli.core.output import check_output, lock_output
from hpe_cli.model.calibration import FrameCalibration, average_profile, calibrate_frame, combine
from hpe_cli.model.hand_model import FINGERS
from hpe_cli.model.params import ModelParams
from hpe_cli.model.profile import Profile, write_profile
from hpe_cli.pipeline.frame_pipeline import FramePipeline
from hpe_cli.pipeline.params import Params

log = logging.getLogger("hpe")

Hints = dict[int, tuple[float, float, float]]

NEEDS = (
    "calibration needs a frame with the whole hand in view, palm toward the camera, all five "
    "fingers stretched and spread apart"
)


def score_capture(
    cap: Capture,
    params: Params,
    model_params: ModelParams,
    hand: str,
    frame: int | None = None,
    quiet: bool = True,
    hints: Hints | None = None,
    stride: int = 1,
) -> list[FrameCalibration]:
    """Run the per-frame pipeline over the capture (up to `frame` if given) and calibrate on
    each frame; returns one FrameCalibration per frame scored, in frame order. With `hints`
    (rough hand positions by frame) a frame without one has no hand.

    `stride` > 1 (track's calibration pass, `scan_stride`): every `stride`-th frame is scored,
    then every frame within `stride` − 1 of the `max_calibration_frames` best of them that
    qualify, so that a pose held for `stride` frames is found at its best frame for about
    1/`stride` of the work; when none qualifies, every frame (the average hand is scaled to
    all of them)."""
    from hpe_cli.core.progress import Progress

    n = len(cap) if frame is None else min(frame + 1, len(cap))
    if stride <= 1 or frame is not None:
        return _score_frames(cap, range(n), params, model_params, hand, frame, quiet, hints)
    progress = Progress(-(-n // stride), quiet=quiet)
    try:
        cals = _score_frames(
            cap, range(0, n, stride), params, model_params, hand, None, True, hints, progress
        )
    finally:
        progress.close()
    best = sorted((c for c in cals if c.ok), key=lambda c: -c.score)
    done = {c.index for c in cals}
    if not best:
        # nothing qualifies: the average hand is scaled to what every frame shows, as without
        # a stride
        log.info("%s: no frame %d apart qualifies: scoring every frame", cap.path, stride)
        return _score_frames(cap, range(n), params, model_params, hand, None, quiet, hints)
    for c in best[: model_params.max_calibration_frames]:
        near = [i for i in range(c.index - stride + 1, c.index + stride) if 0 <= i < n]
        more = [i for i in near if i not in done]
        if more:
            run = range(more[0], more[-1] + 1)
            extra = _score_frames(cap, run, params, model_params, hand, None, True, hints)
            cals += [e for e in extra if e.index not in done]
            done.update(run)
    return sorted(cals, key=lambda c: c.index)


def scan_stride(cap: Capture, model_params: ModelParams) -> int:
    """Frames between those track's calibration pass scores first: the capture's frames per
    `calibration_scan_interval_s` (at least 1)."""
    return max(1, int(round(model_params.calibration_scan_interval_s * cap.fps)))


def _score_frames(
    cap: Capture,
    indices: range,
    params: Params,
    model_params: ModelParams,
    hand: str,
    frame: int | None,
    quiet: bool,
    hints: Hints | None,
    progress=None,
) -> list[FrameCalibration]:
    """FrameCalibrations of the frames `indices` (ascending), one pipeline run through them
    (only `frame`'s kept if given)."""
    from hpe_cli.core.progress import Progress

    pipeline = FramePipeline(cap.camera, params, hand)
    own = progress is None
    if own:
        progress = Progress(len(indices), quiet=quiet)
    frames = cap if indices == range(len(cap)) else (cap.frame(i) for i in indices)
    cals: list[FrameCalibration] = []
    # the pipeline runs ahead in a thread (two cores or more), the calibration here
    found = ((fr, pipeline.process_frame(fr, hints)) for fr in frames)
    try:
        for fr, res in read_ahead(found):
            if frame is None or fr.index == frame:
                cals.append(calibrate_frame(res, cap.camera, hand, model_params, fr.index))
            progress.update()
    finally:
        if own:
            progress.close()
    return cals


@dataclass
class Calibration:
    """A calibration: the profile, the frames combined into it and every frame's score."""

    profile: Profile
    used: list[FrameCalibration]
    frames: list[FrameCalibration]
    out: Path | None = None
    method: str = "calibrated"  # or "average": no frame qualified (average_profile)

    def scores(self) -> dict:
        """The frames' scores as `calibrate --json` prints them."""
        rows = [
            {"frame": c.index, "qualifies": c.ok, "score": round(c.score, 3), "reason": c.reason}
            for c in self.frames
        ]
        return {"frames_used": [c.index for c in self.used], "frames": rows}


def calibrate_capture(
    cap: Capture,
    params: Params,
    model_params: ModelParams,
    hand: str | None,
    name: str = "user",
    frame: int | None = None,
    quiet: bool = True,
    hints: Hints | None = None,
    average: str = "never",
    stride: int = 1,
) -> Calibration:
    """A profile from the capture: from frame `frame`, or from its best frames.

    `average` "fallback": when no frame qualifies, the average adult hand scaled to what the
    capture shows (model.calibration.average_profile) instead of an error; "always": that
    without trying to calibrate. `stride`: score_capture's (track's calibration pass).

    `hand` None: the thumb's side in the qualifying frames decides, with the palm toward the
    camera as calibration asks (a right hand has its thumb on the image's left); a second
    pass then scores the frames as a left hand if it is one.

    HpeError saying what the user must do when no frame qualifies.
    """
    if frame is not None and not 0 <= frame < len(cap):
        raise HpeError(f"{cap.path}: --frame {frame} is outside 0…{len(cap) - 1}")
    cals = score_capture(cap, params, model_params, hand or "right", frame, quiet, hints, stride)
    told = hand is not None
    sides = [c.thumb_side for c in cals if c.ok]
    if told:
        check_hand(cap.path, hand, sides, f"--hand {hand}", model_params.min_frames_for_hand)
    else:
        needed = 1 if frame is not None else model_params.min_frames_for_hand
        if 0 < len(sides) < needed:
            log.warning(
                "no --hand, and only %d frame%s tell%s the thumb's side: taking it for a right "
                "hand (give --hand left if not)",
                len(sides),
                "s" * (len(sides) != 1),
                "" if len(sides) != 1 else "s",
            )
            sides = []
            told = True  # said once
        hand = "left" if sides and float(np.median(sides)) < 0 else "right"
        if hand == "left":
            cals = score_capture(cap, params, model_params, hand, frame, quiet, hints, stride)
        if sides:
            log.info(
                "no --hand: a %s hand (the thumb's side in %d frame%s, palm toward the camera)",
                hand,
                len(sides),
                "s" * (len(sides) != 1),
            )
    if average == "always" or (average == "fallback" and not any(c.ok for c in cals)):
        if not any(c.ok for c in cals) and not told:
            scored = {hand: cals}
            hand = _hand_by_depth(
                cap, scored, params, model_params, hints, name, frame, stride, quiet
            )
            cals = scored[hand]
        profile = average_profile(cals, hand, model_params, name, cap.camera, str(cap.path))
        return Calibration(profile, [], cals, method="average")
    if not any(c.ok for c in cals):
        if frame is not None:
            why = cals[0].reason if cals else "not read"
            raise HpeError(f"{cap.path}: frame {frame} cannot calibrate ({why}); {NEEDS}")
        best = max(cals, key=lambda c: c.score) if cals else None
        hint = f" (best frame {best.index}: {best.reason})" if best else ""
        raise HpeError(f"{cap.path}: no frame qualifies for calibration{hint}; {NEEDS}")
    profile, used = combine(cals, hand, model_params, name, cap.camera, str(cap.path))
    return Calibration(profile, used, cals)


def check_hand(path, hand: str, sides: list[float], what: str, min_frames: int) -> None:
    """Warn when `hand` (what was told: "--hand", "the profile") disagrees with the thumb's
    side seen in frames of the capture at `path` (`sides`: +1 where the thumb lies on a right
    hand's side, palm toward the camera, −1 on a left hand's; only frames whose thumb was
    recognised by its gap); at least `min_frames` of them must tell."""
    if len(sides) < min_frames:
        return
    seen = "left" if float(np.median(sides)) < 0 else "right"
    if seen == hand:
        return
    agree = int(np.sum((np.asarray(sides) < 0) == (seen == "left")))
    log.warning(
        "%s: %s is for a %s hand, but in %d of %d frames the thumb lies where a %s hand's does "
        "(palm toward the camera): check --hand or --profile",
        path,
        what,
        hand,
        agree,
        len(sides),
        seen,
    )


def _hand_by_depth(
    cap: Capture,
    scored: dict[str, list[FrameCalibration]],
    params: Params,
    model_params: ModelParams,
    hints: Hints | None,
    name: str,
    frame: int | None = None,
    stride: int = 1,
    quiet: bool = True,
) -> str:
    """No frame calibrates and no --hand: the hand whose average model agrees better with the
    depth of the first `handedness_frames` frames from the first with a hand
    (model.handedness); right when they do not tell. `scored`: the capture's frames
    calibrated as one hand (score_capture), by hand; the other hand's are added to it, since
    the pipeline names the fingers from the thumb's side and each hand's average profile
    scales its fingers by the fingertips it names."""
    from hpe_cli.model.handedness import tell_hand

    cals = next(iter(scored.values()))
    first = next((c.index for c in cals if c.palm_center is not None), None)
    if first is None:
        log.warning("no --hand, and no frame shows a hand: taking it for a right hand")
        scored.setdefault("right", cals)
        return "right"
    for h in ("right", "left"):
        if h not in scored:
            scored[h] = score_capture(cap, params, model_params, h, frame, quiet, hints, stride)
    stop = min(first + model_params.handedness_frames, len(cap))

    def results(hand: str):
        pipeline = FramePipeline(cap.camera, params, hand)
        for i in range(first, stop):
            fr = cap.frame(i)
            yield pipeline.process_frame(fr, hints), fr.timestamp_s

    profiles = {
        h: average_profile(scored[h], h, model_params, name, cap.camera, str(cap.path))
        for h in ("right", "left")
    }
    verdict = tell_hand(results, profiles, cap.camera, model_params)
    mm = {h: f"{1000 * c:.1f} mm" for h, c in verdict.disagreement_m.items()}
    other = "left" if verdict.hand == "right" else "right"
    if verdict.hand is None:
        if mm:
            told = "the depth disagrees " + " and ".join(
                f"{v} with the {h} hand's model" for h, v in mm.items()
            )
        elif any(verdict.posed.values()):
            told = "no frame posed by both hands' models"
        else:
            told = "neither hand's model posed a frame"
        log.warning(
            "no --hand, and no frame tells it (%s): taking it for a right hand (give --hand "
            "left if not)",
            told,
        )
        return "right"
    if not mm:
        log.warning(
            "no --hand, and no frame calibrates: a %s hand by the depth (its model posed %d "
            "frames, the %s hand's %d); give --hand if not",
            verdict.hand,
            verdict.posed[verdict.hand],
            other,
            verdict.posed[other],
        )
        return verdict.hand
    log.warning(
        "no --hand, and no frame calibrates: a %s hand by the depth (its model disagrees %s "
        "with the depth, the other's %s, over %d frames); give --hand if not",
        verdict.hand,
        mm[verdict.hand],
        mm[other],
        verdict.frames,
    )
    return verdict.hand


def run_calibrate(
    capture: CaptureRequest,
    out: str | Path,
    params: Params | None = None,
    model_params: ModelParams | None = None,
    hand: str | None = None,
    name: str = "user",
    frame: int | None = None,
    force: bool = False,
    quiet: bool = False,
) -> Calibration:
    """`hpe calibrate`: calibrate on `capture` and write the profile to `out`."""
    out = check_output(out, force, inputs=(capture.path,))
    with lock_output(out) as lock, capture.open() as cap:  # a second run stops at once
        cal = calibrate_capture(
            cap, params or Params(), model_params or ModelParams(), hand, name, frame, quiet
        )
        write_profile(out, cal.profile, force=force, inputs=(capture.path,), lock=lock)
    cal.out = out
    return cal


def summary_lines(profile: Profile, used: list[FrameCalibration]) -> list[str]:
    """Human-readable lines about a calibration, for stderr."""
    if not used:
        q = profile.quality
        fl = ", ".join(
            f"{n} {x * 1000:.0f}"
            for n, x in zip(FINGERS, profile.shape.finger_lengths, strict=True)
        )
        return [
            f"the average adult hand scaled ×{q.get('scale', 1):.2f} by {q.get('scaled_by', '?')}",
            f"finger lengths (mm): {fl}",
        ]
    fl = profile.shape.finger_lengths * 1000
    spread = profile.quality.get("finger_length_spread_mm", {})
    frames = ", ".join(f"{c.index} ({c.score:.2f})" for c in used)
    names = ("thumb", "index", "middle", "ring", "little")
    lengths = ", ".join(f"{n} {fl[i]:.0f}±{spread.get(n, 0):.0f}" for i, n in enumerate(names))
    return [f"calibrated on frames {frames}", f"finger lengths (mm): {lengths}"]


__all__ = [
    "NEEDS",
    "Calibration",
    "calibrate_capture",
    "run_calibrate",
    "score_capture",
    "summary_lines",
]
