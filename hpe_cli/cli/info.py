"""`hpe info`: what the tool sees in a capture (kind, camera, frames, timing, depth range)."""

from __future__ import annotations

import json

import click

from hpe_cli.cli.options import capture_options, quiet_opt


def _text(s: dict) -> str:
    rng = (
        f"{s['depth_min_m']:.3f} – {s['depth_max_m']:.3f} m"
        if s["depth_min_m"] is not None
        else "no valid depth"
    )
    rows = [
        ("source", s["source"]),
        ("path", s["path"]),
        ("frames", f"{s['frames']} ({s['missing_frames']} missing or corrupt)"),
        ("resolution", f"{s['width']}×{s['height']}"),
        (
            "intrinsics",
            f"fx={s['fx']:.3f} fy={s['fy']:.3f} cx={s['cx']:.3f} cy={s['cy']:.3f} px",
        ),
        ("camera", s["camera_source"]),
        ("depth unit", f"{s['depth_unit_m'] * 1000:g} mm"),
        ("fps", f"{s['fps']:.3f}"),
        ("duration", f"{s['duration_s']:.3f} s"),
        ("depth range", rng),
    ]
    return "\n".join(f"{k + ':':<12} {v}" for k, v in rows)


def _value(v) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k} {_value(x)}" for k, x in v.items()) or "—"
    return "—" if v is None else str(v)


def _text_of(d: dict) -> str:
    """A pose sequence's or a profile's facts, one `key: value` line each."""
    return "\n".join(f"{k.replace('_', ' ') + ':':<24} {_value(v)}" for k, v in d.items())


EPILOG = """\b
Examples:
  hpe info samples/gestures                 a capture: kind, camera, frames, depth
  hpe info poses.h5                         a pose file: statuses, model, profile
  hpe info me.json --json                   a calibration profile, as JSON
"""


@click.command("info", epilog=EPILOG)
@click.argument("input_path", metavar="INPUT", type=click.Path())
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
@capture_options
@quiet_opt
def command(capture, as_json: bool, quiet: bool) -> None:
    """Show what the tool sees in INPUT: a capture (kind, camera, frames, timing, depth
    range), a pose sequence (frames, statuses, model or fingertips only, source, profile) or
    a calibration profile (hand, finger lengths, quality)."""
    from hpe_cli.commands.info import describe_poses, describe_profile, run_info, what_is

    kind = what_is(capture.path)
    if kind == "poses":
        summary = describe_poses(capture.path)
    elif kind == "profile":
        summary = describe_profile(capture.path)
    else:
        summary = run_info(capture).to_dict()
    if as_json:
        click.echo(json.dumps(summary))
    elif kind == "capture":
        click.echo(_text(summary))
    else:
        click.echo(_text_of(summary))
