"""`hpe record`: stream a Kinect v1 (libfreenect) into a capture that `hpe track` reads.

The libfreenect callbacks only copy each frame into a bounded queue (a full queue drops the
frame and counts it); a writer thread per stream converts raw 11-bit depth to millimetres
(`capture.kinect.raw_to_m`) and appends it to a DepthFolderWriter or Hdf5CaptureWriter (and
RGB frames beside it).
The writer is created with the first frame, so a recording that gets no frame writes nothing;
it is closed (`OUT.partial` renamed to `OUT`) however the recording ends: frame or time
limit, Ctrl-C, the device going quiet for `stall_s` seconds, or an error.
"""

from __future__ import annotations

import logging
import os
import queue
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hpe_cli.capture.kinect import raw_to_m
from hpe_cli.capture.open import HDF5_EXTS
from hpe_cli.core.camera import KINECT_V1, Camera
from hpe_cli.core.errors import HpeError
from hpe_cli.core.output import check_output, write_png

log = logging.getLogger("hpe")

OUT_FORMATS = ("folder", "hdf5")
RGB_DIR = "rgb"  # folder captures: OUT/rgb/000000.png … + OUT/rgb/timestamps.csv
NOMINAL_FPS = (
    30.0  # Kinect v1 depth and RGB streams (libfreenect.h: FREENECT_RESOLUTION_MEDIUM at 30 Hz)
)


@dataclass
class RecordSummary:
    """What a recording produced; times in seconds."""

    out: Path
    out_format: str
    frames: int  # depth frames written
    rgb_frames: int  # RGB frames written (0 without --rgb)
    dropped: int  # depth frames lost because the queue was full
    rgb_dropped: int
    seconds: float  # timestamp of the last depth frame (the first is at 0)
    stop_reason: str  # "frames", "seconds", "interrupted", "stalled", "ended"

    @property
    def fps(self) -> float:
        """Measured depth frame rate (Hz) over the frames written."""
        return (self.frames - 1) / self.seconds if self.seconds > 0 else 0.0


def output_format(out: Path, fmt: str | None) -> str:
    """`fmt` if given, else hdf5 for OUT ending .h5/.hdf5, else folder."""
    if fmt is not None:
        if fmt not in OUT_FORMATS:
            raise HpeError(f"unknown output format {fmt!r} (expected folder or hdf5)")
        return fmt
    return "hdf5" if out.suffix.lower() in HDF5_EXTS else "folder"


class _CaptureSink:
    """Creates the writer on the first depth frame and appends depth (and RGB) frames.

    `depth` and `rgb` run in two writer threads; `rgb` waits until `depth` has created the
    writer (RGB frames are only queued after the first depth frame).
    """

    def __init__(self, out: Path, fmt: str, camera: Camera, force: bool, source: str) -> None:
        self.out, self.fmt, self.camera, self.force, self.source = out, fmt, camera, force, source
        self.writer: Any = None
        self.opened = threading.Event()  # set once the writer exists, or will never exist
        self.frames = 0
        self.rgb_frames = 0
        self.last_t = 0.0  # s, timestamp of the last depth frame written
        self._rgb_csv: Any = None  # folder: rgb/timestamps.csv
        self._rgb = False  # hdf5: /rgb and /rgb_timestamps made

    def _open(self) -> None:
        from hpe_cli.capture.folder import DepthFolderWriter
        from hpe_cli.capture.hdf5 import Hdf5CaptureWriter

        try:
            if self.fmt == "hdf5":
                self.writer = Hdf5CaptureWriter(
                    self.out, self.camera, NOMINAL_FPS, self.source, overwrite=self.force
                )
            else:
                self.writer = DepthFolderWriter(
                    self.out, self.camera, NOMINAL_FPS, overwrite=self.force, command="record"
                )
        finally:
            self.opened.set()

    def depth(self, raw: np.ndarray, t_s: float) -> None:
        """Raw 11-bit frame → metres → the writer's depth units (mm); time in seconds."""
        if self.writer is None:
            self._open()
        self.writer.write(raw_to_m(raw), t_s)
        self.frames += 1
        self.last_t = t_s

    def rgb(self, rgb: np.ndarray, t_s: float) -> None:
        """One 8-bit RGB frame (H, W, 3), time in seconds."""
        self.opened.wait()
        if self.writer is None:
            return
        if self.fmt == "hdf5":
            self._rgb_hdf5(rgb, t_s)
        else:
            self._rgb_png(rgb, t_s)
        self.rgb_frames += 1

    def _rgb_png(self, rgb: np.ndarray, t_s: float) -> None:

        folder = self.writer.tmp / RGB_DIR
        if self._rgb_csv is None:
            folder.mkdir()
            self._rgb_csv = (folder / "timestamps.csv").open("w", encoding="utf-8", newline="")
            self._rgb_csv.write("frame,seconds\n")
        name = f"{self.rgb_frames:06d}.png"
        bgr = np.ascontiguousarray(rgb[..., ::-1])
        write_png(folder / name, bgr, 1)
        self._rgb_csv.write(f"{name},{t_s!r}\n")

    def _rgb_hdf5(self, rgb: np.ndarray, t_s: float) -> None:
        # /rgb and /rgb_timestamps beside /depth (h5py serialises the two writer threads)
        if not self._rgb:
            self.writer.add_stream("rgb", rgb.shape[:2] + (3,), "u1", {"channels": "RGB"})
            self.writer.add_stream("rgb_timestamps", (), "f8", {"unit": "s"})
            self._rgb = True
        self.writer.append_to("rgb", rgb)
        self.writer.append_to("rgb_timestamps", t_s)

    def close(self) -> None:
        """Finish the capture (rename OUT.partial → OUT); nothing if no frame came."""
        self.opened.set()
        if self.writer is None:
            return
        try:
            if self._rgb_csv is not None:
                self._rgb_csv.close()
        finally:
            self.writer.close()


