"""`hpe export`: a pose sequence to BVH (animation), CSV or JSON."""

from __future__ import annotations

import logging

import click

from hpe_cli.cli.options import batch_options, force_opt, frames_opt, output_opt, quiet_opt

log = logging.getLogger("hpe")


EPILOG = """\b
Examples:
  hpe export poses.h5 -o hand.bvh                          for Blender (Scale 0.01) or MotionBuilder
  hpe export poses.h5 -o hand.csv --units mm               21 joints per frame, millimetres
  hpe export poses.h5 -o hand.bvh --frames 30:90 --out-fps 30  a stretch, resampled
"""


@click.command(
    "export", epilog=EPILOG, short_help="Export a pose sequence to BVH (animation), CSV or JSON."
)
@click.argument("poses", metavar="POSES...", nargs=-1, type=click.Path())
@output_opt(
    "OUT.bvh, OUT.csv or OUT.json (the suffix chooses the format); with several inputs a "
    "folder (made when missing) of NAME.bvh (or --to), one per pose file, and run.json.",
    dir_okay=True,
)
@click.option(
    "--to",
    type=click.Choice(["bvh", "csv", "json"]),
    default="bvh",
    show_default=True,
    help="With several inputs: the format of the outputs.",
)
@frames_opt
@click.option(
    "--out-fps",
    "fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="BVH: resample onto this frame rate (default: the timestamps' own frames, or their "
    "median rate when they are irregular).",
)
@click.option(
    "--units",
    type=click.Choice(["mm", "cm", "m"]),
    default=None,
    help="Length unit (default: cm for BVH, m for CSV and JSON).",
)
@click.option(
    "--up",
    type=click.Choice(["y", "z"]),
    default=None,
    help="BVH: the world's up axis, y (default; Blender, MotionBuilder) or z.",
)
@click.option(
    "--names",
    type=click.Choice(["default", "humanik"]),
    default=None,
    help="BVH joint names: default (wrist, thumb_cmc, …) or humanik (RightHand, "
    "RightHandThumb1, … for MotionBuilder).",
)
@batch_options
@force_opt
@quiet_opt
def command(
    poses: tuple[str, ...],
    output: str,
    to: str,
    frames: str | None,
    fps: float | None,
    units: str | None,
    up: str | None,
    names: str | None,
    force: bool,
    quiet: bool,
    recursive: bool,
    manifest: str | None,
    how,
) -> None:
    """Export pose sequence POSES (HDF5, formats/pose_sequence.md) to OUT.

    BVH (formats/bvh.md): a wrist root with position and rotation, 3 rotation channels per
    joint, End Sites at the fingertips, OFFSETs from the calibrated bone lengths (the
    `profile` attribute) and rotations from the hand model's angles and global pose, so it
    needs a file tracked with a profile. Default cm and Y up: Blender's importer (Y up by
    default) and MotionBuilder read it as is; in Blender import with Scale 0.01 for life size.
    Frames without a pose hold the last one and are listed on stderr.

    CSV and JSON (formats/export.md): /joints per frame in camera coordinates (x right,
    y down, z forward) with frame, time and status; an unknown value is an empty cell (CSV)
    or null (JSON).

    OUT is written under a temporary name and renamed when complete (formats/run.md).
    """
    from hpe_cli.cli.options import run_batch

    options = {"frames": frames, "fps": fps, "units": units, "up": up, "names": names}
    options.update(to=to, force=force)
    s = run_batch("export", poses, output, options, how, recursive, manifest)
    if len(s.results) == 1 and s.run_file is None:
        r = s.results[0]
        f = r.figures
        if f.get("frame_time"):
            how_ = "resampled to" if f.get("resampled") else "at"
            log.info(
                "%s: %d frames %s %.6g fps (%s, %s up)",
                r.output,
                r.frames,
                how_,
                1.0 / f["frame_time"],
                f.get("units"),
                (up or "y").upper(),
            )
        else:
            log.info("%s: %d frames (%s)", r.output, r.frames, f.get("units"))
