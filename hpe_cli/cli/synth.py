"""`hpe synth`: render a synthetic Kinect v1 capture of a scripted hand, with ground truth."""

from __future__ import annotations

import logging
from pathlib import Path

import click

from hpe_cli.cli.options import force_opt, output_opt, quiet_opt

log = logging.getLogger("hpe")


EPILOG = """\b
Examples:
  hpe synth -o cap --script gestures --seed 3                    a scripted hand, ground truth
  hpe synth -o cap --anatomy random --renderer mesh --hand left  another adult's left hand
  hpe synth -o rec --to fakenect --script open-close --count 30  a libfreenect recording
"""


@click.command(
    "synth", epilog=EPILOG, short_help="Render a synthetic Kinect capture with ground truth."
)
@output_opt(
    "The capture to write: a folder (--to folder, fakenect) with OUT/ground_truth.h5.",
    dir_okay=True,
    required=False,
)
@click.option(
    "--script",
    default="gestures",
    show_default=True,
    help="A shipped pose script by name, or a TOML pose script file (see `--list-scripts`).",
)
@click.option("--list-scripts", is_flag=True, help="List the shipped pose scripts and exit.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option(
    "--hand",
    type=click.Choice(["left", "right"]),
    default="right",
    show_default=True,
    help="The hand to render, its palm toward the camera.",
)
@click.option(
    "--hand-scale",
    "scale",
    type=click.FloatRange(0.5, 1.6),
    default=1.0,
    show_default=True,
    help="Hand size relative to an average adult hand (middle finger 88 mm MCP→tip).",
)
@click.option(
    "--anatomy",
    default="average",
    show_default=True,
    metavar="average|random|FILE",
    help="The hand: the average adult hand, one drawn from the adult population's ranges "
    "(5th–95th percentile, both sexes; seeded by --seed), or an anatomy JSON (the `anatomy` "
    "attribute of a ground truth) or calibration profile. --scale scales it.",
)
@click.option(
    "--renderer",
    type=click.Choice(["capsules", "mesh"]),
    default="capsules",
    show_default=True,
    help="capsules: the hand as capsules, ray-cast analytically; mesh: tapered, flattened "
    "fingers, a fleshy palm, eminences and webs as triangle meshes (open3d).",
)
@click.option(
    "--distance",
    type=click.FloatRange(0.3, 3.0),
    default=0.6,
    show_default=True,
    help="Depth of the palm centre in metres at the start of the script.",
)
@click.option(
    "--to",
    "out_format",
    type=click.Choice(["folder", "fakenect"]),
    default="folder",
    show_default=True,
    help="folder: 16-bit PNGs in mm + camera.json + timestamps.csv; fakenect: a "
    "libfreenect recording (raw 11-bit).",
)
@click.option(
    "--out-fps",
    "fps",
    type=click.FloatRange(min=1),
    default=None,
    help="Frame rate of the capture written (default: the script's).",
)
@click.option(
    "--count", "frames", type=click.IntRange(min=1), default=None, help="Render at most N frames."
)
@click.option(
    "--no-noise", is_flag=True, help="Ideal depth: no Kinect error model (still quantised)."
)
@click.option("--no-wall", is_flag=True, help="No wall behind the body (smaller files).")
@force_opt
@quiet_opt
def command(
    output: str | None,
    script: str,
    list_scripts: bool,
    seed: int,
    hand: str,
    scale: float,
    anatomy: str,
    renderer: str,
    distance: float,
    out_format: str,
    fps: float | None,
    frames: int | None,
    no_noise: bool,
    no_wall: bool,
    force: bool,
    quiet: bool,
) -> None:
    """Render a synthetic capture of a scripted hand into OUT, with OUT/ground_truth.h5.

    The hand has the model's 26 DoF and the phalanx ratios of Buryanov & Kotiuk; the depth
    goes through a Kinect v1 error model (projector shadow, grazing dropout, disparity noise,
    11-bit quantisation, ragged silhouettes) with a body and a wall behind the hand.
    """
    from hpe_cli.synth.script import builtin_scripts

    if list_scripts:
        for name in builtin_scripts():
            click.echo(name)
        return
    if output is None:
        raise click.UsageError("Missing option '-o' / '--output'.")
    out = output
    from hpe_cli.commands.synth import write_synthetic

    summary = write_synthetic(
        Path(out),
        script=script,
        seed=seed,
        hand=hand,
        scale=scale,
        distance_m=distance,
        out_format=out_format,
        fps=fps,
        max_frames=frames,
        noise=not no_noise,
        wall=not no_wall,
        force=force,
        quiet=quiet,
        anatomy=anatomy,
        renderer=renderer,
    )
    log.info(
        "wrote %d frames (%s, %s hand, scale %.2f, %.2f m) to %s in %.1f s",
        summary.frames,
        summary.script,
        hand,
        scale,
        distance,
        out,
        summary.seconds,
    )
