"""HDF5 captures (formats/capture.md): /depth (T, H, W) uint16 units, /timestamps (T,) s; the
reader and the writer."""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from hpe_cli.capture.base import Capture, metres_to_units
from hpe_cli.core.camera import Camera
from hpe_cli.core.errors import CorruptFrameError, HpeError
from hpe_cli.core.hdf5 import attr_str, open_for_writing
from hpe_cli.core.output import StagedOutput, StagedWriter, os_error

FORMAT = "hpe-capture"
FORMAT_VERSION = 1


class Hdf5Capture(Capture):
    """An HDF5 capture file; frames are read one chunk at a time.

    The camera comes from the `camera` attribute unless `camera` is given; the depth unit is
    always the file's `depth_unit_m` attribute (it describes the stored integers).
    """

    kind = "hdf5"

    def __init__(
        self,
        path: Path,
        camera: Camera | None = None,
        fps: float | None = None,
        strict: bool = False,
    ) -> None:
        import h5py

        path = Path(path)
        try:
            self._f = h5py.File(path, "r")
        except OSError:
            raise HpeError(f"{path}: not an HDF5 file or unreadable") from None
        try:
            f = self._f
            fmt = attr_str(f.attrs.get("format", ""))
            if fmt != FORMAT:
                raise HpeError(f"{path}: not an hpe capture (attribute format={fmt!r})")
            ver = f.attrs.get("format_version")
            ver = ver.item() if isinstance(ver, np.generic) else ver
            if ver is None:
                raise HpeError(f"{path}: no format_version attribute")
            if isinstance(ver, bool) or not isinstance(ver, (int, float)) or ver != int(ver):
                raise HpeError(f"{path}: format_version {ver!r} is not an integer")
            if int(ver) > FORMAT_VERSION:
                raise HpeError(
                    f"{path}: format_version {int(ver)} is newer than this hpe reads "
                    f"({FORMAT_VERSION}): update hpe"
                )
            if "depth" not in f or not isinstance(f["depth"], h5py.Dataset):
                raise HpeError(f"{path}: no /depth dataset")
            self._depth = f["depth"]
            if self._depth.ndim != 3 or not np.issubdtype(self._depth.dtype, np.integer):
                raise HpeError(f"{path}: /depth must be (T, H, W) integers")
            unit = float(f.attrs.get("depth_unit_m", 0.001))
            if not (math.isfinite(unit) and unit > 0):
                raise HpeError(f"{path}: depth_unit_m must be a positive number")
            if camera is None:
                try:
                    cam_d = json.loads(attr_str(f.attrs["camera"]))
                except KeyError:
                    raise HpeError(f"{path}: no camera attribute (give --camera)") from None
                except json.JSONDecodeError:
                    raise HpeError(f"{path}: camera attribute is not valid JSON") from None
                camera = Camera.from_dict(cam_d, source=f"{path}: camera attribute")
            camera = dataclasses.replace(camera, depth_unit_m=unit)
            nominal = fps or float(f.attrs.get("fps", 30.0))
            t = self._depth.shape[0]
            if "timestamps" in f:
                ts = np.asarray(f["timestamps"][:], dtype=np.float64)
                if ts.shape != (t,):
                    raise HpeError(f"{path}: /timestamps has {ts.shape} values for {t} frames")
                self.times: np.ndarray | None = ts
            else:
                self.times = None
            self.source = attr_str(f.attrs.get("source", ""))
        except (KeyError, OSError, RuntimeError, ValueError, TypeError) as e:
            self._f.close()
            what = " ".join(str(e).split())
            raise HpeError(f"{path}: damaged HDF5 capture ({type(e).__name__}: {what})") from None
        except BaseException:
            self._f.close()
            raise
        super().__init__(path, camera, nominal, strict)

    def __len__(self) -> int:
        return int(self._depth.shape[0])

    def timestamp(self, i: int) -> float:
        return float(self.times[i]) if self.times is not None else i / self.fps

    def read(self, i: int) -> np.ndarray:
        try:
            units = self._depth[i]
        except (OSError, RuntimeError, KeyError, ValueError) as e:
            what = " ".join(str(e).split())
            raise CorruptFrameError(f"{self.path}: frame {i} unreadable ({what})") from None
        return units.astype(np.float32) * np.float32(self.camera.depth_unit_m)

    def close(self) -> None:
        if self._f:
            self._f.close()


