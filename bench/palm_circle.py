"""Where the frame's palm circle has its centre on the hand: the measurement behind the average
hand's `anatomy.PALM_CIRCLE_CENTRE_MM`.

    python bench/palm_circle.py [N] [--first-seed S] [--scripts a,b] [--jobs J]

The pipeline's palm centre is the centre of the palm's largest inscribed circle
(pipeline/preprocess.py), not a bone's landmark: where it lies depends on the flesh around the
palm (the thenar on the thumb's side) and on what the fingers cover. For N random anatomies
(`hpe synth --anatomy random`, seeds S…, none of them the shipped samples') of each script and
renderer, at 0.5–0.9 m, both hands, it runs the pipeline on every frame and expresses the
circle's centre in the true hand's frame (mirrored to a right hand, thumb toward −x): across
the palm from the four MCPs' mean, in units of the index–little MCP span, and along the hand
from the wrist, in units of the wrist → middle MCP length. It prints the median per capture and
per script, the share of frames whose centre lies off the palm along the hand — behind the
wrist (on the forearm: a fist's circle where the forearm is as wide as the fist) or beyond the
middle MCP (on the fingers) — and the same medians from the calibrated profile of each real
SR305 capture in ../shared/data (its palm centre against its own MCPs: no labels there). The
average hand (`HandShape.default`) spans 50 mm and is 89 mm long.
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
from accuracy import matrix, render  # noqa: E402  (bench/ is the script's folder)
from real import captures as real_captures  # noqa: E402

MCPS = [5, 9, 13, 17]


def one(args: tuple[str, int, float, str, str, Path]) -> dict:
    """One synthetic capture: the palm circle's centre per frame, relative to the true hand."""
    script, seed, distance, hand, renderer, root = args
    import h5py
    from scipy.spatial.transform import Rotation

    from hpe_cli.capture import open_capture
    from hpe_cli.commands.synth import GROUND_TRUTH
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    cap_dir = render(root, script, seed, distance, hand, renderer)
    with h5py.File(cap_dir / GROUND_TRUTH) as f:
        joints = f["joints"][:].astype(np.float64)
        wxyz = f["global_rotation"][:].astype(np.float64)
    rot = Rotation.from_quat(wxyz[:, [1, 2, 3, 0]]).as_matrix()  # hand frame → camera
    mirror = np.diag([1.0 if hand == "right" else -1.0, 1.0, 1.0])
    across, along = [], []
    with open_capture(cap_dir) as cap:
        pipeline = FramePipeline(cap.camera, Params(), hand)
        for frame in cap:
            i = frame.index
            res = pipeline.process_frame(frame)
            if res.pre is None or i >= len(joints) or not np.isfinite(joints[i]).all():
                continue
            j = joints[i]

            def local(p: np.ndarray, i: int = i, j: np.ndarray = j) -> np.ndarray:
                return ((p - j[0]) @ rot[i]) @ mirror

            mcp = local(j[MCPS])
            pc = local(res.pre.palm_center)
            across.append((pc[0] - mcp[:, 0].mean()) / np.linalg.norm(j[5] - j[17]))
            along.append(pc[1] / np.linalg.norm(j[9] - j[0]))
    return {
        "script": script,
        "renderer": renderer,
        "seed": seed,
        "frames": len(across),
        "across": float(np.median(across)) if across else float("nan"),
        "along": float(np.median(along)) if along else float("nan"),
        "forearm": float(np.mean(np.array(along) < 0.0)) if along else float("nan"),
        "fingers": float(np.mean(np.array(along) > 1.0)) if along else float("nan"),
    }


def real_rows() -> list[dict]:
    """The calibrated profile of each real SR305 capture: its palm centre against its MCPs."""
    from hpe_cli.capture import open_capture
    from hpe_cli.commands.calibrate import calibrate_capture
    from hpe_cli.core.errors import HpeError
    from hpe_cli.model.params import ModelParams
    from hpe_cli.pipeline.params import Params

    rows = []
    for path in real_captures():
        if path.parent.name != "sr305-hands":
            continue
        with open_capture(path) as cap:
            try:
                shape = calibrate_capture(cap, Params(), ModelParams(), None).profile.shape
            except HpeError as e:
                rows.append({"capture": path.name, "refused": str(e)})
                continue
        m = shape.mirror
        mcp = shape.roots[1:] @ m
        pc = m @ shape.palm_center
        span = float(np.linalg.norm(mcp[0] - mcp[3]))
        rows.append(
            {
                "capture": path.name,
                "across": float((pc[0] - mcp[:, 0].mean()) / span),
                "along": float(pc[1] / np.linalg.norm(mcp[1])),
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("n", type=int, nargs="?", default=3)
    ap.add_argument("--first-seed", type=int, default=9400)
    ap.add_argument("--scripts", default="relaxed,point-only,fist-only,no-open")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    scripts = a.scripts.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(*c, Path(tmp)) for c in matrix(scripts, ("capsules", "mesh"), a.n, a.first_seed)]
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(one, jobs))
    head = f"{'script':<12} {'renderer':<9} {'seed':>5} {'frames':>6}"
    print(f"{head}  across (× span)  along (× length)  on forearm  on fingers")
    for r in rows:
        print(
            f"{r['script']:<12} {r['renderer']:<9} {r['seed']:>5} {r['frames']:>6}  "
            f"{r['across']:+15.3f}  {r['along']:16.3f}  {r['forearm']:10.3f}  {r['fingers']:10.3f}"
        )
    print()
    for s in scripts:
        for renderer in ("capsules", "mesh"):
            rs = [r for r in rows if r["script"] == s and r["renderer"] == renderer]
            n = max(sum(r["frames"] for r in rs), 1)
            on_arm = sum(r["forearm"] * r["frames"] for r in rs) / n
            on_fingers = sum(r["fingers"] * r["frames"] for r in rs) / n
            print(
                f"{s:<12} {renderer:<9} median across "
                f"{np.nanmedian([r['across'] for r in rs]):+.3f} × span, "
                f"along {np.nanmedian([r['along'] for r in rs]):.3f} × length; "
                f"on the forearm {on_arm:.3f}, on the fingers {on_fingers:.3f} "
                f"of {n} frames ({len(rs)} captures)"
            )
    print(
        f"{'all':<12} median across {np.nanmedian([r['across'] for r in rows]):+.3f} × span, "
        f"along {np.nanmedian([r['along'] for r in rows]):.3f} × length"
    )
    for r in real_rows():
        if "refused" in r:
            print(f"real {r['capture']}: calibration refused ({r['refused']})")
        else:
            print(
                f"real {r['capture']} (calibrated profile): across {r['across']:+.3f} × span, "
                f"along {r['along']:.3f} × length"
            )


if __name__ == "__main__":
    main()
