"""`hpe record`: record a Kinect v1 (libfreenect) into a capture that `hpe track` reads."""

from __future__ import annotations

import logging

import click

from hpe_cli.cli.options import force_opt, output_opt, quiet_opt

log = logging.getLogger("hpe")

_REASONS = {
    "frames": "frame limit",
    "seconds": "time limit",
    "interrupted": "stopped by Ctrl-C",
    "stalled": "the device went quiet",
    "ended": "the stream ended",
}


EPILOG = """\b
Examples:
  hpe record -o mine --seconds 10                  from a Kinect v1 (libfreenect)
  hpe record -o mine.h5 --count 300 --rgb          300 frames with colour, one HDF5 file
  fakenect rec/ hpe record -o replayed --count 30  a recording played through libfreenect
"""


@click.command("record", epilog=EPILOG, short_help="Record depth from a Kinect v1 into a capture.")
@output_opt(
    "The capture to write: a folder, or one HDF5 file (--to hdf5, or OUT ending .h5/.hdf5).",
    dir_okay=True,
)
@click.option(
    "--count",
    "frames",
    type=click.IntRange(min=1),
    default=None,
    help="Stop after N depth frames (default: until Ctrl-C).",
)
@click.option(
    "--seconds",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Stop S seconds after the first depth frame.",
)
@click.option(
    "--device",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Which Kinect (libfreenect's device index).",
)
@click.option(
    "--to",
    "out_format",
    type=click.Choice(["folder", "hdf5"]),
    default=None,
    help="folder: 16-bit PNGs in mm + camera.json + timestamps.csv; hdf5: one HDF5 capture "
    "(formats/capture.md). Default: hdf5 if OUT ends .h5/.hdf5, else folder.",
)
@click.option("--rgb", is_flag=True, help="Also record the RGB stream (640×480, 8-bit).")
@force_opt
@quiet_opt
def command(
    output: str,
    frames: int | None,
    seconds: float | None,
    device: int,
    out_format: str | None,
    rgb: bool,
    force: bool,
    quiet: bool,
) -> None:
    """Record depth from a Kinect v1 through libfreenect into OUT.

    11-bit depth is converted to millimetres (raw 2047 and beyond 10 m = no data, 0); frames
    are written as they arrive, with host-clock timestamps relative to the first frame and
    the Kinect v1 default intrinsics in camera.json. Stops at --count / --seconds, on Ctrl-C,
    or when the device delivers nothing for 2 s; the capture keeps every frame received.
    `fakenect REC hpe record -o OUT` records a libfreenect recording instead of a device;
    HPE_LIBFREENECT names another libfreenect.so.0.5.
    """
    from hpe_cli.commands.record import run_record

    if frames is not None and seconds is not None:
        raise click.UsageError("give --count or --seconds, not both")
    s = run_record(
        output,
        max_frames=frames,
        max_seconds=seconds,
        device=device,
        out_format=out_format,
        rgb=rgb,
        force=force,
        quiet=quiet,
    )
    rgb_part = f" and {s.rgb_frames} RGB" if rgb else ""
    log.info(
        "recorded %d depth%s frames in %.2f s (%.1f fps), %d dropped, %s, to %s (%s)",
        s.frames,
        rgb_part,
        s.seconds,
        s.fps,
        s.dropped + s.rgb_dropped,
        _REASONS.get(s.stop_reason, s.stop_reason),
        s.out,
        s.out_format,
    )
