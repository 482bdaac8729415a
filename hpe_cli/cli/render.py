"""`hpe render`: draw a pose sequence over its capture's depth (PNG folder or .mp4)."""

from __future__ import annotations

import logging
from pathlib import Path

import click

from hpe_cli.cli.options import (
    batch_options,
    capture_options,
    force_opt,
    frames_opt,
    output_opt,
    quiet_opt,
)

log = logging.getLogger("hpe")


EPILOG = """\b
Examples:
  hpe render poses.h5 samples/gestures -o overlay.mp4     a video of the overlay
  hpe render poses.h5 -o frames/ --frames 0:20 --scale 2  PNGs, twice the size
  hpe render runs/*.h5 -o renders/ --video                one video per pose file
"""


@click.command(
    "render", epilog=EPILOG, short_help="Draw poses over a capture's depth (PNG folder or .mp4)."
)
@click.argument("args", metavar="POSES [INPUT] | POSES...", nargs=-1, type=click.Path())
@output_opt(
    "OUT.mp4 (mp4v video at the capture's fps) or a folder of 000000.png … ; with several "
    "pose files a folder (made when missing) of NAME/ (or NAME.mp4 with --video) and "
    "run.json.",
    dir_okay=True,
)
@click.option(
    "--video", is_flag=True, help="With several pose files: NAME.mp4 videos, not PNG folders."
)
@frames_opt
@click.option(
    "--scale",
    type=click.FloatRange(0.25, 8.0),
    default=1.0,
    show_default=True,
    help="Enlarge the picture by this factor (e.g. 2 for legibility).",
)
@capture_options
@batch_options
@force_opt
@quiet_opt
def command(
    args: tuple[str, ...],
    video: bool,
    capture,
    output: str,
    frames: str | None,
    scale: float,
    force: bool,
    quiet: bool,
    recursive: bool,
    manifest: str | None,
    how,
) -> None:
    """Draw pose sequence POSES over the depth of capture INPUT into OUT (without INPUT:
    the capture POSES was tracked from, its `source` attribute; with several POSES each
    one's own, or a manifest's `capture` column).

    Depth is colour-mapped (near = warm, far = cool, no data = black) over the hand's depth
    ± 0.25 m (else the frame's 2nd–98th percentile); on it: the palm circle and centre, the
    carpus (diamond), the geodesic paths and fingertips in their finger's colour (T I M R L),
    candidate tips (hollow circles) and the model's bones and joints, whichever POSES has.
    A header strip (28 px × scale) shows frame, time, status and number of tips, so a frame
    is width·scale × (height·scale + 28·scale) pixels. Points are projected with the camera
    attribute of POSES if it has one, else the capture's camera. The output is built under
    a temporary name and renamed when done; after Ctrl-C the frames so far are kept
    (formats/run.md).
    """
    from hpe_cli.batch.jobs import is_estimate
    from hpe_cli.cli.options import run_batch

    options = {"capture": capture, "frames": frames, "scale": scale, "video": video}
    options["force"] = force
    poses = list(args)
    if len(poses) == 2 and not is_estimate(Path(poses[1])):
        options["capture_path"] = poses.pop()  # POSES INPUT: the capture given
    s = run_batch("render", poses, output, options, how, recursive, manifest)
    if len(s.results) == 1 and s.run_file is None:
        log.info("%s: %d frames", s.results[0].output, s.results[0].frames)
