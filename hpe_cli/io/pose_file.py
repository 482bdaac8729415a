"""HDF5 pose sequences (formats/pose_sequence.md), written frame by frame.

The writer appends to resizable datasets chunked along time, in a file named `OUT.partial`
that is renamed to `OUT` when the writer closes — also when the run is interrupted, so every
frame finished so far is kept in a valid file.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from hpe_cli import __version__
from hpe_cli.errors import HpeError

FORMAT_NAME = "hpe-pose-sequence"
FORMAT_VERSION = 1

# /frame_status codes
FRAME_STATUS = {
    "ok": 0,  # hand found and measured
    "no_hand": 1,  # nothing hand-like in range
    "missing_frame": 2,  # the capture's frame was unreadable
    "reinitialised": 3,  # model re-initialised from the frame's own detection
    "fingertips_only": 4,  # hand found, no model (no calibration)
    "held": 5,  # hand lost: last pose held
}


class PoseWriter:
    """Append per-frame records to an HDF5 pose sequence.

    `series` maps a dataset name to (per-frame shape, dtype, fill value); `static` maps a
    name to an array written once; `attrs` are root attributes (dicts become JSON);
    `ragged` maps a name to (row shape, dtype) of a dataset that grows by `extend`.
    """

    def __init__(
        self,
        path: str | Path,
        series: dict[str, tuple[tuple[int, ...], str, Any]],
        static: dict[str, Any] | None = None,
        attrs: dict[str, Any] | None = None,
        force: bool = False,
        flush_every: int = 30,
        ragged: dict[str, tuple[tuple[int, ...], str]] | None = None,
    ) -> None:
        import h5py

        self.path = Path(path)
        if self.path.exists() and not force:
            raise HpeError(f"{self.path}: exists already (use --force to overwrite)")
        self.tmp = self.path.with_name(self.path.name + ".partial")
        try:
            self.f = h5py.File(self.tmp, "w")
        except OSError as e:
            raise HpeError(f"{self.path}: cannot create ({e})") from None
        self.series = series
        self.flush_every = flush_every
        self.n = 0
        a = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "units": "m",
            "coordinate_frame": "camera: x right, y down, z forward (metres)",
            "tool_version": __version__,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "frame_status_codes": FRAME_STATUS,
        }
        a.update(attrs or {})
        for k, v in a.items():
            self.f.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v
        for name, value in (static or {}).items():
            arr = np.asarray(value)
            if arr.dtype.kind == "U":
                arr = arr.astype(h5py.string_dtype())
            self.f.create_dataset(name, data=arr)
        for name, (shape, dtype, _fill) in series.items():
            self.f.create_dataset(
                name,
                shape=(0, *shape),
                maxshape=(None, *shape),
                dtype=dtype,
                chunks=(64, *shape),
                compression="gzip",
                compression_opts=4,
                shuffle=True,
            )

        for name, (shape, dtype) in (ragged or {}).items():
            self.f.create_dataset(
                name,
                shape=(0, *shape),
                maxshape=(None, *shape),
                dtype=dtype,
                chunks=(1024, *shape),
                compression="gzip",
                shuffle=True,
            )

    def extend(self, name: str, rows: np.ndarray) -> int:
        """Append rows to a ragged dataset; returns the index of the first one."""
        ds = self.f[name]
        start = ds.shape[0]
        if len(rows):
            ds.resize(start + len(rows), axis=0)
            ds[start:] = rows
        return start

    def append(self, record: dict[str, Any]) -> None:
        """One frame; names missing from `record` get their fill value."""
        unknown = set(record) - set(self.series)
        if unknown:
            raise KeyError(f"unknown series {sorted(unknown)}")
        i = self.n
        for name, (shape, dtype, fill) in self.series.items():
            ds = self.f[name]
            ds.resize(i + 1, axis=0)
            ds[i] = record[name] if name in record else np.full(shape, fill, dtype=dtype)
        self.n += 1
        if self.n % self.flush_every == 0:
            self.f.flush()

    def set_attr(self, name: str, value: Any) -> None:
        self.f.attrs[name] = json.dumps(value) if isinstance(value, (dict, list)) else value

    def close(self) -> None:
        if self.f is None:
            return
        self.f.attrs["frames"] = self.n
        self.f.close()
        self.f = None
        os.replace(self.tmp, self.path)

    def __enter__(self) -> PoseWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_attr_json(f: Any, name: str, default: Any = None) -> Any:
    """A root attribute that may hold JSON text."""
    if name not in f.attrs:
        return default
    v = f.attrs[name]
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, str) and v[:1] in "[{":
        return json.loads(v)
    return v


def open_pose_sequence(path: str | Path) -> Any:
    """Open a pose sequence for reading (an h5py.File); HpeError naming the file if it is
    missing, not HDF5, or not in the layout of formats/pose_sequence.md."""
    import h5py

    path = Path(path)
    if not path.exists():
        raise HpeError(f"{path}: no such file")
    if path.is_dir():
        raise HpeError(f"{path}: is a folder, not a pose sequence (.h5)")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise HpeError(f"{path}: not an HDF5 file or unreadable") from None
    fmt = f.attrs.get("format", "")
    if isinstance(fmt, bytes):
        fmt = fmt.decode("utf-8", "replace")
    if fmt != FORMAT_NAME:
        f.close()
        raise HpeError(
            f"{path}: not a pose sequence (attribute format={fmt!r}, expected {FORMAT_NAME!r})"
        )
    return f


def frame_status_names(f: Any) -> dict[int, str]:
    """code → name of `/frame_status`, from the `frame_status_codes` attribute (or the defaults)."""
    codes = read_attr_json(f, "frame_status_codes", None)
    if not isinstance(codes, dict):
        codes = FRAME_STATUS
    out: dict[int, str] = {}
    for name, code in codes.items():
        try:
            out[int(code)] = str(name)
        except (TypeError, ValueError):
            continue
    return out


def parse_frames(spec: str | None, n: int) -> range:
    """`A:B` (Python slice, B exclusive, either may be empty or negative) → frame indices."""
    if spec is None:
        return range(n)
    parts = spec.split(":")
    try:
        if len(parts) == 1:
            a = int(parts[0])
            return range(n)[slice(a, a + 1 if a != -1 else None)]
        if len(parts) != 2:
            raise ValueError
        a = int(parts[0]) if parts[0].strip() else None
        b = int(parts[1]) if parts[1].strip() else None
    except ValueError:
        raise HpeError(f"--frames {spec!r}: expected A:B (frame indices, B exclusive)") from None
    return range(n)[slice(a, b)]
