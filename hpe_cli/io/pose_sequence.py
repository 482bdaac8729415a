"""HDF5 pose sequences (formats/pose_sequence.md): the one definition of the layout, its writer
and its reader.

`hpe track` writes estimates and `hpe synth` writes ground truth in this layout; `export`,
`render` and `evaluate` read it with `read_pose_sequence`. Per-frame datasets grow along the first
axis (time), chunked by `CHUNK_FRAMES` frames; the file is written under a temporary name and
renamed into place when complete (core/output.py); an interrupted run keeps every frame finished
in a valid file whose `complete` attribute is False.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from hpe_cli import __version__
from hpe_cli.core.errors import HpeError
from hpe_cli.core.hdf5 import attr_str, open_for_writing, read_attr_json, write_attrs
from hpe_cli.core.output import StagedOutput, StagedWriter, os_error
from hpe_cli.model.alignment import CASES
from hpe_cli.model.hand_model import FINGERS, TIP_JOINTS

FORMAT_NAME = "hpe-pose-sequence"
FORMAT_VERSION = 1
CHUNK_FRAMES = 64  # per-frame datasets: frames per chunk
CHUNK_POINTS = 1024  # /paths/points: rows per chunk
MAX_CANDIDATES = 8  # /candidates: fingertip candidates kept per frame

# /frame_status codes
FRAME_STATUS = {
    "ok": 0,  # hand found and measured
    "no_hand": 1,  # nothing hand-like in range
    "missing_frame": 2,  # the capture's frame was unreadable
    "reinitialised": 3,  # model re-initialised from the frame's own detection
    "fingertips_only": 4,  # hand found, no model (no calibration)
    "held": 5,  # hand lost: last pose held
}
# statuses of a frame whose hand pose was estimated from that frame
HAND_ESTIMATED = (FRAME_STATUS["ok"], FRAME_STATUS["reinitialised"])
# /alignment_case codes: the alignment stage's cases in their order (model/alignment.py)
ALIGNMENT_CASE = {name: code for code, name in enumerate(CASES)}


@dataclass(frozen=True)
class Series:
    """A per-frame dataset: the shape of one frame, dtype, fill value where a frame has none,
    unit and meaning."""

    shape: tuple[int, ...]
    dtype: str
    fill: Any
    unit: str
    meaning: str


# Every per-frame dataset of the format.
SERIES: dict[str, Series] = {
    "timestamps": Series((), "f8", np.nan, "s", "seconds from the capture's first frame"),
    "frame_status": Series((), "u1", FRAME_STATUS["no_hand"], "", "code (frame_status_codes)"),
    "joints": Series((21, 3), "f4", np.nan, "m", "the 21 joints (joint_names)"),
    "visible": Series((21,), "bool", False, "", "ground truth: the joint's surface is seen"),
    "fingertips": Series((5, 3), "f4", np.nan, "m", "thumb, index, middle, ring, little tips"),
    "palm_center": Series((3,), "f4", np.nan, "m", "palm centre"),
    "carpus": Series((3,), "f4", np.nan, "m", "carpus (wrist) point"),
    "palm_radius": Series((), "f4", np.nan, "m", "inscribed palm circle's radius"),
    "palm_normal": Series((3,), "f4", np.nan, "", "unit normal of the palm, toward the camera"),
    "palm_center_px": Series((2,), "f4", np.nan, "px", "palm centre (u, v)"),
    "carpus_px": Series((2,), "f4", np.nan, "px", "carpus (u, v)"),
    "candidates": Series(
        (MAX_CANDIDATES, 3), "f4", np.nan, "m", "fingertip candidates before identity"
    ),
    "paths/offsets": Series((5, 2), "i8", 0, "", "start and count in /paths/points per finger"),
    "joint_angles": Series((20,), "f4", np.nan, "rad", "joint angles (joint_angle_names)"),
    "global_position": Series((3,), "f4", np.nan, "m", "origin of the hand frame (wrist)"),
    "global_rotation": Series((4,), "f4", np.nan, "", "hand frame → camera, quaternion w,x,y,z"),
    "fingers_measured": Series((5,), "bool", False, "", "finger aligned to a geodesic path"),
    "alignment_case": Series((5,), "u1", 0, "", "alignment case code per finger"),
    "icp_fitness": Series((), "f4", np.nan, "", "palm ICP: fraction of matched points"),
    "icp_rmse": Series((), "f4", np.nan, "m", "palm ICP residual"),
}


def dataset_attrs(name: str) -> dict[str, Any]:
    """What a dataset of the format says of itself (formats/pose_sequence.md): `units` (SI,
    "1" for a pure number, "code" for a code), `description`, and where they apply the codes,
    the quaternion's component order, the order of the fingers, the coordinate frame."""
    if name in SERIES:
        sp = SERIES[name]
        units = sp.unit or ("code" if sp.dtype == "u1" else "1")
        out: dict[str, Any] = {"units": units, "description": sp.meaning, "per": "frame"}
    elif name in RAGGED:
        out = {"units": "m", "description": RAGGED_MEANING[name], "per": "point"}
    else:
        out = {"description": STATIC.get(name, "")}
    if name == "frame_status":
        out["codes"] = FRAME_STATUS
    elif name == "global_rotation":
        out["quaternion_order"] = "w,x,y,z"
    if name == "alignment_case":
        out["codes"] = ALIGNMENT_CASE
    if name in ("fingertips", "fingers_measured", "alignment_case", "paths/offsets"):
        out["order"] = ",".join(FINGERS)
    if out.get("units") == "m" and name not in ("palm_radius", "icp_rmse"):
        out["coordinate_frame"] = "camera: x right, y down, z forward (metres)"
    if out.get("units") == "px":
        out["coordinate_frame"] = "image: u right, v down, pixel centres at integers"
    return out


