"""fakenect recordings (libfreenect's `fakenect-record`): INDEX.txt + d-TIME-TIMESTAMP.pgm files;
the reader and the writer."""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np

from hpe_cli.capture.base import Capture
from hpe_cli.capture.kinect import metres_to_raw, raw_to_m
from hpe_cli.core.camera import Camera
from hpe_cli.core.errors import CorruptFrameError, HpeError
from hpe_cli.core.output import StagedOutput, StagedWriter, os_error

INDEX_FILE = "INDEX.txt"
WIDTH, HEIGHT = 640, 480
DEPTH_HEADER = b"P5 640 480 65535\n"
# fakenect parses names with sscanf("%c-%lf-%u-%*s"): TYPE, TIME (float s), TIMESTAMP (uint32).
_NAME = re.compile(r"^([a-zA-Z])-([-+]?[0-9.]+(?:[eE][-+]?\d+)?)-(\d+)")


def parse_index(index: Path) -> list[tuple[str, float, int]]:
    """Depth entries of INDEX.txt in playback order as (file name, TIME s, TIMESTAMP)."""
    try:
        text = index.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise HpeError(f"{index}: cannot read ({e.__class__.__name__})") from None
    out: list[tuple[str, float, int]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        name = line.strip()
        if not name:
            continue
        m = _NAME.match(name)
        if not m or "/" in name:
            raise HpeError(
                f"{index}: line {lineno}: {name[:60]!r} is not a TYPE-TIME-TIMESTAMP name"
            )
        if m.group(1) != "d":
            continue  # r- (RGB), a- (accelerometer)
        try:
            t = float(m.group(2))
        except ValueError:
            raise HpeError(f"{index}: line {lineno}: bad TIME in {name!r}") from None
        if not math.isfinite(t):
            raise HpeError(f"{index}: line {lineno}: TIME of {name!r} is not finite")
        if out and t < out[-1][1]:
            # fakenect plays frames in index order, sleeping the TIME differences
            raise HpeError(
                f"{index}: line {lineno}: TIME {t:.6f} s of {name!r} is before the previous "
                f"depth frame's ({out[-1][1]:.6f} s): a recording's times do not run backwards"
            )
        out.append((name, t, int(m.group(3))))
    if not out:
        raise HpeError(f"{index}: no depth entries (d-…) in the index")
    return out


def read_raw_pgm(path: Path) -> np.ndarray:
    """A fakenect depth file → raw 11-bit values (480, 640) uint16 (stored little-endian)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CorruptFrameError(f"{path}: listed in {INDEX_FILE} but missing") from None
    except OSError as e:
        raise CorruptFrameError(f"{path}: cannot read ({e.__class__.__name__})") from None
    nl = data.find(b"\n", 0, 64)
    if nl < 0:
        raise CorruptFrameError(f"{path}: no PGM header line")
    head = data[:nl].split()
    if len(head) != 4 or head[0] != b"P5":
        raise CorruptFrameError(f"{path}: not a fakenect depth file (expected 'P5 640 480 65535')")
    if head[1:] != [b"640", b"480", b"65535"]:
        dims = b" ".join(head[1:]).decode("ascii", "replace")
        raise CorruptFrameError(f"{path}: header says {dims}, expected 640 480 65535")
    body = data[nl + 1 :]
    need = WIDTH * HEIGHT * 2
    if len(body) < need:
        raise CorruptFrameError(f"{path}: truncated ({len(body)} of {need} data bytes)")
    if len(body) > need:
        raise CorruptFrameError(f"{path}: {len(body) - need} bytes too many after the frame")
    return np.frombuffer(body, dtype="<u2").reshape(HEIGHT, WIDTH)


class FakenectCapture(Capture):
    """A fakenect recording folder; depth in metres from raw values (kinect.raw_to_m)."""

    kind = "fakenect"

    def __init__(
        self, path: Path, camera: Camera, fps: float | None = None, strict: bool = False
    ) -> None:
        super().__init__(Path(path), camera, fps or 30.0, strict)
        self.index = self.path / INDEX_FILE
        entries = parse_index(self.index)
        self.files = [self.path / name for name, _, _ in entries]
        t0 = entries[0][1]
        self.times = np.array([t - t0 for _, t, _ in entries], dtype=np.float64)
        self.counters = np.array([c for _, _, c in entries], dtype=np.uint64)

    def __len__(self) -> int:
        return len(self.files)

    def timestamp(self, i: int) -> float:
        """Seconds since the first depth frame (from the TIME field of the file names)."""
        return float(self.times[i])

    def frame_source(self, i: int) -> str:
        return str(self.files[i])

    def read_raw(self, i: int) -> np.ndarray:
        return read_raw_pgm(self.files[i])

    def read(self, i: int) -> np.ndarray:
        return raw_to_m(self.read_raw(i))


class FakenectWriter(StagedWriter):
    """Write a recording that libfreenect's fakenect plays back (`fakenect DIR program`).

    Files are named like fakenect-record's `d-%f-%u.pgm`: TIME = `start_time` + frame time
    (seconds, 6 decimals), TIMESTAMP = frame time in µs mod 2³² (not the device clock).
    Depth: `P5 640 480 65535\\n` + raw 11-bit values as little-endian uint16. fakenect needs
    no RGB or accelerometer entries for depth playback; `with_rgb` adds a black `r-…ppm` frame
    after each depth frame for programs that also wait for video.
    """

    def __init__(
        self,
        out_dir: str | Path,
        start_time: float | None = None,
        with_rgb: bool = False,
        fps: float = 30.0,
        overwrite: bool = False,
        inputs: tuple[str | Path, ...] = (),
        command: str = "",
    ) -> None:
        self.out = StagedOutput(out_dir, overwrite, folder=True, inputs=inputs, command=command)
        self.path, self.tmp = self.out.path, self.out.tmp
        self.start_time = float(time.time() if start_time is None else start_time)
        if self.start_time <= 0:
            raise ValueError("start_time must be positive (fakenect treats TIME 0 as unset)")
        self.with_rgb = with_rgb
        self.fps = float(fps)
        self.count = 0
        try:
            self._index = (self.tmp / "INDEX.txt").open("w", encoding="ascii", newline="\n")
        except OSError as e:
            self.abort()
            raise os_error(self.path, e) from None

    def _name(self, kind: str, t: float, ext: str) -> str:
        counter = int(round(t * 1e6)) % (1 << 32)
        return f"{kind}-{self.start_time + t:.6f}-{counter}.{ext}"

    def write_raw(self, raw: np.ndarray, timestamp_s: float | None = None) -> str:
        """Append one depth frame of raw values (480, 640); returns its file name."""
        raw = np.asarray(raw)
        if raw.shape != (480, 640):
            raise HpeError(f"{self.path}: fakenect frames are 640×480, got {raw.shape}")
        t = self.count / self.fps if timestamp_s is None else float(timestamp_s)
        name = self._name("d", t, "pgm")
        with (self.tmp / name).open("wb") as fh:
            fh.write(DEPTH_HEADER)
            fh.write(raw.astype("<u2").tobytes())
        self._index.write(name + "\n")
        if self.with_rgb:
            rgb = self._name("r", t, "ppm")
            with (self.tmp / rgb).open("wb") as fh:
                fh.write(b"P6 640 480 255\n")
                fh.write(bytes(640 * 480 * 3))
            self._index.write(rgb + "\n")
        self._index.flush()
        self.count += 1
        return name

    def write(self, depth_m: np.ndarray, timestamp_s: float | None = None) -> str:
        """Append one depth frame in metres (nearest raw value; 0 or out of range → 2047)."""
        return self.write_raw(metres_to_raw(depth_m), timestamp_s)

    def _finish(self, complete: bool) -> None:
        if hasattr(self, "_index"):
            self._index.close()
