"""Pose scripts: keyframes of named gestures plus global rotation and translation (TOML).

    fps = 30                 # optional, default 30
    duration = 3.0           # optional, seconds; default: the last key's time
    [[key]]
    t = 0.0                  # seconds
    pose = "open"            # a gesture of GESTURES
    angles = { index_pip_flex = 40 }   # optional overrides in degrees
    rotate = [0, 20, 0]      # degrees about the camera's x, y, z axes, applied to the base
                             # orientation (palm toward the camera, fingers up)
    move = [0.0, 0.0, 0.0]   # metres from the start position (palm centre at --distance)
    visible = true           # false: no hand from this key until the next visible key

Angles, rotations and translations are interpolated with monotone cubic (PCHIP) curves, so
motion is smooth and never overshoots a keyframe (angles stay inside their ranges).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from hpe_cli.core.errors import HpeError
from hpe_cli.model.hand_model import ANGLE_LIMITS_DEG, ANGLE_NAMES


def _pose(
    thumb: tuple[float, float, float, float],
    index: tuple[float, float, float, float],
    middle: tuple[float, float, float, float],
    ring: tuple[float, float, float, float],
    little: tuple[float, float, float, float],
) -> np.ndarray:
    return np.array([*thumb, *index, *middle, *ring, *little], dtype=np.float64)


# Joint angles in degrees, ANGLE_NAMES order: thumb (CMC flex, CMC abd, MCP, IP), then per
# finger (MCP flex, MCP abd, PIP, DIP). Abduction is positive toward the thumb.
_FIST = (85.0, 0.0, 100.0, 65.0)
GESTURES: dict[str, np.ndarray] = {
    "open": _pose((0, 0, 0, 0), (0, 6, 0, 0), (0, 0, 0, 0), (0, -5, 0, 0), (0, -10, 0, 0)),
    "flat": _pose((5, 0, 0, 0), (0, 0, 0, 0), (0, 0, 0, 0), (0, 0, 0, 0), (0, 0, 0, 0)),
    "relaxed": _pose(
        (10, 5, 10, 10), (15, 3, 25, 15), (18, 0, 28, 18), (20, -3, 30, 20), (22, -6, 30, 20)
    ),
    "bent": _pose(
        (15, 10, 15, 20), (30, 2, 45, 30), (35, 0, 50, 33), (40, -2, 50, 33), (40, -5, 50, 33)
    ),
    "fist": _pose((40, 25, 45, 40), _FIST, _FIST, _FIST, _FIST),
    "point": _pose((35, 25, 40, 30), (0, 3, 0, 0), _FIST, _FIST, _FIST),
    "victory": _pose((35, 25, 40, 30), (0, 10, 0, 0), (0, -8, 0, 0), _FIST, _FIST),
    "pinch": _pose(
        (30, 35, 20, 15), (40, 0, 45, 30), (10, 0, 10, 5), (10, -4, 10, 5), (10, -8, 10, 5)
    ),
    "grasp": _pose(
        (25, 35, 20, 20), (40, 3, 50, 33), (42, 0, 52, 35), (45, -3, 52, 35), (45, -6, 50, 33)
    ),
    # four fingers stretched, the thumb folded across the palm toward the little finger
    "four": _pose((50, 45, 55, 65), (0, 6, 0, 0), (0, 0, 0, 0), (0, -5, 0, 0), (0, -10, 0, 0)),
    # MCPs extended, PIPs and DIPs flexed (a claw, or a hook grip); the thumb half bent
    "claw": _pose(
        (20, 20, 30, 40), (0, 4, 95, 65), (0, 0, 100, 65), (0, -4, 100, 65), (0, -8, 95, 60)
    ),
}
for _name, _a in GESTURES.items():
    assert np.all(_a >= ANGLE_LIMITS_DEG[:, 0]) and np.all(_a <= ANGLE_LIMITS_DEG[:, 1]), _name


@dataclass
class PoseTrack:
    """Per-frame pose parameters of a script: angles (T, 20) deg, rotate (T, 3) deg about
    camera axes, move (T, 3) m, visible (T,) bool, times (T,) s."""

    times: np.ndarray
    angles_deg: np.ndarray
    rotate_deg: np.ndarray
    move_m: np.ndarray
    visible: np.ndarray
    name: str


def _vec3(v: object, what: str, src: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64) if isinstance(v, list) else None
    if a is None or a.shape != (3,) or not np.all(np.isfinite(a)):
        raise HpeError(f"{src}: {what} must be a list of three numbers, got {v!r}")
    return a


MAX_DURATION_S = 3600.0  # an hour of frames is already 108,000 at 30 fps
MAX_FPS = 1000.0


def parse_script(text: str, src: str) -> dict:
    """Validate a script's TOML text; returns {'fps', 'duration', 'keys': [...]}"""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise HpeError(f"{src}: not a valid pose script ({e})") from None
    keys = doc.get("key")
    if not isinstance(keys, list) or not keys:
        raise HpeError(f"{src}: a pose script needs at least one [[key]]")
    fps = doc.get("fps", 30)
    if not isinstance(fps, (int, float)) or fps <= 0:
        raise HpeError(f"{src}: fps must be a positive number")
    out = []
    last_t = -np.inf
    for i, k in enumerate(keys):
        where = f"{src}: key {i + 1}"
        t = k.get("t")
        if not isinstance(t, (int, float)) or t < 0 or t <= last_t:
            raise HpeError(f"{where}: t must be a number of seconds, increasing from key to key")
        last_t = t
        pose = k.get("pose", "open")
        if pose not in GESTURES:
            raise HpeError(f"{where}: unknown pose {pose!r} (known: {', '.join(GESTURES)})")
        angles = GESTURES[pose].copy()
        for name, val in (k.get("angles") or {}).items():
            if name not in ANGLE_NAMES:
                raise HpeError(f"{where}: unknown angle {name!r}")
            j = ANGLE_NAMES.index(name)
            lo, hi = ANGLE_LIMITS_DEG[j]
            if not isinstance(val, (int, float)) or not lo <= val <= hi:
                raise HpeError(f"{where}: {name} must be within [{lo:g}, {hi:g}] degrees")
            angles[j] = val
        unknown = set(k) - {"t", "pose", "angles", "rotate", "move", "visible"}
        if unknown:
            raise HpeError(f"{where}: unknown field {sorted(unknown)[0]!r}")
        out.append(
            {
                "t": float(t),
                "angles": angles,
                "rotate": _vec3(k.get("rotate", [0, 0, 0]), "rotate", where),
                "move": _vec3(k.get("move", [0, 0, 0]), "move", where),
                "visible": bool(k.get("visible", True)),
            }
        )
    duration = doc.get("duration", out[-1]["t"])
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or duration < 0:
        raise HpeError(f"{src}: duration must be a non-negative number of seconds")
    if not duration <= MAX_DURATION_S or out[-1]["t"] > MAX_DURATION_S:
        raise HpeError(f"{src}: a pose script lasts at most {MAX_DURATION_S:g} s, got {duration!r}")
    if fps > MAX_FPS:
        raise HpeError(f"{src}: fps must be at most {MAX_FPS:g}, got {fps!r}")
    return {"fps": float(fps), "duration": float(duration), "keys": out}


