"""Tracking accuracy over a matrix of captures: scripts, anatomies, renderers, distances, hands.

    python bench/accuracy.py [N] [--scripts a,b] [--renderer capsules|mesh|both]
                             [--modes calibrated,average] [--jobs J] [--json F]

For each pose script and each of N random adult anatomies (`hpe synth --anatomy random`, seeds
3000…, none of them the shipped samples'), renders the script at 10 fps with both renderers, at
distances spread over 0.5–0.9 m, alternately right and left hands, and tracks it twice:
`calibrated` (no --profile: calibrated on the capture's own best frames) and `average`
(--profile average: no calibration, the average adult hand scaled to the capture). Prints per
capture and per script group the share of hand frames with 21 joints, the mean 21-joint error,
the fingertip error, the recall of extended fingertips at 25 mm and the false fingertips per
frame, then the issue-12 targets beside the results:

- 21 joints on ≥ 90 % of the frames that show a hand, in both modes;
- mean 21-joint error ≤ 12 mm on open and relaxed hands (`relaxed`), ≤ 18 mm on gestures
  calibrated on the capture, ≤ 20 mm with no calibration (`average`, and `no-open`,
  `fist-only` and `point-only`, whose frames never show an open hand, in both modes);
- recall of extended fingertips ≥ 0.95 and ≤ 0.2 false fingertips per frame on every script.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

SCRIPTS = (
    "relaxed",
    "gestures",
    "claw-pinch",
    "folded-thumb",
    "hidden",
    "no-open",
    "fist-only",
    "point-only",
)
OPEN_SCRIPTS = ("relaxed",)
# no frame qualifies: both modes run on the average hand
UNCALIBRATABLE = ("no-open", "fist-only", "point-only")
THRESHOLD_MM = 25.0


def matrix(
    scripts: list[str], renderers: list[str], n: int, first_seed: int
) -> list[tuple[str, int, float, str, str]]:
    """The captures of a bench: (script, seed, distance m, hand, renderer) for each script, each
    renderer and each of n anatomies (seeds first_seed…), at distances spread over 0.5–0.9 m and
    alternately right and left hands; both depend on the script's place in `scripts`, so two
    runs compare capture by capture only with the same list."""
    return [
        (
            s,
            first_seed + k,
            0.5 + 0.4 * ((k * 7 + i) % n) / max(n - 1, 1),
            "left" if (k + i) % 2 else "right",
            r,
        )
        for i, s in enumerate(scripts)
        for r in renderers
        for k in range(n)
    ]


def render(root: Path, script: str, seed: int, distance: float, hand: str, renderer: str) -> Path:
    """`hpe synth --script S --seed N --anatomy random` at 10 fps without a wall, into root."""
    from hpe_cli.commands.synth import write_synthetic

    cap = root / f"{script}-{renderer}-{seed}"
    write_synthetic(
        cap,
        script=script,
        seed=seed,
        hand=hand,
        distance_m=distance,
        fps=10.0,
        anatomy="random",
        renderer=renderer,
        wall=False,
    )
    return cap


def one(args: tuple[str, int, float, str, str, tuple[str, ...], Path]) -> list[dict]:
    script, seed, distance, hand, renderer, modes, root = args
    import cv2
    import open3d as o3d

    from hpe_cli.capture.open import CaptureRequest
    from hpe_cli.commands.synth import GROUND_TRUTH
    from hpe_cli.commands.track import run_track
    from hpe_cli.evaluation.metrics import evaluate
    from hpe_cli.io.pose_sequence import read_pose_sequence

    cv2.setNumThreads(1)
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    cap = render(root, script, seed, distance, hand, renderer)
    gt = read_pose_sequence(cap / GROUND_TRUTH)
    hand_frames = np.isfinite(gt.joints).all(-1).any(-1)
    rows = []
    for mode in modes:
        out = root / f"{cap.name}-{mode}.h5"
        base = {
            "script": script,
            "seed": seed,
            "renderer": renderer,
            "distance_m": distance,
            "hand": hand,
            "mode": mode,
        }
        try:
            run_track(CaptureRequest(cap), out, quiet=True, average=mode == "average")
        except Exception as e:  # noqa: BLE001  (a bench reports every failure and goes on)
            rows.append({**base, "failed": f"{type(e).__name__}: {e}"})
            continue
        est = read_pose_sequence(out)
        r = evaluate(est, gt, THRESHOLD_MM)
        joints_ok = np.isfinite(est.joints).all(-1).all(-1)
        ft = r["fingertips"]
        rows.append(
            {
                **base,
                "profile_source": est.attrs.get("profile_source"),
                "hand_frames": int(hand_frames.sum()),
                "joint_frames": float(np.mean(joints_ok[hand_frames])) if hand_frames.any() else 0,
                "joint_mm": r["joints"]["mean_mm"],
                "tip_mm": ft["mean_mm"],
                "recall_ext": ft["identity_free"]["recall_extended"],
                "false_per_frame": ft["false_tips_per_frame"],
            }
        )
        out.unlink()
    return rows


def _f(v: float | None, fmt: str) -> str:
    return "—" if v is None else format(v, fmt)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("n", nargs="?", type=int, default=4, help="anatomies per script and renderer")
    ap.add_argument("--scripts", default=",".join(SCRIPTS))
    ap.add_argument("--renderer", default="both", choices=["capsules", "mesh", "both"])
    ap.add_argument("--modes", default="calibrated,average")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--first-seed", type=int, default=3000)
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    a = ap.parse_args()
    renderers = ["capsules", "mesh"] if a.renderer == "both" else [a.renderer]
    modes = tuple(a.modes.split(","))
    scripts = a.scripts.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(*c, modes, Path(tmp)) for c in matrix(scripts, renderers, a.n, a.first_seed)]
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = [row for rs in ex.map(one, jobs) for row in rs]
    print(
        f"{'script':13}{'renderer':9}{'seed':>5}{'m':>6} {'hand':6}{'mode':11}"
        f"{'joints%':>8}{'joint mm':>9}{'tip mm':>8}{'recall':>8}{'false/f':>8}"
    )
    for r in rows:
        head = (
            f"{r['script']:13}{r['renderer']:9}{r['seed']:5d}{r['distance_m']:6.2f} "
            f"{r['hand']:6}{r['mode']:11}"
        )
        if "failed" in r:
            print(f"{head}failed: {r['failed']}")
            continue
        print(
            f"{head}{100 * r['joint_frames']:8.1f}{_f(r['joint_mm'], '9.1f')}"
            f"{_f(r['tip_mm'], '8.1f')}{_f(r['recall_ext'], '8.3f')}"
            f"{_f(r['false_per_frame'], '8.3f')}"
        )
    print(
        f"\n{'script':13}{'mode':11}{'n':>3}{'joints%':>8}{'min%':>6}{'joint mm':>9}"
        f"{'worst':>7}{'target':>7}{'recall':>8}{'min':>7}{'false/f':>8}{'max':>7}"
    )
    for s in scripts:
        for mode in modes:
            g = [r for r in rows if r["script"] == s and r["mode"] == mode and "failed" not in r]
            if not g:
                continue
            jf = np.array([r["joint_frames"] for r in g])
            jm = np.array([r["joint_mm"] for r in g if r["joint_mm"] is not None])
            rc = np.array([r["recall_ext"] for r in g if r["recall_ext"] is not None])
            fp = np.array([r["false_per_frame"] for r in g])
            target = 12 if s in OPEN_SCRIPTS else (18 if mode == "calibrated" else 20)
            if s in UNCALIBRATABLE:
                target = 20
            print(
                f"{s:13}{mode:11}{len(g):3d}{100 * jf.mean():8.1f}{100 * jf.min():6.1f}"
                f"{_f(jm.mean() if jm.size else None, '9.1f')}"
                f"{_f(jm.max() if jm.size else None, '7.1f')}{target:7d}"
                f"{_f(rc.mean() if rc.size else None, '8.3f')}"
                f"{_f(rc.min() if rc.size else None, '7.3f')}{fp.mean():8.3f}{fp.max():7.3f}"
            )
    failed = [r for r in rows if "failed" in r]
    if failed:
        print(f"\n{len(failed)} runs failed")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