# Datasets that grow by rows of their own (not one per frame): name → (row shape, dtype).
RAGGED: dict[str, tuple[tuple[int, ...], str]] = {"paths/points": ((3,), "f4")}
RAGGED_MEANING = {"paths/points": "the geodesic paths' points, tip first (see /paths/offsets)"}
# Datasets written once: name → meaning.
STATIC = {
    "joint_names": "joint names, the order of /joints",
    "joint_angle_names": "joint-angle names, the order of /joint_angles",
    "skeleton_parents": "parent joint of each joint, -1 for the wrist",
    "bone_lengths": "length of the bone from each joint's parent (m; 0 for the wrist)",
    "finger_lengths": "MCP → tip per finger (m)",
    "joint_radii": "ground truth: flesh radius around each joint (m)",
}

# What each writer writes, in order.
TRACK_SERIES = (
    "timestamps",
    "frame_status",
    "fingertips",
    "joints",
    "palm_center",
    "carpus",
    "palm_radius",
    "palm_normal",
    "palm_center_px",
    "carpus_px",
    "candidates",
    "paths/offsets",
)
MODEL_SERIES = (
    "joint_angles",
    "global_position",
    "global_rotation",
    "fingers_measured",
    "alignment_case",
    "icp_fitness",
    "icp_rmse",
)
TRUTH_SERIES = (
    "timestamps",
    "frame_status",
    "joints",
    "visible",
    "fingertips",
    "palm_center",
    "carpus",
    "joint_angles",
    "global_position",
    "global_rotation",
)


