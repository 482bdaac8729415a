"""Speed of `hpe track` over a matrix of captures, stage by stage, on one core (issue 15).

    python bench/speed.py [--workdir DIR] [--frames N] [--quick] [--json F]
                          [--no-matrix] [--no-real] [--no-command]

1. The matrix: `hpe synth` captures at distances 0.45, 0.6, 0.8, 1.0 m × hand scale 0.8, 1.0,
   1.2 × gestures open, relaxed, fist, point × right and left hands (N frames each, the pose
   held while the hand turns a little). Per cell: the pipeline's median and 90th percentile
   (localisation to fingertips), its slowest stages' medians, the model stage's median (ICP,
   alignment, smoothing: `ModelTracker.update`, from the average hand scaled to the cell),
   writing a frame's record (PoseWriter: the cell's records repeated to 800 frames, the
   file's creation and closing included) and decoding a frame (the capture's reader, 16-bit
   PNG). Then the worst cell and the targets beside it.
2. The real frames of `../shared/data/` (RealSense SR305 folders, the Kinect v1 fakenect
   recording): the pipeline's median and p90, decoding.
3. The whole command on one capture of at least 800 frames: `hpe info`, `hpe track --profile`,
   `hpe track` calibrating on the capture, each as a process on one core (taskset) and on two,
   and the ms per frame beyond `hpe info`.

Captures are rendered once into `--workdir` (default: a directory under the system's
temporary one) and reused by later runs. Threads: one per process (OMP, OpenBLAS, OpenCV).
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from real import captures as real_captures  # noqa: E402  (bench/ is the script's folder)

ROOT = Path(__file__).resolve().parents[1]
DISTANCES = (0.45, 0.6, 0.8, 1.0)
SCALES = (0.8, 1.0, 1.2)
GESTURES = ("open", "relaxed", "fist", "point")
HANDS = ("right", "left")
WRITE_FRAMES = 800  # records written per cell to time the writer
TARGETS = {"pipeline_median": 5.0, "pipeline_p90": 8.0, "model_median": 3.0, "write": 0.3}


def held_script(pose: str, seconds: float, fps: float) -> str:
    """A pose script (synth/script.py) holding `pose` while the hand turns and moves a little."""
    return (
        f"fps = {fps}\n"
        f'[[key]]\nt = 0.0\npose = "{pose}"\nrotate = [-8, -10, -5]\n'
        f'[[key]]\nt = {seconds / 2}\npose = "{pose}"\nrotate = [6, 8, 4]\nmove = [0.01, 0, 0]\n'
        f'[[key]]\nt = {seconds}\npose = "{pose}"\nrotate = [-4, 12, 0]\n'
    )


def render_cell(args: tuple[Path, str, float, float, str, int]) -> Path:
    """One cell's capture (rendered unless it is there already)."""
    work, gesture, distance, scale, hand, frames = args
    from hpe_cli.commands.synth import write_synthetic

    out = work / f"{gesture}-{distance:.2f}m-x{scale:.1f}-{hand}-{frames}"
    if (out / "timestamps.csv").is_file():
        return out
    script = work / f"held-{gesture}-{frames}.toml"
    fps = 10.0
    script.write_text(held_script(gesture, (frames - 1) / fps, fps))
    seed = 15_000 + GESTURES.index(gesture) * 100 + int(distance * 20) + int(scale * 10)
    write_synthetic(
        out,
        script=str(script),
        seed=seed,
        hand=hand,
        scale=scale,
        distance_m=distance,
        force=True,
        quiet=True,
    )
    return out


def stats(v_s: list[float]) -> tuple[float, float]:
    """(median, 90th percentile) in ms of times in s."""
    v = np.asarray(v_s, dtype=np.float64) * 1000
    if not len(v):
        return float("nan"), float("nan")
    return float(np.median(v)), float(np.percentile(v, 90))


def decode_times(path: Path, repeat: int = 2) -> list[float]:
    """Seconds to read each frame of a capture (the capture's own reader, frame by frame)."""
    from hpe_cli.capture import open_capture

    cap = open_capture(path)
    out = []
    for _ in range(repeat):
        for i in range(len(cap)):
            t0 = time.perf_counter()
            cap.frame(i)
            out.append(time.perf_counter() - t0)
    return out