def builtin_scripts() -> list[str]:
    """Names of the scripts shipped with the package."""
    d = resources.files("hpe_cli.synth") / "scripts"
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def load_script(name_or_path: str) -> tuple[dict, str]:
    """A shipped script by name (e.g. 'open-close') or a TOML file by path. A shipped
    script's name is that script even where a file or folder of that name is in the current
    folder (write ./NAME for the file)."""
    p = Path(name_or_path)
    shipped = name_or_path in builtin_scripts()
    if not shipped and (p.suffix == ".toml" or p.exists()):
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as e:
            raise HpeError(f"{p}: cannot read pose script ({e.strerror})") from None
        return parse_script(text, str(p)), p.stem
    res = resources.files("hpe_cli.synth") / "scripts" / f"{name_or_path}.toml"
    if not res.is_file():
        raise HpeError(
            f"{name_or_path}: no such pose script (shipped: {', '.join(builtin_scripts())})"
        )
    return parse_script(res.read_text(encoding="utf-8"), name_or_path), name_or_path


def sample_script(script: dict, fps: float | None = None, name: str = "") -> PoseTrack:
    """Per-frame parameters of a parsed script at `fps` (default: the script's)."""
    from scipy.interpolate import PchipInterpolator

    fps = fps or script["fps"]
    keys = script["keys"]
    n = int(np.floor(script["duration"] * fps + 1e-9)) + 1
    times = np.arange(n) / fps
    kt = np.array([k["t"] for k in keys])
    cols = np.array([np.concatenate([k["angles"], k["rotate"], k["move"]]) for k in keys])
    if len(keys) == 1:
        vals = np.repeat(cols, n, axis=0)
    else:
        vals = PchipInterpolator(kt, cols, axis=0, extrapolate=False)(np.clip(times, kt[0], kt[-1]))
    key_of_frame = np.clip(np.searchsorted(kt, times, side="right") - 1, 0, len(keys) - 1)
    visible = np.array([keys[i]["visible"] for i in key_of_frame])
    return PoseTrack(times, vals[:, :20], vals[:, 20:23], vals[:, 23:26], visible, name)