class PoseWriter(StagedWriter):
    """Append per-frame records to a pose sequence.

    `series` names the per-frame datasets (keys of `SERIES`) in the order they are created;
    `static` maps a name of `STATIC` to an array written once; `attrs` are root attributes
    (dicts become JSON); `ragged` names datasets of `RAGGED` that grow by `extend`.

    Frames are buffered and written `CHUNK_FRAMES` at a time, and the file is flushed at least
    every `flush_s` seconds. The output rule (core/output.py) applies: used as a context
    manager, the file is renamed into place when the block ends normally (`complete` = True);
    on an interruption every frame finished is kept, in a valid file marked incomplete
    (`complete` = False, `frames`: the frames written); on any other error the temporary is
    removed and an earlier output stays as it was. `lock`: the output's lock if the command
    took it before its work (core/output.py, `lock_output`).
    """

    def __init__(
        self,
        path: str | Path,
        series: tuple[str, ...],
        static: dict[str, Any] | None = None,
        attrs: dict[str, Any] | None = None,
        force: bool = False,
        flush_s: float = 2.0,
        ragged: tuple[str, ...] = (),
        inputs: tuple[str | Path, ...] = (),
        lock=None,
    ) -> None:
        import h5py

        unknown = [n for n in (*series, *(static or {}), *ragged) if n not in _ALL_NAMES]
        if unknown:
            raise KeyError(f"not datasets of the pose-sequence format: {unknown}")
        self.out = StagedOutput(path, force, inputs=inputs, lock=lock)
        self.path = self.out.path
        self.tmp = self.out.tmp
        self.f = self._io = None
        self.series = {name: SERIES[name] for name in series}
        self.flush_s = flush_s
        self.n = 0  # frames appended
        self.written = 0  # frames in the file
        self._buffer: list[dict[str, Any]] = []
        self._ragged: dict[str, list[np.ndarray]] = {name: [] for name in ragged}
        self._ragged_n = {name: 0 for name in ragged}
        self._last_flush = time.monotonic()
        with self._writing():
            self.f, self._io = open_for_writing(self.tmp, "w")
            write_attrs(
                self.f,
                {
                    "format": FORMAT_NAME,
                    "format_version": FORMAT_VERSION,
                    "units": "m",
                    "coordinate_frame": "camera: x right, y down, z forward (metres)",
                    "tool_version": __version__,
                    "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                    "frame_status_codes": FRAME_STATUS,
                    "complete": False,
                    "frames": 0,
                    **(attrs or {}),
                },
            )
            for name, value in (static or {}).items():
                arr = np.asarray(value)
                if arr.dtype.kind == "U":
                    arr = arr.astype(h5py.string_dtype())
                ds = self.f.create_dataset(name, data=arr)
                write_attrs(ds, dataset_attrs(name))
            for name, sp in self.series.items():
                ds = self.f.create_dataset(
                    name,
                    shape=(0, *sp.shape),
                    maxshape=(None, *sp.shape),
                    dtype=sp.dtype,
                    chunks=(CHUNK_FRAMES, *sp.shape),
                    compression="gzip",
                    compression_opts=4,
                    shuffle=True,
                )
                write_attrs(ds, dataset_attrs(name))
            for name in ragged:
                shape, dtype = RAGGED[name]
                ds = self.f.create_dataset(
                    name,
                    shape=(0, *shape),
                    maxshape=(None, *shape),
                    dtype=dtype,
                    chunks=(CHUNK_POINTS, *shape),
                    compression="gzip",
                    shuffle=True,
                )
                write_attrs(ds, dataset_attrs(name))
            self.f.flush()
            self._io.check()

    @classmethod
    def resume(
        cls,
        path: str | Path,
        series: tuple[str, ...],
        ragged: tuple[str, ...] = (),
        inputs: tuple[str | Path, ...] = (),
        flush_s: float = 2.0,
        lock=None,
    ) -> PoseWriter:
        """Continue an incomplete pose sequence (`complete` False) after its last frame: a
        copy of it is staged and grown; the original stays until the copy is complete."""
        import shutil

        self = cls.__new__(cls)
        self.out = StagedOutput(path, True, inputs=inputs, lock=lock)
        self.path, self.tmp = self.out.path, self.out.tmp
        self.f = self._io = None
        self.series = {name: SERIES[name] for name in series}
        self.flush_s = flush_s
        self._buffer, self._ended = [], False
        self._last_flush = time.monotonic()
        with self._writing():
            shutil.copy2(self.path, self.tmp)
            self.f, self._io = open_for_writing(self.tmp, "a")
            self.written = self.n = int(self.f.attrs.get("frames", 0))
            for name in self.series:
                if name not in self.f:
                    raise HpeError(f"{self.path}: has no /{name}; it cannot be resumed")
                self.f[name].resize(self.written, axis=0)  # frames after the last flush
            self._ragged = {name: [] for name in ragged}
            self._ragged_n = {name: int(self.f[name].shape[0]) for name in ragged}
        return self

    def extend(self, name: str, rows: np.ndarray) -> int:
        """Append rows to a ragged dataset; returns the index of the first one."""
        start = self._ragged_n[name]
        if len(rows):
            self._ragged[name].append(np.asarray(rows))
            self._ragged_n[name] += len(rows)
        return start

    def append(self, record: dict[str, Any]) -> None:
        """One frame; names missing from `record` get their fill value."""
        unknown = set(record) - set(self.series)
        if unknown:
            raise KeyError(f"unknown series {sorted(unknown)}")
        self._buffer.append(record)
        self.n += 1
        if len(self._buffer) >= CHUNK_FRAMES or time.monotonic() - self._last_flush > self.flush_s:
            self.flush()

    def flush(self) -> None:
        """Write the buffered frames and flush the file to disk."""
        if self.f is None:
            return
        with self._writing():
            self._write_buffer()
            self.f.attrs["frames"] = self.written
            self.f.flush()
            self._io.check()
        self._last_flush = time.monotonic()

    @contextmanager
    def _writing(self):
        """Writes to the file: an error of the file system (the first one the guard kept, if
        any) removes the temporary and becomes one line naming the output; so does any error
        that stops the file being made (an HpeError)."""
        try:
            yield
        except (OSError, RuntimeError) as e:
            e = self._io.error if self._io is not None and self._io.error else e
            self._fail()
            raise _write_error(self.path, e) from None
        except HpeError:
            self._fail()
            raise

    def _write_buffer(self, f=None) -> None:
        """The buffered frames and ragged rows, each dataset grown once."""
        f = self.f if f is None else f
        for name, parts in self._ragged.items():
            if parts:
                rows = np.concatenate(parts)
                ds = f[name]
                start = ds.shape[0]
                ds.resize(start + len(rows), axis=0)
                ds[start:] = rows
                parts.clear()
        if not self._buffer:
            return
        k, i = len(self._buffer), self.written
        for name, sp in self.series.items():
            block = np.empty((k, *sp.shape), dtype=sp.dtype)
            block[...] = sp.fill
            for j, rec in enumerate(self._buffer):
                if name in rec:
                    block[j] = rec[name]
            ds = f[name]
            ds.resize(i + k, axis=0)
            ds[i:] = block
        self.written += k
        self._buffer.clear()

    def _fail(self) -> None:
        """After a write error: close what can be closed, remove the temporary."""
        if self.f is not None:
            try:
                self.f.close()
            except Exception:  # noqa: BLE001  (a file that failed to write may fail to close)
                pass
            self.f = None
        if self._io is not None:
            self._io.close()
        self._ended = True
        self.out.discard()

    @property
    def count(self) -> int:
        return self.written

    def _finish(self, complete: bool) -> None:
        """Write what is buffered; close the file with its frame count and completeness."""
        if self.f is None:
            return
        f, self.f = self.f, None
        try:
            self._write_buffer(f)
            f.attrs["frames"] = self.written
            f.attrs["complete"] = bool(complete)
            f.close()
            self._io.close()
            self._io.check()
        except (OSError, RuntimeError) as e:
            try:
                f.close()
            except Exception:  # noqa: BLE001  (a file that failed to write may fail to close)
                pass
            self._io.close()
            if self._io.error is not None:  # the file system's error, not HDF5's echo of it
                raise self._io.error from None
            raise e if isinstance(e, OSError) else OSError(str(e)) from None


