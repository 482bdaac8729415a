"""Options that several commands share, spelled once so every command spells them alike."""

from __future__ import annotations

import functools
import logging
from pathlib import Path

import click

INPUT_FORMATS = ("auto", "folder", "nyu", "icvl", "msra", "fakenect", "hdf5")

camera_opt = click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Camera intrinsics JSON (formats/camera.schema.json); default: camera.json beside "
    "the frames, else the Kinect v1 default (for nyu, icvl, msra the dataset's camera).",
)
strict_opt = click.option(
    "--strict", is_flag=True, help="Make a corrupt frame fatal instead of a missing frame."
)


def _quiet(ctx: click.Context, param: click.Parameter, value: bool) -> bool:
    """--quiet keeps only warnings and errors of the log the group configured."""
    if value:
        logging.getLogger("hpe").setLevel(logging.WARNING)
    return value


quiet_opt = click.option(
    "--quiet", "-q", is_flag=True, callback=_quiet, help="No progress or notices on stderr."
)
hand_opt = click.option(
    "--hand",
    type=click.Choice(["left", "right"]),
    default=None,
    help="Which hand (default: calibrate, and track calibrating on the capture: told by the "
    "thumb's side, the palm toward the camera; track with --profile: the profile's hand; "
    "otherwise right).",
)


def output_opt(help: str, dir_okay: bool = False, required: bool = True):
    """`-o/--output` (also `--out`): where a command writes its result."""
    return click.option(
        "-o",
        "--output",
        "--out",
        "output",
        required=required,
        type=click.Path(dir_okay=dir_okay),
        help=help,
    )


params_opt = click.option(
    "--params",
    "params_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="JSON or TOML file of parameters (metres, counts) overriding the defaults; the "
    "model's go in a `model` table.",
)
force_opt = click.option("--force", is_flag=True, help="Overwrite an existing output.")
frames_opt = click.option(
    "--frames",
    "frames",
    default=None,
    metavar="A:B",
    help="Frames A to B-1 only (Python slice of frame indices; A: or :B allowed).",
)
fps_opt = click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate for timestamps when the capture has none (default 30).",
)
input_format_opt = click.option(
    "--format",
    "input_format",
    type=click.Choice(INPUT_FORMATS),
    default="auto",
    show_default=True,
    help="Kind of input capture.",
)


def capture_options(f):
    """The options of every command that reads a capture (--camera, --format, --fps, --strict)
    and its INPUT argument, given to the command as one `capture` (a CaptureRequest; a
    command of many inputs gives each its path, `CaptureRequest.with_path`)."""

    @functools.wraps(f)
    def command(*args, camera_path, input_format, fps, strict, input_path=".", **kwargs):
        from hpe_cli.capture.open import CaptureRequest

        camera = Path(camera_path) if camera_path is not None else None
        request = CaptureRequest(Path(input_path), input_format, camera, fps, strict)
        return f(*args, capture=request, **kwargs)

    for opt in (strict_opt, fps_opt, input_format_opt, camera_opt):
        command = opt(command)
    return command


def batch_options(f):
    """The options of every command that takes many inputs (formats/run.md): --recursive,
    --manifest, --jobs, --scheduler, --resume, --json, --log-file, given to the command as
    `recursive`, `manifest` and one `how` (a batch.run.RunOptions)."""

    @functools.wraps(f)
    def command(*args, recursive, manifest, jobs, scheduler, resume, as_json, log_file, **kw):
        from hpe_cli.batch.run import RunOptions
        from hpe_cli.batch.runner import default_jobs

        how = RunOptions(
            jobs=jobs or default_jobs(),
            scheduler=scheduler,
            resume=resume,
            quiet=bool(kw.get("quiet")),
            log_file=log_file,
            as_json=as_json,
        )
        return f(*args, recursive=recursive, manifest=manifest, how=how, **kw)

    opts = (
        click.option(
            "--recursive",
            "-r",
            is_flag=True,
            help="Take every capture (or pose file) found under the folders given.",
        ),
        click.option(
            "--manifest",
            type=click.Path(dir_okay=False),
            default=None,
            help="A CSV of inputs, one per row (columns: input, and optionally output, "
            "profile, hand, capture, ground_truth; formats/run.md).",
        ),
        click.option(
            "--jobs",
            "-j",
            type=click.IntRange(min=1),
            default=None,
            help="Inputs processed at once, each in its own single-threaded process "
            "(default: the cores this process may use).",
        ),
        click.option(
            "--scheduler",
            default=None,
            metavar="ADDRESS",
            help="Run every input as a task on this dask.distributed scheduler (e.g. "
            "tcp://host:8786) instead of local processes; paths must be the same on its "
            "workers. Needs pip install 'hpe-cli[cluster]'.",
        ),
        click.option(
            "--resume",
            is_flag=True,
            help="Skip inputs whose output is complete and made from the same input, "
            "parameters and profile; continue an incomplete one after its last frame.",
        ),
        click.option(
            "--json", "as_json", is_flag=True, help="Print the run's summary as JSON on stdout."
        ),
        click.option(
            "--log-file",
            type=click.Path(dir_okay=False),
            default=None,
            help="Append the whole log (every process, with times) to this file.",
        ),
    )
    for opt in reversed(opts):
        command = opt(command)
    return command


def run_batch(command: str, paths, output, options: dict, how, recursive: bool, manifest):
    """Run `command` over its inputs (batch.run.run_command) and end it as `finish_run` says,
    also when a signal stops it; returns the summary."""
    from hpe_cli.batch.run import run_command
    from hpe_cli.batch.runner import RunInterrupted

    try:
        summary = run_command(command, tuple(paths), output, options, how, recursive, manifest)
    except RunInterrupted as e:
        if getattr(e, "summary", None) is not None:
            finish_run(e.summary, how, exit_on_failure=False)
        raise
    finish_run(summary, how)
    return summary


