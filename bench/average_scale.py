"""How well the average adult hand is scaled to captures without a calibration frame.

    python bench/average_scale.py [N] [--scripts a,b] [--first-seed S] [--jobs J]

For each pose script and each of N random adult anatomies (`hpe synth --anatomy random`), both
renderers, at distances spread over 0.5–0.9 m and alternately right and left hands, builds the
profile `hpe track --profile average` would use (`calibrate_capture(average="always")`, the
hand told) and prints per capture the finger-length errors (mm, estimate − truth) with what
scaled the hand, then per script the mean and worst of the captures' mean |error|. The
scripts by default are those whose frames never show an open hand (`no-open`, `fist-only`,
`point-only`) and `gestures`.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from accuracy import matrix  # noqa: E402  (bench/ is the script's folder)


def one(args: tuple[str, int, float, str, str, Path]) -> dict:
    script, seed, distance, hand, renderer, root = args
    import cv2
    from accuracy import render

    from hpe_cli.capture import open_capture
    from hpe_cli.commands.calibrate import calibrate_capture
    from hpe_cli.commands.synth import GROUND_TRUTH
    from hpe_cli.io.pose_sequence import read_pose_sequence
    from hpe_cli.model.params import ModelParams
    from hpe_cli.pipeline.params import Params

    cv2.setNumThreads(1)
    cap_dir = render(root, script, seed, distance, hand, renderer)
    truth = read_pose_sequence(cap_dir / GROUND_TRUTH, ("joints",)).profile
    true_fl = truth.shape.finger_lengths
    with open_capture(cap_dir) as cap:
        cal = calibrate_capture(cap, Params(), ModelParams(), hand, quiet=True, average="always")
    err = (cal.profile.shape.finger_lengths - true_fl) * 1000
    return {
        "script": script,
        "seed": seed,
        "renderer": renderer,
        "distance_m": distance,
        "hand": hand,
        "finger_length_mm": [round(float(e), 2) for e in err],
        "scale": cal.profile.quality.get("scale"),
        "scaled_by": cal.profile.quality.get("scaled_by"),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("n", nargs="?", type=int, default=6, help="anatomies per script and renderer")
    ap.add_argument("--scripts", default="no-open,fist-only,point-only,gestures")
    ap.add_argument("--first-seed", type=int, default=5000)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    scripts = a.scripts.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        cells = matrix(scripts, ["capsules", "mesh"], a.n, a.first_seed)
        jobs = [(*c, Path(tmp)) for c in cells]
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(one, jobs))
    print(f"{'script':12}{'renderer':9}{'seed':>5}{'m':>6} {'hand':6}{'scale':>6}  "
          "finger length error mm (T I M R L)  scaled by")  # fmt: skip
    for r in rows:
        e = " ".join(f"{x:+6.1f}" for x in r["finger_length_mm"])
        print(
            f"{r['script']:12}{r['renderer']:9}{r['seed']:5d}{r['distance_m']:6.2f} {r['hand']:6}"
            f"{r['scale']:6.2f}  {e}  {r['scaled_by']}"
        )
    print()
    for s in scripts:
        mean = [np.mean(np.abs(r["finger_length_mm"])) for r in rows if r["script"] == s]
        print(f"{s:12} mean |error| {np.mean(mean):5.1f} mm, worst capture {np.max(mean):5.1f} mm")
    allm = [np.mean(np.abs(r["finger_length_mm"])) for r in rows]
    print(f"{'all':12} mean |error| {np.mean(allm):5.1f} mm, worst capture {np.max(allm):5.1f} mm")


if __name__ == "__main__":
    main()