def _write_error(path: Path, e: Exception) -> HpeError:
    if isinstance(e, OSError) and e.errno is not None:
        return os_error(path, e)
    return HpeError(f"{path}: cannot write ({e})")


_ALL_NAMES = {*SERIES, *RAGGED, *STATIC}


def select_frames(spec: str | None, n: int) -> range:
    """`A:B` (Python slice, B exclusive, either may be empty or negative) or `A` → frame
    indices of a sequence of n frames; None: all."""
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


@dataclass
class PoseSequence:
    """The frames `index` of a pose sequence as read: metres, seconds, radians, NaN where
    unknown. `frames` is the number of frames in the file; `data` holds the per-frame datasets
    that were read and exist (float64, bool or int64), `attrs` the root attributes (JSON
    decoded)."""

    path: Path
    frames: int
    index: np.ndarray
    attrs: dict[str, Any]
    status: np.ndarray
    status_names: dict[int, str]
    data: dict[str, np.ndarray] = field(default_factory=dict)
    paths_points: np.ndarray | None = None  # (N, 3)
    paths_offsets: np.ndarray | None = None  # (T, 5, 2) start, count
    parents: np.ndarray | None = None  # (21,) /skeleton_parents

    def __len__(self) -> int:
        return len(self.index)

    def get(self, name: str) -> np.ndarray | None:
        """A per-frame dataset of the selected frames; None if the file has none."""
        return self.data.get(name)

    def series(self, name: str) -> np.ndarray:
        """A per-frame dataset; its fill value (NaN …) in every frame if the file has none."""
        a = self.data.get(name)
        if a is not None:
            return a
        s = SERIES[name]
        return np.full((len(self.index), *s.shape), s.fill, dtype=np.float64)

    @property
    def timestamps(self) -> np.ndarray:
        return self.series("timestamps")

    @property
    def joints(self) -> np.ndarray:
        return self.series("joints")

    @property
    def fingertips(self) -> np.ndarray:
        """(T, 5, 3): /fingertips, else the tip joints of /joints."""
        if "fingertips" in self.data:
            return self.data["fingertips"]
        return self.joints[:, TIP_JOINTS].copy()

    @property
    def visible(self) -> np.ndarray | None:
        return self.data.get("visible")

    @property
    def angles(self) -> np.ndarray:
        """(T, 20) rad, /joint_angles."""
        return self.series("joint_angles")

    @property
    def rotation(self) -> np.ndarray:
        """(T, 4) quaternion w, x, y, z (hand frame → camera), /global_rotation."""
        return self.series("global_rotation")

    @property
    def position(self) -> np.ndarray:
        """(T, 3) m, /global_position."""
        return self.series("global_position")

    @property
    def hand(self) -> str:
        return str(self.attrs.get("hand", "right"))

    def status_name(self, code: int) -> str:
        return self.status_names.get(int(code), f"code {int(code)}")

    def paths(self, i: int) -> list[np.ndarray | None]:
        """Per finger the centred geodesic path (K, 3) of selected frame i, or None."""
        if self.paths_points is None or self.paths_offsets is None:
            return [None] * 5
        out: list[np.ndarray | None] = []
        for start, count in self.paths_offsets[i]:
            s, c = int(start), int(count)
            ok = c > 0 and 0 <= s and s + c <= len(self.paths_points)
            out.append(self.paths_points[s : s + c] if ok else None)
        return out

    @cached_property
    def profile(self):
        """The calibration profile of the `profile` attribute (model.profile.Profile); HpeError
        naming the file if it has none or it is invalid."""
        import json

        from hpe_cli.model.profile import profile_from_json

        if "profile" not in self.attrs:
            raise HpeError(f"{self.path}: no profile attribute")
        text = self.attrs["profile"]
        if not isinstance(text, str):
            text = json.dumps(text, default=str)
        return profile_from_json(text, source=f"{self.path} (profile attribute)")