def finish_run(summary, how, exit_on_failure: bool = True) -> None:
    """The end of a command over many inputs: the table on stderr (unless one input), the
    summary as JSON on stdout with --json, the exit code (0 all done, 1 some failed)."""
    import json

    from hpe_cli.batch.run import table

    if len(summary.results) > 1 or summary.run_file is not None:
        if not how.quiet or summary.exit_code:
            click.echo(table(summary), err=True)
        if summary.run_file is not None:
            logging.getLogger("hpe").info("run summary → %s", summary.run_file)
    if how.as_json:
        click.echo(json.dumps(summary.to_dict()))
    if exit_on_failure and summary.exit_code:
        raise SystemExit(summary.exit_code)


# Every option name of every command and its one meaning (README.md's table of options is
# generated from this: python -m hpe_cli.cli.options; a test checks both that every option a
# command has is here and that the README's table is up to date).
OPTION_MEANINGS: dict[str, str] = {
    "--anatomy": "the hand synth draws: average, random (adult ranges) or an anatomy file",
    "--camera": "the capture's camera intrinsics (camera.json)",
    "--count": "write at most N frames",
    "--device": "which Kinect (libfreenect's device index)",
    "--distance": "depth of the synthetic palm centre (m)",
    "--force": "overwrite an existing output",
    "--format": "the kind of the input capture (auto, folder, nyu, icvl, msra, fakenect, hdf5)",
    "--fps": "frame rate of the input where it has no timestamps (Hz)",
    "--frame": "the one frame to use (an index)",
    "--frames": "the frames to use: A:B, a Python slice of frame indices",
    "--gt-format": "the kind of the ground truth (hpe, nyu, icvl, msra)",
    "--gt-frames": "the ground truth's frames to compare: A:B",
    "--gt-joints": "which of a public dataset's joints are compared: all, standard or exact",
    "--gt-kinect": "which NYU Kinect's annotations (1 = frontal)",
    "--hand": "which hand: left or right",
    "--hand-positions": "rough hand positions per frame from another tracker (CSV or JSON)",
    "--hand-scale": "the synthetic hand's size relative to an average adult's",
    "--jobs": "how many captures to process at once",
    "--json": "print JSON on stdout instead of text",
    "--list-scripts": "list the shipped pose scripts",
    "--log-file": "append the whole log (every process) to this file",
    "--manifest": "a CSV of the inputs (and outputs, profiles, hands) of a batch",
    "--model": "fit the hand model (--no-model: fingertips only)",
    "--name": "the user's name in the profile",
    "--names": "joint names of the BVH (hpe or humanik)",
    "--no-noise": "synthetic depth without the Kinect error model",
    "--no-wall": "no wall behind the synthetic body",
    "--out-fps": "frame rate of the output written (Hz)",
    "--output": "where the result goes (-o): a file, or a folder for several",
    "--params": "a JSON or TOML file of pipeline and model parameters",
    "--plot": "draw the curves into this image",
    "--profile": "the calibration profile to track with (or average)",
    "--quiet": "no progress or notices on stderr (-q)",
    "--recursive": "find every capture under the inputs (-r)",
    "--renderer": "how synth draws the hand: capsules or mesh",
    "--resume": "go on with a batch that was interrupted",
    "--rgb": "also record the colour stream",
    "--scale": "enlarge the picture by this factor",
    "--scheduler": "where a batch runs: local processes or a dask scheduler",
    "--scores": "print every frame's calibration score as JSON",
    "--script": "the pose script synth plays: a shipped name or a TOML file",
    "--seconds": "stop after S seconds",
    "--seed": "the random seed",
    "--smoothing": "smooth the pose over time (--no-smoothing: raw per frame)",
    "--strict": "a corrupt frame is an error, not a warning",
    "--threshold-mm": "the distance within which a fingertip counts as found (mm)",
    "--to": "the format of the output",
    "--units": "the length unit of an export (mm, cm or m)",
    "--up": "the up axis of a BVH export",
    "--video": "render videos, not folders of PNGs",
}


def options_table() -> str:
    """README.md's table: each option name, its one meaning, and the commands that have it."""
    import importlib

    from hpe_cli.cli.main import COMMANDS

    used: dict[str, list[str]] = {}
    for name, (module, _) in sorted(COMMANDS.items()):
        for p in importlib.import_module(module).command.params:
            if isinstance(p, click.Option):
                used.setdefault(max(p.opts, key=len), []).append(name)
    missing = sorted(set(used) - set(OPTION_MEANINGS))
    if missing:
        raise KeyError(f"options without a meaning in OPTION_MEANINGS: {', '.join(missing)}")
    rows = ["| option | meaning | commands |", "|---|---|---|"]
    for opt in sorted(used):
        rows.append(f"| `{opt}` | {OPTION_MEANINGS[opt]} | {', '.join(used[opt])} |")
    return "\n".join(rows) + "\n"


README_START, README_END = "<!-- options table -->", "<!-- end options table -->"


def render_readme(text: str) -> str:
    """README.md's text with its options table brought up to date."""
    a = text.index(README_START) + len(README_START)
    b = text.index(README_END, a)
    return text[:a] + "\n" + options_table() + text[b:]


if __name__ == "__main__":  # python -m hpe_cli.cli.options: regenerate README.md's table
    import sys
    from pathlib import Path

    path = Path(sys.argv[1] if len(sys.argv) > 1 else "README.md")
    path.write_text(render_readme(path.read_text(encoding="utf-8")), encoding="utf-8")
