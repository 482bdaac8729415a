"""Tracking backward from the model's start over the frames it waited through.

A fresh start of the model needs `min_fingers_for_detection` fingers stretched out of the palm:
fewer also fit clutter (a desk edge, a forearm on a lap), so a hand that enters pointing, in a
fist or in a pinch is only picked up once it opens. In an offline capture those frames need not
stay empty. Once the model starts, a copy of it tracks backward in time over the frames before
the start in which the pipeline saw a hand (at most `max_backward_frames` of them), with the same
palm ICP and finger alignment as forward tracking and the times mirrored about the start so that
the filters see time run forward. It stops at a frame without a hand or where the copy loses it.

Frames that no detection started by the time they must be written (the hand left, the capture
ended, `max_backward_frames` are held) start the model by fitting it to the depth instead
(ModelTracker.start_by_fit), on the latest held frame where a fit holds: a capture that only
shows a fist or a pointing hand gets joints too. From that frame the model tracks backward over
the earlier held frames and forward over the later ones.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

from hpe_cli.model.model_tracker import ModelFrame, ModelTracker


@dataclass
class TrackedFrame:
    """One frame ready to be written: the pipeline's result, its time (s) and the model's."""

    res: Any  # hpe_cli.pipeline.frame_pipeline.FrameResult
    t_s: float
    model: ModelFrame
    backward: bool = False  # the model's pose comes from tracking backward from a later start


class BackwardFill:
    """Runs a ModelTracker over frames in order, holding back the frames the model waits
    through (a hand seen, no start) and filling them by tracking backward from the start.

    `push` returns the frames that are ready, in capture order; `flush` the held ones at the
    end of the capture (or before anything else must be written)."""

    def __init__(self, tracker: ModelTracker, max_frames: int) -> None:
        self.tracker = tracker
        self.max_frames = max(int(max_frames), 0)
        self.pending: list[TrackedFrame] = []
        self.tried_until_s = float("-inf")  # held frames up to this time were tried for a fit

    def push(self, res, t_s: float) -> list[TrackedFrame]:
        """Track one frame; the frames now ready to be written, oldest first."""
        waiting = self.tracker.template is None
        mf = self.tracker.update(res, t_s)
        item = TrackedFrame(res, t_s, mf)
        if not waiting:
            return [item]
        if mf.rotation is not None:  # the model started on this frame
            ready = self._fill_backward(t_s) + [item]
            self.pending = []
            return ready
        if res.pre is None or self.max_frames == 0:  # no hand: nothing to track back over
            return self.flush() + [item]
        self.pending.append(item)
        if len(self.pending) > self.max_frames:
            if self._start_by_fit():
                out, self.pending = self.pending, []
                return out
            return [self.pending.pop(0)]
        return []

    def flush(self, fit: bool = True) -> list[TrackedFrame]:
        """The held frames: the model started on them by a fit if it can be (and `fit`),
        else as they are (the model never started after them)."""
        if fit:
            self._start_by_fit()
        out, self.pending = self.pending, []
        return out

    def _start_by_fit(self) -> bool:
        """Start the model by fitting the depth on the latest held frame where a fit holds,
        trying at most `fit_start_tries` frames `fit_start_interval_s` apart, latest first;
        then track backward from it over the earlier held frames and forward over the later
        ones. Whether it started."""
        p = self.tracker.params
        if not p.fit_start or not self.pending or p.fit_start_tries < 1:
            return False
        newest = self.pending[-1].t_s
        if newest < self.tried_until_s + p.fit_start_tries * p.fit_start_interval_s:
            return False  # the frames a try would take were tried already
        self.tried_until_s = newest
        tried, last_t = 0, float("inf")
        for i in range(len(self.pending) - 1, -1, -1):
            item = self.pending[i]
            if item.t_s > last_t - p.fit_start_interval_s:
                continue
            last_t, tried = item.t_s, tried + 1
            mf = self.tracker.start_by_fit(item.res, item.t_s)
            if mf is not None:
                item.model = mf
                self._fill_backward(item.t_s, self.pending[:i])
                for later in self.pending[i + 1 :]:
                    later.model = self.tracker.update(later.res, later.t_s)
                return True
            if tried >= p.fit_start_tries:
                break
        return False

    def _fill_backward(
        self, t_start_s: float, items: list[TrackedFrame] | None = None
    ) -> list[TrackedFrame]:
        """The held frames (or `items` of them), the model tracked backward into them from
        the start's state."""
        items = self.pending if items is None else items
        back = copy.deepcopy(self.tracker)
        for item in reversed(items):
            mf = back.update(item.res, 2.0 * t_start_s - item.t_s)
            if mf.rotation is None:
                break
            item.model, item.backward = mf, True
        return items
