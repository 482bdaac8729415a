"""Calibration profiles: a user's hand shape as JSON (formats/calibration-profile.schema.json).

Positions are in the hand frame of the profile's own hand, in metres: origin at the wrist,
+y toward the middle finger's MCP, +z out of the back of the hand, +x = y × z (a right hand's
little finger lies at +x, a left hand's at −x). `HandShape` keeps the right-hand form; the
conversion mirrors x for a left hand.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from hpe_cli.core.errors import HpeError
from hpe_cli.model.hand_model import FINGERS, JOINT_NAMES, HandShape

PROFILE_FORMAT = "hpe-calibration-profile"
PROFILE_VERSION = 1
# A link to formats/calibration-profile.schema.json, so that the schema ships with the package.
SCHEMA_PATH = Path(__file__).with_name("calibration-profile.schema.json")
ROOT_NAMES = ("thumb_cmc", "index_mcp", "middle_mcp", "ring_mcp", "little_mcp")
_MIRROR = np.diag([-1.0, 1.0, 1.0])


# what a human hand's bones measure, far beyond the adult population's range (a newborn's
# distal phalanx is about 5 mm, the longest adult metacarpal about 80 mm): a profile outside
# it is a mistake (units, a corrupted file), and every frame would find no such hand
PHALANX_RANGE_M = (0.003, 0.12)
RADIUS_RANGE_M = (0.001, 0.03)
PALM_RADIUS_RANGE_M = (0.01, 0.1)


@dataclass
class Profile:
    """A calibrated hand: its shape plus where it came from and how good it was."""

    shape: HandShape
    name: str = "user"
    created: str = ""
    camera: dict | None = None
    source: dict = field(default_factory=dict)
    quality: dict = field(default_factory=dict)
    initial_pose: dict | None = None

    @property
    def hand(self) -> str:
        return self.shape.side

    def to_dict(self) -> dict[str, Any]:
        s = self.shape
        m = _MIRROR if s.side == "left" else np.eye(3)
        roots = s.roots @ m
        frames = m @ s.base_frames @ m
        bones = s.bones
        fl = s.finger_lengths
        d: dict[str, Any] = {
            "format": PROFILE_FORMAT,
            "version": PROFILE_VERSION,
            "name": self.name,
            "hand": s.side,
            "created": self.created or datetime.now(UTC).isoformat(timespec="seconds"),
            "units": "m",
            "frame": "hand frame: origin wrist, +y to middle MCP, +z dorsal, +x = y × z",
            "finger_lengths_m": {f: _r(fl[i]) for i, f in enumerate(FINGERS)},
            "phalanx_lengths_m": {f: [_r(x) for x in bones[i]] for i, f in enumerate(FINGERS)},
            "roots_m": {n: [_r(x) for x in roots[i]] for i, n in enumerate(ROOT_NAMES)},
            "rest_frames": {
                f: [[_r(x, 6) for x in row] for row in frames[i]] for i, f in enumerate(FINGERS)
            },
            "radii_m": {f: [_r(x) for x in s.radii[i]] for i, f in enumerate(FINGERS)},
            "palm": {
                "center_m": [_r(x) for x in m @ s.palm_center],
                "thickness_m": _r(s.palm_thickness),
                "width_m": _r(float(np.linalg.norm(roots[1] - roots[4]))),
                "length_m": _r(float(np.linalg.norm(roots[2]))),
                **({"radius_m": _r(s.extra["palm_r"])} if "palm_r" in s.extra else {}),
            },
            "source": self.source,
            "quality": self.quality,
        }
        if self.camera is not None:
            d["camera"] = self.camera
        if self.initial_pose is not None:
            d["initial_pose"] = self.initial_pose
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2) + "\n"

    @classmethod
    def from_dict(cls, d: Any, source: str = "profile") -> Profile:
        """Validate against the schema; HpeError naming `source` and the first problem."""
        validate_profile(d, source)
        side = d["hand"]
        m = _MIRROR if side == "left" else np.eye(3)
        roots = np.array([d["roots_m"][n] for n in ROOT_NAMES], dtype=np.float64) @ m
        frames = m @ np.array([d["rest_frames"][f] for f in FINGERS], dtype=np.float64) @ m
        bones = np.array([d["phalanx_lengths_m"][f] for f in FINGERS], dtype=np.float64)
        radii = np.array([d["radii_m"][f] for f in FINGERS], dtype=np.float64)
        pc = m @ np.array(d["palm"]["center_m"], dtype=np.float64)
        for key, arr in (("roots_m", roots), ("rest_frames", frames), ("radii_m", radii)):
            if not np.isfinite(arr).all():
                raise HpeError(f"{source}: invalid calibration profile at {key}: not finite")
        if not np.isfinite(bones).all() or not np.isfinite(pc).all():
            raise HpeError(f"{source}: invalid calibration profile: lengths must be finite")
        for what, arr, (lo, hi) in (
            ("phalanx_lengths_m", bones, PHALANX_RANGE_M),
            ("radii_m", radii, RADIUS_RANGE_M),
        ):
            out = (arr < lo) | (arr > hi)
            if out.any():
                f, k = divmod(int(np.argmax(out.ravel())), arr.shape[1])
                raise HpeError(
                    f"{source}: {what}.{FINGERS[f]}[{k}] = {arr[f, k]:.4g} m is not a human "
                    f"hand's ({lo * 1000:g}–{hi * 1000:g} mm)"
                )
        palm_r = d["palm"].get("radius_m")
        if palm_r is not None and not PALM_RADIUS_RANGE_M[0] <= palm_r <= PALM_RADIUS_RANGE_M[1]:
            lo, hi = PALM_RADIUS_RANGE_M
            raise HpeError(
                f"{source}: palm.radius_m = {palm_r:.4g} m is not a human hand's "
                f"({lo * 1000:g}–{hi * 1000:g} mm)"
            )
        dets = np.linalg.det(frames)
        ortho = np.abs(frames @ np.swapaxes(frames, -1, -2) - np.eye(3)).max(axis=(1, 2))
        bad = np.flatnonzero((np.abs(dets - 1) > 1e-3) | (ortho > 1e-3))
        if bad.size:
            raise HpeError(f"{source}: rest_frames.{FINGERS[bad[0]]} is not a rotation matrix")
        extra = {"palm_r": float(d["palm"]["radius_m"])} if "radius_m" in d["palm"] else {}
        thickness = float(d["palm"]["thickness_m"])
        shape = HandShape(roots, frames, bones, radii, pc, thickness, side, extra)
        fl = np.array([d["finger_lengths_m"][f] for f in FINGERS], dtype=np.float64)
        off = np.abs(fl - shape.finger_lengths)
        if (off > 0.001).any():
            i = int(np.argmax(off))
            raise HpeError(
                f"{source}: finger_lengths_m.{FINGERS[i]} ({fl[i]:.4f}) is not the sum of "
                f"phalanx_lengths_m.{FINGERS[i]} ({shape.finger_lengths[i]:.4f}); "
                "the phalanges are used"
            )
        return cls(
            shape,
            name=d["name"],
            created=d["created"],
            camera=d.get("camera"),
            source=d.get("source", {}),
            quality=d.get("quality", {}),
            initial_pose=d.get("initial_pose"),
        )


def _r(x: float, nd: int = 6) -> float:
    return round(float(x), nd)


@cache
def _schema() -> dict:
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


def validate_profile(d: Any, source: str = "profile") -> None:
    """Check a profile document against the JSON Schema; raise HpeError on the first problem."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(_schema())
    errors = sorted(validator.iter_errors(d), key=lambda e: (len(e.path), list(e.path)))
    if errors:
        e = errors[0]
        where = ".".join(str(p) for p in e.absolute_path) or "(top level)"
        raise HpeError(f"{source}: invalid calibration profile at {where}: {e.message}")


def load_profile(path: str | Path) -> Profile:
    """Read and validate a profile JSON file; one-line HpeError on any problem."""
    from hpe_cli.core.json_file import read_json

    return Profile.from_dict(read_json(path, "profile"), source=str(path))


def profile_from_json(text: str, source: str = "profile") -> Profile:
    """A profile stored as a JSON string (the `profile` attribute of a pose sequence)."""
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise HpeError(f"{source}: profile attribute is not valid JSON ({e.msg})") from None
    return Profile.from_dict(d, source=source)


def write_profile(
    path: str | Path, profile: Profile, force: bool = False, inputs: tuple = (), lock=None
) -> None:
    """Write the profile JSON under the output rule (core/output.py); refuse to overwrite
    without force, or to write over one of the run's `inputs`."""
    from hpe_cli.core.output import write_output

    d = profile.to_dict()
    validate_profile(d, str(path))
    write_output(path, json.dumps(d, indent=2) + "\n", force, inputs, lock)


__all__ = [
    "JOINT_NAMES",
    "PROFILE_FORMAT",
    "PROFILE_VERSION",
    "Profile",
    "load_profile",
    "profile_from_json",
    "validate_profile",
    "write_profile",
]