def open_pose_sequence(path: str | Path) -> Any:
    """Open a pose sequence for reading (an h5py.File); HpeError naming the file if it is
    missing, not HDF5, or not in this format."""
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
    try:
        fmt = attr_str(f.attrs.get("format", ""))
    except (KeyError, OSError, RuntimeError, ValueError, TypeError):
        f.close()
        raise HpeError(f"{path}: damaged HDF5 file (its attributes are unreadable)") from None
    if fmt != FORMAT_NAME:
        f.close()
        raise HpeError(
            f"{path}: not a pose sequence (attribute format={fmt!r}, expected {FORMAT_NAME!r})"
        )
    return f


def frame_status_names(f: Any) -> dict[int, str]:
    """code → name of `/frame_status`, from the `frame_status_codes` attribute (or the
    defaults)."""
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


def read_pose_sequence(
    path: str | Path,
    names: tuple[str, ...] | None = None,
    frames: str | None = None,
    paths: bool = False,
) -> PoseSequence:
    """Read the per-frame datasets `names` (default: every one of `SERIES` the file has) of the
    frames `frames` (A:B, see `select_frames`), and with `paths` the geodesic paths.

    HpeError (one line naming the file) if the file is not a pose sequence, has no per-frame
    dataset, a dataset has the wrong shape or the frames disagree, or `frames` selects none.
    """
    path = Path(path)
    with open_pose_sequence(path) as f:
        try:
            present = [n for n in SERIES if n in f and hasattr(f[n], "shape")]
            first = next(
                (n for n in ("frame_status", "joints", "fingertips", "timestamps") if n in present),
                None,
            )
            if first is None:
                raise HpeError(f"{path}: no /frame_status, /joints or /fingertips dataset")
            n = int(f[first].shape[0])
            for name in present:
                want = (n, *SERIES[name].shape)
                if f[name].shape != want:
                    raise HpeError(f"{path}: /{name} has shape {f[name].shape}, expected {want}")
            idx = select_frames(frames, n)
            if len(idx) == 0:
                if n == 0:
                    raise HpeError(f"{path}: the pose sequence has no frames")
                raise HpeError(f"{path}: --frames {frames} selects no frame of {n}")
            sel = slice(idx.start, idx.stop, idx.step) if idx.step == 1 else np.asarray(idx)
            data: dict[str, np.ndarray] = {}
            for name in names if names is not None else SERIES:
                if name in present:
                    a = f[name][sel]
                    kind = SERIES[name].dtype
                    data[name] = a.astype(
                        bool if kind == "bool" else np.float64 if kind[0] == "f" else np.int64
                    )
            if "frame_status" in present:
                status = f["frame_status"][sel].astype(np.int64)
            else:
                seen = data.get("fingertips")
                if seen is None and "joints" in data:
                    seen = data["joints"][:, TIP_JOINTS]
                has = np.isfinite(seen).all(-1).any(-1) if seen is not None else False
                status = np.where(has, FRAME_STATUS["ok"], FRAME_STATUS["no_hand"])
                status = np.broadcast_to(status, (len(idx),)).astype(np.int64)
            pts = offs = None
            if paths and "paths/points" in f and "paths/offsets" in f:
                pts = f["paths/points"][:].astype(np.float64)
                offs = f["paths/offsets"][sel].astype(np.int64)
                if pts.ndim != 2 or pts.shape[1] != 3:
                    raise HpeError(f"{path}: /paths/points must be (N, 3)")
            parents = f["skeleton_parents"][:].astype(np.int64) if "skeleton_parents" in f else None
            attrs = {k: read_attr_json(f, k) for k in f.attrs}
            names_ = frame_status_names(f)
        except (KeyError, ValueError, OSError, RuntimeError, TypeError) as e:
            what = " ".join(str(e).split())
            raise HpeError(f"{path}: unreadable pose sequence ({what})") from None
    return PoseSequence(
        path=path,
        frames=n,
        index=np.arange(n)[sel],
        attrs=attrs,
        status=status,
        status_names=names_,
        data=data,
        paths_points=pts,
        paths_offsets=offs,
        parents=parents,
    )
