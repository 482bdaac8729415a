"""Rough hand positions from an external hand tracker: CSV `frame,u,v[,z]` or JSON."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from hpe_cli.core.errors import HpeError


class HandPositions(dict):
    """frame → (u, v, z) hand positions, and the file they came from (`source`)."""

    source: str = "--hand-positions"

    def check_frames(self, n_frames: int) -> None:
        """HpeError naming the file if a position is for a frame beyond a capture of
        `n_frames` frames (it would be silently unused)."""
        beyond = sorted(f for f in self if f >= n_frames)
        if beyond:
            raise HpeError(
                f"{self.source}: frame {beyond[0]} is outside the capture's frames "
                f"0…{n_frames - 1} ({len(beyond)} position{'s' * (len(beyond) != 1)} beyond it)"
            )


def load_hand_positions(path: str | Path) -> HandPositions:
    """frame → (u, v, z): pixels, z in metres or NaN when the tracker gives none.

    CSV with a header `frame,u,v` and optional `z`; JSON either a list of objects with
    those keys or an object {frame: [u, v] or [u, v, z]}.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise HpeError(f"{p}: cannot read hand positions ({e.strerror})") from None
    except UnicodeDecodeError:
        raise HpeError(f"{p}: not UTF-8 text (hand positions are CSV or JSON)") from None
    rows: list[dict] = []
    if p.suffix.lower() == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise HpeError(f"{p}: not valid JSON (line {e.lineno}: {e.msg})") from None
        if isinstance(doc, dict):
            for k, v in doc.items():
                if not isinstance(v, list) or len(v) not in (2, 3):
                    raise HpeError(f"{p}: frame {k}: expected [u, v] or [u, v, z]")
                rows.append({"frame": k, "u": v[0], "v": v[1], "z": v[2] if len(v) == 3 else None})
        elif isinstance(doc, list):
            rows = doc
        else:
            raise HpeError(f"{p}: expected a list of {{frame, u, v[, z]}} or an object")
    else:
        reader = csv.DictReader(text.splitlines())
        if reader.fieldnames is None or not {"frame", "u", "v"} <= set(reader.fieldnames):
            raise HpeError(f"{p}: the CSV header must name the columns frame,u,v (and z)")
        rows = list(reader)
    out = HandPositions()
    out.source = str(p)
    first: dict[int, int] = {}
    for i, r in enumerate(rows, start=1):
        try:
            frame = int(r["frame"])
            u, v = float(r["u"]), float(r["v"])
            z = r.get("z")
            z = float(z) if z not in (None, "") else math.nan
        except (KeyError, TypeError, ValueError):
            raise HpeError(f"{p}: entry {i}: needs an integer frame and numbers u, v (z)") from None
        if not (math.isfinite(u) and math.isfinite(v)) or frame < 0:
            raise HpeError(f"{p}: entry {i}: frame must be ≥ 0 and u, v finite")
        if frame in out:
            raise HpeError(f"{p}: entry {i}: frame {frame} is given twice (entry {first[frame]})")
        first[frame] = i
        out[frame] = (u, v, z)
    return out