class _Recorder:
    """State shared by the libfreenect callbacks (main thread) and the writer threads.

    One bounded queue and one writer thread per stream ("d" depth, "r" RGB); the thread that
    finishes last closes the capture, so it is closed even if the main thread is interrupted.
    """

    def __init__(
        self,
        sink: _CaptureSink,
        max_frames: int | None,
        max_seconds: float | None,
        queue_size: int,
        rgb: bool,
    ) -> None:
        self.sink = sink
        self.max_frames = max_frames
        self.max_seconds = max_seconds
        self.queues: dict[str, queue.Queue] = {
            k: queue.Queue(maxsize=max(1, queue_size)) for k in ("dr" if rgb else "d")
        }
        self.threads = [
            threading.Thread(target=self.write_loop, args=(k,), name=f"hpe-record-{k}")
            for k in self.queues
        ]
        self._running = len(self.threads)
        self._lock = threading.Lock()
        self.accepted = 0  # depth frames queued
        self.rgb_accepted = 0
        self.dropped = 0
        self.rgb_dropped = 0
        self.t0: float | None = None  # host monotonic time of the first depth frame
        self.last_frame = time.monotonic()
        self.finish = threading.Event()
        self.error: BaseException | None = None

    def _full(self, count: int, now: float) -> bool:
        """True once the frame or time limit is reached (frames past it are ignored)."""
        if self.max_frames is not None and count >= self.max_frames:
            return True
        return (
            self.max_seconds is not None
            and self.t0 is not None
            and (now - self.t0 >= self.max_seconds)
        )

    # libfreenect callbacks (the sensor layer has copied the frame already): never block
    def on_depth(self, raw: np.ndarray, timestamp: int) -> None:
        now = time.monotonic()
        self.last_frame = now
        if self._full(self.accepted, now):
            return
        if self.t0 is None:
            self.t0 = now
        try:
            self.queues["d"].put_nowait((raw, now - self.t0))
        except queue.Full:
            self.dropped += 1
            return
        self.accepted += 1

    def on_video(self, rgb: np.ndarray, timestamp: int) -> None:
        now = time.monotonic()
        if self.t0 is None or self._full(self.rgb_accepted, now):
            return
        try:
            self.queues["r"].put_nowait((rgb, now - self.t0))
        except queue.Full:
            self.rgb_dropped += 1
            return
        self.rgb_accepted += 1

    def write_loop(self, kind: str) -> None:
        """Writer thread of one stream: write until `finish` is set and the queue is empty."""
        q = self.queues[kind]
        write = self.sink.depth if kind == "d" else self.sink.rgb
        try:
            while True:
                try:
                    data, t = q.get(timeout=0.05)
                except queue.Empty:
                    if self.finish.is_set():
                        break
                    continue
                write(data, t)
        except BaseException as e:
            self.error = self.error or e
            self.finish.set()
        finally:
            if kind == "d":
                self.sink.opened.set()  # no writer will come: let the RGB thread go
            with self._lock:
                self._running -= 1
                last = self._running == 0
            if last:
                try:
                    self.sink.close()
                except BaseException as e:
                    self.error = self.error or e


