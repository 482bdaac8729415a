"""CSV and JSON export of `/joints` (formats/export.md).

Both keep the file's camera coordinates (x right, y down, z forward) and its timestamps, in
the units asked for (default metres). CSV: one row per frame, `frame,time_s,status` then
`<joint>_x_<unit>`, `_y_`, `_z_` for the 21 joints; unknown values are empty cells. JSON: one
document (formats/export-json.schema.json) with metadata and a `frames` array; an unknown
joint is null.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import IO, Any

import numpy as np

from hpe_cli.export.base import UNIT_SCALE, ExportResult
from hpe_cli.io.pose_sequence import PoseSequence
from hpe_cli.model.hand_model import JOINT_NAMES, PARENTS

JSON_FORMAT = "hpe-pose-export"
JSON_VERSION = 1
DECIMALS = {"m": 6, "cm": 4, "mm": 3}  # 1 µm in every unit
COORDINATE_FRAME = "camera: x right, y down, z forward"


def csv_columns(units: str = "m") -> list[str]:
    """Header of the CSV: frame, time_s, status, then x, y, z of each joint with the unit."""
    cols = ["frame", "time_s", "status"]
    for name in JOINT_NAMES:
        cols += [f"{name}_{axis}_{units}" for axis in "xyz"]
    return cols


def _fmt(values: np.ndarray, decimals: int) -> np.ndarray:
    """Numbers → strings with `decimals` places; NaN → ''."""
    s = np.char.mod(f"%.{decimals}f", np.nan_to_num(values))
    return np.where(np.isfinite(values), s, "")


def _status_names(data: PoseSequence) -> np.ndarray:
    return np.array([data.status_name(c) for c in data.status], dtype=object)


def fps_of(timestamps: np.ndarray) -> float | None:
    """Median frame rate (Hz) of timestamps (s); None with fewer than two finite ones."""
    t = np.asarray(timestamps, dtype=np.float64)
    t = t[np.isfinite(t)]
    step = np.diff(t)
    step = step[step > 0]
    return round(float(1.0 / np.median(step)), 6) if step.size else None


def write_csv(fh: IO[str], data: PoseSequence, units: str = "m") -> ExportResult:
    """Write one CSV row per frame to `fh` (a text stream opened with newline='')."""
    scale, nd = UNIT_SCALE[units], DECIMALS[units]
    joints = _fmt(data.joints.reshape(len(data.joints), -1) * scale, nd)
    cells = np.column_stack(
        [data.index.astype(str), _fmt(data.timestamps, 6), _status_names(data), joints]
    )
    fh.write(",".join(csv_columns(units)) + "\r\n")
    fh.write("".join(",".join(row) + "\r\n" for row in cells.tolist()))
    return ExportResult(Path(), "csv", len(cells), units=units)


def json_document(data: PoseSequence, units: str = "m") -> dict[str, Any]:
    """The JSON export (formats/export-json.schema.json) as a dict."""
    scale, nd = UNIT_SCALE[units], DECIMALS[units]
    j = np.round(data.joints * scale, nd)
    known = np.isfinite(j).all(axis=-1)
    rows = j.tolist()
    status = _status_names(data)
    times = [None if not math.isfinite(t) else round(t, 6) for t in data.timestamps.tolist()]
    frames = [
        {
            "frame": int(i),
            "time_s": times[k],
            "status": str(status[k]),
            "joints": [p if ok else None for p, ok in zip(rows[k], known[k].tolist(), strict=True)],
        }
        for k, i in enumerate(data.index.tolist())
    ]
    codes = {name: code for code, name in sorted(data.status_names.items())}
    return {
        "format": JSON_FORMAT,
        "format_version": JSON_VERSION,
        "source": str(data.path),
        "kind": data.attrs.get("kind"),
        "hand": data.hand,
        "units": units,
        "coordinate_frame": COORDINATE_FRAME,
        "fps": fps_of(data.timestamps),
        "camera": data.attrs.get("camera") if isinstance(data.attrs.get("camera"), dict) else None,
        "joint_names": list(JOINT_NAMES),
        "parents": PARENTS.tolist(),
        "frame_status_codes": codes,
        "frames": frames,
    }


def write_json(fh: IO[str], data: PoseSequence, units: str = "m") -> ExportResult:
    """Write the JSON document to `fh` (compact: one frame a line)."""
    doc = json_document(data, units)
    frames = doc.pop("frames")
    head = json.dumps(doc, indent=1, allow_nan=False)[:-2]  # without the closing "\n}"
    body = ",\n  ".join(json.dumps(f, separators=(",", ":"), allow_nan=False) for f in frames)
    fh.write(f'{head},\n "frames": [\n  {body}\n ]\n}}\n')
    return ExportResult(Path(), "json", len(frames), units=units)
