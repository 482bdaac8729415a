"""`hpe evaluate`: fingertip and joint errors of a pose sequence against ground truth."""

from __future__ import annotations

import json

import click

from hpe_cli.cli.options import batch_options, force_opt, output_opt, quiet_opt

EPILOG = """\b
Examples:
  hpe evaluate poses.h5 cap/ground_truth.h5 --plot curve.png  errors, recall, NYU curve
  hpe evaluate poses.h5 joint_data.mat --gt-format nyu        against NYU's annotations
  hpe evaluate runs/*.h5 -o reports/                          a report per pose file
"""


@click.command(
    "evaluate",
    epilog=EPILOG,
    short_help="Compare poses with ground truth (errors, recall, NYU curve).",
)
@click.argument("args", metavar="POSES GROUND_TRUTH | POSES...", nargs=-1, type=click.Path())
@output_opt(
    "With several pose files: a folder (made when missing) of NAME.json reports and run.json.",
    dir_okay=True,
    required=False,
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Draw the NYU-protocol curves (joints, fingertips) to this .png (or .jpg); an "
    "existing file only with --force.",
)
@click.option(
    "--threshold-mm",
    type=click.FloatRange(min=0, min_open=True),
    default=20.0,
    show_default=True,
    help="A fingertip counts as found within this distance (mm).",
)
@click.option(
    "--gt-format",
    type=click.Choice(["hpe", "nyu", "icvl", "msra", "auto"]),
    default="hpe",
    show_default=True,
    help="GROUND_TRUTH is a pose sequence (hpe) or a dataset's annotations: nyu (joint_data.mat, "
    "CSV, uvd text), icvl (labels.txt), msra (joint.txt or its folder); auto tells them apart "
    "(formats/datasets.md).",
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Camera of the capture (camera.json) to unproject annotations in pixels (nyu, icvl); "
    "default the dataset's camera.",
)
@click.option(
    "--gt-kinect",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="NYU joint_data.mat: the Kinect whose annotations to use (1 = frontal, depth_1_*.png).",
)
@click.option(
    "--gt-frames",
    default=None,
    metavar="A:B",
    help="Compare annotated frames A to B-1 only (Python slice), e.g. 0:100 for a capture of "
    "the first 100 depth images.",
)
@click.option(
    "--gt-joints",
    type=click.Choice(["all", "standard", "exact"]),
    default="all",
    show_default=True,
    help="Dataset joints compared: every mapped joint, those of the dataset's usual evaluation "
    "subset (NYU's 14), or the exact ones only (no approximations).",
)
@batch_options
@force_opt
@quiet_opt
def command(
    args: tuple[str, ...],
    output: str | None,
    plot_path: str | None,
    threshold_mm: float,
    gt_format: str,
    camera_path: str | None,
    gt_kinect: int,
    gt_frames: str | None,
    gt_joints: str,
    force: bool,
    quiet: bool,
    recursive: bool,
    manifest: str | None,
    how,
) -> None:
    """Compare pose sequence POSES with GROUND_TRUTH (e.g. the ground_truth.h5 of `hpe synth`,
    or a public dataset's annotations with --gt-format). With -o and several POSES (or
    --recursive, --manifest), each against the ground_truth.h5 beside the capture it was
    tracked from (or a manifest's `ground_truth` column), a NAME.json report each into -o.

    Frames are matched by index (both must have the same number; --gt-frames picks the
    annotated frames). Dataset joints are mapped onto the 21 joints (formats/datasets.md);
    joints a dataset does not have are not compared, and the report lists which joints were
    compared exactly and which by an approximation. Reported, errors in mm:
    per-finger fingertip error (mean, median) where the GT tip is visible and the estimate has
    the finger; fingertip recall and precision within --threshold-mm, identity-free (optimal
    assignment per frame) and with identity (slot i vs GT tip i), also for the visible extended
    fingers only; false tips per frame (target ≤ 0.1); the mean 21-joint error and per joint;
    the NYU-protocol curve (fraction of frames whose maximum error is < D, D = 10…80 mm) for
    the joints and for the fingertips; frame counts and the status histogram.

    --json keys (formats/evaluation.md): poses, ground_truth, threshold_mm;
    frames {total, with_gt_hand, with_estimated_hand, status {name: count}};
    fingertips {per_finger {thumb…little: {mean_mm, median_mm, count}}, mean_mm, median_mm,
    visible_gt_tips, extended_visible_gt_tips, estimated_tips, identity_free and with_identity
    {matched, recall, precision, recall_extended}, false_tips, false_tips_per_frame,
    false_tips_target}; joints {mean_mm, count, mean_visible_mm, count_visible,
    per_joint_mm {name: mm}}; nyu_curve {thresholds_mm, joints, joints_frames, fingertips,
    fingertips_frames}; with dataset annotations also ground_truth_format {format, source,
    camera, kinect, frames, frames_in_file, joint_set, joints {exact, approximate,
    not_compared}}. A value that cannot be computed (no data) is null.
    """
    from pathlib import Path

    from hpe_cli.cli.options import run_batch
    from hpe_cli.commands.evaluate import GroundTruthRequest, run_evaluate
    from hpe_cli.core.errors import HpeError
    from hpe_cli.evaluation.report import format_report

    request = GroundTruthRequest(
        format=gt_format,
        camera_path=Path(camera_path) if camera_path is not None else None,
        kinect=gt_kinect,
        frames=gt_frames,
        joints=gt_joints,
    )
    # POSES GROUND_TRUTH prints one evaluation; -o (or --manifest, --recursive) writes many
    single = len(args) == 2 and output is None and manifest is None and not recursive
    if single:
        res = run_evaluate(args[0], args[1], threshold_mm, plot_path, request, force)
        if how.as_json:
            click.echo(json.dumps(res.report))
        else:
            click.echo(format_report(res.report))
        return
    if plot_path is not None:
        raise HpeError("--plot draws one evaluation: give one POSES and its GROUND_TRUTH")
    if output is None:
        raise HpeError("several pose files: give -o FOLDER for their reports")
    options = {"threshold_mm": threshold_mm, "gt": request, "force": force}
    run_batch("evaluate", args, output, options, how, recursive, manifest)