def run_record(
    out: str | Path,
    max_frames: int | None = None,
    max_seconds: float | None = None,
    device: int = 0,
    out_format: str | None = None,
    rgb: bool = False,
    force: bool = False,
    quiet: bool = False,
    queue_size: int = 60,
    stall_s: float = 2.0,
    first_frame_s: float = 5.0,
    library: str | None = None,
) -> RecordSummary:
    """Record depth (and RGB) from Kinect number `device` into `out` until a stop condition.

    Stops after `max_frames` depth frames or `max_seconds` s from the first frame, on SIGINT
    (Ctrl-C; a second one raises KeyboardInterrupt), or when no frame came for `stall_s` s
    (`first_frame_s` for the first one) or libfreenect reports an error — Debian's fakenect
    does so after the last frame of a recording. Timestamps are host monotonic seconds at
    arrival, relative to the first depth frame. Raises HpeError if nothing could be recorded.
    """
    from hpe_cli.core.progress import Progress
    from hpe_cli.sensors.freenect import Kinect

    out = Path(out)
    fmt = output_format(out, out_format)
    check_output(out, force, folder=fmt != "hdf5")
    if fmt == "hdf5" and out.suffix.lower() not in HDF5_EXTS:
        log.info("%s has no .h5 suffix: read it with --format hdf5", out)
    if fmt == "hdf5":
        import h5py  # noqa: F401  (import now, not when the first frame is waiting)
    else:
        import cv2  # noqa: F401
    play = os.environ.get("FAKENECT_PATH")
    source = f"hpe record: Kinect v1 number {device} through libfreenect, 11-bit depth → mm"
    if play:
        # libfakenect reports a recording it cannot play on stdout and exits the process:
        # read the recording's index first, to say what is wrong in the tool's own way
        from hpe_cli.capture.fakenect import INDEX_FILE, parse_index

        if not Path(play).is_dir():
            raise HpeError(f"{play}: FAKENECT_PATH is not a folder (a fakenect recording)")
        parse_index(Path(play) / INDEX_FILE)
        source += f" (fakenect playback of {play})"
    sink = _CaptureSink(out, fmt, KINECT_V1, force, source)
    rec = _Recorder(sink, max_frames, max_seconds, queue_size, rgb)
    stop = threading.Event()
    reason = ""

    def on_sigint(signum: int, frame: object) -> None:
        stop.set()
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a second Ctrl-C aborts

    in_main = threading.current_thread() is threading.main_thread()
    old_handler = signal.signal(signal.SIGINT, on_sigint) if in_main else None
    progress = Progress(max_frames, label="frames", quiet=quiet)
    try:
        with Kinect(device, library) as kinect:
            kinect.start_depth(rec.on_depth)
            if rgb:
                kinect.start_video(rec.on_video)
            for th in rec.threads:
                th.start()
            rec.last_frame = time.monotonic()
            shown = 0
            done_at = 0.0  # host time at which the frame limit was reached
            while True:
                now = time.monotonic()
                if stop.is_set():
                    reason = "interrupted"
                    break
                if rec.error is not None:
                    break
                if max_frames is not None and rec.accepted >= max_frames:
                    # let the RGB frame of the last depth frame arrive (≤ 2 frame periods)
                    done_at = done_at or now
                    if not rgb or rec.rgb_accepted >= rec.accepted or now - done_at > 0.07:
                        reason = "frames"
                        break
                if max_seconds is not None and rec.t0 is not None and now - rec.t0 >= max_seconds:
                    reason = "seconds"
                    break
                wait = first_frame_s if rec.t0 is None else stall_s
                if now - rec.last_frame > wait:
                    reason = "stalled"
                    break
                if kinect.process_events(0.1) < 0:
                    reason = "ended"
                    break
                if progress.enabled:
                    progress.update(rec.accepted - shown, extra=f"dropped {rec.dropped}")
                    shown = rec.accepted
    finally:
        progress.close()
        rec.finish.set()
        for th in rec.threads:  # they write what is queued; the last one closes the capture
            if th.ident is not None:
                th.join()
        if in_main and old_handler is not None:
            signal.signal(signal.SIGINT, old_handler)
    if rec.error is not None:
        kept = f"; the {sink.frames} frames written are kept in {out}" if sink.frames else ""
        if isinstance(rec.error, HpeError):
            raise HpeError(f"{rec.error}{kept}")
        err = f"{rec.error.__class__.__name__}: {rec.error}"
        raise HpeError(f"{out}: writing failed ({err}){kept}")
    if sink.frames == 0:
        if reason == "interrupted":
            raise HpeError("interrupted before the first depth frame; nothing written")
        why = "before the stream ended" if reason == "ended" else f"in {first_frame_s:g} s"
        raise HpeError(f"the Kinect delivered no depth frame {why}; nothing written")
    if reason in ("stalled", "ended"):
        why = (
            f"no frame from the Kinect for {stall_s:g} s"
            if reason == "stalled"
            else "the stream ended (end of a fakenect recording, or the Kinect was lost)"
        )
        wanted = f" of the {max_frames} asked for" if max_frames else ""
        log.warning(
            "%s after %d depth frames received%s; stopped, the capture is kept",
            why,
            rec.accepted + rec.dropped,
            wanted,
        )
    if rec.dropped or rec.rgb_dropped:
        log.warning(
            "%d depth and %d RGB frames dropped: the writer could not keep up (queue of %d)",
            rec.dropped,
            rec.rgb_dropped,
            queue_size,
        )
    return RecordSummary(
        out=out,
        out_format=fmt,
        frames=sink.frames,
        rgb_frames=sink.rgb_frames,
        dropped=rec.dropped,
        rgb_dropped=rec.rgb_dropped,
        seconds=sink.last_t,
        stop_reason=reason,
    )