def measure(path: Path, model: bool = True, repeat: int = 2) -> dict:
    """Per-frame times (s) of the pipeline's stages, the whole pipeline, the model stage and
    of writing the records, over the capture's frames (`repeat` passes after a warm-up)."""
    import cv2

    from hpe_cli.capture import open_capture
    from hpe_cli.commands.track import MODEL_SERIES, TRACK_SERIES, model_record, record_of
    from hpe_cli.io.pose_sequence import PoseWriter
    from hpe_cli.pipeline.frame_pipeline import STAGES, FramePipeline
    from hpe_cli.pipeline.params import Params

    cv2.setNumThreads(1)
    cap = open_capture(path)
    frames = list(cap)
    hand = "left" if "-left-" in path.name else "right"
    profile = None
    if model:
        import logging

        from hpe_cli.commands.track import auto_profile
        from hpe_cli.model.params import ModelParams

        logging.disable(logging.WARNING)
        profile, _ = auto_profile(cap, Params(), ModelParams(), hand, True, None, "always")
        logging.disable(logging.NOTSET)
    warm = FramePipeline(cap.camera, Params(), hand)
    for fr in frames[:2]:
        warm.process(fr.depth_m)
    per_stage: dict[str, list[float]] = {s: [] for s in STAGES}
    total, model_t, results = [], [], []
    for _ in range(repeat):
        pipe = FramePipeline(cap.camera, Params(), hand)
        tracker = None
        if profile is not None:
            from hpe_cli.model.model_tracker import ModelTracker

            tracker = ModelTracker(profile, None, cap.camera)
        results = []
        for fr in frames:
            t0 = time.perf_counter()
            r = pipe.process(fr.depth_m)
            t1 = time.perf_counter()
            total.append(t1 - t0)
            for s in STAGES:
                if s in r.timings:
                    per_stage[s].append(r.timings[s])
            mf = None
            if tracker is not None:
                t1 = time.perf_counter()
                mf = tracker.update(r, fr.timestamp_s)
                model_t.append(time.perf_counter() - t1)
            results.append((r, fr.timestamp_s, mf))
    # writing: the cell's records over and over, WRITE_FRAMES of them (a file's creation and
    # closing spread over a capture's worth of frames, as in `hpe track`)
    reps = -(-WRITE_FRAMES // max(len(results), 1))
    with tempfile.TemporaryDirectory() as tmp:
        series = TRACK_SERIES + (MODEL_SERIES if profile is not None else ())
        t0 = time.perf_counter()
        with PoseWriter(Path(tmp) / "p.h5", series, ragged=("paths/points",)) as w:
            for k in range(reps):
                for r, t_s, mf in results:
                    rec = record_of(r, t_s + k * 1000.0, w)
                    if mf is not None:
                        rec.update(model_record(mf))
                    w.append(rec)
        write_s = (time.perf_counter() - t0) / max(reps * len(results), 1)
    return {
        "frames": len(frames),
        "stages": per_stage,
        "pipeline": total,
        "model": model_t,
        "write_s": write_s,
    }


def cell_row(args: tuple[Path, Path]) -> dict:
    work, path = args
    m = measure(path)
    dec = decode_times(path)
    return {
        "cell": path.name.rsplit("-", 1)[0],
        "pipeline": stats(m["pipeline"]),
        "stages": {s: stats(v)[0] for s, v in m["stages"].items()},
        "model": stats(m["model"]),
        "write_ms": m["write_s"] * 1000,
        "decode": stats(dec),
    }


def matrix(work: Path, frames: int, jobs: int, quick: bool) -> list[dict]:
    cells = [
        (work, g, d, s, h, frames)
        for g in GESTURES
        for d in DISTANCES
        for s in SCALES
        for h in HANDS
        if not quick or (s == 1.0 and h == "right")
    ]
    with ProcessPoolExecutor(jobs) as ex:
        paths = list(ex.map(render_cell, cells))
    rows = []
    print(
        f"{'cell':<26}{'pipe med':>9}{'p90':>7}{'seg':>6}{'tips':>6}{'pre':>6}{'loc':>6}"
        f"{'model':>7}{'write':>7}{'decode':>7}   (ms per frame, one core)"
    )
    for path in paths:  # one at a time: the timings are of one process on its own
        r = cell_row((work, path))
        rows.append(r)
        st = r["stages"]
        print(
            f"{r['cell']:<26}{r['pipeline'][0]:>9.2f}{r['pipeline'][1]:>7.2f}"
            f"{st.get('segmentation', np.nan):>6.2f}{st.get('fingertips', np.nan):>6.2f}"
            f"{st.get('preprocess', np.nan):>6.2f}{st.get('localise', np.nan):>6.2f}"
            f"{r['model'][0]:>7.2f}{r['write_ms']:>7.3f}{r['decode'][0]:>7.2f}",
            flush=True,
        )
    worst = {
        "pipeline_median": max(r["pipeline"][0] for r in rows),
        "pipeline_p90": max(r["pipeline"][1] for r in rows),
        "model_median": max(r["model"][0] for r in rows),
        "write": max(r["write_ms"] for r in rows),
    }
    print(f"\nworst cell of {len(rows)}     target")
    for k, v in worst.items():
        mark = "ok" if v <= TARGETS[k] else "MISSED"
        print(f"  {k:<18}{v:>7.2f}  ≤ {TARGETS[k]:<5} {mark}")
    return rows


def real(work: Path) -> list[dict]:
    """The real frames: SR305 folders and the Kinect v1 recording."""
    rows = []
    print(f"\n{'real capture':<40}{'frames':>7}{'pipe med':>9}{'p90':>7}{'decode':>8}")
    for path in real_captures():
        m = measure(path, model=False)
        dec = stats(decode_times(path))
        med, p90 = stats(m["pipeline"])
        name = f"{path.parent.name}/{path.name}"
        print(f"{name:<40}{m['frames']:>7}{med:>9.2f}{p90:>7.2f}{dec[0]:>8.2f}", flush=True)
        rows.append({"capture": name, "pipeline": [med, p90], "decode": dec})
    return rows


def long_capture(work: Path, min_frames: int = 800) -> Path:
    """A capture of ≥ `min_frames` frames: the gestures script rendered at 30 fps, its frames
    repeated (with growing timestamps) until there are enough."""
    from hpe_cli.commands.synth import write_synthetic

    out = work / f"long-{min_frames}"
    if (out / "timestamps.csv").is_file():
        return out
    base = work / "long-base"
    if not (base / "timestamps.csv").is_file():
        write_synthetic(base, script="gestures", seed=15_999, distance_m=0.6, force=True)
    tmp = work / f"long-{min_frames}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    pngs = sorted(base.glob("*.png"))
    shutil.copy(base / "camera.json", tmp / "camera.json")
    lines = ["frame,seconds"]
    k = 0
    while k < min_frames:
        for p in pngs:
            name = f"{k:06d}.png"
            os.link(p, tmp / name) if hasattr(os, "link") else shutil.copy(p, tmp / name)
            lines.append(f"{name},{k / 30.0}")
            k += 1
    (tmp / "timestamps.csv").write_text("\n".join(lines) + "\n")
    tmp.rename(out)
    return out


def wall(cmd: list[str], cores: str) -> float:
    """Wall time (s) of a process pinned to `cores` (taskset -c), its output discarded."""
    t0 = time.perf_counter()
    subprocess.run(["taskset", "-c", cores, *cmd], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def command(work: Path) -> dict:
    hpe = str(Path(sys.executable).with_name("hpe"))
    cap = long_capture(work)
    n = len(list(cap.glob("*.png")))
    prof = work / "long-profile.json"
    if not prof.is_file():
        subprocess.run([hpe, "calibrate", str(cap), "-o", str(prof), "-q", "--force"], check=True)
    out = work / "long.h5"
    res: dict[str, float] = {}
    print(f"\nwhole command on {cap.name} ({n} frames)      s     ms/frame beyond info")
    for cores in ("0", "0,1"):
        info = min(wall([hpe, "info", str(cap)], cores) for _ in range(3))
        res[f"info[{cores}]"] = info
        runs = {
            "track --profile": [hpe, "track", str(cap), "-o", str(out), "--profile", str(prof)],
            "track (calibrating)": [hpe, "track", str(cap), "-o", str(out)],
            "track --no-model": [hpe, "track", str(cap), "-o", str(out), "--no-model"],
        }
        for name, cmd in runs.items():
            s = wall([*cmd, "-q", "--force"], cores)
            per = (s - info) / n * 1000
            res[f"{name}[{cores}]"] = per
            label = f"{name}, {'one core' if cores == '0' else 'two cores'}"
            print(f"  {label:<36}{s:>6.1f}{per:>10.2f}   ({1000 / per:.0f} fps)", flush=True)
    r1, r2 = res["track --profile[0]"], res["track --profile[0,1]"]
    print(f"  two cores / one core (track --profile): {r1 / r2:.2f}×  (target ≥ 1.3×)")
    cal = res["track (calibrating)[0]"] / r1 - 1
    print(f"  calibrating on the capture adds {cal * 100:.0f} %  (target ≤ 25 %)")
    t0 = time.perf_counter()
    for _ in range(5):
        subprocess.run([hpe, "--help"], check=True, capture_output=True)
    print(f"  hpe --help: {(time.perf_counter() - t0) / 5:.3f} s  (target ≤ 0.15 s)")
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()) / "hpe-bench-speed")
    ap.add_argument("--frames", type=int, default=8, help="frames per matrix cell")
    ap.add_argument("--jobs", type=int, default=2, help="processes rendering the captures")
    ap.add_argument(
        "--quick", action="store_true", help="one scale and hand per gesture × distance"
    )
    ap.add_argument("--no-matrix", action="store_true")
    ap.add_argument("--no-real", action="store_true")
    ap.add_argument("--no-command", action="store_true")
    ap.add_argument("--json", type=Path, help="write the figures here")
    a = ap.parse_args()
    import cv2

    cv2.setNumThreads(1)
    a.workdir.mkdir(parents=True, exist_ok=True)
    print(f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, one thread per process")
    out: dict = {}
    if not a.no_matrix:
        out["matrix"] = matrix(a.workdir, a.frames, a.jobs, a.quick)
    if not a.no_real:
        out["real"] = real(a.workdir)
    if not a.no_command:
        out["command"] = command(a.workdir)
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
