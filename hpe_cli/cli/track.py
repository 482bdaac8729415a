"""`hpe track`: hand poses from a capture, written as an HDF5 pose sequence."""

from __future__ import annotations

import logging

import click

from hpe_cli.cli.options import (
    batch_options,
    capture_options,
    force_opt,
    hand_opt,
    output_opt,
    params_opt,
    quiet_opt,
)

log = logging.getLogger("hpe")


EPILOG = """\b
Examples:
  hpe track samples/gestures -o poses.h5              calibrates on the capture, 21 joints
  hpe track cap/ -o poses.h5 --profile ann.json       with a user's profile
  hpe track captures/ -o poses/ --recursive --jobs 2  a dataset, resumable
"""


@click.command(
    "track", epilog=EPILOG, short_help="Track the hand in a capture into an HDF5 pose sequence."
)
@click.argument("input_paths", metavar="INPUT...", nargs=-1, type=click.Path())
@output_opt(
    "The pose sequence to write (formats/pose_sequence.md); with several inputs a folder "
    "(made when missing) of NAME.h5, one per capture, and run.json.",
    dir_okay=True,
)
@params_opt
@click.option(
    "--hand-positions",
    "hand_positions",
    type=click.Path(dir_okay=False),
    default=None,
    help="Rough hand positions from an external tracker: CSV frame,u,v[,z] or JSON.",
)
@click.option(
    "--profile",
    "profile_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Calibration profile (hpe calibrate), or `average`: the average adult hand scaled to "
    "the capture. Default: calibrate on the capture itself, and the average hand when no "
    "frame qualifies.",
)
@click.option(
    "--model/--no-model",
    default=True,
    show_default=True,
    help="Fit the 26-DoF hand model (--no-model: fingertips only, one pass).",
)
@click.option(
    "--smoothing/--no-smoothing",
    default=True,
    show_default=True,
    help="One-Euro filter on joint angles and global pose.",
)
@hand_opt
@capture_options
@batch_options
@force_opt
@quiet_opt
def command(
    input_paths: tuple[str, ...],
    capture,
    output: str,
    params_path: str | None,
    hand_positions: str | None,
    profile_path: str | None,
    model: bool,
    smoothing: bool,
    hand: str | None,
    force: bool,
    quiet: bool,
    recursive: bool,
    manifest: str | None,
    how,
) -> None:
    """Find the hand, palm centre, carpus and fingertips in every frame of INPUT, and fit
    the hand model to them.

    Stages of the paper (§2.1–2.3): localisation, depth threshold, closing, distance
    transform, PCA forearm cut, finger segmentation, geodesic fingertips, finger identity;
    then (§2.6) palm ICP for the global pose and kinematic alignment of every finger.
    """
    from dataclasses import replace

    from hpe_cli.cli.options import run_batch
    from hpe_cli.io.hand_positions import load_hand_positions
    from hpe_cli.io.params_file import load_all_params

    params, model_params = load_all_params(params_path)
    if not smoothing:
        model_params = replace(model_params, smoothing=False)
    if profile_path not in (None, "average"):
        from hpe_cli.model.profile import load_profile

        load_profile(profile_path)  # a bad profile is a usage error, before any work
    options = {
        "capture": capture,
        "params": params,
        "model_params": model_params,
        "hand": hand,
        "hints": load_hand_positions(hand_positions) if hand_positions else None,
        "profile_path": profile_path,
        "model": model,
        "force": force,
    }
    s = run_batch("track", input_paths, output, options, how, recursive, manifest)
    if len(s.results) == 1 and s.run_file is None:
        r = s.results[0]
        reinit = r.figures.get("reinitialised")
        log.info(
            "%d frames, %d with a hand, %.2f tips per frame with a hand%s, %.1f fps → %s",
            r.frames,
            r.with_hand,
            r.figures.get("tips_per_frame", 0.0),
            f", model re-initialised {reinit}×" if model and reinit is not None else "",
            r.fps,
            r.output,
        )
