"""Export a pose sequence (formats/pose_sequence.md) to BVH, CSV or JSON.

`export(poses, out, …)` picks the format from OUT's suffix, reads the frames it needs
(`load_poses`), writes `OUT.partial` and renames it to OUT when complete. BVH needs the hand
model's pose (`/joint_angles`, `/global_rotation`, `/global_position`, root attribute
`profile`); CSV and JSON need only `/joints`. Conventions: formats/bvh.md, formats/export.md.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hpe_cli.errors import HpeError
from hpe_cli.io.pose_file import parse_frames

log = logging.getLogger("hpe")

FORMATS = {".bvh": "bvh", ".csv": "csv", ".json": "json"}
UNIT_SCALE = {"mm": 1000.0, "cm": 100.0, "m": 1.0}  # metres → unit
DEFAULT_UNITS = {"bvh": "cm", "csv": "m", "json": "m"}
MODEL_SERIES = ("joint_angles", "global_rotation", "global_position")


@dataclass
class PoseData:
    """The selected frames of a pose sequence, in the file's units (metres, camera frame).

    `index` (T,) frame indices in the file; `timestamps` (T,) s; `status` (T,) codes;
    `joints` (T, 21, 3) m, NaN where unknown. With the model: `angles` (T, 20) rad,
    `rotation` (T, 4) quaternion w, x, y, z (hand frame → camera), `position` (T, 3) m.
    """

    path: Path
    index: np.ndarray
    timestamps: np.ndarray
    status: np.ndarray
    status_names: dict[int, str]
    joints: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)
    angles: np.ndarray | None = None
    rotation: np.ndarray | None = None
    position: np.ndarray | None = None
    profile: Any = None  # hpe_cli.model.profile.Profile

    @property
    def hand(self) -> str:
        if self.profile is not None:
            return self.profile.hand
        return str(self.attrs.get("hand", "right"))

    def status_name(self, code: int) -> str:
        return self.status_names.get(int(code), f"code {int(code)}")


@dataclass
class ExportResult:
    """What was written: frame count, frame time (s), and the frames that held a pose."""

    out: Path
    fmt: str
    frames: int
    frame_time: float | None = None
    resampled: bool = False
    held: list[int] = field(default_factory=list)
    units: str = "m"


def load_poses(path: str | Path, frames: str | None = None, model: bool = False) -> PoseData:
    """Read the frames `frames` (A:B) of pose sequence `path`; with `model`, also the hand
    model's pose and profile. HpeError (one line, naming the file) when something is missing."""
    from hpe_cli.io.pose_file import frame_status_names, open_pose_sequence, read_attr_json

    path = Path(path)
    with open_pose_sequence(path) as f:
        ds = f.get("joints")
        if ds is None or not hasattr(ds, "shape"):
            raise HpeError(f"{path}: no /joints in this pose sequence, nothing to export")
        if ds.ndim != 3 or ds.shape[1:] != (21, 3):
            raise HpeError(f"{path}: /joints has shape {ds.shape}, expected (frames, 21, 3)")
        n = ds.shape[0]
        idx = parse_frames(frames, n)
        if len(idx) == 0:
            raise HpeError(f"{path}: --frames {frames} selects no frame of {n}")
        sel = slice(idx.start, idx.stop, idx.step) if idx.step == 1 else np.asarray(idx)

        def series(name: str, shape: tuple[int, ...], fill: float) -> np.ndarray:
            d = f.get(name)
            if d is None:
                return np.full((len(idx), *shape), fill)
            if d.shape != (n, *shape):
                raise HpeError(f"{path}: /{name} has shape {d.shape}, expected {(n, *shape)}")
            return np.asarray(d[sel], dtype=np.float64)

        attrs = {
            k: read_attr_json(f, k)
            for k in ("hand", "kind", "source", "camera", "frame_status_codes")
            if k in f.attrs
        }
        data = PoseData(
            path=path,
            index=np.arange(n)[sel],
            timestamps=series("timestamps", (), np.nan),
            status=series("frame_status", (), 0).astype(np.int64),
            status_names=frame_status_names(f),
            joints=np.asarray(ds[sel], dtype=np.float64),
            attrs=attrs,
        )
        if model:
            _load_model(f, path, data, series)
    return data


def _load_model(f: Any, path: Path, data: PoseData, series: Callable[..., np.ndarray]) -> None:
    from hpe_cli.io.pose_file import read_attr_json
    from hpe_cli.model.profile import profile_from_json

    missing = [f"/{k}" for k in MODEL_SERIES if k not in f]
    if "profile" not in f.attrs:
        missing.append("root attribute profile")
    if missing:
        raise HpeError(
            f"{path}: BVH needs the hand model's pose, but {', '.join(missing)} "
            f"{'is' if len(missing) == 1 else 'are'} missing (a fingertips-only track?): "
            "track with a calibration profile so that the model runs, or export .csv/.json"
        )
    text = f.attrs["profile"]
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    if not isinstance(text, str):
        text = json.dumps(read_attr_json(f, "profile"), default=str)
    data.profile = profile_from_json(text, source=f"{path} (profile attribute)")
    data.angles = series("joint_angles", (20,), np.nan)
    data.rotation = series("global_rotation", (4,), np.nan)
    data.position = series("global_position", (3,), np.nan)


def _format_of(out: Path) -> str:
    fmt = FORMATS.get(out.suffix.lower())
    if fmt is None:
        raise HpeError(f"{out}: unknown export format {out.suffix!r} (use .bvh, .csv or .json)")
    return fmt


def frame_ranges(frames: Sequence[int]) -> str:
    """[3, 4, 5, 9] → '3–5, 9'."""
    out: list[str] = []
    f = sorted(int(x) for x in frames)
    i = 0
    while i < len(f):
        j = i
        while j + 1 < len(f) and f[j + 1] == f[j] + 1:
            j += 1
        out.append(str(f[i]) if i == j else f"{f[i]}–{f[j]}")
        i = j + 1
    return ", ".join(out)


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
        given = [o for o, v in (("--up", up), ("--names", names), ("--fps", fps)) if v]
        if given:
            raise HpeError(
                f"{out}: {', '.join(given)} {'applies' if len(given) == 1 else 'apply'} to "
                "BVH only "
                f"({fmt.upper()} keeps camera coordinates and the file's timestamps)"
            )
    units = units or DEFAULT_UNITS[fmt]
    if units not in UNIT_SCALE:
        raise HpeError(f"--units {units!r}: expected one of {', '.join(UNIT_SCALE)}")
    if out.exists() and not force:
        raise HpeError(f"{out}: exists already (use --force to overwrite)")
    if out.is_dir():
        raise HpeError(f"{out}: is a folder")
    data = load_poses(poses, frames, model=fmt == "bvh")
    tmp = out.with_name(out.name + ".partial")
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            if fmt == "bvh":
                from hpe_cli.export.bvh import write_bvh

                res = write_bvh(fh, data, fps=fps, units=units, up=up or "y", names=names)
            elif fmt == "csv":
                from hpe_cli.export.tabular import write_csv

                res = write_csv(fh, data, units=units)
            else:
                from hpe_cli.export.tabular import write_json

                res = write_json(fh, data, units=units)
        os.replace(tmp, out)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise HpeError(f"{out}: cannot write ({e.strerror or e})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    res.out = out
    return res


__all__ = ["ExportResult", "PoseData", "export", "load_poses", "parse_frames"]
