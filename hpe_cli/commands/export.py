"""`hpe export`: a pose sequence (formats/pose_sequence.md) to BVH, CSV or JSON.

`export(poses, out, …)` picks the format from OUT's suffix, reads the frames it needs
(`load_poses`), writes `OUT.partial` and renames it to OUT when complete. BVH needs the hand
model's pose (`/joint_angles`, `/global_rotation`, `/global_position`, root attribute
`profile`); CSV and JSON need only `/joints`. Conventions: formats/bvh.md, formats/export.md.
"""

from __future__ import annotations

from pathlib import Path

from hpe_cli.core.errors import HpeError
from hpe_cli.core.output import StagedOutput, os_error
from hpe_cli.export.base import DEFAULT_UNITS, UNIT_SCALE, ExportResult
from hpe_cli.io.pose_sequence import PoseSequence, read_pose_sequence

FORMATS = {".bvh": "bvh", ".csv": "csv", ".json": "json"}
_READ = ("timestamps", "frame_status", "joints")


def load_poses(path: str | Path, frames: str | None = None, model: bool = False) -> PoseSequence:
    """The frames `frames` (A:B) of pose sequence `path` that an export needs; with `model`,
    also the hand model's pose and profile. HpeError (one line, naming the file) when
    something is missing."""
    from hpe_cli.export.bvh import MODEL_POSE, require_model_pose

    data = read_pose_sequence(path, _READ + (MODEL_POSE if model else ()), frames)
    if data.get("joints") is None:
        raise HpeError(f"{data.path}: no /joints in this pose sequence, nothing to export")
    if model:
        require_model_pose(data)
    return data


def _format_of(out: Path) -> str:
    fmt = FORMATS.get(out.suffix.lower())
    if fmt is None:
        raise HpeError(f"{out}: unknown export format {out.suffix!r} (use .bvh, .csv or .json)")
    return fmt


def export(
    poses: str | Path,
    out: str | Path,
    frames: str | None = None,
    fps: float | None = None,
    units: str | None = None,
    up: str | None = None,
    names: str | None = None,
    force: bool = False,
) -> ExportResult:
    """Export pose sequence `poses` to `out` (.bvh, .csv, .json); see formats/bvh.md and
    formats/export.md. `units` mm|cm|m (default cm for BVH, m for CSV/JSON); `up`, `names`
    and `fps` are BVH options (default y, default, the median rate of the timestamps)."""
    out = Path(out)
    fmt = _format_of(out)
    if fmt != "bvh":
        given = [o for o, v in (("--up", up), ("--names", names), ("--out-fps", fps)) if v]
        if given:
            raise HpeError(
                f"{out}: {', '.join(given)} {'applies' if len(given) == 1 else 'apply'} to "
                "BVH only "
                f"({fmt.upper()} keeps camera coordinates and the file's timestamps)"
            )
    units = units or DEFAULT_UNITS[fmt]
    if units not in UNIT_SCALE:
        raise HpeError(f"--units {units!r}: expected one of {', '.join(UNIT_SCALE)}")
    staged = StagedOutput(out, force, inputs=(poses,))
    try:
        data = load_poses(poses, frames, model=fmt == "bvh")
        with open(staged.tmp, "w", encoding="utf-8", newline="") as fh:
            if fmt == "bvh":
                from hpe_cli.export.bvh import write_bvh

                res = write_bvh(fh, data, fps=fps, units=units, up=up or "y", names=names)
            elif fmt == "csv":
                from hpe_cli.export.tabular import write_csv

                res = write_csv(fh, data, units=units)
            else:
                from hpe_cli.export.tabular import write_json

                res = write_json(fh, data, units=units)
        staged.commit()
    except OSError as e:
        staged.discard()
        raise os_error(out, e) from None
    except BaseException:
        staged.discard()
        raise
    res.out = out
    return res


__all__ = ["ExportResult", "FORMATS", "UNIT_SCALE", "export", "load_poses"]
