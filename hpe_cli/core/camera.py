"""Pinhole depth camera: intrinsics in pixels, depth unit of integer images in metres."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hpe_cli.core.errors import HpeError

CAMERA_KEYS = ("fx", "fy", "cx", "cy", "width", "height")


# a plausible camera: a field of view (across the image, from the focal length) of a telephoto
# lens to a fisheye's, and an integer depth unit of at most a metre
MIN_FOV_DEG = 2.0
MAX_FOV_DEG = 170.0
MAX_DEPTH_UNIT_M = 1.0


@dataclass(frozen=True)
class Camera:
    """Intrinsics of a depth camera (pixels); `depth_unit_m` scales integer depth to metres."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    depth_unit_m: float = 0.001

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict, source: str = "camera") -> Camera:
        """Build from a mapping; raises HpeError naming `source` on the first problem."""
        if not isinstance(d, dict):
            raise HpeError(f"{source}: expected a JSON object with keys {', '.join(CAMERA_KEYS)}")
        missing = [k for k in CAMERA_KEYS if k not in d]
        if missing:
            raise HpeError(f"{source}: missing key {missing[0]!r}")
        unknown = sorted(set(d) - set(CAMERA_KEYS) - {"depth_unit_m", "model", "name"})
        if unknown:
            raise HpeError(f"{source}: unknown key {unknown[0]!r}")
        vals: dict = {}
        for k in ("fx", "fy", "cx", "cy", "depth_unit_m"):
            if k not in d:
                continue
            v = d[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise HpeError(f"{source}: {k!r} must be a finite number, got {v!r}")
            vals[k] = float(v)
        for k in ("width", "height"):
            v = d[k]
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise HpeError(f"{source}: {k!r} must be a positive integer, got {v!r}")
            vals[k] = v
        for k in ("fx", "fy"):
            if vals[k] <= 0:
                raise HpeError(f"{source}: {k!r} must be positive, got {vals[k]!r}")
        if vals.get("depth_unit_m", 0.001) <= 0:
            raise HpeError(f"{source}: 'depth_unit_m' must be positive")
        if vals.get("depth_unit_m", 0.001) > MAX_DEPTH_UNIT_M:
            raise HpeError(
                f"{source}: 'depth_unit_m' {vals['depth_unit_m']!r} is more than "
                f"{MAX_DEPTH_UNIT_M:g} m per unit"
            )
        for c, size in (("cx", "width"), ("cy", "height")):
            if not 0.0 <= vals[c] <= vals[size]:
                raise HpeError(
                    f"{source}: {c!r} {vals[c]!r} is off the image: the principal point lies "
                    f"within 0–{vals[size]} ({size})"
                )
        for f, size in (("fx", "width"), ("fy", "height")):
            fov = 2.0 * math.degrees(math.atan(0.5 * vals[size] / vals[f]))
            if not MIN_FOV_DEG <= fov <= MAX_FOV_DEG:
                raise HpeError(
                    f"{source}: {f!r} {vals[f]!r} px gives a field of view of {fov:.3g}° across "
                    f"the {vals[size]} px {size}; a depth camera's lies within "
                    f"{MIN_FOV_DEG:g}–{MAX_FOV_DEG:g}°"
                )
        return cls(**vals)

    def scaled_to(self, width: int, height: int) -> Camera:
        """The same lens at another resolution (pixel sizes scale, the field of view stays)."""
        sx, sy = width / self.width, height / self.height
        return Camera(
            self.fx * sx,
            self.fy * sy,
            (self.cx + 0.5) * sx - 0.5,
            (self.cy + 0.5) * sy - 0.5,
            width,
            height,
            self.depth_unit_m,
        )

    def unproject(self, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Pixels (u right, v down) at depth z (m) → points (..., 3) in camera metres."""
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        return np.stack([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], axis=-1)

    def project(self, p: np.ndarray) -> np.ndarray:
        """Points (..., 3) in camera metres → pixels (..., 2) as (u, v); NaN behind the camera."""
        p = np.asarray(p, dtype=np.float64)
        z = p[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            zz = np.where(z > 0, z, np.nan)
            u = self.fx * p[..., 0] / zz + self.cx
            v = self.fy * p[..., 1] / zz + self.cy
        return np.stack([u, v], axis=-1)


def push_along_rays(points: np.ndarray, offset_m: float | np.ndarray) -> np.ndarray:
    """Points (..., 3) m moved `offset_m` farther from the camera along their viewing rays
    (a visible surface point → a point inside the body behind it); an array of offsets
    (..., 1) moves each point its own."""
    p = np.asarray(points, dtype=np.float64)
    return p * (1.0 + offset_m / np.linalg.norm(p, axis=-1, keepdims=True))


# The Kinect v1 (Xbox 360) depth camera at 640×480 as OpenNI describes it and PCL's OpenNI grabber
# uses it: f = zero-plane distance 120 mm / (2 × zero-plane pixel size 0.1042 mm) = 575.8157 px,
# the principal point at the image centre.
KINECT_V1 = Camera(fx=575.8157, fy=575.8157, cx=319.5, cy=239.5, width=640, height=480)


def load_camera(path: str | Path) -> Camera:
    """Read a camera.json (formats/camera.schema.json); one-line HpeError on any problem."""
    from hpe_cli.core.json_file import read_json

    return Camera.from_dict(read_json(path, "camera"), source=str(path))


def write_camera(path: str | Path, camera: Camera) -> None:
    Path(path).write_text(json.dumps(camera.to_dict(), indent=2) + "\n", encoding="utf-8")
