"""Folders of depth images (16-bit PNG/TIFF, OpenEXR, .npy) with camera.json and timestamps.csv;
the reader and the writer (16-bit PNGs)."""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from hpe_cli.capture.base import Capture, metres_to_units
from hpe_cli.core.camera import Camera, write_camera
from hpe_cli.core.errors import CorruptFrameError, HpeError
from hpe_cli.core.output import StagedOutput, StagedWriter, os_error, write_png

DEPTH_EXTS = (".png", ".tif", ".tiff", ".exr", ".npy")
TIMESTAMPS_FILE = "timestamps.csv"
_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def natural_key(name: str) -> list:
    """Sort key that orders embedded numbers by value: frame2 before frame10."""
    return [(0, int(t), t) if t.isdigit() else (1, 0, t.lower()) for t in re.split(r"(\d+)", name)]


def list_depth_files(folder: Path) -> list[Path]:
    """Depth image files of a folder (extensions case-insensitive) in natural name order."""
    files = [
        p
        for p in folder.iterdir()
        if p.suffix.lower() in DEPTH_EXTS and p.is_file() and not p.name.startswith(".")
    ]
    files = sorted(files, key=lambda p: natural_key(p.name))
    for a, b in zip(files, files[1:], strict=False):
        if a.stem == b.stem:
            raise HpeError(
                f"{folder}: frame {a.stem} is there twice, {a.name} and {b.name}: "
                "keep one depth image per frame"
            )
    return files


@contextlib.contextmanager
def quiet_stderr() -> Iterator[None]:
    """Silence C libraries (libpng, libtiff) that print to fd 2 while decoding a bad file."""
    try:
        fd = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(fd, 2)
    finally:
        os.close(fd)


def _cv2():
    import cv2

    with contextlib.suppress(Exception):
        cv2.setLogLevel(0)  # no "[ERROR:0@…]" lines: we report bad files ourselves
    return cv2


def _clean(depth_m: np.ndarray) -> np.ndarray:
    """float32 metres with non-finite or negative values set to 0 (no data)."""
    d = np.asarray(depth_m, dtype=np.float32)
    return np.where(np.isfinite(d) & (d > 0), d, np.float32(0)).astype(np.float32, copy=False)