class Hdf5CaptureWriter(StagedWriter):
    """Append depth frames (metres) to an HDF5 capture (formats/capture.md), frame by frame."""

    def __init__(
        self,
        path: str | Path,
        camera: Camera,
        fps: float = 30.0,
        source: str = "",
        overwrite: bool = False,
        flush_every: int = 30,
        compression: str | None = "gzip",
        inputs: tuple[str | Path, ...] = (),
    ) -> None:

        self.out = StagedOutput(path, overwrite, inputs=inputs)
        self.path, self.tmp = self.out.path, self.out.tmp
        self.camera = camera
        self.fps = float(fps)
        self.flush_every = max(1, int(flush_every))
        self.count = 0
        h, w = camera.height, camera.width
        self._f = self._io = None
        try:
            self._f, self._io = open_for_writing(self.tmp, "w")
        except OSError as e:
            self.abort()
            raise os_error(self.path, e) from None
        f = self._f
        f.attrs["complete"] = False
        f.attrs["format"] = "hpe-capture"
        f.attrs["format_version"] = 1
        f.attrs["camera"] = json.dumps(camera.to_dict())
        f.attrs["depth_unit_m"] = float(camera.depth_unit_m)
        f.attrs["fps"] = self.fps
        f.attrs["source"] = source
        f.attrs["created"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        self._depth = f.create_dataset(
            "depth",
            shape=(0, h, w),
            maxshape=(None, h, w),
            dtype=np.uint16,
            chunks=(1, h, w),
            compression=compression,
        )
        self._depth.attrs["unit"] = "depth_unit_m"
        self._ts = f.create_dataset(
            "timestamps", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,)
        )
        self._ts.attrs["unit"] = "s"

    def add_stream(
        self, name: str, frame_shape: tuple[int, ...], dtype: str, attrs: dict | None = None
    ) -> None:
        """A second per-frame dataset beside /depth (for example `hpe record --rgb`'s /rgb),
        one chunk per frame for images, 1024 values otherwise; filled by `append_to`."""
        chunk = (1, *frame_shape) if frame_shape else (1024,)
        ds = self._f.create_dataset(
            name, (0, *frame_shape), dtype, maxshape=(None, *frame_shape), chunks=chunk
        )
        for k, v in (attrs or {}).items():
            ds.attrs[k] = v

    def append_to(self, name: str, value: np.ndarray | float) -> None:
        """Append one frame to a stream made by `add_stream`."""
        ds = self._f[name]
        i = ds.shape[0]
        ds.resize(i + 1, axis=0)
        ds[i] = value

    def write(self, depth_m: np.ndarray, timestamp_s: float | None = None) -> None:
        """Append one frame: depth (H, W) in metres (0 = no data), time in seconds."""
        if depth_m.shape != (self.camera.height, self.camera.width):
            raise HpeError(f"{self.path}: frame shape {depth_m.shape} does not match the camera")
        self.write_units(metres_to_units(depth_m, self.camera.depth_unit_m), timestamp_s)

    def write_units(self, units: np.ndarray, timestamp_s: float | None = None) -> None:
        """Append one frame already in integer depth units (uint16)."""
        i = self.count
        t = i / self.fps if timestamp_s is None else float(timestamp_s)
        self._depth.resize(i + 1, axis=0)
        self._depth[i] = units
        self._ts.resize(i + 1, axis=0)
        self._ts[i] = t
        self.count += 1
        if self.count % self.flush_every == 0:
            self._f.flush()
        self._io.check()  # a full disk: an OSError here, never a failed write inside HDF5

    def _finish(self, complete: bool) -> None:
        """Close the file with its frame count and whether it is complete."""
        if self._f is None:
            return
        f, self._f = self._f, None
        try:
            f.attrs["frames"] = self.count
            f.attrs["complete"] = bool(complete)
        finally:
            try:
                f.close()
            finally:
                self._io.close()
        self._io.check()
