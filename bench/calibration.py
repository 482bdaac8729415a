"""Calibration accuracy over many adult anatomies, both renderers, distances and hands.

    python bench/calibration.py [N] [--renderer capsules|mesh|both] [--jobs J]
                                [--script NAME|FILE]

Renders the `calibration` pose script (or `--script`: bench/scripts/ has the same open hand
with the thumb's MCP flexed 15° and IP 10°, and with the MCP hyperextended 10°) for N random
anatomies (`hpe synth --anatomy random`, seeds 2000…), at distances spread over 0.5–0.9 m,
alternately right and left hands, with each renderer; calibrates each (`calibrate_capture`, the
hand told by the thumb) and prints per capture the finger-length errors (mm, estimate − truth),
the worst MCP error and the wrist's (the hand frame's origin), then the share of fingers within
5 mm and 8 mm, the worst finger, MCPs within 10 mm, the wrist's median and worst error, the
captures whose calibration was refused, and the MCP errors split along the true hand's axis,
across the palm and in depth.
Targets (issue 12): 90 % of fingers within 5 mm, all within 8, MCPs within 10 mm, every capture
accepted.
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
from accuracy import matrix  # noqa: E402  (bench/ is the script's folder)


def one(args: tuple[int, float, str, str, Path, str]) -> dict:
    seed, distance, hand, renderer, root, script = args
    from hpe_cli.capture import open_capture
    from hpe_cli.commands.calibrate import calibrate_capture
    from hpe_cli.commands.synth import GROUND_TRUTH, write_synthetic
    from hpe_cli.core.errors import HpeError
    from hpe_cli.evaluation.calibration import calibration_error
    from hpe_cli.model.params import ModelParams
    from hpe_cli.pipeline.params import Params

    out = root / f"{renderer}-{seed}"
    write_synthetic(
        out,
        script=script,
        seed=seed,
        hand=hand,
        distance_m=distance,
        max_frames=20,
        anatomy="random",
        renderer=renderer,
        wall=False,
    )
    import h5py

    with h5py.File(out / GROUND_TRUTH) as f:
        anatomy = json.loads(f.attrs["anatomy"])
    row = {
        "seed": seed,
        "renderer": renderer,
        "distance_m": distance,
        "hand": hand,
        "sex": anatomy["sex"],
        "hand_length_mm": anatomy["hand_length_mm"],
        "hand_breadth_mm": anatomy["hand_breadth_mm"],
    }
    try:
        with open_capture(out) as cap:
            cal = calibrate_capture(cap, Params(), ModelParams(), None)
    except HpeError as e:
        row["refused"] = str(e).split("; ")[0]
        return row
    err = calibration_error(cal.profile, cal.used, out / GROUND_TRUTH)
    row.update(err.to_dict(), hand_told=cal.profile.hand)
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("n", nargs="?", type=int, default=30)
    ap.add_argument("--renderer", default="both", choices=["capsules", "mesh", "both"])
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--first-seed", type=int, default=2000)
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    ap.add_argument("--script", default="calibration", help="a shipped pose script or a file")
    a = ap.parse_args()
    renderers = ["capsules", "mesh"] if a.renderer == "both" else [a.renderer]
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [
            (seed, distance, hand, r, Path(tmp), a.script)
            for _, seed, distance, hand, r in matrix(["calibration"], renderers, a.n, a.first_seed)
        ]
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(one, jobs))
    fl, mcp, wrist, refused = [], [], [], []
    print(
        f"{'renderer':9} {'seed':>5} {'m':>5} {'hand':5} {'sex':6} {'HL':>5} {'HB':>5}  "
        "finger length error mm (T I M R L)      worst MCP mm  wrist mm"
    )
    for r in rows:
        head = (
            f"{r['renderer']:9} {r['seed']:5d} {r['distance_m']:5.2f} {r['hand']:5} "
            f"{r['sex']:6} {r['hand_length_mm']:5.0f} {r['hand_breadth_mm']:5.0f}"
        )
        if "refused" in r:
            refused.append(r)
            print(f"{head}  refused: {r['refused']}")
            continue
        e = np.array(list(r["finger_length_mm"].values()))
        m = np.array(list(r["mcp_mm"].values()))
        fl.append(e)
        mcp.append(m)
        wrist.append(r["wrist_mm"])
        wrong = "" if r["hand_told"] == r["hand"] else f"  (told {r['hand_told']}!)"
        print(
            f"{head}  {' '.join(f'{x:+6.1f}' for x in e)}   {m.max():6.1f}  {wrist[-1]:6.1f}{wrong}"
        )
    if fl:
        fl_a, mcp_a = np.abs(np.array(fl)), np.array(mcp)
        print(
            f"\n{len(rows) - len(refused)} of {len(rows)} captures calibrated; fingers within "
            f"5 mm {100 * np.mean(fl_a <= 5):.1f} %, within 8 mm {100 * np.mean(fl_a <= 8):.1f} %, "
            f"worst {fl_a.max():.1f} mm, mean |error| {fl_a.mean():.2f} mm; MCPs within 10 mm "
            f"{100 * np.mean(mcp_a <= 10):.1f} %, worst {mcp_a.max():.1f} mm; wrist median "
            f"{np.median(wrist):.1f} mm, worst {np.max(wrist):.1f} mm"
        )
        print("mean signed finger error mm (T I M R L):", np.round(np.mean(fl, axis=0), 2))
        print("mean MCP error mm (T I M R L):", np.round(mcp_a.mean(axis=0), 2))
        parts = np.array(
            [list(r["mcp_parts_mm"].values()) for r in rows if "mcp_parts_mm" in r]
        )  # (captures, 5, 3)
        print("MCP error along the hand's axis / across the palm / in depth, mean ± sd mm:")
        for f, name in enumerate(("thumb", "index", "middle", "ring", "little")):
            m, s = parts[:, f].mean(axis=0), parts[:, f].std(axis=0)
            print(
                f"  {name:7}"
                + "".join(f"  {a:+5.1f} ± {b:3.1f}" for a, b in zip(m, s, strict=True))
            )
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
