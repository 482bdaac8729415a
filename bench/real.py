"""What `hpe track` makes of the real captures in ../shared/data, which have no labels.

    python bench/real.py [--profile capture|average|both] [--json OUT]

Tracks every SR305 folder of `sr305-hands` and the Kinect v1 recording `kinect1-desk` as
`hpe track CAPTURE` does (calibrated on the capture, else the average hand), and with
`--profile average` as `hpe track CAPTURE --profile average` does (the average adult hand
scaled to the capture: what a capture without a calibration frame gets), and prints per
capture: the frames, those with a hand and with joints, the profile's source, the fingertips
seen per frame, and how far the model's fingertip joints lie from the fingertips the pipeline
saw in the same frame (median and worst per finger, mm: the model is aligned to each seen
fingertip, so on an open palm the two agree within about a fingertip's radius; a profile that
does not fit the hand shows here first), with the palm ICP's median rmse. Without ground
truth these are consistency figures, not errors.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("HPE_SHARED", ROOT.parent / "shared")) / "data"


def captures() -> list[Path]:
    """The real captures present: SR305 folders, then the Kinect v1 recording."""
    caps = sorted(p for p in (DATA / "sr305-hands").glob("*") if p.is_dir())
    caps.append(DATA / "kinect1-desk")
    return [p for p in caps if p.exists()]


def one(path: Path, work: Path, average: bool = False) -> dict:
    """Track `path` into `work` (with `average`: from the average hand) and summarise the
    output."""
    import h5py

    from hpe_cli.capture.open import CaptureRequest
    from hpe_cli.commands.track import run_track
    from hpe_cli.model.hand_model import FINGERS, TIP_JOINTS

    out = work / f"{path.name}-{'average' if average else 'capture'}.h5"
    run_track(CaptureRequest(path), out, quiet=True, average=average)
    with h5py.File(out, "r") as f:
        status = f["frame_status"][:]
        joints = f["joints"][:].astype(np.float64)
        tips = f["fingertips"][:].astype(np.float64)
        rmse = f["icp_rmse"][:].astype(np.float64)
        source = str(f.attrs.get("profile_source", ""))
    seen = np.isfinite(tips[:, :, 0])
    gap = np.linalg.norm(joints[:, TIP_JOINTS] - tips, axis=2) * 1000.0  # NaN where either
    per_finger = {}
    for k, name in enumerate(FINGERS):
        g = gap[:, k][np.isfinite(gap[:, k])]
        per_finger[name] = [float(np.median(g)), float(g.max())] if g.size else None
    ok_rmse = rmse[np.isfinite(rmse) & (rmse > 0)]
    return {
        "capture": f"{path.parent.name}/{path.name}",
        "frames": int(len(status)),
        "hand_frames": int((status != 1).sum()),
        "joint_frames": int(np.isfinite(joints[:, 0, 0]).sum()),
        "profile_source": source,
        "tips_per_frame": float(seen.sum(axis=1).mean()),
        "model_to_seen_tip_mm": per_finger,
        "icp_rmse_mm": float(np.median(ok_rmse) * 1000.0) if ok_rmse.size else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--profile",
        choices=("capture", "average", "both"),
        default="capture",
        help="calibrated on the capture as `hpe track` does, the average hand, or both",
    )
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    a = ap.parse_args()
    modes = {"capture": (False,), "average": (True,), "both": (False, True)}[a.profile]
    caps = captures()
    if not caps:
        raise SystemExit(f"no real captures under {DATA}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        print(
            f"{'capture':<34}{'frames':>7}{'hand':>6}{'joints':>7}{'tips/f':>7}{'rmse':>6}  "
            "model tip − seen tip mm, median/worst (T I M R L)   profile"
        )
        for path, average in ((p, m) for m in modes for p in caps):
            r = one(path, Path(tmp), average)
            rows.append(r)
            cells = " ".join(
                "  –/–  " if v is None else f"{v[0]:3.0f}/{v[1]:<3.0f}"
                for v in r["model_to_seen_tip_mm"].values()
            )
            rmse = "–" if r["icp_rmse_mm"] is None else f"{r['icp_rmse_mm']:.1f}"
            print(
                f"{r['capture']:<34}{r['frames']:>7}{r['hand_frames']:>6}{r['joint_frames']:>7}"
                f"{r['tips_per_frame']:>7.2f}{rmse:>6}  {cells}   {r['profile_source']}",
                flush=True,
            )
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