def decode_image(path: Path) -> np.ndarray:
    """Read and decode one PNG/TIFF file with OpenCV; CorruptFrameError naming the file."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise CorruptFrameError(
            f"{path}: cannot read ({e.strerror or e.__class__.__name__})"
        ) from None
    if path.suffix.lower() == ".png":
        if not data.startswith(_PNG_SIG):
            raise CorruptFrameError(f"{path}: not a PNG file")
        if not data.rstrip(b"\x00").endswith(_PNG_IEND):
            raise CorruptFrameError(f"{path}: truncated PNG (no IEND chunk)")
    if not data:
        raise CorruptFrameError(f"{path}: empty file")
    cv2 = _cv2()
    buf = np.frombuffer(data, np.uint8)
    with quiet_stderr():
        try:
            if path.suffix.lower() in (".tif", ".tiff"):
                ok, pages = cv2.imdecodemulti(buf, cv2.IMREAD_UNCHANGED)
                if ok and len(pages) > 1:
                    raise HpeError(
                        f"{path}: a TIFF of {len(pages)} pages; a folder capture has one depth "
                        "image per file (split the stack into one file per frame)"
                    )
                img = pages[0] if ok and pages else None
            else:
                img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
        except cv2.error:
            img = None
    if img is None:
        raise CorruptFrameError(f"{path}: cannot decode image")
    return img


def _read_image(path: Path, depth_unit_m: float) -> np.ndarray:
    img = decode_image(path)
    if img.ndim != 2:
        raise CorruptFrameError(
            f"{path}: expected a single-channel depth image, got {img.shape[2]} channels"
        )
    if img.dtype == np.uint16 or img.dtype == np.uint8 or img.dtype == np.int16:
        return _clean(img.astype(np.float32) * np.float32(depth_unit_m))
    if img.dtype in (np.float32, np.float64):
        return _clean(img)
    raise CorruptFrameError(f"{path}: unsupported pixel type {img.dtype}")


def _read_exr(path: Path) -> np.ndarray:
    import OpenEXR

    try:
        # the bindings print the decoder's complaints (to Python's stdout, where
        # `hpe info --json` writes)
        quiet = contextlib.redirect_stdout(io.StringIO())
        with quiet, quiet_stderr(), OpenEXR.File(str(path)) as f:
            channels = f.channels()
            if "Z" in channels:
                pix = np.asarray(channels["Z"].pixels)
            elif len(channels) == 1:
                pix = np.asarray(next(iter(channels.values())).pixels)
            else:
                pix = None
            if pix is None or pix.ndim != 2:
                # OpenEXR groups R, G, B (and A) into one channel "RGB" of 3 values a pixel
                names = ", ".join(sorted(channels))
                raise CorruptFrameError(
                    f"{path}: no depth channel: expected 'Z' or a single channel, got {names}"
                )
            return _clean(np.array(pix, dtype=np.float32))
    except CorruptFrameError:
        raise
    except Exception as e:
        raise CorruptFrameError(f"{path}: cannot read OpenEXR file ({e})") from None


def _read_npy(path: Path, depth_unit_m: float) -> np.ndarray:
    try:
        a = np.load(path, allow_pickle=False)
    except Exception as e:
        raise CorruptFrameError(f"{path}: cannot read .npy file ({e.__class__.__name__})") from None
    if a.ndim != 2:
        raise CorruptFrameError(f"{path}: expected a 2-D depth array, got shape {a.shape}")
    if np.issubdtype(a.dtype, np.integer):
        return _clean(a.astype(np.float32) * np.float32(depth_unit_m))
    if np.issubdtype(a.dtype, np.floating):
        return _clean(a)
    raise CorruptFrameError(f"{path}: unsupported array type {a.dtype}")


def read_depth_file(path: Path, depth_unit_m: float) -> np.ndarray:
    """One depth image → float32 (H, W) metres, 0 = no data.

    Integer images (16-bit PNG/TIFF, integer .npy) are in units of `depth_unit_m`;
    float images (OpenEXR, float .npy, float TIFF) are metres.
    """
    ext = path.suffix.lower()
    if ext == ".exr":
        return _read_exr(path)
    if ext == ".npy":
        return _read_npy(path, depth_unit_m)
    return _read_image(path, depth_unit_m)


def read_timestamps(path: Path, files: list[Path]) -> np.ndarray:
    """Parse timestamps.csv (header `frame,seconds`) → seconds per frame (float64).

    `frame` is a file name of the folder (e.g. `000012.png`) or, if it is not one, the
    0-based position of the frame in natural file-name order. Every frame needs one row.
    """
    by_name = {p.name: i for i, p in enumerate(files)}
    out = np.full(len(files), np.nan)
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:  # a spreadsheet's BOM
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as e:
        raise HpeError(f"{path}: cannot read ({e.__class__.__name__})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows or [c.strip().lower() for c in rows[0]] != ["frame", "seconds"]:
        raise HpeError(f"{path}: expected the header 'frame,seconds'")
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) != 2:
            raise HpeError(f"{path}: line {lineno}: expected 2 columns, got {len(row)}")
        key, sec = row[0].strip(), row[1].strip()
        if key in by_name:
            i = by_name[key]
        elif key.isdigit() and int(key) < len(files):
            i = int(key)
        else:
            raise HpeError(f"{path}: line {lineno}: no frame {key!r} in the folder")
        try:
            t = float(sec)
        except ValueError:
            raise HpeError(f"{path}: line {lineno}: seconds {sec!r} is not a number") from None
        if not math.isfinite(t):
            raise HpeError(f"{path}: line {lineno}: seconds must be finite")
        if not np.isnan(out[i]):
            raise HpeError(f"{path}: line {lineno}: frame {key!r} listed twice")
        out[i] = t
    missing = np.flatnonzero(np.isnan(out))
    if missing.size:
        i = int(missing[0])
        raise HpeError(f"{path}: no row for frame {i} ({files[i].name})")
    back = np.flatnonzero(np.diff(out) <= 0)
    if back.size:
        i = int(back[0])
        raise HpeError(
            f"{path}: frame {files[i + 1].name} at {out[i + 1]:g} s is not after frame "
            f"{files[i].name} at {out[i]:g} s: the times must increase in frame order"
        )
    return out


class FolderCapture(Capture):
    """Depth images of one folder, one frame per file, in natural file-name order."""

    kind = "folder"

    def __init__(
        self,
        path: Path,
        camera: Camera,
        fps: float | None = None,
        strict: bool = False,
        files: list[Path] | None = None,
    ) -> None:
        super().__init__(Path(path), camera, fps or 30.0, strict)
        self.files = files if files is not None else list_depth_files(self.path)
        ts_path = self.path / TIMESTAMPS_FILE
        self.timestamps_file: Path | None = ts_path if ts_path.is_file() else None
        self._times = read_timestamps(ts_path, self.files) if self.timestamps_file else None

    def __len__(self) -> int:
        return len(self.files)

    def timestamp(self, i: int) -> float:
        """Seconds: from timestamps.csv, else i / fps."""
        if self._times is not None:
            return float(self._times[i])
        return i / self.fps

    def frame_source(self, i: int) -> str:
        return str(self.files[i])

    def read(self, i: int) -> np.ndarray:
        return read_depth_file(self.files[i], self.camera.depth_unit_m)


class DepthFolderWriter(StagedWriter):
    """Write a folder capture: 000000.png … 16-bit PNGs in camera.depth_unit_m units,
    camera.json and timestamps.csv (`frame,seconds`, frame = file name)."""

    def __init__(
        self,
        out_dir: str | Path,
        camera: Camera,
        fps: float = 30.0,
        overwrite: bool = False,
        inputs: tuple[str | Path, ...] = (),
        command: str = "",
    ) -> None:
        import cv2

        self._cv2 = cv2
        self.out = StagedOutput(out_dir, overwrite, folder=True, inputs=inputs, command=command)
        self.path, self.tmp = self.out.path, self.out.tmp
        self.camera = camera
        self.fps = float(fps)
        self.count = 0
        try:
            write_camera(self.tmp / "camera.json", camera)
            self._ts = (self.tmp / "timestamps.csv").open("w", encoding="utf-8", newline="")
            self._ts.write("frame,seconds\n")
        except OSError as e:
            self.abort()
            raise os_error(self.path, e) from None

    def write(self, depth_m: np.ndarray, timestamp_s: float | None = None) -> Path:
        """Write one frame (H, W) metres; returns the file name inside the final folder."""
        if depth_m.shape != (self.camera.height, self.camera.width):
            raise HpeError(f"{self.path}: frame shape {depth_m.shape} does not match the camera")
        units = metres_to_units(depth_m, self.camera.depth_unit_m)
        name = f"{self.count:06d}.png"
        write_png(self.tmp / name, units, 6)  # an OSError (a full disk) ends the writer
        t = self.count / self.fps if timestamp_s is None else float(timestamp_s)
        self._ts.write(f"{name},{t!r}\n")
        self.count += 1
        return self.path / name

    def _finish(self, complete: bool) -> None:
        if hasattr(self, "_ts"):
            self._ts.close()
