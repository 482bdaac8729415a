"""`hpe render`: draw a pose sequence over its capture's depth into a PNG folder or an .mp4."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hpe_cli.capture.open import CaptureRequest
from hpe_cli.core.camera import Camera
from hpe_cli.core.errors import HpeError
from hpe_cli.core.output import check_output
from hpe_cli.io.pose_sequence import read_pose_sequence, select_frames


@dataclass
class RenderResult:
    """What `render` wrote."""

    out: Path
    frames: int


def render(
    poses: str | Path,
    capture: CaptureRequest,
    out: str | Path,
    frames: str | None = None,
    scale: float = 1.0,
    force: bool = False,
    quiet: bool = False,
) -> RenderResult:
    """Render pose sequence `poses` over `capture` into `out` (a folder of PNGs, or .mp4)."""
    from hpe_cli.core.progress import Progress
    from hpe_cli.overlay.draw import DRAWN, draw_frame
    from hpe_cli.overlay.sink import FrameSink

    out = check_output(out, force, inputs=(poses, capture.path), folder=_is_folder(out))
    seq = read_pose_sequence(poses, DRAWN, paths=True)
    with capture.open() as cap:
        if seq.frames != len(cap):
            raise HpeError(
                f"{seq.path} has {seq.frames} frames but the capture {cap.path} has {len(cap)}; "
                "they must match"
            )
        cam = seq.attrs.get("camera")
        camera = (
            Camera.from_dict(cam, source=f"{seq.path} (camera attribute)")
            if isinstance(cam, dict)
            else cap.camera
        )
        if (camera.width, camera.height) != (cap.camera.width, cap.camera.height):
            camera = camera.scaled_to(cap.camera.width, cap.camera.height)
        idx = select_frames(frames, seq.frames)
        if len(idx) == 0:
            if not seq.frames:
                raise HpeError(f"{seq.path}: the pose sequence has no frames")
            raise HpeError(f"{seq.path}: --frames {frames} selects no frame of {seq.frames}")
        progress = Progress(len(idx), label="rendered", quiet=quiet)
        with FrameSink(out, cap.fps, force, inputs=(poses, capture.path)) as sink:
            try:
                for i in idx:
                    fr = cap.frame(i)
                    sink.write(draw_frame(fr.depth_m, camera, seq, i, scale, fr.timestamp_s), i)
                    progress.update()
            finally:
                progress.close()
    return RenderResult(out, sink.count)


def _is_folder(out: str | Path) -> bool:
    from hpe_cli.overlay.sink import VIDEO_SUFFIX

    return Path(out).suffix.lower() != VIDEO_SUFFIX
