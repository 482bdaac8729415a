"""The per-frame pipeline and the little state it carries from frame to frame."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from hpe_cli.core.camera import Camera
from hpe_cli.pipeline.fingertips import Fingertips, find_fingertips
from hpe_cli.pipeline.identity import Identity, identify, tip_angles
from hpe_cli.pipeline.localise import HandLocation, localise
from hpe_cli.pipeline.params import Params
from hpe_cli.pipeline.preprocess import Preprocessed, preprocess
from hpe_cli.pipeline.segmentation import Segmentation, segment

STAGES = ("localise", "preprocess", "segmentation", "fingertips", "identity")


@dataclass
class FrameResult:
    """What the pipeline found in one frame (metres, camera coordinates)."""

    status: str
    location: HandLocation | None = None
    pre: Preprocessed | None = None
    seg: Segmentation | None = None
    tips: Fingertips | None = None
    identity: Identity | None = None
    fingertips: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))
    paths: list[np.ndarray | None] = field(default_factory=lambda: [None] * 5)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def found(self) -> bool:
        return self.pre is not None


class FramePipeline:
    """Runs the stages on each frame; remembers the previous palm centre, forearm direction
    and finger identities so that the next frame searches near them."""

    def __init__(self, camera: Camera, params: Params, hand: str = "right") -> None:
        self.camera = camera
        self.params = params
        self.hand = hand
        self.prev_palm: tuple[float, float, float] | None = None
        self.prev_forearm: np.ndarray | None = None
        self.prev_side: float | None = None
        self.flip_votes = 0  # frames in a row whose tips put the thumb on the other side
        self.palm_radius_ref: float | None = None  # palm radius of frames with fingers
        self.fingerless = 0  # tracked frames in a row without a fingertip
        self.tracked = 0  # frames searched near the previous palm since the lock was taken

    def _check_lock(self, pre: Preprocessed, n_tips: int) -> None:
        """Release the tracking lock when the tracked blob stops looking like the hand: no
        fingertip for `lock_fingerless_frames` frames, or a palm radius far from the one
        measured while fingers were seen (a forearm, a head). The next frame searches anew.

        That radius (m) is a running mean over frames with at least `lock_min_tips` fingertips,
        each new frame weighted `palm_radius_weight`."""
        p = self.params
        r = pre.palm_radius_m
        ref = self.palm_radius_ref
        self.fingerless = 0 if n_tips else self.fingerless + 1
        if ref is not None and not (1 / p.lock_radius_ratio <= r / ref <= p.lock_radius_ratio):
            self.prev_palm = None
            self.palm_radius_ref = None
        elif self.fingerless >= p.lock_fingerless_frames:
            self.prev_palm = None
            self.fingerless = 0
        elif n_tips >= p.lock_min_tips:
            wt = p.palm_radius_weight
            self.palm_radius_ref = r if ref is None else (1 - wt) * ref + wt * r

    def _recheck_lock(self, depth_m: np.ndarray, tracked: HandLocation) -> HandLocation:
        """The tracked location, or a search of the whole frame's where that finds the other
        end of the same arm and can tell it is the hand's: by where the arm leaves the blob, or
        by its fingers (not merely the nearer end). Within the search window round the previous
        palm a forearm's end looks like a hand's, and a lock taken on it would hold for good.
        Run every `lock_recheck_frames` tracked frames: a search costs about 1.7 ms."""
        p = self.params
        fresh = localise(depth_m, self.camera, p)
        if fresh is None or fresh.blob is None or fresh.end_by not in ("cut", "fingers"):
            return tracked
        step = p.localise_step_px
        h, w = fresh.blob.shape
        u, v = (int(round(c / step)) for c in self.prev_palm[:2])
        if not (0 <= v < h and 0 <= u < w and fresh.blob[v, u]):
            return tracked  # another blob: another hand, or the body
        # the ends the two take for the hand's, a hand's reach apart: the blob's two ends
        end = tracked.free_px if tracked.free_px is not None else (tracked.u, tracked.v)
        apart_px = np.hypot(*(np.asarray(fresh.free_px) - np.asarray(end)))
        if apart_px * tracked.z / self.camera.fx <= p.hand_reach_m:
            return tracked
        self.reset()
        return fresh

    def reset(self) -> None:
        """Forget where the hand was (its palm size, `palm_radius_ref`, stays known)."""
        self.prev_palm = None
        self.prev_forearm = None
        self.flip_votes = 0
        self.fingerless = 0
        self.tracked = 0

    def process_frame(
        self, frame, hints: dict[int, tuple[float, float, float]] | None = None
    ) -> FrameResult:
        """One capture Frame; with `hints` (rough hand positions by frame index, from an
        external tracker) a frame without one has no hand."""
        if hints is not None and frame.index not in hints:
            return FrameResult("no_hand")
        hint = hints.get(frame.index) if hints else None
        return self.process(frame.depth_m, hint=hint, missing=frame.missing)

    def process(
        self,
        depth_m: np.ndarray,
        hint: tuple[float, float, float] | None = None,
        missing: bool = False,
    ) -> FrameResult:
        """One frame of depth (H, W) m, 0 where there is none (a non-finite or negative value
        is none too); `hint` (u, v, z or NaN) comes from an external hand tracker."""
        if missing:
            return FrameResult("missing_frame")
        depth_m = np.asarray(depth_m, dtype=np.float32)
        if not np.isfinite(depth_m).all():
            depth_m = np.where(np.isfinite(depth_m), depth_m, np.float32(0))
        t = {}
        c0 = time.perf_counter()
        p = self.params
        loc = None
        if hint is not None:
            loc = localise(depth_m, self.camera, p, near=hint, source="hint")
        elif self.prev_palm is not None:
            loc = localise(depth_m, self.camera, p, near=self.prev_palm)
            self.tracked += 1
            if (
                loc is not None
                and p.lock_recheck_frames
                and self.tracked % p.lock_recheck_frames == 0
            ):
                loc = self._recheck_lock(depth_m, loc)
        if loc is None and hint is None:
            loc = localise(depth_m, self.camera, p)
        c1 = time.perf_counter()
        t["localise"] = c1 - c0
        if loc is None:
            self.reset()
            return FrameResult("no_hand", timings=t)
        pre = preprocess(depth_m, self.camera, loc, p, self.prev_forearm)
        c2 = time.perf_counter()
        t["preprocess"] = c2 - c1
        if pre is None:
            self.reset()
            return FrameResult("no_hand", location=loc, timings=t)
        seg = segment(pre, self.camera, p)
        c3 = time.perf_counter()
        t["segmentation"] = c3 - c2
        if seg is None:
            self.reset()
            return FrameResult("no_hand", location=loc, pre=pre, timings=t)
        tips = find_fingertips(pre, seg, self.camera, p)
        if tips.labels is not None:  # two touching fingers' cluster split in two
            seg = replace(seg, cluster=tips.labels, n_clusters=int(tips.labels.max()) + 1)
        c4 = time.perf_counter()
        t["fingertips"] = c4 - c3
        # the thumb changes sides only when the hand turns over: a change needs the evidence
        # of several frames in a row
        ident = identify(
            tips.tips,
            pre.palm_center,
            pre.carpus,
            seg.palm_normal,
            self.hand,
            p,
            self.prev_side,
            allow_flip=self.flip_votes + 1 >= p.thumb_flip_frames,
        )
        t["identity"] = time.perf_counter() - c4
        if ident.flip:
            self.flip_votes += 1
        else:
            self.flip_votes = 0
            if ident.confident:
                self.prev_side = ident.thumb_side
        self.prev_palm = (float(pre.palm_px[0]), float(pre.palm_px[1]), float(pre.palm_surface[2]))
        self.prev_forearm = pre.forearm_dir
        self._check_lock(pre, len(tips.tips))
        res = FrameResult("ok", loc, pre, seg, tips, ident, timings=t)
        for f in range(5):
            j = ident.slot[f]
            if j >= 0:
                res.fingertips[f] = tips.tips[j]
                res.paths[f] = tips.paths[j]
        return res


__all__ = ["FrameResult", "FramePipeline", "STAGES", "tip_angles"]
