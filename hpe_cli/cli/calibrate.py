"""`hpe calibrate`: a user's hand measured into a calibration profile (JSON)."""

from __future__ import annotations

import json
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
  hpe calibrate samples/calibration -o ann.json --name ann  a profile from the best frames
  hpe calibrate cap/ -o ann.json --frame 12 --hand left     one chosen frame, a left hand
  hpe calibrate users/ -o profiles/ --recursive             every capture under users/
"""


@click.command(
    "calibrate", epilog=EPILOG, short_help="Measure a user's hand into a calibration profile."
)
@click.argument("input_paths", metavar="INPUT...", nargs=-1, type=click.Path())
@output_opt(
    "The profile to write (formats/calibration-profile.schema.json); with several inputs a "
    "folder (made when missing) of NAME.json, one per capture, and run.json.",
    dir_okay=True,
)
@click.option("--frame", type=click.IntRange(min=0), default=None, help="Calibrate on this frame.")
@click.option("--name", default="user", show_default=True, help="The user's name in the profile.")
@params_opt
@click.option(
    "--scores", "as_scores", is_flag=True, help="Print the frames' scores as JSON (one input)."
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
    frame: int | None,
    name: str,
    params_path: str | None,
    as_scores: bool,
    hand: str | None,
    force: bool,
    quiet: bool,
    recursive: bool,
    manifest: str | None,
    how,
) -> None:
    """Find MCP joints (convexity defects), finger lengths and the initial pose (§2.5).

    Without --frame every frame is scored (five stretched, spread fingers; a clean
    silhouette) and the best ones are averaged; the frames used are reported.
    """
    from hpe_cli.cli.options import run_batch
    from hpe_cli.io.params_file import load_all_params

    params, model_params = load_all_params(params_path)
    options = {
        "capture": capture,
        "params": params,
        "model_params": model_params,
        "hand": hand,
        "name": name,
        "frame": frame,
        "force": force,
        "scores": as_scores,
    }
    s = run_batch("calibrate", input_paths, output, options, how, recursive, manifest)
    if len(s.results) == 1 and s.run_file is None:
        r = s.results[0]
        for line in r.figures.get("summary", []):
            log.info("%s", line)
        log.info("profile → %s", r.output)
        if as_scores:
            click.echo(json.dumps(r.figures.get("scores"), indent=2))
