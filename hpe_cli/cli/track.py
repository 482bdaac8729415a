"""`hpe track`: hand poses from a capture, written as an HDF5 pose sequence."""

from __future__ import annotations

import logging
from pathlib import Path

import click

from hpe_cli.cli.options import (
    capture_options,
    force_opt,
    hand_opt,
    output_opt,
    params_opt,
    quiet_opt,
)

log = logging.getLogger("hpe")


@click.command("track", short_help="Track the hand in a capture into an HDF5 pose sequence.")
@click.argument("input_path", metavar="INPUT", type=click.Path())
@output_opt("The pose sequence to write (formats/pose_sequence.md).")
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
    help="Calibration profile (hpe calibrate); default: calibrate on the capture itself.",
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
@force_opt
@quiet_opt
def command(
    input_path: str,
    output: str,
    params_path: str | None,
    hand_positions: str | None,
    profile_path: str | None,
    model: bool,
    smoothing: bool,
    hand: str | None,
    camera_path: str | None,
    input_format: str,
    fps: float | None,
    strict: bool,
    force: bool,
    quiet: bool,
) -> None:
    """Find the hand, palm centre, carpus and fingertips in every frame of INPUT, and fit
    the hand model to them.

    Stages of the paper (§2.1–2.3): localisation, depth threshold, closing, distance
    transform, PCA forearm cut, finger segmentation, geodesic fingertips, finger identity;
    then (§2.6) palm ICP for the global pose and kinematic alignment of every finger.
    """
    from dataclasses import replace

    from hpe_cli.capture import open_capture
    from hpe_cli.cli.main import setup_logging
    from hpe_cli.errors import HpeError
    from hpe_cli.io.hand_positions import load_hand_positions
    from hpe_cli.model.profile import load_profile
    from hpe_cli.pipeline.params import load_all_params
    from hpe_cli.track import run_track

    setup_logging(quiet)
    params, model_params = load_all_params(params_path)
    hints = load_hand_positions(hand_positions) if hand_positions else None
    profile = load_profile(profile_path) if profile_path and model else None
    if profile is not None and hand is not None and hand != profile.hand:
        raise HpeError(
            f"{profile_path}: the profile is of a {profile.hand} hand, but --hand {hand} was "
            "given (calibrate that hand, or leave --hand out)"
        )
    if profile is not None:
        hand = profile.hand
    elif hand is None and not model:
        hand = "right"
    if not smoothing:
        model_params = replace(model_params, smoothing=False)
    out = Path(output)
    if out.exists() and not force:
        raise HpeError(f"{out}: exists already (use --force to overwrite)")
    with open_capture(input_path, camera_path, input_format, fps, strict) as cap:
        s = run_track(
            cap,
            out,
            params,
            hand,
            hints,
            force=force,
            quiet=quiet,
            profile=profile,
            model_params=model_params,
            model=model,
        )
    log.info(
        "%d frames, %d with a hand, %.2f tips per frame with a hand%s, %.1f fps → %s",
        s["frames"],
        s["with_hand"],
        s["tips_per_frame"],
        f", model re-initialised {s['reinitialised']}×" if s["model"] else "",
        s["frames"] / max(s["seconds"], 1e-9),
        out,
    )
